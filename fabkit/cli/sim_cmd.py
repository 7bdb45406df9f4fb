"""``fabkit sim arm``: one closed-loop run of an arm plant with a controller."""

from __future__ import annotations

import click

from fabkit.cli.common import json_option, options_named
from fabkit.cli.output import emit_json, emit_table


@click.group()
def sim() -> None:
    """Closed-loop simulation of arm plants."""


@sim.command("arm")
@click.option(
    "--plant", type=click.Choice(["pcc", "mujoco", "generated"]), default="pcc", show_default=True
)
@click.option(
    "--controller",
    type=click.Choice(["curvature", "impedance", "pid"]),
    default="curvature",
    show_default=True,
)
@click.option(
    "--trajectory", type=click.Choice(["sine", "step"]), default="sine", show_default=True
)
@click.option(
    "--omega",
    default="1",
    show_default=True,
    help="Reference frequency (rad/s; units allowed: 1rad/s, 0.2Hz).",
)
@click.option("--duration", default="10s", show_default=True)
@click.option("--dt", default="10ms", show_default=True, help="Control period.")
@json_option
def arm(plant, controller, trajectory, omega, duration, dt, as_json) -> None:
    """Run CONTROLLER on PLANT along a sine (7.6) or step reference; report eq. 7.7."""
    from fabkit.control.simulate import simulate_arm
    from fabkit.units import parse_quantity

    with options_named({"dt": "--dt", "omega": "--omega", "duration_s": "--duration"}):
        result = simulate_arm(
            plant,
            controller,
            trajectory,
            omega=parse_quantity(omega, "rad/s", parameter="--omega", positive=True),
            duration_s=parse_quantity(duration, "s", parameter="--duration", positive=True),
            dt=parse_quantity(dt, "s", parameter="--dt", positive=True),
        )
    if as_json:
        emit_json(result)
        return
    rows = [("plant", plant), ("controller", controller), ("trajectory", trajectory)]
    if "l2_rad" in result:
        rows.append(("L2 error (7.7)", f"{result['l2_rad']:.4f} rad"))
        rows.append(
            (
                "peak curvature",
                f"{result['peak_abs_q_rad']:.3f} rad (reference {result['peak_abs_q_ref_rad']:.3f}"
                " rad)",
            )
        )
    else:
        rows.append(("final tip error", f"{result['final_error_m'] * 1000:.2f} mm"))
    rows.append(("wall time", f"{result['elapsed_s']:.2f} s"))
    emit_table(rows, title="sim arm")
