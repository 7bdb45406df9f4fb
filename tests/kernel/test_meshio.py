"""Tests for fabkit.meshio: exporters, outlines, manifests and atomic writes."""

from __future__ import annotations

import io
import json
import os
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from fabkit import meshio
from fabkit.errors import ExportError
from fabkit.solid import Solid

NS_3MF = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"


@pytest.fixture
def box() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=(10.0, 20.0, 30.0))


@pytest.fixture
def outlines() -> list[np.ndarray]:
    square = np.array([[0, 0], [40, 0], [40, 25], [0, 25]], dtype=float)
    hole = np.array([[10, 10], [15, 10], [15, 15], [10, 15], [10, 10]], dtype=float)
    circle = np.column_stack([np.cos(t := np.linspace(0, 2 * np.pi, 17)[:-1]), np.sin(t)])
    return [square, hole, 30 + 3 * circle]


# --- STL ---------------------------------------------------------------------------------


def test_stl_length_and_count(box: trimesh.Trimesh) -> None:
    data = meshio.export_bytes(box, "stl")
    assert len(data) == 84 + 50 * len(box.faces)
    assert int.from_bytes(data[80:84], "little") == len(box.faces)
    assert data[:80].startswith(b"fabkit binary STL")
    assert not data[:5].lower().startswith(b"solid")


def test_stl_roundtrip_volume_and_watertight(box: trimesh.Trimesh, tmp_path: Path) -> None:
    path = tmp_path / "box.stl"
    meshio.write_atomic(path, meshio.export_bytes(box, "stl"))
    raw = meshio.load_mesh(path)
    assert len(raw.vertices) == 3 * len(box.faces)  # not merged
    assert raw.volume == pytest.approx(6000.0, rel=1e-6)
    merged = meshio.load_mesh(path, merge=True)
    assert len(merged.vertices) == 8
    assert merged.is_watertight
    assert merged.volume == pytest.approx(box.volume, rel=1e-6)


def test_stl_normals_point_outward(box: trimesh.Trimesh) -> None:
    box.apply_translation((5.0, -3.0, 7.0))
    data = meshio.stl_bytes(box)
    records = np.frombuffer(data[84:], dtype=meshio._STL_DTYPE)
    normals = records["normal"].astype(float)
    centroids = records["vertices"].astype(float).mean(axis=1)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
    assert np.all(np.einsum("ij,ij->i", normals, centroids - box.centroid) > 0)
    # flipping the winding flips the normals
    flipped = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    flipped_normals = np.frombuffer(meshio.stl_bytes(flipped)[84:], dtype=meshio._STL_DTYPE)
    assert np.allclose(flipped_normals["normal"], -normals)


def test_stl_degenerate_triangle_has_zero_normal() -> None:
    mesh = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], process=False)
    records = np.frombuffer(meshio.stl_bytes(mesh)[84:], dtype=meshio._STL_DTYPE)
    assert np.array_equal(records["normal"], np.zeros((1, 3)))


def test_empty_or_nonfinite_mesh_refused() -> None:
    empty = trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=int), process=False)
    with pytest.raises(ExportError, match="no triangles"):
        meshio.stl_bytes(empty)
    bad = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]], [[0, 1, 2]], process=False)
    with pytest.raises(ExportError, match="non-finite"):
        meshio.export_bytes(bad, "3mf")


# --- 3MF ---------------------------------------------------------------------------------


def test_3mf_package_structure(box: trimesh.Trimesh) -> None:
    data = meshio.export_bytes(box, "3mf")
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        assert archive.testzip() is None
        names = set(archive.namelist())
        assert names == {"[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"}
        for name in names:
            ET.fromstring(archive.read(name))
        assert all(info.date_time == (1980, 1, 1, 0, 0, 0) for info in archive.infolist())
        model = ET.fromstring(archive.read("3D/3dmodel.model"))
    assert model.get("unit") == "millimeter"
    mesh = model.find(f"{NS_3MF}resources/{NS_3MF}object/{NS_3MF}mesh")
    assert mesh is not None
    assert len(mesh.findall(f"{NS_3MF}vertices/{NS_3MF}vertex")) == len(box.vertices)
    assert len(mesh.findall(f"{NS_3MF}triangles/{NS_3MF}triangle")) == len(box.faces)


