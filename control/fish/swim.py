"""SoFi swimming in simulation and the thesis' swimming evaluation (4.8, 4.11).

:class:`FishSim` runs the MuJoCo model of :mod:`fabkit.control.fish.model` with the pump drive
(:mod:`~fabkit.control.fish.pump`), the dive planes' lift and drag
(:mod:`~fabkit.control.fish.dive_planes`), the hull and tail-body drag
(:func:`~fabkit.control.fish.hydro.body_drag`), the velocity correction of the hull's and tail
links' added mass (:func:`~fabkit.control.fish.hydro.rigid_water_correction`), Lighthill's
trailing-edge force (:func:`trailing_edge_force`) and the buoyancy unit
(:mod:`~fabkit.control.fish.buoyancy`), updated every :data:`CONTROL_DT_S` (zero-order hold;
the half periods are 0.36-0.56 s and the heave and pitch motions take seconds).

:func:`evaluate` repeats the quantitative ocean tests of 4.8: thrust at maximum and the medium
frequency (1.15 Hz); straight (yaw and pitch neutral), left and right turns at yaw +-3 (+-30 deg
baseline), up and down with the planes at +-45 deg. Measured: straight speed (mean horizontal
speed of the hull over whole tail-beat cycles after the start-up), the turning radius (a
least-squares circle through the cycle-averaged path) and the dive speed (mean vertical speed).
Beside them: the thesis' 0.235 m/s (0.5 body lengths/s), 0.782 m and 0.14 m/s (4.11). Nothing
here is tuned to those numbers. :data:`THESIS` holds them for every report.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from fabkit.control.fish.buoyancy import BuoyancyUnit
from fabkit.control.fish.dive_planes import plane_angle_rad, plane_from_assembly
from fabkit.control.fish.hydro import rigid_water_correction
from fabkit.control.fish.model import GRAVITY_M_S2, SEA_WATER_KG_M3, FishModel, build_model
from fabkit.control.fish.pump import LEVELS, GearPump, frequency_hz, size_pump
from fabkit.errors import ValidationError

_ZERO3 = np.zeros(3)
#: Control period (s) of pump flow, plane forces and BCU (module docstring).
CONTROL_DT_S = 0.01
#: Dive-plane servo speed: a micro servo's rated 0.1 s per 60 deg (typical data sheets).
SERVO_RATE_RAD_S = math.radians(60.0) / 0.1
#: Thesis 4.11 (ocean tests at thrust 3 and 1.15 Hz).
THESIS_SPEED_M_S = 0.235
THESIS_TURN_RADIUS_M = 0.782
THESIS_DIVE_SPEED_M_S = 0.14
#: The thesis' swimming figures (4.11), as every report shows them beside ours.
THESIS = {
    "speed_m_s": THESIS_SPEED_M_S,
    "turn_radius_m": THESIS_TURN_RADIUS_M,
    "dive_speed_m_s": THESIS_DIVE_SPEED_M_S,
    "conditions": "ocean, thrust 3 at 1.15 Hz; turns at yaw +-3 (+-30 deg baseline); dives "
    "with the planes at +-45 deg (pitch +-3); 3 trials each in a 4 m x 4 m x 1 m volume",
}
#: Start-up time discarded before measuring (s): the hydraulic bias settles with the leak's
#: time constant and the fish accelerates over a few cycles (checked on the traces).
SETTLE_S = 6.0
#: :func:`evaluate`'s run and start-up discard (s): the surge time constant ``M / (dD/dU)`` is
#: ~8 s with the hull's added mass also in surge (MuJoCo's mass is isotropic; real surge added
#: mass is k1 = 0.06 of it), so 30 s (~4 time constants) are discarded and the next 30 s
#: measured: the steady figures, not the start-up.
EVALUATE_DURATION_S = 60.0
EVALUATE_SETTLE_S = 30.0


@dataclass
class Command:
    """Swimming command: thrust 0..3, frequency 1..3 (or low/medium/high), yaw and pitch -3..3."""

    thrust: int = 3
    frequency: int | str = "medium"
    yaw: int = 0
    pitch: int = 0

    def __post_init__(self) -> None:
        for name, lo, hi in (
            ("thrust", 0, LEVELS),
            ("yaw", -LEVELS, LEVELS),
            ("pitch", -LEVELS, LEVELS),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ValidationError(
                    f"{name} = {v!r}: must be an integer from {lo} to {hi}",
                    parameter=name,
                    value=v,
                )
        frequency_hz(self.frequency)

    @property
    def frequency_hz(self) -> float:
        return frequency_hz(self.frequency)


def trailing_edge_added_mass(fm: FishModel) -> float:
    """Added mass per length (kg/m) of the fin's trailing edge, ``rho pi s^2 / 4`` for a plate of
    span ``s`` moving normal to itself (Lighthill 1960, 1971)."""
    span = fm.fish.tail.params.fin_span * 1e-3
    return SEA_WATER_KG_M3 * math.pi * span * span / 4.0


def trailing_edge_force(
    added_mass: float, velocity: np.ndarray, tangent: np.ndarray, normal: np.ndarray
) -> np.ndarray:
    """Reactive force (N) on the fish at its trailing edge, Lighthill (1971, "Large-amplitude
    elongated-body theory of fish locomotion", Proc. R. Soc. B 179, eq. 12 without the
    time-derivative integrals, whose cycle mean is zero): ``(P, Q) = [m w (dz/dt, -dx/dt) -
    m w^2 / 2 (dx/da, dz/da)]`` at the edge, i.e. ``F = m w^2 / 2 t - m u w n`` with ``t`` the unit
    tangent pointing forward, ``n`` the unit normal, ``u = v . t`` and ``w = v . n`` the edge's
    velocity relative to the water (``w = dh/dt + U dh/dx`` for small amplitude). Its cycle
    mean along the swimming direction is Lighthill's ``m (w dh/dt - w^2 / 2)``."""
    u = float(velocity @ tangent)
    w = float(velocity @ normal)
    return added_mass * (0.5 * w * w * tangent - u * w * normal)


