"""A small glTF 2.0 binary (GLB) writer, standard library only.

Meshes are lists of triangles with flat normals (each triangle gets its own three vertices), so
both renderers see exactly the same geometry and no smoothing convention can differ.
Images are written as PNG (RGB8, zlib) into the binary chunk.
"""

import json
import math
import struct
import zlib


def _png(width, height, rgb_rows):
    """rgb_rows: list of `height` bytes objects of width*3 bytes each, top row first."""
    def chunk(tag, data):
        c = struct.pack(">I", len(data)) + tag + data
        return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    raw = b"".join(b"\x00" + row for row in rgb_rows)
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw, 9)) +
            chunk(b"IEND", b""))


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _norm(a):
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] / n, a[1] / n, a[2] / n) if n > 0 else (0.0, 0.0, 1.0)


class Mesh:
    """Triangles (counter-clockwise seen from the front) with optional per-corner uv."""

    def __init__(self, name, material):
        self.name = name
        self.material = material
        self.tris = []  # ((p0, p1, p2), (uv0, uv1, uv2))

    def tri(self, a, b, c, uv=((0, 0), (0, 0), (0, 0))):
        self.tris.append(((a, b, c), uv))

    def quad(self, p0, p1, p2, p3, uv=((0, 0), (1, 0), (1, 1), (0, 1))):
        """p0..p3 counter-clockwise seen from the front; uv per corner."""
        self.tri(p0, p1, p2, (uv[0], uv[1], uv[2]))
        self.tri(p0, p2, p3, (uv[0], uv[2], uv[3]))

    def rect(self, center, u, v, uv=((0, 0), (1, 0), (1, 1), (0, 1))):
        """A parallelogram center +- u +- v; its front faces along u x v."""
        c = center
        p = [tuple(c[i] + su * u[i] + sv * v[i] for i in range(3))
             for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        self.quad(p[0], p[1], p[2], p[3], uv)

    def box(self, lo, hi, open_faces=(), inward=False):
        """Axis-aligned box; open_faces from {'-x','+x','-y','+y','-z','+z'}."""
        x0, y0, z0 = lo
        x1, y1, z1 = hi
        cx, cy, cz = (x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2
        hx, hy, hz = (x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2
        faces = {
            "+x": ((x1, cy, cz), (0, 0, -hz), (0, hy, 0)),
            "-x": ((x0, cy, cz), (0, 0, hz), (0, hy, 0)),
            "+y": ((cx, y1, cz), (hx, 0, 0), (0, 0, -hz)),
            "-y": ((cx, y0, cz), (hx, 0, 0), (0, 0, hz)),
            "+z": ((cx, cy, z1), (hx, 0, 0), (0, hy, 0)),
            "-z": ((cx, cy, z0), (-hx, 0, 0), (0, hy, 0)),
        }
        for key, (c, u, v) in faces.items():
            if key in open_faces:
                continue
            if inward:
                u = (-u[0], -u[1], -u[2])
            self.rect(c, u, v)

    def cylinder(self, base, radius, height, segments, caps=True, rings=1):
        bx, by, bz = base
        for r in range(rings):
            y0 = by + height * r / rings
            y1 = by + height * (r + 1) / rings
            for s in range(segments):
                a0 = 2 * math.pi * s / segments
                a1 = 2 * math.pi * (s + 1) / segments
                p00 = (bx + radius * math.cos(a0), y0, bz - radius * math.sin(a0))
                p10 = (bx + radius * math.cos(a1), y0, bz - radius * math.sin(a1))
                p11 = (bx + radius * math.cos(a1), y1, bz - radius * math.sin(a1))
                p01 = (bx + radius * math.cos(a0), y1, bz - radius * math.sin(a0))
                self.quad(p00, p10, p11, p01)
        if caps:
            top = by + height
            for s in range(segments):
                a0 = 2 * math.pi * s / segments
                a1 = 2 * math.pi * (s + 1) / segments
                self.tri((bx, top, bz), (bx + radius * math.cos(a0), top, bz - radius * math.sin(a0)),
                         (bx + radius * math.cos(a1), top, bz - radius * math.sin(a1)))
                self.tri((bx, by, bz), (bx + radius * math.cos(a1), by, bz - radius * math.sin(a1)),
                         (bx + radius * math.cos(a0), by, bz - radius * math.sin(a0)))


def material(name, base=(0.8, 0.8, 0.8), roughness=0.9, metallic=0.0, emissive=None, strength=None,
             emissive_texture=None, double_sided=False):
    m = {"name": name,
         "pbrMetallicRoughness": {"baseColorFactor": [base[0], base[1], base[2], 1.0],
                                  "metallicFactor": metallic, "roughnessFactor": roughness},
         "doubleSided": double_sided}
    if emissive is not None:
        m["emissiveFactor"] = list(emissive)
    if strength is not None:
        m.setdefault("extensions", {})["KHR_materials_emissive_strength"] = {
            "emissiveStrength": strength}
    if emissive_texture is not None:
        m["emissiveTexture"] = {"index": emissive_texture}
    return m


def read_glb(path):
    """Returns (json document, binary chunk) of a GLB file."""
    with open(path, "rb") as f:
        data = f.read()
    magic, _, _ = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF":
        raise ValueError(path + ": not a GLB file")
    off, doc, blob = 12, None, b""
    while off < len(data):
        length, kind = struct.unpack_from("<I4s", data, off)
        chunk = data[off + 8:off + 8 + length]
        if kind == b"JSON":
            doc = json.loads(chunk)
        elif kind == b"BIN\x00":
            blob = chunk
        off += 8 + length
    return doc, blob


def write_glb(path, meshes, materials, images=(), extend=None):
    """meshes: list of Mesh; materials: list of dicts from material(); images: list of
    (width, height, rgb_rows) used as textures 0..n-1 (sampler: linear, clamp to edge).
    extend: (document, binary) of a GLB to extend: its nodes, meshes and materials are kept, and
    the new meshes' material (and the new materials' texture) indices count from after its own."""
    blob = bytearray()
    views, accessors = [], []
    mat0 = tex0 = 0
    if extend is not None:
        bdoc, bblob = extend
        blob.extend(bblob)
        views = [dict(v) for v in bdoc.get("bufferViews", [])]
        accessors = [dict(a) for a in bdoc.get("accessors", [])]
        mat0 = len(bdoc.get("materials", []))
        tex0 = len(bdoc.get("textures", []))
        materials = [dict(m) for m in materials]
        for m in materials:
            if "emissiveTexture" in m:
                m["emissiveTexture"] = {"index": m["emissiveTexture"]["index"] + tex0}

    def add_view(data, target=None):
        while len(blob) % 4:
            blob.append(0)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        if target is not None:
            views[-1]["target"] = target
        blob.extend(data)
        return len(views) - 1

    gltf_meshes, nodes = [], []
    for mesh in meshes:
        pos, nrm, uvs = [], [], []
        for (a, b, c), uv in mesh.tris:
            n = _norm(_cross(_sub(b, a), _sub(c, a)))
            for p, t in zip((a, b, c), uv):
                pos.extend(p)
                nrm.extend(n)
                uvs.extend(t)
        count = len(pos) // 3
        lo = [min(pos[i::3]) for i in range(3)]
        hi = [max(pos[i::3]) for i in range(3)]
        vp = add_view(struct.pack("<%df" % len(pos), *pos), 34962)
        vn = add_view(struct.pack("<%df" % len(nrm), *nrm), 34962)
        vt = add_view(struct.pack("<%df" % len(uvs), *uvs), 34962)
        vi = add_view(struct.pack("<%dI" % count, *range(count)), 34963)
        base = len(accessors)
        accessors += [
            {"bufferView": vp, "componentType": 5126, "count": count, "type": "VEC3",
             "min": lo, "max": hi},
            {"bufferView": vn, "componentType": 5126, "count": count, "type": "VEC3"},
            {"bufferView": vt, "componentType": 5126, "count": count, "type": "VEC2"},
            {"bufferView": vi, "componentType": 5125, "count": count, "type": "SCALAR"},
        ]
        gltf_meshes.append({"name": mesh.name, "primitives": [{
            "attributes": {"POSITION": base, "NORMAL": base + 1, "TEXCOORD_0": base + 2},
            "indices": base + 3, "material": mesh.material + mat0}]})
        nodes.append({"name": mesh.name, "mesh": len(gltf_meshes) - 1})

    if extend is None:
        doc = {"asset": {"version": "2.0", "generator": "arealight bench/validation"},
               "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}],
               "nodes": nodes, "meshes": gltf_meshes, "materials": list(materials)}
    else:
        doc = json.loads(json.dumps(extend[0]))
        n0, m0 = len(doc.get("nodes", [])), len(doc.get("meshes", []))
        for nd in nodes:
            nd["mesh"] += m0
        doc.setdefault("nodes", []).extend(nodes)
        doc.setdefault("meshes", []).extend(gltf_meshes)
        doc.setdefault("materials", []).extend(materials)
        doc["scenes"][doc.get("scene", 0)]["nodes"].extend(range(n0, n0 + len(nodes)))
    doc["accessors"], doc["bufferViews"] = accessors, views
    if any("KHR_materials_emissive_strength" in m.get("extensions", {})
           for m in doc["materials"]):
        used = doc.setdefault("extensionsUsed", [])
        if "KHR_materials_emissive_strength" not in used:
            used.append("KHR_materials_emissive_strength")
    if images:
        doc.setdefault("images", [])
        doc.setdefault("textures", [])
        doc.setdefault("samplers", [])
        sampler = len(doc["samplers"])
        doc["samplers"].append({"magFilter": 9729, "minFilter": 9987, "wrapS": 33071,
                                "wrapT": 33071})
        for w, h, rows in images:
            v = add_view(_png(w, h, rows))
            doc["images"].append({"bufferView": v, "mimeType": "image/png"})
            doc["textures"].append({"source": len(doc["images"]) - 1, "sampler": sampler})
    while len(blob) % 4:
        blob.append(0)
    doc["buffers"] = [{"byteLength": len(blob)}]
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    total = 12 + 8 + len(js) + 8 + len(blob)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(js), b"JSON") + js)
        f.write(struct.pack("<I4s", len(blob), b"BIN\x00") + bytes(blob))
    return sum(len(m.tris) for m in meshes)
