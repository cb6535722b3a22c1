#!/usr/bin/env python3
"""Checks the library's layout rules (docs/ARCHITECTURE.md), so that they stay true:

1. Includes follow the flow. Each folder of src/ is a stage, and each public header belongs to
   one; a stage may include its own headers and those of the stages before it in STAGES, never a
   later one's (src/pack including "bake/..." or <lightbake/post.h> fails).
2. No function in src/ is longer than MAX_FUNCTION_LINES lines, unless the line before it says
   why in a comment that starts with "// Long:".

    python3 scripts/check_layout.py            # both checks; exit 1 naming each violation
    python3 scripts/check_layout.py --lengths  # also list every function over 60 lines

Stdlib only; run by ctest as the `layout` test.
"""
import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# The include order: the data flow of the pipeline (scene.h, the data model, is core's).
# io is import and the glTF write-back: the write-back takes the atlas's light-map UVs, so io
# comes after pack; unwrap and pack read the Scene from scene.h and never the loaders.
STAGES = ["core", "geometry", "unwrap", "pack", "io", "raster", "trace", "bake", "post",
          "output", "render"]

# Public headers and the stage each belongs to (lightbake.h includes them all and is for users).
PUBLIC = {
    "error.h": "core", "scene.h": "core", "files.h": "core", "lightmap_encoding.h": "core", "directional.h": "core", "memory.h": "core", "version.h": "core",
    "unwrap.h": "unwrap", "pack.h": "pack", "io.h": "io",
    "raster.h": "raster", "bake.h": "bake", "farm.h": "bake", "probes.h": "bake", "post.h": "post", "encode.h": "output",
    "report.h": "output", "output.h": "output", "render.h": "render",
    "compare.h": "render",
}

MAX_FUNCTION_LINES = 120

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def stage_of_include(target):
    """The stage an include names, or None for a third-party header."""
    if target.startswith("lightbake/"):
        name = target[len("lightbake/"):]
        if name == "lightbake.h":
            return "umbrella"
        return PUBLIC.get(name, "unknown:" + name)
    first = target.split("/")[0]
    return first if first in STAGES else None


def check_includes():
    problems = []
    files = [(p, p.parent.name) for p in sorted((ROOT / "src").glob("*/*")) if p.suffix in
             (".h", ".cpp")]
    for header in sorted((ROOT / "include" / "lightbake").glob("*.h")):
        if header.name != "lightbake.h":
            files.append((header, PUBLIC.get(header.name, "unknown:" + header.name)))
    for path, stage in files:
        rel = path.relative_to(ROOT)
        if stage not in STAGES:
            problems.append(f"{rel}: belongs to no stage ({stage}): add it to STAGES or PUBLIC "
                            f"in scripts/check_layout.py")
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            target_stage = stage_of_include(m.group(2))
            if target_stage is None:
                continue
            if target_stage not in STAGES:
                problems.append(f"{rel}:{number}: includes {m.group(2)} ({target_stage})")
            elif STAGES.index(target_stage) > STAGES.index(stage):
                problems.append(f"{rel}:{number}: {stage} includes {m.group(2)} of the later "
                                f"stage {target_stage}")
    return problems


# A function definition starts at the left margin (namespaces are not indented), or two spaces in
# for a member defined in its class: a line that is not a comment, a preprocessor line or a
# declaration, and holds a '(' before the line that opens its body. Lines inside a function's
# body are skipped whole, so its statements are never taken for definitions.
SIGNATURE = re.compile(r"^(  )?[A-Za-z_~][\w:<>,\s\*&~\[\]]*\(")
NOT_A_FUNCTION = re.compile(
    r"^\s*(struct|class|namespace|enum|union|using|typedef|return|template|if|for|while|"
    r"switch|else|case|do|explicit\s+operator)\b")


# String and character literals, whose braces are not the code's.
LITERAL = re.compile(r'"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])*\'')


def function_lengths(path):
    """(name, first line, lines) of each function defined at the left margin of `path`."""
    lines = path.read_text().splitlines()
    out = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if SIGNATURE.match(line) and not line.rstrip().endswith(";") and not NOT_A_FUNCTION.match(
                line):
            # The body opens at the first '{' at the end of a line from here on.
            j = i
            while j < len(lines) and not lines[j].rstrip().endswith("{"):
                if lines[j].rstrip().endswith(";"):
                    break
                j += 1
            if j < len(lines) and lines[j].rstrip().endswith("{"):
                depth = 0
                k = j
                while k < len(lines):
                    code = LITERAL.sub('""', lines[k]).split("//")[0]
                    depth += code.count("{") - code.count("}")
                    if depth <= 0:
                        break
                    k += 1
                words = line.split("(")[0].split()
                name = words[-1] if words else "?"
                reason = i > 0 and lines[i - 1].lstrip().startswith("// Long:")
                out.append((name, i + 1, k - i + 1, reason))
                i = k + 1
                continue
        i += 1
    return out


def check_lengths(report_from):
    problems, listing = [], []
    for path in sorted((ROOT / "src").glob("*/*.cpp")) + sorted((ROOT / "src").glob("*/*.h")):
        rel = path.relative_to(ROOT)
        for name, first, length, reason in function_lengths(path):
            if length > report_from:
                listing.append((length, f"{rel}:{first}: {name}: {length} lines"
                                         f"{' (reason given)' if reason else ''}"))
            if length > MAX_FUNCTION_LINES and not reason:
                problems.append(f"{rel}:{first}: {name} is {length} lines (over "
                                f"{MAX_FUNCTION_LINES}): split it, or say why in a '// Long:' "
                                f"comment on the line before it")
    return problems, [text for _, text in sorted(listing, reverse=True)]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--lengths", action="store_true", help="list functions over 60 lines")
    a = p.parse_args()
    problems = check_includes()
    length_problems, listing = check_lengths(60)
    problems += length_problems
    if a.lengths:
        print("\n".join(listing))
    for problem in problems:
        print(problem)
    print(f"check_layout: {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
