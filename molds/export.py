"""Make, verify, write and re-check mold sets.

:func:`export_mold_set` writes one STL per part in its print frame, the cast and the chambers
(in the actuator frame, placed by their ``placement``) and ``manifest.json``; it verifies first
and writes nothing when a check fails. :func:`load_and_check` re-reads a written directory and
re-runs the checks (for ``fabkit mold check DIR``).
"""

from __future__ import annotations

import json
import logging
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from fabkit import __version__
from fabkit.errors import ExportError, GeometryError
from fabkit.meshio import (
    dxf_bytes,
    export_bytes,
    load_mesh,
    manifest_bytes,
    safe_name,
    sha256_hex,
    svg_bytes,
    write_files,
)
from fabkit.solid import Solid

from . import REGISTRY, get_process
from .base import CAST_STAGE, MoldPart, MoldSet, OpenFace, Pour, cut_from_sheet
from .buildsheet import G_PER_KG_M3_MM3, pour_density_kg_m3
from .features import MoldFeatures
from .verify import VerificationReport, verify

log = logging.getLogger(__name__)

MANIFEST = "manifest.json"


def make_mold_set(
    actuator, process: str, features: MoldFeatures | None = None, *, segments: int = 48
) -> MoldSet:
    """The verified mold set of ``actuator`` made by ``process`` (report attached)."""
    proc = get_process(process)
    ms = proc.make(actuator, features, segments=segments)
    return ms.with_report(verify_pours(ms, proc))


def verify_pours(ms: MoldSet, proc) -> VerificationReport:
    """Verify ``ms`` and, for processes with later pours in other molds (a module-level
    ``pour_sets(ms)``, e.g. the retractable-pin process' second pour after the sleeve is
    withdrawn), every later pour's own mold set; their checks are named ``POUR:CHECK``."""
    import importlib

    report = verify(ms)
    module = importlib.import_module(proc.module_path)
    later = getattr(module, "pour_sets", None)
    if later is None:
        return report
    checks, warnings = list(report.checks), list(report.warnings)
    for sub in later(ms)[1:]:
        sub_report = verify(sub)
        # a later pour's name, or the mold's (a tray of several parts)
        label = sub.pours[0].name if len(sub.pours) == 1 else sub.parts[0].name
        checks += [replace(c, name=f"{label}:{c.name}") for c in sub_report.checks]
        warnings += list(sub_report.warnings)
    return VerificationReport(tuple(checks), tuple(warnings), report.timings_s)


def package_files(ms: MoldSet) -> tuple[dict[str, bytes], dict[str, Any]]:
    """Files (name -> bytes) and manifest of a verified mold set (not yet written)."""
    if ms.report is None:
        ms = ms.with_report(verify(ms))
    files: dict[str, bytes] = {}
    parts = []
    for p in ms.parts:
        name = f"parts/{p.name}.stl"
        data = export_bytes(p.solid.to_trimesh(), "stl")
        files[name] = data
        parts.append(
            {
                "name": p.name,
                "role": p.role,
                "file": name,
                "material": p.material,
                "stage": p.stage,
                "print_orientation": p.print_orientation,
                "placement": np.asarray(p.placement).tolist(),
                "pull_direction": list(p.pull_direction) if p.pull_direction else None,
                "withdraw_order": p.withdraw_order,
                "volume_mm3": p.volume_mm3,
                "sha256": sha256_hex(data),
                "notes": p.notes,
            }
        )
        if cut_from_sheet(p.role, p.material, p.solid):
            # cut from sheet: its outline, flat, as DXF/SVG for the laser cutter
            polygons = p.solid.sheet_outline()
            for ext, writer in (("dxf", dxf_bytes), ("svg", svg_bytes)):
                outline = f"film/{p.name}.{ext}"
                files[outline] = writer(polygons)
                parts[-1].setdefault("outline_files", []).append(outline)
    back = np.linalg.inv(ms.cast_placement)
    files["cast.stl"] = export_bytes(ms.cast.transform(back).for_stl().to_trimesh(), "stl")
    chambers = []
    for name, solid in ms.chambers:
        fname = f"chambers/{name}.stl"
        files[fname] = export_bytes(solid.transform(back).for_stl().to_trimesh(), "stl")
        chambers.append(
            {
                "name": name,
                "file": fname,
                "volume_mm3": solid.volume,
                "sha256": sha256_hex(files[fname]),
            }
        )
    core_spaces = []
    for name, solid in ms.core_spaces:
        fname = f"core_spaces/{name}.stl"
        files[fname] = export_bytes(solid.transform(back).for_stl().to_trimesh(), "stl")
        core_spaces.append({"name": name, "file": fname, "sha256": sha256_hex(files[fname])})
    pours = []
    for p in sorted(ms.pours, key=lambda q: q.order):
        # each pour's region, in its stage's assembled frame: `mold check` re-runs pour access
        fname = f"pours/{p.order:02d}-{p.name}.stl"
        files[fname] = export_bytes(p.solid.for_stl().to_trimesh(), "stl")
        # the mass as poured: a bubble-filled rubber is lighter than the rubber (as BUILD.md)
        mass = p.volume_mm3 * pour_density_kg_m3(ms, p) * G_PER_KG_M3_MM3
        pours.append(
            p.to_dict() | {"mass_g": mass, "file": fname, "sha256": sha256_hex(files[fname])}
        )
    features = ms.features.to_dict() if isinstance(ms.features, MoldFeatures) else {}
    report = ms.report.to_dict()
    manifest = {
        "fabkit_version": __version__,
        "design": ms.design,
        "process": ms.process,
        "params": ms.actuator.params.to_dict() if ms.actuator is not None else None,
        "features": features,
        "parts": parts,
        "cast": {
            "file": "cast.stl",
            "placement": np.asarray(ms.cast_placement).tolist(),
            "volume_mm3": ms.cast.volume,
            "sha256": sha256_hex(files["cast.stl"]),
        },
        "chambers": chambers,
        "core_spaces": core_spaces,
        "open_faces": [f.to_dict() for f in ms.open_faces],
        "pours": pours,
        "steps": [s.to_dict() for s in ms.steps],
        "checks": {
            k: {"passed": v["passed"], "value": v["value"], "limit": v["limit"]}
            for k, v in report["checks"].items()
        },
        "warnings": report["warnings"],
        "notes": list(ms.notes),
    }
    return files, manifest


