# lightbake's light maps in Blender: a glTF importer extension that wires each material's
# MOZ_lightmap (the page image at TEXCOORD_1) into its node tree, so that a lightbake .glb shows
# its baked light in Blender as it does in a real-time engine.
#
# Two ways to use it:
# - As an add-on: Edit > Preferences > Add-ons > Install..., pick this file, enable "Import-Export:
#   lightbake light maps". From then on File > Import > glTF 2.0 applies the light maps (the
#   importer's "lightbake light maps" panel sets the options).
# - From the command line, without installing anything:
#     blender --python tools/blender/lightbake_gltf.py -- FILE.glb [--mode baked|attach]
#             [--keep-lights] [--save OUT.blend]
#
# What a material becomes (mode "baked", the default): an Emission shader whose colour is the
# base colour (factor x texture, as the importer wired it) x the decoded light map x its scale,
# plus the material's own emission, behind the same alpha as before. Emission of strength 1
# shows its colour as radiance, so Cycles or EEVEE draw albedo x E/pi + emission: what lightbake's
# `render` and three.js show. The importer's Principled BSDF stays in the tree, unconnected, to
# switch back to. Mode "attach" only adds the light-map nodes (UV map, image, decode), framed and
# labelled, and leaves the Principled BSDF as the output: for re-lighting or re-export.
#
# The decode follows extras.lightbake.lightmapEncoding (include/lightbake/lightmap_encoding.h):
#   linear: t = c                      (image read as Non-Color)
#   srgb:   t = sRGB-decode(c)         (image read as sRGB)
#   rgbm:   t = c_rgb x a x rgbmRange  (Non-Color, alpha channel-packed, not premultiplied)
# and E/pi = t x lightmapScale (MOZ_lightmap's intensity is that scale x pi).
#
# Every KHR_lights_punctual light in a lightbake file was baked into its light maps, so the
# "baked" mode hides the imported lights from render and viewport (--keep-lights keeps them): they
# would add their light a second time.
#
# Debian 12's Blender 3.4 importer calls numpy.bool, which Debian's numpy 1.24 no longer has; this
# file puts the alias back (numpy.bool = numpy.bool_) before any import runs.

