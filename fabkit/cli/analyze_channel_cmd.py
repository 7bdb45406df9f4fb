"""``fabkit analyze channel``: Algorithm 3.1, channel diameter and wall against pressure."""

from __future__ import annotations

import click

from fabkit.cli.common import json_option
from fabkit.cli.output import emit_json, emit_table

# rows of the text table (the first and last step are always shown)
_TEXT_ROWS = 11


@click.command("channel")
@click.option(
    "--material",
    "material",
    default="ecoflex-00-30",
    show_default=True,
    help="Material key or name (`fabkit materials list`).",
)
@click.option(
    "--model",
    "model",
    default=None,
    help="Hyperelastic fit (yeoh, ogden, mooney-rivlin, neo-hookean); best by default.",
)
@click.option(
    "--mode",
    type=click.Choice(["planar", "uniaxial"]),
    default="planar",
    show_default=True,
    help="Deformation the hoop stress is looked up in.",
)
@click.option("--diameter", required=True, help="Inner channel diameter with its unit, e.g. 2.8mm.")
@click.option("--wall", "wall", required=True, help="Wall thickness with its unit, e.g. 1.5mm.")
@click.option(
    "--p-max", "p_max", required=True, help="Maximum gauge pressure with its unit, e.g. 60kPa."
)
@click.option(
    "--steps",
    type=click.IntRange(1, 100_000),
    default=100,
    show_default=True,
    help="Pressure increments.",
)
@click.option(
    "--iterations",
    type=click.IntRange(1, 1000),
    default=1,
    show_default=True,
    help="Stress -> strain -> geometry passes per step: 1 is Algorithm 3.1 as written (the "
    "stress uses the previous step's geometry, so the strain lags the equilibrium and depends "
    "on --steps); 200 converge to it.",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write a PNG of diameter and wall against pressure.",
)
@click.option("--force", is_flag=True, help="Overwrite an existing --plot file.")
@json_option
def channel(
    material: str,
    model: str | None,
    mode: str,
    diameter: str,
    wall: str,
    p_max: str,
    steps: int,
    iterations: int,
    plot_path: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """Grow a cylindrical channel with pressure (thesis Algorithm 3.1), gauge pressure."""
    from fabkit.analysis.channel import analyze_channel, channel_plot_png
    from fabkit.units import m_to_mm, parse_quantity

    result = analyze_channel(
        material,
        parse_quantity(diameter, "m", parameter="--diameter", positive=True, unit_required=True),
        parse_quantity(wall, "m", parameter="--wall", positive=True, unit_required=True),
        parse_quantity(p_max, "pa", parameter="--p-max", positive=True, unit_required=True),
        steps=steps,
        model=model,
        mode=mode,
        iterations=iterations,
    )
    lag = _equilibrium_lag(result, steps, iterations) if iterations < CONVERGED_PASSES else None
    if plot_path is not None:
        from fabkit.meshio import write_atomic

        write_atomic(plot_path, channel_plot_png(result), force=force)
    if as_json:
        emit_json(
            result.to_dict()
            | {
                "mode": result.mode,
                "stop_index": result.stop_index,
                "limit_pressure_pa": result.limit_pressure_pa,
                "fit_max_strain": result.fit_max_strain,
                "extrapolated": result.extrapolated.tolist(),
                "steps": steps,
                "iterations": iterations,
                "equilibrium_strain": None if lag is None else lag,
            }
        )
        return
    n = result.stop_index
    picks = sorted({round(k * n / (_TEXT_ROWS - 1)) for k in range(_TEXT_ROWS)})
    rows = [("step", "p kPa    h mm     t mm     strain   stress kPa")]
    for i in picks:
        rows.append(
            (
                str(i),
                f"{result.pressure_pa[i] / 1e3:<8.3g} {m_to_mm(result.diameter_m[i]):<8.4g} "
                f"{m_to_mm(result.wall_m[i]):<8.4g} {result.strain[i]:<8.3g} "
                f"{result.stress_pa[i] / 1e3:.4g}",
            )
        )
    title = (
        f"{result.material} ({result.model}, {result.mode}); stopped: {result.stopped} at step "
        f"{n}; limit pressure {result.limit_pressure_pa / 1e3:.4g} kPa (gauge)"
    )
    emit_table(rows, title=title)
    if n == 0 and result.stopped != "p_max":
        # the first increment already jumped past the limit: the table has the rest state only
        click.echo(
            f"note: the first pressure step is past the limit at "
            f"{result.limit_pressure_pa / 1e3:.4g} kPa; lower --p-max or raise --steps to see "
            "the curve up to it"
        )
    if result.extrapolated.any():
        click.echo(
            f"note: strains above {result.fit_max_strain:g} are beyond the data of the "
            f"{result.model} fit"
        )
    if lag is not None and abs(result.strain[n] - lag) > LAG_NOTE * abs(lag):
        click.echo(
            f"note: as written ({iterations} pass a step) the last strain, "
            f"{result.strain[n]:.3g}, lags the equilibrium at this pressure, {lag:.3g}; "
            f"--iterations {CONVERGED_PASSES} converges to it"
        )
    if plot_path is not None:
        click.echo(f"plot: {plot_path}")


#: Passes per step that converge Algorithm 3.1's fixed point: 2e-6 relative on the thesis'
#: cylindrical channel at 21.4 kPa, near its limit point (100 passes: 6e-4).
CONVERGED_PASSES = 200
#: Pressure steps of the converged run the lag is measured against (at most the run's own).
EQUILIBRIUM_STEPS = 200
#: The text output notes a lag of the last strain beyond this share of the equilibrium one.
LAG_NOTE = 0.05


def _equilibrium_lag(result, steps: int, iterations: int) -> float | None:
    """The converged strain at the last step's pressure (None when the run stopped early: the
    converged run stops elsewhere)."""
    from fabkit.analysis.channel import analyze_channel

    if result.stopped != "p_max":
        return None
    conv = analyze_channel(
        result.material,
        float(result.diameter_m[0]),
        float(result.wall_m[0]),
        float(result.pressure_pa[result.stop_index]),
        # the equilibrium does not depend on the path to it: a few hundred steps find it
        steps=min(steps, EQUILIBRIUM_STEPS),
        model=result.model,
        mode=result.mode,
        iterations=CONVERGED_PASSES,
    )
    return float(conv.strain[conv.stop_index]) if conv.stopped == "p_max" else None
