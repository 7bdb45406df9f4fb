"""``fabkit arm show|plan|grasp``: the generated arm, whole-arm planning and grasp planning."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from fabkit.cli.common import json_option
from fabkit.cli.output import emit_json, emit_table
from fabkit.errors import ExportError, ValidationError

_arm_options = [
    click.option(
        "--segment",
        type=click.Choice(["cylindrical", "ribbed", "pleated"]),
        default="cylindrical",
        show_default=True,
    ),
    click.option("--segments", "count", type=int, default=6, show_default=True),
    click.option(
        "--effector",
        type=click.Choice(["pleated-gripper", "hemisphere", "none"]),
        default="pleated-gripper",
        show_default=True,
    ),
    click.option(
        "--q-limit",
        "q_limit",
        default=None,
        metavar="ANGLE",
        help="Curvature limit per segment: an angle in (0, 180deg] (e.g. 45deg; a bare "
        "number is in rad), 'analysis' (the generated design's) or 'thesis' (the rig's "
        "measured 60 deg). Default: analysis; plan: the environment file's, if it has one; "
        "grasp-trials: thesis.",
    ),
]


def arm_options(fn):
    for option in reversed(_arm_options):
        fn = option(fn)
    return fn


def geometry_options(fn):
    """The arm options that shape its geometry (the curvature limit is the model's, not the
    geometry's)."""
    for option in reversed(_arm_options[:-1]):
        fn = option(fn)
    return fn


def _model(segment, count, effector, q_limit, env=None):
    from fabkit.actuators.assembly import ArmParams, build_arm
    from fabkit.cli.common import options_named
    from fabkit.control.arm import arm_model
    from fabkit.units import parse_quantity

    with options_named({"arm.segment_count": "--segments"}):
        arm = build_arm(ArmParams(segment=segment, segment_count=count, end_effector=effector))
    model = arm_model(arm, base_angle=env.base_angle if env is not None else 0.0)
    if q_limit == "thesis":
        from fabkit.control.arm import THESIS_Q_LIMIT_RAD, THESIS_Q_LIMIT_SOURCE

        model = model.with_limit(THESIS_Q_LIMIT_RAD, THESIS_Q_LIMIT_SOURCE)
    elif q_limit is not None and q_limit != "analysis":
        model = model.with_limit(parse_quantity(q_limit, "rad", parameter="--q-limit"), "--q-limit")
    elif q_limit is None and env is not None and env.arm_q_limit is not None:
        model = model.with_limit(env.arm_q_limit, "environment file (arm.q_limit_rad)")
    return arm, model


@click.group()
def arm() -> None:
    """Planar multi-segment arms built from generated segments."""


@arm.command("show")
@arm_options
@json_option
def show(segment, count, effector, q_limit, as_json) -> None:
    """The arm's geometry and its analysed control model."""
    arm_, model = _model(segment, count, effector, q_limit)
    data = {"arm": arm_.summary(), "model": model.to_dict()}
    if as_json:
        emit_json(data)
        return
    s, m = data["arm"], data["model"]
    emit_table(
        [
            ("segments", f"{s['segments']} x {s['segment']} ({s['segment_lengths_mm'][0]:.1f} mm)"),
            ("end effector", f"{s['end_effector']} ({s['effector_mass_g']:.1f} g)"),
            ("total", f"{s['total_length_mm']:.1f} mm, {s['total_mass_g']:.1f} g"),
            (
                "curvature limit",
                f"{m['q_limit_deg']:.1f} deg per segment ({m['sources']['q_limit_rad']})",
            ),
            (
                "hull",
                f"half width {m['half_width_m'] * 1e3:.2f} mm, bulge "
                f"{m['bulge_at_limit_m'] * 1e3:.2f} mm at the limit",
            ),
        ],
        title="arm",
    )


@arm.command("export")
@geometry_options
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False))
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
def export(segment, count, effector, out_dir, fmt, force, as_json) -> None:
    """Write the straight arm as an assembly: one mesh per segment and effector, arm.stl."""
    from fabkit.actuators.assembly import ArmParams, build_arm
    from fabkit.actuators.export import export_arm

    arm_ = build_arm(ArmParams(segment=segment, segment_count=count, end_effector=effector))
    manifest = export_arm(arm_, out_dir, fmt=fmt, force=force)
    if as_json:
        emit_json(manifest)
        return
    click.echo(f"wrote {len(manifest['components'])} components and arm.{fmt} to {out_dir}")