class FishSim:
    """The simulated fish: MuJoCo data plus the controllers' state (SI, world z up)."""

    def __init__(
        self,
        fish_model: FishModel | None = None,
        pump: GearPump | None = None,
        command: Command | None = None,
    ) -> None:
        self.fm = fish_model if fish_model is not None else build_model()
        self.m = self.fm.model
        self.d = mujoco.MjData(self.m)
        self.pump = pump if pump is not None else size_pump(self.fm.chain)
        self.plane = plane_from_assembly(self.fm.fish)
        self.bcu = BuoyancyUnit.from_assembly(self.fm.fish)
        self.ids = self.fm.ids
        self.n_sub = max(1, round(CONTROL_DT_S / self.m.opt.timestep))
        self.plane_sites = self.ids["plane-sites"]
        self.plane_angle_rad = 0.0
        self._plane_target = 0.0
        self.command = command if command is not None else Command(thrust=0)
        self._bias = 0.0
        self._bcu_mass = self.m.body_mass[[self.ids["bcu-aft"], self.ids["bcu-fore"]]].copy()
        self._vel = np.zeros(6)
        self._tip = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SITE, "tail-tip")
        self._tip_added_mass = trailing_edge_added_mass(self.fm)
        self._hull = self.ids["hull"]
        self._te = self.ids["te-reaction"]
        name2id = lambda t, n: mujoco.mj_name2id(self.m, t, n)  # noqa: E731
        self._drag = [
            (
                piece,
                name2id(mujoco.mjtObj.mjOBJ_BODY, piece.body),
                name2id(mujoco.mjtObj.mjOBJ_GEOM, piece.geom),
            )
            for piece in self.fm.drag.pieces
        ]
        water = zip(self.ids["water"], self.fm.added_mass, strict=True)
        self._water = [(site, int(self.m.site_bodyid[site]), a.mass_kg) for site, a in water]
        if self.fm.hull_water is not None:  # the hull's water, welded at its centroid
            site = name2id(mujoco.mjtObj.mjOBJ_SITE, "hull-water")
            self._water.append((site, int(self.m.site_bodyid[site]), self.fm.hull_water.mass_kg))
        self.set_command(self.command)
        mujoco.mj_forward(self.m, self.d)

    # ---- commands -------------------------------------------------------------------------
    def set_command(self, command: Command) -> None:
        """Apply a command; the pump volume is centred on the new cycle (module docstring of
        :mod:`~fabkit.control.fish.pump`) when the motor starts from rest."""
        was_off = self.command.thrust == 0
        self.command = command
        self._bias = self.pump.bias_for(command.yaw, command.thrust)
        if was_off and command.thrust > 0:
            vol = self.pump.half_cycle_volume_m3(command.thrust, command.frequency_hz)
            self.d.act[self._act_adr()] = self.d.ten_length[self.ids["tendon"]] - vol / 2
            self._t0 = self.d.time
        elif not hasattr(self, "_t0"):
            self._t0 = self.d.time
        self._plane_target = plane_angle_rad(command.pitch)

    def set_bcu(self, symmetric_m: float, asymmetric_m: float = 0.0) -> None:
        self.bcu.command(symmetric_m, asymmetric_m)

    def bcu_strokes(self) -> tuple[float, float]:
        return float(self.bcu.position_m[0]), float(self.bcu.position_m[1])

    def _act_adr(self) -> int:
        return int(self.m.actuator_actadr[self.ids["pump"]])

    # ---- state --------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.d.time)

    def depth_m(self) -> float:
        """Depth from the head's pressure sensor: ``(p - p_atm) / (rho g)`` with the hydrostatic
        ``p`` at the sensor (the surface is z = 0)."""
        z = self.d.site_xpos[self.ids["depth-sensor"]][2]
        pressure = SEA_WATER_KG_M3 * GRAVITY_M_S2 * (-z)  # gauge, what the sensor reads
        return float(pressure / (SEA_WATER_KG_M3 * GRAVITY_M_S2))

    def position(self) -> np.ndarray:
        return self.d.xipos[self.ids["hull"]].copy()

    def heading_rad(self) -> float:
        q = self.d.qpos[3:7]
        return float(math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2)))

    def pitch_rad(self) -> float:
        q = self.d.qpos[3:7]
        return float(math.asin(np.clip(2 * (q[0] * q[2] - q[3] * q[1]), -1, 1)))

    def tail_angle_rad(self) -> float:
        """Tail deflection toward port (+y): minus the sum of the hinge angles."""
        adr = [self.m.jnt_qposadr[self.m.body_jntadr[b]] for b in self.ids["tail"]]
        return -float(np.sum(self.d.qpos[adr]))

    def chamber_dp_pa(self) -> float:
        return float(self.d.actuator_force[self.ids["pump"]])

    # ---- stepping -----------------------------------------------------------------------
    def _control(self) -> None:
        c, d, m = self.command, self.d, self.m
        v = self.pump.voltage(d.time - self._t0, c.thrust, c.frequency_hz, self._bias)
        d.ctrl[self.ids["pump"]] = self.pump.flow(float(v), self.chamber_dp_pa())
        # dive planes: servo at its rated speed, then lift and drag at each plane's centre
        step = SERVO_RATE_RAD_S * CONTROL_DT_S
        self.plane_angle_rad += max(-step, min(step, self._plane_target - self.plane_angle_rad))
        ca, sa = math.cos(self.plane_angle_rad), math.sin(self.plane_angle_rad)
        turn = np.array([[ca, 0.0, -sa], [0.0, 1.0, 0.0], [sa, 0.0, ca]])  # nose up about -y
        d.qfrc_applied[:] = 0.0
        for site in self.plane_sites:
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, self._vel, 0)
            rot = d.site_xmat[site].reshape(3, 3) @ turn  # plane frame in the world
            f = rot @ self.plane.force_local(rot.T @ -self._vel[3:], SEA_WATER_KG_M3)
            self._push(self._hull, d.site_xpos[site], f)
        # the hull's and tail links' added mass: only its acceleration term
        # (hydro.rigid_water_correction)
        for site, body, mass in self._water:
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, self._vel, 0)
            f = rigid_water_correction(mass, self._vel[3:], self._vel[:3])
            self._push(body, d.site_xpos[site], f)
        # hull and tail-body drag (hydro.BodyDrag), at each geom's centre
        for piece, body, geom in self._drag:
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_GEOM, geom, self._vel, 1)
            f_local = self.fm.drag.force_local(piece, self._vel[3:], SEA_WATER_KG_M3)
            self._push(body, d.geom_xpos[geom], d.geom_xmat[geom].reshape(3, 3) @ f_local)
        # reactive force of the trailing edge (trailing_edge_force)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._tip, self._vel, 0)
        frame = d.site_xmat[self._tip].reshape(3, 3)
        v = self._vel[3:]
        w = float(v @ frame[:, 1])
        self._push(
            self.ids["tail"][-1],
            d.site_xpos[self._tip],
            0.5 * self._tip_added_mass * w * w * frame[:, 0],
        )
        # the lateral part -m u w n through the implicit damper (model); u >= 0: the theory
        # assumes flow from head to tail
        u = max(float(v @ frame[:, 0]), 0.0)
        m.actuator_biasprm[self._te, 2] = -self._tip_added_mass * u
        # buoyancy unit: piston volume change as the module bodies' gravcomp
        self.bcu.step(CONTROL_DT_S)
        dv = self.bcu.volume_change_m3()
        m.body_gravcomp[[self.ids["bcu-aft"], self.ids["bcu-fore"]]] = (
            SEA_WATER_KG_M3 * dv / self._bcu_mass
        )

    def _push(self, body: int, point: np.ndarray, force: np.ndarray) -> None:
        """Add ``force`` (N, world) acting at ``point`` on ``body`` to ``qfrc_applied``."""
        mujoco.mj_applyFT(self.m, self.d, force, _ZERO3, point, body, self.d.qfrc_applied)

    def advance(self, duration_s: float, callback: Callable[[FishSim], None] | None = None) -> None:
        """Run for ``duration_s`` (whole control periods); ``callback(self)`` after each."""
        n = max(1, round(duration_s / CONTROL_DT_S))
        for _ in range(n):
            self._control()
            mujoco.mj_step(self.m, self.d, nstep=self.n_sub)
            if callback is not None:
                callback(self)
        if not np.isfinite(self.d.qpos).all():
            from fabkit.errors import SolverError

            raise SolverError(f"fish simulation diverged at t = {self.time:.3f} s")


