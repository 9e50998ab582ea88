"""Labels equal the CLI's bit for bit: `smcmr segment MESH -k K --seg-only -o DIR` against
segment(read_mesh(MESH)), in both modes, on small benchmark meshes; and the cache
directory is shared with the CLI's (same keys)."""

import subprocess

import numpy as np
import pytest

import smcmr
from conftest import MESH_IDS, read_seg


def run_cli(binary, *args):
    r = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"{binary} {' '.join(map(str, args))} failed:\n{r.stderr}"
    return r


@pytest.mark.parametrize("feature", ["spectral", "sdf", "spectral+sdf"])
@pytest.mark.parametrize("mesh_id", MESH_IDS)
def test_face_labels_equal_the_cli(psb, k_mode, smcmr_bin, tmp_path, mesh_id, feature):
    path = psb / "off" / f"{mesh_id}.off"
    k = k_mode[mesh_id]
    run_cli(smcmr_bin, "segment", path, "-k", k, "--feature", feature, "--seg-only", "-q", "-o", tmp_path)
    cli = read_seg(tmp_path / f"{mesh_id}.seg")
    V, F = smcmr.read_mesh(path)
    seg = smcmr.segment(V, F, k=k, feature=feature)
    assert seg.face_labels.shape == cli.shape == (F.shape[0],)
    assert np.array_equal(seg.face_labels, cli), (
        f"{mesh_id} {feature}: {np.count_nonzero(seg.face_labels != cli)} of {cli.size} faces differ")
    assert seg.params["k"] == k and seg.params["feature"] == feature


def write_off(path, V, F):
    # the same values as the benchmark file, other bytes (spacing, digits)
    lines = ["OFF", f"{len(V)}  {len(F)}  0"]
    lines += ["  ".join("%.17g" % c for c in v) for v in V]
    lines += ["3  " + "  ".join(str(i) for i in f) for f in F]
    path.write_text("\n".join(lines) + "\n")


def test_cache_directory_is_shared_with_the_cli(psb, smcmr_bin, tmp_path):
    path = psb / "off" / f"{MESH_IDS[0]}.off"
    V, F = smcmr.read_mesh(path)
    # The cache keys meshes by geometry (pipeline::stages::mesh_digest), so a mesh given
    # as arrays shares entries with the same mesh read from a file. A CLI that keys meshes
    # by file bytes (the pre-refactor binary) cannot share them: detect it by running it
    # on two files with the same mesh and different bytes.
    probe = tmp_path / "probe"
    run_cli(smcmr_bin, "segment", path, "--seg-only", "-q", "--cache", probe, "-o", tmp_path / "p1")
    before = set(probe.iterdir())
    copy = tmp_path / "copy.off"
    write_off(copy, V, F)
    run_cli(smcmr_bin, "segment", copy, "--seg-only", "-q", "--cache", probe, "-o", tmp_path / "p2")
    if set(probe.iterdir()) != before:
        pytest.skip(f"{smcmr_bin} keys its cache by file bytes, not by geometry (pre-refactor CLI)")

    cache = tmp_path / "cache"
    seg = smcmr.segment(V, F, k=5, feature="spectral", cache=cache)
    entries = sorted(p.name for p in cache.iterdir())
    # curvature, affinity, spectra, solve, cluster, labels
    assert len(entries) == 6, entries
    # the CLI finds every entry: it computes nothing and adds no file
    r = run_cli(smcmr_bin, "segment", path, "-k", 5, "--feature", "spectral", "--seg-only", "-v",
                "--cache", cache, "-o", tmp_path / "out")
    assert sorted(p.name for p in cache.iterdir()) == entries, r.stderr
    assert np.array_equal(read_seg(tmp_path / "out" / f"{MESH_IDS[0]}.seg"), seg.face_labels)


def test_a_new_k_reuses_step_1_from_the_cache(psb, tmp_path):
    V, F = smcmr.read_mesh(psb / "off" / f"{MESH_IDS[0]}.off")
    cache = tmp_path / "cache"
    a = smcmr.segment(V, F, k=4, feature="spectral", cache=cache)
    first = set(p.name for p in cache.iterdir())
    b = smcmr.segment(V, F, k=6, feature="spectral", cache=cache)
    added = set(p.name for p in cache.iterdir()) - first
    assert len(first) == 6 and len(added) == 2, (first, added)  # only cluster and labels
    assert np.array_equal(a.u, b.u)
    # and the cached run gives what an uncached one gives
    assert np.array_equal(smcmr.segment(V, F, k=6, feature="spectral").face_labels, b.face_labels)
