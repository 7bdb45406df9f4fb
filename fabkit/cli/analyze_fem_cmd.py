"""``fabkit analyze fem``: large-deflection beam model (Exudyn) of a design's bending."""

from __future__ import annotations

import math
import re

import click

from fabkit.cli.common import (
    json_option,
    options_named,
    resolve_design,
    set_option,
    spec_option,
)
from fabkit.errors import ValidationError

_UNIT = re.compile(r"[A-Za-z]+\s*$")


#: Gauge pressure cannot fall below minus one atmosphere (a perfect vacuum), Pa.
VACUUM_GAUGE_PA = -101_325.0
#: Most pressures one ``--pressure`` range may ask for (each is a static solve).
MAX_PRESSURES = 1000


def _gauge(text: str, parameter: str) -> float:
    from fabkit.units import parse_quantity

    value = parse_quantity(text, "pa", parameter=parameter)
    if not (math.isfinite(value) and value >= VACUUM_GAUGE_PA):
        raise ValidationError(
            f"{parameter} = {text!r}: a gauge pressure must be finite and at least "
            "-101.325 kPa (a vacuum)",
            parameter=parameter,
            value=text,
        )
    return value


def _is_number(text: str) -> bool:
    """A bare number, ``inf`` and ``nan`` among them (letters that are not a unit)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def parse_pressure_range(text: str) -> list[float]:
    """``"0:60kPa:13"`` -> 13 pressures in Pa from 0 to 60 kPa; ``"30kPa"`` -> one. A bare
    start or stop takes the other's unit; bare numbers alone need one (``30`` would be 30 Pa,
    as ``analyze channel --p-max`` refuses it too), but for 0. Gauge pressures, none below a
    vacuum; at most :data:`MAX_PRESSURES` of them."""
    parts = [p.strip() for p in str(text).split(":")]
    bare = [p for p in parts[:2] if _is_number(p)]
    # (inf and nan are numbers too; the range checks below name them)
    if len(bare) == min(len(parts), 2) and any(0 < abs(float(p)) < math.inf for p in bare):
        example = "0:60kPa:13" if len(parts) == 3 else f"{parts[0]}kPa"
        raise ValidationError(
            f"--pressure = {text!r}: give the unit, e.g. '{example}' (a bare number would be "
            "pascals, easily meant as kPa)",
            parameter="--pressure",
            value=text,
        )
    if len(parts) == 1:
        return [_gauge(parts[0], "--pressure")]
    if len(parts) != 3:
        raise ValidationError(
            f"--pressure = {text!r}: expected START:STOP:COUNT, e.g. 0:60kPa:13",
            parameter="--pressure",
            value=text,
        )
    start, stop, count = parts
    units = [None if _is_number(s) else _UNIT.search(s) for s in (start, stop)]
    if units[0] is None and units[1] is not None:
        start += units[1].group(0)
    if units[1] is None and units[0] is not None:
        stop += units[0].group(0)
    lo = _gauge(start, "--pressure start")
    hi = _gauge(stop, "--pressure stop")
    if not count.isdigit() or not 1 <= int(count) <= MAX_PRESSURES:
        raise ValidationError(
            f"--pressure = {text!r}: COUNT must be a whole number from 1 to {MAX_PRESSURES}, "
            f"not {count!r}",
            parameter="--pressure",
            value=text,
        )
    n = int(count)
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)] if n > 1 else [lo]


@click.command("fem")
@click.argument("morph", required=False)
@spec_option
@set_option
@click.option(
    "--pressure",
    default="0:60kPa:13",
    show_default=True,
    help="Pressures START:STOP:COUNT (units allowed) or one value.",
)
@click.option("--elements", type=int, default=None, help="Beam elements (default 16).")
@click.option("--blocking", is_flag=True, help="Also report the blocking force (Fig. 3-6).")
@json_option
def fem(morph, spec_path, assignments, pressure, elements, blocking, as_json) -> None:
    """Bend angle (and blocking force) versus pressure from a geometrically exact beam."""
    from fabkit.actuators import get_morphology
    from fabkit.analysis.fem import FemSettings, analyze_fem
    from fabkit.cli.output import emit_json, emit_table

    pressures = parse_pressure_range(pressure)
    with options_named({"fem.elements": "--elements"}):
        settings = FemSettings() if elements is None else FemSettings(elements=elements)
    design = resolve_design(morph, spec_path, assignments)
    act = get_morphology(design.morphology).build(design.params())
    result = analyze_fem(act, pressures, settings, blocking=blocking)
    if as_json:
        emit_json({"morphology": design.morphology, **result.to_dict()})
        return
    emit_table(
        [
            ("bending stiffness", f"{result.bending_stiffness_Nm2:.4g} N m^2"),
            (
                "actuation gain",
                f"{result.actuation_gain_Nm_per_Pa:.4g} N m/Pa (the rest geometry's: M linear "
                "in p; `analyze characterize` follows the chambers' growth)",
            ),
            ("elements", str(settings.elements)),
        ],
        title=f"{design.morphology}: beam model ({result.source})",
    )
    header = f"  {'p [kPa]':>8}  {'M [N m]':>10}  {'angle [deg]':>11}"
    click.echo(header + (f"  {'F_block [N]':>11}" if blocking else ""))
    for i, p in enumerate(result.pressure_pa):
        line = (
            f"  {p / 1e3:8.2f}  {result.moment_Nm[i]:10.4g}  "
            f"{math.degrees(result.angle_rad[i]):11.2f}"
        )
        if blocking:
            line += f"  {result.blocking_force_N[i]:11.4g}"
        click.echo(line)