@dataclass(frozen=True)
class SwimTrace:
    """A recorded run (arrays ``(n,)`` or ``(n, 3)``, SI)."""

    command: Command
    t: np.ndarray
    position: np.ndarray
    heading: np.ndarray
    pitch: np.ndarray
    tail_angle: np.ndarray
    dp: np.ndarray
    body_length_m: float
    wall_time_s: float = 0.0
    extras: dict = field(default_factory=dict)

    def cycle_means(self, skip_s: float = SETTLE_S) -> np.ndarray:
        """Positions averaged over whole tail-beat cycles after ``skip_s``."""
        f = self.command.frequency_hz
        keep = self.t >= min(skip_s, self.t[-1] / 2)
        t, p = self.t[keep], self.position[keep]
        k = np.floor((t - t[0]) * f).astype(int)
        means = [p[k == i].mean(axis=0) for i in range(k.max()) if np.any(k == i)]
        return np.array(means).reshape(-1, p.shape[1])  # (0, 3) when no cycle is complete

    def speed_m_s(self, skip_s: float = SETTLE_S) -> float:
        """Mean horizontal speed along the cycle-averaged path."""
        c = self.cycle_means(skip_s)
        if len(c) < 2:
            return float("nan")
        steps = np.linalg.norm(np.diff(c[:, :2], axis=0), axis=1)
        return float(steps.sum() * self.command.frequency_hz / (len(c) - 1))

    def vertical_speed_m_s(self, skip_s: float = SETTLE_S) -> float:
        c = self.cycle_means(skip_s)
        if len(c) < 2:
            return float("nan")
        return float((c[-1, 2] - c[0, 2]) * self.command.frequency_hz / (len(c) - 1))

    def tail_amplitude_rad(self, skip_s: float = SETTLE_S) -> float:
        """Half the tail's peak-to-peak swing after ``skip_s`` (the start from rest and the
        settling of a yaw offset left out), the mean of the cycles' own half swings."""
        f = self.command.frequency_hz
        keep = self.t >= min(skip_s, self.t[-1] / 2)
        t, a = self.t[keep], self.tail_angle[keep]
        k = np.floor((t - t[0]) * f).astype(int)
        swings = [np.ptp(a[k == i]) / 2 for i in range(k.max()) if np.count_nonzero(k == i) > 1]
        return float(np.mean(swings)) if swings else float(np.ptp(a) / 2)

    def turn(self, skip_s: float = SETTLE_S) -> tuple[float, float]:
        """(radius m, yaw rate rad/s) from a least-squares circle through the cycle means."""
        c = self.cycle_means(skip_s)[:, :2]
        if len(c) < 3:
            return float("nan"), float("nan")
        a = np.column_stack([2 * c, np.ones(len(c))])
        b = (c**2).sum(axis=1)
        (cx, cy, k), *_ = np.linalg.lstsq(a, b, rcond=None)
        radius = math.sqrt(max(k + cx * cx + cy * cy, 0.0))
        keep = self.t >= min(skip_s, self.t[-1] / 2)
        h = np.unwrap(self.heading[keep])
        rate = float((h[-1] - h[0]) / (self.t[keep][-1] - self.t[keep][0]))
        return radius, rate

    def to_dict(self) -> dict:
        return {
            "command": self.command.__dict__,
            "t": self.t.tolist(),
            "position_m": self.position.tolist(),
            "heading_rad": self.heading.tolist(),
            "tail_angle_rad": self.tail_angle.tolist(),
            "speed_m_s": self.speed_m_s(),
        }


