"""The physical experiments of thesis 7.2.2.3 (Fig. 7-13, 7-14, 7-16, 7-17) in simulation.

The planar arm on its horizontal plate (so G = 0) with the parameters the thesis identified on it
(7.11): ``L = 0.06`` m and ``mu = 0.334`` kg per segment, ``k``, a shared ``d`` and the static
gains ``zeta`` of the actuation (7.9). The plant is the PCC model (6.18) (semi-implicit Euler,
:class:`fabkit.control.sim.pcc_plant.PccPlant`) driven through the pistons: the controller's
torque is divided by the identified ``zeta`` into ticks (7.9), both pistons are pre-loaded and
saturate at 0-1000 ticks (7.2.2.1), and the plant receives the torque its own ``zeta`` makes of
the saturated placements. With ``seed`` given, the plant's ``k``, ``d`` and ``zeta`` are one draw
from the spread the thesis reports over 10 identification runs (the "+-" of 7.11, read as one
standard deviation); the controllers use the means, so they see a model error of that size.

Not modelled: the static friction between the arm and the plate, which the thesis names as the
cause of the poorer tracking at low frequencies, and the jitter of the loop period
(0.0169 +- 0.0023 s; we use its mean).

Trajectories: (7.12) ``q_i = alpha (1 + cos(omega t))`` for the twelve pairs
``alpha in {7, 10, 13} deg``, ``omega in 2 pi / 20 {7, 8, 9, 10} rad/s``; (7.13) segments 1-3 at
``+13 deg (1 + cos(8 2pi/20 t))`` and 4-6 at minus that; (7.14) segments 1-2 held at 0 and 3-6 at
``13 deg (1 + cos(10 2pi/20 t))``; 20 s each from rest at ``q = 0``; the L2 error (7.7) of the
curvature controller (6.29) and of the SIMC PID (7.3) benchmark (the thesis ran only (6.29) on
the hardware).
"""

from __future__ import annotations

import math
import time

import numpy as np

#: Thesis 7.11 and the line after it: the identified parameters of the physical arm (mean and
#: the spread over 10 runs), and the measured lengths and masses.
PHYSICAL_LENGTH_M = 0.06
PHYSICAL_MASS_KG = 0.334
PHYSICAL_K_NM_PER_RAD = (6.0e-2, 6.5e-2, 6.5e-2, 6.6e-2, 5.7e-2, 3.7e-2)
PHYSICAL_K_SPREAD = (0.24e-2, 0.32e-2, 0.43e-2, 0.55e-2, 0.84e-2, 0.52e-2)
PHYSICAL_D_NMS_PER_RAD = 0.0119
PHYSICAL_D_SPREAD = 0.0025
PHYSICAL_ZETA_NM_PER_TICK = (2.4e-5, 3.4e-5, 2.7e-5, 2.8e-5, 3.4e-5, 2.3e-5)
PHYSICAL_ZETA_SPREAD = (5.0e-7, 7.2e-7, 6.0e-7, 9.0e-7, 7.6e-7, 6.4e-7)
#: 7.2.2.1: the curvature controller's loop period, 0.0169 +- 0.0023 s (the mean).
PHYSICAL_CONTROL_PERIOD_S = 0.0169
#: 7.12: amplitudes [deg], frequency multiples of 2 pi / 20 rad/s, and t in [0, 20) s.
PHYSICAL_AMPLITUDES_DEG = (7.0, 10.0, 13.0)
PHYSICAL_OMEGA_MULTIPLES = (7, 8, 9, 10)
PHYSICAL_DURATION_S = 20.0
#: The PID's FOPDT identification: a torque step of this fraction of the smallest segment's
#: linear actuation range (so no piston saturates), held for PID_STEP_S.
PID_STEP_FRACTION = 0.5
PID_STEP_S = 15.0

