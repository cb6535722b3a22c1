"""What the bench drivers share: running commands, timing them, installing a Debian package on
demand, and Markdown tables. Python 3 standard library only."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def run(cmd, **kw):
    """Runs cmd; returns CompletedProcess (text). Raises with its output on failure."""
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if p.returncode != 0:
        raise RuntimeError(f"command failed ({p.returncode}): {' '.join(map(str, cmd))}\n"
                           f"{p.stdout[-2000:]}\n{p.stderr[-4000:]}")
    return p


def timed(cmd, **kw):
    """Runs cmd under /usr/bin/time -v: (CompletedProcess, peak RSS MiB, wall s, CPU s)."""
    p = run(["/usr/bin/time", "-v", *cmd], **kw)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    w = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", p.stderr)
    user = re.search(r"User time \(seconds\): ([\d.]+)", p.stderr)
    system = re.search(r"System time \(seconds\): ([\d.]+)", p.stderr)
    wall = sum(float(v) * 60 ** i for i, v in enumerate(reversed(w.group(1).split(":")))) if w else None
    cpu = float(user.group(1)) + float(system.group(1)) if user and system else None
    return p, (int(rss.group(1)) / 1024.0 if rss else None), wall, cpu


def apt_install(package, binary):
    """Installs a Debian package when `binary` is missing; returns a reason string on failure."""
    if shutil.which(binary) or Path(binary).exists():
        return None
    prefix = [] if os.geteuid() == 0 else (["sudo", "-n"] if shutil.which("sudo") else None)
    if prefix is None:
        return f"{binary} is missing and this is not root and there is no sudo: install '{package}'"
    log(f"installing the Debian package '{package}' ...")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    subprocess.run([*prefix, "apt-get", "update"], capture_output=True, env=env)
    p = subprocess.run([*prefix, "apt-get", "install", "-y", "--no-install-recommends", package],
                       capture_output=True, text=True, env=env)
    if p.returncode != 0 or not (shutil.which(binary) or Path(binary).exists()):
        return f"apt-get install {package} failed: {p.stderr.strip()[-300:]}"
    return None


def fmt_table(header, rows, right_from=None):
    """A Markdown table; columns from index `right_from` on are right-aligned (numbers)."""
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) if rows else len(str(h))
              for i, h in enumerate(header)]
    right = lambda i: right_from is not None and i >= right_from
    line = lambda cells: "| " + " | ".join(str(c).rjust(w) if right(i) else str(c).ljust(w)
                                           for i, (c, w) in enumerate(zip(cells, widths))) + " |"
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(header), sep, *(line(r) for r in rows)])


def f(v, digits=3):
    return "-" if v is None else f"{v:.{digits}f}"
