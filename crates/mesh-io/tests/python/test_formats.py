"""Cross-checks mesh-io's writers against the readers people open the files with.

The files come from `cargo run -p mesh-io --example write_formats -- DIR` (run here into a
temporary folder), or from an existing DIR named by SMCMR_FORMATS_DIR. The constants below
are the example's, restated here so that the check does not trust the writer's own output.

Needs: pytest, numpy, and for each group of checks its package (meshio, vtk, trimesh);
a missing package skips its checks only.

    pip install meshio==5.3.5 vtk trimesh pytest
    pytest crates/mesh-io/tests/python/test_formats.py
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

np = pytest.importorskip("numpy")

ROOT = Path(__file__).resolve().parents[4]

VERTICES = np.array(
    [
        [1.5, 0.0, 0.0],
        [-1.5, 0.0, 0.0],
        [0.0, 1.25, 0.0],
        [0.0, -1.25, 0.0],
        [0.0, 0.0, 2.0],
        [0.0, 0.0, -0.5],
    ]
)
TRIANGLES = np.array(
    [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
)
FACE_LABELS = np.array([0, 0, 1, 1, 2, 2, 2, 2])
VERTEX_LABELS = np.array([0, 1, 0, 1, 0, 2])
PART_RGB = np.array([[31, 119, 180], [255, 127, 14], [44, 160, 44]])
N_PARTS = 3


@pytest.fixture(scope="session")
def files(tmp_path_factory):
    given = os.environ.get("SMCMR_FORMATS_DIR")
    if given:
        d = Path(given)
    else:
        if shutil.which("cargo") is None:
            pytest.skip("cargo not found and SMCMR_FORMATS_DIR not set")
        d = tmp_path_factory.mktemp("formats")
        subprocess.run(
            ["cargo", "run", "-q", "-j", "1", "-p", "mesh-io", "--example", "write_formats", "--", str(d)],
            cwd=ROOT,
            check=True,
        )
    for name in ["octa.vtp", "octa.vtu", "octa.ply", "octa.bin.ply", "octa.obj", "octa.mtl"]:
        assert (d / name).is_file(), f"{name} missing in {d}"
    return d


def assert_integer_equal(got, want):
    got = np.asarray(got)
    assert np.issubdtype(got.dtype, np.integer), got.dtype
    np.testing.assert_array_equal(got.ravel(), want)


def check_vtk_arrays(data):
    """The arrays every VTK XML output carries: integer labels on cells and points,
    Float64 `height` and two-component `xy` on points."""
    from vtk.util.numpy_support import vtk_to_numpy

    label = data.GetCellData().GetArray("label")
    assert label.GetDataTypeAsString() == "int"
    assert_integer_equal(vtk_to_numpy(label), FACE_LABELS)
    vlabel = data.GetPointData().GetArray("label")
    assert vlabel.GetDataTypeAsString() == "int"
    assert_integer_equal(vtk_to_numpy(vlabel), VERTEX_LABELS)
    height = data.GetPointData().GetArray("height")
    assert height.GetDataTypeAsString() == "double"
    np.testing.assert_array_equal(vtk_to_numpy(height), VERTICES[:, 2])
    xy = data.GetPointData().GetArray("xy")
    assert xy.GetNumberOfComponents() == 2
    np.testing.assert_array_equal(vtk_to_numpy(xy), VERTICES[:, :2])


# --- VTK XML PolyData -------------------------------------------------------------------


def test_vtk_reads_vtp_geometry_and_integer_labels(files):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(files / "octa.vtp"))
    r.Update()
    assert r.GetErrorCode() == 0
    p = r.GetOutput()
    assert (p.GetNumberOfPoints(), p.GetNumberOfCells()) == (6, 8)
    np.testing.assert_array_equal(vtk_to_numpy(p.GetPoints().GetData()), VERTICES)
    polys = p.GetPolys()
    np.testing.assert_array_equal(vtk_to_numpy(polys.GetConnectivityArray()), TRIANGLES.ravel())
    np.testing.assert_array_equal(vtk_to_numpy(polys.GetOffsetsArray()), np.arange(0, 25, 3))

    check_vtk_arrays(p)
    # The colour-bar range ParaView would show is the integer label range.
    assert p.GetCellData().GetArray("label").GetRange() == (0.0, N_PARTS - 1.0)


def test_meshio_cannot_read_vtp(files):
    # meshio 5.3.5 has no PolyData reader: it deduces no format from '.vtp', and its VTU
    # reader rejects type="PolyData". The .vtu twin is the file for meshio. Should a
    # meshio release read .vtp, check what it returns instead.
    meshio = pytest.importorskip("meshio")
    try:
        m = meshio.read(files / "octa.vtp")
    except meshio.ReadError:
        # (meshio.read with file_format="vtu" prints this and calls sys.exit)
        with pytest.raises(meshio.ReadError, match="Expected type UnstructuredGrid"):
            meshio.vtu.read(files / "octa.vtp")
        return
    np.testing.assert_array_equal(m.points, VERTICES)
    assert_integer_equal(m.cell_data["label"][0], FACE_LABELS)
    assert_integer_equal(m.point_data["label"], VERTEX_LABELS)


# --- VTK XML UnstructuredGrid --------------------------------------------------------------


def test_meshio_reads_vtu_with_integer_labels(files):
    meshio = pytest.importorskip("meshio")
    m = meshio.read(files / "octa.vtu")
    assert m.points.dtype == np.float64
    np.testing.assert_array_equal(m.points, VERTICES)
    assert [b.type for b in m.cells] == ["triangle"]
    np.testing.assert_array_equal(m.cells_dict["triangle"], TRIANGLES)

    (label,) = m.cell_data["label"]
    assert label.dtype == np.int32 and label.shape == FACE_LABELS.shape
    assert_integer_equal(label, FACE_LABELS)
    vlabel = m.point_data["label"]
    assert vlabel.dtype == np.int32 and vlabel.shape == VERTEX_LABELS.shape
    assert_integer_equal(vlabel, VERTEX_LABELS)
    assert m.point_data["height"].shape == (6,)
    np.testing.assert_array_equal(m.point_data["height"], VERTICES[:, 2])
    np.testing.assert_array_equal(m.point_data["xy"], VERTICES[:, :2])


def test_vtk_reads_vtu_geometry_and_integer_labels(files):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(files / "octa.vtu"))
    r.Update()
    assert r.GetErrorCode() == 0
    g = r.GetOutput()
    assert (g.GetNumberOfPoints(), g.GetNumberOfCells()) == (6, 8)
    np.testing.assert_array_equal(vtk_to_numpy(g.GetPoints().GetData()), VERTICES)
    assert all(g.GetCellType(c) == vtk.VTK_TRIANGLE for c in range(8))
    cells = g.GetCells()
    np.testing.assert_array_equal(vtk_to_numpy(cells.GetConnectivityArray()), TRIANGLES.ravel())
    np.testing.assert_array_equal(vtk_to_numpy(cells.GetOffsetsArray()), np.arange(0, 25, 3))
    check_vtk_arrays(g)


def test_vtu_and_vtp_carry_the_same_arrays(files):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    out = []
    for reader, name in [
        (vtk.vtkXMLPolyDataReader(), "octa.vtp"),
        (vtk.vtkXMLUnstructuredGridReader(), "octa.vtu"),
    ]:
        reader.SetFileName(str(files / name))
        reader.Update()
        d = reader.GetOutput()
        arrays = {}
        for where, fd in [("point", d.GetPointData()), ("cell", d.GetCellData())]:
            for i in range(fd.GetNumberOfArrays()):
                a = fd.GetArray(i)
                arrays[where, a.GetName()] = (a.GetDataTypeAsString(), vtk_to_numpy(a).tolist())
        out.append(arrays)
    assert out[0] == out[1]
    assert sorted(out[0]) == [
        ("cell", "label"),
        ("point", "height"),
        ("point", "label"),
        ("point", "xy"),
    ]


# --- PLY ----------------------------------------------------------------------------------


# octa.ply is the default (ASCII) encoding, octa.bin.ply `smcmr segment --ply-binary`'s.
PLY_FILES = ["octa.ply", "octa.bin.ply"]


def test_default_ply_is_ascii(files):
    assert (files / "octa.ply").read_bytes().startswith(b"ply\nformat ascii 1.0\n")
    assert (files / "octa.bin.ply").read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")


@pytest.mark.parametrize("name", PLY_FILES)
def test_trimesh_ply_has_one_colour_per_part_and_integer_labels(files, name):
    trimesh = pytest.importorskip("trimesh")
    t = trimesh.load(files / name, process=False)
    np.testing.assert_array_equal(t.vertices, VERTICES)
    np.testing.assert_array_equal(t.faces, TRIANGLES)
    assert t.visual.kind == "face"
    colours = np.asarray(t.visual.face_colors)[:, :3]
    assert len(np.unique(colours, axis=0)) == N_PARTS
    np.testing.assert_array_equal(colours, PART_RGB[FACE_LABELS])
    raw = t.metadata["_ply_raw"]
    assert_integer_equal(raw["face"]["data"]["label"], FACE_LABELS)
    assert_integer_equal(raw["vertex"]["data"]["label"], VERTEX_LABELS)


@pytest.mark.parametrize("name", PLY_FILES)
def test_vtk_reads_ply_geometry_and_one_colour_per_part(files, name):
    # vtkPLYReader keeps x y z, vertex_indices, red green blue (as the cell array "RGB"),
    # normals, texture coordinates and a face "intensity" (as unsigned char); it drops every
    # other property, so no PLY layout gives VTK the labels: read the .vtp or .vtu for them.
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkPLYReader()
    r.SetFileName(str(files / name))
    r.Update()
    p = r.GetOutput()
    assert (p.GetNumberOfPoints(), p.GetNumberOfCells()) == (6, 8)
    np.testing.assert_array_equal(vtk_to_numpy(p.GetPoints().GetData()), VERTICES)
    polys = vtk_to_numpy(p.GetPolys().GetConnectivityArray())
    np.testing.assert_array_equal(polys, TRIANGLES.ravel())
    rgb = vtk_to_numpy(p.GetCellData().GetArray("RGB"))
    np.testing.assert_array_equal(rgb, PART_RGB[FACE_LABELS])
    assert p.GetCellData().GetArray("label") is None


def test_meshio_reads_the_default_ply_with_its_labels(files):
    meshio = pytest.importorskip("meshio")
    m = meshio.read(files / "octa.ply")
    np.testing.assert_array_equal(m.points, VERTICES)
    np.testing.assert_array_equal(m.cells_dict["triangle"], TRIANGLES)
    assert_integer_equal(m.cell_data["label"][0], FACE_LABELS)
    assert_integer_equal(m.point_data["label"], VERTEX_LABELS)
    np.testing.assert_array_equal(
        np.column_stack([m.cell_data[c][0] for c in ("red", "green", "blue")]), PART_RGB[FACE_LABELS]
    )


def test_meshio_binary_ply(files):
    meshio = pytest.importorskip("meshio")
    try:
        m = meshio.read(files / "octa.bin.ply")
    except TypeError as e:
        # meshio 5.3.5's binary PLY reader (meshio/ply/_ply.py, _read_binary) reads the face
        # element column by column: a list property as num_cells consecutive lists, any
        # other property as one single value ([0], lines 322-326), which Mesh() then rejects
        # ("object of type 'numpy.int32' has no len()"). So a binary PLY can have no face
        # property but vertex_indices, whatever its type or position; only its ASCII reader
        # takes face properties (after vertex_indices), which is why the default PLY is
        # ASCII; `--ply-binary` is for the other readers.
        pytest.xfail(f"meshio {meshio.__version__} binary PLY face properties: {e}")
    np.testing.assert_array_equal(m.points, VERTICES)
    np.testing.assert_array_equal(m.cells_dict["triangle"], TRIANGLES)
    assert_integer_equal(m.cell_data["label"][0], FACE_LABELS)
    assert_integer_equal(m.point_data["label"], VERTEX_LABELS)


# --- OBJ ----------------------------------------------------------------------------------


def test_meshio_obj_has_one_block_per_part(files):
    meshio = pytest.importorskip("meshio")
    m = meshio.read(files / "octa.obj")
    np.testing.assert_array_equal(m.points, VERTICES)
    assert len(m.cells) == N_PARTS
    for part, block in enumerate(m.cells):
        assert block.type == "triangle"
        np.testing.assert_array_equal(block.data, TRIANGLES[FACE_LABELS == part])
    for part, ids in enumerate(m.cell_data["obj:group_ids"]):
        assert_integer_equal(ids, np.full((FACE_LABELS == part).sum(), part))


def test_trimesh_obj_has_one_coloured_geometry_per_part(files):
    trimesh = pytest.importorskip("trimesh")
    scene = trimesh.load(files / "octa.obj", process=False)
    assert sorted(scene.geometry) == [f"part_{k}" for k in range(N_PARTS)]
    for k in range(N_PARTS):
        g = scene.geometry[f"part_{k}"]
        want = TRIANGLES[FACE_LABELS == k]
        assert len(g.faces) == len(want)
        # Same corner positions, face by face, in mesh order.
        np.testing.assert_array_equal(g.vertices[g.faces], VERTICES[want])
        diffuse = np.asarray(g.visual.material.diffuse)[:3]
        np.testing.assert_array_equal(diffuse, PART_RGB[k])