def test_3mf_roundtrip_with_our_loader(box: trimesh.Trimesh, tmp_path: Path) -> None:
    path = tmp_path / "box.3mf"
    meshio.write_atomic(path, meshio.export_bytes(box, "3mf"))
    loaded = meshio.load_mesh(path)
    assert loaded.is_watertight
    assert loaded.volume == pytest.approx(box.volume, rel=1e-9)


def test_3mf_loads_in_trimesh(box: trimesh.Trimesh) -> None:
    pytest.importorskip("lxml")
    pytest.importorskip("networkx")
    loaded = trimesh.load(io.BytesIO(meshio.threemf_bytes(box)), file_type="3mf", force="mesh")
    assert loaded.volume == pytest.approx(box.volume, rel=1e-9)


@pytest.mark.parametrize("fmt", sorted(meshio.EXPORTERS))
def test_exports_are_deterministic(fmt: str) -> None:
    first = meshio.export_bytes(trimesh.creation.icosphere(subdivisions=2, radius=7.0), fmt)
    second = meshio.export_bytes(trimesh.creation.icosphere(subdivisions=2, radius=7.0), fmt)
    assert first == second
    assert meshio.sha256_hex(first) == meshio.sha256_hex(second)
    moved = trimesh.creation.icosphere(subdivisions=2, radius=7.0).apply_translation((1, 0, 0))
    assert meshio.export_bytes(moved, fmt) != first


def test_unknown_format_lists_known(box: trimesh.Trimesh) -> None:
    with pytest.raises(ExportError, match="'obj'") as info:
        meshio.export_bytes(box, "obj")
    assert "stl" in str(info.value) and "3mf" in str(info.value)
    assert meshio.export_bytes(box, ".STL") == meshio.stl_bytes(box)


# --- loading errors ----------------------------------------------------------------------


def test_load_missing_and_corrupt(tmp_path: Path) -> None:
    missing = tmp_path / "nope.stl"
    with pytest.raises(ExportError, match=r"nope\.stl"):
        meshio.load_mesh(missing)
    for name, junk in [("junk.stl", b"\x00\x01garbage"), ("junk.3mf", b"not a zip")]:
        path = tmp_path / name
        path.write_bytes(junk)
        with pytest.raises(ExportError, match=re.escape(name)):
            meshio.load_mesh(path)
    with pytest.raises(ExportError, match="unsupported suffix"):
        meshio.load_mesh(tmp_path / "x.obj")


# --- 2D outlines -------------------------------------------------------------------------


def _dxf_pairs(data: bytes) -> list[tuple[int, str]]:
    lines = data.decode("ascii").splitlines()
    assert len(lines) % 2 == 0
    return [(int(code), value.strip()) for code, value in zip(lines[::2], lines[1::2], strict=True)]


def test_dxf_structure(outlines: list[np.ndarray]) -> None:
    pairs = _dxf_pairs(meshio.dxf_bytes(outlines))
    entities = [value for code, value in pairs if code == 0]
    assert entities.count("POLYLINE") == len(outlines)
    assert entities.count("SEQEND") == len(outlines)
    assert entities[-1] == "EOF"
    assert (1, "AC1009") in pairs
    # each polyline is closed and has its vertex count (closing duplicate dropped)
    counts, current = [], None
    for index, (code, value) in enumerate(pairs):
        if code == 0 and value == "POLYLINE":
            current = 0
            following = pairs[index + 1 : pairs.index((0, "VERTEX"), index)]
            assert (70, "1") in following
        elif code == 0 and value == "VERTEX":
            current += 1
        elif code == 0 and value == "SEQEND":
            counts.append(current)
    assert counts == [4, 4, 16]
    xs = [float(value) for code, value in pairs if code == 10]
    assert max(xs) == pytest.approx(40.0)


def test_svg_structure(outlines: list[np.ndarray]) -> None:
    root = ET.fromstring(meshio.svg_bytes(outlines))
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    paths = root.findall("{http://www.w3.org/2000/svg}path")
    assert len(paths) == len(outlines)
    assert all(p.get("fill") == "none" and p.get("stroke") for p in paths)
    assert root.get("width") == "40.000000mm" and root.get("height") == "33.000000mm"
    xmin, ymin, width, height = map(float, root.get("viewBox").split())
    assert (xmin, ymin, width, height) == (0.0, -33.0, 40.0, 33.0)


