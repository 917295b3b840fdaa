"""Why a baked AO map disagrees with the per-vertex `_AO` of the same GLB at the vertices.

The real-asset check (`obscura-eval real-assets`, `obscura::testing::assets::check_ao_map`)
samples each material's occlusion map bilinearly at every vertex's UV and compares it with the
vertex's `_AO`. This script repeats that measurement (texel centres at (i + 0.5) / size, edge
texels clamped) and sorts each vertex's |map − _AO| into one of four causes:

- A `no surface`: every triangle at the vertex has zero area (its UV is arbitrary; no texel
  shows it).
- B `singular vertex`: the texels of the vertex's own triangles in its bilinear footprint agree
  with each other but differ from the vertex by more than 0.2: the AO jumps within a texel of
  the vertex (a vertex buried in another part, or one whose rays leak through a crack), so
  the map, baked at texel centres, is right beside a vertex value that is right at the vertex.
- C `foreign texel`: a footprint texel belongs to a triangle of another primitive, or lies
  farther than three texels from the vertex in 3D (another surface, e.g. shared UVs).
- D `other`: the rest (noise, interpolation, under-resolved detail).

Usage: python3 bench/map_vs_vertex.py OUT.glb [--worst N]   (needs numpy and pillow)
Prints, per material over 0.05, the mean |map − _AO| and each cause's share of it.
"""

import argparse
import collections
import io
import json
import struct

import numpy as np
from PIL import Image

COMPONENT = {5126: "f4", 5123: "u2", 5125: "u4", 5121: "u1"}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def read_glb(path):
    b = open(path, "rb").read()
    json_len = struct.unpack("<I", b[12:16])[0]
    doc = json.loads(b[20 : 20 + json_len])
    off = 20 + json_len
    bin_len = struct.unpack("<I", b[off : off + 4])[0]
    return doc, b[off + 8 : off + 8 + bin_len]


def accessor(doc, blob, i):
    a = doc["accessors"][i]
    v = doc["bufferViews"][a["bufferView"]]
    ct, n = COMPONENT[a["componentType"]], WIDTH[a["type"]]
    size = np.dtype(ct).itemsize * n
    stride = v.get("byteStride", size)
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    raw = np.frombuffer(blob, dtype="u1", count=stride * (a["count"] - 1) + size, offset=start)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(a["count"], size), strides=(stride, 1))
    return rows.copy().view("<" + ct).reshape(a["count"], n)


def image(doc, blob, source):
    v = doc["bufferViews"][doc["images"][source]["bufferView"]]
    start = v.get("byteOffset", 0)
    im = np.asarray(Image.open(io.BytesIO(blob[start : start + v["byteLength"]])), dtype=float)
    im = im / (65535 if im.max() > 255 else 255)
    return im[..., 0] if im.ndim == 3 else im


def primitives(doc, blob):
    maps, prims = {}, []
    for mesh in doc["meshes"]:
        for p in mesh["primitives"]:
            mat = p.get("material")
            occ = doc["materials"][mat].get("occlusionTexture") if mat is not None else None
            if not occ or p.get("mode", 4) != 4:
                continue
            src = doc["textures"][occ["index"]]["source"]
            if src not in maps:
                maps[src] = (image(doc, blob, src), {})
            uv = accessor(doc, blob, p["attributes"]["TEXCOORD_%d" % occ.get("texCoord", 0)])
            ao = accessor(doc, blob, p["attributes"]["_AO"])[:, 0]
            pos = accessor(doc, blob, p["attributes"]["POSITION"]).astype(float)
            idx = accessor(doc, blob, p["indices"])[:, 0] if "indices" in p else np.arange(len(uv))
            prims.append((mat, src, uv.astype(float), ao, pos, idx.reshape(-1, 3)))
    return maps, prims


def barycentric(P, x, y):
    d = (P[1, 0] - P[0, 0]) * (P[2, 1] - P[0, 1]) - (P[2, 0] - P[0, 0]) * (P[1, 1] - P[0, 1])
    if d == 0:
        return None
    l1 = ((x - P[0, 0]) * (P[2, 1] - P[0, 1]) - (P[2, 0] - P[0, 0]) * (y - P[0, 1])) / d
    l2 = ((P[1, 0] - P[0, 0]) * (y - P[0, 1]) - (x - P[0, 0]) * (P[1, 1] - P[0, 1])) / d
    return 1 - l1 - l2, l1, l2


