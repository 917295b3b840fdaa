"""Tiled bakes on an existing distributed engine: Dask or Ray, whichever the caller passes.

A bake of one mesh file is split into ``tiles`` independent tasks (tile K of N: the receivers
of a deterministic spatial split of the bounding box, balanced by vertex count, with the
emitters and occluders within range of the tile). Each task returns a *part* (bytes: the tile's
vertex indices and values, the options and the input's SHA-256); :func:`merge` joins the parts
and refuses parts of other inputs or options. The merged values are **bit-identical** to
``obscura.bake_file(path, **options)`` (and to the CLI's ``--raw``) for every method, tile count
and scheduling: per-vertex seeds make the rays independent of which task traced them.

    >>> from dask.distributed import Client, LocalCluster
    >>> client = Client(LocalCluster(n_workers=2, processes=True))
    >>> ao = obscura.distributed.bake("scan.ply", tiles=8, client=client)

    >>> import ray; ray.init()
    >>> ao = obscura.distributed.bake("scan.ply", tiles=8, client=ray)

The tasks receive the *path*, not the mesh: on a real cluster put the input on storage every
worker sees under the same path (NFS, a shared volume, or a copy per node) — Dask on
Kubernetes or Slurm (``dask_kubernetes``, ``dask_jobqueue.SLURMCluster``) or a Ray cluster
(``ray.init(address="auto")``) run the same code. For meshes larger than one worker's memory,
write chunk files with ``obscura tile INPUT --tiles N -o DIR`` and bake those with the CLI
(``docs/large-meshes.md``). Each task uses all of its worker's cores unless ``threads`` is given.
"""

from __future__ import annotations

import os as _os

import numpy as _np

from obscura import _obscura
from obscura import _options_from_keywords

__all__ = ["bake", "bake_tile", "merge"]


def bake_tile(path, index: int, count: int, **options) -> bytes:
    """Tile ``index`` of ``count`` (from 0) of the mesh file at ``path``, as part bytes.

    Takes the keyword options of :func:`obscura.bake` (``preset``, ``method``, ``range``,
    ``rays``, ``passes``, ``threads``, ``flip_normals``, ``orientation``). The bytes are those
    ``obscura bake PATH --tile K/N --part FILE`` writes. Raises ``ValueError`` for a bad tile
    number or options, ``OSError``/:class:`obscura.MeshError` for the file.
    """
    return _obscura.bake_tile_part(_os.fspath(path), int(index), int(count),
                                   _options_from_keywords("bake_tile", options))


def merge(parts, path=None) -> _np.ndarray:
    """The float32 per-vertex values of the parts of one bake (bytes, in any order).

    With ``path``, every part must be of that file (its SHA-256). Raises ``ValueError`` when a
    tile is missing or given twice, or the parts come from different inputs or options.
    """
    blobs = [bytes(p) for p in parts]
    return _obscura.merge_parts(blobs, None if path is None else _os.fspath(path))


def _is_dask(client) -> bool:
    return hasattr(client, "submit") and hasattr(client, "gather")


def _is_ray(client) -> bool:
    return getattr(client, "__name__", "") == "ray" and hasattr(client, "remote")


def bake(path, tiles: int, client=None, **options) -> _np.ndarray:
    """Bakes the mesh file at ``path`` as ``tiles`` tasks and merges them.

    ``client``: a ``dask.distributed.Client`` (tasks go through ``client.submit``), the
    ``ray`` module after ``ray.init()`` (tasks are ``ray.remote`` functions), or ``None`` (the
    tasks run here, one after another). Other keyword options are those of
    :func:`obscura.bake`. Returns what ``obscura.bake_file(path, **options)`` returns, bit for
    bit.
    """
    path = _os.path.abspath(_os.fspath(path))
    tiles = int(tiles)
    if tiles < 1:
        raise ValueError(f"tiles must be at least 1, got {tiles}")
    _options_from_keywords("bake", options)  # bad options fail here, before any task is sent
    if not _os.path.exists(path):
        raise FileNotFoundError(f"{path}: No such file or directory")
    if client is None:
        parts = [bake_tile(path, k, tiles, **options) for k in range(tiles)]
    elif _is_dask(client):
        futures = [client.submit(bake_tile, path, k, tiles, pure=False, **options)
                   for k in range(tiles)]
        parts = client.gather(futures)
    elif _is_ray(client):
        task = client.remote(bake_tile)
        parts = client.get([task.remote(path, k, tiles, **options) for k in range(tiles)])
    else:
        raise TypeError("client must be a dask.distributed.Client, the ray module, or None; "
                        f"got {type(client).__name__}")
    return merge(parts, path)
