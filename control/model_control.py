"""Model-based controllers of thesis chapter 6 and the benchmark of 7.2.1.3.

- :class:`CurvatureController`: curvature dynamic control (6.29),
  ``tau = K q_r + D dq_r + G(q) + C(q, dq) dq_r + B(q) ddq_r``. There is no tuned feedback
  gain: the arm's own stiffness and damping close the loop as the "natural PD" of (6.30),
  ``B (ddq - ddq_r) + C (dq - dq_r) = K (q_r - q) + D (dq_r - dq)``.
- :class:`CartesianImpedanceController`: Cartesian impedance control (6.35) with the dynamically
  consistent pseudo-inverse (6.36), the Cartesian Coriolis matrix (6.37) and inertia (6.38),
  plus the tangential integral action of 6.6, ``I_ct J^T n_par int n_par^T (x_d - x) dt``,
  active while in contact.
- :func:`contact_plan` / :class:`ContactPlanner`: Algorithm 6.1 (approach ``x0`` until contact,
  then ``x_d = x_t - n_perp delta_ct`` until the tangential error is below ``epsilon``).
- :class:`SimcPid`: the PID (7.3) with gains from Skogestad's SIMC rule applied to a
  first-order-plus-delay model identified per segment (:func:`fit_fopdt`,
  :func:`identify_fopdt`).
- :class:`KinematicInversion`: the benchmark's Cartesian reference (7.5) for the PID.
- :class:`ActuationMap`: torques to piston placements in encoder ticks (7.9), pre-load and
  saturation at 0-1000 ticks (7.2.2.1).
- ``ModelPlant``: the PCC model (6.18) as a plant (:class:`fabkit.control.sim.pcc_plant.PccPlant`).

Units SI (m, rad, N m, s). ``q``, ``dq``, ``tau`` are ``(n,)``; Cartesian quantities ``(2,)``
in the planar world frame of :mod:`fabkit.control.pcc`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.optimize import curve_fit

from fabkit.control.dynamics import AugmentedModel
from fabkit.control.pcc import forward_kinematics
from fabkit.control.sim.pcc_plant import PccPlant
from fabkit.errors import SolverError, ValidationError

__all__ = [
    "ActuationMap",
    "CartesianImpedanceController",
    "ContactInfo",
    "ContactPlanner",
    "CurvatureController",
    "Fopdt",
    "KinematicInversion",
    "ModelPlant",
    "PlanStep",
    "SimcPid",
    "TrackingResult",
    "cartesian_coriolis",
    "cartesian_inertia",
    "contact_plan",
    "dynamically_consistent_pinv",
    "fit_fopdt",
    "identify_fopdt",
    "l2_error",
    "run_tracking",
    "simc_gains",
    "sine_reference",
    "step_reference",
    "wall_targets",
]

#: Amplitude of the sinusoidal curvature reference (7.6): pi/12 rad per segment.
SINE_AMPLITUDE_RAD = math.pi / 12
#: ``det / trace^2`` of ``J B^-1 J^T`` (~ its reciprocal condition number) below which the tip
#: Jacobian counts as singular in (6.36): rounding leaves ~1e-30 at the straight arm, while the
#: 7.2.1.5 start (0.05 rad per segment) has ~1e-4.
SINGULAR_RCOND = 1e-12
#: SIMC (Skogestad 2003): the integral time is capped at ``4 (tau_c + theta)``.
SIMC_INTEGRAL_FACTOR = 4.0

Reference = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _vec(x, n: int, name: str) -> np.ndarray:
    v = np.asarray(x, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValidationError(
            f"{name}: expected {n} finite values, got shape {v.shape}", parameter=name
        )
    return v


# -- references and the error metric ---------------------------------------------------------


def sine_reference(n: int, omega: float, amplitude: float = SINE_AMPLITUDE_RAD) -> Reference:
    """Eq. 7.6: ``q_r(t) = amplitude sin(omega t)`` on all ``n`` segments, with its derivatives."""
    if not omega > 0.0:
        raise ValidationError(f"omega = {omega}: must be positive (rad/s)", parameter="omega")
    ones = np.ones(n)

    def ref(t: float):
        s, c = math.sin(omega * t), math.cos(omega * t)
        return (
            amplitude * s * ones,
            amplitude * omega * c * ones,
            -amplitude * omega**2 * s * ones,
        )

    return ref


def step_reference(n: int, amplitude: float = SINE_AMPLITUDE_RAD) -> Reference:
    """A constant curvature ``amplitude`` on all segments from ``t = 0``."""
    q, z = np.full(n, float(amplitude)), np.zeros(n)
    return lambda t: (q, z, z)


def l2_error(t, q_ref, q) -> float:
    """Eq. 7.7: ``sqrt(int_0^tf |q_r - q|^2 dt / tf)`` by the trapezoid rule; ``t`` ``(m,)``
    from 0, ``q_ref`` and ``q`` ``(m, n)``."""
    t = np.asarray(t, dtype=float)
    e2 = np.sum((np.asarray(q_ref, dtype=float) - np.asarray(q, dtype=float)) ** 2, axis=1)
    tf = t[-1] - t[0]
    if not tf > 0.0:
        raise ValidationError("l2_error needs a time span > 0", parameter="t")
    return float(np.sqrt(np.trapezoid(e2, t) / tf))


# -- plants -----------------------------------------------------------------------------------


class Plant(Protocol):
    def step(self, tau: np.ndarray, dt: float) -> np.ndarray: ...

    def q(self) -> np.ndarray: ...

    def dq(self) -> np.ndarray: ...


#: The PCC model (6.18) as a plant lives in :mod:`fabkit.control.sim.pcc_plant`; the name
#: ModelPlant is kept for the controllers' tests and callers.
ModelPlant = PccPlant


# -- curvature dynamic control (6.29) --------------------------------------------------------


class CurvatureController:
    """Eq. 6.29 on ``model``; ``dynamic_terms=False`` drops ``C dq_r + B ddq_r`` (the
    quasi-static feedforward ``K q_r + D dq_r + G(q)``, for comparison)."""

    def __init__(self, model: AugmentedModel, *, dynamic_terms: bool = True) -> None:
        self.model = model
        self.dynamic_terms = dynamic_terms

    def reset(self) -> None:
        """No internal state (kept for the common controller interface)."""

    def __call__(self, t: float, q, dq, ref: Reference, dt: float = 0.0) -> np.ndarray:
        m = self.model
        qr, dqr, ddqr = ref(t)
        if not self.dynamic_terms:
            return m.stiffness * qr + m.damping * dqr + m.G(q)
        terms = m.terms(q, dq)
        return m.stiffness * qr + m.damping * dqr + terms.G + terms.C @ dqr + terms.B @ ddqr


# -- SIMC PID (7.3) ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Fopdt:
    """First-order-plus-delay model ``y(s)/u(s) = gain e^(-delay s) / (time_constant s + 1)``
    [rad/(N m), s, s] of one segment's curvature response to its own torque."""

    gain: float
    time_constant: float
    delay: float


