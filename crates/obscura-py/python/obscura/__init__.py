"""obscura: ambient occlusion baking for triangle meshes, numpy in, numpy out.

Accessibility per vertex in [0, 1] (1 = fully open, 0 = fully occluded), computed by the
obscura Rust library exactly as ``obscura bake`` computes it: the same defaults, and values
bit-identical to the CLI's ``--raw`` output for the same options.

    >>> import numpy as np, obscura
    >>> v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    >>> f = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    >>> obscura.bake(v, f)                      # a lone square: fully open
    array([1., 1., 1., 1.], dtype=float32)

Functions: :func:`bake`, :func:`bake_file`, :func:`load`, :func:`bake_texture`,
:func:`compare`. Errors: ``ValueError`` for bad arguments (shapes, dtypes, indices, options),
``OSError`` for files that cannot be read, :class:`MeshError` (a ``ValueError``) for malformed
files, ``KeyboardInterrupt`` when Ctrl-C stops a bake.
"""

from __future__ import annotations

import functools as _functools
import inspect as _inspect
import json as _json
import os as _os
import warnings as _warnings

import numpy as _np

from obscura import _obscura
from obscura._obscura import MeshError, __version__

__all__ = [
    "bake",
    "bake_file",
    "bake_texture",
    "compare",
    "load",
    "MeshError",
    "DEFAULTS",
    "__version__",
]

#: The library's defaults (what ``None`` means): preset, range, and the preset's method, rays
#: and passes at that range; the texture margin; the preset names.
DEFAULTS: dict = dict(_obscura.defaults())

_OPTIONS_DOC = """
    preset : str, optional
        Settings chosen by measurement against the ray-traced reference (the README's
        accuracy table), one of: {presets}. Default (None): the library's default preset,
        ``obscura.DEFAULTS["preset"]`` (now {preset!r}), as ``obscura bake`` without
        ``--preset``. Explicit ``method``, ``rays`` and ``passes`` override it.
    method : str, optional
        ``"octree"``, ``"brute"``, ``"hierarchy"``, ``"rays"`` or ``"point-based"``.
        Default: the preset's.
    range : str or float, optional
        Occlusion range: emitters farther than this do not occlude. ``"inf"`` (no cutoff),
        ``"L/12"`` or ``"0.0833L"`` (a fraction of L, the bounding-box diagonal of all
        vertices), or a distance in mesh units (a float; ``math.inf`` for none).
        Default (None): ``obscura.DEFAULTS["range"]`` (now {range}), as ``obscura bake``.
    rays : int, optional
        Rays only: cosine-weighted rays per vertex, 1..65536. Default: the preset's.
    passes : int, optional
        Disk methods: Bunnell's multi-pass correction, 1..16. Default: the preset's.
    threads : int, optional
        Worker threads, 1..1024. Default: all cores. Results are bit-identical for any value.
    flip_normals : bool
        Reverse every face's winding before baking (for meshes whose normals point inwards).
    orientation : str, optional
        Inside-out meshes: ``"auto"`` (default, as the CLI: flip a closed mesh with negative
        volume, with a ``UserWarning`` saying so), ``"warn"`` (only the warning) or ``"keep"``.
    progress : callable, optional
        ``progress(done, total)``, in units of work (receivers; for the octree and the
        hierarchy at a finite range their estimated pairs), called from the calling thread at
        most ten times a second while the bake runs (the GIL is released). An
        exception it raises stops the bake and is re-raised.
""".format(
    presets=", ".join(f"``{p!r}``" for p in DEFAULTS["presets"]),
    preset=DEFAULTS["preset"],
    range=DEFAULTS["range"],
)


#: The bake options every baking function takes as keyword-only parameters, with their
#: defaults, in signature order: the one list of them (the keys of the option dict the
#: extension module takes; :func:`_with_options` writes them into the signatures).
_OPTION_DEFAULTS = {
    "preset": None,
    "method": None,
    "range": None,
    "rays": None,
    "passes": None,
    "threads": None,
    "flip_normals": False,
    "orientation": None,
}


