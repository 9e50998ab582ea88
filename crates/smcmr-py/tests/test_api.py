"""The stage functions give exactly what segment() uses, on a benchmark mesh and on
procedural meshes; shapes, dtypes, value ranges; the GIL is released."""

import math
import threading
import time

import numpy as np
import pytest

import smcmr
from conftest import MESH_IDS, humans, uv_sphere

PARAM_NAMES = {
    "feature", "k", "k_max", "k_penalty", "d", "eigs", "affinity_sigma", "rays", "cone", "ray_backend", "p",
    "alpha", "beta", "boundary_sigma", "tol", "max_iter", "scheme", "outer", "cg_max",
    "method", "restarts", "seed", "seeds", "cleanup", "min_area", "sdf_weight",
    "refine", "refine_lambda", "crease_angle", "coupling",
}


@pytest.fixture(scope="module")
def bench(psb):
    return smcmr.read_mesh(psb / "off" / f"{MESH_IDS[1]}.off")


def test_read_mesh_shapes_and_dtypes(bench):
    V, F = bench
    assert V.dtype == np.float64 and V.ndim == 2 and V.shape[1] == 3
    assert F.dtype == np.int64 and F.ndim == 2 and F.shape[1] == 3
    assert F.min() == 0 and F.max() == V.shape[0] - 1


def test_k_auto_picks_k_and_matches_that_fixed_k(bench):
    V, F = bench
    a = smcmr.segment(V, F, k="auto")
    assert a.k_auto is not None and a.k == a.k_auto["k"] and 2 <= a.k <= 12
    assert a.params["k"] == "auto" and len(a.k_auto["score"]) == a.k_auto["k_max"]
    b = smcmr.segment(V, F, k=a.k)
    assert b.k_auto is None
    assert np.array_equal(a.face_labels, b.face_labels)
    with pytest.raises(ValueError, match="auto"):
        smcmr.segment(V, F, k="many")


def test_spectral_segmentation_is_its_stages(bench):
    V, F = bench
    n, m = V.shape[0], F.shape[0]
    seg = smcmr.segment(V, F, k=4, feature="spectral")
    assert seg.face_labels.shape == (m,) and seg.face_labels.dtype == np.int64
    assert seg.vertex_labels.shape == (n,) and seg.vertex_labels.dtype == np.int64
    assert seg.f.shape == (n, 8) and seg.u.shape == (n, 8) and seg.f.dtype == np.float64
    assert seg.h.shape == (n,)
    assert set(seg.params) == PARAM_NAMES
    assert all(v is not None for v in seg.params.values())
    assert (seg.params["k"], seg.params["d"], seg.params["alpha"], seg.params["method"]) == (4, 8, 10.0, "kmeans")
    assert {"curvature", "affinity", "spectra", "solve", "cluster", "labels"} <= set(seg.timings)
    assert all(isinstance(t, float) and t >= 0 for t in seg.timings.values())
    assert isinstance(seg.warnings, list) and all(isinstance(w, str) for w in seg.warnings)
    assert len(seg.solver_log) == 8

    assert np.array_equal(smcmr.curvature(V, F), seg.h)
    values, vectors = smcmr.spectra(V, F, k=15)
    assert values.shape == (15,) and vectors.shape == (n, 15)
    assert np.all(np.diff(values) >= 0) and values[0] > 0
    assert np.allclose(np.abs(vectors).max(axis=0), 1.0)
    # the segmentation computes the d = 8 pairs it reads (--eigs follows d): the default
    # spectra call is its stage, bit for bit; the first 8 of 15 agree to the solver's tol
    v8, f8 = smcmr.spectra(V, F)
    assert v8.shape == (8,) and np.array_equal(f8, seg.f)
    assert np.allclose(values[:8], v8, rtol=1e-8)
    assert np.allclose(np.abs(vectors[:, :8]), np.abs(seg.f), atol=1e-5)
    u = smcmr.solve(V, F, seg.f)
    assert np.array_equal(u, seg.u)
    assert np.array_equal(smcmr.cluster(u, 4), seg.vertex_labels)


def test_sdf_segmentation_is_its_stages(bench):
    V, F = bench
    seg = smcmr.segment(V, F, k=4, feature="sdf")
    assert seg.f.shape == (V.shape[0], 1) and seg.h is None
    assert (seg.params["alpha"], seg.params["method"], seg.params["cleanup"]) == (1.0, "dp", "k")
    pv, pf = smcmr.sdf(V, F)
    assert pv.shape == (V.shape[0],) and pf.shape == (F.shape[0],)
    assert 0.0 <= pv.min() and pv.max() <= 1.0 and 0.0 <= pf.min() and pf.max() <= 1.0
    raw_v, raw_f = smcmr.sdf(V, F, normalized=False)
    assert raw_v.min() > 0 and raw_v.max() < np.ptp(V, axis=0).max()  # mesh units
    assert np.array_equal(pv, seg.f[:, 0])
    u = smcmr.solve(V, F, pv, feature="sdf")  # 1-D in, 1-D out; alpha 1
    assert u.shape == pv.shape and np.array_equal(u, seg.u[:, 0])
    assert np.array_equal(smcmr.cluster(u, 4, method="dp"), seg.vertex_labels)


