"""One closed-loop run of an arm plant with a chapter-5/6 controller (what ``fabkit sim arm``
calls): a plant, a controller and a reference in, the run and its L2 error (eq. 7.7) out."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from fabkit.errors import ValidationError

PLANTS = ("pcc", "mujoco", "generated")
CONTROLLERS = ("curvature", "impedance", "pid")
TRAJECTORIES = ("sine", "step")
#: Most controller periods one run may take (its traces are kept in memory: ~1e6 periods of a
#: 6-segment arm is a few hundred MB).
MAX_CONTROL_STEPS = 1_000_000
#: Bend of every segment the impedance runs start from and aim at (the straight arm's tip
#: Jacobian is singular, 6.5): a start of 0.05 rad and the tip of the reference's final pose.
IMPEDANCE_START_RAD = 0.05
#: Cartesian stiffness and damping of the impedance runs (thesis 7.2.1.3: diag(3, 3)).
IMPEDANCE_GAIN = 3.0


def _plant(kind: str):
    """``(plant, control model)`` for a plant name: the control model is what the model-based
    controllers use (the plant's own model for ``pcc``/``generated``)."""
    from .reproductions import mujoco_control_model
    from .sim.mujoco_arm import MujocoArmPlant
    from .sim.pcc_plant import PccPlant, generated_arm_model

    if kind == "mujoco":
        plant = MujocoArmPlant()
        return plant, mujoco_control_model(plant)
    if kind == "pcc":
        model = mujoco_control_model(MujocoArmPlant())
        return PccPlant(model), model
    from fabkit.actuators.assembly import build_arm

    model = generated_arm_model(build_arm())
    return PccPlant(model), model


def simulate_arm(
    plant: str = "pcc",
    controller: str = "curvature",
    trajectory: str = "sine",
    omega: float = 1.0,
    duration_s: float = 10.0,
    dt: float = 0.01,
) -> dict[str, Any]:
    """Run ``controller`` on ``plant`` along ``trajectory``; JSON-ready summary."""
    from .model_control import (
        CartesianImpedanceController,
        CurvatureController,
        run_tracking,
        sine_reference,
        step_reference,
    )
    from .pcc import forward_kinematics
    from .reproductions import simc_benchmark

    for name, value, allowed in (
        ("plant", plant, PLANTS),
        ("controller", controller, CONTROLLERS),
        ("trajectory", trajectory, TRAJECTORIES),
    ):
        if value not in allowed:
            raise ValidationError(
                f"{name} = {value!r}: must be one of {', '.join(allowed)}",
                parameter=name,
                value=value,
            )
    for name, value in (("omega", omega), ("duration_s", duration_s), ("dt", dt)):
        if not (math.isfinite(value) and value > 0):
            raise ValidationError(f"{name} = {value:g}: must be > 0", parameter=name, value=value)
    if trajectory == "sine" and omega * dt >= math.pi:
        # the pair breaks the rule; name the one further from its default (10 ms, 1 rad/s)
        name, value = ("dt", dt) if dt / 0.01 >= omega / 1.0 else ("omega", omega)
        raise ValidationError(
            f"{name} = {value:g}: a sine of omega = {omega:g} rad/s sampled every dt = {dt:g} s "
            f"must stay below the Nyquist limit pi / dt = {math.pi / dt:.4g} rad/s (shorten dt "
            "or lower omega)",
            parameter=name,
            value=value,
        )
    if duration_s / dt > MAX_CONTROL_STEPS:
        raise ValidationError(
            f"duration_s / dt = {duration_s:g} s / {dt:g} s: at most {MAX_CONTROL_STEPS:,} "
            "controller periods per run",
            parameter="dt",
            value=dt,
        )
    start = time.perf_counter()
    sim, model = _plant(plant)
    n = model.n
    ref = sine_reference(n, omega) if trajectory == "sine" else step_reference(n)
    if controller == "curvature":
        run = run_tracking(sim, CurvatureController(model), ref, duration_s, dt)
        result = {"l2_rad": run.l2, **_peaks(run)}
    elif controller == "pid":
        from .model_control import SimcPid

        _, models, tau_c = simc_benchmark(lambda: _plant(plant)[0], n)
        # SIMC's bound tau_c >= theta, with the sampled loop's extra delay dt / 2 (a zero-order
        # hold): the thesis-implied tau_c is 1.4 ms on the generated arm, whose fitted delays
        # reach 42 ms, and that loop diverged at the 10 ms period
        tau_c = max(tau_c, max(m.delay for m in models) + dt / 2)
        pid = SimcPid.from_models(models, tau_c)
        sim.reset()
        run = run_tracking(sim, pid, ref, duration_s, dt)
        result = {"l2_rad": run.l2, **_peaks(run), "simc_tau_c_s": tau_c}
    else:
        ctrl = CartesianImpedanceController(model, IMPEDANCE_GAIN, IMPEDANCE_GAIN)
        q_goal = ref(duration_s)[0]
        x_d = forward_kinematics(q_goal, model.lengths, model.base_angle)[-1, :2]
        start_q = np.full(n, IMPEDANCE_START_RAD)
        if hasattr(sim, "reset_curvature"):  # the MuJoCo chain: spread over its hinges
            sim.reset_curvature(start_q)
        else:
            sim.reset(start_q)
        steps = round(duration_s / dt)
        for _ in range(steps):
            sim.step(ctrl(sim.q(), sim.dq(), x_d, dt), dt)
        tip = forward_kinematics(sim.q(), model.lengths, model.base_angle)[-1, :2]
        result = {
            "target_m": x_d.tolist(),
            "final_tip_m": tip.tolist(),
            "final_error_m": float(np.linalg.norm(tip - x_d)),
        }
    return {
        "plant": plant,
        "controller": controller,
        "trajectory": trajectory,
        "omega_rad_s": omega,
        "duration_s": duration_s,
        "dt_s": dt,
        **result,
        "elapsed_s": time.perf_counter() - start,
    }


def _peaks(run) -> dict[str, Any]:
    """The final and the peak curvatures of a tracking run beside the reference's: a loop that
    leaves the reference (the generated arm's PID curls its segments past 3 rad against a
    0.26 rad sine) shows it here, not only in a large L2."""
    return {
        "final_q": run.q[-1].tolist(),
        "final_q_ref": run.q_ref[-1].tolist(),
        "peak_abs_q_rad": float(np.max(np.abs(run.q))),
        "peak_abs_q_ref_rad": float(np.max(np.abs(run.q_ref))),
    }
