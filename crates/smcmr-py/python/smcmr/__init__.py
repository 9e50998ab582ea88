"""Triangle-mesh segmentation with the SMCMR variational method.

Python bindings of the ``smcmr`` Rust workspace. Meshes are numpy arrays: ``V`` of
shape ``(n, 3)`` (float32 or float64, mesh units) and ``F`` of shape ``(m, 3)`` (int32 or
int64 vertex indices, each triangle its own face). Every function validates its input
and raises :class:`ValueError` carrying the pipeline's one-line message on any failure
(bad arrays, absurd parameters, a failing stage); computations run with the GIL
released.

Parameters are spelled as in the CLI's manifests (``snake_case``): ``d``, ``eigs``,
``affinity_sigma``, ``rays``, ``cone``, ``ray_backend``, ``p``, ``alpha``, ``beta``,
``boundary_sigma``, ``tol``, ``max_iter``, ``scheme``, ``outer``, ``cg_max``, ``method``,
``restarts``, ``seed``, ``seeds``, ``cleanup``, ``min_area``. The pipeline's error
messages name them as the CLI spells them (``--boundary-sigma``, ``-d``).
"""

from __future__ import annotations

import os
import warnings as _warnings
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _smcmr
from ._smcmr import __version__

__all__ = [
    "Segmentation",
    "SmcmrWarning",
    "segment",
    "curvature",
    "spectra",
    "sdf",
    "solve",
    "cluster",
    "read_mesh",
    "evaluate",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]


class SmcmrWarning(UserWarning):
    """A non-fatal warning of a stage (eigensolver, SDF rays that missed)."""


def _arr(x: Any) -> Any:
    # lists and tuples become arrays with numpy's own dtype; arrays (and subclasses such
    # as trimesh's TrackedArray) pass through unchanged, so their dtype is checked as is
    return x if isinstance(x, np.ndarray) else np.asarray(x)


def _path(p: Optional[PathLike]) -> Optional[str]:
    return None if p is None else os.fspath(p)


def _warn(ws: Sequence[str]) -> None:
    for w in ws:
        _warnings.warn(w, SmcmrWarning, stacklevel=3)


class Segmentation:
    """The result of :func:`segment`.

    Attributes
    ----------
    face_labels : numpy.ndarray, shape (m,), int64
        Part of each face (row of ``F``), ``0 .. parts-1``: the benchmark's ``.seg``.
    vertex_labels : numpy.ndarray, shape (n,), int64
        Cluster of each vertex (step 2, before the vertex-to-face vote and clean-up).
    f : numpy.ndarray, shape (n, d), float64
        The shape function: ``d`` spectral channels (eigenvectors scaled to [-1, 1]) or
        one SDF channel (normalised to [0, 1]).
    u : numpy.ndarray, shape (n, d), float64
        u*, the minimiser of step 1, channel by channel (units of ``f``).
    h : numpy.ndarray, shape (n,), float64, or None
        Mean curvature H (1 / mesh units) when the run computed it (spectral mode, or
        ``beta > 0``).
    k : int
        K, the number of parts asked for (with ``k="auto"``, the K chosen).
    k_auto : dict or None
        With ``k="auto"``: how K was chosen (``k``, ``k_max``, ``penalty``, ``criterion``,
        ``cost`` = W(K)/W(1) and ``score`` = cost + penalty K for K = 1, 2, ...); else None.
    timings : dict[str, float]
        Wall seconds per stage (``graph``, ``curvature``, ``affinity``, ``spectra``,
        ``sdf``, ``solve``, ``cluster``, ``labels``; stages the run did not need are
        absent), cache look-ups included.
    params : dict[str, Any]
        Every effective parameter, mode-dependent defaults filled in (what the CLI's
        ``NAME.json`` records under ``params``).
    warnings : list[str]
        Non-fatal warnings, one line each (eigensolver, missed rays, a part count other
        than K, cache entries that could not be written).
    solver_log : list[dict]
        Per-channel solver logs (energy J and relative change per iteration).
    """

    __slots__ = ("face_labels", "vertex_labels", "f", "u", "h", "k", "k_auto", "timings",
                 "params", "warnings", "solver_log")

    def __init__(self, d: Dict[str, Any]) -> None:
        for name in self.__slots__:
            setattr(self, name, d[name])

    @property
    def n_parts(self) -> int:
        """Number of distinct face labels (may differ from K; see ``warnings``)."""
        return int(np.unique(self.face_labels).size)

    def __repr__(self) -> str:
        return (f"Segmentation(k={self.k}, parts={self.n_parts}, "
                f"faces={self.face_labels.size}, vertices={self.vertex_labels.size}, "
                f"feature={self.params.get('feature')!r})")


