"""Renders a glTF scene with Blender Cycles, direct light only, for the validation.

  blender -b --factory-startup -P bench/validation/cycles_render.py -- \
      --scene S.glb --out OUT.exr --eye X,Y,Z --target X,Y,Z [--up X,Y,Z] --fov DEG \
      --size WxH --samples N [--brdf principled|diffuse] [--threads N] [--dump-materials]

Writes a multilayer EXR with the linear Combined pass (alpha = coverage, film transparent) and
the Emit pass (emitters seen directly), and prints "CYCLES_SECONDS <render time>".
Coordinates on the command line are glTF's (+Y up); the importer turns glTF's +Y up into
Blender's +Z up as (x, y, z) -> (x, -z, y), and so does this script for the camera.
Emitters are made one-sided (front face only), as arealight's are: the emission strength of
every material is multiplied by (1 - Backfacing).
"""

import argparse
import math
import sys
import time

import bmesh
import bpy
import numpy
from mathutils import Matrix, Vector

# Debian's Blender 3.4 glTF importer still uses numpy.bool, which numpy 1.24 removed.
if "bool" not in numpy.__dict__:
    numpy.bool = bool


def parse():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="cycles_render.py")
    p.add_argument("--scene", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--eye", required=True)
    p.add_argument("--target", required=True)
    p.add_argument("--up", default="0,1,0")
    p.add_argument("--fov", type=float, default=45.0)
    p.add_argument("--size", default="256x256")
    p.add_argument("--samples", type=int, default=1024)
    p.add_argument("--brdf", choices=("principled", "diffuse"), default="principled")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--dump-materials", action="store_true")
    p.add_argument("--subdivide-textured-emitters", type=int, default=0, metavar="CUTS",
                   help="split every edge of meshes with textured emission CUTS times (planar, "
                        "uv interpolated: the same emitter in smaller triangles)")
    p.add_argument("--no-light-sampling", action="store_true",
                   help="emitters are found by BSDF sampling only (no next-event estimation): "
                        "a diagnostic of Cycles' own light sampling")
    return p.parse_args(argv)


def gltf_to_blender(v):
    x, y, z = (float(c) for c in v.split(","))
    return Vector((x, -z, y))


def socket(node, *names):
    for n in names:
        if n in node.inputs:
            return node.inputs[n]
    return None


def one_sided_emission(mat, brdf):
    nt = mat.node_tree
    out = next((n for n in nt.nodes if n.type == "OUTPUT_MATERIAL" and n.is_active_output), None)
    bsdf = next((n for n in nt.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if out is None or bsdf is None:
        print("WARNING: material %s has no Principled BSDF; left as is" % mat.name)
        return
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    front = nt.nodes.new("ShaderNodeMath")
    front.operation = "SUBTRACT"
    front.inputs[0].default_value = 1.0
    nt.links.new(geo.outputs["Backfacing"], front.inputs[1])
    strength = socket(bsdf, "Emission Strength")
    scaled = nt.nodes.new("ShaderNodeMath")
    scaled.operation = "MULTIPLY"
    if strength.is_linked:
        nt.links.new(strength.links[0].from_socket, scaled.inputs[0])
    else:
        scaled.inputs[0].default_value = strength.default_value
    nt.links.new(front.outputs[0], scaled.inputs[1])
    if brdf == "principled":
        nt.links.new(scaled.outputs[0], strength)
        return
    # Pure Lambert (Diffuse BSDF at roughness 0) of the same base colour, plus the same emission.
    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Roughness"].default_value = 0.0
    base = socket(bsdf, "Base Color")
    if base.is_linked:
        nt.links.new(base.links[0].from_socket, diffuse.inputs["Color"])
    else:
        diffuse.inputs["Color"].default_value = base.default_value
    emission = nt.nodes.new("ShaderNodeEmission")
    col = socket(bsdf, "Emission")
    if col.is_linked:
        nt.links.new(col.links[0].from_socket, emission.inputs["Color"])
    else:
        emission.inputs["Color"].default_value = col.default_value
    nt.links.new(scaled.outputs[0], emission.inputs["Strength"])
    add = nt.nodes.new("ShaderNodeAddShader")
    nt.links.new(diffuse.outputs[0], add.inputs[0])
    nt.links.new(emission.outputs[0], add.inputs[1])
    nt.links.new(add.outputs[0], out.inputs["Surface"])


def has_textured_emission(mat):
    if not mat or not mat.use_nodes:
        return False
    for n in mat.node_tree.nodes:
        if n.type == "BSDF_PRINCIPLED":
            s = socket(n, "Emission")
            return s is not None and s.is_linked
    return False


def subdivide(ob, cuts):
    bm = bmesh.new()
    bm.from_mesh(ob.data)
    bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=cuts, use_grid_fill=True)
    bm.to_mesh(ob.data)
    bm.free()


def dump(mat):
    bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is None:
        return
    vals = []
    for name in ("Base Color", "Metallic", "Roughness", "Specular", "Specular Tint", "IOR",
                 "Emission", "Emission Strength"):
        s = socket(bsdf, name)
        if s is None:
            continue
        if s.is_linked:
            vals.append("%s=<%s>" % (name, s.links[0].from_node.bl_idname))
        else:
            v = s.default_value
            vals.append("%s=%s" % (name, tuple(round(x, 4) for x in v) if hasattr(v, "__len__")
                                   else round(v, 4)))
    print("MATERIAL %s: %s distribution=%s" % (mat.name, " ".join(vals), bsdf.distribution))
    for n in mat.node_tree.nodes:
        if n.type == "TEX_IMAGE" and n.image is not None:
            print("  TEXTURE %s colorspace=%s interpolation=%s extension=%s size=%s" % (
                n.image.name, n.image.colorspace_settings.name, n.interpolation, n.extension,
                tuple(n.image.size)))


def main():
    a = parse()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=a.scene)
    scene = bpy.context.scene
    for ob in list(scene.objects):
        if ob.type in ("CAMERA", "LIGHT"):
            bpy.data.objects.remove(ob, do_unlink=True)
    if a.subdivide_textured_emitters > 0:
        for ob in scene.objects:
            if ob.type == "MESH" and any(has_textured_emission(m) for m in ob.data.materials):
                subdivide(ob, a.subdivide_textured_emitters)
                print("SUBDIVIDED %s: %d triangles" % (ob.name, sum(
                    len(p.vertices) - 2 for p in ob.data.polygons)))
    for mat in bpy.data.materials:
        if mat.use_nodes:
            if a.dump_materials:
                dump(mat)
            one_sided_emission(mat, a.brdf)
            if a.no_light_sampling:
                mat.cycles.sample_as_light = False

    # Camera: eye, target, up in glTF coordinates; vertical field of view.
    eye, target, up = gltf_to_blender(a.eye), gltf_to_blender(a.target), gltf_to_blender(a.up)
    fwd = (target - eye).normalized()
    right = fwd.cross(up).normalized()
    cam_up = right.cross(fwd)
    rot = Matrix((right, cam_up, -fwd)).transposed()  # columns: camera x, y, z in world
    cam_data = bpy.data.cameras.new("validation")
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle = math.radians(a.fov)
    cam_data.clip_start = 0.01
    cam_data.clip_end = 1000.0
    cam = bpy.data.objects.new("validation", cam_data)
    scene.collection.objects.link(cam)
    cam.matrix_world = Matrix.Translation(eye) @ rot.to_4x4()
    scene.camera = cam

    w, h = (int(v) for v in a.size.split("x"))
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.film_transparent = True
    if a.threads > 0:
        r.threads_mode = "FIXED"
        r.threads = a.threads
    c = scene.cycles
    c.device = "CPU"
    c.samples = a.samples
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = a.seed
    c.max_bounces = 0
    c.diffuse_bounces = 0
    c.glossy_bounces = 0
    c.transmission_bounces = 0
    c.volume_bounces = 0
    c.transparent_max_bounces = 0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    if scene.world is None:
        scene.world = bpy.data.worlds.new("black")
    scene.world.use_nodes = False
    scene.world.color = (0.0, 0.0, 0.0)
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    layer = scene.view_layers[0]
    layer.use_pass_emit = True
    r.image_settings.file_format = "OPEN_EXR_MULTILAYER"
    r.image_settings.color_depth = "32"
    r.image_settings.exr_codec = "ZIP"
    r.filepath = a.out
    t0 = time.time()
    bpy.ops.render.render(write_still=True)
    print("CYCLES_SECONDS %.3f" % (time.time() - t0))


main()
