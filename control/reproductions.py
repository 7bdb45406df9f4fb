"""Reproductions of the thesis' simulated experiments, each returning ``ours`` beside ``thesis``.

- :func:`identification` (7.2.1.2): a constant 1 N m on each segment of the 60-link MuJoCo arm
  in turn (from rest, 10 s sampled at 25 Hz), then least squares (7.1) with the augmented
  model (6.18) supplying the known inertial, Coriolis and gravity forces.
- :func:`fig7_6` (7.2.1.4, Fig. 7-6): sinusoidal curvature tracking (7.6), L2 error (7.7) of
  the curvature controller (6.29) and the SIMC PID (7.3) over frequency.
- :func:`surface_tracing` (7.2.1.5, Fig. 7-8/7-9): Algorithm 6.1 with the Cartesian impedance
  controller (6.35) and with the PID plus kinematic inversion (7.5) against the wall field (7.8).
- :func:`~fabkit.control.reproduce_physical.physical` (7.2.2.3, Fig. 7-13): the physical arm's
  identified model (7.11), G = 0, behind saturating pistons (7.9), tracking (7.12)-(7.14).
"""

from __future__ import annotations

import time

import numpy as np

from .reproduce_physical import PHYSICAL_CONTROL_PERIOD_S, physical, plot_physical

#: Thesis 7.2.1.2: identified per-segment stiffness [N m/rad] and damping [N m s/rad] ranges.
THESIS_IDENTIFICATION = {
    "stiffness_Nm_per_rad": [0.498, 0.510],
    "damping_Nms_per_rad": [1.84, 2.03],
}


def identification(
    sample_rate_hz: float = 25.0, duration_s: float = 10.0, torque_Nm: float = 1.0
) -> dict:
    """Identify k and d of the MuJoCo chain as the thesis does; JSON-ready result."""
    from .dynamics import AugmentedModel
    from .identification import Trajectory, identify_trajectories
    from .sim.mujoco_arm import MujocoArmPlant

    start = time.perf_counter()
    plant = MujocoArmPlant()
    model = AugmentedModel(
        plant.lengths,
        plant.masses,
        np.zeros(6),
        np.zeros(6),
        gravity=(0.0, -plant.params.gravity_m_s2),
        base_angle=-np.pi / 2,
    )
    runs = []
    for segment in range(6):
        plant.reset()
        tau = np.zeros(6)
        tau[segment] = torque_Nm
        qs = [plant.q()]
        for _ in range(round(duration_s * sample_rate_hz)):
            qs.append(plant.step(tau, 1.0 / sample_rate_hz))
        q = np.array(qs)
        t = np.arange(len(q)) / sample_rate_hz
        runs.append(Trajectory(t=t, q=q, tau=np.tile(tau, (len(t), 1))))
    result = identify_trajectories(model, runs, window=11)
    return {
        "name": "identification",
        "ours": {
            "stiffness_Nm_per_rad": result.stiffness.tolist(),
            "damping_Nms_per_rad": result.damping.tolist(),
            "relative_residual": result.relative_residual.tolist(),
        },
        "thesis": THESIS_IDENTIFICATION,
        "setup": {
            "torque_Nm": torque_Nm,
            "duration_s": duration_s,
            "sample_rate_hz": sample_rate_hz,
            "plant": "MuJoCo 60-link arm (7.2.1.1)",
        },
        "elapsed_s": time.perf_counter() - start,
    }


# -- shared set-up of the 7.2.1 simulations ------------------------------------------------------

#: Thesis eq. 7.4: the SIMC-PID proportional gains [N m/rad]. SIMC leaves the closed-loop time
#: constant tau_c free when the identified delay is zero (ours is); the thesis does not state
#: its choice, so :func:`implied_tau_c` infers it from these gains on our identified models.
#: Our gains themselves always come from our identified models.
THESIS_SIMC_KP = (7.2, 3.6, 9.3, 11.2, 9.0, 7.2)
#: Controller sample period [s] of our simulations (the thesis does not state the simulated
#: one); 63 samples per period at the fastest reference, 10 rad/s.
CONTROL_PERIOD_S = 0.01