def segment(V: Any, F: Any, k: Optional[Union[int, str]] = None, feature: Optional[str] = None,
            cache: Optional[PathLike] = None, **params: Any) -> Segmentation:
    """Segments the mesh ``(V, F)`` into ``k`` parts.

    Parameters
    ----------
    V : array_like, shape (n, 3), float32 or float64
        Vertex positions (mesh units).
    F : array_like, shape (m, 3), int32 or int64
        Triangles as vertex indices ``0 .. n-1``.
    k : int or "auto", optional
        Number of parts K (1 .. 1000); default 4, as the CLI's ``-k``. ``"auto"``: step 2
        picks K in 2 .. ``k_max`` (parameter, default 12) minimising the penalised k-means
        cost W(K)/W(1) + ``k_penalty`` K (see the CLI's ``-k auto``).
    feature : {"spectral+sdf", "spectral", "sdf"}, optional
        The shape function f: both (the CLI's default), eigenvectors of the affinity
        Laplacian, or the shape diameter function. ``None``: the CLI's default.
    cache : str or os.PathLike, optional
        Cache directory for stage artifacts, shared with the CLI's ``--cache`` (same
        keys: a mesh given as arrays and the same mesh read from a file share entries).
    **params
        Any pipeline parameter (see the module docstring); an unknown name, a wrong type
        or an absurd value raises ValueError naming it.

    Returns
    -------
    Segmentation

    Raises
    ------
    ValueError
        Bad arrays (naming the argument, its shape and dtype), negative or out-of-range
        indices, non-finite coordinates, bad parameters, or a failing stage.
    """
    params = dict(params) if feature is None else dict(params, feature=feature)
    d = _smcmr.segment(_arr(V), _arr(F), k, params, _path(cache))
    return Segmentation(d)


def curvature(V: Any, F: Any, cache: Optional[PathLike] = None) -> np.ndarray:
    """Signed mean curvature per vertex, ``H = -(L X . N) / 2`` (cotangent Laplacian,
    mixed Voronoi areas).

    Returns
    -------
    numpy.ndarray, shape (n,), float64
        H in 1 / mesh units (positive on convex regions of an outward-oriented mesh).
    """
    return _smcmr.curvature(_arr(V), _arr(F), _path(cache))


def spectra(V: Any, F: Any, k: int = 8, affinity_sigma: float = 0.5,
            cache: Optional[PathLike] = None) -> Tuple[np.ndarray, np.ndarray]:
    """The ``k`` smallest non-trivial eigenpairs of the affinity Laplacian (2.1)-(2.2)
    (the CLI's ``--eigs``, whose default is the spectral channels step 1 reads: 8 in the spectral mode, 6 in spectral+sdf; the
    paper computes 15); the constant eigenvector is left out.

    Returns
    -------
    values : numpy.ndarray, shape (k,), float64
        Eigenvalues, increasing (dimensionless).
    vectors : numpy.ndarray, shape (n, k), float64
        Column ``j`` is the eigenvector of ``values[j]``, scaled to [-1, 1] with a fixed
        sign. Fewer than ``k`` columns (with an :class:`SmcmrWarning`) when the solver
        found fewer.
    """
    values, vectors, ws = _smcmr.spectra(_arr(V), _arr(F), k, affinity_sigma, _path(cache))
    _warn(ws)
    return values, vectors


def sdf(V: Any, F: Any, rays: int = 24, cone: float = 120.0, normalized: bool = True,
        cache: Optional[PathLike] = None) -> Tuple[np.ndarray, np.ndarray]:
    """Shape diameter function: ``rays`` rays per cone of ``cone`` degrees into the
    inside of the mesh, robust mean of their lengths.

    Returns
    -------
    per_vertex : numpy.ndarray, shape (n,), float64
    per_face : numpy.ndarray, shape (m,), float64
        With ``normalized=True`` (default) log-normalised to [0, 1] (Shapira et al.;
        dimensionless, the f of ``feature="sdf"``); with ``normalized=False`` the raw
        robust mean length in mesh units. Faces no ray hit from take their neighbours'
        values (with an :class:`SmcmrWarning`).
    """
    pv, pf, ws = _smcmr.sdf(_arr(V), _arr(F), rays, cone, normalized, _path(cache))
    _warn(ws)
    return pv, pf


