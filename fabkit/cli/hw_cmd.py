"""``fabkit hw``: the rig (Jrk drivers, NatNet motion capture, safety) live or emulated."""

from __future__ import annotations

import click

from fabkit.cli.common import FiniteFloat, json_option, options_named
from fabkit.cli.output import emit_json, emit_table

config_option = click.option(
    "--config",
    "config_path",
    type=click.Path(dir_okay=False),
    help="Rig description hw.toml (default: the built-in emulated rig).",
)
emulate_option = click.option(
    "--emulate", is_flag=True, help="Replace every device by its emulator (pty / loopback)."
)
#: The emulated arms (fabkit.control.hw.config.PLANTS; listed here so --help stays instant).
PLANT_CHOICES = ("quasistatic", "mujoco")
plant_option = click.option(
    "--plant",
    type=click.Choice(PLANT_CHOICES),
    default=None,
    help="Simulated arm of the emulated rig [default: the config's [rig] plant, quasistatic].",
)


def _rig(config_path: str | None, emulate: bool):
    """The rig config and whether to emulate it (the built-in rig is always emulated)."""
    from fabkit.control.hw.config import RigConfig, load_config

    if config_path is None:
        return RigConfig(name="built-in", emulate=True), True
    config = load_config(config_path)
    return config, emulate or config.emulated


@click.group()
def hw() -> None:
    """Hardware: run, probe and calibrate the rig (thesis 3.6.9, 7.2.2.1)."""


@hw.command("run")
@config_option
@emulate_option
@click.option(
    "--controller", type=click.Choice(["curvature"]), default="curvature", show_default=True
)
@click.option("--duration", default="10s", show_default=True, help="Wall-clock run time.")
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Seed of the emulators' faults.",
)
@click.option(
    "--mocap-loss",
    type=FiniteFloat(unit=""),
    default=0.0,
    show_default=True,
    help="Emulated motion-capture frame loss, a fraction in [0, 1) (or a share: 30%).",
)
@plant_option
@json_option
def run(config_path, emulate, controller, duration, seed, mocap_loss, plant, as_json) -> None:
    """Run the curvature controller on the rig; report loop rate, latency and safety."""
    from fabkit.control.hw.hil import HilFaults, run_hil
    from fabkit.units import parse_quantity

    config, emulated = _rig(config_path, emulate)
    # an aborted run raises HilAborted; with --json its error object carries the report
    named = {"natnet_emulator.loss": "--mocap-loss", "duration_s": "--duration"}
    with options_named({**named, "controller": "--controller"}):
        report = run_hil(
            config,
            duration_s=parse_quantity(duration, "s", parameter="--duration"),
            emulate=emulated,
            controller=controller,
            faults=HilFaults(mocap_loss=mocap_loss),
            seed=seed,
            plant=plant,
        ).to_dict()
    if as_json:
        emit_json(report)
        return
    lat, jit = report["latency_ms"], report["jitter_ms"]
    rows = [
        (
            "rig",
            f"{report['rig']} "
            + (
                f"(emulated, {report['plant']['plant']} arm)"
                if report["emulated"]
                else "(hardware)"
            ),
        ),
        ("loop rate", f"{report['loop_rate_hz']:.1f} Hz (target {report['rate_hz']:g} Hz)"),
        ("latency", f"median {lat['median']:.3f} ms, p99 {lat['p99']:.3f} ms"),
        (
            "jitter",
            f"std {jit['std']:.3f} ms, p99 {jit['p99_abs_dev']:.3f} ms"
            + (
                " (stalled: the machine held the loop; its timing is not the controller's)"
                if jit.get("stalled")
                else ""
            ),
        ),
        ("updates", f"{report['updates']} ({report['held_updates']} on held estimates)"),
        ("dropped packets", str(report["dropped_packets"])),
        (
            "limit violations",
            f"{report['limit_violations']} (exceeded on the wire: {report['limits_exceeded']})",
        ),
        ("safe state", report["safety"]["final_state"]),
    ]
    if report["tracking"]["l2_rad"] is not None:
        rows.append(("L2 error (7.7)", f"{report['tracking']['l2_rad']:.4f} rad"))
    emit_table(rows, title="hw run")


@hw.command("probe")
@config_option
@emulate_option
@plant_option
@json_option
def probe(config_path, emulate, plant, as_json) -> None:
    """Read every Jrk channel and one motion-capture frame."""
    from fabkit.control.hw.hil_tools import probe as probe_rig

    config, emulated = _rig(config_path, emulate)
    result = probe_rig(config, emulate=emulated, plant=plant)
    if as_json:
        emit_json(result)
        return
    rows = [
        (
            ch["name"],
            f"{ch['port']} #{ch['device']}: feedback {ch['feedback']} "
            f"({ch['placement_ticks']:.0f} ticks), flags 0x{ch['error_flags']:04x}",
        )
        for ch in result["channels"]
    ]
    m = result["mocap"]
    rows.append(("mocap", f"{m['server']} NatNet {m['natnet_version']}, frame {m['frame']}"))
    rows.append(("marker sets", ", ".join(f"{k}:{v}" for k, v in m["marker_sets"].items())))
    emit_table(rows, title=f"hw probe: {result['rig']}")


@hw.command("calibrate")
@config_option
@emulate_option
@click.option("--levels", default=5, show_default=True, help="Differential placements stepped.")
@click.option("--settle", default="1s", show_default=True, help="Settling time per level.")
@plant_option
@json_option
def calibrate(config_path, emulate, levels, settle, plant, as_json) -> None:
    """Fit each segment's static gain dq/du from steps and motion capture (Fig. 7-12)."""
    from fabkit.control.hw.hil_tools import calibrate as calibrate_rig
    from fabkit.units import parse_quantity

    config, emulated = _rig(config_path, emulate)
    with options_named({"levels": "--levels", "settle_s": "--settle"}):
        result = calibrate_rig(
            config,
            emulate=emulated,
            levels=levels,
            settle_s=parse_quantity(settle, "s", parameter="--settle"),
            plant=plant,
        )
    if as_json:
        emit_json(result)
        return
    rows = [
        (f"segment {i}", f"gain {g:.2f} rad/m, offset {b:+.4f} rad, R^2 {r:.4f}")
        for i, (g, b, r) in enumerate(
            zip(
                result["static_gain_rad_per_m"],
                result["offset_rad"],
                result["r_squared"],
                strict=True,
            )
        )
    ]
    rows.append(("model gain", f"{result['model_gain_rad_per_m']:.2f} rad/m"))
    rows.append(("[control]", result["toml"]))
    emit_table(rows, title=f"hw calibrate: {result['rig']}")
    for w in result["warnings"]:
        click.echo(f"warning: {w}", err=True)