@arm.command("plan")
@click.option("--env", "env_path", required=True, type=click.Path(dir_okay=False))
@click.option(
    "--goal", default="all", show_default=True, help="Goal number (from 1), name or 'all'."
)
@arm_options
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None)
@click.option("--animate", "gif_path", type=click.Path(dir_okay=False), default=None)
@click.option("--force", is_flag=True, help="Overwrite plot files.")
@json_option
def plan(
    env_path, goal, segment, count, effector, q_limit, plot_path, gif_path, force, as_json
) -> None:
    """Algorithm 5.4 through a confined environment; Table 7.1 layout per goal."""
    from fabkit.control.environment import load_environment
    from fabkit.control.planning import plan_goals

    for option, path, suffix, kind in (
        ("--plot", plot_path, ".png", "a PNG image"),
        ("--animate", gif_path, ".gif", "a GIF animation"),
    ):
        if path is not None and not str(path).lower().endswith(suffix):
            raise ValidationError(
                f"{option} = {path}: writes {kind}; name the file *{suffix}",
                parameter=option,
                value=path,
            )
        if path is not None and Path(path).exists() and not force:
            # before any work: a refused GIF must not leave a new PNG beside the old GIF
            raise ExportError(f"{option} = {path} exists; pass --force to overwrite")
    env = load_environment(env_path)
    _, model = _model(segment, count, effector, q_limit, env)
    if not env.goals:
        raise ValidationError(f"--env = {env_path}: the environment has no goals to plan")
    if goal.isdigit():  # people count goals from 1, as the file's default names do
        number = int(goal)
        if not 1 <= number <= len(env.goals):
            raise ValidationError(
                f"--goal = {goal}: {env_path} has goals 1 to {len(env.goals)}",
                parameter="--goal",
                value=goal,
            )
        goal = number - 1
    plans = plan_goals(model.kinematics(), model.hull(), env, goal)
    _write_plots(env, plans, model, plot_path, gif_path, force)
    data = {
        "environment": env.name,
        "model": model.to_dict(),
        "goals": [p.to_dict() | {"summary": p.summary()} for p in plans],
    }
    if as_json:
        emit_json(data)
        return
    click.echo(
        f"{'goal':<22}{'t_solve [s]':>12}{'pos. error [cm]':>17}{'rot. error [deg]':>18}"
        f"{'contacts':>10}"
    )
    for p in plans:
        s = p.summary()
        click.echo(
            f"{p.goal:<22}{s['mean_solve_time_s']:>12.3f}"
            f"{s['final_position_error_m'] * 100:>17.3f}"
            f"{s['final_rotation_error_deg']:>18.3f}{s['contacts']:>10d}"
        )


def _write_plots(env, plans, model, plot_path, gif_path, force):
    from fabkit.meshio import write_atomic

    if plot_path is not None:
        from fabkit.control.plotting import plan_png

        write_atomic(plot_path, plan_png(env, plans, model.kinematics(), model.hull()), force=force)
    if gif_path is not None:
        from fabkit.control.plotting import plan_gif

        write_atomic(
            gif_path, plan_gif(env, plans[0], model.kinematics(), model.hull()), force=force
        )