def _fopdt_step(t, gain, tc, delay):
    return gain * np.where(t > delay, -np.expm1(-np.clip(t - delay, 0.0, None) / tc), 0.0)


def fit_fopdt(t, y, u_step: float) -> Fopdt:
    """Least-squares fit of the FOPDT step response ``u_step K (1 - e^(-(t - theta)/tau))``
    (``t >= theta``) to the response ``y(t)`` of a step ``u_step`` applied at ``t = 0`` from
    rest. Initial guess: the final value and the 63 % rise time."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or t.size < 4:
        raise ValidationError("fit_fopdt: t and y must be equal 1-D series", parameter="y")
    if u_step == 0.0:
        raise ValidationError("u_step = 0: the step must be non-zero", parameter="u_step")
    g = y / u_step
    k0 = float(g[-1])
    if not k0 > 0.0:
        raise SolverError(f"fit_fopdt: final response {k0:g} has no positive static gain")
    tc0 = float(t[np.argmax(g >= 0.632 * k0)]) or float(t[-1]) / 3
    try:
        popt, _ = curve_fit(
            _fopdt_step, t, g, p0=[k0, tc0, 0.0], bounds=([0.0, 1e-6, 0.0], [np.inf, 1e4, t[-1]])
        )
    except RuntimeError as exc:
        raise SolverError(f"fit_fopdt: the least-squares fit did not converge: {exc}") from exc
    return Fopdt(float(popt[0]), float(popt[1]), float(popt[2]))


def identify_fopdt(
    plant_factory: Callable[[], Plant],
    n: int,
    *,
    u_step: float = 0.1,
    duration_s: float = 15.0,
    dt: float = 0.01,
) -> list[Fopdt]:
    """Per segment ``i``: a torque step ``u_step`` on segment ``i`` alone from rest on a fresh
    plant, and :func:`fit_fopdt` to ``q_i(t)``."""
    steps = round(duration_s / dt)
    t = dt * np.arange(1, steps + 1)
    out = []
    for i in range(n):
        plant = plant_factory()
        u = np.zeros(n)
        u[i] = u_step
        y = np.array([plant.step(u, dt)[i] for _ in range(steps)])
        out.append(fit_fopdt(t, y, u_step))
    return out


def simc_gains(model: Fopdt, tau_c: float) -> tuple[float, float, float]:
    """SIMC (Skogestad 2003) for a FOPDT model: ``Kc = tau / (K (tau_c + theta))``,
    ``tau_I = min(tau, 4 (tau_c + theta))``; returns the parallel gains of (7.3)
    ``(kP, kI, kD) = (Kc, Kc / tau_I, 0)`` (SIMC gives a PI for a first-order model)."""
    if not tau_c > 0.0 and not model.delay > 0.0:
        raise ValidationError(
            f"tau_c = {tau_c}: must be positive when the model has no delay",
            parameter="tau_c",
        )
    horizon = tau_c + model.delay
    kc = model.time_constant / (model.gain * horizon)
    tau_i = min(model.time_constant, SIMC_INTEGRAL_FACTOR * horizon)
    return kc, kc / tau_i, 0.0


class SimcPid:
    """The benchmark PID (7.3) ``tau = kP e + kI int e + kD de`` with ``e = q_r - q``, one per
    segment; the integral is a forward-Euler sum over the controller's period ``dt``."""

    def __init__(self, kp, ki, kd) -> None:
        self.kp, self.ki, self.kd = (np.asarray(v, dtype=float) for v in (kp, ki, kd))
        self.reset()

    @classmethod
    def from_models(cls, models: list[Fopdt], tau_c: float) -> SimcPid:
        gains = np.array([simc_gains(m, tau_c) for m in models])
        return cls(gains[:, 0], gains[:, 1], gains[:, 2])

    def reset(self) -> None:
        self._integral = np.zeros_like(self.kp)

    def __call__(self, t: float, q, dq, ref: Reference, dt: float = 0.0) -> np.ndarray:
        qr, dqr, _ = ref(t)
        e = qr - q
        tau = self.kp * e + self.ki * self._integral + self.kd * (dqr - dq)
        self._integral = self._integral + e * dt
        return tau


