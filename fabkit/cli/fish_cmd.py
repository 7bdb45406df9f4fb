"""``fabkit fish build|swim|evaluate|depth``: SoFi, the soft robotic fish (thesis ch. 4)."""

from __future__ import annotations

import math
from pathlib import Path

import click

from fabkit.cli.common import FiniteFloat, json_option, options_named
from fabkit.cli.output import emit_json, emit_table

FREQUENCIES = ("low", "medium", "high")


@click.group()
def fish() -> None:
    """Build SoFi's parts, molds and MuJoCo model; simulate swimming and depth control."""


def _package(force: bool, out_dir: str) -> dict:
    """Tail, its lost-wax molds, the assembly, the MJCF and a manifest, written in one atomic
    batch (the packaging spans actuators, molds and control, so it lives above them)."""
    from fabkit import __version__
    from fabkit.actuators.export import package_files as tail_files
    from fabkit.actuators.fish_assembly import build as build_fish
    from fabkit.control.fish.model import build_model
    from fabkit.meshio import export_bytes, manifest_bytes, sha256_hex, write_files
    from fabkit.molds.buildsheet import build_sheet_files
    from fabkit.molds.export import make_mold_set
    from fabkit.molds.export import package_files as mold_files

    fish_asm = build_fish()
    files, tail_manifest = tail_files(fish_asm.tail, prefix="tail/")
    ms = make_mold_set(fish_asm.tail, "lost-wax")
    ms.report.raise_for_failures("fish tail by lost-wax", hint="nothing was written")
    m_files, mold_manifest = mold_files(ms)
    files.update({f"molds/{k}": v for k, v in m_files.items()})
    files["molds/manifest.json"] = manifest_bytes(mold_manifest)
    # the tail's build sheet with its previews, as `fabkit build fish_tail` writes it
    sheet, sheet_files = build_sheet_files(ms, design_name="sofi-tail")
    files.update(sheet_files)
    files["build_sheet.json"] = manifest_bytes(sheet.to_dict())
    files["tail/manifest.json"] = manifest_bytes(tail_manifest)
    parts = []
    for name, solid in fish_asm.assembly_solids():
        data = export_bytes(solid.for_stl().to_trimesh(), "stl")
        files[f"assembly/{name}.stl"] = data
        parts.append({"name": name, "file": f"assembly/{name}.stl", "sha256": sha256_hex(data)})
    files["assembly.stl"] = export_bytes(fish_asm.assembly_mesh(), "stl")
    fm = build_model(fish_asm)
    files["sofi.xml"] = fm.to_xml().encode()
    summary = fish_asm.summary()
    manifest = {
        "fabkit_version": __version__,
        "fish": summary,
        "assembly_files": parts,
        "tail_chain": fm.chain.to_dict(),
        "mold_checks": {k: v["passed"] for k, v in mold_manifest["checks"].items()},
        "files": {k: sha256_hex(v) for k, v in sorted(files.items())},
    }
    files["manifest.json"] = manifest_bytes(manifest)
    write_files(out_dir, files, force=force)
    return {
        "out": out_dir,
        "files": len(files),
        "mass_kg": summary["mass_kg"],
        "dimensions_mm": summary["dimensions_mm"],
        "net_buoyancy_n": summary["net_buoyancy_n"],
        "metacentric_height_mm": summary["metacentric_height_mm"],
        "mold_checks_passed": all(manifest["mold_checks"].values()),
    }


@fish.command()
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
@click.option(
    "--force",
    is_flag=True,
    help="Replace the package in --out (files the earlier one wrote and this one does not are "
    "removed; other files are kept).",
)
@json_option
def build(out_dir, force, as_json) -> None:
    """Write the tail, its lost-wax molds and build sheet (BUILD.md with previews), the fish
    assembly STL, the MJCF and a manifest."""
    data = _package(force, out_dir)
    if as_json:
        emit_json(data)
        return
    d = data["dimensions_mm"]
    emit_table(
        [
            ("wrote", f"{data['files']} files to {Path(out_dir)}/"),
            ("size", f"{d['length']:.0f} x {d['height']:.0f} x {d['width']:.0f} mm"),
            ("mass", f"{data['mass_kg']:.3f} kg (net buoyancy {data['net_buoyancy_n']:.2g} N)"),
            ("metacentric height", f"{data['metacentric_height_mm']:.1f} mm"),
            ("mold checks", "passed" if data["mold_checks_passed"] else "FAILED"),
        ],
        title="fish build",
    )