bl_info = {
    "name": "lightbake light maps",
    "author": "lightbake",
    "version": (1, 0, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > glTF 2.0",
    "description": "Wires lightbake's MOZ_lightmap light maps (TEXCOORD_1) into imported materials",
    "category": "Import-Export",
}

import sys

import bpy

try:
    import numpy

    import warnings

    with warnings.catch_warnings():  # numpy 1.24 warns on the look-up itself
        warnings.simplefilter("ignore")
        if not hasattr(numpy, "bool"):
            numpy.bool = numpy.bool_
except ImportError:  # the importer itself will say that numpy is missing
    pass

MODES = (
    ("BAKED", "Baked look", "Show albedo x light map + emission (the real-time look)"),
    ("ATTACH", "Attach only", "Add the light-map nodes, keep the Principled BSDF as the output"),
)


class LightbakeImportSettings(bpy.types.PropertyGroup):
    enabled: bpy.props.BoolProperty(name="Apply light maps", default=True)
    mode: bpy.props.EnumProperty(name="Mode", items=MODES, default="BAKED")
    keep_lights: bpy.props.BoolProperty(
        name="Keep baked lights",
        description="Keep the glTF lights visible (they were baked into the light maps)",
        default=False,
    )


def _settings():
    scene = bpy.context.scene
    return getattr(scene, "lightbake_import", None)


def uv_map_name(tex_coord):
    # The importer's names for TEXCOORD_n (gltf2_blender_mesh.py).
    return "UVMap" if tex_coord == 0 else "UVMap.%03d" % tex_coord


def _colour_source(nodes, links, socket, location):
    """An output socket that carries what `socket` receives (its link, or an RGB node)."""
    if socket.is_linked:
        return socket.links[0].from_socket
    rgb = nodes.new("ShaderNodeRGB")
    rgb.location = location
    value = socket.default_value
    rgb.outputs[0].default_value = (value[0], value[1], value[2], 1.0)
    return rgb.outputs[0]


class Report:
    """What the extension did, for the command line's summary and for tests."""

    def __init__(self):
        self.materials = []  # (material name, image name, encoding, scale)
        self.hidden_lights = []
        self.errors = []


REPORT = Report()


def _lightmap_image(gltf, texture_index):
    from io_scene_gltf2.blender.imp.gltf2_blender_image import BlenderImage

    texture = gltf.data.textures[texture_index]
    source = texture.source
    if source is None:
        raise ValueError("MOZ_lightmap texture %d has no image source" % texture_index)
    BlenderImage.create(gltf, source)
    name = gltf.data.images[source].blender_image_name
    if name is None:
        raise ValueError("the light-map image %d could not be read" % source)
    return bpy.data.images[name]


def wire_lightmap(mat, extension, extras, image, mode):
    """Adds the light-map nodes to `mat` and, in mode BAKED, makes them its output."""
    encoding = extras.get("lightmapEncoding", "linear")
    scale = float(extras.get("lightmapScale", float(extension.get("intensity", 1.0)) / 3.141592653589793))
    rgbm_range = float(extras.get("lightmapRgbmRange", 16.0))
    if encoding not in ("linear", "srgb", "rgbm"):
        raise ValueError("unknown extras.lightbake.lightmapEncoding '%s'" % encoding)
    image.colorspace_settings.name = "sRGB" if encoding == "srgb" else "Non-Color"
    if encoding == "rgbm":
        image.alpha_mode = "CHANNEL_PACKED"

    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    frame = nodes.new("NodeFrame")
    frame.label = "lightbake light map (%s, E/pi = t x %.6g)" % (encoding, scale)
    x0, y0 = -900.0, -700.0

    uv = nodes.new("ShaderNodeUVMap")
    uv.uv_map = uv_map_name(int(extension.get("texCoord", 0)))
    uv.location = (x0, y0)
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = "Linear"  # the light map's sampler: bilinear, no mips
    tex.extension = "EXTEND"
    tex.location = (x0 + 200, y0)
    tex.label = "light map"
    links.new(uv.outputs["UV"], tex.inputs["Vector"])
    decoded = tex.outputs["Color"]
    for node in (uv, tex):
        node.parent = frame
    if encoding == "rgbm":
        times_alpha = nodes.new("ShaderNodeVectorMath")
        times_alpha.operation = "SCALE"
        times_alpha.location = (x0 + 500, y0)
        times_alpha.label = "rgb x alpha"
        links.new(tex.outputs["Color"], times_alpha.inputs[0])
        alpha_times_range = nodes.new("ShaderNodeMath")
        alpha_times_range.operation = "MULTIPLY"
        alpha_times_range.inputs[1].default_value = rgbm_range
        alpha_times_range.location = (x0 + 500, y0 - 180)
        links.new(tex.outputs["Alpha"], alpha_times_range.inputs[0])
        links.new(alpha_times_range.outputs[0], times_alpha.inputs["Scale"])
        decoded = times_alpha.outputs["Vector"]
        for node in (times_alpha, alpha_times_range):
            node.parent = frame
    if mode != "BAKED":
        return

    principled = next((n for n in nodes if n.type == "BSDF_PRINCIPLED"), None)
    output = next((n for n in nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output), None)
    if output is None:
        output = nodes.new("ShaderNodeOutputMaterial")
    base = None
    if principled is not None:
        base = _colour_source(nodes, links, principled.inputs["Base Color"], (x0 + 500, y0 + 300))
    albedo_times_light = nodes.new("ShaderNodeVectorMath")
    albedo_times_light.operation = "MULTIPLY"
    albedo_times_light.location = (x0 + 750, y0 + 150)
    albedo_times_light.label = "albedo x light map"
    links.new(decoded, albedo_times_light.inputs[0])
    if base is not None:
        links.new(base, albedo_times_light.inputs[1])
    else:
        albedo_times_light.inputs[1].default_value = (1.0, 1.0, 1.0)
    lit = nodes.new("ShaderNodeEmission")
    lit.location = (x0 + 950, y0 + 150)
    lit.label = "baked light"
    lit.inputs["Strength"].default_value = scale
    links.new(albedo_times_light.outputs["Vector"], lit.inputs["Color"])
    shader = lit.outputs["Emission"]
    if principled is not None:
        strength = principled.inputs["Emission Strength"]
        colour = principled.inputs["Emission"]
        glows = colour.is_linked or (strength.default_value > 0 and any(colour.default_value[:3]))
        if glows:
            own = nodes.new("ShaderNodeEmission")
            own.location = (x0 + 950, y0 - 50)
            own.label = "material's emission"
            links.new(_colour_source(nodes, links, colour, (x0 + 750, y0 - 50)), own.inputs["Color"])
            if strength.is_linked:
                links.new(strength.links[0].from_socket, own.inputs["Strength"])
            else:
                own.inputs["Strength"].default_value = strength.default_value
            add = nodes.new("ShaderNodeAddShader")
            add.location = (x0 + 1150, y0 + 100)
            links.new(shader, add.inputs[0])
            links.new(own.outputs["Emission"], add.inputs[1])
            shader = add.outputs["Shader"]
        alpha = principled.inputs["Alpha"]
        if alpha.is_linked or alpha.default_value < 1.0:
            clear = nodes.new("ShaderNodeBsdfTransparent")
            clear.location = (x0 + 1150, y0 - 100)
            mix = nodes.new("ShaderNodeMixShader")
            mix.location = (x0 + 1350, y0 + 100)
            if alpha.is_linked:
                links.new(alpha.links[0].from_socket, mix.inputs["Fac"])
            else:
                mix.inputs["Fac"].default_value = alpha.default_value
            links.new(clear.outputs["BSDF"], mix.inputs[1])
            links.new(shader, mix.inputs[2])
            shader = mix.outputs["Shader"]
    for link in list(output.inputs["Surface"].links):
        links.remove(link)
    links.new(shader, output.inputs["Surface"])


class glTF2ImportUserExtension:
    """Found by Blender's glTF importer on any enabled add-on module (and on this file when it
    runs as a script, which registers itself the same way)."""

    def __init__(self):
        settings = _settings()
        self.enabled = settings.enabled if settings else True
        self.mode = settings.mode if settings else "BAKED"
        self.keep_lights = settings.keep_lights if settings else False

    def gather_import_material_after_hook(self, pymaterial, vertex_color, mat, gltf):
        if not self.enabled:
            return
        extension = (pymaterial.extensions or {}).get("MOZ_lightmap")
        if extension is None:
            return
        extras = ((pymaterial.extras or {}).get("lightbake")) or {}
        try:
            image = _lightmap_image(gltf, int(extension["index"]))
            wire_lightmap(mat, extension, extras, image, self.mode)
            REPORT.materials.append(
                (mat.name, image.name, extras.get("lightmapEncoding", "linear"), extras.get("lightmapScale"))
            )
        except Exception as error:  # the importer only prints a hook's exception; keep it
            REPORT.errors.append("material '%s': %s" % (mat.name, error))
            print("lightbake: material '%s': %s" % (mat.name, error), file=sys.stderr)

    def gather_import_light_after_hook(self, vnode, obj, light, gltf):
        if not self.enabled or self.keep_lights or self.mode != "BAKED":
            return
        obj.hide_render = True
        obj.hide_viewport = True
        REPORT.hidden_lights.append(obj.name)


class LIGHTBAKE_PT_import(bpy.types.Panel):
    bl_space_type = "FILE_BROWSER"
    bl_region_type = "TOOL_PROPS"
    bl_label = "lightbake light maps"
    bl_parent_id = "GLTF_PT_import_user_extensions"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        operator = context.space_data.active_operator
        return operator is not None and operator.bl_idname == "IMPORT_SCENE_OT_gltf"

    def draw(self, context):
        settings = context.scene.lightbake_import
        self.layout.prop(settings, "enabled")
        self.layout.prop(settings, "mode")
        self.layout.prop(settings, "keep_lights")


def register_panel():
    # The importer calls this for every add-on with an import extension when its dialog opens.
    try:
        bpy.utils.register_class(LIGHTBAKE_PT_import)
    except Exception:
        pass
    return unregister_panel


def unregister_panel():
    try:
        bpy.utils.unregister_class(LIGHTBAKE_PT_import)
    except Exception:
        pass


def register():
    bpy.utils.register_class(LightbakeImportSettings)
    bpy.types.Scene.lightbake_import = bpy.props.PointerProperty(type=LightbakeImportSettings)


def unregister():
    unregister_panel()
    del bpy.types.Scene.lightbake_import
    bpy.utils.unregister_class(LightbakeImportSettings)


def import_lightbake_gltf(path, mode="BAKED", keep_lights=False):
    """Imports `path` with the glTF importer and this extension (enabled for the call as an
    add-on would be); returns the Report of what it wired. For scripts and tests."""
    # The importer looks its extensions up by add-on name in sys.modules.
    module_name = "lightbake_gltf"
    sys.modules.setdefault(module_name, sys.modules[__name__])
    if module_name not in bpy.context.preferences.addons:
        bpy.context.preferences.addons.new().module = module_name
    if not hasattr(bpy.types.Scene, "lightbake_import"):
        register()
    settings = bpy.context.scene.lightbake_import
    settings.enabled = True
    settings.mode = mode
    settings.keep_lights = keep_lights
    global REPORT
    REPORT = Report()
    import os

    if not os.path.isfile(path):
        REPORT.errors.append("no such file")
        return REPORT
    try:
        result = bpy.ops.import_scene.gltf(filepath=path)
    except RuntimeError as error:  # the importer's own report (a broken file, a missing one)
        result = {"CANCELLED"}
        REPORT.errors.append(str(error).strip())
    if "FINISHED" not in result and not REPORT.errors:
        REPORT.errors.append("the glTF importer failed")
    return REPORT


def _command_line(argv):
    import argparse

    parser = argparse.ArgumentParser(prog="blender --python lightbake_gltf.py --")
    parser.add_argument("file", help="a lightbake .glb or .gltf")
    parser.add_argument("--mode", choices=["baked", "attach"], default="baked")
    parser.add_argument("--keep-lights", action="store_true")
    parser.add_argument("--save", help="write the imported scene to this .blend")
    parser.add_argument("--clear", action="store_true", help="start from an empty scene")
    args = parser.parse_args(argv)
    if args.clear:
        bpy.ops.wm.read_factory_settings(use_empty=True)
    report = import_lightbake_gltf(args.file, args.mode.upper(), args.keep_lights)
    for name, image, encoding, scale in report.materials:
        print("lightbake: material '%s': light map '%s' (%s, scale %s)" % (name, image, encoding, scale))
    for name in report.hidden_lights:
        print("lightbake: light '%s' hidden (baked into the light maps)" % name)
    if not report.materials and not report.errors:
        print("lightbake: %s: no material has a light map (MOZ_lightmap); was it baked?" % args.file)
    for error in report.errors:
        print("lightbake: %s: %s" % (args.file, error), file=sys.stderr)
    if report.errors:
        return 1
    if args.save:
        bpy.ops.wm.save_as_mainfile(filepath=args.save)
    return 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    if argv:
        code = _command_line(argv)
        if bpy.app.background:
            sys.exit(code)
    else:
        register()
