"""Hardware in the loop: the simulation's curvature controller on the rig's drivers (7.2.2.1).

The control station (the caller's thread) receives NatNet frames (``mocap``), estimates the
configuration from the marker groups (Algorithm 5.1, ``mocap_frames``), runs
``ConfigurationController.outer_step`` (the cascaded curvature PI of Fig. 5-3, the same object
the simulations use) and sends the piston placements in ticks over the workstation link
(``link``; or hands them over directly with ``[link] enabled = false``). The motor station (a
thread) passes them through the ``SafetyLayer`` and writes Set Target commands to the Jrk
controllers, batched per serial line. The Jrks' own position loops are the controller's inner
loop.

The rig it drives (emulated or real: ``Rig``, ``EmulatedRig``), the ``MotorStation`` and the
bench tools ``probe`` and ``calibrate`` live in ``hil_tools``; their names are re-exported here.

Faults (``HilFaults``): motion-capture loss and occlusion, a serial port vanishing at a given
time (the safe state latches, the run stops and ``HilAborted`` carries the report), an
adversarial controller (its output replaced by NaN, infinities, huge and jumping values: the
safety layer must keep every written command within the limits), malformed packets injected
into the mocap stream, and jumps of the control clock (backward jumps are absorbed; a forward
jump looks like a stall and latches the safe state, which is the fail-safe reading).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fabkit.errors import HardwareError, ValidationError

from ..controllers import (
    ConfigurationController,
    ConfigurationControllerParams,
    from_ticks,
    lambda_tuning,
    to_ticks,
)
from ..model_control import l2_error, sine_reference
from .config import SIDES, RigConfig
from .hil_tools import (
    CLOCK_SKEW_S,
    START_TIMEOUT_S,
    ArmSetup,
    EmulatedRig,
    HilFaults,
    MotorStation,
    Rig,
    arm_setup,
    calibrate,
    default_channels,
    default_limits,
    probe,
    resolve_channels,
)
from .link import (
    FLAG_FRESH,
    FLAG_HELD,
    FLAG_TIMED_OUT,
    KIND_COMMAND,
    KIND_ESTOP,
    LinkReceiver,
    LinkSender,
)
from .mocap_frames import ConfigurationEstimator

__all__ = [
    "CLOCK_SKEW_S",
    "START_TIMEOUT_S",
    "ArmSetup",
    "EmulatedRig",
    "HilAborted",
    "HilFaults",
    "HilReport",
    "JumpingClock",
    "MotorStation",
    "arm_setup",
    "calibrate",
    "controller_for",
    "default_channels",
    "default_limits",
    "probe",
    "resolve_channels",
    "run_hil",
    "segment_gains",
]

#: Reference frequency of the default sine reference (eq. 7.6), rad/s (the fig7-6 default).
REFERENCE_OMEGA = 1.0
#: Epoch added to link timestamps so that a backward clock jump cannot make them negative (s).
LINK_EPOCH_S = 3600.0
#: A loop whose intervals are this many periods off at the 99th percentile was stalled by the
#: machine (another process held the cores: 40 ms at 50 Hz), not merely slow: a slow loop is
#: steady. The report's ``jitter_ms.stalled`` says so, and timing figures from such a run are
#: the machine's, not the controller's. Our choice, from the test machine (2 shared cores).
STALL_PERIODS = 2.0


def segment_gains(config: RigConfig, setup: ArmSetup) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment PI gains ``(kp, ki)``, each ``(n,)``: lambda tuning on each segment's own
    static gain (``[control] static_gain_rad_per_m``, from ``fabkit hw calibrate``; unset: the
    model's gain on every segment) with the plant time constant."""
    calibrated = config.control.static_gain_rad_per_m
    gains = (
        np.full(setup.n, setup.static_gain) if calibrated is None else np.asarray(calibrated, float)
    )
    tuned = [lambda_tuning(float(g), setup.time_constant_s, config.control.lambda_s) for g in gains]
    kp, ki = np.array(tuned).T
    return kp, ki


