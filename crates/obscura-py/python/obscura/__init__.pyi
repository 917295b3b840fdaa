"""Type stubs of the obscura package (see its docstrings for units and defaults)."""

from os import PathLike
from typing import Any, Callable, Literal, Optional, Protocol, Tuple, TypedDict, Union, overload

from typing_extensions import Unpack

import numpy as np
import numpy.typing as npt

__version__: str
DEFAULTS: dict

class MeshError(ValueError):
    """A mesh file that was read but is malformed; the message names the file."""

class _TrimeshLike(Protocol):
    vertices: Any
    faces: Any

class _Open3DLike(Protocol):
    vertices: Any
    triangles: Any

_Path = Union[str, PathLike]
_Vertices = npt.ArrayLike
_Faces = npt.ArrayLike
_Progress = Callable[[int, int], Any]
_Preset = str  # obscura.DEFAULTS["presets"]: the library names them
_Method = Literal["octree", "brute", "hierarchy", "rays", "point-based"]
_Orientation = Literal["warn", "auto", "keep"]
_Values = npt.NDArray[np.float32]

class _Options(TypedDict, total=False):
    """The keyword options every bake function takes (see :func:`bake`'s docstring)."""

    preset: Optional[_Preset]
    method: Optional[_Method]
    range: Union[str, float, None]
    rays: Optional[int]
    passes: Optional[int]
    threads: Optional[int]
    flip_normals: bool
    orientation: Optional[_Orientation]
    progress: Optional[_Progress]

_Mesh = Union[_Vertices, _TrimeshLike, _Open3DLike]

@overload
def bake(
    vertices: _Mesh,
    faces: Optional[_Faces] = None,
    *,
    return_report: Literal[False] = False,
    **options: Unpack[_Options],
) -> _Values: ...
@overload
def bake(
    vertices: _Mesh,
    faces: Optional[_Faces] = None,
    *,
    return_report: Literal[True],
    **options: Unpack[_Options],
) -> Tuple[_Values, dict]: ...
def bake_file(path: _Path, **options: Any) -> Union[_Values, Tuple[_Values, dict]]: ...
def load(path: _Path) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.uint32]]: ...
def bake_texture(
    vertices: _Mesh,
    faces: Optional[_Faces],
    uvs: npt.ArrayLike,
    face_uvs: npt.ArrayLike,
    size: int,
    *,
    dilate: Optional[int] = None,
    subset: Optional[npt.ArrayLike] = None,
    wrap: Literal["repeat", "mirror", "clamp"] = "repeat",
    overlap: Literal["mean", "open", "nearest", "refuse"] = "mean",
    **options: Unpack[_Options],
) -> npt.NDArray[np.float32]: ...
def compare(
    truth: Union[npt.ArrayLike, _Path], candidate: Union[npt.ArrayLike, _Path]
) -> dict: ...