def swim(
    command: Command,
    duration_s: float,
    *,
    fish_model: FishModel | None = None,
    progress: Callable[[float], None] | None = None,
    record_dt: float = 0.05,
) -> SwimTrace:
    """Swim with ``command`` for ``duration_s`` from rest at the model's depth."""
    import time

    if not record_dt <= duration_s <= 3600:
        raise ValidationError(
            f"duration = {duration_s:g} s: must be from {record_dt:g} s (one recorded sample) "
            "to 3600 s",
            parameter="duration",
            value=duration_s,
        )
    sim = FishSim(fish_model)
    sim.set_command(command)
    rows: list[tuple] = []
    every = max(1, round(record_dt / CONTROL_DT_S))
    count = [0]

    def rec(s: FishSim) -> None:
        count[0] += 1
        if count[0] % every == 0:
            rows.append(
                (
                    s.time,
                    *s.position(),
                    s.heading_rad(),
                    s.pitch_rad(),
                    s.tail_angle_rad(),
                    s.chamber_dp_pa(),
                )
            )
            if progress is not None:
                progress(s.time / duration_s)

    start = time.perf_counter()
    sim.advance(duration_s, rec)
    wall = time.perf_counter() - start
    a = np.array(rows)
    return SwimTrace(
        command, a[:, 0], a[:, 1:4], a[:, 4], a[:, 5], a[:, 6], a[:, 7], sim.fm.body_length_m, wall
    )