def controller_for(config: RigConfig, setup: ArmSetup, channels) -> ConfigurationController:
    """The cascaded PI with lambda-tuned gains, one pair per segment (:func:`segment_gains`);
    the params carry their means (for the record; the controller uses the arrays)."""
    kp_seg, ki_seg = segment_gains(config, setup)
    kp, ki = float(np.mean(kp_seg)), float(np.mean(ki_seg))
    pre = config.control.preload_fraction * setup.stroke_m
    room = min(pre, setup.stroke_m - pre)
    lo = float(from_ticks(max(c.lo for c in channels), setup.stroke_m))
    hi = float(from_ticks(min(c.hi for c in channels), setup.stroke_m))
    limit = max(min(room, hi - pre, pre - lo), 0.0)
    params = ConfigurationControllerParams(
        kp=kp,
        ki=ki,
        outer_rate_hz=config.rate_hz,
        inner_rate_hz=config.rate_hz * 10,
        stroke_m=setup.stroke_m,
        preload_fraction=config.control.preload_fraction,
        displacement_limit_m=limit,
    )
    return ConfigurationController(setup.n, params, kp=kp_seg, ki=ki_seg)


class JumpingClock:
    """``base()`` plus offsets that switch on at given times after :meth:`start` (fault
    tests); before ``start`` (rig set-up, whose duration depends on the machine's load) it
    reads ``base()`` unchanged, so a jump always lands inside the control loop."""

    def __init__(self, jumps=(), base: Callable[[], float] = time.monotonic) -> None:
        self.base, self.jumps = base, tuple(sorted(jumps))
        self.t0: float | None = None

    def start(self) -> None:
        """Count the jump times from now (the start of the control loop)."""
        self.t0 = self.base()

    def __call__(self) -> float:
        now = self.base()
        if self.t0 is None:
            return now
        elapsed = now - self.t0
        return now + sum(j for at, j in self.jumps if elapsed >= at)


class HilAborted(HardwareError):
    """The run stopped on a hardware fault after latching the safe state; ``report`` holds
    what was measured until then."""

    def __init__(self, message: str, report: HilReport) -> None:
        super().__init__(message, hint="the actuators hold their last safe placement")
        self.report = report


@dataclass(frozen=True)
class HilReport:
    data: dict[str, Any]

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    def to_dict(self) -> dict[str, Any]:
        return dict(self.data)


def _serve_link(station: MotorStation, receiver: LinkReceiver, period: float, stop) -> None:
    """The motor workstation's loop: commands from the link, watchdog in between."""
    while not stop.is_set() and station.fault is None:
        msg = receiver.receive(period / 2)
        now = station.clock()
        if msg is None:
            station.idle(now)
        elif msg.kind == KIND_COMMAND:
            station.apply(msg.values, msg.flags, now)
            station.write_times[msg.seq] = time.perf_counter()
        elif msg.kind == KIND_ESTOP:
            station.estop("emergency stop over the link")


def _adversary(rng: np.random.Generator, n: int) -> np.ndarray:
    """What a broken controller might send: NaN, infinities, huge, negative, jumping values."""
    choices = np.array([np.nan, np.inf, -np.inf, 1e30, -1e30, -5000.0, 5000.0])
    out = rng.uniform(-2000.0, 3000.0, n)
    pick = rng.random(n) < 0.5
    out[pick] = rng.choice(choices, int(pick.sum()))
    return out


def _jitter(intervals: np.ndarray, period: float) -> dict[str, Any]:
    """The loop intervals' spread (ms) and whether the machine stalled the loop
    (:data:`STALL_PERIODS`)."""
    if not intervals.size:
        return {"std": float("nan"), "p99_abs_dev": float("nan"), "stalled": False}
    p99 = float(np.percentile(np.abs(intervals - period), 99))
    return {
        "std": float(np.std(intervals) * 1e3),
        "p99_abs_dev": p99 * 1e3,
        "stalled": p99 >= STALL_PERIODS * period,
    }


def _stats(values, scale: float = 1e3) -> dict[str, float | int]:
    v = np.asarray(values, float) * scale
    if v.size == 0:
        return {"samples": 0, "median": float("nan"), "p99": float("nan"), "max": float("nan")}
    return {
        "samples": int(v.size),
        "median": float(np.median(v)),
        "p99": float(np.percentile(v, 99)),
        "max": float(v.max()),
    }