def export_mold_set(ms: MoldSet, out_dir: str | Path, *, force: bool = False) -> dict[str, Any]:
    """Verify ``ms`` and write it into ``out_dir``; a failing check raises
    :class:`~fabkit.molds.verify.MoldCheckError` and nothing is written."""
    if ms.report is None:
        ms = ms.with_report(verify(ms))
    ms.report.raise_for_failures(f"{ms.design} by {ms.process}", hint="nothing was written")
    files, manifest = package_files(ms)
    files[MANIFEST] = manifest_bytes(manifest)
    write_files(out_dir, files, force=force)
    log.info("wrote %d files to %s", len(files), out_dir)
    return manifest


def _solid_from_file(path: Path) -> tuple[Solid, str | None]:
    mesh = load_mesh(path, merge=True)
    try:
        return Solid.from_arrays(mesh.vertices, mesh.faces, path.name), None
    except GeometryError as exc:
        return Solid.empty(), str(exc)


def load_mold_set(directory: str | Path) -> tuple[MoldSet, list[dict[str, Any]]]:
    """A mold set re-read from a written directory (no actuator), and file warnings (hash
    mismatches, meshes that are not closed)."""
    root = Path(directory)
    try:
        manifest = json.loads((root / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ExportError(f"cannot read {root / MANIFEST}: {exc}") from exc
    try:
        return _mold_set_from_manifest(root, manifest)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        what = f"missing entry {exc}" if isinstance(exc, KeyError) else str(exc)
        raise ExportError(
            f"{root / MANIFEST} is not a fabkit mold manifest ({what})",
            hint="re-export the mold set with `fabkit mold export` or `fabkit build`",
        ) from exc


def _mold_set_from_manifest(
    root: Path, manifest: dict[str, Any]
) -> tuple[MoldSet, list[dict[str, Any]]]:
    warnings: list[dict[str, Any]] = []

    def load(entry: dict[str, Any]) -> Solid:
        path = root / safe_name(entry["file"])
        data = path.read_bytes() if path.is_file() else b""
        if "sha256" in entry and sha256_hex(data) != entry["sha256"]:
            warnings.append(
                {"code": "sha256", "file": entry["file"], "message": f"{entry['file']} changed"}
            )
        solid, problem = _solid_from_file(path)
        if problem is not None:
            warnings.append({"code": "mesh", "file": entry["file"], "message": problem})
        return solid

    parts = []
    for e in manifest["parts"]:
        parts.append(
            MoldPart(
                e["name"],
                load(e),
                e["role"],
                e["material"],
                e["print_orientation"],
                np.asarray(e["placement"], float),
                tuple(e["pull_direction"]) if e.get("pull_direction") else None,
                int(e.get("withdraw_order", 0)),
                e.get("stage", "cast"),
                e.get("notes", ""),
            )
        )
    place = np.asarray(manifest["cast"]["placement"], float)
    cast = load(manifest["cast"]).transform(place)
    chambers = tuple((c["name"], load(c).transform(place)) for c in manifest.get("chambers", []))
    core_spaces = tuple(
        (c["name"], load(c).transform(place)) for c in manifest.get("core_spaces", [])
    )
    faces = tuple(
        OpenFace(f["name"], f["kind"], tuple(f["lo"]), tuple(f["hi"]))
        for f in manifest.get("open_faces", [])
    )
    pours = tuple(
        Pour(
            e["name"],
            e["material"],
            load(e),
            int(e["order"]),
            e.get("stage", CAST_STAGE),
            e.get("notes", ""),
            tuple(e.get("removed", ())),
            e.get("upside_down", False) is True,
        )
        for e in manifest.get("pours", [])
        if "file" in e  # sets written before the pours were
    )
    feats = manifest.get("features") or {}
    features = MoldFeatures.from_mapping(feats) if feats else SimpleNamespace(clearance=0.0)
    ms = MoldSet(
        design=manifest["design"],
        process=manifest["process"],
        actuator=None,
        parts=tuple(parts),
        cast=cast,
        cast_placement=place,
        chambers=chambers,
        core_spaces=core_spaces,
        pours=pours,
        open_faces=faces,
        features=features,
    )
    return ms, warnings


def load_and_check(directory: str | Path) -> VerificationReport:
    """Re-read a written mold set and re-run every check on the files (those of the later
    pours' own molds too, as :func:`verify_pours`)."""
    return check_mold_set(*load_mold_set(directory))


def check_mold_set(ms: MoldSet, warnings: list[dict[str, Any]] | tuple = ()) -> VerificationReport:
    """Every check on a mold set read back by :func:`load_mold_set`, its file ``warnings``
    first among the report's."""
    proc = REGISTRY.get(ms.process)
    # every pour as `make_mold_set` checked it, later pours in molds of their own included
    report = verify(ms) if proc is None or not ms.pours else verify_pours(ms, proc)
    return VerificationReport(report.checks, tuple(warnings) + report.warnings, report.timings_s)