# -- closed-loop runs -------------------------------------------------------------------------


@dataclass(frozen=True)
class TrackingResult:
    """Samples of a closed-loop run: ``t`` ``(m,)``, ``q``, ``q_ref``, ``tau`` ``(m, n)``."""

    t: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray
    tau: np.ndarray

    @property
    def l2(self) -> float:
        """Eq. 7.7 over the run."""
        return l2_error(self.t, self.q_ref, self.q)


def run_tracking(plant: Plant, controller, ref: Reference, duration_s: float, dt: float):
    """Sample ``q``, ``dq`` every ``dt``, hold the controller's torque for ``dt`` (zero-order
    hold), for ``duration_s`` from the plant's current state (its time taken as 0)."""
    steps = round(duration_s / dt)
    if steps < 1:
        raise ValidationError(
            f"duration_s = {duration_s:g} s: shorter than one control period dt = {dt:g} s",
            parameter="duration_s",
            value=duration_s,
        )
    n = len(plant.q())
    t = dt * np.arange(steps + 1)
    qs, qrs, taus = np.zeros((steps + 1, n)), np.zeros((steps + 1, n)), np.zeros((steps, n))
    qs[0], qrs[0] = plant.q(), ref(0.0)[0]
    for k in range(steps):
        taus[k] = controller(t[k], plant.q(), plant.dq(), ref, dt)
        qs[k + 1] = plant.step(taus[k], dt)
        qrs[k + 1] = ref(t[k + 1])[0]
    return TrackingResult(t, qs, qrs, np.vstack([taus, taus[-1:]]))