def mujoco_control_model(plant):
    """The augmented model (6.18) the controllers use for the 60-link chain: segment lengths
    and masses measured on the chain, k and d its series values ``k_joint/10``, ``d_joint/10``
    (what :func:`identification` recovers within 3 %), hanging along gravity."""
    from .dynamics import AugmentedModel

    p = plant.params
    return AugmentedModel(
        plant.lengths,
        plant.masses,
        np.full(plant.n, p.segment_stiffness_Nm_per_rad),
        np.full(plant.n, p.segment_damping_Nms_per_rad),
        gravity=(0.0, -p.gravity_m_s2),
        base_angle=-np.pi / 2,
    )


def implied_tau_c(models) -> float:
    """Median over segments of ``tau / (K kP_thesis)``: the SIMC ``tau_c`` the thesis' gains
    (7.4) correspond to on first-order models ``models`` (SIMC ``kP = tau / (K tau_c)``)."""
    return float(
        np.median(
            [m.time_constant / (m.gain * kp) for m, kp in zip(models, THESIS_SIMC_KP, strict=True)]
        )
    )


def simc_benchmark(plant_factory, n: int, tau_c: float | None = None):
    """The benchmark PID (7.3) with SIMC gains from FOPDT models identified on the plant
    (torque steps from rest); returns ``(pid, models, tau_c)``."""
    from .model_control import SimcPid, identify_fopdt

    models = identify_fopdt(plant_factory, n)
    tau_c = implied_tau_c(models) if tau_c is None else float(tau_c)
    return SimcPid.from_models(models, tau_c), models, tau_c


# -- Fig. 7-6: sinusoidal curvature tracking ---------------------------------------------------

#: Thesis 7.2.1.4: 20 log-spaced frequencies from 0.1 to 10 rad/s, 120 s each.
FIG7_6_OMEGA_RAD_S = (0.1, 10.0)
FIG7_6_COUNT = 20
THESIS_FIG7_6 = {
    "figure": "7-6",
    "omega_rad_s": list(FIG7_6_OMEGA_RAD_S),
    "frequencies": FIG7_6_COUNT,
    "duration_s": 120.0,
    "claim": (
        "the proposed controller (6.29) outperforms the SIMC-PID (7.3)-(7.4) for almost all "
        "frequencies; comparable in quasi-static conditions; the PID's error grows "
        "monotonically with frequency (no numbers in the text; the figure is missing)"
    ),
    "curvature_beats_pid_from_rad_s": 1.0,
}


def _fig7_6_trial(omega: float, duration_s: float, dt: float, pid_gains) -> tuple[float, float]:
    """One frequency of Fig. 7-6: (6.29) and the PID from ``q_FEM = 0`` at rest; (7.7) each."""
    from .model_control import CurvatureController, SimcPid, run_tracking, sine_reference
    from .sim.mujoco_arm import MujocoArmPlant

    plant = MujocoArmPlant()
    ref = sine_reference(plant.n, omega)
    curvature = run_tracking(
        plant, CurvatureController(mujoco_control_model(plant)), ref, duration_s, dt
    )
    pid = run_tracking(MujocoArmPlant(), SimcPid(*pid_gains), ref, duration_s, dt)
    return curvature.l2, pid.l2


