"""The reference's AO definition (`data/reference/README.md`), baked with Intel Embree.

Shared by `embree_compare.py` (trace times) and `embree_job.py` (a user's whole job):
- OBJ: `v` lines in order; faces fan-triangulated from their first vertex; triangles with a
  repeated index dropped.
- Vertex normal = normalize(sum of cross(b - a, c - a)); unused vertices and zero normals: NaN.
- L = bounding-box diagonal of all vertices; rays start at p + 1e-4 L n, tnear = 0, tfar = R.
- Directions: the N-point Hammersley set (i/N, radical inverse of i) as 32-bit fractions, XORed
  with a random 32-bit digital shift per vertex (NumPy PCG64 seeded with the seed; the
  reference used 12345), polar map to the disk (r = sqrt(u0), phi = 2 pi u1), lifted by
  Malley's method; frame of Duff et al. (2017).
- Queries: embreex's `EmbreeScene.run(..., query='OCCLUDED')`, a nogil loop of `rtcOccluded1`
  over a robust (`RTC_SCENE_FLAG_ROBUST`) scene of two-sided triangles. embreex has no thread
  pool of its own, so the rays are split into chunks that Python threads trace concurrently
  (the GIL is released inside `run`).
"""

import io
import re
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex import mesh_construction, rtcore_scene

RANGES = {"inf": None, "r12": 1.0 / 12.0}  # fraction of L; None = unlimited
REFERENCE_SEED = 12345
OFFSET = 1e-4  # ray origin offset along the normal, in units of L
CHUNK_RAYS = 1 << 15  # rays per call of EmbreeScene.run (one task of the thread pool)
BATCH_RAYS = 1 << 21  # rays generated at once (bounds memory: ~50 MB of origins + directions)


# --- mesh -------------------------------------------------------------------------------------


def _lines_starting(buf, starts, ends, keyword):
    """Mask of the lines whose first token is the one-letter `keyword`, and their bytes joined
    (newlines kept). `buf` is the file as uint8; a line is buf[starts[i]:ends[i]]."""
    second = buf[np.minimum(starts + 1, len(buf) - 1)]
    mask = (buf[starts] == ord(keyword)) & ((second == ord(" ")) | (second == ord("\t")))
    return mask, buf[np.repeat(mask, ends - starts)].tobytes()


def _fan_triangles(idx, counts):
    """Fan triangulation (first, j, j + 1) of faces given as their corner indices `idx`
    (flat, face after face) and corner counts; faces in order, fan order within a face."""
    fans = np.maximum(counts - 2, 0)
    first = np.cumsum(counts) - counts  # position of each face's first corner in idx
    face = np.repeat(np.arange(len(counts)), fans)
    j = np.arange(len(face)) - np.repeat(np.cumsum(fans) - fans, fans) + 1
    a = idx[first[face]]
    return np.stack([a, idx[first[face] + j], idx[first[face] + j + 1]], axis=1)


def load_obj(path):
    """Positions (V, 3) float64 in `v` order and triangles (T, 3) int64 per the convention.

    Reads the file once and classifies its lines with NumPy; the numbers are parsed by NumPy's
    C parsers (`loadtxt` for the `v` lines, `fromstring` for the face indices), not by a
    per-line Python loop. Face tokens may be `v`, `v/vt`, `v//vn` or `v/vt/vn`; negative
    indices count back from the last `v` line before the face."""
    with open(path, "rb") as f:
        data = f.read()
    buf = np.frombuffer(data, dtype=np.uint8)
    starts = np.concatenate(([0], np.flatnonzero(buf == ord("\n")) + 1))
    starts = starts[starts < len(buf)]
    ends = np.append(starts[1:], len(buf))
    is_v, v_bytes = _lines_starting(buf, starts, ends, "v")
    is_f, f_bytes = _lines_starting(buf, starts, ends, "f")

    pos = np.zeros((0, 3))
    if is_v.any():
        # `v x y z [w | r g b]`: the first column is the keyword, columns 1-3 the position.
        pos = np.loadtxt(io.BytesIO(v_bytes), usecols=(1, 2, 3), dtype=np.float64, ndmin=2)
    # Keep only each token's vertex index, and let 0 (no valid OBJ index) mark a face start.
    tokens = re.sub(rb"/\S*", b"", f_bytes).replace(b"f", b"0")
    values = np.fromstring(tokens, sep=" ", dtype=np.int64)
    marks = np.flatnonzero(values == 0)
    if len(marks) != int(is_f.sum()):
        raise ValueError(f"{path}: a face index is 0")
    counts = np.diff(np.append(marks, len(values))) - 1
    idx = np.delete(values, marks)
    negative = idx < 0
    if negative.any():
        # Relative indices: the `v` lines seen before each face, per corner.
        v_before = np.cumsum(is_v)[is_f]
        idx[negative] += np.repeat(v_before, counts)[negative] + 1
    tri = _fan_triangles(idx - 1, counts)
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    if tri.size and (tri.min() < 0 or tri.max() >= len(pos)):
        raise ValueError(f"{path}: face index out of range")
    return pos, tri


def vertex_normals(pos, tri):
    """Unit normals (V, 3); NaN rows for unused vertices and for zero summed normals."""
    a, b, c = pos[tri[:, 0]], pos[tri[:, 1]], pos[tri[:, 2]]
    face = np.cross(b - a, c - a)
    acc = np.zeros_like(pos)
    for k in range(3):
        np.add.at(acc, tri[:, k], face)
    length = np.linalg.norm(acc, axis=1)
    used = np.zeros(len(pos), dtype=bool)
    used[tri.ravel()] = True
    ok = used & (length > 0.0)
    n = np.full_like(pos, np.nan)
    n[ok] = acc[ok] / length[ok, None]
    return n


