"""A trimesh round trip, and the main README's Python snippet run exactly as written."""

import os
import re
from pathlib import Path

import numpy as np
import pytest

import smcmr
from conftest import MESH_IDS

trimesh = pytest.importorskip("trimesh", reason="trimesh is not installed (pip install trimesh)")

ROOT = Path(__file__).resolve().parents[3]
README = ROOT / "README.md"


def test_trimesh_round_trip(psb, k_mode, tmp_path):
    mesh_id = MESH_IDS[0]
    path = psb / "off" / f"{mesh_id}.off"
    mesh = trimesh.load(path, process=False)
    k = k_mode[mesh_id]
    seg = smcmr.segment(mesh.vertices, mesh.faces, k=k)
    # trimesh read the same vertices and faces as smcmr's reader
    V, F = smcmr.read_mesh(path)
    assert np.array_equal(np.asarray(mesh.vertices), V) and np.array_equal(np.asarray(mesh.faces), F)
    assert np.array_equal(seg.face_labels, smcmr.segment(V, F, k=k).face_labels)

    palette = (np.random.default_rng(0).random((seg.face_labels.max() + 1, 3)) * 255).astype(np.uint8)
    mesh.visual.face_colors = palette[seg.face_labels]
    out = tmp_path / "parts.ply"
    mesh.export(out)
    back = trimesh.load(out, process=False)
    rgb = np.asarray(back.visual.face_colors)[:, :3]
    assert rgb.shape == (F.shape[0], 3)
    assert np.array_equal(rgb, palette[seg.face_labels])


def snippet() -> str:
    text = README.read_text()
    m = re.search(r"<!-- snippet -->\s*```python\n(.*?)```\s*<!-- /snippet -->", text, re.S)
    assert m, f"{README} has no <!-- snippet --> ```python ... ``` <!-- /snippet --> block"
    return m.group(1)


def test_readme_snippet_runs(tmp_path, monkeypatch):
    code = snippet()
    # the snippet reads fixtures/snowman.off relative to the repository root
    (tmp_path / "fixtures").mkdir()
    (tmp_path / "fixtures" / "snowman.off").write_bytes((ROOT / "fixtures" / "snowman.off").read_bytes())
    monkeypatch.chdir(tmp_path)
    ns: dict = {"__name__": "__readme__"}
    exec(compile(code, str(README), "exec"), ns)
    seg = ns["seg"]
    assert isinstance(seg, smcmr.Segmentation)
    assert seg.face_labels.shape == (ns["F"].shape[0],)
    assert (tmp_path / "parts.ply").is_file()