@arm.command("grasp")
@click.option(
    "--object",
    "obj",
    required=True,
    metavar="X,Y,R",
    help="Object centre and radius in metres (units allowed: 15cm,25cm,2cm).",
)
@arm_options
@click.option(
    "--base-angle", default="90deg", show_default=True, help="Base heading (a bare number is rad)."
)
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None)
@click.option("--force", is_flag=True)
@json_option
def grasp(obj, segment, count, effector, q_limit, base_angle, plot_path, force, as_json) -> None:
    """Algorithm 5.5: approach configurations toward a round object."""
    import numpy as np

    from fabkit.control.planning import plan_grasp
    from fabkit.errors import ValidationError
    from fabkit.units import parse_quantity

    parts = obj.split(",")
    if len(parts) != 3:
        raise ValidationError(f"--object {obj!r}: expected X,Y,R", parameter="--object")
    x, y, r = (parse_quantity(v, "m", parameter="--object") for v in parts)
    if r <= 0:
        raise ValidationError(
            f"--object {obj!r}: the radius R must be > 0, not {parts[2].strip()!r}",
            parameter="--object",
            value=obj,
        )
    _, model = _model(segment, count, effector, q_limit)
    from dataclasses import replace

    model = replace(model, base_angle=parse_quantity(base_angle, "rad", parameter="--base-angle"))
    kin = model.kinematics()
    result = plan_grasp(kin, np.zeros(kin.n), (x, y), r, model.effector_length_m or 0.06)
    if plot_path is not None:
        from fabkit.control.plotting import grasp_png
        from fabkit.meshio import write_atomic

        write_atomic(
            plot_path, grasp_png(result, kin, model.hull(), np.zeros(kin.n), (x, y), r), force=force
        )
    data = {
        "feasible": result.feasible,
        "approach_configurations": result.q.tolist(),
        "radii_m": result.radii.tolist(),
        "phi_rad": result.phi.tolist(),
        "capture_error_m": result.capture_error_m,
        "solve_time_s": result.solve_time_s,
        "model": model.to_dict(),
    }
    if as_json:
        emit_json(data)
        return
    state = "feasible" if result.feasible else "NOT feasible (outside the reachable workspace)"
    click.echo(
        f"grasp of ({x:.3f}, {y:.3f}) m, r = {r * 100:.1f} cm: {state}; "
        f"{len(result.q)} approach configurations in {result.solve_time_s:.3f} s"
    )


@arm.command("grasp-trials")
@arm_options
@click.option(
    "--repeats", type=click.IntRange(min=1), default=5, show_default=True, help="Trials per place."
)
@click.option(
    "--dead-band",
    default="0.02rad",
    show_default=True,
    help="Stick-slip band per segment (an assumption; see control.scenarios).",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@json_option
def grasp_trials(segment, count, effector, q_limit, repeats, dead_band, seed, as_json) -> None:
    """Thesis 7.1.3 in simulation: grasp and place at five locations, REPEATS times each.

    A reproduction of the thesis' rig, so the curvature limit defaults to its measured 60 deg
    (``--q-limit analysis`` uses the generated design's)."""
    from dataclasses import replace

    from fabkit.control.scenarios import Tracking, grasp_and_place_trials
    from fabkit.units import parse_quantity

    _, model = _model(segment, count, effector, "thesis" if q_limit is None else q_limit)
    model = replace(model, base_angle=float(np.pi / 2))
    band = parse_quantity(dead_band, "rad", parameter="--dead-band")
    if not (np.isfinite(band) and band >= 0.0):
        raise ValidationError(
            f"--dead-band = {dead_band!r}: the stick-slip band must be 0 or more",
            parameter="--dead-band",
            value=dead_band,
        )
    tracking = Tracking(dead_band_rad=band)
    result = grasp_and_place_trials(
        model.kinematics(),
        model.effector_length_m or 0.06,
        repeats=repeats,
        tracking=tracking,
        seed=seed,
    )
    data = result.to_dict() | {"model": model.to_dict()}
    if as_json:
        emit_json(data)
        return
    click.echo(
        f"curvature limit {np.rad2deg(model.q_limit_rad):.1f} deg ({model.sources['q_limit_rad']})"
    )

    def mean(key: str) -> str:  # none placed: no time to average (null in the JSON)
        value = data[key]
        return "none placed" if value is None else f"{value:.1f} s"

    click.echo(
        f"{data['successes']} of {data['trials']} placed (thesis: 23 of 25); mean "
        f"approach {mean('mean_approach_time_s')}, return {mean('mean_return_time_s')}"
    )