def fig7_6(
    frequencies=None,
    duration_s: float = 120.0,
    *,
    dt: float = CONTROL_PERIOD_S,
    tau_c: float | None = None,
    workers: int = 1,
) -> dict:
    """Fig. 7-6 (7.2.1.4): track (7.6) on the MuJoCo chain with the curvature controller (6.29)
    and the SIMC PID (7.3) at ``frequencies`` [rad/s] (default 20 log-spaced from 0.1 to 10),
    ``duration_s`` each; the L2 error (7.7) of each. ``workers > 1`` runs frequencies in
    parallel processes."""
    from fabkit.errors import ValidationError

    from .sim.mujoco_arm import MujocoArmPlant

    start = time.perf_counter()
    omegas = (
        np.geomspace(*FIG7_6_OMEGA_RAD_S, FIG7_6_COUNT)
        if frequencies is None
        else np.asarray(frequencies, dtype=float).ravel()
    )
    if omegas.size == 0 or not np.all(omegas > 0):
        raise ValidationError(
            f"frequencies = {omegas.tolist()}: need at least one, all > 0 rad/s",
            parameter="frequencies",
        )
    if not duration_s >= dt:
        raise ValidationError(f"duration_s = {duration_s}: below dt = {dt}", parameter="duration")
    if workers < 1:
        raise ValidationError(f"workers = {workers}: must be >= 1", parameter="workers")
    pid, models, tau_c = simc_benchmark(MujocoArmPlant, MujocoArmPlant().n, tau_c)
    gains = (pid.kp, pid.ki, pid.kd)
    args = [(float(w), float(duration_s), float(dt), gains) for w in omegas]
    if workers == 1:
        pairs = [_fig7_6_trial(*a) for a in args]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as pool:
            pairs = list(pool.map(_fig7_6_trial, *zip(*args, strict=True)))
    l2c, l2p = (np.array(v) for v in zip(*pairs, strict=True))
    fast = omegas >= THESIS_FIG7_6["curvature_beats_pid_from_rad_s"]
    return {
        "name": "fig7-6",
        "ours": {
            "omega_rad_s": omegas.tolist(),
            "l2_curvature_rad": l2c.tolist(),
            "l2_pid_rad": l2p.tolist(),
            "curvature_beats_pid_from_1_rad_s": bool(np.all(l2c[fast] < l2p[fast])),
        },
        "thesis": THESIS_FIG7_6,
        "setup": {
            "plant": "MuJoCo 60-link arm (7.2.1.1)",
            "duration_s": float(duration_s),
            "control_period_s": float(dt),
            "pid_kp": pid.kp.tolist(),
            "pid_ki": pid.ki.tolist(),
            "pid_kd": pid.kd.tolist(),
            "simc_tau_c_s": tau_c,
            "fopdt": [[m.gain, m.time_constant, m.delay] for m in models],
        },
        "elapsed_s": time.perf_counter() - start,
    }