THESIS_PHYSICAL = {
    "figure": "7-13 (and 7-14, 7-16, 7-17)",
    "parameters": {
        "length_m": PHYSICAL_LENGTH_M,
        "mass_kg": PHYSICAL_MASS_KG,
        "k_Nm_per_rad": list(PHYSICAL_K_NM_PER_RAD),
        "d_Nms_per_rad": PHYSICAL_D_NMS_PER_RAD,
        "zeta_Nm_per_tick": list(PHYSICAL_ZETA_NM_PER_TICK),
        "control_period_s": [PHYSICAL_CONTROL_PERIOD_S, 0.0023],
    },
    "claim": (
        "(6.29) produces a stable oscillation close to the commanded one for all twelve "
        "(alpha, omega) pairs of (7.12); the best L2 errors at intermediate omega, worse at low "
        "omega (static friction) and high omega (torque above the saturation); in (7.14) "
        "tau_1, tau_2 have a larger amplitude and a phase shift of about half a period to "
        "tau_3..tau_6 (the figure's L2 values are not in the text)"
    ),
    "tau12_phase_shift_periods": 0.5,
}


def physical_model(k=PHYSICAL_K_NM_PER_RAD, d=PHYSICAL_D_NMS_PER_RAD):
    """The augmented model (6.18) of the physical arm: 7.11, planar G = 0, base along +x."""
    from .dynamics import AugmentedModel

    n = len(PHYSICAL_K_NM_PER_RAD)
    return AugmentedModel(
        np.full(n, PHYSICAL_LENGTH_M), np.full(n, PHYSICAL_MASS_KG), k, d, gravity=(0.0, 0.0)
    )


def plant_parameters(seed: int | None) -> dict:
    """The plant's ``k``, ``d``, ``zeta``: the 7.11 means (``seed=None``) or one draw from
    their reported spread (normal, clipped to stay positive)."""
    k, z = np.array(PHYSICAL_K_NM_PER_RAD), np.array(PHYSICAL_ZETA_NM_PER_TICK)
    d = PHYSICAL_D_NMS_PER_RAD
    if seed is not None:
        rng = np.random.default_rng(seed)
        k = np.maximum(k + rng.normal(size=k.size) * PHYSICAL_K_SPREAD, 0.1 * k)
        d = max(d + float(rng.normal()) * PHYSICAL_D_SPREAD, 0.1 * d)
        z = np.maximum(z + rng.normal(size=z.size) * PHYSICAL_ZETA_SPREAD, 0.1 * z)
    return {"k": k, "d": float(d), "zeta": z}


class PistonPlant:
    """The PCC plant behind the pistons: ``step(tau, dt)`` converts ``tau`` to saturated
    placements with the controller's ``command`` map (7.9) and applies the torque the plant's
    own gains ``zeta`` produce from them; counts the periods with a saturated piston."""

    def __init__(self, plant, command, zeta, *, saturate: bool = True) -> None:
        self.plant, self.command, self.saturate = plant, command, saturate
        self.zeta = np.asarray(zeta, dtype=float)
        self.steps = self.saturated_steps = 0

    def q(self) -> np.ndarray:
        return self.plant.q()

    def dq(self) -> np.ndarray:
        return self.plant.dq()

    def step(self, tau, dt: float) -> np.ndarray:
        self.steps += 1
        if not self.saturate:  # ideal pistons: unlimited stroke, only the gain error remains
            tau = np.asarray(tau, dtype=float)
            return self.plant.step(self.zeta * tau / self.command.gains_Nm_per_tick, dt)
        p = self.command.pistons(tau)
        full = self.command.full_scale_ticks
        self.saturated_steps += bool(np.any((p <= 0.0) | (p >= full)))
        return self.plant.step(self.zeta * (p[:, 0] - p[:, 1]) / 2.0, dt)


def raised_cosine_reference(alpha, omega: float):
    """(7.12)-(7.14): ``q_r = alpha (1 + cos(omega t))`` per segment (``alpha`` ``(n,)``
    [rad], signs and zeros allowed), with its derivatives."""
    alpha = np.asarray(alpha, dtype=float)

    def ref(t: float):
        s, c = math.sin(omega * t), math.cos(omega * t)
        return alpha * (1.0 + c), -alpha * omega * s, -alpha * omega**2 * c

    return ref


def physical_cases(amplitudes_deg=PHYSICAL_AMPLITUDES_DEG, multiples=PHYSICAL_OMEGA_MULTIPLES):
    """``(name, alpha (6,) [rad], omega [rad/s])`` for the pairs of (7.12), then (7.13), (7.14)."""
    n, base = len(PHYSICAL_K_NM_PER_RAD), 2 * math.pi / 20
    cases = [
        (f"7.12 alpha={a:g}deg omega={m}*2pi/20", np.full(n, math.radians(a)), m * base)
        for a in amplitudes_deg
        for m in multiples
    ]
    a13 = math.radians(13.0)
    cases.append(("7.13", np.array([a13] * 3 + [-a13] * 3), 8 * base))
    cases.append(("7.14", np.array([0.0, 0.0] + [a13] * 4), 10 * base))
    return cases


