"""SoFi's buoyancy control unit and depth controller (thesis 4.6, Fig. 4-3, 4-4; 4.10).

**Unit (4.6).** "Two mirroring volume control modules by means of two pistons ... symmetrically
oriented at the robot's centre of buoyancy"; each is a PQ12 micro linear actuator with
potentiometer feedback moving a piston in a watertight cylinder. A piston at stroke ``s`` changes
the displaced volume by ``A (s - S/2)`` (``A`` the bore area, ``S`` the stroke; mid stroke is the
neutral trim), i.e. the buoyancy by ``rho g A (s - S/2)`` at the module. Symmetric strokes change
depth at constant pitch; opposite strokes shift the buoyancy fore and aft and pitch the fish
(Fig. 4-4). The PQ12's own position loop is modelled as ``ds/dt = clip(k (s_cmd - s), +-v_max)``.

**Depth PID (4.10).** A PID on the depth read from the pressure sensor drives both pistons.
"The gains of the PID controller were estimated by averaging the results of two frequency
response tests [Astrom and Hagglund, 2004]": :func:`tune_depth_pid` runs two relay-feedback
experiments (Astrom and Hagglund's frequency-response test: a relay of amplitude ``h`` on the
depth error makes the loop oscillate at its ultimate period ``T_u``; with oscillation amplitude
``a`` the ultimate gain is ``K_u = 4 h / (pi a)``) on the simulated fish at two relay amplitudes,
applies the Ziegler-Nichols frequency-response rule ``K_p = 0.6 K_u``, ``T_i = T_u / 2``,
``T_d = T_u / 8`` (Ziegler and Nichols 1942; as tabulated by Astrom and Hagglund, *Advanced PID
Control*, 2006, 6.2) to each and averages the gains. :func:`step_test` commands depth steps,
moving to the next once the depth has stayed within 10 % of the step for 4 s (4.10), and reports
the 10 % settling time and the dive speed of each step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from fabkit.errors import ValidationError

#: Actuonix PQ12-63 (datasheet): 20 mm stroke, ~15 mm/s at no load.
PQ12_STROKE_M = 0.020
PQ12_SPEED_M_S = 0.015
#: Gain of the PQ12's internal position loop (1/s): full speed beyond 1.5 mm of error
#: (engineering estimate of the potentiometer controller).
PQ12_GAIN_PER_S = 10.0
#: Cylinder wall between the module's outer diameter and the piston bore (engineering choice).
BCU_WALL_M = 0.002
#: Step acceptance of 4.10: within 10 % of the step for 4 s.
SETTLE_FRACTION = 0.10
SETTLE_HOLD_S = 4.0
#: Relay amplitudes of the two frequency-response tests, as fractions of the half stroke.
RELAY_FRACTIONS = (0.5, 1.0)
#: Oscillation periods discarded before measuring (the relay's start-up transient).
RELAY_SKIP_PERIODS = 1
#: Derivative filter: the D term acts on the measured depth through ``T_d / N`` (N = 10, the
#: usual choice; Astrom and Hagglund 2006, 3.3).
DERIVATIVE_FILTER_N = 10.0


class DepthPlant(Protocol):
    """What the depth experiments need from a simulated fish (``swim.FishSim``)."""

    time: float

    def depth_m(self) -> float: ...

    def set_bcu(self, symmetric_m: float, asymmetric_m: float = 0.0) -> None: ...

    def advance(self, duration_s: float) -> None: ...

    def bcu_strokes(self) -> tuple[float, float]: ...


@dataclass
class BuoyancyUnit:
    """The two BCU modules' state: strokes (m) from mid stroke, aft and fore."""

    bore_area_m2: float
    stroke_m: float = PQ12_STROKE_M
    speed_m_s: float = PQ12_SPEED_M_S
    gain_per_s: float = PQ12_GAIN_PER_S
    position_m: np.ndarray = field(default_factory=lambda: np.zeros(2))
    command_m: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @staticmethod
    def from_assembly(fish) -> BuoyancyUnit:
        bore = fish.params.bcu_diameter * 1e-3 - 2 * BCU_WALL_M
        return BuoyancyUnit(bore_area_m2=math.pi * bore * bore / 4)

    def command(self, symmetric_m: float, asymmetric_m: float = 0.0) -> None:
        """Aft = sym - asym, fore = sym + asym (positive asym pitches the nose up), each
        clipped to the stroke."""
        half = self.stroke_m / 2
        self.command_m = np.clip(
            [symmetric_m - asymmetric_m, symmetric_m + asymmetric_m], -half, half
        )

    def step(self, dt: float) -> None:
        # minimum/maximum: np.clip's dispatch costs several times more on two values
        v, half = self.speed_m_s, self.stroke_m / 2
        rate = np.minimum(np.maximum(self.gain_per_s * (self.command_m - self.position_m), -v), v)
        self.position_m = np.minimum(np.maximum(self.position_m + rate * dt, -half), half)

    def volume_change_m3(self) -> np.ndarray:
        """Displaced volume change of the aft and fore modules."""
        return self.bore_area_m2 * self.position_m