# -- Cartesian impedance control (6.35-6.38) --------------------------------------------------


def dynamically_consistent_pinv(J, B) -> np.ndarray:
    """Eq. 6.36: ``J_B^+ = B^-1 J^T (J B^-1 J^T)^-1``, ``(n, k)`` for ``J`` ``(k, n)``."""
    binv_jt = np.linalg.solve(B, np.asarray(J, dtype=float).T)
    return binv_jt @ np.linalg.inv(J @ binv_jt)


def cartesian_inertia(J, B) -> np.ndarray:
    """Eq. 6.38: ``Lambda = (J B^-1 J^T)^-1``, ``(k, k)``."""
    return np.linalg.inv(J @ np.linalg.solve(B, np.asarray(J, dtype=float).T))


def cartesian_coriolis(J, B, C, Jdot) -> np.ndarray:
    """Eq. 6.37: ``eta = Lambda (J B^-1 C - dJ) = J_B^+T C - Lambda dJ``, ``(k, n)``."""
    lam = cartesian_inertia(J, B)
    return lam @ (J @ np.linalg.solve(B, C) - Jdot)


class CartesianImpedanceController:
    """Eq. 6.35 for the tip, with ``K_C``, ``D_C`` ``(2, 2)`` [N/m, N s/m] and the tangential
    integral gain ``integral_gain`` I_ct [N/(m s)] of 6.6.

    ``__call__(q, dq, x_d, dt, contact, touching=)`` returns ``tau``. ``contact`` is the
    surface frame (:class:`ContactInfo`) the integral acts along, ``None`` for no integral
    action (Algorithm 6.1's approach); ``touching`` says whether the tip touches now, and
    ``int n_par^T (x_d - x) dt`` accumulates only then (default: ``contact is not None``).
    Passing the last frame with ``touching=False`` while momentarily off the surface keeps the
    accumulated term applied, frozen (conditional integration): dropping it at every lift-off
    would turn a bouncing contact into a pulsed tangential force. ``x`` is the model's tip
    ``fk(q)``.
    """

    def __init__(self, model: AugmentedModel, stiffness, damping, integral_gain: float = 0.0):
        self.model = model
        self.kc = np.asarray(stiffness, dtype=float) * np.ones((1, 1))
        self.dc = np.asarray(damping, dtype=float) * np.ones((1, 1))
        if self.kc.shape == (1, 1):
            self.kc = self.kc[0, 0] * np.eye(2)
        if self.dc.shape == (1, 1):
            self.dc = self.dc[0, 0] * np.eye(2)
        self.integral_gain = float(integral_gain)
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0

    def tip(self, q) -> np.ndarray:
        m = self.model
        return forward_kinematics(q, m.lengths, m.base_angle)[-1, :2]

    def jacobian_dot(self, q, dq) -> np.ndarray:
        """``dJ/dt`` along ``dq`` (the model's analytic derivative)."""
        return self.model.J_dot(q, dq)

    def __call__(
        self,
        q,
        dq,
        x_d,
        dt: float = 0.0,
        contact: ContactInfo | None = None,
        touching: bool | None = None,
    ):
        m = self.model
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        t = m.terms(q, dq)
        J = t.J
        # 6.36-6.38 sharing one solve: B^-1 J^T, Lambda, J_B^+ and
        # eta = Lambda (J B^-1 C - dJ) with J B^-1 C = (B^-1 J^T)^T C (B symmetric)
        binv_jt = np.linalg.solve(t.B, J.T)
        lam_inv = J @ binv_jt
        (p, r), (_, s) = lam_inv.tolist()
        if not p * s - r * r > SINGULAR_RCOND * (p + s) ** 2:
            raise SolverError(
                f"Cartesian impedance (6.35) at q = {np.round(q, 4).tolist()}: the tip Jacobian "
                "is singular (a straight arm cannot move along itself); start from a bent "
                "configuration"
            )
        lam = np.linalg.inv(lam_inv)
        jb = binv_jt @ lam
        eta = lam @ (binv_jt.T @ t.C - t.J_dot)
        err = np.asarray(x_d, dtype=float) - t.tip
        null_dq = dq - jb @ (J @ dq)
        force = (
            jb.T @ (m.stiffness * q + m.damping * dq)
            + eta @ null_dq
            + self.kc @ err
            - self.dc @ (J @ dq)
        )
        if contact is not None and self.integral_gain > 0.0:
            n_par = contact.parallel
            if touching is None or touching:
                self.integral += float(n_par @ err) * dt
            force = force + self.integral_gain * self.integral * n_par
        return J.T @ force + t.G


