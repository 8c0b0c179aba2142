#!/usr/bin/env python3
"""Writes the validation scenes (GLB) into a folder, standard library only.

  python3 bench/validation/make_scenes.py OUT_DIR

thin_walls.glb  single-quad walls, open boxes (no bottom / no top), a table on thin legs
tv_room.glb     a closed room lit only by a textured "TV" on the back wall, 2x2 colour regions
                (a 64x64 image of four flat quadrants)
tv_room_2px.glb the same with a 2x2-pixel image: texture filtering decides what the TV shows
cornell_tv.glb  the shared Cornell box, ceiling light off, a 2x2-colour TV on the back wall
                (and cornell_tv_2px.glb with a 2x2-pixel image)
atrium.glb      a 30 m x 24 m hall with 48 round pillars (10k+ triangles) under a ceiling panel

Units are metres, +Y up (glTF). The cameras used for each scene live in scenes.json next to this
file, so that both renderers get the same --eye/--target/--fov.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from glb import Mesh, material, read_glb, write_glb  # noqa: E402

CORNELL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared",
                       "scenes", "cornell-box-original", "CornellBox-Original.glb")

GREY = (0.7, 0.7, 0.7)


def thin_walls(path):
    mats = [
        material("floor", (0.7, 0.7, 0.7), roughness=0.6, double_sided=True),
        material("wall", (0.75, 0.72, 0.65), roughness=0.9, double_sided=True),
        material("red", (0.8, 0.15, 0.1), roughness=0.8, double_sided=True),
        material("blue", (0.15, 0.25, 0.8), roughness=0.8, double_sided=True),
        material("light", (0.8, 0.8, 0.8), emissive=(1.0, 0.95, 0.85), strength=12.0),
    ]
    floor = Mesh("floor", 0)
    floor.rect((0, 0, 0), (3, 0, 0), (0, 0, -3))          # faces +y
    back = Mesh("back_wall", 1)
    back.rect((0, 1.5, -3), (3, 0, 0), (0, 1.5, 0))       # faces +z
    # A free-standing wall of zero thickness (one quad), seen from its front.
    thin = Mesh("thin_wall", 1)
    thin.rect((-1.2, 0.6, -0.6), (0.7, 0, 0.25), (0, 0.6, 0))
    # An open box with no bottom (like the Cornell box's) and one with no top.
    no_bottom = Mesh("box_no_bottom", 2)
    no_bottom.box((0.3, 0.0, -1.3), (1.1, 0.9, -0.5), open_faces=("-y",))
    no_top = Mesh("box_no_top", 3)
    no_top.box((-0.5, 0.0, 0.4), (0.2, 0.5, 1.1), open_faces=("+y",))
    # A table: a single-quad top on four thin legs (closed boxes 3 cm across).
    table = Mesh("table", 1)
    table.rect((1.4, 0.7, 0.7), (0.5, 0, 0), (0, 0, -0.4))
    for sx in (-1, 1):
        for sz in (-1, 1):
            x, z = 1.4 + sx * 0.45, 0.7 + sz * 0.35
            table.box((x - 0.015, 0.0, z - 0.015), (x + 0.015, 0.7, z + 0.015))
    # The light: a 1 m square facing down, 2.6 m up, off centre so the shadows slant.
    light = Mesh("ceiling_light", 4)
    light.rect((-0.4, 2.6, -0.6), (0.5, 0, 0), (0, 0, 0.5))  # u x v = -y: faces down
    return write_glb(path, [floor, back, thin, no_bottom, no_top, table, light], mats)


def tv_image(size=64):
    # Top-left red, top-right green, bottom-left blue, bottom-right yellow (as the image is seen).
    tl, tr, bl, br = (255, 40, 40), (40, 255, 40), (40, 40, 255), (255, 220, 40)
    rows = []
    for y in range(size):
        left, right = (tl, tr) if y < size // 2 else (bl, br)
        rows.append(bytes(left) * (size // 2) + bytes(right) * (size // 2))
    return size, size, rows


def tv_room(path, image_size=64):
    mats = [
        material("room", (0.75, 0.75, 0.75), roughness=0.9),
        material("box", (0.7, 0.7, 0.7), roughness=0.7),
        material("tv", (0.05, 0.05, 0.05), emissive=(1.0, 1.0, 1.0), strength=6.0,
                 emissive_texture=0),
    ]
    room = Mesh("room", 0)
    room.box((-2.5, 0.0, -2.5), (2.5, 3.0, 2.5), inward=True)
    box = Mesh("box", 1)
    box.box((-0.3, 0.0, -1.6), (0.3, 0.6, -1.0))
    tv = Mesh("tv", 2)
    # 1.6 m x 0.9 m on the back wall, facing +z; uv (0,0) is the image's top-left (glTF).
    tv.rect((0.0, 1.5, -2.49), (0.8, 0, 0), (0, 0.45, 0),
            uv=((0, 1), (1, 1), (1, 0), (0, 0)))
    return write_glb(path, [room, box, tv], mats, images=[tv_image(image_size)])


def cornell_tv(path, image_size=64):
    """The shared Cornell box with its ceiling light switched off and a 2x2-colour TV on the back
    wall (the case issue 8 reports). Needs ../shared/scenes next to the repository."""
    doc, blob = read_glb(CORNELL)
    for m in doc["materials"]:
        if m.get("name") == "light":
            m["emissiveFactor"] = [0.0, 0.0, 0.0]
    mats = [material("tv", (0.05, 0.05, 0.05), emissive=(1.0, 1.0, 1.0), strength=8.0,
                     emissive_texture=0)]
    tv = Mesh("tv", 0)
    # The back wall is the plane z = -1.04; 0.9 m x 0.5 m, 1.35 m to 1.85 m up (above the tall
    # box as the camera sees it), facing +z.
    tv.rect((0.0, 1.6, -1.03), (0.45, 0, 0), (0, 0.25, 0), uv=((0, 1), (1, 1), (1, 0), (0, 0)))
    return write_glb(path, [tv], mats, images=[tv_image(image_size)], extend=(doc, blob))


def strip_specular_extensions(doc):
    for m in doc["materials"]:
        ext = m.get("extensions", {})
        ext.pop("KHR_materials_specular", None)
        ext.pop("KHR_materials_ior", None)
    for key in ("extensionsUsed", "extensionsRequired"):
        if key in doc:
            doc[key] = [e for e in doc[key] if e not in ("KHR_materials_specular",
                                                         "KHR_materials_ior")]


def cornell_tv_plain(path):
    """cornell_tv.glb without KHR_materials_specular / KHR_materials_ior (see cornell_plain)."""
    tmp = path + ".tmp"
    cornell_tv(tmp)
    doc, blob = read_glb(tmp)
    os.remove(tmp)
    strip_specular_extensions(doc)
    return write_glb(path, [], [], extend=(doc, blob))


def cornell_plain(path):
    """The shared Cornell box without KHR_materials_specular / KHR_materials_ior, which arealight
    ignores: Blender's importer then gives Principled's default specular 0.5 (F0 = 0.04, as ours)
    instead of the 0 those extensions ask for. For the BRDF study only."""
    doc, blob = read_glb(CORNELL)
    strip_specular_extensions(doc)
    return write_glb(path, [], [], extend=(doc, blob))


def atrium(path):
    mats = [
        material("floor", (0.6, 0.58, 0.55), roughness=0.7),
        material("walls", (0.75, 0.75, 0.72), roughness=0.9),
        material("pillar", (0.8, 0.78, 0.74), roughness=0.8),
        material("bench", (0.45, 0.3, 0.2), roughness=0.8),
        material("panel", (0.8, 0.8, 0.8), emissive=(1.0, 0.97, 0.9), strength=10.0),
    ]
    hall = Mesh("hall", 1)
    hall.box((-15.0, 0.0, -12.0), (15.0, 8.0, 12.0), inward=True, open_faces=("-y",))
    floor = Mesh("floor", 0)
    floor.rect((0, 0, 0), (15, 0, 0), (0, 0, -12))
    pillars = Mesh("pillars", 2)
    for i in range(8):
        for j in range(6):
            x, z = -10.5 + 3.0 * i, -7.5 + 3.0 * j
            pillars.cylinder((x, 0.0, z), 0.4, 8.0, 40, caps=True, rings=2)
    benches = Mesh("benches", 3)
    for k in range(6):
        x = -9.0 + 3.6 * k
        benches.box((x - 0.8, 0.0, 9.0), (x + 0.8, 0.45, 9.5))
    panel = Mesh("ceiling_panel", 4)
    panel.rect((0.0, 7.95, 0.0), (4.0, 0, 0), (0, 0, 3.0))   # faces down
    return write_glb(path, [hall, floor, pillars, benches, panel], mats)


SCENES = (("thin_walls", thin_walls), ("tv_room", tv_room),
          ("tv_room_2px", lambda p: tv_room(p, image_size=2)), ("atrium", atrium),
          ("cornell_tv", cornell_tv), ("cornell_plain", cornell_plain),
          ("cornell_tv_plain", cornell_tv_plain), ("cornell_tv_2px", lambda p: cornell_tv(p, image_size=2)))


def write_all(out, verbose=False):
    os.makedirs(out, exist_ok=True)
    for name, fn in SCENES:
        n = fn(os.path.join(out, name + ".glb"))
        if verbose:
            print("%s.glb: %d triangles written by this generator" % (name, n))


def main():
    write_all(sys.argv[1] if len(sys.argv) > 1 else ".", verbose=True)


if __name__ == "__main__":
    main()