def test_float32_vertices_and_int32_faces(bench):
    V, F = bench
    V32 = V.astype(np.float32)
    a = smcmr.segment(V32, F.astype(np.int32), k=4)
    b = smcmr.segment(V32.astype(np.float64), F, k=4)
    assert np.array_equal(a.face_labels, b.face_labels) and np.array_equal(a.u, b.u)
    # strided views are read as the values they show
    c = smcmr.segment(np.asfortranarray(V), np.ascontiguousarray(F[:, ::-1])[:, ::-1], k=4)
    assert np.array_equal(c.face_labels, smcmr.segment(V, F, k=4).face_labels)


def test_default_k_is_four(bench):
    V, F = bench
    seg = smcmr.segment(V, F)
    assert seg.k == 4 and seg.params["k"] == 4
    assert np.array_equal(seg.face_labels, smcmr.segment(V, F, k=4).face_labels)


def test_parameters_reach_the_pipeline(bench):
    V, F = bench
    seg = smcmr.segment(V, F, k=3, feature="spectral", d=4, p=0.7, cleanup="none", scheme="exact")
    assert (seg.params["d"], seg.params["p"], seg.params["cleanup"], seg.params["scheme"]) == (4, 0.7, "none", "exact")
    assert seg.u.shape[1] == 4
    # cleanup none: the faces carry raw clusters, at most k of them
    assert len(np.unique(seg.face_labels)) <= 3
    assert np.array_equal(smcmr.solve(V, F, seg.f, p=0.7, scheme="exact"), seg.u)


def test_evaluate_against_the_humans(psb, bench):
    V, F = bench
    hs = humans(psb, MESH_IDS[1])
    scores = smcmr.evaluate(hs[0], [hs[0]], V, F)
    assert set(scores) == {"1-RI", "HD", "Rm", "Rf", "GCE", "LCE", "CD"}
    assert all(scores[k] == 0.0 for k in ("1-RI", "HD", "Rm", "Rf", "GCE", "LCE"))
    seg = smcmr.segment(V, F, k=4)
    s = smcmr.evaluate(seg.face_labels, hs, V, F)
    assert 0 < s["1-RI"] < 0.5 and 0 < s["HD"] < 0.5 and math.isclose(s["HD"], (s["Rm"] + s["Rf"]) / 2)
    # a single part has no cut: CD undefined
    one = smcmr.evaluate(np.zeros(F.shape[0], dtype=np.int64), hs[:1], V, F)
    assert math.isnan(one["CD"])


def test_cluster_methods():
    u = np.concatenate([np.zeros(10), np.ones(10), np.full(10, 5.0)])
    assert smcmr.cluster(u, 3, method="dp").tolist() == [0] * 10 + [1] * 10 + [2] * 10
    km = smcmr.cluster(np.stack([u, -u], axis=1), 3)
    assert km.tolist() == [0] * 10 + [1] * 10 + [2] * 10  # renumbered by first occurrence
    seeded = smcmr.cluster(u, method="seeded", seeds=[25, 0])
    assert seeded.tolist() == [1] * 20 + [0] * 10
    a = smcmr.cluster(np.random.default_rng(3).normal(size=(200, 2)), 5, seed=7)
    b = smcmr.cluster(np.random.default_rng(3).normal(size=(200, 2)), 5, seed=7)
    assert np.array_equal(a, b) and a.dtype == np.int64


def test_sphere_from_arrays():
    V, F = uv_sphere()
    H = smcmr.curvature(V, F)
    # unit sphere: H = 1 away from the poles (positive: outward orientation)
    assert np.allclose(np.median(H), 1.0, atol=0.05)
    seg = smcmr.segment(V, F, k=2)
    assert seg.face_labels.shape == (F.shape[0],)


def test_the_gil_is_released_during_segment(bench):
    V, F = bench
    span = {}

    def work():
        span["start"] = time.perf_counter()
        span["seg"] = smcmr.segment(V, F, k=4, eigs=30, d=12)
        span["end"] = time.perf_counter()

    t = threading.Thread(target=work)
    stamps = []
    t.start()
    while t.is_alive():
        stamps.append(time.perf_counter())
    t.join()
    assert "seg" in span
    # the middle half of the call is spent in Rust; with the GIL held there, this thread
    # could not run a single bytecode meanwhile
    a, b = span["start"], span["end"]
    lo, hi = a + (b - a) / 4, b - (b - a) / 4
    inside = sum(lo <= s <= hi for s in stamps)
    assert inside > 100, (inside, b - a)


def test_stage_function_defaults_are_the_pipeline_defaults():
    # the wrappers spell their defaults as Python literals (for help() and the stubs);
    # they must be the values segment() uses when nothing is given
    import inspect
    V, F = uv_sphere()
    used = smcmr.segment(V, F, k=2).params
    default = lambda fn, name: inspect.signature(fn).parameters[name].default
    # sdf() computes the sdf mode's field: 24 rays; the default spectral+sdf casts 10
    sdf_mode = smcmr.segment(V, F, k=2, feature="sdf").params
    assert default(smcmr.sdf, "rays") == sdf_mode["rays"] == 24
    assert used["rays"] == 10
    assert default(smcmr.sdf, "cone") == used["cone"]
    assert default(smcmr.spectra, "affinity_sigma") == used["affinity_sigma"]
    assert default(smcmr.cluster, "restarts") == used["restarts"]
    assert default(smcmr.cluster, "seed") == used["seed"]
