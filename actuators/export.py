"""Export an :class:`Actuator` as a fabrication package: one mesh per part and per chamber,
``manifest.json`` and optionally a preview PNG. Every solid is checked before anything is
written, and nothing is written when any target exists without ``force``."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from fabkit import __version__
from fabkit.errors import GeometryError
from fabkit.meshio import export_bytes, manifest_bytes, sha256_hex, write_files
from fabkit.preview import Layer, render_png

from .base import Actuator

log = logging.getLogger(__name__)

#: Preview colours per part role.
ROLE_COLORS = {
    "soft-body": "#9ecae1",
    "constraint-layer": "#3182bd",
    "inner-layer": "#41b6c4",
    "endplate": "#2c7fb8",
    "inlet": "#a6611a",
    "film": "#636363",
}
CHAMBER_COLOR = "#fdd835"


def preview_layers(actuator: Actuator, *, chambers_only: bool = False) -> list[Layer]:
    """Layers for a preview: translucent parts, chambers in yellow."""
    layers = (
        []
        if chambers_only
        else [
            Layer(p.solid, ROLE_COLORS.get(p.role, "#bbbbbb"), 0.35, p.name) for p in actuator.parts
        ]
    )
    layers += [Layer(c.solid, CHAMBER_COLOR, 1.0, c.name) for c in actuator.chambers]
    return layers


def preview_png(actuator: Actuator) -> bytes:
    return render_png([(f"{actuator.morphology}", preview_layers(actuator))])


def package_files(
    actuator: Actuator, *, fmt: str = "stl", preview: bool = False, prefix: str = ""
) -> tuple[dict[str, bytes], dict[str, Any]]:
    """The files of an actuator package (name -> bytes) and its manifest (not yet written)."""
    problems = actuator.check()
    if problems:
        raise GeometryError(
            f"{actuator.morphology}: {problems[0]}"
            + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else "")
        )
    files: dict[str, bytes] = {}
    parts, chambers = [], []
    for p in actuator.parts:
        name = f"{prefix}{p.name}.{fmt}"
        data = export_bytes(p.solid.to_trimesh(), fmt)
        files[name] = data
        parts.append(
            {
                "name": p.name,
                "role": p.role,
                "material": p.material,
                "file": name,
                "volume_mm3": p.solid.volume,
                "sha256": sha256_hex(data),
            }
        )
    for c in actuator.chambers:
        name = f"{prefix}{c.name}.{fmt}"
        data = export_bytes(c.solid.to_trimesh(), fmt)
        files[name] = data
        chambers.append(
            {
                "name": c.name,
                "side": c.side,
                "file": name,
                "volume_ml": c.volume_ml,
                "sha256": sha256_hex(data),
            }
        )
    if preview:
        files[f"{prefix}preview.png"] = preview_png(actuator)
    manifest = {
        "fabkit_version": __version__,
        "morphology": actuator.morphology,
        "params": actuator.params.to_dict(),
        "format": fmt,
        "parts": parts,
        "chambers": chambers,
        **actuator.openings(),
        "bounding_box_mm": actuator.bounds.tolist(),
        "dimensions_mm": actuator.dimensions_mm,
        "table_box_estimate_ml": actuator.table_box_estimate_ml,
    }
    return files, manifest


def export_actuator(
    actuator: Actuator,
    out_dir: str | Path,
    *,
    fmt: str = "stl",
    preview: bool = False,
    force: bool = False,
) -> dict[str, Any]:
    """Write the package into ``out_dir`` atomically; return the manifest."""
    files, manifest = package_files(actuator, fmt=fmt, preview=preview)
    files["manifest.json"] = manifest_bytes(manifest)
    write_files(out_dir, files, force=force)
    log.info("wrote %d files to %s", len(files), out_dir)
    return manifest


def arm_package_files(arm, *, fmt: str = "stl") -> tuple[dict[str, bytes], dict[str, Any]]:
    """An arm as an assembly: one mesh per segment and for the end effector (each the union of
    its parts, placed along the straight arm), ``arm.<fmt>`` with everything, and a manifest."""
    from fabkit.solid import Solid

    groups: dict[str, list] = {}
    for name, solid, _material in arm.placed_solids():
        groups.setdefault(name.split("-", 1)[0], []).append(solid)
    files: dict[str, bytes] = {}
    entries = []
    for group, solids in groups.items():
        body = Solid.union_all(solids).for_stl().check(group)
        data = export_bytes(body.to_trimesh(), fmt)
        files[f"{group}.{fmt}"] = data
        entries.append(
            {
                "name": group,
                "file": f"{group}.{fmt}",
                "volume_mm3": body.volume,
                "bounding_box_mm": body.bounds.tolist(),
                "sha256": sha256_hex(data),
            }
        )
    everything = Solid.union_all(s for solids in groups.values() for s in solids)
    files[f"arm.{fmt}"] = export_bytes(everything.for_stl().to_trimesh(), fmt)
    manifest = {
        "fabkit_version": __version__,
        "arm": arm.summary(),
        "format": fmt,
        "components": entries,
        "assembly": {"file": f"arm.{fmt}", "sha256": sha256_hex(files[f"arm.{fmt}"])},
    }
    return files, manifest


def export_arm(arm, out_dir: str | Path, *, fmt: str = "stl", force: bool = False) -> dict:
    """Write the arm assembly into ``out_dir`` atomically; return the manifest."""
    files, manifest = arm_package_files(arm, fmt=fmt)
    files["manifest.json"] = manifest_bytes(manifest)
    write_files(out_dir, files, force=force)
    return manifest