# --- sampler ----------------------------------------------------------------------------------


def reverse_bits32(x):
    """Bit reversal of each 32-bit word: the base-2 radical inverse as a 32-bit fraction."""
    x = x.astype(np.uint32)
    x = ((x >> 1) & 0x55555555) | ((x & 0x55555555) << 1)
    x = ((x >> 2) & 0x33333333) | ((x & 0x33333333) << 2)
    x = ((x >> 4) & 0x0F0F0F0F) | ((x & 0x0F0F0F0F) << 4)
    x = ((x >> 8) & 0x00FF00FF) | ((x & 0x00FF00FF) << 8)
    return ((x >> 16) | (x << 16)).astype(np.uint32)


def hammersley_set(n):
    """The unshifted n-point Hammersley set as 32-bit fractions, two (n,) uint32 arrays."""
    i = np.arange(n, dtype=np.uint64)
    return ((i << np.uint64(32)) // np.uint64(n)).astype(np.uint32), reverse_bits32(i)


def digital_shifts(count, seed):
    """One random 32-bit shift pair per input vertex (count, 2) uint32, drawn in vertex order."""
    return np.random.default_rng(seed).integers(
        0, 1 << 32, size=(count, 2), dtype=np.uint64
    ).astype(np.uint32)


def frame(n):
    """Duff et al. 2017: t, b with (t, b, n) orthonormal, for unit normals n (B, 3)."""
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    bb = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, bb


def directions(normals, shifts, hset):
    """Cosine-weighted directions (B * n, 3) float32 for B vertices, vertex-major."""
    ha, hb = hset
    scale = 1.0 / 4294967296.0
    u0 = (ha[None, :] ^ shifts[:, 0:1]).astype(np.float64) * scale
    u1 = (hb[None, :] ^ shifts[:, 1:2]).astype(np.float64) * scale
    r = np.sqrt(u0)
    phi = 2.0 * np.pi * u1
    x, y, z = r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(1.0 - u0, 0.0))
    t, b = frame(normals)
    d = x[..., None] * t[:, None, :] + y[..., None] * b[:, None, :] + z[..., None] * normals[:, None, :]
    return np.ascontiguousarray(d.reshape(-1, 3), dtype=np.float32)


# --- Embree -----------------------------------------------------------------------------------


class EmbreeBaker:
    """One committed Embree scene of a mesh and the per-vertex sampling inputs.

    `setup_seconds` (normals, L, shifts) and `build_seconds` (scene creation and commit, i.e.
    the BVH build) are measured in the constructor."""

    def __init__(self, pos, tri, threads, seed=REFERENCE_SEED):
        t = time.perf_counter()
        self.pos, self.tri = pos, tri
        self.L = float(np.linalg.norm(pos.max(axis=0) - pos.min(axis=0))) if len(pos) else 0.0
        self.normals = vertex_normals(pos, tri)
        self.traced = np.flatnonzero(np.isfinite(self.normals[:, 0]))
        self.shifts = digital_shifts(len(pos), seed)
        self.pool = ThreadPoolExecutor(max_workers=threads)
        self.setup_seconds = time.perf_counter() - t
        t = time.perf_counter()
        self.scene = rtcore_scene.EmbreeScene()  # robust=True by default in embreex 4
        mesh_construction.TriangleMesh(
            self.scene, pos.astype(np.float32), tri.astype(np.int32)
        )
        # The scene is committed (BVH built) on the first query: do it here, outside the tracing.
        one = np.zeros((1, 3), dtype=np.float32)
        self.scene.run(one, one + np.float32(1.0), query="OCCLUDED")
        self.build_seconds = time.perf_counter() - t

    def bake(self, rays, range_fraction):
        """(accessibility (V,) float32 with NaN, trace seconds, sampling seconds)."""
        hset = hammersley_set(rays)
        tfar = None if range_fraction is None else float(range_fraction * self.L)
        out = np.full(len(self.pos), np.nan, dtype=np.float32)
        per_batch = max(1, BATCH_RAYS // rays)
        trace_s = sample_s = 0.0
        for s in range(0, len(self.traced), per_batch):
            vs = self.traced[s : s + per_batch]
            t = time.perf_counter()
            n = self.normals[vs]
            org = self.pos[vs] + (OFFSET * self.L) * n
            org = np.ascontiguousarray(np.repeat(org, rays, axis=0), dtype=np.float32)
            dirs = directions(n, self.shifts[vs], hset)
            sample_s += time.perf_counter() - t

            t = time.perf_counter()
            chunks = [slice(c, c + CHUNK_RAYS) for c in range(0, len(org), CHUNK_RAYS)]
            hits = list(
                self.pool.map(
                    lambda sl: self.scene.run(org[sl], dirs[sl], dists=tfar, query="OCCLUDED"),
                    chunks,
                )
            )
            trace_s += time.perf_counter() - t
            # run() returns -1 for a ray that hit nothing, 0 for an occluded one.
            open_ = np.concatenate(hits).reshape(len(vs), rays) == -1
            out[vs] = open_.mean(axis=1, dtype=np.float64)
        return out, trace_s, sample_s