@pytest.mark.parametrize(
    "bad", [[], [np.zeros((2, 2))], [np.zeros((4, 3))], [np.array([[0, 0], [1, 0], [np.inf, 1]])]]
)
def test_outline_validation(bad: list[np.ndarray]) -> None:
    with pytest.raises(ExportError):
        meshio.dxf_bytes(bad)
    with pytest.raises(ExportError):
        meshio.svg_bytes(bad)


# --- writing -----------------------------------------------------------------------------


def test_write_atomic_refuses_then_forces(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "dir" / "out.bin"
    meshio.write_atomic(path, b"first")
    assert path.read_bytes() == b"first"
    with pytest.raises(ExportError, match="exists; pass --force to overwrite it"):
        meshio.write_atomic(path, b"second")
    assert path.read_bytes() == b"first"
    meshio.write_atomic(path, b"second", force=True)
    assert path.read_bytes() == b"second"
    assert sorted(p.name for p in path.parent.iterdir()) == ["out.bin"]


def test_failed_replace_leaves_no_temp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "keep.txt").write_bytes(b"old")

    def broken_replace(src: object, dst: object) -> None:
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(ExportError, match="disk on fire"):
        meshio.write_atomic(tmp_path / "new.txt", b"data")
    with pytest.raises(ExportError):
        meshio.write_atomic(tmp_path / "keep.txt", b"data", force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
    assert (tmp_path / "keep.txt").read_bytes() == b"old"


def test_non_oserror_also_cleans_up(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupted(fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        meshio.write_atomic(tmp_path / "x.bin", b"data")
    assert list(tmp_path.iterdir()) == []


def test_write_files_all_or_nothing(tmp_path: Path) -> None:
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "b.stl").write_bytes(b"existing")
    files = {"a.stl": b"A", "parts/b.stl": b"B", "c.json": b"C"}
    with pytest.raises(ExportError, match=r"b\.stl exists"):
        meshio.write_files(tmp_path, files)
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == [
        "parts",
        "parts/b.stl",
    ]
    hashes = meshio.write_files(tmp_path, files, force=True)
    assert hashes == {name: meshio.sha256_hex(data) for name, data in files.items()}
    assert (tmp_path / "parts" / "b.stl").read_bytes() == b"B"


def _everything(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def test_write_files_that_fail_midway_leave_the_directory_as_it_was(tmp_path: Path) -> None:
    """A file where a folder must go fails the write after other files were written: those
    are never put in place, and the folders made for them are removed again."""
    out = tmp_path / "pkg"
    out.mkdir()
    (out / "molds").write_text("a file, not a folder")
    files = {"actuator/a.stl": b"A", "actuator/sub/b.stl": b"B", "molds/parts/c.stl": b"C"}
    before = _everything(out)
    with pytest.raises(ExportError, match=r"cannot write .*molds/parts/c\.stl"):
        meshio.write_files(out, files)
    assert _everything(out) == before
    # with --force over an earlier package, its files keep their content
    meshio.write_files(tmp_path / "old", {"actuator/a.stl": b"old A", "x.json": b"old"})
    (tmp_path / "old" / "molds").write_text("in the way")
    with pytest.raises(ExportError):
        meshio.write_files(tmp_path / "old", files, force=True)
    assert (tmp_path / "old" / "actuator" / "a.stl").read_bytes() == b"old A"
    assert not any(p.name.endswith(".tmp") for p in (tmp_path / "old").rglob("*"))


def test_write_files_refuses_a_folder_in_a_files_place(tmp_path: Path) -> None:
    (tmp_path / "a.stl").mkdir()
    with pytest.raises(ExportError, match="a folder of that name is in the way"):
        meshio.write_files(tmp_path, {"b.stl": b"B", "a.stl": b"A"}, force=True)
    assert not (tmp_path / "b.stl").exists()


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def test_a_forced_package_replaces_the_earlier_one_and_nothing_else(tmp_path: Path) -> None:
    meshio.write_files(tmp_path, {"parts/pleated-body.stl": b"P", "manifest.json": b"1"})
    (tmp_path / "parts" / "my-notes.txt").write_text("mine")
    # a second package next to the first: nothing replaced, both recorded
    meshio.write_files(tmp_path, {"extra/a.stl": b"A"})
    listed = json.loads((tmp_path / meshio.PACKAGE_INDEX).read_text())
    assert listed == ["extra/a.stl", "manifest.json", "parts/pleated-body.stl"]
    # the forced package replaces what the index lists: stale parts go, their empty folder too
    meshio.write_files(tmp_path, {"parts/ribbed-body.stl": b"R", "manifest.json": b"2"}, force=True)
    assert _tree(tmp_path) == [
        meshio.PACKAGE_INDEX,
        "manifest.json",
        "parts/my-notes.txt",
        "parts/ribbed-body.stl",
    ]
    assert (tmp_path / "manifest.json").read_bytes() == b"2"


@pytest.mark.parametrize("index", ["not json", '{"a": 1}', '["../../outside.txt", 3]'])
def test_an_unreadable_or_hostile_index_removes_nothing(tmp_path: Path, index: str) -> None:
    (tmp_path / "out").mkdir()
    (tmp_path / "outside.txt").write_text("keep")
    (tmp_path / "out" / meshio.PACKAGE_INDEX).write_text(index)
    meshio.write_files(tmp_path / "out", {"a.stl": b"A"}, force=True)
    assert (tmp_path / "outside.txt").read_text() == "keep"
    assert _tree(tmp_path / "out") == [meshio.PACKAGE_INDEX, "a.stl"]


@pytest.mark.parametrize("name", ["../evil.stl", "a/../../evil.stl", "/abs/evil.stl", "", "C:x"])
def test_write_files_rejects_escaping_names(tmp_path: Path, name: str) -> None:
    with pytest.raises(ExportError):
        meshio.write_files(tmp_path / "out", {"ok.txt": b"x", name: b"y"})
    assert not (tmp_path / "out").exists()


def test_sha256_hex_known_value() -> None:
    expected = "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    assert meshio.sha256_hex(b"") == expected


# --- manifest ----------------------------------------------------------------------------


def test_manifest_bytes() -> None:
    manifest = {
        "z": np.float64(1.5),
        "a": {"count": np.int64(3), "ok": np.bool_(True), "arr": np.arange(3)},
        "path": Path("out/x.stl"),
    }
    data = meshio.manifest_bytes(manifest)
    assert data.endswith(b"}\n")
    assert json.loads(data) == {
        "a": {"arr": [0, 1, 2], "count": 3, "ok": True},
        "path": "out/x.stl",
        "z": 1.5,
    }
    assert data.index(b'"a"') < data.index(b'"path"') < data.index(b'"z"')
    assert b'\n  "a": {' in data
    assert meshio.manifest_bytes(dict(reversed(manifest.items()))) == data


def test_manifest_rejects_nan_and_unknown() -> None:
    with pytest.raises(ExportError):
        meshio.manifest_bytes({"x": float("nan")})
    with pytest.raises(ExportError, match="object"):
        meshio.manifest_bytes({"x": object()})


@pytest.mark.parametrize("keep", [0, 40, 84 + 50 * 3 + 7])
def test_a_cut_off_binary_stl_says_so(tmp_path: Path, keep: int) -> None:
    whole = tmp_path / "box.stl"
    whole.write_bytes(meshio.export_bytes(Solid.box((1, 2, 3)).to_trimesh(), "stl"))
    assert len(meshio.load_mesh(whole).faces) == 12
    cut = tmp_path / "cut.stl"
    cut.write_bytes(whole.read_bytes()[:keep])
    with pytest.raises(ExportError, match=r"cut off|too short"):
        meshio.load_mesh(cut)


def test_an_empty_output_path_is_refused_not_read_as_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ExportError, match="output file is an empty path"):
        meshio.write_atomic("", b"x", force=True)
    with pytest.raises(ExportError, match="output folder is an empty path"):
        meshio.write_files("", {"a.stl": b"A"}, force=True)
    assert list(tmp_path.iterdir()) == []