# -- the benchmark's kinematic inversion (7.5) ----------------------------------------------------


class KinematicInversion:
    """The benchmark's reference (7.5): ``dq_bar = J^+(q) (x_d - x)``, ``q_bar`` its Euler
    integral from the start configuration ``q0``; called as a :data:`Reference` it hands the
    PID ``(q_bar, dq_bar, 0)``."""

    def __init__(self, model: AugmentedModel, q0) -> None:
        self.model = model
        self.q_bar = np.asarray(q0, dtype=float).copy()
        self.dq_bar = np.zeros_like(self.q_bar)

    def update(self, q, x, x_d, dt: float) -> None:
        """One controller period: ``x`` the measured tip, ``x_d`` the Cartesian target [m]."""
        self.dq_bar = np.linalg.pinv(self.model.J(q)) @ (np.asarray(x_d) - x)
        self.q_bar = self.q_bar + self.dq_bar * dt

    def __call__(self, t: float):
        return self.q_bar, self.dq_bar, np.zeros_like(self.q_bar)


# -- actuation in the hardware's units (7.9) -----------------------------------------------------

#: Encoder ticks of the linear actuators' full stroke (7.2.2.1: "ranging from 0 to 1000 tics").
ENCODER_FULL_SCALE_TICKS = 1000.0


@dataclass(frozen=True, eq=False)
class ActuationMap:
    """Eq. 7.9, ``tau_i = zeta_i l_i``: the torque ``tau_i`` [N m] asks for the differential
    piston placement ``l_i = tau_i / zeta_i`` [ticks]; the agonist piston goes to
    ``preload + l_i`` and the antagonist to ``preload - l_i`` (7.2.2.1: one chamber inflated,
    the other deflated by the same amount, both pre-loaded), each saturated to
    ``[0, full_scale]`` ticks. The torque produced is ``zeta_i (a_i - b_i) / 2`` of the
    saturated placements ``a_i``, ``b_i``: ``tau`` itself inside the limits."""

    gains_Nm_per_tick: np.ndarray
    preload_ticks: float = ENCODER_FULL_SCALE_TICKS / 2
    full_scale_ticks: float = ENCODER_FULL_SCALE_TICKS

    def __post_init__(self) -> None:
        zeta = np.atleast_1d(np.asarray(self.gains_Nm_per_tick, dtype=float))
        if zeta.ndim != 1 or not np.all(np.isfinite(zeta)) or not np.all(zeta > 0):
            raise ValidationError(
                f"gains_Nm_per_tick = {zeta.tolist()}: every static gain (7.9) must be finite "
                "and positive",
                parameter="gains_Nm_per_tick",
            )
        if not self.full_scale_ticks > 0 or not 0 <= self.preload_ticks <= self.full_scale_ticks:
            raise ValidationError(
                f"preload_ticks = {self.preload_ticks}: must lie within the stroke "
                f"[0, {self.full_scale_ticks}] ticks",
                parameter="preload_ticks",
            )
        zeta.flags.writeable = False
        object.__setattr__(self, "gains_Nm_per_tick", zeta)

    @property
    def torque_limit_Nm(self) -> np.ndarray:
        """Largest torque magnitude [N m] per segment, ``zeta full_scale / 2``: one piston at
        full stroke and the other fully retracted, whatever the pre-load."""
        return self.gains_Nm_per_tick * (self.full_scale_ticks / 2.0)

    @property
    def linear_limit_Nm(self) -> np.ndarray:
        """Torque magnitude [N m] up to which neither piston saturates (``tau`` is exact)."""
        room = min(self.full_scale_ticks - self.preload_ticks, self.preload_ticks)
        return self.gains_Nm_per_tick * room

    def pistons(self, tau) -> np.ndarray:
        """Saturated ``(n, 2)`` agonist and antagonist placements [ticks] for torques ``tau``."""
        tau = _vec(tau, len(self.gains_Nm_per_tick), "tau")
        l_ = tau / self.gains_Nm_per_tick
        both = np.column_stack([self.preload_ticks + l_, self.preload_ticks - l_])
        return np.clip(both, 0.0, self.full_scale_ticks)

    def torque(self, tau) -> np.ndarray:
        """The torques [N m] the saturated pistons produce when ``tau`` is asked for."""
        p = self.pistons(tau)
        return self.gains_Nm_per_tick * (p[:, 0] - p[:, 1]) / 2.0


