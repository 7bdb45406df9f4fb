"""Mesh and file export: STL/3MF bytes, DXF/SVG outlines, manifests and atomic writes.

Exporters are pure functions returning bytes (registered in ``EXPORTERS``); only
``write_atomic`` and ``write_files`` touch the disk. Outputs are reproducible: no timestamps,
fixed zip dates, sorted JSON keys.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import logging
import os
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path, PurePosixPath, PureWindowsPath

import numpy as np
import trimesh

from fabkit.errors import ExportError

log = logging.getLogger(__name__)

STL_HEADER = b"fabkit binary STL".ljust(80, b"\0")
_STL_DTYPE = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_NS_3MF = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
_REL_3MF = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"
_CONTENT_TYPES = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
    '<Default Extension="rels" '
    'ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
    '<Default Extension="model" '
    'ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>\n'
)
_RELS = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">'
    f'<Relationship Target="/3D/3dmodel.model" Id="rel0" Type="{_REL_3MF}"/></Relationships>\n'
)


def _checked_arrays(mesh: trimesh.Trimesh, fmt: str) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    if len(faces) == 0:
        raise ExportError(f"cannot export {fmt}: the mesh has no triangles")
    if not np.isfinite(vertices).all():
        raise ExportError(f"cannot export {fmt}: the mesh has non-finite vertex coordinates")
    return vertices, faces


def stl_bytes(mesh: trimesh.Trimesh) -> bytes:
    """Binary STL (float32 little-endian) with normals from the triangle winding."""
    vertices, faces = _checked_arrays(mesh, "stl")
    tris = vertices[faces]  # (n, 3, 3)
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, lengths, out=np.zeros_like(normals), where=lengths > 0)
    records = np.zeros(len(faces), dtype=_STL_DTYPE)
    records["normal"] = normals
    records["vertices"] = tris
    count = np.array([len(faces)], dtype="<u4").tobytes()
    return STL_HEADER + count + records.tobytes()


def _zip_bytes(entries: Mapping[str, str]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, text in entries.items():
            info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = 0o644 << 16
            archive.writestr(info, text.encode("utf-8"))
    return buffer.getvalue()


def threemf_bytes(mesh: trimesh.Trimesh) -> bytes:
    """A 3MF package (core spec, unit millimetre) holding the mesh as one object."""
    vertices, faces = _checked_arrays(mesh, "3mf")
    vertex_xml = "".join(f'<vertex x="{x:.10g}" y="{y:.10g}" z="{z:.10g}"/>'
                         for x, y, z in vertices.tolist())  # fmt: skip
    triangle_xml = "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in faces.tolist())
    model = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<model unit="millimeter" xml:lang="en-US" xmlns="{_NS_3MF}">'
        '<resources><object id="1" type="model"><mesh>'
        f"<vertices>{vertex_xml}</vertices><triangles>{triangle_xml}</triangles>"
        '</mesh></object></resources><build><item objectid="1"/></build></model>\n'
    )
    return _zip_bytes(
        {"[Content_Types].xml": _CONTENT_TYPES, "_rels/.rels": _RELS, "3D/3dmodel.model": model}
    )


EXPORTERS: dict[str, Callable[[trimesh.Trimesh], bytes]] = {"stl": stl_bytes, "3mf": threemf_bytes}


def export_bytes(mesh: trimesh.Trimesh, fmt: str) -> bytes:
    """Encode ``mesh`` in ``fmt`` (a key of ``EXPORTERS``, case-insensitive, dot optional)."""
    key = fmt.lower().lstrip(".")
    exporter = EXPORTERS.get(key)
    if exporter is None:
        known = ", ".join(sorted(EXPORTERS))
        raise ExportError(f"unknown export format {fmt!r}; known formats: {known}")
    return exporter(mesh)


def _checked_polygons(polygons: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Validate (N, 2) outlines in mm; drop a repeated closing point."""
    checked = []
    for index, polygon in enumerate(polygons):
        points = np.asarray(polygon, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2:
            raise ExportError(f"polygon {index} has shape {points.shape}; expected (N, 2)")
        if len(points) > 1 and np.array_equal(points[0], points[-1]):
            points = points[:-1]
        if len(points) < 3 or not np.isfinite(points).all():
            raise ExportError(f"polygon {index} needs at least 3 finite points")
        checked.append(points)
    if not checked:
        raise ExportError("no polygons to export")
    return checked


def dxf_bytes(polygons: Sequence[np.ndarray]) -> bytes:
    """ASCII DXF R12 (units mm): one closed POLYLINE per outline, on layer 0."""
    pairs: list[tuple[int, str]] = [
        (0, "SECTION"), (2, "HEADER"), (9, "$ACADVER"), (1, "AC1009"),
        (9, "$INSUNITS"), (70, "4"), (9, "$MEASUREMENT"), (70, "1"), (0, "ENDSEC"),
        (0, "SECTION"), (2, "ENTITIES"),
    ]  # fmt: skip
    for points in _checked_polygons(polygons):
        pairs += [(0, "POLYLINE"), (8, "0"), (66, "1"), (10, "0.0"), (20, "0.0"), (30, "0.0")]
        pairs.append((70, "1"))  # closed
        for x, y in points.tolist():
            pairs += [(0, "VERTEX"), (8, "0"), (10, f"{x:.6f}"), (20, f"{y:.6f}"), (30, "0.0")]
        pairs += [(0, "SEQEND"), (8, "0")]
    pairs += [(0, "ENDSEC"), (0, "EOF")]
    return "".join(f"{code}\n{value}\n" for code, value in pairs).encode("ascii")


def svg_bytes(polygons: Sequence[np.ndarray], *, stroke_mm: float = 0.1) -> bytes:
    """SVG in mm (y up, via negated y in a matching viewBox): one stroked ``<path>`` each."""
    checked = _checked_polygons(polygons)
    stacked = np.vstack(checked)
    (xmin, ymin), (xmax, ymax) = stacked.min(axis=0), stacked.max(axis=0)
    width, height = max(xmax - xmin, 1e-6), max(ymax - ymin, 1e-6)
    paths = []
    for points in checked:
        coords = " L ".join(f"{x:.6f},{-y:.6f}" for x, y in points.tolist())
        paths.append(
            f'<path d="M {coords} Z" fill="none" stroke="black" stroke-width="{stroke_mm:g}"/>'
        )
    svg = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.6f}mm" height="{height:.6f}mm" '
        f'viewBox="{xmin:.6f} {-ymax:.6f} {width:.6f} {height:.6f}">\n'
        + "\n".join(paths)
        + "\n</svg>\n"
    )
    return svg.encode("utf-8")


