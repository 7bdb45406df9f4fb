"""``fabkit materials``: list the materials database and show one material with its sources."""

from __future__ import annotations

import click

from fabkit.cli.common import json_flag
from fabkit.cli.output import emit_json, emit_table


def _fmt(value: float | None, scale: float = 1.0, digits: int = 3) -> str:
    return "-" if value is None else f"{value / scale:.{digits}g}"


@click.group("materials")
def materials() -> None:
    """Casting and structural materials: density, hardness, mix ratio, hyperelastic fits."""


@materials.command("list")
@json_flag("Print a JSON list of materials.")
def list_cmd(as_json: bool) -> None:
    """List every material (key, name, Shore, density g/cm3, E MPa, fits)."""
    from fabkit.materials import all_materials

    mats = all_materials()
    if as_json:
        emit_json([m.to_dict() for m in mats])
        return
    widths = (max(len(m.name) for m in mats), 6, 8, 9)
    header = ("name", "shore", "g/cm3", "E MPa")

    def line(cells: tuple[str, ...], fits: str) -> str:
        name, *rest = cells
        cols = [name.ljust(widths[0])] + [c.rjust(w) for c, w in zip(rest, widths[1:], strict=True)]
        return "  ".join([*cols, fits])

    rows = [("key", line(header, "fits"))]
    for m in mats:
        cells = (
            m.name,
            m.shore or "-",
            _fmt(m.density_kg_m3, 1000.0),
            _fmt(m.youngs_modulus_pa, 1e6),
        )
        rows.append((m.key, line(cells, ", ".join(m.fit_models) or "-")))
    emit_table(rows)


_UNITS = {
    "density_kg_m3": "kg/m3",
    "mix_ratio_by_mass": "A:B by mass",
    "pot_life_min": "min",
    "cure_time_min": "min",
    "tensile_strength_pa": "Pa",
    "elongation_at_break": "(fraction)",
    "modulus_100_pa": "Pa",
    "youngs_modulus_pa": "Pa",
    "melt_temperature_c": "degC",
    "pour_temperature_c": "degC",
}


@materials.command("show")
@click.argument("name")
@json_flag("Print the material as JSON.")
def show_cmd(name: str, as_json: bool) -> None:
    """Show every field of material NAME (key or display name) with its source."""
    from fabkit.materials import get_material

    m = get_material(name)
    if as_json:
        emit_json(m.to_dict())
        return
    rows: list[tuple[str, str]] = [("kind", m.kind)]
    if m.shore is not None:
        rows.append(("shore", m.shore))
    for field, unit in _UNITS.items():
        value = getattr(m, field)
        if value is None:
            continue
        text = f"{value[0]:g}:{value[1]:g}" if field == "mix_ratio_by_mass" else f"{value:g}"
        if field == "mix_ratio_by_mass" and m.mix_ratio_basis is not None:
            unit += f" (the data sheet's is by {m.mix_ratio_basis}; equal part densities taken)"
        rows.append((field, f"{text} {unit}"))
    for fit in m.hyperelastic:
        coeffs = ", ".join(f"{k}={v:g}" for k, v in fit.coefficients.items())
        rng = "" if fit.max_strain is None else f" (strain <= {fit.max_strain:g})"
        rows.append((f"fit {fit.model}", f"{coeffs} Pa{rng}; E0 = {fit.youngs_modulus_pa:.3g} Pa"))
    emit_table(rows, title=f"{m.name} ({m.key})")
    if m.notes:
        click.echo(f"notes: {m.notes}")
    grouped: dict[str, list[str]] = {}
    for fld, citation in m.sources.items():
        grouped.setdefault(citation, []).append(fld)
    source_rows = [(", ".join(fields), citation) for citation, fields in grouped.items()]
    source_rows += [(f"fit {fit.model}", fit.source) for fit in m.hyperelastic]
    emit_table(source_rows, title="sources:")


from fabkit.cli.materials_plot import plot  # noqa: E402

materials.add_command(plot)
