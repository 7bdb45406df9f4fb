"""The cascaded configuration controller of thesis 5.3.2 (Fig. 5-3), vectorised over segments.

Per segment (one instance of the thesis' controller per segment; here one row of every array):

- **outer loop** (``outer_rate_hz``, 20 Hz: the localization rate of 5.3.1): PI on the
  degree-of-curvature error ``e = q_ref - q_meas`` giving the differential piston displacement
  ``u = kp e + ki integral(e)`` [m];
- **opposition** (3.5): the agonist piston is set to ``x0 + u`` and the antagonist to ``x0 - u``
  about the pre-load ``x0 = preload_fraction * stroke`` (mid-stroke by default);
- **saturation and anti-windup**: ``|u| <= displacement_limit`` (the safety limit on inflation
  that also bounds the thesis' integrator, 7.1.3). Anti-windup by *back-calculation* (default):
  ``dI/dt = e + (u - u_raw) / (ki T_t)`` with the tracking time ``T_t = kp / ki`` (the integral
  time, Astrom and Hagglund's choice for PI), which parks the integral term at the limit while
  saturated. ``anti_windup = "conditional"`` freezes the integrator instead while the output is
  saturated and the error drives it further in (it empties the integrator when the
  proportional term alone saturates, so the return undershoots); ``"none"`` is the plain
  integrator, for comparison;
- **inner loop** (``inner_rate_hz``, 1 kHz: the motor controller's local loop of 3.6.9): a P
  position loop on each linear actuator, commanded speed ``inner_kp (x_ref - x)`` clipped to the
  maximum piston speed, the motor reaching it with a first-order lag ``motor_time_constant_s``;
  positions stay within the stroke.

Piston positions are metres from the fully retracted end; :func:`to_ticks` / :func:`from_ticks`
map them linearly to the 0-1000 encoder ticks of the thesis' motor controllers (3.6.9).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from fabkit.analysis.characterize import ACTUATOR_STROKE_M

# the model-based controllers of chapter 6 and the benchmark of 7.2.1.3 live in model_control;
# re-exported so that every controller can be imported from here (model_control imports nothing
# from this module, so there is no cycle)
from fabkit.control.model_control import (
    ActuationMap,
    CartesianImpedanceController,
    CurvatureController,
    Fopdt,
    KinematicInversion,
    SimcPid,
    cartesian_coriolis,
    cartesian_inertia,
    dynamically_consistent_pinv,
    fit_fopdt,
    identify_fopdt,
    simc_gains,
)
from fabkit.errors import ValidationError
from fabkit.params import Params, param

__all__ = [
    "TICKS_FULL_SCALE",
    "ActuationMap",
    "CartesianImpedanceController",
    "ClosedLoopResult",
    "ConfigurationController",
    "ConfigurationControllerParams",
    "CurvatureController",
    "Fopdt",
    "KinematicInversion",
    "SimcPid",
    "cartesian_coriolis",
    "cartesian_inertia",
    "dynamically_consistent_pinv",
    "fit_fopdt",
    "from_ticks",
    "identify_fopdt",
    "lambda_tuning",
    "run_closed_loop",
    "simc_gains",
    "to_ticks",
]

#: Encoder ticks over the full stroke (thesis 3.6.9: "ranging from 0 to 1000 tics").
TICKS_FULL_SCALE = 1000
#: Maximum piston speed: an assumption of ~1.6 in/s for a 12 V Concentric LACT linear actuator
#: (thesis 3.6.9, fn. 31, gives the model, not its speed).
MAX_PISTON_SPEED_M_S = 0.04
#: Motor velocity lag: an assumption (a small DC gear motor reaches speed in ~10 ms).
MOTOR_TIME_CONSTANT_S = 0.01


def to_ticks(x_m, stroke_m: float = ACTUATOR_STROKE_M) -> np.ndarray:
    """Piston position [m] -> encoder ticks (linear, 0 at retraction, 1000 at full stroke)."""
    return np.asarray(x_m, dtype=float) * TICKS_FULL_SCALE / stroke_m


def from_ticks(ticks, stroke_m: float = ACTUATOR_STROKE_M) -> np.ndarray:
    """Encoder ticks -> piston position [m] (inverse of :func:`to_ticks`)."""
    return np.asarray(ticks, dtype=float) * stroke_m / TICKS_FULL_SCALE


@dataclass(frozen=True)
class ConfigurationControllerParams(Params):
    """Gains, rates, actuator model and limits of :class:`ConfigurationController`."""

    prefix = "controller"

    kp: float = param(0.01, "m/rad", lo=0.0, hi=1.0, doc="outer proportional gain")
    ki: float = param(0.05, "m/(rad s)", lo=0.0, hi=100.0, doc="outer integral gain")
    outer_rate_hz: float = param(20.0, "Hz", lo=0.1, hi=1000.0, doc="curvature loop (5.3.2)")
    inner_rate_hz: float = param(1000.0, "Hz", lo=1.0, hi=1e5, doc="piston loop (5.3.2)")
    inner_kp: float = param(60.0, "1/s", lo=0.0, hi=1e4, doc="piston position P gain")
    max_piston_speed_m_s: float = param(
        MAX_PISTON_SPEED_M_S, "m/s", lo=1e-4, hi=10.0, doc="linear actuator speed limit"
    )
    motor_time_constant_s: float = param(
        MOTOR_TIME_CONSTANT_S, "s", lo=1e-5, hi=1.0, doc="first-order lag of the piston speed"
    )
    stroke_m: float = param(ACTUATOR_STROKE_M, "m", lo=1e-3, hi=1.0, doc="piston stroke")
    preload_fraction: float = param(
        0.5, "", lo=0.0, hi=1.0, doc="pre-load position of both pistons, fraction of stroke"
    )
    displacement_limit_m: float = param(
        ACTUATOR_STROKE_M / 2.0, "m", lo=0.0, hi=1.0, doc="|u| limit: stroke / safe inflation"
    )
    anti_windup: str = param(
        "back-calculation",
        kind=str,
        choices=("back-calculation", "conditional", "none"),
        doc="integrator protection under saturation",
    )

    def rules(self):
        ratio = self.inner_rate_hz / self.outer_rate_hz
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
            yield self.fail(
                "inner_rate_hz",
                f"must be a whole multiple of outer_rate_hz = {self.outer_rate_hz:g} Hz",
            )
        room = min(self.preload_fraction, 1.0 - self.preload_fraction) * self.stroke_m
        if self.displacement_limit_m > room + 1e-12:
            yield self.fail(
                "displacement_limit_m",
                f"must fit between the pre-load and the stroke ends (at most {room:.6g} m)",
            )

    @property
    def preload_m(self) -> float:
        return self.preload_fraction * self.stroke_m

    @property
    def inner_per_outer(self) -> int:
        return round(self.inner_rate_hz / self.outer_rate_hz)


def lambda_tuning(static_gain: float, time_constant_s: float, closed_loop_s: float):
    """IMC (lambda) PI tuning for a first-order plant ``K / (tau s + 1)``: ``kp = tau / (K
    lambda)``, ``ki = kp / tau`` (the integral zero cancels the plant pole; the closed loop is
    first order with time constant ``lambda``). Returns ``(kp, ki)``."""
    if not (static_gain > 0 and time_constant_s > 0 and closed_loop_s > 0):
        raise ValidationError(
            "static_gain, time_constant_s and closed_loop_s must be > 0",
            parameter="static_gain",
            value=static_gain,
        )
    kp = time_constant_s / (static_gain * closed_loop_s)
    return kp, kp / time_constant_s


class ConfigurationController:
    """CONFIGURATIONCONTROLLER() for ``n`` segments (module docstring). State: the integrator
    ``integral`` (n,) [rad s], output ``u`` (n,) [m], set-points ``setpoints`` (n, 2) [m],
    piston positions ``pistons`` (n, 2) [m] and speeds ``velocity`` (n, 2) [m/s].

    The outer gains are ``params.kp`` and ``params.ki`` for every segment unless ``kp`` /
    ``ki`` give one value per segment (``(n,)``, e.g. each segment's own calibrated gain,
    within the bounds of the params' fields); ``self.kp`` and ``self.ki`` are the ``(n,)``
    gains in use."""

    def __init__(
        self,
        n: int,
        params: ConfigurationControllerParams | None = None,
        *,
        kp=None,
        ki=None,
    ) -> None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValidationError(f"n = {n!r}: need at least one segment", parameter="n", value=n)
        self.n = n
        self.params = params if params is not None else ConfigurationControllerParams()
        self.kp = self._gains("kp", kp)
        self.ki = self._gains("ki", ki)
        self.reset()

    def _gains(self, name: str, values) -> np.ndarray:
        """``(n,)`` gains: the params' scalar, or ``values`` checked against its bounds."""
        spec = ConfigurationControllerParams.specs()[name]
        if values is None:
            return np.full(self.n, float(getattr(self.params, name)))
        v = np.asarray(values, dtype=float)
        if v.ndim == 0:
            v = np.full(self.n, float(v))
        if v.shape != (self.n,) or not np.all(np.isfinite(v)):
            raise ValidationError(
                f"controller.{name}: expected one finite gain per segment ({self.n}), got "
                f"{np.asarray(values).tolist()}",
                parameter=f"controller.{name}",
            )
        bad = (v < spec.lo) | (v > spec.hi)
        if np.any(bad):
            raise ValidationError(
                f"controller.{name}[{int(np.argmax(bad))}] = {v[bad][0]:g} {spec.unit}: must lie "
                f"in {spec.lo:g}..{spec.hi:g} {spec.unit}",
                parameter=f"controller.{name}",
                value=float(v[bad][0]),
            )
        return v

    def reset(self) -> None:
        """Integrator empty, pistons at rest at the pre-load."""
        p = self.params
        self.integral = np.zeros(self.n)
        self.u = np.zeros(self.n)
        self.saturated = np.zeros(self.n, dtype=bool)
        self.setpoints = np.full((self.n, 2), p.preload_m)
        self.pistons = self.setpoints.copy()
        self.velocity = np.zeros((self.n, 2))

    def outer_step(self, q_ref, q_meas) -> np.ndarray:
        """One 20 Hz PI update on ``e = q_ref - q_meas``; returns the set-points ``(n, 2)``."""
        p = self.params
        kp, ki = self.kp, self.ki
        e = np.broadcast_to(np.asarray(q_ref, float), (self.n,)) - np.asarray(q_meas, float)
        dt = 1.0 / p.outer_rate_hz
        lim = p.displacement_limit_m
        candidate = self.integral + e * dt
        if p.anti_windup == "conditional":
            # integrate unless the output is saturated and e pushes further into saturation
            trial = kp * e + ki * candidate
            winding = (np.abs(trial) > lim) & (np.sign(e) == np.sign(trial))
            self.integral = np.where(winding, self.integral, candidate)
        elif p.anti_windup == "back-calculation" and np.any(ki > 0):
            # the previous step's saturation excess feeds back with tracking time T_t = kp / ki
            # (a pure I controller has no integral time; then T_t is one outer period);
            # segments without integral action (ki = 0) integrate plainly
            active = ki > 0
            tracking = np.divide(kp, ki, out=np.full(self.n, dt), where=active & (kp > 0))
            raw_prev = kp * e + ki * self.integral
            excess = np.clip(raw_prev, -lim, lim) - raw_prev
            back = np.divide(excess, ki * tracking, out=np.zeros(self.n), where=active)
            self.integral = candidate + back * dt
        else:
            self.integral = candidate
        raw = kp * e + ki * self.integral
        self.u = np.clip(raw, -lim, lim)
        self.saturated = np.abs(raw) > lim
        self.setpoints = p.preload_m + np.stack([self.u, -self.u], axis=1)
        return self.setpoints.copy()

    def inner_step(self) -> np.ndarray:
        """One 1 kHz step of the piston P loop and actuator model; returns ``pistons`` (n, 2)."""
        p = self.params
        dt = 1.0 / p.inner_rate_hz
        command = np.clip(
            p.inner_kp * (self.setpoints - self.pistons),
            -p.max_piston_speed_m_s,
            p.max_piston_speed_m_s,
        )
        self.velocity += (1.0 - math.exp(-dt / p.motor_time_constant_s)) * (command - self.velocity)
        moved = self.pistons + self.velocity * dt
        clipped = np.clip(moved, 0.0, p.stroke_m)
        self.velocity = np.where(clipped != moved, 0.0, self.velocity)  # hit an end stop
        self.pistons = clipped
        return self.pistons.copy()


class Plant(Protocol):
    q: np.ndarray

    def step(self, piston_positions, dt: float) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class ClosedLoopResult:
    """Outer-rate samples of a closed-loop run: times ``t`` (m,), reference and measured
    curvature ``q_ref``, ``q`` (m, n), output ``u`` (m, n) and pistons (m, n, 2)."""

    t: np.ndarray
    q_ref: np.ndarray
    q: np.ndarray
    u: np.ndarray
    pistons: np.ndarray
    saturated: np.ndarray

    def settling_time(self, tol: float) -> np.ndarray:
        """Per segment, the first time after which ``|q - q_ref_final| <= tol`` holds to the
        end (``inf`` if it never settles)."""
        err = np.abs(self.q - self.q_ref[-1])
        out = np.full(err.shape[1], np.inf)
        for j in range(err.shape[1]):
            outside = np.nonzero(err[:, j] > tol)[0]
            if outside.size == 0:
                out[j] = self.t[0]
            elif outside[-1] < len(self.t) - 1:
                out[j] = self.t[outside[-1] + 1]
        return out


def run_closed_loop(
    controller: ConfigurationController,
    plant: Plant,
    reference: Callable[[float], np.ndarray] | np.ndarray,
    duration_s: float,
) -> ClosedLoopResult:
    """Run the cascade on ``plant``: every outer period the controller reads ``plant.q`` (the
    localization sample) and the reference at that time, and the inner loop drives the plant at
    the inner rate. ``reference`` is a constant ``(n,)`` array or a function of time."""
    p = controller.params
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValidationError("duration_s must be > 0", parameter="duration_s", value=duration_s)
    if callable(reference):
        ref = reference
    else:
        fixed = np.asarray(reference, float)

        def ref(_t: float) -> np.ndarray:
            return fixed

    dt = 1.0 / p.inner_rate_hz
    outer = round(duration_s * p.outer_rate_hz)
    rows: dict[str, list] = {k: [] for k in ("t", "q_ref", "q", "u", "pistons", "sat")}
    t = 0.0
    for k in range(outer):
        t = k / p.outer_rate_hz
        q_ref = np.broadcast_to(np.asarray(ref(t), float), (controller.n,))
        rows["t"].append(t)
        rows["q_ref"].append(q_ref.copy())
        rows["q"].append(np.array(plant.q, float))
        controller.outer_step(q_ref, plant.q)
        rows["u"].append(controller.u.copy())
        rows["sat"].append(controller.saturated.copy())
        for _ in range(p.inner_per_outer):
            plant.step(controller.inner_step(), dt)
        rows["pistons"].append(controller.pistons.copy())
    return ClosedLoopResult(
        np.array(rows["t"]),
        np.array(rows["q_ref"]),
        np.array(rows["q"]),
        np.array(rows["u"]),
        np.array(rows["pistons"]),
        np.array(rows["sat"]),
    )