@dataclass(frozen=True)
class PIDGains:
    kp: float  # m of piston per m of depth error
    ti_s: float
    td_s: float
    source: str = ""

    def to_dict(self) -> dict:
        return {"kp_m_per_m": self.kp, "ti_s": self.ti_s, "td_s": self.td_s, "source": self.source}


class DepthPID:
    """PID (ISA form, derivative on measurement with a first-order filter, conditional
    integration at saturation); output: symmetric piston stroke (m), positive = more buoyant."""

    def __init__(self, gains: PIDGains, limit_m: float) -> None:
        self.g, self.limit = gains, limit_m
        self.integral = 0.0
        self.d_state = None
        self.prev = None

    def update(self, depth_ref: float, depth: float, dt: float) -> float:
        g = self.g
        error = depth - depth_ref  # too deep -> positive -> more buoyancy
        if self.prev is None:
            self.prev, self.d_state = depth, 0.0
        tf = g.td_s / DERIVATIVE_FILTER_N
        raw = (depth - self.prev) / dt
        self.d_state += (raw - self.d_state) * dt / (tf + dt)
        self.prev = depth
        u = g.kp * (error + self.integral / g.ti_s + g.td_s * self.d_state)
        if abs(u) < self.limit or np.sign(u) != np.sign(error):
            self.integral += error * dt
        return float(np.clip(u, -self.limit, self.limit))


@dataclass(frozen=True)
class RelayResult:
    relay_m: float
    amplitude_m: float
    period_s: float
    ultimate_gain: float
    t: np.ndarray
    depth: np.ndarray


def relay_test(
    plant: DepthPlant, relay_m: float, depth_ref: float, *, duration_s: float, dt: float = 0.05
) -> RelayResult:
    """Relay feedback on the depth error (module docstring); returns ``K_u`` and ``T_u``."""
    ts, zs = [], []
    t0 = plant.time
    while plant.time - t0 < duration_s:
        z = plant.depth_m()
        plant.set_bcu(relay_m if z > depth_ref else -relay_m)
        plant.advance(dt)
        ts.append(plant.time - t0)
        zs.append(z)
    t, z = np.array(ts), np.array(zs)
    e = z - depth_ref
    up = np.nonzero((e[:-1] < 0) & (e[1:] >= 0))[0]
    if len(up) < RELAY_SKIP_PERIODS + 2:
        need = RELAY_SKIP_PERIODS + 2
        so_far = (
            f"; at the {np.mean(np.diff(t[up])):.3g} s period seen, about "
            f"{t[up[0]] + need * np.mean(np.diff(t[up])):.0f} s"
            if len(up) >= 2
            else ""
        )
        raise ValidationError(
            f"duration_s = {duration_s:g} s: the relay test saw {len(up)} oscillation periods, "
            f"needs {need} (the first {RELAY_SKIP_PERIODS} settle){so_far}; run it longer",
            parameter="duration_s",
            value=duration_s,
        )
    up = up[RELAY_SKIP_PERIODS:]
    period = float(np.mean(np.diff(t[up])))
    seg = slice(up[0], up[-1] + 1)
    amp = float((z[seg].max() - z[seg].min()) / 2)
    return RelayResult(relay_m, amp, period, 4 * relay_m / (math.pi * amp), t, z)


def ziegler_nichols(ku: float, tu: float) -> PIDGains:
    """Ziegler-Nichols frequency-response PID: 0.6 K_u, T_u / 2, T_u / 8."""
    return PIDGains(0.6 * ku, 0.5 * tu, 0.125 * tu, "Ziegler-Nichols frequency response")