# -- contact planning (Algorithm 6.1) ---------------------------------------------------------


@dataclass(frozen=True)
class ContactInfo:
    """READPARALLELDIRECTION / READPERPENDICULARDIRECTION at the contact point: unit vectors,
    ``perpendicular`` pointing out of the environment."""

    parallel: np.ndarray
    perpendicular: np.ndarray

    @classmethod
    def from_normal(cls, normal) -> ContactInfo:
        n = np.asarray(normal, dtype=float)
        n = n / np.linalg.norm(n)
        return cls(parallel=np.array([-n[1], n[0]]), perpendicular=n)


@dataclass(frozen=True)
class PlanStep:
    """One evaluation of Algorithm 6.1: the reference ``x_d``, the ``phase`` (``"approach"``,
    lines 1-3, or ``"explore"``, lines 4-8) and ``done`` (the loop's exit test)."""

    x_d: np.ndarray
    phase: str
    done: bool


def contact_plan(
    x, target, *, x0, delta_ct: float, epsilon: float, contact: ContactInfo | None, phase: str
) -> PlanStep:
    """One pass of Algorithm 6.1 at tip position ``x``. ``phase`` is the phase so far; the
    approach ends at the first contact (ISINCONTACT), after which the plan stays in
    exploration: ``x_d = x_t - n_perp delta_ct`` until ``|x - x_t|_{n_par n_par^T} <= eps``."""
    x, target = np.asarray(x, dtype=float), np.asarray(target, dtype=float)
    if phase not in ("approach", "explore"):
        raise ValidationError(f"phase = {phase!r}: 'approach' or 'explore'", parameter="phase")
    if phase == "approach" and contact is None:
        return PlanStep(np.asarray(x0, dtype=float), "approach", False)
    if contact is None:  # exploring but momentarily off the surface: keep the last directions
        raise ValidationError(
            "contact_plan: exploring needs the surface directions (pass the last ContactInfo)",
            parameter="contact",
        )
    err = abs(float(contact.parallel @ (x - target)))  # the n_par n_par^T semi-norm
    return PlanStep(target - contact.perpendicular * delta_ct, "explore", err <= epsilon)


class ContactPlanner:
    """Stateful Algorithm 6.1: remembers the phase and the last surface directions."""

    def __init__(self, target, *, x0, delta_ct: float, epsilon: float) -> None:
        self.target = np.asarray(target, dtype=float)
        self.x0 = np.asarray(x0, dtype=float)
        self.delta_ct, self.epsilon = float(delta_ct), float(epsilon)
        self.phase = "approach"
        self.last_contact: ContactInfo | None = None

    def __call__(self, x, contact: ContactInfo | None) -> PlanStep:
        if contact is not None:
            self.last_contact = contact
        step = contact_plan(
            x,
            self.target,
            x0=self.x0,
            delta_ct=self.delta_ct,
            epsilon=self.epsilon,
            contact=contact if self.phase == "approach" else self.last_contact,
            phase=self.phase,
        )
        self.phase = step.phase
        return step


def wall_targets(start, end, count: int = 30) -> np.ndarray:
    """``count`` targets equally distributed from ``start`` to ``end`` (7.2.1.5: 30 between
    ``[0.4, -0.8]`` and ``[0.4, -0.2]`` m), ``(count, 2)``."""
    if count < 1:
        raise ValidationError(f"count = {count}: must be at least 1", parameter="count")
    return np.linspace(np.asarray(start, dtype=float), np.asarray(end, dtype=float), count)
