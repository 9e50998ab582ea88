"""Every bad input is a ValueError with a one-line message naming what is wrong."""

import numpy as np
import pytest

import smcmr
from conftest import tetra


def one_line(e):
    msg = str(e.value)
    assert "\n" not in msg and msg, msg
    return msg


@pytest.mark.parametrize("V, what", [
    (np.zeros((4, 3), dtype=np.int64), "shape (4, 3) and dtype int64"),
    (np.zeros((4, 2)), "shape (4, 2) and dtype float64"),
    (np.zeros(12), "shape (12,) and dtype float64"),
    (np.zeros((4, 3), dtype=np.float16), "dtype float16"),
    (np.zeros((4, 3), dtype=np.complex128), "dtype complex128"),
])
def test_bad_vertices(V, what):
    _, F = tetra()
    with pytest.raises(ValueError) as e:
        smcmr.segment(V, F)
    msg = one_line(e)
    assert msg.startswith("V must be an (n, 3) array of float32 or float64") and what in msg, msg


@pytest.mark.parametrize("F, what", [
    (np.zeros((4, 3)), "shape (4, 3) and dtype float64"),
    (np.zeros((4, 4), dtype=np.int64), "shape (4, 4) and dtype int64"),
    (np.zeros((4, 3), dtype=np.uint8), "dtype uint8"),
])
def test_bad_faces(F, what):
    V, _ = tetra()
    for fn in (smcmr.segment, smcmr.curvature, smcmr.sdf):
        with pytest.raises(ValueError) as e:
            fn(V, F)
        msg = one_line(e)
        assert msg.startswith("F must be an (m, 3) array of int32 or int64") and what in msg, msg


def test_not_an_array():
    _, F = tetra()
    with pytest.raises(ValueError, match="V must be .* got shape \\(2,\\) and dtype <U1"):
        smcmr.segment(["a", "b"], F)


def test_negative_and_out_of_range_indices():
    V, F = tetra()
    bad = F.copy()
    bad[2, 1] = -1
    with pytest.raises(ValueError, match=r"^F\[2, 1\] = -1 is negative$"):
        smcmr.segment(V, bad)
    bad[2, 1] = 4
    with pytest.raises(ValueError, match=r"^F\[2, 1\] = 4 is out of range: V's vertex count has 4$"):
        smcmr.curvature(V, bad.astype(np.int32))
    bad[2, 1] = 2**40
    with pytest.raises(ValueError, match="out of range"):
        smcmr.spectra(V, bad)


def test_non_finite_coordinates():
    V, F = tetra()
    V[1, 2] = np.nan
    with pytest.raises(ValueError, match="^V: row 1 has a non-finite value"):
        smcmr.segment(V, F)


def test_unknown_and_bad_parameters():
    V, F = tetra()
    with pytest.raises(ValueError, match="unknown field `alpah`"):
        smcmr.segment(V, F, alpah=3)
    with pytest.raises(ValueError, match=r"--p must be in \(0, 2\], got 5"):
        smcmr.segment(V, F, p=5.0)
    with pytest.raises(ValueError, match="-k must be between 1 and 1000, got 0"):
        smcmr.segment(V, F, k=0)
    with pytest.raises(ValueError, match="unknown variant `fancy`"):
        smcmr.segment(V, F, feature="fancy")
    with pytest.raises(ValueError, match="invalid type"):
        smcmr.segment(V, F, eigs="many")
    with pytest.raises(ValueError, match="^tol must be a finite number, got NaN$"):
        smcmr.segment(V, F, tol=float("nan"))
    with pytest.raises(ValueError, match=r"-d must be between 1 and --eigs \(15\), got 20"):
        smcmr.segment(V, F, d=20, eigs=15)
    with pytest.raises(ValueError, match="--eigs must be between 1 and 200, got 0"):
        smcmr.segment(V, F, eigs=0)


def test_a_stage_failure_names_the_stage():
    # a tetrahedron has 4 vertices: k-means cannot make 5 non-empty clusters
    V, F = tetra()
    with pytest.raises(ValueError) as e:
        smcmr.segment(V, F, k=5, eigs=2)
    assert one_line(e).startswith("<arrays>: ")


def test_solve_and_cluster_errors():
    V, F = tetra()
    with pytest.raises(ValueError, match="f has 3 rows, but V has 4 vertices"):
        smcmr.solve(V, F, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="f must be an \\(n, d\\) or \\(n,\\) array of float32 or float64, got shape \\(4, 2\\) and dtype int64"):
        smcmr.solve(V, F, np.zeros((4, 2), dtype=np.int64))
    with pytest.raises(ValueError, match="^rays has no effect here"):
        smcmr.solve(V, F, np.zeros(4), rays=3)
    with pytest.raises(ValueError, match="^d has no effect here"):
        smcmr.solve(V, F, np.zeros(4), d=1)
    u = np.arange(8.0)
    with pytest.raises(ValueError, match="k is needed by method \"kmeans\""):
        smcmr.cluster(u)
    with pytest.raises(ValueError, match="method \"dp\" clusters one channel: u has 2 columns"):
        smcmr.cluster(np.zeros((8, 2)), 2, method="dp")
    with pytest.raises(ValueError, match=r"seeds\[1\] = 9 is out of range: u has 8 rows"):
        smcmr.cluster(u, method="seeded", seeds=[0, 9])
    with pytest.raises(ValueError, match="2 seeds given, but k = 3"):
        smcmr.cluster(u, 3, method="seeded", seeds=[0, 7])
    with pytest.raises(ValueError, match="method must be"):
        smcmr.cluster(u, 2, method="spectral")
    with pytest.raises(ValueError, match="exceeds|distinct"):
        smcmr.cluster(np.zeros(8), 2)


def test_evaluate_errors():
    V, F = tetra()
    with pytest.raises(ValueError, match="human segmentation 0"):
        smcmr.evaluate(np.zeros(4, np.int64), [np.zeros(3, np.int64)], V, F)
    with pytest.raises(ValueError, match=r"^human_labels\[0\]\[1\] = -2 is negative$"):
        smcmr.evaluate(np.zeros(4, np.int64), [np.array([0, -2, 0, 0])], V, F)
    with pytest.raises(ValueError, match="labels must be an \\(m,\\) array of int32 or int64"):
        smcmr.evaluate(np.zeros(4), [np.zeros(4, np.int64)], V, F)


def test_read_mesh_errors(tmp_path):
    with pytest.raises(ValueError, match="nope.off"):
        smcmr.read_mesh(tmp_path / "nope.off")
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    with pytest.raises(ValueError) as e:
        smcmr.read_mesh(bad)
    assert "bad.off" in one_line(e)
