"""Hardware in the loop: the simulation's curvature controller on the rig's drivers (7.2.2.1).

The control station (the caller's thread) receives NatNet frames, estimates the configuration
from the marker groups (Algorithm 5.1, ``mocap``), runs ``ConfigurationController.outer_step``
(the cascaded curvature PI of Fig. 5-3, the same object the simulations use) and sends the
piston placements in ticks over the workstation link (``link``; or hands them over directly
with ``[link] enabled = false``). The motor station (a thread) passes them through the
``SafetyLayer`` and writes Set Target commands to the Jrk controllers, batched per serial line.
The Jrks' own position loops are the controller's inner loop.

In emulation (``EmulatedRig``) every device is replaced by one that speaks the real protocol:
``JrkEmulator`` on real pseudo-terminals and ``NatNetEmulator`` on loopback UDP, both attached
to one simulated arm: each mocap period the world reads the emulated Jrk feedback, converts it
to piston positions through the channel calibrations, advances the quasi-static pneumatic plant
(``sim.quasistatic``, whose inputs are piston positions) and publishes the marker groups of the
PCC forward kinematics (``pcc``).

Faults (``HilFaults``): motion-capture loss and occlusion, a serial port vanishing at a given
time (the safe state latches, the run stops and ``HilAborted`` carries the report), an
adversarial controller (its output replaced by NaN, infinities, huge and jumping values: the
safety layer must keep every written command within the limits), malformed packets injected
into the mocap stream, and jumps of the control clock (backward jumps are absorbed; a forward
jump looks like a stall and latches the safe state, which is the fail-safe reading).
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fabkit.errors import HardwareError, ValidationError

from ..controllers import (
    MAX_PISTON_SPEED_M_S,
    ConfigurationController,
    ConfigurationControllerParams,
    from_ticks,
    lambda_tuning,
    to_ticks,
)
from ..model_control import l2_error, sine_reference
from ..pcc import forward_kinematics
from .config import SIDES, ChannelConfig, RigConfig
from .emulator import JrkEmulator
from .jrk import (
    DEFAULT_DEVICE_NUMBER,
    TICKS_MAX,
    Calibration,
    Jrk,
    PortClosedError,
    PtyTransport,
    SerialTransport,
    encode_set_target,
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
from .mocap import ArmMarkers, ConfigurationEstimator, NatNetClient
from .natnet_emulator import NatNetEmulator
from .safety import ChannelLimits, SafetyConfig, SafetyLayer

__all__ = [
    "ArmSetup",
    "EmulatedRig",
    "HilAborted",
    "HilFaults",
    "HilReport",
    "JumpingClock",
    "MotorStation",
    "arm_setup",
    "calibrate",
    "default_channels",
    "probe",
    "run_hil",
]

log = logging.getLogger(__name__)

#: Reference frequency of the default sine reference (eq. 7.6), rad/s (the fig7-6 default).
REFERENCE_OMEGA = 1.0
#: Epoch added to link timestamps so that a backward clock jump cannot make them negative (s).
LINK_EPOCH_S = 3600.0
#: Frames a run waits for before it starts measuring (s): the NatNet handshake and first frame.
START_TIMEOUT_S = 2.0
#: Allowed skew (s) between reading the control clock and the real clock in the motor
#: station's independent rate check (two consecutive clock reads are microseconds apart).
CLOCK_SKEW_S = 1e-4


@dataclass(frozen=True)
class ArmSetup:
    """The arm as the rig sees it: the segment model of the quasi-static plant, lengths [m],
    stroke [m], the controller's static gain dq/du [rad/m] and time constant [s], and the
    largest safe piston excursion [m] from the analysis (strain/rupture limit, 3.5)."""

    segment: Any
    n: int
    lengths: tuple[float, ...]
    stroke_m: float
    static_gain: float
    time_constant_s: float
    safe_excursion_m: float
    source: str


#: Bisection steps for the safe excursion (the bracket shrinks to stroke / 2**40).
_BISECT_STEPS = 40


@functools.lru_cache(maxsize=8)
def _segment_physics(morphology: str):
    from fabkit.actuators import get_morphology
    from fabkit.analysis.characterize import characterize

    from ..sim.quasistatic import SegmentModel

    morph = get_morphology(morphology)
    actuator = morph.build(morph.params_class())
    segment = SegmentModel.from_actuator(actuator)
    limit = characterize(actuator)
    return segment, float(limit.angle_rad[-1]), limit.stopped


def arm_setup(config: RigConfig) -> ArmSetup:
    """Segment physics of ``config.arm`` (generated design -> sections -> plant), the static
    gain dq/du at the pre-load (central differences on the plant's equilibrium) and the safe
    excursion: the largest differential placement ``u`` about the pre-load whose equilibrium
    curvature stays within the bend at which ``analysis.characterize`` stops the fill (its
    rupture or strain limit, thesis 3.5), found by bisection."""
    from ..sim.quasistatic import QuasiStaticArmPlant

    segment, q_limit, stopped = _segment_physics(config.arm.morphology)
    plant = QuasiStaticArmPlant([segment])
    x0 = config.control.preload_fraction * plant.stroke_m

    def bend(u: float) -> float:
        return float(plant.equilibrium(np.array([[x0 + u, x0 - u]]))[0])

    du = 1e-5 * plant.stroke_m
    gain = (bend(du) - bend(-du)) / (2 * du)
    lo, hi = 0.0, min(x0, plant.stroke_m - x0)
    if abs(bend(hi)) > q_limit:
        for _ in range(_BISECT_STEPS):
            mid = (lo + hi) / 2.0
            lo, hi = (mid, hi) if abs(bend(mid)) <= q_limit else (lo, mid)
    tau = config.control.time_constant_s or plant.params.time_constant_s
    n = config.arm.segments
    return ArmSetup(
        segment,
        n,
        (segment.length_m,) * n,
        plant.stroke_m,
        gain,
        tau,
        lo,
        f"{segment.source}; analysis.characterize({config.arm.morphology}): {stopped} at "
        f"{q_limit:.3f} rad",
    )


def default_channels(config: RigConfig, setup: ArmSetup) -> tuple[ChannelConfig, ...]:
    """Two channels per segment on the first port, devices 11, 12, ... (the Jrk default
    number upward), limits ``pre-load -/+ safe excursion`` in ticks."""
    lo, hi = default_limits(config, setup)
    port = config.ports[0].name
    out = []
    for s in range(setup.n):
        for k, side in enumerate(SIDES):
            out.append(
                ChannelConfig(
                    f"s{s}{side[:3]}",
                    port,
                    DEFAULT_DEVICE_NUMBER + 2 * s + k,
                    s,
                    side,
                    lo=lo,
                    hi=hi,
                )
            )
    return tuple(out)


def default_limits(config: RigConfig, setup: ArmSetup) -> tuple[float, float]:
    """``pre-load -/+ safe excursion`` in ticks, within 0..1000."""
    pre = float(to_ticks(config.control.preload_fraction * setup.stroke_m, setup.stroke_m))
    d = float(to_ticks(setup.safe_excursion_m, setup.stroke_m))
    return max(0.0, round(pre - d, 1)), min(float(TICKS_MAX), round(pre + d, 1))


def controller_for(config: RigConfig, setup: ArmSetup, channels) -> ConfigurationController:
    """The cascaded PI with lambda-tuned gains (scalar gains: the mean calibrated gain)."""
    gain = (
        float(np.mean(config.control.static_gain_rad_per_m))
        if config.control.static_gain_rad_per_m is not None
        else setup.static_gain
    )
    kp, ki = lambda_tuning(gain, setup.time_constant_s, config.control.lambda_s)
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
    return ConfigurationController(setup.n, params)


class JumpingClock:
    """``base()`` plus offsets that switch on at given times since ``start`` (fault tests)."""

    def __init__(self, jumps=(), base: Callable[[], float] = time.monotonic) -> None:
        self.base, self.jumps = base, tuple(sorted(jumps))
        self.t0 = base()

    def __call__(self) -> float:
        now = self.base()
        elapsed = now - self.t0
        return now + sum(j for at, j in self.jumps if elapsed >= at)


@dataclass(frozen=True)
class HilFaults:
    mocap_loss: float = 0.0
    occlusion: float = 0.0
    vanish_at_s: float | None = None
    vanish_port: str | None = None
    adversarial: bool = False
    malformed_every: int = 0
    clock_jumps: tuple[tuple[float, float], ...] = ()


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


# --- the motor station ---------------------------------------------------------------------


class MotorStation:
    """Safety layer + Jrk drivers. ``apply(ticks, flags, now)`` filters and writes one
    command; ``idle(now)`` runs the watchdog and writes the safe-state output if latched."""

    def __init__(self, channels, transports: dict[str, Any], safety: SafetyLayer, clock):
        self.channels = tuple(channels)
        self.safety, self.clock = safety, clock
        self.transports = transports
        self.calibrations = [
            Calibration(c.name, c.target_at_min, c.target_at_max) for c in self.channels
        ]
        self.drivers = [Jrk(transports[c.port], c.device) for c in self.channels]
        self._lo = np.array([c.lo for c in self.channels])
        self._hi = np.array([c.hi for c in self.channels])
        self._rate = np.array([c.max_rate for c in self.channels])
        self.fault: str | None = None
        self.dead: set[str] = set()
        self.events: list[dict[str, Any]] = []
        self.write_times: dict[int, float] = {}
        self.writes = 0
        self.limits_exceeded = 0
        self._last_written: np.ndarray | None = None
        self._last_write_t: float | None = None
        self._state = safety.state
        self._timed_out_tripped = False
        self._t0 = time.perf_counter()

    def _note_state(self, now: float) -> None:
        if self.safety.state != self._state:
            self._state = self.safety.state
            self.events.append(
                {
                    "t_s": round(now - self._t0, 4),
                    "state": self._state,
                    "reason": self.safety.reason,
                }
            )

    def _write(self, ticks: np.ndarray, now: float, real: float) -> None:
        # the independent check of what reaches the wire, on the real (perf_counter) time taken
        # with the control clock, so a jumping control clock cannot hide a fast move
        over = (ticks < self._lo - 1e-9) | (ticks > self._hi + 1e-9)
        if self._last_written is not None and self._last_write_t is not None:
            dt = real - self._last_write_t
            allowed = self._rate * (dt + CLOCK_SKEW_S) + 1e-6
            over |= np.abs(ticks - self._last_written) > allowed
        self.limits_exceeded += int(np.count_nonzero(over))
        batches: dict[str, bytearray] = {}
        for ch, cal, drv, t in zip(
            self.channels, self.calibrations, self.drivers, ticks, strict=True
        ):
            target = cal.to_target(float(np.clip(t, cal.ticks_min, cal.ticks_max)))
            batches.setdefault(ch.port, bytearray()).extend(encode_set_target(target, drv.device))
        for port, data in batches.items():
            if port in self.dead:
                continue
            try:
                self.transports[port].write(bytes(data))
            except PortClosedError as exc:
                self.dead.add(port)
                self.fault = str(exc)
                self.safety.trip(f"serial port {port}: {exc}")
                self._note_state(now)
                log.error("motor station: %s", exc)
        self._last_written, self._last_write_t = ticks.copy(), real
        self.writes += 1

    def apply(self, ticks, flags: int, now: float) -> None:
        real = time.perf_counter()
        if flags & FLAG_FRESH:
            self.safety.measurement(now)
        if flags & FLAG_TIMED_OUT and not self._timed_out_tripped:
            self._timed_out_tripped = True
            self.safety.trip("motion capture: no good frame within the hold timeout")
        out = self.safety.filter(np.asarray(ticks, float), now)
        self._note_state(now)
        self._write(out, now, real)

    def idle(self, now: float) -> None:
        real = time.perf_counter()
        if self.safety.check(now) != "ok":
            self._note_state(now)
            self._write(self.safety.output(now), now, real)

    def estop(self, reason: str) -> None:
        self.safety.estop(reason)
        self._note_state(self.clock())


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


# --- the emulated rig ----------------------------------------------------------------------


class EmulatedRig:
    """Jrk emulators (one pty per port), the NatNet emulator and the simulated arm."""

    def __init__(
        self,
        config: RigConfig,
        setup: ArmSetup,
        channels,
        *,
        multicast,
        data_port,
        faults: HilFaults,
        seed: int,
    ) -> None:
        from ..sim.quasistatic import QuasiStaticArmPlant

        self.setup, self.channels = setup, tuple(channels)
        cal = [Calibration(c.name, c.target_at_min, c.target_at_max) for c in self.channels]
        self.calibrations = cal
        span = max(abs(c.target_at_max - c.target_at_min) for c in self.channels)
        slew = MAX_PISTON_SPEED_M_S / setup.stroke_m * span  # the piston's speed in Jrk units
        pre = config.control.preload_fraction * setup.stroke_m
        self.jrk: dict[str, JrkEmulator] = {}
        for port in {c.port for c in self.channels}:
            on_port = [(c, k) for c, k in zip(self.channels, cal, strict=True) if c.port == port]
            initial = (
                on_port[0][1].target_at_min
                + (on_port[0][1].target_at_max - on_port[0][1].target_at_min)
                * config.control.preload_fraction
            )
            self.jrk[port] = JrkEmulator(
                [c.device for c, _ in on_port], slew_rate=slew, initial_feedback=initial
            ).start()
        self.plant = QuasiStaticArmPlant([setup.segment] * setup.n)
        self._pistons = np.full((setup.n, 2), pre)
        self.markers = ArmMarkers(setup.lengths, names=config.mocap.marker_sets)
        self.natnet = NatNetEmulator(
            self.markers,
            multicast=multicast,
            data_port=data_port,
            loss=faults.mocap_loss,
            occlusion=faults.occlusion,
            seed=seed,
        ).start()
        self._malformed_every = faults.malformed_every
        self._index = [(c.segment, SIDES.index(c.side)) for c in self.channels]

    def port_path(self, name: str) -> str:
        return self.jrk[name].port

    def pistons(self) -> np.ndarray:
        """Piston positions (n, 2) [m] from the emulated Jrk feedback."""
        out = self._pistons
        for ch, cal, (s, k) in zip(self.channels, self.calibrations, self._index, strict=True):
            fb = self.jrk[ch.port].state(ch.device).feedback
            out[s, k] = from_ticks(cal.to_ticks(fb), self.setup.stroke_m)
        return np.clip(out, 0.0, self.plant.stroke_m)

    def source(self, dt: float) -> np.ndarray:
        self.plant.step(self.pistons(), dt)
        if self._malformed_every and self.natnet.frame_number % self._malformed_every == 0:
            self.natnet.inject(b"\x07\x00\xff\xff" + bytes(7))  # a truncated frame of data
        return forward_kinematics(self.plant.q, self.setup.lengths)

    def stream(self, rate_hz: float) -> None:
        self.natnet.stream(self.source, rate_hz)

    def close(self) -> None:
        self.natnet.stop()
        for emu in self.jrk.values():
            emu.stop()


# --- assembling a rig ------------------------------------------------------------------------


class _Rig:
    """Everything one run needs, emulated or real; a context manager that closes it all."""

    def __init__(
        self,
        config: RigConfig,
        *,
        emulate: bool,
        faults: HilFaults,
        seed: int,
        clock: Callable[[], float],
    ) -> None:
        self.config, self.clock = config, clock
        self.setup = arm_setup(config)
        self.channels = config.channels or default_channels(config, self.setup)
        self.world: EmulatedRig | None = None
        self.transports: dict[str, Any] = {}
        self.client: NatNetClient | None = None
        mc = config.mocap
        try:
            if emulate:
                self.client = NatNetClient(
                    multicast=mc.multicast,
                    data_port=0 if mc.multicast else mc.data_port,
                    version=mc.natnet_version,
                )
                data_port = self.client.data_address[1]
                self.world = EmulatedRig(
                    config,
                    self.setup,
                    self.channels,
                    multicast=mc.multicast,
                    data_port=data_port,
                    faults=faults,
                    seed=seed,
                )
                self.client.server = self.world.natnet.command_address
            else:
                self.client = NatNetClient(
                    server=(mc.server, mc.command_port),
                    multicast=mc.multicast,
                    data_port=mc.data_port,
                    version=mc.natnet_version,
                )
            for name in {c.port for c in self.channels}:
                port = config.port(name)
                if emulate:
                    path = self.world.port_path(name)
                    self.transports[name] = PtyTransport.open(path, timeout=port.timeout_s)
                elif port.emulated:
                    raise ValidationError(
                        f"ports.{name}.path = 'emulated' needs --emulate",
                        parameter=f"ports.{name}.path",
                        value=port.path,
                    )
                else:
                    self.transports[name] = SerialTransport(
                        port.path, baudrate=port.baudrate, timeout=port.timeout_s
                    )
        except BaseException:
            self.close()
            raise
        self.markers = ArmMarkers(
            self.setup.lengths, names=mc.marker_sets, hold_timeout_s=mc.hold_timeout_s
        )

    def safety(self, now: float) -> SafetyLayer:
        s = self.config.safety
        limits = tuple(ChannelLimits(c.name, c.lo, c.hi, c.max_rate, c.safe) for c in self.channels)
        cfg = SafetyConfig(limits, s.loop_timeout_s, s.measurement_timeout_s, s.stall_action)
        pre = float(
            to_ticks(
                self.config.control.preload_fraction * self.setup.stroke_m, self.setup.stroke_m
            )
        )
        initial = [min(max(pre, c.lo), c.hi) for c in self.channels]
        return SafetyLayer(cfg, now=now, initial=initial)

    def close(self) -> None:
        for t in self.transports.values():
            t.close()
        if self.client is not None:
            self.client.close()
        if self.world is not None:
            self.world.close()

    def __enter__(self) -> _Rig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _adversary(rng: np.random.Generator, n: int) -> np.ndarray:
    """What a broken controller might send: NaN, infinities, huge, negative, jumping values."""
    choices = np.array([np.nan, np.inf, -np.inf, 1e30, -1e30, -5000.0, 5000.0])
    out = rng.uniform(-2000.0, 3000.0, n)
    pick = rng.random(n) < 0.5
    out[pick] = rng.choice(choices, int(pick.sum()))
    return out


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
) -> HilReport:
    """Run the curvature controller on the rig for ``duration_s`` wall-clock seconds.

    Returns the report (module docstring; JSON-ready via ``to_dict()``); raises
    ``HilAborted`` (a ``HardwareError`` carrying the report) when a serial port vanished.
    """
    if controller != "curvature":
        raise ValidationError(
            f"controller = {controller!r}: the rig runs 'curvature' (the cascaded PI of 5.3.2)",
            parameter="--controller",
            value=controller,
        )
    if not (math.isfinite(duration_s) and 0 < duration_s <= 3600):
        raise ValidationError(
            f"duration = {duration_s!r} s: must be in (0, 3600]",
            parameter="--duration",
            value=duration_s,
        )
    faults = faults or HilFaults()
    clock = JumpingClock(faults.clock_jumps)
    with _Rig(config, emulate=emulate, faults=faults, seed=seed, clock=clock) as rig:
        return _run(rig, duration_s, faults, seed, omega)


def _run(rig: _Rig, duration_s: float, faults: HilFaults, seed: int, omega: float) -> HilReport:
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
                log_true.append(rig.world.plant.q.copy())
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
        "controller": "curvature",
        "duration_s": elapsed,
        "rate_hz": config.rate_hz,
        "loop_rate_hz": len(updates) / elapsed if elapsed > 0 else 0.0,
        "updates": len(updates),
        "fresh_updates": fresh,
        "held_updates": held,
        "latency_ms": _stats(latency),
        "jitter_ms": {
            "std": float(np.std(intervals) * 1e3) if intervals.size else float("nan"),
            "p99_abs_dev": float(np.percentile(np.abs(intervals - period), 99) * 1e3)
            if intervals.size
            else float("nan"),
        },
        "dropped_packets": int(dropped),
        "mocap": {
            "frames": mstats.frames,
            "lost": mstats.lost,
            "malformed": mstats.malformed,
            "out_of_order": mstats.out_of_order,
            "superseded": client.superseded,
            "timeouts": estimator.timeouts,
            "emulator_dropped": rig.world.natnet.stats.dropped if rig.world else None,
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
        "gains": {"kp": ctl.params.kp, "ki": ctl.params.ki, "static_gain": setup.static_gain},
    }
    report = HilReport(data)
    if station.fault is not None:
        raise HilAborted(
            f"hardware-in-the-loop run stopped at {log_t[-1] if log_t else 0:.2f} s: "
            f"{station.fault}; safe state '{safety.state}' latched",
            report,
        )
    return report


# --- probe and calibrate -------------------------------------------------------------------


def probe(config: RigConfig, *, emulate: bool = True, seed: int = 0) -> dict[str, Any]:
    """Read every channel's Jrk (feedback, target, error flags) and one mocap frame."""
    clock = time.monotonic
    with _Rig(config, emulate=emulate, faults=HilFaults(), seed=seed, clock=clock) as rig:
        channels = []
        for ch in rig.channels:
            drv = Jrk(rig.transports[ch.port], ch.device)
            cal = Calibration(ch.name, ch.target_at_min, ch.target_at_max)
            fb = drv.feedback()
            channels.append(
                {
                    "name": ch.name,
                    "port": ch.port,
                    "device": ch.device,
                    "segment": ch.segment,
                    "side": ch.side,
                    "feedback": fb,
                    "target": drv.target(),
                    "error_flags": drv.error_flags(),
                    "placement_ticks": round(cal.to_ticks(fb), 2),
                }
            )
        info = rig.client.connect(timeout=START_TIMEOUT_S)
        if rig.world is not None:
            rig.world.stream(config.rate_hz)
        frame = rig.client.receive(START_TIMEOUT_S)
        if frame is None:
            raise HardwareError(
                f"the NatNet server {info.name!r} sent no frame within {START_TIMEOUT_S:g} s"
            )
        est = ConfigurationEstimator(rig.markers, now=clock()).update(frame, clock())
        return {
            "rig": config.name,
            "emulated": rig.world is not None,
            "channels": channels,
            "mocap": {
                "server": info.name,
                "natnet_version": ".".join(map(str, info.natnet_version)),
                "frame": frame.number,
                "marker_sets": {k: len(v) for k, v in frame.marker_sets.items()},
                "rigid_bodies": len(frame.rigid_bodies),
                "q_rad": est.q.tolist(),
                "estimate_ok": bool(est.fresh),
                "problem": est.problem,
            },
        }


def calibrate(
    config: RigConfig,
    *,
    emulate: bool = True,
    levels: int = 5,
    settle_s: float = 1.0,
    seed: int = 0,
) -> dict[str, Any]:
    """Static gains per segment (7.2.2.2, Fig. 7-12): step the differential placement ``u``
    through ``levels`` values within the limits on every segment at once, let it settle, read
    the curvature from motion capture and fit ``q = g u + b`` by least squares. Also reports
    how closely each Jrk's feedback followed its target."""
    if isinstance(levels, bool) or not isinstance(levels, int) or not 2 <= levels <= 21:
        raise ValidationError(
            f"levels = {levels!r}: need 2..21", parameter="--levels", value=levels
        )
    if not (math.isfinite(settle_s) and 0 < settle_s <= 60):
        raise ValidationError(
            f"settle = {settle_s!r} s: must be in (0, 60]", parameter="--settle", value=settle_s
        )
    clock = time.monotonic
    with _Rig(config, emulate=emulate, faults=HilFaults(), seed=seed, clock=clock) as rig:
        setup = rig.setup
        rig.client.connect(timeout=START_TIMEOUT_S)
        if rig.world is not None:
            rig.world.stream(config.rate_hz)
        estimator = ConfigurationEstimator(rig.markers, now=clock())
        station = MotorStation(rig.channels, rig.transports, rig.safety(clock()), clock)
        pre = float(to_ticks(config.control.preload_fraction * setup.stroke_m, setup.stroke_m))
        room = min(min(pre - c.lo, c.hi - pre) for c in rig.channels)
        du = np.linspace(-0.8 * room, 0.8 * room, levels)  # ticks, inside the limits
        sign = np.array([1.0 if c.side == "agonist" else -1.0 for c in rig.channels])
        q_means, track = [], np.zeros(len(rig.channels))
        for u in du:
            command = pre + sign * u
            end = time.perf_counter() + settle_s
            samples = []
            while time.perf_counter() < end:
                frame = rig.client.receive(2.0 / config.rate_hz)
                est = estimator.update(frame, clock())
                station.apply(command, FLAG_FRESH if est.fresh else 0, clock())
                if station.fault is not None:
                    raise HardwareError(f"calibration stopped: {station.fault}")
                if est.fresh and end - time.perf_counter() < settle_s / 4:
                    samples.append(est.q)  # the last quarter: settled
            if not samples:
                raise HardwareError("calibration: no motion-capture frame while settling")
            q_means.append(np.mean(samples, axis=0))
            for i, (drv, cal) in enumerate(zip(station.drivers, station.calibrations, strict=True)):
                err = abs(cal.to_ticks(drv.feedback()) - float(station.safety.last_command[i]))
                track[i] = max(track[i], err)
        q = np.array(q_means)  # (levels, n)
        u_m = from_ticks(du, setup.stroke_m)
        design = np.column_stack([u_m, np.ones_like(u_m)])
        coef, *_ = np.linalg.lstsq(design, q, rcond=None)
        resid = q - design @ coef
        ss = np.sum((q - q.mean(axis=0)) ** 2, axis=0)
        r2 = 1.0 - np.sum(resid**2, axis=0) / np.where(ss > 0, ss, np.nan)
        return {
            "rig": config.name,
            "emulated": rig.world is not None,
            "levels_ticks": du.tolist(),
            "q_rad": q.tolist(),
            "static_gain_rad_per_m": coef[0].tolist(),
            "offset_rad": coef[1].tolist(),
            "r_squared": r2.tolist(),
            "model_gain_rad_per_m": setup.static_gain,
            "tracking_error_ticks": {
                c.name: float(e) for c, e in zip(rig.channels, track, strict=True)
            },
            "toml": "static_gain_rad_per_m = [" + ", ".join(f"{g:.4g}" for g in coef[0]) + "]",
        }