@dataclass(frozen=True)
class SwimEvaluation:
    """:func:`evaluate`'s figures (SI); ``to_dict`` adds the thesis' beside them."""

    duration_s: float
    settle_s: float
    speed_m_s: float
    turn_radius_m: float
    turn_radius_left_m: float
    turn_radius_right_m: float
    yaw_rate_left_rad_s: float
    yaw_rate_right_rad_s: float
    dive_speed_m_s: float
    climb_speed_m_s: float
    descent_speed_m_s: float
    body_length_m: float
    real_time_factor: float

    def to_dict(self) -> dict:
        out = dict(self.__dict__)
        out["speed_body_lengths_s"] = self.speed_m_s / self.body_length_m
        out["thesis"] = dict(THESIS)
        return out


def evaluate(
    duration_s: float = EVALUATE_DURATION_S,
    *,
    settle_s: float = EVALUATE_SETTLE_S,
    fish_model: FishModel | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> SwimEvaluation:
    """The 4.8 test set (module docstring), each case ``duration_s`` long, measured after
    ``settle_s`` (at most half of the run)."""
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValidationError(
            f"duration_s = {duration_s!r}: must be a positive number of seconds",
            parameter="duration_s",
            value=duration_s,
        )
    if not (math.isfinite(settle_s) and settle_s >= 0):
        raise ValidationError(
            f"settle_s = {settle_s!r}: must be a non-negative number of seconds",
            parameter="settle_s",
            value=settle_s,
        )
    settle_s = min(settle_s, duration_s / 2)  # what the traces' cycle means discard at most
    fm = fish_model if fish_model is not None else build_model()
    cases = {
        "straight": Command(3, "medium", 0, 0),
        "left": Command(3, "medium", 3, 0),
        "right": Command(3, "medium", -3, 0),
        "up": Command(3, "medium", 0, 3),
        "down": Command(3, "medium", 0, -3),
    }
    traces = {}
    sim_time = wall = 0.0
    for name, cmd in cases.items():
        cb = (lambda f, n=name: progress(n, f)) if progress is not None else None
        traces[name] = swim(cmd, duration_s, fish_model=fm, progress=cb)
        sim_time += duration_s
        wall += traces[name].wall_time_s
    r_left, w_left = traces["left"].turn(settle_s)
    r_right, w_right = traces["right"].turn(settle_s)
    up = traces["up"].vertical_speed_m_s(settle_s)
    down = traces["down"].vertical_speed_m_s(settle_s)
    return SwimEvaluation(
        duration_s=duration_s,
        settle_s=settle_s,
        speed_m_s=traces["straight"].speed_m_s(settle_s),
        turn_radius_m=(r_left + r_right) / 2,
        turn_radius_left_m=r_left,
        turn_radius_right_m=r_right,
        yaw_rate_left_rad_s=w_left,
        yaw_rate_right_rad_s=w_right,
        dive_speed_m_s=(abs(up) + abs(down)) / 2,
        climb_speed_m_s=up,
        descent_speed_m_s=down,
        body_length_m=fm.body_length_m,
        real_time_factor=sim_time / wall if wall > 0 else float("inf"),
    )
