#!/usr/bin/env python3
"""Write examples/cornell_box.gltf, the Cornell box as a self-contained glTF 2.0 file.

Where the numbers come from
---------------------------
Geometry and camera: the "Cornell Box Data" page published by the Cornell
University Program of Computer Graphics (measurements of the physical box).
There, all coordinates are in millimetres, Y is up, and the camera sits at
(278, 273, -800) looking toward +Z with up +Y; its lens has a 35 mm focal
length and a 25 mm x 25 mm film, i.e. a vertical field of view of
2 * atan(12.5 / 35) = 39.3 degrees.  The red wall lies at x ~ 556 and the
green wall at x = 0.

Handedness: for a camera looking toward +Z with +Y up, a right-handed frame
puts +X on the viewer's LEFT, which is exactly where the published data puts
the red wall (the photographs show red on the left).  The published frame is
therefore already right-handed and Y-up, like glTF's, and the published
vertex order of every quad is already counter-clockwise seen from the
interior (blocks: from outside).  So the only conversion is mm -> m;
check_winding() below asserts the orientation of every face.

Two deviations from the raw data: the light quad is lowered by 0.5 mm so it
does not coincide with the ceiling, and the published walls are not exactly
planar (the red wall is slightly skewed), so each quad gets one flat normal
(Newell's method) shared by its two triangles.

Materials: linear RGB approximations of the measured spectral reflectances,
as used by common renderer test scenes (white 0.725/0.71/0.68, red
0.63/0.065/0.05, green 0.14/0.45/0.091) and a lamp radiance of (17, 12, 4),
stored as emissiveFactor (17, 12, 4) / 17 with KHR_materials_emissive_strength
emissiveStrength = 17.

Usage: python3 examples/make_cornell_box.py [output.gltf] [--outward-walls] [--light-gap-mm MM]
The output is byte-for-byte deterministic. The options write variants for tests and benchmarks
(bench/end_to_end.py), never the bundled example: --outward-walls turns the back, red and green
walls to face out of the room with double-sided materials (the way many published copies of
the scene model them); --light-gap-mm hangs the lamp that far below the ceiling (default 0.5).
"""

import base64
import json
import math
import os
import struct
import sys

GENERATOR = "lightbake examples/make_cornell_box.py"
MM_PER_M = 1000.0  # positions are divided by this: millimetres -> metres

# ---------------------------------------------------------------------------
# Published geometry (millimetres), each quad in published vertex order.
# ---------------------------------------------------------------------------
FLOOR = [(552.8, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 559.2), (549.6, 0.0, 559.2)]
CEILING = [(556.0, 548.8, 0.0), (556.0, 548.8, 559.2), (0.0, 548.8, 559.2), (0.0, 548.8, 0.0)]
BACK_WALL = [(549.6, 0.0, 559.2), (0.0, 0.0, 559.2), (0.0, 548.8, 559.2), (556.0, 548.8, 559.2)]
RIGHT_WALL = [(0.0, 0.0, 559.2), (0.0, 0.0, 0.0), (0.0, 548.8, 0.0), (0.0, 548.8, 559.2)]  # green
LEFT_WALL = [(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (556.0, 548.8, 559.2), (556.0, 548.8, 0.0)]  # red

LIGHT_OFFSET_MM = 0.5  # the lamp hangs this far below the ceiling
LIGHT_Y = 548.8 - LIGHT_OFFSET_MM
LIGHT = [(343.0, LIGHT_Y, 227.0), (343.0, LIGHT_Y, 332.0), (213.0, LIGHT_Y, 332.0), (213.0, LIGHT_Y, 227.0)]

SHORT_BLOCK = [
    [(130.0, 165.0, 65.0), (82.0, 165.0, 225.0), (240.0, 165.0, 272.0), (290.0, 165.0, 114.0)],
    [(290.0, 0.0, 114.0), (290.0, 165.0, 114.0), (240.0, 165.0, 272.0), (240.0, 0.0, 272.0)],
    [(130.0, 0.0, 65.0), (130.0, 165.0, 65.0), (290.0, 165.0, 114.0), (290.0, 0.0, 114.0)],
    [(82.0, 0.0, 225.0), (82.0, 165.0, 225.0), (130.0, 165.0, 65.0), (130.0, 0.0, 65.0)],
    [(240.0, 0.0, 272.0), (240.0, 165.0, 272.0), (82.0, 165.0, 225.0), (82.0, 0.0, 225.0)],
]

TALL_BLOCK = [
    [(423.0, 330.0, 247.0), (265.0, 330.0, 296.0), (314.0, 330.0, 456.0), (472.0, 330.0, 406.0)],
    [(423.0, 0.0, 247.0), (423.0, 330.0, 247.0), (472.0, 330.0, 406.0), (472.0, 0.0, 406.0)],
    [(472.0, 0.0, 406.0), (472.0, 330.0, 406.0), (314.0, 330.0, 456.0), (314.0, 0.0, 456.0)],
    [(314.0, 0.0, 456.0), (314.0, 330.0, 456.0), (265.0, 330.0, 296.0), (265.0, 0.0, 296.0)],
    [(265.0, 0.0, 296.0), (265.0, 330.0, 296.0), (423.0, 330.0, 247.0), (423.0, 0.0, 247.0)],
]

CAMERA_POSITION_MM = (278.0, 273.0, -800.0)
CAMERA_YFOV_DEG = 39.3

# ---------------------------------------------------------------------------
# Materials (linear RGB).
# ---------------------------------------------------------------------------
WHITE = (0.725, 0.71, 0.68)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.091)
LIGHT_RADIANCE = (17.0, 12.0, 4.0)

