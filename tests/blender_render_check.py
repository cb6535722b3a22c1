# Run by tests/blender_import_test.sh inside Blender: imports a lightbake .glb through
# tools/blender/lightbake_gltf.py, checks how each material was wired, renders the file's camera
# with Cycles and compares the picture with `lightbake render`'s EXR of the same camera and size.
#   blender -b --factory-startup --python tests/blender_render_check.py -- \
#       REPO FILE.glb LIGHTBAKE_RENDER.exr WIDTH HEIGHT ENCODING
import os
import sys

import bpy

repo, glb, reference, width, height, encoding = sys.argv[sys.argv.index("--") + 1 :]
width, height = int(width), int(height)
sys.path.insert(0, os.path.join(repo, "tools", "blender"))
import lightbake_gltf  # noqa: E402

failures = []


def check(condition, what):
    if not condition:
        failures.append(what)


bpy.ops.wm.read_factory_settings(use_empty=True)
report = lightbake_gltf.import_lightbake_gltf(glb)
check(not report.errors, "import errors: %s" % report.errors)
check(len(report.materials) > 0, "no material got a light map")
for name, image, enc, scale in report.materials:
    check(enc == encoding, "material %s: encoding %s, expected %s" % (name, enc, encoding))
    mat = bpy.data.materials[name]
    nodes = mat.node_tree.nodes
    tex = [n for n in nodes if n.type == "TEX_IMAGE" and n.label == "light map"]
    check(len(tex) == 1, "material %s: %d light-map image nodes" % (name, len(tex)))
    uv = [n for n in nodes if n.type == "UVMAP"]
    check(any(u.uv_map == "UVMap.001" for u in uv), "material %s: no UV map node for TEXCOORD_1" % name)
    out = next(n for n in nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output)
    check(out.inputs["Surface"].is_linked, "material %s: nothing drives the output" % name)
    space = bpy.data.images[image].colorspace_settings.name
    check(space == ("sRGB" if enc == "srgb" else "Non-Color"), "material %s: image colour space %s" % (name, space))
lights = [o for o in bpy.data.objects if o.type == "LIGHT"]
check(all(o.hide_render for o in lights), "a baked light still renders")

scene = bpy.context.scene
cameras = [o for o in scene.objects if o.type == "CAMERA"]
check(len(cameras) > 0, "the file's camera was not imported")
if cameras:
    scene.camera = sorted(cameras, key=lambda o: o.name)[0]
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 64
scene.cycles.use_denoising = False
scene.cycles.max_bounces = 0  # emission only: the light map is the light
scene.cycles.pixel_filter_type = "BOX"  # as lightbake render: a box over the pixel
scene.cycles.filter_width = 1.0
scene.cycles.seed = 1
scene.render.resolution_x, scene.render.resolution_y = width, height
scene.render.resolution_percentage = 100
scene.render.film_transparent = True
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.image_settings.color_depth = "32"
scene.view_settings.view_transform = "Standard"
out_path = os.path.splitext(glb)[0] + "_blender.exr"
scene.render.filepath = out_path
bpy.ops.render.render(write_still=True)


def luminance(path):
    import numpy

    image = bpy.data.images.load(path)
    image.colorspace_settings.name = "Non-Color"
    w, h = image.size
    rgba = numpy.array(image.pixels[:]).reshape(h, w, 4)
    return rgba[:, :, :3] @ numpy.array([0.2126, 0.7152, 0.0722])


blender, ours = luminance(out_path), luminance(reference)
check(blender.shape == ours.shape, "sizes differ: Blender %s, lightbake %s" % (blender.shape, ours.shape))
if blender.shape == ours.shape:
    # The emitter's pixels (radiance 17, where the lit walls reach about 0.5) are left out: its
    # edge pixels would weigh the mean with how each renderer's samples cover that edge, not with
    # the light map. The rest: per-pixel relative error over the lit pixels; its tail is the
    # boxes' edges, where one pixel holds two surfaces and the samplers' patterns differ.
    lit = (ours > 0.02 * ours.mean()) & (ours < 1.0) & (blender < 1.0)
    ratio = blender[lit].mean() / ours[lit].mean()
    relative = abs(blender[lit] - ours[lit]) / ours[lit]
    import numpy

    print(
        "blender-check: %s: mean luminance ratio (Blender / lightbake, emitter masked) %.4f; per-pixel relative "
        "error median %.4f, 95th percentile %.4f, RMSE %.4f over %d pixels"
        % (encoding, ratio, numpy.median(relative), numpy.percentile(relative, 95),
           numpy.sqrt(numpy.mean(relative**2)), lit.sum())
    )
    check(abs(ratio - 1.0) <= 0.02, "mean luminance ratio %.4f is not within 2%%" % ratio)
    check(numpy.median(relative) <= 0.01, "median per-pixel relative error above 1%")
for failure in failures:
    print("blender-check: FAILED: %s" % failure)
sys.exit(1 if failures else 0)