def _options(options):
    """The option dict the extension module takes (every key present) of the option keywords
    ``options`` (a mapping, missing names at their defaults)."""
    kw = {k: options.get(k, d) for k, d in _OPTION_DEFAULTS.items()}
    kw["flip_normals"] = bool(kw["flip_normals"])
    return kw


def _options_from_keywords(caller, options):
    """The option dict of keyword ``options`` (a subset of :func:`bake`'s, no ``progress`` or
    ``return_report``); unknown names are a TypeError naming ``caller``."""
    unknown = set(options) - set(_OPTION_DEFAULTS)
    if unknown:
        raise TypeError(f"{caller}() got unexpected keyword arguments: {sorted(unknown)}")
    return _options(options)


def _with_options(impl):
    """``impl`` as a public function whose signature has the bake options
    (:data:`_OPTION_DEFAULTS`) as keyword-only parameters in place of its ``options``
    parameter, so that ``help()`` and ``inspect.signature`` list them one by one; ``impl``
    receives them as the option dict of :func:`_options`. Arguments are bound (and refused,
    with a TypeError naming the function) by that signature."""
    own = _inspect.signature(impl)
    parameters = []
    for p in own.parameters.values():
        if p.name == "options":
            parameters += [
                _inspect.Parameter(name, _inspect.Parameter.KEYWORD_ONLY, default=default)
                for name, default in _OPTION_DEFAULTS.items()
            ]
        else:
            parameters.append(p)
    public = own.replace(parameters=parameters)

    @_functools.wraps(impl)
    def function(*args, **kwargs):
        try:
            bound = public.bind(*args, **kwargs)
        except TypeError as e:
            raise TypeError(f"{impl.__name__}() {e}") from None
        bound.apply_defaults()
        given = bound.arguments
        options = {name: given.pop(name) for name in _OPTION_DEFAULTS}
        return impl(**given, options=_options(options))

    del function.__wrapped__  # the published signature is `public`, not impl's
    function.__signature__ = public
    return function


def _array(x, name):
    """``x`` as a numpy array: ndarrays (and subclasses such as trimesh's TrackedArray) as
    they are, anything else (lists, Open3D's Vector3dVector) through ``numpy.asarray``."""
    if isinstance(x, _np.ndarray):
        return x
    try:
        return _np.asarray(x)
    except Exception as e:  # e.g. ragged lists
        raise ValueError(f"{name} cannot be read as an array: {e}") from e


def _mesh_arrays(vertices, faces):
    """(vertices, faces) from two arrays, or from one mesh object: anything with
    ``.vertices`` and ``.faces`` (trimesh.Trimesh) or ``.vertices`` and ``.triangles``
    (open3d.geometry.TriangleMesh)."""
    if faces is None:
        mesh = vertices
        if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
            vertices, faces = mesh.vertices, mesh.faces
        elif hasattr(mesh, "vertices") and hasattr(mesh, "triangles"):
            vertices, faces = mesh.vertices, mesh.triangles
        else:
            raise ValueError(
                "bake(vertices, faces) needs faces, or a mesh object with .vertices and .faces "
                "(trimesh) or .vertices and .triangles (Open3D)"
            )
    return _array(vertices, "vertices"), _array(faces, "faces")


def _finish(baked, return_report):
    values, report, warnings = baked
    for w in warnings:
        _warnings.warn(w, UserWarning, stacklevel=3)
    if return_report:
        return values, _json.loads(report)
    return values


@_with_options
def bake(vertices, faces=None, *, options, progress=None, return_report=False):
    return _finish(
        _obscura.bake_arrays(
            *_mesh_arrays(vertices, faces),
            options,
            progress,
            return_report,
        ),
        return_report,
    )