# glTF constants
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963
FLOAT = 5126
UNSIGNED_SHORT = 5123


# ---------------------------------------------------------------------------
# Small vector helpers.
# ---------------------------------------------------------------------------
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def normalize(v):
    n = math.sqrt(dot(v, v))
    return (v[0] / n, v[1] / n, v[2] / n)


def centroid(points):
    n = float(len(points))
    return tuple(sum(p[i] for p in points) / n for i in range(3))


def newell_normal(quad):
    """Unit normal of a (possibly slightly non-planar) polygon; CCW -> towards viewer."""
    nx = ny = nz = 0.0
    for i, a in enumerate(quad):
        b = quad[(i + 1) % len(quad)]
        nx += (a[1] - b[1]) * (a[2] + b[2])
        ny += (a[2] - b[2]) * (a[0] + b[0])
        nz += (a[0] - b[0]) * (a[1] + b[1])
    return normalize((nx, ny, nz))


def f32(x):
    """Round a Python float to IEEE single precision."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def short_f32(x):
    """Shortest decimal that reads back as the same float32 (for accessor min/max)."""
    target = f32(x)
    for digits in range(1, 10):
        candidate = float("%.*g" % (digits, target))
        if f32(candidate) == target:
            return candidate
    return target


def check_winding(name, quad, inside_point, facing_inside):
    """Assert the quad is CCW seen from inside_point (facing_inside) or from outside."""
    toward = sub(inside_point, centroid(quad))
    d = dot(newell_normal(quad), toward)
    if (d > 0.0) != facing_inside:
        raise AssertionError("face %r of %s is wound the wrong way" % (quad, name))


# ---------------------------------------------------------------------------
# Buffer building.
# ---------------------------------------------------------------------------
class Builder:
    def __init__(self):
        self.vertex_bytes = bytearray()  # positions then normals, per primitive
        self.index_bytes = bytearray()
        self.accessors = []

    def primitive(self, quads, material):
        """Flat-shaded primitive: 4 own vertices and 2 CCW triangles per quad."""
        positions, normals, indices = [], [], []
        for quad in quads:
            n = newell_normal(quad)
            base = len(positions)
            for p in quad:
                positions.append(tuple(c / MM_PER_M for c in p))
                normals.append(n)
            indices += [base, base + 1, base + 2, base, base + 2, base + 3]

        pos_f32 = [tuple(f32(c) for c in p) for p in positions]
        pos_acc = self._vec3_accessor(positions)
        self.accessors[pos_acc]["min"] = [short_f32(min(p[i] for p in pos_f32)) for i in range(3)]
        self.accessors[pos_acc]["max"] = [short_f32(max(p[i] for p in pos_f32)) for i in range(3)]
        nrm_acc = self._vec3_accessor(normals)

        offset = len(self.index_bytes)
        self.index_bytes += struct.pack("<%dH" % len(indices), *indices)
        self.accessors.append({
            "bufferView": 1,
            "byteOffset": offset,
            "componentType": UNSIGNED_SHORT,
            "count": len(indices),
            "type": "SCALAR",
        })
        return {
            "attributes": {"POSITION": pos_acc, "NORMAL": nrm_acc},
            "indices": len(self.accessors) - 1,
            "material": material,
        }

    def _vec3_accessor(self, vectors):
        offset = len(self.vertex_bytes)
        for v in vectors:
            self.vertex_bytes += struct.pack("<3f", *v)
        self.accessors.append({
            "bufferView": 0,
            "byteOffset": offset,
            "componentType": FLOAT,
            "count": len(vectors),
            "type": "VEC3",
        })
        return len(self.accessors) - 1

    def buffer_and_views(self):
        data = bytes(self.vertex_bytes)  # 12-byte elements: already 4-aligned
        index_offset = len(data)
        data += bytes(self.index_bytes)
        data += b"\0" * (-len(data) % 4)
        views = [
            {"buffer": 0, "byteOffset": 0, "byteLength": index_offset,
             "byteStride": 12, "target": ARRAY_BUFFER, "name": "vertices"},
            {"buffer": 0, "byteOffset": index_offset, "byteLength": len(self.index_bytes),
             "target": ELEMENT_ARRAY_BUFFER, "name": "indices"},
        ]
        buffer = {
            "byteLength": len(data),
            "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode("ascii"),
        }
        return buffer, views


def material(name, rgb, emissive=None, strength=None):
    m = {
        "name": name,
        "pbrMetallicRoughness": {
            "baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        },
    }
    if emissive is not None:
        m["emissiveFactor"] = list(emissive)
        m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}
    return m


def build(outward_walls=False, light_gap_mm=LIGHT_OFFSET_MM):
    global LIGHT
    light_y = 548.8 - light_gap_mm
    LIGHT = [(x, light_y, z) for (x, _, z) in LIGHT]
    box_centre = centroid(FLOOR + CEILING)
    for name, quad in [("floor", FLOOR), ("ceiling", CEILING), ("back wall", BACK_WALL),
                       ("right wall", RIGHT_WALL), ("left wall", LEFT_WALL), ("light", LIGHT)]:
        check_winding(name, quad, box_centre, facing_inside=True)
    for name, block in [("short block", SHORT_BLOCK), ("tall block", TALL_BLOCK)]:
        block_centre = centroid([p for quad in block for p in quad])
        for quad in block:
            check_winding(name, quad, block_centre, facing_inside=False)
    assert newell_normal(LIGHT)[1] < -0.999, "light must face down"

    strength = max(LIGHT_RADIANCE)
    emissive = tuple(c / strength for c in LIGHT_RADIANCE)
    materials = [
        material("white", WHITE),
        material("red", RED),
        material("green", GREEN),
        # The lamp's diffuse reflectance hardly matters; use the wall white.
        material("light", WHITE, emissive, strength),
    ]
    WHITE_M, RED_M, GREEN_M, LIGHT_M = range(4)

    b = Builder()
    if outward_walls:
        # The back, red and green walls wound to face out, with double-sided materials.
        for m in (RED_M, GREEN_M):
            materials[m]["doubleSided"] = True
        two_sided_white = dict(material("white (double-sided)", WHITE), doubleSided=True)
        materials.append(two_sided_white)
        walls = [
            b.primitive([FLOOR, CEILING], WHITE_M),
            b.primitive([list(reversed(BACK_WALL))], len(materials) - 1),
            b.primitive([list(reversed(LEFT_WALL))], RED_M),
            b.primitive([list(reversed(RIGHT_WALL))], GREEN_M),
        ]
    else:
        walls = [
            b.primitive([FLOOR, CEILING, BACK_WALL], WHITE_M),
            b.primitive([LEFT_WALL], RED_M),
            b.primitive([RIGHT_WALL], GREEN_M),
        ]
    meshes = [
        {"name": "walls", "primitives": walls},
        {"name": "short_block", "primitives": [b.primitive(SHORT_BLOCK, WHITE_M)]},
        {"name": "tall_block", "primitives": [b.primitive(TALL_BLOCK, WHITE_M)]},
        {"name": "light", "primitives": [b.primitive([LIGHT], LIGHT_M)]},
    ]
    buffer, views = b.buffer_and_views()

    # glTF cameras look down their local -Z; the published camera looks down
    # world +Z, so turn the camera node 180 degrees about +Y (quaternion xyzw).
    cameras = [{
        "name": "camera",
        "type": "perspective",
        "perspective": {
            "aspectRatio": 1.0,
            "yfov": math.radians(CAMERA_YFOV_DEG),
            "znear": 0.01,
            "zfar": 100.0,
        },
    }]
    nodes = [
        {"name": "walls", "mesh": 0},
        {"name": "short_block", "mesh": 1},
        {"name": "tall_block", "mesh": 2},
        {"name": "light", "mesh": 3},
        {"name": "camera", "camera": 0,
         "translation": [c / MM_PER_M for c in CAMERA_POSITION_MM],
         "rotation": [0.0, 1.0, 0.0, 0.0]},
    ]

    return {
        "asset": {"version": "2.0", "generator": GENERATOR},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"name": "cornell_box", "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "cameras": cameras,
        "meshes": meshes,
        "materials": materials,
        "accessors": b.accessors,
        "bufferViews": views,
        "buffers": [buffer],
    }


# ---------------------------------------------------------------------------
# JSON output: 2-space indent, lists of numbers kept on one line.
# ---------------------------------------------------------------------------
def to_json(value, indent=0):
    pad = "  " * indent
    inner = "  " * (indent + 1)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = ["%s%s: %s" % (inner, json.dumps(k), to_json(v, indent + 1)) for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list):
        if all(isinstance(v, (int, float, str)) for v in value):
            return "[" + ", ".join(json.dumps(v) for v in value) + "]"
        items = [inner + to_json(v, indent + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(value)


def main(argv):
    import argparse

    parser = argparse.ArgumentParser(description="Write the Cornell box as glTF 2.0.")
    parser.add_argument("output", nargs="?")
    parser.add_argument("--outward-walls", action="store_true")
    parser.add_argument("--light-gap-mm", type=float, default=LIGHT_OFFSET_MM)
    args = parser.parse_args(argv[1:])
    here = os.path.dirname(os.path.abspath(__file__))
    out = args.output or os.path.join(here, "cornell_box.gltf")
    text = to_json(build(args.outward_walls, args.light_gap_mm)) + "\n"
    with open(out, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    print("wrote %s (%d bytes)" % (out, len(text.encode("utf-8"))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
