# Type stubs of the public API. Shapes: n vertices, m faces (triangles), d channels.
import os
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, os.PathLike[str]]
_Floats = npt.NDArray[np.float32] | npt.NDArray[np.float64] | Sequence[Sequence[float]]
_Ints = npt.NDArray[np.int32] | npt.NDArray[np.int64] | Sequence[Sequence[int]]
_Labels = npt.NDArray[np.int32] | npt.NDArray[np.int64] | Sequence[int]

class SmcmrWarning(UserWarning): ...

class Segmentation:
    face_labels: npt.NDArray[np.int64]
    """(m,) part per face, 0 .. parts-1 (the benchmark's .seg)."""
    vertex_labels: npt.NDArray[np.int64]
    """(n,) cluster per vertex (step 2, before the face vote and clean-up)."""
    f: npt.NDArray[np.float64]
    """(n, d) shape function: eigenvectors in [-1, 1] (spectral) or SDF in [0, 1] (d = 1)."""
    u: npt.NDArray[np.float64]
    """(n, d) u*, the step-1 minimiser, units of f."""
    h: Optional[npt.NDArray[np.float64]]
    """(n,) mean curvature H in 1 / mesh units, when computed."""
    k: int
    """K asked for, or (k="auto") the K chosen."""
    k_auto: Optional[Dict[str, Any]]
    """k="auto": how K was chosen (k, k_max, penalty, criterion, cost, score); else None."""
    timings: Dict[str, float]
    """Wall seconds per stage."""
    params: Dict[str, Any]
    """Every effective parameter."""
    warnings: List[str]
    solver_log: List[Dict[str, Any]]
    @property
    def n_parts(self) -> int: ...

def segment(
    V: _Floats,
    F: _Ints,
    k: Optional[Union[int, Literal["auto"]]] = None,
    feature: Optional[Literal["spectral+sdf", "spectral", "sdf"]] = None,
    cache: Optional[_Path] = None,
    **params: Any,
) -> Segmentation:
    """V (n, 3) float32/float64 mesh units, F (m, 3) int32/int64; K default 4."""

def curvature(V: _Floats, F: _Ints, cache: Optional[_Path] = None) -> npt.NDArray[np.float64]:
    """(n,) signed mean curvature H, 1 / mesh units."""

def spectra(
    V: _Floats,
    F: _Ints,
    k: int = 8,
    affinity_sigma: float = 0.5,
    cache: Optional[_Path] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(values (k,) increasing, vectors (n, k) scaled to [-1, 1]); non-trivial pairs only."""

def sdf(
    V: _Floats,
    F: _Ints,
    rays: int = 24,
    cone: float = 120.0,
    normalized: bool = True,
    cache: Optional[_Path] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(per_vertex (n,), per_face (m,)): log-normalised to [0, 1], or raw mesh units."""

@overload
def solve(V: _Floats, F: _Ints, f: Any, return_log: Literal[False] = False, **params: Any) -> npt.NDArray[np.float64]: ...
@overload
def solve(V: _Floats, F: _Ints, f: Any, return_log: Literal[True], **params: Any) -> Tuple[npt.NDArray[np.float64], List[Dict[str, Any]]]: ...

def cluster(
    u: Any,
    k: Optional[int] = None,
    method: Literal["kmeans", "dp", "seeded"] = "kmeans",
    restarts: int = 4,
    seed: int = 1,
    seeds: Optional[Sequence[int]] = None,
) -> npt.NDArray[np.int64]:
    """u (n, d) or (n,) float -> (n,) labels 0 .. k-1."""

def read_mesh(path: _Path) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """(V (n, 3) float64, F (m, 3) int64 triangles)."""

def evaluate(labels: _Labels, human_labels: Sequence[_Labels], V: _Floats, F: _Ints) -> Dict[str, float]:
    """Keys "1-RI", "HD", "Rm", "Rf", "GCE", "LCE", "CD" (dimensionless; CD may be NaN)."""