bake.__doc__ = (
    """Bakes ambient occlusion per vertex: ``obscura bake`` for arrays.

    Parameters
    ----------
    vertices : (n, 3) float32 or float64 array, or a mesh object
        Vertex positions (mesh units), C or Fortran order, read in place. Or, with
        ``faces`` omitted, a trimesh.Trimesh (``.vertices``/``.faces``) or an
        open3d.geometry.TriangleMesh (``.vertices``/``.triangles``).
    faces : (m, 3) integer array (any integer dtype)
        Triangles as vertex indices, in their winding (counter-clockwise seen from outside).
        (m, k) with k > 3 are polygons, fan-triangulated from their first vertex. Triangles
        with a repeated index are dropped (a UserWarning says how many).
"""
    + _OPTIONS_DOC
    + """    return_report : bool
        Also return the report: the dict ``obscura bake --report`` writes (counts,
        options, timings in seconds).

    Returns
    -------
    numpy.ndarray
        float32, shape (n,): accessibility per input vertex in input order; NaN for a vertex
        used by no triangle (or whose summed normal is zero). ``(values, report)`` with
        ``return_report=True``.

    Raises
    ------
    ValueError
        Wrong shapes or dtypes, out-of-range indices, NaN or infinite coordinates, no usable
        triangle, or a bad option.
    KeyboardInterrupt
        Ctrl-C during the bake (it stops within a fraction of a second).
    """
)


def bake_file(path, **options):
    """Loads a mesh file (.obj, .ply, .stl, .gltf, .glb) and bakes it: ``obscura bake PATH``.

    Takes the keyword options of :func:`bake` (``preset``, ``method``, ``range``, ``rays``,
    ``passes``, ``threads``, ``flip_normals``, ``orientation``, ``progress``,
    ``return_report``). Returns float32 values, one per vertex of the file as the CLI counts
    them (STL: per unique position). Raises ``OSError`` when the file cannot be read,
    :class:`MeshError` when it is malformed, ``ValueError`` for bad options.
    """
    return_report = options.pop("return_report", False)
    progress = options.pop("progress", None)
    return _finish(
        _obscura.bake_path(_os.fspath(path), _options_from_keywords("bake_file", options),
                           progress, return_report),
        return_report,
    )


def load(path):
    """Reads a mesh file through obscura's loaders (.obj, .ply, .stl, .gltf, .glb).

    Returns ``(vertices, faces)``: (n, 3) float64 positions in file order (STL: unique
    positions; glTF: every primitive instance of the default scene, transforms applied) and
    (m, 3) uint32 triangles (polygons fan-triangulated, degenerate triangles dropped), so that
    ``bake(*load(path))`` equals ``bake_file(path)``. Raises ``OSError`` when the file cannot
    be read, :class:`MeshError` when it is malformed.
    """
    return _obscura.load(_os.fspath(path))


@_with_options
def bake_texture(vertices, faces, uvs, face_uvs, size, *, dilate=None, subset=None,
                 wrap="repeat", overlap="mean", texel_step=None, texel_agree=None, options,
                 progress=None):
    if subset is not None:
        subset = _array(subset, "subset")
        if subset.ndim != 1:
            raise ValueError(f"subset must be a 1-D array of face rows, got shape {subset.shape}")
        subset = subset.reshape(-1, 1)
    return _obscura.bake_texture_arrays(
        *_mesh_arrays(vertices, faces),
        _array(uvs, "uvs"),
        _array(face_uvs, "face_uvs"),
        int(size),
        dilate,
        options,
        progress,
        subset,
        str(wrap),
        str(overlap),
        None if texel_step is None else int(texel_step),
        None if texel_agree is None else float(texel_agree),
    )