def _plot(path: str, force: bool, panels: list[tuple[str, str, list]]) -> None:
    """A PNG with one panel per (xlabel, ylabel, [(x, y, label)])."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fabkit.meshio import write_atomic

    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4))
    axes = [axes] if len(panels) == 1 else list(axes)
    for ax, (xl, yl, lines) in zip(axes, panels, strict=True):
        for x, y, label in lines:
            ax.plot(x, y, label=label)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, alpha=0.3)
        if any(label for *_, label in lines):
            ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(path, buf.getvalue(), force=force)


@fish.command()
@click.option("--thrust", type=click.IntRange(0, 3), default=3, show_default=True)
@click.option("--frequency", type=click.Choice(FREQUENCIES), default="medium", show_default=True)
@click.option("--yaw", type=click.IntRange(-3, 3), default=0, show_default=True)
@click.option("--pitch", type=click.IntRange(-3, 3), default=0, show_default=True)
@click.option("--duration", required=True, help="Simulated time (e.g. 20s; a bare number is in s).")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), help="Write a PNG.")
@click.option("--force", is_flag=True, help="Overwrite an existing plot.")
@json_option
def swim(thrust, frequency, yaw, pitch, duration, plot_path, force, as_json) -> None:
    """Simulate SoFi swimming with one command for --duration seconds."""
    from fabkit.control.fish.swim import Command
    from fabkit.control.fish.swim import swim as run
    from fabkit.units import parse_quantity

    duration = parse_quantity(duration, "s", parameter="--duration", positive=True)
    cmd = Command(thrust=thrust, frequency=frequency, yaw=yaw, pitch=pitch)
    if as_json:
        trace = run(cmd, duration)
    else:
        from fabkit.cli.output import progress_bar

        with progress_bar() as bar:
            task = bar.add_task("simulating", total=1.0)
            trace = run(cmd, duration, progress=lambda f: bar.update(task, completed=f))
    from fabkit.control.fish.swim import THESIS

    radius, rate = trace.turn()
    vertical = trace.vertical_speed_m_s()
    data = {
        "command": cmd.__dict__,
        "duration_s": duration,
        "speed_m_s": trace.speed_m_s(),
        "speed_body_lengths_s": trace.speed_m_s() / trace.body_length_m,
        "vertical_speed_m_s": vertical,
        "dive_speed_m_s": abs(vertical),
        "turn_radius_m": radius,
        "yaw_rate_rad_s": rate,
        "tail_amplitude_rad": trace.tail_amplitude_rad(),
        "final_position_m": trace.position[-1].tolist(),
        "real_time_factor": duration / trace.wall_time_s if trace.wall_time_s > 0 else None,
        "thesis": THESIS,
    }
    if plot_path is not None:
        p = trace.position
        _plot(
            plot_path,
            force,
            [
                ("x (m)", "y (m)", [(p[:, 0], p[:, 1], "path")]),
                ("t (s)", "tail deflection (rad)", [(trace.t, trace.tail_angle, "")]),
                ("t (s)", "z (m)", [(trace.t, p[:, 2], "")]),
            ],
        )
        data["plot"] = plot_path
    if as_json:
        emit_json(data)
        return
    short = "run too short to measure"
    emit_table(
        [
            (
                "speed",
                _shown(data["speed_m_s"], ".3f", "m/s", short)
                + _also(data["speed_body_lengths_s"], ".2f", "BL/s")
                + f"   thesis {THESIS['speed_m_s']} m/s at thrust 3, medium",
            ),
            (
                "vertical speed",
                f"{_shown(vertical, '.3f', 'm/s', short)}   thesis {THESIS['dive_speed_m_s']} "
                "m/s with the planes at +-45 deg",
            ),
            (
                "turn radius",
                # undefined only with under three tail cycles to fit the circle to
                _shown(radius, ".2f", "m", short)
                + _also(rate, ".3f", "rad/s", "yaw rate ")
                + f"   thesis {THESIS['turn_radius_m']} m at yaw +-3",
            ),
            ("tail amplitude", f"{data['tail_amplitude_rad']:.3f} rad"),
            ("real-time factor", f"{data['real_time_factor']:.0f}x"),
        ],
        title="fish swim",
    )


@fish.command()
@click.option(
    "--duration",
    default=None,
    help="Simulated time per case, e.g. 60s (default 60 s: 30 s start-up, 30 s measured).",
)
@json_option
def evaluate(duration, as_json) -> None:
    """The thesis' swimming tests (4.8): straight, turns, dives; ours beside the thesis'."""
    from fabkit.control.fish import swim as sw
    from fabkit.units import parse_quantity

    kw = (
        {}
        if duration is None
        else {"duration_s": parse_quantity(duration, "s", parameter="--duration", positive=True)}
    )
    if as_json:
        result = sw.evaluate(**kw)
    else:
        from fabkit.cli.output import progress_bar

        with progress_bar() as bar:
            task = bar.add_task("straight", total=5.0)
            order = ["straight", "left", "right", "up", "down"]

            def show(name: str, f: float) -> None:
                bar.update(task, completed=order.index(name) + f, description=name)

            result = sw.evaluate(progress=show, **kw)
    data = result.to_dict()
    if as_json:
        emit_json(data)
        return
    t = sw.THESIS
    short, turn = "run too short to measure", "no turn measured"
    emit_table(
        [
            (
                "straight speed",
                f"{_shown(data['speed_m_s'], '.3f', 'm/s', short)}   thesis {t['speed_m_s']} m/s",
            ),
            (
                "turn radius",
                f"{_shown(data['turn_radius_m'], '.3f', 'm', turn)} (left "
                f"{_shown(data['turn_radius_left_m'], '.3f', 'm', turn)}, right "
                f"{_shown(data['turn_radius_right_m'], '.3f', 'm', turn)})   thesis "
                f"{t['turn_radius_m']} m",
            ),
            (
                "dive speed",
                f"{_shown(data['dive_speed_m_s'], '.3f', 'm/s', short)} (climb "
                f"{_shown(data['climb_speed_m_s'], '.3f', 'm/s', short)}, descent "
                f"{_shown(data['descent_speed_m_s'], '.3f', 'm/s', short)})   thesis "
                f"{t['dive_speed_m_s']} m/s",
            ),
            ("real-time factor", f"{data['real_time_factor']:.0f}x"),
        ],
        title=f"fish evaluate ({t['conditions']})",
    )


def _shown(value, fmt: str, unit: str, undefined: str) -> str:
    """``value`` in ``unit``, or what it means when it is not a number (NaN, inf: the JSON
    has null)."""
    if value is None or not math.isfinite(value):
        return f"undefined ({undefined})"
    return f"{value:{fmt}} {unit}"


def _also(value, fmt: str, unit: str, label: str = "") -> str:
    """`` (LABEL VALUE UNIT)`` beside a main figure, or nothing when ``value`` is undefined."""
    if value is None or not math.isfinite(value):
        return ""
    return f" ({label}{value:{fmt}} {unit})"


def _steps(text: str) -> list[float]:
    from fabkit.errors import ValidationError
    from fabkit.units import parse_quantity

    try:
        # an empty item (``2.2,,2``) is an error, as in ``modem range --distances``
        return [parse_quantity(s.strip(), "m", parameter="--steps") for s in text.split(",")]
    except ValidationError:
        raise
    except ValueError as exc:
        raise ValidationError(f"--steps = {text!r}: {exc}", parameter="--steps") from None


@fish.command()
@click.option("--steps", required=True, help="Comma-separated depths, e.g. 2.2,2.4,2.0 (m).")
@click.option(
    "--baseline",
    type=FiniteFloat(lo=0.0, hi=50.0, unit="m"),
    default=2.0,
    show_default=True,
    help="Start depth below the surface, m (units allowed: 2m, 150cm).",
)
@click.option(
    "--relay-duration",
    type=FiniteFloat(lo=1.0, hi=3600.0, unit="s"),
    default=120.0,
    show_default=True,
    help="Length of each of the two relay tuning tests, s (units allowed: 2min).",
)
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), help="Write a PNG.")
@click.option("--force", is_flag=True, help="Overwrite an existing plot.")
@json_option
def depth(steps, baseline, relay_duration, plot_path, force, as_json) -> None:
    """Tune the BCU depth PID on two relay tests and run the 4.10 depth steps."""
    from fabkit.control.fish.buoyancy import depth_experiment

    with options_named({"duration_s": "--relay-duration", "steps": "--steps"}):
        trace, relays = depth_experiment(
            _steps(steps), baseline_m=baseline, relay_duration_s=relay_duration
        )
    data = trace.to_dict()
    data["relay_tests"] = [
        {
            "relay_m": r.relay_m,
            "amplitude_m": r.amplitude_m,
            "period_s": r.period_s,
            "ultimate_gain": r.ultimate_gain,
        }
        for r in relays
    ]
    if plot_path is not None:
        _plot(
            plot_path,
            force,
            [
                (
                    "t (s)",
                    "depth (m)",
                    [(trace.t, trace.depth, "depth"), (trace.t, trace.setpoint, "set")],
                ),
                (
                    "t (s)",
                    "piston (mm from mid)",
                    [
                        (trace.t, trace.strokes[:, 0] * 1e3, "aft"),
                        (trace.t, trace.strokes[:, 1] * 1e3, "fore"),
                    ],
                ),
            ],
        )
        data["plot"] = plot_path
    if as_json:
        emit_json(data)
        return
    g = trace.gains
    rows = [("PID", f"Kp {g.kp:.4g} m/m, Ti {g.ti_s:.3g} s, Td {g.td_s:.3g} s")]
    for s in trace.steps:
        settle = f"{s['settling_time_s']:.1f} s" if s["settled"] else "not settled"
        rows.append(
            (
                f"{s['from_m']:.2f} -> {s['to_m']:.2f} m",
                f"settling {settle}, dive speed {s['dive_speed_m_s']:.3f} m/s",
            )
        )
    emit_table(rows, title="fish depth")