def tune_depth_pid(
    plant_factory, depth_ref: float, *, duration_s: float = 120.0
) -> tuple[PIDGains, list[RelayResult]]:
    """Two relay tests (:data:`RELAY_FRACTIONS` of the half stroke) on fresh plants, ZN gains
    from each, averaged (4.10)."""
    results, gains = [], []
    for frac in RELAY_FRACTIONS:
        plant = plant_factory()
        half = plant.bcu.stroke_m / 2
        r = relay_test(plant, frac * half, depth_ref, duration_s=duration_s)
        results.append(r)
        gains.append(ziegler_nichols(r.ultimate_gain, r.period_s))
    avg = PIDGains(
        float(np.mean([g.kp for g in gains])),
        float(np.mean([g.ti_s for g in gains])),
        float(np.mean([g.td_s for g in gains])),
        "Ziegler-Nichols on two relay frequency-response tests, averaged (thesis 4.10)",
    )
    return avg, results


@dataclass(frozen=True)
class StepTrace:
    t: np.ndarray
    depth: np.ndarray
    setpoint: np.ndarray
    strokes: np.ndarray  # (n, 2) aft, fore (m from mid stroke)
    steps: list[dict]
    gains: PIDGains

    def to_dict(self) -> dict:
        return {"gains": self.gains.to_dict(), "steps": self.steps}


def step_test(
    plant: DepthPlant,
    gains: PIDGains,
    setpoints: list[float],
    *,
    dt: float = 0.05,
    max_step_s: float = 90.0,
) -> StepTrace:
    """Depth steps with the 4.10 acceptance (module docstring)."""
    pid = DepthPID(gains, plant.bcu.stroke_m / 2)
    ts, zs, refs, strokes, steps = [], [], [], [], []
    t_start = plant.time
    for ref in setpoints:
        z0, t0 = plant.depth_m(), plant.time
        size = abs(ref - z0)
        band = max(SETTLE_FRACTION * size, 1e-3)
        inside_since, settled_at = None, None
        while plant.time - t0 < max_step_s:
            z = plant.depth_m()
            plant.set_bcu(pid.update(ref, z, dt))
            plant.advance(dt)
            ts.append(plant.time - t_start)
            zs.append(z)
            refs.append(ref)
            strokes.append(plant.bcu_strokes())
            if abs(z - ref) <= band:
                if inside_since is None:
                    inside_since = plant.time
                if plant.time - inside_since >= SETTLE_HOLD_S:
                    settled_at = inside_since
                    break
            else:
                inside_since = None
        seg = np.array(zs[len(zs) - round((plant.time - t0) / dt) :])
        lo, hi = z0 + 0.1 * (ref - z0), z0 + 0.9 * (ref - z0)
        tt = np.arange(len(seg)) * dt
        i10 = np.argmax((seg - lo) * np.sign(ref - z0) >= 0) if size > 0 else 0
        i90 = np.argmax((seg - hi) * np.sign(ref - z0) >= 0) if size > 0 else 0
        speed = abs(hi - lo) / max(tt[i90] - tt[i10], dt) if i90 > i10 else float("nan")
        steps.append(
            {
                "from_m": z0,
                "to_m": ref,
                "settled": settled_at is not None,
                "settling_time_s": (settled_at - t0) if settled_at is not None else None,
                "dive_speed_m_s": speed,
            }
        )
    return StepTrace(np.array(ts), np.array(zs), np.array(refs), np.array(strokes), steps, gains)


def depth_experiment(
    setpoints: list[float],
    *,
    baseline_m: float = 2.0,
    relay_duration_s: float = 120.0,
    gains: PIDGains | None = None,
    fish_model=None,
) -> tuple[StepTrace, list[RelayResult]]:
    """Tune the PID on two relay tests at ``baseline_m`` (unless ``gains`` are given) and run
    the depth steps from there (what ``fabkit fish depth`` runs)."""
    from fabkit.control.fish.model import build_model
    from fabkit.control.fish.swim import FishSim

    if not setpoints:
        raise ValidationError("need at least one depth step", parameter="steps")
    for z in setpoints:
        if not 0.0 < z < 50.0:
            raise ValidationError(
                f"steps: depth {z:g} m must lie between 0 and 50 m", parameter="steps", value=z
            )
    fm = fish_model if fish_model is not None else build_model(depth_m=baseline_m)
    relays: list[RelayResult] = []
    if gains is None:
        gains, relays = tune_depth_pid(lambda: FishSim(fm), baseline_m, duration_s=relay_duration_s)
    plant = FishSim(fm)
    return step_test(plant, gains, list(setpoints)), relays