def run_hil(
    config: RigConfig,
    *,
    duration_s: float = 10.0,
    emulate: bool = True,
    controller: str = "curvature",
    faults: HilFaults | None = None,
    seed: int = 0,
    omega: float = REFERENCE_OMEGA,
    plant: str | None = None,
) -> HilReport:
    """Run the curvature controller on the rig for ``duration_s`` wall-clock seconds.

    ``plant`` picks the emulated arm (``"quasistatic"`` or ``"mujoco"``, ``arm_plants``;
    default ``[rig] plant``). Returns the report (module docstring; JSON-ready via
    ``to_dict()``); raises ``HilAborted`` (a ``HardwareError`` carrying the report) when a
    serial port vanished.
    """
    if controller != "curvature":
        raise ValidationError(
            f"controller = {controller!r}: the rig runs 'curvature' (the cascaded PI of 5.3.2)",
            parameter="controller",
            value=controller,
        )
    if not (math.isfinite(duration_s) and 0 < duration_s <= 3600):
        raise ValidationError(
            f"duration_s = {duration_s!r}: must be in (0, 3600] s",
            parameter="duration_s",
            value=duration_s,
        )
    faults = faults or HilFaults()
    clock = JumpingClock(faults.clock_jumps)
    kw = {"faults": faults, "seed": seed, "clock": clock, "plant": plant}
    with Rig(config, emulate=emulate, **kw) as rig:
        return _run(rig, duration_s, faults, seed, omega)


