"""Shared fixtures: the benchmark meshes (env SMCMR_PSB, the folder `unpack` prints) and
the smcmr CLI (env SMCMR_BIN, default target/release/smcmr under the repository root).
Tests that need one skip with a message saying how to provide it."""

import csv
import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[3]

# small benchmark meshes (about 1500 vertices each), two categories
MESH_IDS = [398, 52, 353]


@pytest.fixture(scope="session")
def psb() -> Path:
    d = os.environ.get("SMCMR_PSB")
    if not d:
        pytest.skip("SMCMR_PSB is not set: run PSB=$(/path/to/shared/psb/unpack) and export SMCMR_PSB=$PSB")
    p = Path(d)
    if not (p / "off").is_dir():
        pytest.skip(f"SMCMR_PSB={d} has no off/ folder (not an unpacked benchmark)")
    return p


@pytest.fixture(scope="session")
def k_mode(psb):
    with open(psb / "meshes.tsv") as fh:
        return {int(r["id"]): int(r["k_mode"]) for r in csv.DictReader(fh, delimiter="\t")}


@pytest.fixture(scope="session")
def smcmr_bin() -> Path:
    b = Path(os.environ.get("SMCMR_BIN", REPO / "target" / "release" / "smcmr"))
    if not b.is_file() or not os.access(b, os.X_OK):
        pytest.skip(f"no smcmr binary at {b}: build it (cargo build --release) or set SMCMR_BIN")
    return b


def read_seg(path: Path) -> np.ndarray:
    return np.array([int(x) for x in path.read_text().split()], dtype=np.int64)


def humans(psb: Path, mesh_id: int):
    files = sorted((psb / "seg" / str(mesh_id)).glob("*.seg"))
    assert files, f"no human segmentations for mesh {mesh_id}"
    return [read_seg(f) for f in files]


def tetra():
    """A regular tetrahedron (4 vertices, 4 outward triangles)."""
    V = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=np.float64)
    F = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]], dtype=np.int64)
    return V, F


def uv_sphere(rings=12, segments=16, radius=1.0):
    """A closed UV sphere (poles + rings), outward triangles."""
    V = [[0.0, 0.0, radius]]
    for i in range(1, rings):
        th = np.pi * i / rings
        for j in range(segments):
            ph = 2 * np.pi * j / segments
            V.append([radius * np.sin(th) * np.cos(ph), radius * np.sin(th) * np.sin(ph), radius * np.cos(th)])
    V.append([0.0, 0.0, -radius])
    F = []
    ring = lambda i, j: 1 + (i - 1) * segments + (j % segments)
    for j in range(segments):
        F.append([0, ring(1, j), ring(1, j + 1)])
    for i in range(1, rings - 1):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            F.append([a, c, d])
            F.append([a, d, b])
    s = len(V) - 1
    for j in range(segments):
        F.append([s, ring(rings - 1, j + 1), ring(rings - 1, j)])
    return np.array(V), np.array(F, dtype=np.int64)
