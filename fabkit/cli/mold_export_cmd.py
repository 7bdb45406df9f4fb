"""``fabkit mold export``: make, verify and write a design's mold set."""

from __future__ import annotations

from pathlib import Path

import click

from fabkit.cli.common import json_option, resolve_design, set_option, spec_option
from fabkit.cli.output import emit_json


@click.command("export")
@click.argument("morph", required=False)
@spec_option
@set_option
@click.option(
    "--process",
    "process",
    help="Casting process (default: the design's, else the first that can make it, as "
    "`fabkit build` chooses; see `fabkit mold processes`).",
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@click.option(
    "--force",
    is_flag=True,
    help="Replace the mold set in --out (files the earlier one wrote and this one does not are "
    "removed; other files are kept).",
)
@json_option
def export(morph, spec_path, assignments, process, out_dir, force, as_json) -> None:
    """Write the verified mold set (one STL per part, cast, manifest.json) into --out.

    Mold features take --set mold.KEY=VALUE (e.g. mold.wall=4mm)."""
    from fabkit.actuators import get_morphology
    from fabkit.build import resolve_process
    from fabkit.errors import ValidationError
    from fabkit.molds.export import export_mold_set, make_mold_set
    from fabkit.molds.printability import printability_warnings

    design = resolve_design(morph, spec_path, assignments, mold=True)
    features = design.features()  # the spec's [mold] table and the mold.KEY=VALUE sets
    actuator = get_morphology(design.morphology).build(design.params())
    if process is None:  # the design's, else the one `fabkit build` would choose
        process, notes = resolve_process(design, actuator)
        for note in notes:
            click.echo(f"warning [{note.code}]: {note.message}", err=True)
        if process is None:
            raise ValidationError(
                f"the {design.morphology} design has no chamber: there is nothing to cast "
                "around, so no mold set (name one with --process to try anyway)",
                parameter="--process",
            )
    ms = make_mold_set(actuator, process, features)
    manifest = export_mold_set(ms, out_dir, force=force)
    # the printability report, as `fabkit build` gives it (not written: not a check)
    narrow = printability_warnings(ms)
    if as_json:
        emit_json({**manifest, "printability": narrow})
        return
    click.echo(
        f"wrote {len(manifest['parts'])} parts of the {design.morphology} {process} mold set "
        f"to {Path(out_dir)}/; all {len(manifest['checks'])} checks passed"
    )
    for w in [*manifest["warnings"], *narrow]:  # as `fabkit build` words them
        click.echo(f"  warning [mold-{w['code']}]: {w['message']}")