def plot_fig7_6(result: dict) -> bytes:
    """PNG like Fig. 7-6: the L2 error (7.7) of both controllers against omega (log-log)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ours = result["ours"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.loglog(ours["omega_rad_s"], ours["l2_curvature_rad"], "o-", label="curvature (6.29)")
    ax.loglog(ours["omega_rad_s"], ours["l2_pid_rad"], "s--", label="SIMC PID (7.3)")
    ax.set_xlabel("omega [rad/s]")
    ax.set_ylabel("L2 error (7.7) [rad]")
    ax.set_title("Fig. 7-6 reproduced: sinusoidal curvature tracking")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


# -- Fig. 7-8 / 7-9: Cartesian impedance control and surface tracing ---------------------------

#: Thesis 7.2.1.5: the wall, the impedance, Algorithm 6.1's x0 and delta_ct, run length, targets.
SURFACE_WALL_X_M = 0.4
SURFACE_KC_N_PER_M = 3.0
SURFACE_DC_NS_PER_M = 3.0
SURFACE_X0_M = (1.0, -0.5)
SURFACE_DELTA_CT_M = 0.5
SURFACE_TARGETS_M = ((0.4, -0.8), (0.4, -0.2))
THESIS_SURFACE = {
    "figure": "7-8, 7-9",
    "targets": 30,
    "duration_s": 30.0,
    "impedance_final_error_m": {"mean": 2e-3, "min": 2.0e-5, "max": 9.5e-3},
    "benchmark": "PID (7.3)-(7.5) always moves away from the target and gets stuck",
}
#: I_ct of 6.6 [N/(m s)]; the thesis gives no value. K_C / I_ct = 1 s of integral time.
SURFACE_INTEGRAL_GAIN = 3.0
#: Algorithm 6.1's epsilon [m] (not given for 7.2.1.5; the loop runs the full 30 s anyway).
SURFACE_EPSILON_M = 1e-3
#: ISINCONTACT: the field (7.8) exceeds 1 % of f_mag (0.46 mm from the surface).
CONTACT_FORCE_N = 0.1
#: Start curvature [rad] per segment: at q = 0 the tip Jacobian is singular (straight arm);
#: the thesis does not give the start of these runs.
SURFACE_START_RAD = 0.05
#: Controller period [s] of the 7.2.1.5 runs: the thesis states none for the simulation; this is
#: its loop period for (6.35) on the real arm (7.2.2.1, 0.0169 +- 0.0023 s). The choice matters
#: (docs/reproductions.md): with the damping compensation of (6.35) a 10 ms loop leaves the tip
#: bouncing off the stiff field (7.8) at ~8 Hz for mid-span targets, while a loop much faster
#: than that is unstable on the 60-link chain even in free space, because Table 6.1's point
#: masses put B's smallest eigenvalue ~100x below the chain's (measured: 1.6e-7 against
#: 2.7e-5 kg m^2 at 0.05 rad per segment), so J^T J_B^+T D dq injects net negative damping.
SURFACE_CONTROL_PERIOD_S = PHYSICAL_CONTROL_PERIOD_S
#: MuJoCo step near the surface [s]. The chain's implicit joint damping (~6e4 N s/m at a link
#: end) keeps the explicit field (2.5e4 N/m) from diverging at any of these steps; at 2e-4 s the
#: tip after 8 s differed from 5e-5 s by about 1 mm and ran 3x faster (measured while choosing).
#: Coarser is not equivalent: at 1e-3 s the mid-span target (y = -0.5 m) bounced off the wall
#: (touching 12 % of the samples after contact, against 96 % at 2e-4 s).
SURFACE_CONTACT_STEP_S = 2e-4


def _surface_trial(
    target, controller: str, duration_s: float, dt: float, pid_gains, contact_step_s: float
) -> dict:
    """One target of 7.2.1.5 on the MuJoCo chain with the wall field; returns the final tip,
    its error, when the wall was first touched, how steadily it was touched after that, and
    the tip path."""
    from .model_control import (
        CartesianImpedanceController,
        ContactInfo,
        ContactPlanner,
        KinematicInversion,
        SimcPid,
    )
    from .sim.mujoco_arm import FemArmParams, MujocoArmPlant, RepellingSurface

    plant = MujocoArmPlant(
        FemArmParams(contact_timestep_s=contact_step_s),
        surface=RepellingSurface.wall(SURFACE_WALL_X_M),
    )
    q0 = np.full(plant.n, SURFACE_START_RAD)
    plant.reset_curvature(q0)
    model = mujoco_control_model(plant)
    target = np.asarray(target, dtype=float)
    planner = ContactPlanner(
        target, x0=SURFACE_X0_M, delta_ct=SURFACE_DELTA_CT_M, epsilon=SURFACE_EPSILON_M
    )
    if controller == "impedance":
        ctrl = CartesianImpedanceController(
            model, SURFACE_KC_N_PER_M, SURFACE_DC_NS_PER_M, SURFACE_INTEGRAL_GAIN
        )
    else:
        pid, inversion = SimcPid(*pid_gains), KinematicInversion(model, q0)
    path, contact_at, touching = [plant.tip()], None, 0
    steps = round(duration_s / dt)
    for k in range(steps):
        q, dq, x = plant.q(), plant.dq(), plant.tip()  # x measured (motion capture in 7.2.2)
        force = plant.contact_force().sum(axis=0)
        contact = (
            ContactInfo.from_normal(force) if np.linalg.norm(force) > CONTACT_FORCE_N else None
        )
        if contact is not None and contact_at is None:
            contact_at = k * dt
        touching += contact is not None
        x_d = planner(x, contact).x_d
        if controller == "impedance":
            # (6.35) with the measured tip: shift x_d by the model's kinematic error so that
            # x_d' - fk(q) = x_d - x in the stiffness and integral terms. The integral of 6.6
            # acts through the exploration (along the last surface frame) and integrates only
            # while touching
            frame = planner.last_contact if planner.phase == "explore" else None
            tau = ctrl(q, dq, x_d + ctrl.tip(q) - x, dt, frame, touching=contact is not None)
        else:
            inversion.update(q, x, x_d, dt)
            tau = pid(k * dt, q, dq, inversion, dt)
        plant.step(tau, dt)
        path.append(plant.tip())
    tip = plant.tip()
    return {
        "target_m": target.tolist(),
        "final_tip_m": tip.tolist(),
        "final_error_m": float(np.linalg.norm(tip - target)),
        "contact_at_s": contact_at,
        # share of the samples after the first contact that touch the wall (a bouncing
        # contact shows as a low share)
        "touching_fraction": (
            None if contact_at is None else touching / (steps - round(contact_at / dt))
        ),
        "path_m": np.array(path),
    }


def surface_tracing(
    targets: int = 30,
    duration_s: float = 30.0,
    *,
    controllers=("impedance", "pid"),
    dt: float = SURFACE_CONTROL_PERIOD_S,
    contact_step_s: float = SURFACE_CONTACT_STEP_S,
    workers: int = 1,
    keep_paths: bool = False,
) -> dict:
    """Fig. 7-8/7-9 (7.2.1.5): reach ``targets`` points spread along the wall at x = 0.4 m
    with Algorithm 6.1 and the Cartesian impedance controller (6.35) (``"impedance"``) or the
    benchmark PID with kinematic inversion (7.3)-(7.5) (``"pid"``), on the MuJoCo chain with
    the field (7.8); mean, min and max final tip error per controller."""
    from fabkit.errors import ValidationError

    from .model_control import wall_targets
    from .sim.mujoco_arm import MujocoArmPlant

    start = time.perf_counter()
    bad = [c for c in controllers if c not in ("impedance", "pid")]
    if bad or not controllers:
        raise ValidationError(
            f"controllers = {list(controllers)}: each 'impedance' or 'pid'", parameter="controller"
        )
    if workers < 1:
        raise ValidationError(f"workers = {workers}: must be >= 1", parameter="workers")
    points = wall_targets(*SURFACE_TARGETS_M, targets)
    setup = {
        "plant": "MuJoCo 60-link arm (7.2.1.1) with the field (7.8) at the tip",
        "wall_x_m": SURFACE_WALL_X_M,
        "K_C_N_per_m": SURFACE_KC_N_PER_M,
        "D_C_Ns_per_m": SURFACE_DC_NS_PER_M,
        "x0_m": list(SURFACE_X0_M),
        "delta_ct_m": SURFACE_DELTA_CT_M,
        "integral_gain_N_per_ms": SURFACE_INTEGRAL_GAIN,
        "integral": "accumulates while touching, applied through the exploration (6.6)",
        "start_curvature_rad": SURFACE_START_RAD,
        "duration_s": float(duration_s),
        "control_period_s": float(dt),
        "contact_step_s": float(contact_step_s),
    }
    gains = None
    if "pid" in controllers:
        pid, _, tau_c = simc_benchmark(MujocoArmPlant, MujocoArmPlant().n)
        gains = (pid.kp, pid.ki, pid.kd)
        setup.update(pid_kp=pid.kp.tolist(), pid_ki=pid.ki.tolist(), simc_tau_c_s=tau_c)
    args = [
        (p, c, float(duration_s), float(dt), gains, float(contact_step_s))
        for c in controllers
        for p in points
    ]
    if workers == 1:
        runs = [_surface_trial(*a) for a in args]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as pool:
            runs = list(pool.map(_surface_trial, *zip(*args, strict=True)))
    ours = {}
    for c in controllers:
        mine = [r for r, a in zip(runs, args, strict=True) if a[1] == c]
        err = np.array([r["final_error_m"] for r in mine])
        if not keep_paths:
            for r in mine:
                r.pop("path_m")
        ours[c] = {
            "final_error_m": {
                "mean": float(err.mean()),
                "min": float(err.min()),
                "max": float(err.max()),
            },
            "runs": mine,
        }
    return {
        "name": "surface-tracing",
        "ours": ours,
        "thesis": THESIS_SURFACE,
        "setup": setup,
        "elapsed_s": time.perf_counter() - start,
    }


def plot_surface_tracing(result: dict) -> bytes:
    """PNG like Fig. 7-8/7-9: tip paths of each controller, the wall and the targets (needs
    ``keep_paths=True``)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ours = result["ours"]
    fig, axes = plt.subplots(1, len(ours), figsize=(5 * len(ours), 5), squeeze=False)
    for ax, (name, data) in zip(axes[0], ours.items(), strict=True):
        ax.axvspan(SURFACE_WALL_X_M, SURFACE_WALL_X_M + 0.3, color="0.8", label="wall")
        for r in data["runs"]:
            path = np.asarray(r["path_m"])
            ax.plot(path[:, 0], path[:, 1], "k-", lw=0.7)
            ax.plot(*r["target_m"], "rx")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        e = data["final_error_m"]
        ax.set_title(f"{name}: final error mean {e['mean']:.2g} m")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


REPRODUCTIONS = {
    "identification": identification,
    "fig7-6": fig7_6,
    "surface-tracing": surface_tracing,
    "physical": physical,
}
PLOTS = {"fig7-6": plot_fig7_6, "surface-tracing": plot_surface_tracing, "physical": plot_physical}