def sha256_hex(data: bytes) -> str:
    """Hex SHA-256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def _refuse_existing(path: Path) -> None:
    raise ExportError(
        f"{path} exists; pass --force to overwrite it (force=True in the library)",
        hint="choose another output name, or pass --force",
    )


def write_atomic(path: str | os.PathLike[str], data: bytes, *, force: bool = False) -> None:
    """Write ``data`` to ``path`` via a fsynced temp file and ``os.replace``.

    Refuses an existing target unless ``force``; creates parent directories; never leaves a
    temp file behind. New files get mode 0o644, overwritten ones keep their mode.
    """
    target = _nonempty_path(path, "output file")
    if target.exists() and not force:
        _refuse_existing(target)
    tmp = _stage(target, data)
    try:
        os.replace(tmp, target)
    except OSError as exc:
        raise ExportError(f"cannot write {target}: {exc}") from exc
    finally:
        tmp.unlink(missing_ok=True)  # gone after a replace; left by a failed one
    log.debug("wrote %s (%d bytes)", target, len(data))


def _nonempty_path(path: str | os.PathLike[str], what: str) -> Path:
    """``path`` as a Path; an empty one (``--out ""``) is refused, not read as ``.``."""
    if not os.fspath(path):
        raise ExportError(f"the {what} is an empty path", hint="give a file or folder name")
    return Path(path)


def _stage(target: Path, data: bytes) -> Path:
    """``data`` in a fsynced temp file beside ``target`` (its mode if it exists, else 0o644),
    ready for ``os.replace``; ExportError, and no temp file left, when it cannot be written."""
    mode = target.stat().st_mode & 0o777 if target.exists() else 0o644
    tmp_name: str | None = None
    staged = False
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(
            dir=target.parent, prefix=f".{target.name}.", suffix=".tmp", delete=False
        ) as handle:
            tmp_name = handle.name
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp_name, mode)
        staged = True
    except OSError as exc:
        raise ExportError(f"cannot write {target}: {exc}") from exc
    finally:
        if not staged and tmp_name is not None:  # any exception, KeyboardInterrupt too
            Path(tmp_name).unlink(missing_ok=True)
    return Path(tmp_name)


def safe_name(name: str) -> str:
    """``name`` if it is a relative path that stays inside its directory, else ExportError."""
    parts = PurePosixPath(name.replace("\\", "/")).parts
    if not name or PurePosixPath(name).is_absolute() or PureWindowsPath(name).is_absolute():
        raise ExportError(f"file name {name!r} must be a relative path")
    if ".." in parts or PureWindowsPath(name).drive:
        raise ExportError(f"file name {name!r} leads out of its directory")
    return name


#: The list of files a package wrote into its directory (JSON, one name per file), read by the
#: next ``force`` write to remove what the new package no longer has.
PACKAGE_INDEX = ".fabkit-files.json"


def write_files(
    directory: str | os.PathLike[str], files: Mapping[str, bytes], *, force: bool = False
) -> dict[str, str]:
    """Write each ``name -> bytes`` under ``directory``; return ``name -> sha256``.

    All names and targets are checked before anything is written, so a refusal writes nothing.
    Every file is first written to a temp file beside its target; only when all of them are
    written do they replace their targets, so a failure (a full disk, a file where a folder
    should be) leaves the directory as it was, folders included. The names are recorded in
    :data:`PACKAGE_INDEX`. With ``force`` the new package replaces the one there: files the
    earlier package's index lists and this one does not write are removed after every new file
    is in place (a parts folder never mixes two designs). Files no fabkit index lists are never
    touched.
    """
    root = _nonempty_path(directory, "output folder")
    targets = {name: root / safe_name(name) for name in files}
    if not force:
        for target in targets.values():
            if target.exists():
                _refuse_existing(target)
    for target in targets.values():
        if target.is_dir():
            raise ExportError(f"cannot write {target}: a folder of that name is in the way")
    earlier = _read_index(root)
    missing = _missing_dirs(targets.values())
    staged: dict[str, Path] = {}
    try:
        for name, data in files.items():
            staged[name] = _stage(targets[name], data)
    except BaseException:
        for tmp in staged.values():
            tmp.unlink(missing_ok=True)
        for folder in sorted(missing, key=lambda d: len(d.parts), reverse=True):
            with contextlib.suppress(OSError):
                folder.rmdir()  # only the folders this call made, and only when empty
        raise
    hashes = {}
    for name, tmp in staged.items():
        try:
            os.replace(tmp, targets[name])
        except OSError as exc:
            for left in staged.values():
                left.unlink(missing_ok=True)  # the ones not yet in place
            raise ExportError(f"cannot write {targets[name]}: {exc}") from exc
        hashes[name] = sha256_hex(files[name])
        log.debug("wrote %s (%d bytes)", targets[name], len(files[name]))
    kept = set(files)
    if force:
        for name in sorted(earlier - kept):
            _remove_stale(root, name)
    else:
        kept |= earlier  # nothing was replaced: the earlier package's files are all still there
    index = (json.dumps(sorted(kept), indent=1) + "\n").encode()
    write_atomic(root / PACKAGE_INDEX, index, force=True)
    return hashes


def _missing_dirs(targets) -> set[Path]:
    """The folders (the package's own among them) that writing ``targets`` would create."""
    missing = set()
    for target in targets:
        folder = target.parent
        while not folder.exists() and folder not in missing:
            missing.add(folder)
            if folder == folder.parent:
                break
            folder = folder.parent
    return missing


def _read_index(root: Path) -> set[str]:
    """The names an earlier package recorded in ``root`` (none if unreadable: then nothing is
    removed)."""
    try:
        names = json.loads((root / PACKAGE_INDEX).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return set()
    if not isinstance(names, list):
        return set()
    safe = set()
    for name in names:
        if not isinstance(name, str):
            continue
        try:
            safe.add(safe_name(name))
        except ExportError:
            continue  # a hand-edited index cannot reach outside the directory
    return safe


def _remove_stale(root: Path, name: str) -> None:
    """Remove one file an earlier package wrote, and the folders it leaves empty."""
    path = root / name
    try:
        path.unlink(missing_ok=True)
    except OSError as exc:
        raise ExportError(f"cannot remove {path}, left from the earlier package: {exc}") from exc
    log.info("removed %s (not in the new package)", path)
    parent = path.parent
    while parent != root and parent.is_dir() and not any(parent.iterdir()):
        parent.rmdir()
        parent = parent.parent


def _jsonable(value: object) -> object:
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, set | frozenset):
        return sorted(value)
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def manifest_bytes(manifest: Mapping) -> bytes:
    """JSON (indent 2, sorted keys, trailing newline); numpy values become plain numbers."""
    try:
        text = json.dumps(manifest, indent=2, sort_keys=True, default=_jsonable, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ExportError(f"cannot encode the manifest as JSON: {exc}") from exc
    return (text + "\n").encode("utf-8")


def _read_3mf(path: Path) -> trimesh.Trimesh:
    """Read the build items of a core-spec 3MF (mesh objects with optional transforms)."""
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("3D/3dmodel.model"))
    ns = {"m": _NS_3MF}
    objects = {obj.get("id"): obj for obj in root.iterfind("m:resources/m:object", ns)}
    parts_v, parts_f, offset = [], [], 0
    for item in root.iterfind("m:build/m:item", ns):
        mesh = objects[item.get("objectid")].find("m:mesh", ns)
        if mesh is None:
            raise ValueError(f"object {item.get('objectid')} has no mesh (components unsupported)")
        vertices = np.array(
            [[float(v.get(k)) for k in "xyz"] for v in mesh.iterfind("m:vertices/m:vertex", ns)]
        ).reshape(-1, 3)
        faces = np.array(
            [[int(t.get(k)) for k in ("v1", "v2", "v3")]
             for t in mesh.iterfind("m:triangles/m:triangle", ns)],
            dtype=np.int64,
        ).reshape(-1, 3)  # fmt: skip
        if item.get("transform"):
            matrix = np.array(item.get("transform").split(), dtype=np.float64).reshape(4, 3)
            vertices = vertices @ matrix[:3] + matrix[3]
        parts_v.append(vertices)
        parts_f.append(faces + offset)
        offset += len(vertices)
    if not parts_v:
        raise ValueError("no build items")
    return trimesh.Trimesh(np.vstack(parts_v), np.vstack(parts_f), process=False)


def merge_exact(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Merge vertices with bit-identical coordinates (-0.0 == 0.0); faces are kept as-is."""
    vertices = np.asarray(mesh.vertices, dtype=np.float64) + 0.0
    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[np.asarray(mesh.faces)]
    return trimesh.Trimesh(unique, faces, process=False)


def _check_binary_stl_size(source: Path) -> None:
    """A binary STL (no leading ``solid``) holds 84 bytes and 50 per triangle its header
    counts; a shorter or longer file was cut off or is not an STL."""
    size = source.stat().st_size
    with source.open("rb") as handle:
        head = handle.read(84)
    if head[:5].lower() == b"solid":
        return  # ASCII (a binary header may also start with "solid": trimesh tells them apart)
    if len(head) < 84:
        raise ExportError(f"cannot load {source}: {size} bytes, too short for an STL")
    count = int.from_bytes(head[80:84], "little")
    if size != 84 + 50 * count:
        raise ExportError(
            f"cannot load {source}: a binary STL of {count} triangles has {84 + 50 * count} "
            f"bytes, this file {size} (cut off or not an STL)"
        )


def load_mesh(path: str | os.PathLike[str], *, merge: bool = False) -> trimesh.Trimesh:
    """Load an STL (trimesh, ``process=False``) or 3MF file; ``merge`` joins equal vertices.

    STL triangles arrive unshared, so pass ``merge=True`` before checking watertightness.
    """
    source = Path(path)
    suffix = source.suffix.lower()
    if suffix not in (".stl", ".3mf"):
        raise ExportError(f"cannot load {source}: unsupported suffix {suffix!r} (stl, 3mf)")
    if not source.is_file():
        raise ExportError(f"cannot load {source}: no such file")
    if suffix == ".stl":
        _check_binary_stl_size(source)
    try:
        if suffix == ".3mf":
            mesh = _read_3mf(source)
        else:
            mesh = trimesh.load_mesh(source, file_type="stl", process=False)
    except Exception as exc:
        raise ExportError(f"cannot load {source}: corrupt or unreadable ({exc})") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ExportError(f"cannot load {source}: no triangles found")
    return merge_exact(mesh) if merge else mesh