def _run(rig: Rig, duration_s: float, faults: HilFaults, seed: int, omega: float) -> HilReport:
    config, clock, setup = rig.config, rig.clock, rig.setup
    period = 1.0 / config.rate_hz
    client = rig.client
    client.connect(timeout=START_TIMEOUT_S)
    if rig.world is not None:
        rig.world.stream(config.rate_hz)
    estimator = ConfigurationEstimator(rig.markers, now=clock())
    safety = rig.safety(clock())
    station = MotorStation(rig.channels, rig.transports, safety, clock)
    ctl = controller_for(config, setup, rig.channels)
    index = [(c.segment, SIDES.index(c.side)) for c in rig.channels]
    rows, cols = np.array([i for i, _ in index]), np.array([k for _, k in index])
    ref = sine_reference(setup.n, omega)
    rng = np.random.default_rng(seed)
    stop = threading.Event()
    sender = receiver = thread = None
    t0_clock = clock()
    if config.link.enabled:
        receiver = LinkReceiver((config.link.host, config.link.port), config.link.max_age_s, clock)
        sender = LinkSender(
            receiver.address, clock_ns=lambda: int((clock() - t0_clock + LINK_EPOCH_S) * 1e9)
        )
        thread = threading.Thread(
            target=_serve_link,
            args=(station, receiver, period, stop),
            name="motor-station",
            daemon=True,
        )
        thread.start()
    arrivals: dict[int, float] = {}
    updates: list[float] = []
    log_t, log_ref, log_q, log_true = [], [], [], []
    fresh = held = seq = 0
    vanished = False
    clock.start()  # fault times count from the start of the loop, like vanish_at_s
    start = time.perf_counter()
    expected: float | None = None
    try:
        while station.fault is None:
            now_p = time.perf_counter()
            t_rel = now_p - start
            if t_rel >= duration_s:
                break
            if faults.vanish_at_s is not None and not vanished and t_rel >= faults.vanish_at_s:
                vanished = True
                if rig.world is not None:
                    rig.world.jrk[faults.vanish_port or rig.channels[0].port].vanish()
            wait = 2 * period if expected is None else expected + period / 2 - now_p
            frame = client.receive(max(wait, 0.0))
            arrival = time.perf_counter()
            expected = arrival + period if frame is not None else (expected or arrival) + period
            now = clock()
            est = estimator.update(frame, now)
            q_ref = ref(arrival - start)[0]
            setpoints = ctl.outer_step(q_ref, est.q)
            ticks = np.asarray(to_ticks(setpoints[rows, cols], setup.stroke_m), float)
            if faults.adversarial:
                ticks = _adversary(rng, ticks.size)
            flags = (FLAG_FRESH if est.fresh else 0) | (FLAG_HELD if est.held else 0)
            flags |= FLAG_TIMED_OUT if est.timed_out else 0
            if sender is not None:
                seq = sender.send(KIND_COMMAND, ticks.tolist(), flags).seq
            else:
                seq += 1
                station.apply(ticks, flags, now)
                station.write_times[seq] = time.perf_counter()
            if frame is not None:
                arrivals[seq] = arrival
            fresh += bool(est.fresh)
            held += bool(est.held)
            updates.append(arrival)
            log_t.append(arrival - start)
            log_ref.append(q_ref.copy())
            log_q.append(est.q.copy())
            if rig.world is not None:
                log_true.append(rig.world.truth(est.frame_number))  # the estimate's frame
            if sender is None:
                station.idle(clock())
    finally:
        stop.set()
        if thread is not None:
            thread.join(timeout=2.0)
        elapsed = time.perf_counter() - start
        if sender is not None:
            sender.close()
    latency = [station.write_times[s] - a for s, a in arrivals.items() if s in station.write_times]
    intervals = np.diff(updates)
    mstats = client.stats
    link_stats = receiver.stats if receiver is not None else None
    if receiver is not None:
        receiver.close()
    q_arr = np.array(log_q) if log_q else np.zeros((0, setup.n))
    ref_arr = np.array(log_ref) if log_ref else np.zeros((0, setup.n))
    dropped = mstats.lost + mstats.malformed + mstats.out_of_order
    if link_stats is not None:
        dropped += link_stats.dropped + link_stats.lost
    data: dict[str, Any] = {
        "rig": config.name,
        "emulated": rig.world is not None,
        "plant": rig.world.plant.describe() if rig.world is not None else None,
        "controller": "curvature",
        "duration_s": elapsed,
        "rate_hz": config.rate_hz,
        "loop_rate_hz": len(updates) / elapsed if elapsed > 0 else 0.0,
        "updates": len(updates),
        "fresh_updates": fresh,
        "held_updates": held,
        "latency_ms": _stats(latency),
        "jitter_ms": _jitter(intervals, period),
        "dropped_packets": int(dropped),
        "mocap": {
            "frames": mstats.frames,
            "lost": mstats.lost,
            "malformed": mstats.malformed,
            "out_of_order": mstats.out_of_order,
            "superseded": client.superseded,
            "timeouts": estimator.timeouts,
            "keepalives": mstats.keepalives,
            "emulator_dropped": rig.world.natnet.stats.dropped if rig.world else None,
            "emulator_expired": rig.world.natnet.stats.expired if rig.world else None,
        },
        "link": None
        if link_stats is None
        else {**vars(link_stats), "sent": sender.sent if sender else 0},
        "limit_violations": safety.limit_violations,
        "limits_exceeded": station.limits_exceeded,
        "safety": {
            "nonfinite": safety.nonfinite,
            "clipped": safety.clipped,
            "rate_limited": safety.rate_limited,
            "trips": safety.trips,
            "final_state": safety.state,
            "reason": safety.reason,
        },
        "safe_state_events": station.events,
        "clock_jumps": safety.clock_jumps + (link_stats.clock_jumps if link_stats else 0),
        "serial_writes": station.writes,
        "tracking": {
            "l2_rad": l2_error(np.array(log_t), ref_arr, q_arr) if len(log_t) > 1 else None,
            "final_error_rad": float(np.max(np.abs(q_arr[-1] - ref_arr[-1]))) if log_q else None,
            "estimate_error_rad": float(np.max(np.abs(np.array(log_true) - q_arr)))
            if log_true
            else None,
        },
        "fault": station.fault,
        "gains": {
            "kp": ctl.kp.tolist(),
            "ki": ctl.ki.tolist(),
            "static_gain": setup.static_gain,
            "calibrated": config.control.static_gain_rad_per_m is not None,
        },
        "limits_ticks": {c.name: [c.lo, c.hi] for c in rig.channels},
    }
    report = HilReport(data)
    if station.fault is not None:
        raise HilAborted(
            f"hardware-in-the-loop run stopped at {log_t[-1] if log_t else 0:.2f} s: "
            f"{station.fault}; safe state '{safety.state}' latched",
            report,
        )
    return report