def _make_plant(params: dict, max_step: float, saturate: bool = True):
    from .model_control import ActuationMap
    from .sim.pcc_plant import PccPlant

    command = ActuationMap(np.array(PHYSICAL_ZETA_NM_PER_TICK))
    true_model = physical_model(params["k"], params["d"])
    return PistonPlant(
        PccPlant(true_model, max_step=max_step), command, params["zeta"], saturate=saturate
    )


def _phase_shift_periods(t, tau, omega: float) -> tuple[float, float]:
    """Amplitude ratio and phase lag [periods] of mean(tau_1, tau_2) to mean(tau_3..tau_6) at
    ``omega``, from their Fourier coefficients over the second half of the run."""
    half = t >= t[-1] / 2
    phasor = np.exp(-1j * omega * t[half])
    c12 = phasor @ tau[half, :2].mean(axis=1)
    c36 = phasor @ tau[half, 2:].mean(axis=1)
    shift = (np.angle(c12 / c36) / (2 * np.pi)) % 1.0
    return float(abs(c12) / abs(c36)), float(min(shift, 1.0 - shift))


def _physical_trial(name, alpha, omega, duration_s, dt, params, pid_gains, max_step, saturate):
    from .model_control import CurvatureController, SimcPid, run_tracking

    ref = raised_cosine_reference(alpha, omega)
    out = {"case": name, "alpha_rad": np.asarray(alpha).tolist(), "omega_rad_s": float(omega)}
    runs = {"curvature": CurvatureController(physical_model())}
    if pid_gains is not None:
        runs["pid"] = SimcPid(*pid_gains)
    for label, ctrl in runs.items():
        plant = _make_plant(params, max_step, saturate)
        res = run_tracking(plant, ctrl, ref, duration_s, dt)
        out[f"l2_{label}_rad"] = res.l2
        out[f"saturated_fraction_{label}"] = plant.saturated_steps / plant.steps
        if name == "7.14" and label == "curvature":
            ratio, shift = _phase_shift_periods(res.t, res.tau, omega)
            out["tau12_to_tau36_amplitude"] = ratio
            out["tau12_phase_shift_periods"] = shift
            out["q12_rms_rad"] = float(np.sqrt(np.mean(res.q[:, :2] ** 2)))
    return out


