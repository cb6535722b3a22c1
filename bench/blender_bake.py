# Runs inside Blender (blender -b --factory-startup --python bench/blender_bake.py -- ARGS):
# imports an OBJ + MTL, gives every material a plain Lambert (Diffuse BSDF, base colour = Kd) plus
# its Ke as emission, single-sided (back faces black and not emitting, as lightbake treats an
# OBJ's faces), so both tools light the same scene; adds a second UV map by Smart UV
# Project, sizes a square image so that about TEXELS texel centres are covered, and Cycles-bakes
# the DIFFUSE pass with direct + indirect light and no colour (irradiance / pi, lightbake's
# texel unit) on the CPU. Then reads the baked image bilinearly at fixed points.
#
# args: OBJ POINTS.txt OUT.json SAMPLES TEXELS THREADS BOUNCES [MARGIN_PX]
#   POINTS.txt: "x y z ..." per line in the OBJ's coordinates (bake_error_bench points)
# Writes OUT.json: timings, image size, covered texels, and the value at every point.
import json
import math
import sys
import time

import bpy
import mathutils
from mathutils.bvhtree import BVHTree
from mathutils.interpolate import poly_3d_calc

argv = sys.argv[sys.argv.index("--") + 1:]
obj_path, points_path, out_path = argv[0], argv[1], argv[2]
samples, texels_target, threads, bounces = int(argv[3]), int(argv[4]), int(argv[5]), int(argv[6])
margin_px = int(argv[7]) if len(argv) > 7 else 2
started = time.perf_counter()
log = lambda msg: print(f"[blender_bake] {msg}", flush=True)


def read_mtl(path):
    mats, cur = {}, None
    for line in open(path):
        f = line.split("#")[0].split()
        if not f:
            continue
        if f[0] == "newmtl":
            cur = mats.setdefault(f[1], {"Kd": (0.8, 0.8, 0.8), "Ke": (0.0, 0.0, 0.0)})
        elif cur is not None and f[0] in ("Kd", "Ke"):
            cur[f[0]] = tuple(float(x) for x in f[1:4])
    return mats


import os
mtl = {}
for line in open(obj_path):
    if line.startswith("mtllib"):
        mtl.update(read_mtl(os.path.join(os.path.dirname(obj_path), line.split(None, 1)[1].strip())))

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=obj_path)  # Blender 3.x importer: forward -Z, up Y (defaults)
meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
bpy.ops.object.select_all(action="DESELECT")
for o in meshes:
    o.select_set(True)
bpy.context.view_layer.objects.active = meshes[0]
if len(meshes) > 1:
    bpy.ops.object.join()
obj = bpy.context.view_layer.objects.active
bpy.ops.object.transform_apply(location=True, rotation=True, scale=True)
mesh = obj.data