def owners(maps, prims):
    """For every texel centre, the (primitive, triangle) pairs whose UV triangle covers it."""
    for k, (_, src, uv, _, _, idx) in enumerate(prims):
        im, own = maps[src]
        h, w = im.shape
        for t, tri in enumerate(idx):
            P = uv[tri] * [w, h] - 0.5
            (x0, y0), (x1, y1) = np.floor(P.min(0)).astype(int), np.ceil(P.max(0)).astype(int)
            for y in range(max(y0, 0), min(y1, h - 1) + 1):
                for x in range(max(x0, 0), min(x1, w - 1) + 1):
                    l = barycentric(P, x, y)
                    if l is not None and min(l) >= -1e-9:
                        own.setdefault((y, x), []).append((k, t))


def classify(maps, prims):
    per = collections.defaultdict(collections.Counter)
    worst = []
    for k, (mat, src, uv, ao, pos, idx) in enumerate(prims):
        im, own = maps[src]
        h, w = im.shape
        at = lambda y, x: im[min(max(y, 0), h - 1), min(max(x, 0), w - 1)]
        for v in np.unique(idx):
            x, y = uv[v, 0] * w - 0.5, uv[v, 1] * h - 0.5
            x0, y0 = int(np.floor(x)), int(np.floor(y))
            fx, fy = x - x0, y - y0
            s = (at(y0, x0) * (1 - fx) * (1 - fy) + at(y0, x0 + 1) * fx * (1 - fy)
                 + at(y0 + 1, x0) * (1 - fx) * fy + at(y0 + 1, x0 + 1) * fx * fy)
            e = abs(s - ao[v])
            inc = [int(t) for t in np.nonzero((idx == v).any(1))[0]]
            area = lambda t: np.linalg.norm(np.cross(pos[idx[t, 1]] - pos[idx[t, 0]],
                                                     pos[idx[t, 2]] - pos[idx[t, 0]])) / 2
            areas = [area(t) for t in inc]
            footprint = [(yy, xx) for yy in (y0, y0 + 1) for xx in (x0, x0 + 1)]
            if max(areas, default=0) == 0:
                cause = "A no surface"
            else:
                big = inc[int(np.argmax(areas))]
                U = uv[idx[big]] * [w, h]
                uv_area = abs((U[1, 0] - U[0, 0]) * (U[2, 1] - U[0, 1])
                              - (U[2, 0] - U[0, 0]) * (U[1, 1] - U[0, 1])) / 2
                texel = np.sqrt(max(areas) / uv_area) if uv_area > 0 else np.inf
                mine, foreign = [], False
                for yy, xx in footprint:
                    for kk, t in own.get((yy, xx), []):
                        if kk == k and t in inc:
                            mine.append(at(yy, xx))
                            continue
                        _, _, uv2, _, pos2, idx2 = prims[kk]
                        l = barycentric(uv2[idx2[t]] * [w, h] - 0.5, xx, yy)
                        p3 = sum(l[i] * pos2[idx2[t, i]] for i in range(3))
                        foreign |= kk != k or np.linalg.norm(p3 - pos[v]) > 3 * texel
                if mine and abs(np.mean(mine) - ao[v]) > 0.2:
                    cause = "B singular vertex"
                elif foreign:
                    cause = "C foreign texel"
                else:
                    cause = "D other"
            per[mat][cause] += e
            per[mat]["count"] += 1
            worst.append((e, mat, k, int(v), round(x, 2), round(y, 2), round(s, 3), float(ao[v]), cause))
    return per, sorted(worst, reverse=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("glb")
    ap.add_argument("--worst", type=int, default=0, help="also list the N worst vertices")
    a = ap.parse_args()
    doc, blob = read_glb(a.glb)
    maps, prims = primitives(doc, blob)
    owners(maps, prims)
    per, worst = classify(maps, prims)
    for mat in sorted(per):
        c = per[mat]
        n = c.pop("count")
        mean = sum(c.values()) / n
        if mean > 0.05:
            parts = "; ".join(f"{k}: {v / n:.3f}" for k, v in sorted(c.items()))
            print(f"material {mat}: mean |map - _AO| {mean:.3f} over {n} vertices; {parts}")
    for row in worst[: a.worst]:
        print("  |diff| %.3f material %d primitive %d vertex %d at texel (%.2f, %.2f): map %.3f, _AO %.3f, %s" % row)


if __name__ == "__main__":
    main()
