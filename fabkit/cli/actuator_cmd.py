"""``fabkit actuator list|show|export``."""

from __future__ import annotations

from pathlib import Path

import click

from fabkit.cli.common import json_option, resolve_design, set_option, spec_option
from fabkit.cli.output import emit_json, emit_table


@click.group()
def actuator() -> None:
    """Parametric actuators: the ribbed, cylindrical and pleated segments, SoFi's tail, the
    finger and the hand (`fabkit actuator list`)."""


@actuator.command("list")
@json_option
def list_cmd(as_json: bool) -> None:
    """List the registered morphologies."""
    from fabkit.actuators import REGISTRY

    rows = [{"name": m.name, "section": m.section, "summary": m.summary} for m in REGISTRY.values()]
    if as_json:
        emit_json(rows)
        return
    for r in rows:
        click.echo(f"{r['name']:<12} thesis {r['section']:<8} {r['summary']}")


@actuator.command("show")
@click.argument("morph", required=False)
@spec_option
@set_option
@json_option
def show(morph, spec_path, assignments, as_json) -> None:
    """Derived properties of a design: dimensions, chamber volumes, parts, masses."""
    from fabkit.actuators import get_morphology

    design = resolve_design(morph, spec_path, assignments)
    params = design.params()
    act = get_morphology(design.morphology).build(params)
    summary = act.summary()
    if as_json:
        # each parameter's unit, bounds and doc beside its value (Params.describe())
        emit_json({**summary, "param_specs": type(params).describe()})
        return
    dims = summary["dimensions_mm"]
    rows = [
        ("morphology", act.morphology),
        ("dimensions", f"{dims['length']:.1f} x {dims['width']:.1f} x {dims['thickness']:.1f} mm"),
    ]
    for side, vol in summary["chamber_volume_ml"].items():
        rows.append(
            (
                f"chamber {side}",
                f"{vol:.3f} ml  (box estimate from these parameters, as Table 3.1 counts: "
                f"{summary['table_box_estimate_ml']:.3f} ml)",
            )
        )
    rows += [
        ("mass", f"{summary['mass_g']:.2f} g"),
        ("thinnest wall", f"{summary['min_wall_mm']:.2f} mm"),
    ]
    emit_table(rows, title=design.name)
    click.echo("parts:")
    for p in summary["parts"]:
        click.echo(
            f"  {p['name']:<24} {p['role']:<17} {p['material']:<16} "
            f"{p['volume_mm3']:>10.1f} mm^3 {p['mass_g']:>8.2f} g"
        )
    if summary["bores"] or summary["pockets"]:
        click.echo("openings a mold keeps free:")
    for b in summary["bores"]:
        label, what = f"bore {b['name']}", f"{b['fit']} fit"
        click.echo(f"  {label:<24} {what:<35} {b['volume_mm3']:>10.1f} mm^3")
    for q in summary["pockets"]:
        label = f"pocket {q['insert']}"
        click.echo(f"  {label:<24} {q['description']:<35} {q['volume_mm3']:>10.1f} mm^3")


@actuator.command("export")
@click.argument("morph", required=False)
@spec_option
@set_option
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@click.option(
    "--format", "fmt", type=click.Choice(["stl", "3mf"]), default="stl", show_default=True
)
@click.option("--preview", is_flag=True, help="Also write preview.png.")
@click.option(
    "--force",
    is_flag=True,
    help="Replace the package in --out (files the earlier one wrote and this one does not are "
    "removed; other files are kept).",
)
@json_option
def export(morph, spec_path, assignments, out_dir, fmt, preview, force, as_json) -> None:
    """Write one mesh per part and per chamber plus manifest.json into --out."""
    from fabkit.actuators import get_morphology
    from fabkit.actuators.export import export_actuator

    design = resolve_design(morph, spec_path, assignments)
    act = get_morphology(design.morphology).build(design.params())
    manifest = export_actuator(act, out_dir, fmt=fmt, preview=preview, force=force)
    if as_json:
        emit_json(manifest)
        return
    click.echo(
        f"wrote {len(manifest['parts'])} parts and {len(manifest['chambers'])} chambers "
        f"to {Path(out_dir)}/ ({fmt})"
    )