def solve(V: Any, F: Any, f: Any, return_log: bool = False, **params: Any) -> Any:
    """Step 1: replaces each channel of ``f`` by the minimiser u* of the energy J.

    Parameters
    ----------
    f : array_like, shape (n, d) or (n,), float32 or float64
        The shape function, one row per vertex.
    return_log : bool
        Also return the per-channel solver logs.
    **params
        Solver parameters: ``p``, ``alpha`` (default 10, or 1 with ``feature="sdf"``),
        ``beta`` (> 0: adaptive, reads the mesh's curvature), ``boundary_sigma``, ``tol``,
        ``scheme`` ("irls", "pfb", "exact"), ``outer``, ``cg_max`` (irls), ``max_iter``
        (pfb, exact), ``feature`` (default "spectral"; only selects the defaults of alpha,
        1 with "sdf", and of outer, 2 with "spectral+sdf", else 3). Any other parameter
        raises ValueError.

    Returns
    -------
    numpy.ndarray, float64, the shape of ``f`` (units of ``f``); with ``return_log``
    a tuple ``(u, log)``.
    """
    f = _arr(f)
    u, log = _smcmr.solve(_arr(V), _arr(F), f, params)
    if getattr(f, "ndim", 2) == 1:
        u = u[:, 0]
    return (u, log) if return_log else u


def cluster(u: Any, k: Optional[int] = None, method: str = "kmeans", restarts: int = 4,
            seed: int = 1, seeds: Optional[Sequence[int]] = None) -> np.ndarray:
    """Step 2: clusters the rows of ``u`` into ``k`` groups.

    Parameters
    ----------
    u : array_like, shape (n, d) or (n,), float32 or float64
    k : int
        Number of clusters (not needed by ``method="seeded"``, which makes one per seed).
    method : {"kmeans", "dp", "seeded"}
        k-means++ with ``restarts`` seeded restarts (``seed``); exact optimal 1-D
        thresholds (``d = 1`` only); or the paper's (5.1), one cluster per seed vertex.
    seeds : sequence of int, optional
        Seed vertices (rows of ``u``) for ``method="seeded"``.

    Returns
    -------
    numpy.ndarray, shape (n,), int64
        Label of each row, ``0 .. k-1`` (k-means renumbers by first occurrence).
    """
    return _smcmr.cluster(_arr(u), k, method, restarts, seed, seeds)


def read_mesh(path: PathLike) -> Tuple[np.ndarray, np.ndarray]:
    """Reads ``.off``, ``.obj``, ``.ply`` or ``.stl`` (by extension).

    Returns
    -------
    V : numpy.ndarray, shape (n, 3), float64
        Vertex positions (the file's units).
    F : numpy.ndarray, shape (m, 3), int64
        Triangles; polygons are fan-triangulated, so ``m`` may exceed the file's face
        count (for triangle meshes, such as the benchmark's, it is the file's faces).
    """
    return _smcmr.read_mesh(os.fspath(path))


def evaluate(labels: Any, human_labels: Sequence[Any], V: Any, F: Any) -> Dict[str, float]:
    """Princeton benchmark scores of ``labels`` against human segmentations, each the
    mean over the humans.

    Parameters
    ----------
    labels : array_like, shape (m,), int32 or int64
        One label per face (e.g. ``segment(...).face_labels``).
    human_labels : sequence of array_like, each shape (m,), int32 or int64
    V, F : the mesh, as in :func:`segment`.

    Returns
    -------
    dict[str, float]
        ``"1-RI"`` (Rand index error), ``"HD"`` (Hamming distance, area-weighted),
        ``"Rm"``, ``"Rf"`` (its missing and false-alarm rates), ``"GCE"``, ``"LCE"``
        (consistency errors, area variant), ``"CD"`` (cut discrepancy / average radius;
        NaN when no segmentation has a cut). All dimensionless, lower is better.
    """
    return _smcmr.evaluate(_arr(labels), [_arr(h) for h in human_labels], _arr(V), _arr(F))