# Materials: Lambert with Kd, plus emission Ke (radiance, strength 1), as lightbake reads the MTL.
for slot in obj.material_slots:
    m = slot.material
    key = m.name.split(".")[0]
    spec = mtl.get(key) or mtl.get(m.name) or {"Kd": (0.8, 0.8, 0.8), "Ke": (0, 0, 0)}
    m.use_nodes = True
    nt = m.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (*spec["Kd"], 1.0)
    diffuse.inputs["Roughness"].default_value = 0.0
    shader = diffuse.outputs["BSDF"]
    if any(c > 0 for c in spec["Ke"]):
        emission = nt.nodes.new("ShaderNodeEmission")
        emission.inputs["Color"].default_value = (*spec["Ke"], 1.0)
        emission.inputs["Strength"].default_value = 1.0
        add = nt.nodes.new("ShaderNodeAddShader")
        nt.links.new(diffuse.outputs["BSDF"], add.inputs[0])
        nt.links.new(emission.outputs["Emission"], add.inputs[1])
        shader = add.outputs["Shader"]
    # Single-sided, as lightbake reads an OBJ: a back face neither reflects nor emits (black).
    geometry = nt.nodes.new("ShaderNodeNewGeometry")
    black = nt.nodes.new("ShaderNodeBsdfDiffuse")
    black.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(geometry.outputs["Backfacing"], mix.inputs["Fac"])
    nt.links.new(shader, mix.inputs[1])
    nt.links.new(black.outputs["BSDF"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    log(f"material {m.name}: Kd {spec['Kd']} Ke {spec['Ke']}")

# Second UV map: Smart UV Project (uniform density: every island at the same scale).
uv_layer = mesh.uv_layers.new(name="lightmap")
mesh.uv_layers.active = uv_layer
bpy.ops.object.mode_set(mode="EDIT")
bpy.ops.mesh.select_all(action="SELECT")
bpy.ops.uv.smart_project(angle_limit=math.radians(66.0), island_margin=0.01, area_weight=0.0,
                         correct_aspect=True, scale_to_bounds=False)
bpy.ops.object.mode_set(mode="OBJECT")
uv_layer = mesh.uv_layers["lightmap"]


def uv_area():
    a = 0.0
    for poly in mesh.polygons:
        uvs = [uv_layer.data[li].uv for li in poly.loop_indices]
        for k in range(1, len(uvs) - 1):
            e1, e2 = uvs[k] - uvs[0], uvs[k + 1] - uvs[0]
            a += abs(e1.x * e2.y - e1.y * e2.x) / 2.0
    return a


area = uv_area()
resolution = max(16, int(round(math.sqrt(texels_target / area))))
log(f"UV area {area:.4f} of the unit square: {resolution} x {resolution} image")

image_nodes = []
for slot in obj.material_slots:
    nt = slot.material.node_tree
    node = nt.nodes.new("ShaderNodeTexImage")
    node.interpolation = "Linear"
    nt.nodes.active = node
    node.select = True
    image_nodes.append(node)


def new_image(res):
    img = bpy.data.images.new(f"lightmap{res}", res, res, alpha=True, float_buffer=True)
    for node in image_nodes:
        node.image = img
    return img


image = new_image(resolution)

scene = bpy.context.scene
scene.render.engine = "CYCLES"
cy = scene.cycles
cy.device = "CPU"
cy.use_adaptive_sampling = False
cy.use_denoising = False
cy.max_bounces = bounces
cy.diffuse_bounces = bounces
cy.glossy_bounces = 0
cy.transmission_bounces = 0
cy.volume_bounces = 0
cy.transparent_max_bounces = 0
cy.sample_clamp_direct = 0.0
cy.sample_clamp_indirect = 0.0
cy.light_sampling_threshold = 0.0
cy.caustics_reflective = False
cy.caustics_refractive = False
scene.render.threads_mode = "FIXED"
scene.render.threads = threads
scene.world = bpy.data.worlds.new("black")
scene.world.use_nodes = True
scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
bake = scene.render.bake
bake.use_pass_direct = True
bake.use_pass_indirect = True
bake.use_pass_color = False
bake.target = "IMAGE_TEXTURES"
bpy.context.view_layer.objects.active = obj
obj.select_set(True)


import resource


def cpu_seconds():
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime


def run_bake(n, margin):
    cy.samples = n
    image.pixels.foreach_set([0.0] * (resolution * resolution * 4))
    t, c = time.perf_counter(), cpu_seconds()
    bpy.ops.object.bake(type="DIFFUSE", pass_filter={"DIRECT", "INDIRECT"}, margin=margin,
                        margin_type="EXTEND", use_clear=False, target="IMAGE_TEXTURES")
    return time.perf_counter() - t, cpu_seconds() - c


def count_covered():
    # A 1-sample bake without margin writes alpha 1 exactly where texel centres lie in a face.
    run_bake(1, 0)
    px = [0.0] * (resolution * resolution * 4)
    image.pixels.foreach_get(px)
    return sum(1 for i in range(3, len(px), 4) if px[i] > 0.0)


covered = count_covered()
log(f"{covered} covered texels at {resolution} x {resolution}")
# One correction of the resolution towards the target count.
if abs(covered - texels_target) > 0.01 * texels_target:
    resolution = int(round(resolution * math.sqrt(texels_target / covered)))
    image = new_image(resolution)
    covered = count_covered()
    log(f"{covered} covered texels at {resolution} x {resolution}")

seconds, cpu = run_bake(samples, margin_px)
log(f"Cycles bake, {samples} samples, {threads} threads: {seconds:.2f} s ({cpu:.2f} CPU s)")
px = [0.0] * (resolution * resolution * 4)
image.pixels.foreach_get(px)

# Fixed points: OBJ coordinates to Blender's (the importer turns -Z forward, Y up into
# Blender's Z up: (x, y, z) -> (x, -z, y)); checked by the distance to the nearest face.
verts = [obj.matrix_world @ v.co for v in mesh.vertices]
bvh = BVHTree.FromPolygons(verts, [list(p.vertices) for p in mesh.polygons])
points = []
for line in open(points_path):
    if line.startswith("#") or not line.strip():
        continue
    f = [float(x) for x in line.split()[:3]]
    points.append(f)
maps = {"x,-z,y": lambda p: mathutils.Vector((p[0], -p[2], p[1])),
        "x,y,z": lambda p: mathutils.Vector((p[0], p[1], p[2]))}
best = None
for name, f in maps.items():
    d = [bvh.find_nearest(f(p))[3] for p in points[:200]]
    mean = sum(d) / len(d)
    if best is None or mean < best[1]:
        best = (name, mean, f)
log(f"point mapping {best[0]}: mean distance {best[1]:.2e}")


def texel(x, y, c):
    x = min(max(x, 0), resolution - 1)
    y = min(max(y, 0), resolution - 1)
    return px[(y * resolution + x) * 4 + c]


values, distances = [], []
for p in points:
    q = best[2](p)
    loc, normal, index, dist = bvh.find_nearest(q)
    poly = mesh.polygons[index]
    w = poly_3d_calc([verts[v] for v in poly.vertices], loc)
    uv = sum((uv_layer.data[li].uv * wi for li, wi in zip(poly.loop_indices, w)),
             mathutils.Vector((0.0, 0.0)))
    fx, fy = uv.x * resolution - 0.5, uv.y * resolution - 0.5  # rows from the bottom, as Blender
    x0, y0 = math.floor(fx), math.floor(fy)
    tx, ty = fx - x0, fy - y0
    rgb = []
    for c in range(3):
        a = texel(x0, y0, c) * (1 - tx) + texel(x0 + 1, y0, c) * tx
        b = texel(x0, y0 + 1, c) * (1 - tx) + texel(x0 + 1, y0 + 1, c) * tx
        rgb.append(a * (1 - ty) + b * ty)
    values.append(rgb)
    distances.append(dist)

json.dump({"blender": bpy.app.version_string, "samples": samples, "threads": threads,
           "bounces": bounces, "resolution": resolution, "uvArea": area,
           "coveredTexels": covered, "bakeSeconds": seconds, "bakeCpuSeconds": cpu, "marginPx": margin_px,
           "pointMapping": best[0], "maxPointDistance": max(distances),
           "scriptSeconds": time.perf_counter() - started, "values": values},
          open(out_path, "w"))
log(f"wrote {out_path}")