bake_texture.__doc__ = (
    """Bakes ambient occlusion into a size × size texture (lightmap) over a UV layout:
    ``obscura bake --texture SIZE`` for arrays.

    Parameters
    ----------
    vertices, faces
        As for :func:`bake`.
    uvs : (k, 2) float32 or float64 array
        Texture coordinates in OBJ's, Blender's and trimesh's convention: (0, 0) the
        bottom-left corner of the image, v upwards.
    face_uvs : integer array of the shape of ``faces``
        ``face_uvs[f, c]`` is the row of ``uvs`` for corner c of face f (UVs per face corner,
        so seams are allowed). For per-vertex UVs (trimesh's ``visual.uv``) pass ``faces``.
    size : int
        Texture side in texels, 1..16384.
    dilate : int, optional
        Texels to grow the values past the UV islands' borders (a bake margin). Default:
        ``obscura.DEFAULTS["dilate"]`` (16).
    subset : 1-D integer array, optional
        Rows of ``faces`` whose UV layout the texture covers (any order, repeats allowed;
        ``numpy.flatnonzero(mask)`` for a boolean mask), while every face of the mesh
        occludes: the texture of one object of a scene, occluded by the whole scene (pass
        the scene's concatenated triangles and that object's rows). The UVs of the other
        faces are not read (any in-range ``face_uvs`` do), and UV overlaps are checked among
        the subset's faces only. Default (None): every face, the same texture as listing
        them all, bit for bit. An index past the faces is a ValueError.
    wrap : {"repeat", "mirror", "clamp"}
        How the texture will be sampled where UVs leave [0, 1] (``--wrap``): ``"repeat"``
        (default, as Blender and most engines read a bare UV) folds every tile onto the
        texture, ``"mirror"`` mirrors every other tile, ``"clamp"`` bakes only [0, 1].
    overlap : {"mean", "open", "nearest", "refuse"}
        What a texel holds that several surfaces share (mirrored or reused UV islands,
        ``--overlap``): the mean of their AO (default), the most open one's, one surface's,
        or a ValueError. Shared texels are counted in a ``UserWarning``.
    texel_step : int, optional
        ``--texel-step``: trace every N-th texel across and down first (a power of two,
        2..64), then finer only where neighbours disagree or cross a chart border, a crease
        or shared texels, interpolating the rest; 1 traces every texel. Default (None): 8
        with the ray tracer (the default method), every texel with the disk and point-based
        methods.
    texel_agree : float, optional
        ``--texel-agree``: how far apart (accessibility) traced neighbours may be for the
        texels between them to be interpolated. Default: the tolerance, else 0.03.
"""
    + _OPTIONS_DOC
    + """
    Returns
    -------
    numpy.ndarray
        float32, shape (size, size), ``image[row, column]`` with row 0 the top of the image
        (v = 1), as PNG, PIL and matplotlib's ``imshow`` lay images out; texels no triangle
        covers (beyond the margin) are 1.0. Flip the rows (``image[::-1]``) for Blender's
        ``Image.pixels``, which start at the bottom row.
    """
)


def compare(truth, candidate):
    """Error metrics of ``candidate`` against ``truth``: ``obscura compare --json``.

    Each argument is a 1-D float array (one value per vertex) or a path to a raw ``.f32``
    file or to one of obscura's ``.ply``/``.obj``/``.glb`` outputs. Vertices NaN in either
    are left out of the metrics and counted. Returns a dict: ``count``, ``compared``,
    ``nan_truth_only``, ``nan_candidate_only``, ``nan_both``, ``rmse``, ``mae``,
    ``mean_signed_error`` (positive: the candidate is too open), ``max_abs_error``,
    ``p99_abs_error``, ``pearson``.
    """

    def arg(x, name):
        if isinstance(x, (str, _os.PathLike)):
            return _os.fspath(x)
        return _array(x, name)

    return _json.loads(_obscura.compare_values(arg(truth, "truth"), arg(candidate, "candidate")))

from obscura import distributed  # noqa: E402  (obscura.distributed: Dask and Ray drivers)
