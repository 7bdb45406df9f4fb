"""``fabkit build [SPEC] --out DIR``: the main job."""

from __future__ import annotations

from pathlib import Path

import click

from fabkit.cli.common import json_option, set_option
from fabkit.cli.output import emit_json
from fabkit.errors import SpecError, ValidationError


@click.command()
@click.argument("spec_path", metavar="[SPEC|MORPH]", required=False)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@set_option
@click.option(
    "--format", "fmt", type=click.Choice(["stl", "3mf"]), default="stl", show_default=True
)
@click.option(
    "--force",
    is_flag=True,
    help="Replace the package in --out (files the earlier one wrote and this one does not are "
    "removed; other files are kept).",
)
@json_option
def build(spec_path, out_dir, assignments, fmt, force, as_json) -> None:
    """Build the fabrication package of SPEC, a design spec TOML, or of a morphology's
    defaults (MORPH, e.g. ribbed; a file of that name wins), by default the thesis' pleated
    gripper by lost wax: actuator/, molds/ (verified) and BUILD.md with previews when the design
    is cast (a printed part such as the hand has neither), summaries.

    Mold features take --set mold.KEY=VALUE (e.g. mold.wall=4mm)."""
    from fabkit.build import STAGES, build_design
    from fabkit.cli.output import progress_bar

    design = _design(spec_path)
    # mold.KEY=VALUE sets go to the design's [mold] table, so design.toml records them
    design = design.with_overrides(assignments, mold=True)
    with progress_bar(disable=as_json) as bar:
        task = bar.add_task("build", total=len(STAGES))

        def progress(stage: str, index: int, total: int) -> None:
            bar.update(task, completed=index, total=total, description=stage)

        result = build_design(design, out_dir, fmt=fmt, force=force, progress=progress)
    if as_json:
        emit_json(result.to_dict())
        return
    s = result.summary
    how = f" by {result.process}" if result.process else ""
    click.echo(
        f"built {design.name} ({design.morphology}{how}) into {Path(out_dir)}: "
        f"{len(result.files)} files in {sum(result.timings.values()):.2f} s"
    )
    for side, vol in s["chamber_volume_ml"].items():
        click.echo(f"  {side} chamber {vol:.3f} ml")
    click.echo(f"  mass {s['mass_g']:.1f} g")
    sheet = result.build_sheet
    if sheet is not None:
        for p in sheet.pours:
            click.echo(
                f"  pour {p.order} {p.name}: {p.volume_ml:.1f} ml {p.material_name}, "
                f"weigh out {p.weighed_total_g:.1f} g"
            )
        click.echo(f"  print {sheet.print_volume_ml:.0f} ml ({sheet.print_mass_g:.0f} g PLA)")
        click.echo(f"  steps in {Path(out_dir) / 'BUILD.md'}")
    for w in result.warnings:
        click.echo(f"  warning [{w.code}]: {w.message}")


def _design(spec_path: str | None):
    """The design to build: the default, a spec file, or a morphology's defaults when no file
    of that name exists and the name has neither a suffix nor a folder (so a mistyped
    ``my_design.toml`` still reports the missing file; a folder of that name, such as an
    earlier ``--out ribbed``, is no spec)."""
    from fabkit import spec
    from fabkit.actuators import REGISTRY, get_morphology

    if not spec_path:
        return spec.default_design()
    path = Path(spec_path)
    if path.is_file():
        return spec.load(path)
    if spec_path in REGISTRY:
        return spec.design_for(spec_path)
    if path.is_dir():
        raise SpecError("a folder, not a spec file", path=spec_path, parameter="SPEC")
    if path.suffix or len(path.parts) > 1:
        return spec.load(path)
    try:
        get_morphology(spec_path)
    except ValidationError as exc:
        raise SpecError(
            f"no such spec file, and {exc}", path=spec_path, parameter="SPEC", value=spec_path
        ) from None
    raise AssertionError("unreachable: get_morphology accepted a name REGISTRY lacks")
