"""``fabkit reproduce NAME``: a thesis experiment in simulation, ours beside the thesis'."""

from __future__ import annotations

import click

from fabkit.cli.common import json_option
from fabkit.cli.output import emit_json

NAMES = ("identification", "fig7-6", "surface-tracing", "physical")
#: ``--quick``: small runs of the same experiments (for a smoke test, not the thesis' numbers).
QUICK = {
    "fig7-6": {"frequencies": (0.3, 1.0, 3.0, 10.0), "duration_s": 12.0},
    "surface-tracing": {"targets": 3, "duration_s": 6.0},
    "physical": {"amplitudes_deg": (13.0,), "omega_multiples": (8,)},
}


@click.command()
@click.argument("name", type=click.Choice(NAMES))
@click.option("--quick", is_flag=True, help="Small parameters (all but identification).")
@click.option(
    "--workers",
    type=click.IntRange(1, 64),
    default=1,
    show_default=True,
    help="Parallel processes (all but identification).",
)
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), help="Write a PNG.")
@click.option("--force", is_flag=True, help="Overwrite the --plot file.")
@json_option
def reproduce(
    name: str, quick: bool, workers: int, plot_path: str | None, force: bool, as_json: bool
) -> None:
    """Run reproduction NAME; JSON holds ``ours`` and ``thesis``."""
    from fabkit.control import reproductions as rp

    kwargs = dict(QUICK.get(name, {})) if quick else {}
    if name != "identification":
        kwargs["workers"] = workers
    if name == "surface-tracing" and plot_path is not None:
        kwargs["keep_paths"] = True
    result = rp.REPRODUCTIONS[name](**kwargs)
    if plot_path is not None:
        from fabkit.meshio import write_atomic

        if name not in rp.PLOTS:
            raise click.UsageError(f"--plot is not available for {name}")
        write_atomic(plot_path, rp.PLOTS[name](result), force=force)
    if name == "surface-tracing":
        for data in result["ours"].values():
            for run in data["runs"]:
                run.pop("path_m", None)
    if as_json:
        emit_json(result)
        return
    click.echo(f"{name}: {result['setup']['plant']}, {result['elapsed_s']:.1f} s")
    printers = {
        "identification": _identification,
        "fig7-6": _fig7_6,
        "surface-tracing": _surface,
        "physical": _physical,
    }
    printers[name](result)


def _identification(result: dict) -> None:
    ours, thesis = result["ours"], result["thesis"]
    k_lo, k_hi = thesis["stiffness_Nm_per_rad"]
    d_lo, d_hi = thesis["damping_Nms_per_rad"]
    click.echo(f"{'segment':<9}{'k ours':>10}{'k thesis':>16}{'d ours':>10}{'d thesis':>16}")
    for i, (k, d) in enumerate(
        zip(ours["stiffness_Nm_per_rad"], ours["damping_Nms_per_rad"], strict=True), start=1
    ):
        click.echo(
            f"{i:<9}{k:>10.3f}{f'{k_lo:.3f}-{k_hi:.3f}':>16}{d:>10.3f}"
            f"{f'{d_lo:.2f}-{d_hi:.2f}':>16}"
        )


def _fig7_6(result: dict) -> None:
    ours = result["ours"]
    click.echo(f"thesis (Fig. 7-6): {result['thesis']['claim']}")
    click.echo(f"{'omega rad/s':>12}{'L2 (6.29)':>12}{'L2 PID':>12}")
    for w, c, p in zip(
        ours["omega_rad_s"], ours["l2_curvature_rad"], ours["l2_pid_rad"], strict=True
    ):
        click.echo(f"{w:>12.3g}{c:>12.4f}{p:>12.4f}")
    click.echo(
        "ours: (6.29) beats the PID at every omega >= 1 rad/s: "
        f"{'yes' if ours['curvature_beats_pid_from_1_rad_s'] else 'no'}"
    )


def _surface(result: dict) -> None:
    t = result["thesis"]["impedance_final_error_m"]
    click.echo(
        f"thesis (impedance): mean {t['mean']:.2g} m, min {t['min']:.2g} m, max {t['max']:.2g} m;"
        f" benchmark: {result['thesis']['benchmark']}"
    )
    for name, data in result["ours"].items():
        e = data["final_error_m"]
        click.echo(
            f"ours ({name}, {len(data['runs'])} targets): mean {e['mean']:.3g} m, "
            f"min {e['min']:.3g} m, max {e['max']:.3g} m"
        )


def _physical(result: dict) -> None:
    ours = result["ours"]
    click.echo(f"thesis (Fig. 7-13): {result['thesis']['claim']}")
    pid = "l2_pid_rad" in ours["cases"][0]
    head = f"{'case':<34}{'L2 (6.29)':>11}{'sat.':>6}" + (
        f"{'L2 PID':>10}{'sat.':>6}" if pid else ""
    )
    click.echo(head)
    for r in ours["cases"]:
        sat = r["saturated_fraction_curvature"]
        line = f"{r['case']:<34}{r['l2_curvature_rad']:>11.4f}{sat:>6.0%}"
        if pid:
            line += f"{r['l2_pid_rad']:>10.4f}{r['saturated_fraction_pid']:>6.0%}"
        click.echo(line)
    for r in ours["cases"]:
        if "tau12_phase_shift_periods" in r:
            click.echo(
                f"ours (7.14): tau_1,2 / tau_3..6 amplitude {r['tau12_to_tau36_amplitude']:.2f}, "
                f"phase shift {r['tau12_phase_shift_periods']:.2f} periods (thesis: larger, "
                f"~{result['thesis']['tau12_phase_shift_periods']:g})"
            )