def physical(
    amplitudes_deg=PHYSICAL_AMPLITUDES_DEG,
    omega_multiples=PHYSICAL_OMEGA_MULTIPLES,
    duration_s: float = PHYSICAL_DURATION_S,
    *,
    dt: float = PHYSICAL_CONTROL_PERIOD_S,
    seed: int | None = 0,
    controllers=("curvature", "pid"),
    max_step: float = 1e-3,
    saturate: bool = True,
    workers: int = 1,
) -> dict:
    """7.2.2.3 in simulation: the (7.12) pairs and (7.13), (7.14) on the physical arm's model
    behind saturating pistons; L2 error (7.7) per case for the curvature controller (6.29) and,
    if ``"pid"`` is in ``controllers``, the SIMC PID (7.3) identified on the same plant."""
    from fabkit.errors import ValidationError

    from .model_control import Fopdt, SimcPid, identify_fopdt

    start = time.perf_counter()
    bad = [c for c in controllers if c not in ("curvature", "pid")]
    if bad or "curvature" not in controllers:
        raise ValidationError(
            f"controllers = {list(controllers)}: 'curvature' and optionally 'pid'",
            parameter="controller",
        )
    if workers < 1:
        raise ValidationError(f"workers = {workers}: must be >= 1", parameter="workers")
    if not duration_s >= dt > 0:
        raise ValidationError(
            f"duration_s = {duration_s}, dt = {dt}: need duration_s >= dt > 0", parameter="dt"
        )
    params = plant_parameters(seed)
    cases = physical_cases(amplitudes_deg, omega_multiples)
    setup = {
        "plant": "PCC model (6.18) of the physical arm (7.11), G = 0, behind saturating pistons",
        "plant_k_Nm_per_rad": params["k"].tolist(),
        "plant_d_Nms_per_rad": params["d"],
        "plant_zeta_Nm_per_tick": params["zeta"].tolist(),
        "seed": seed,
        "control_period_s": float(dt),
        "duration_s": float(duration_s),
        "plant_step_s": float(max_step),
        "preload_ticks": 500.0,
        "saturation": bool(saturate),
        "not_modelled": "static friction on the plate; loop-period jitter",
    }
    gains = None
    if "pid" in controllers:
        from .model_control import ActuationMap

        u_step = PID_STEP_FRACTION * float(
            ActuationMap(np.array(PHYSICAL_ZETA_NM_PER_TICK)).linear_limit_Nm.min()
        )
        fopdt = identify_fopdt(
            lambda: _make_plant(params, max_step, saturate),
            len(PHYSICAL_K_NM_PER_RAD),
            u_step=u_step,
            duration_s=PID_STEP_S,
            dt=dt,
        )
        # SIMC's tight-control choice tau_c = theta with theta the loop's effective delay: the
        # identified delay plus one control period (measure, compute and send once per period)
        effective = [Fopdt(m.gain, m.time_constant, m.delay + dt) for m in fopdt]
        tau_c = float(np.median([m.delay for m in effective]))
        pid = SimcPid.from_models(effective, tau_c)
        gains = (pid.kp, pid.ki, pid.kd)
        setup.update(
            pid_kp=pid.kp.tolist(),
            pid_ki=pid.ki.tolist(),
            simc_tau_c_s=tau_c,
            fopdt=[[m.gain, m.time_constant, m.delay] for m in fopdt],
        )
    args = [
        (nm, a, w, float(duration_s), float(dt), params, gains, max_step, saturate)
        for nm, a, w in cases
    ]
    if workers == 1:
        rows = [_physical_trial(*a) for a in args]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as pool:
            rows = list(pool.map(_physical_trial, *zip(*args, strict=True)))
    sine = [r for r in rows if r["case"].startswith("7.12")]
    ours = {"cases": rows}
    for label in ("curvature", "pid"):
        if sine and f"l2_{label}_rad" in sine[0]:
            best = min(sine, key=lambda r, lb=label: r[f"l2_{lb}_rad"])
            ours[f"best_{label}"] = {"case": best["case"], "l2_rad": best[f"l2_{label}_rad"]}
    if gains is not None:
        ours["curvature_beats_pid_cases"] = sum(
            r["l2_curvature_rad"] < r["l2_pid_rad"] for r in rows
        )
    return {
        "name": "physical",
        "ours": ours,
        "thesis": THESIS_PHYSICAL,
        "setup": setup,
        "elapsed_s": time.perf_counter() - start,
    }


def plot_physical(result: dict) -> bytes:
    """PNG like Fig. 7-13: the L2 error (7.7) of each (7.12) pair, per amplitude against omega,
    for (6.29) (solid) and the PID (dashed), with (7.13), (7.14) listed in the title."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["ours"]["cases"]
    fig, ax = plt.subplots(figsize=(6, 4))
    sine = [r for r in rows if r["case"].startswith("7.12")]
    for alpha in sorted({round(math.degrees(r["alpha_rad"][0]), 6) for r in sine}):
        mine = [r for r in sine if abs(math.degrees(r["alpha_rad"][0]) - alpha) < 1e-6]
        w = [r["omega_rad_s"] for r in mine]
        (line,) = ax.plot(
            w, [r["l2_curvature_rad"] for r in mine], "o-", label=f"(6.29) {alpha:g} deg"
        )
        if "l2_pid_rad" in mine[0]:
            ax.plot(
                w,
                [r["l2_pid_rad"] for r in mine],
                "s--",
                color=line.get_color(),
                label=f"PID {alpha:g} deg",
            )
    extra = [r for r in rows if not r["case"].startswith("7.12")]
    title = "; ".join(f"{r['case']}: {r['l2_curvature_rad']:.3f} rad" for r in extra)
    ax.set_title(f"Fig. 7-13 reproduced (7.12)\n(6.29) on {title}", fontsize=9)
    ax.set_xlabel("omega [rad/s]")
    ax.set_ylabel("L2 error (7.7) [rad]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()
