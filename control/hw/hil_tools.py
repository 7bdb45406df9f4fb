"""The rig a hardware-in-the-loop run drives, assembled, and the bench tools on it (7.2.2).

``Rig`` assembles everything one session needs, emulated or real: the arm's segment physics and
safe excursion (``rig_setup.arm_setup``), the channels and their limits (``"auto"`` limits
derived by ``rig_setup.resolve_channels``), the NatNet client, the serial transports and the
``MotorStation`` (safety layer + Jrk drivers, batched per serial line). In emulation
(``EmulatedRig``) every device is replaced by one that speaks the real protocol:
``JrkEmulator`` on real pseudo-terminals and ``NatNetEmulator`` on loopback UDP, both attached
to one simulated arm (``arm_plants``: the quasi-static pneumatic plant or the MuJoCo chain
driven through the actuation map 7.9, chosen by ``[rig] plant`` or ``plant=``): each mocap
period the world reads the emulated Jrk feedback, converts it to piston positions through the
channel calibrations, advances the arm and publishes the marker groups of its segment-end
poses. The bench tools use the rig outside the control loop:
``probe`` reads every Jrk and one mocap frame, ``calibrate`` measures the static gains of
Fig. 7-12. The closed-loop run itself is ``hil.run_hil``, which imports this module.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fabkit.errors import HardwareError, ValidationError

from ..controllers import MAX_PISTON_SPEED_M_S, from_ticks, to_ticks
from .arm_plants import make_arm
from .config import SIDES, RigConfig
from .emulator import JrkEmulator
from .jrk import (
    Calibration,
    Jrk,
    PortClosedError,
    PtyTransport,
    SerialTransport,
    encode_set_target,
)
from .link import FLAG_FRESH, FLAG_TIMED_OUT
from .mocap import NatNetClient
from .mocap_frames import ArmMarkers, ConfigurationEstimator
from .natnet_emulator import NatNetEmulator
from .rig_setup import ArmSetup, arm_setup, default_channels, default_limits, resolve_channels
from .safety import ChannelLimits, SafetyConfig, SafetyLayer

__all__ = [
    "CLOCK_SKEW_S",
    "START_TIMEOUT_S",
    "ArmSetup",
    "EmulatedRig",
    "HilFaults",
    "MotorStation",
    "Rig",
    "arm_setup",
    "calibrate",
    "default_channels",
    "default_limits",
    "probe",
    "resolve_channels",
]

log = logging.getLogger(__name__)

#: Frames a run waits for before it starts measuring (s): the NatNet handshake and first frame.
START_TIMEOUT_S = 2.0
#: Allowed skew (s) between reading the control clock and the real clock in the motor
#: station's independent rate check (two consecutive clock reads are microseconds apart).
CLOCK_SKEW_S = 1e-4
#: Frames of true curvature the emulated rig remembers (5 s at 50 Hz; the control loop reads
#: the one behind its current estimate, at most the hold timeout old).
TRUTH_FRAMES = 256


@dataclass(frozen=True)
class HilFaults:
    mocap_loss: float = 0.0
    occlusion: float = 0.0
    vanish_at_s: float | None = None
    vanish_port: str | None = None
    adversarial: bool = False
    malformed_every: int = 0
    clock_jumps: tuple[tuple[float, float], ...] = ()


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
        plant: str | None = None,
    ) -> None:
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
        self.plant = make_arm(plant or config.plant, setup, config.control.preload_fraction)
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
        # the true curvature behind each published frame, by frame number (a ring, written by
        # the stream thread, read by the control loop: single list-slot stores are atomic)
        self._truth: list[tuple[int, np.ndarray] | None] = [None] * TRUTH_FRAMES
        self._index = [(c.segment, SIDES.index(c.side)) for c in self.channels]

    def port_path(self, name: str) -> str:
        return self.jrk[name].port

    def pistons(self) -> np.ndarray:
        """Piston positions (n, 2) [m] from the emulated Jrk feedback."""
        out = self._pistons
        for ch, cal, (s, k) in zip(self.channels, self.calibrations, self._index, strict=True):
            fb = self.jrk[ch.port].state(ch.device).feedback
            out[s, k] = from_ticks(cal.to_ticks(fb), self.setup.stroke_m)
        return np.clip(out, 0.0, self.setup.stroke_m)

    def truth(self, frame_number: int) -> np.ndarray:
        """The arm's true curvature when frame ``frame_number`` was made (the current one if
        that frame is unknown or too old)."""
        entry = self._truth[frame_number % TRUTH_FRAMES]
        if entry is not None and entry[0] == frame_number:
            return entry[1]
        return np.array(self.plant.q, float)

    def source(self, dt: float) -> np.ndarray:
        poses = self.plant.step(self.pistons(), dt)
        number = self.natnet.frame_number + 1  # the frame these poses are about to become
        self._truth[number % TRUTH_FRAMES] = (number, np.array(self.plant.q, float))
        if self._malformed_every and self.natnet.frame_number % self._malformed_every == 0:
            self.natnet.inject(b"\x07\x00\xff\xff" + bytes(7))  # a truncated frame of data
        return poses

    def stream(self, rate_hz: float) -> None:
        self.natnet.stream(self.source, rate_hz)

    def close(self) -> None:
        self.natnet.stop()
        for emu in self.jrk.values():
            emu.stop()


# --- assembling a rig ------------------------------------------------------------------------


class Rig:
    """Everything one run needs, emulated or real; a context manager that closes it all."""

    def __init__(
        self,
        config: RigConfig,
        *,
        emulate: bool,
        faults: HilFaults,
        seed: int,
        clock: Callable[[], float],
        plant: str | None = None,
    ) -> None:
        self.config, self.clock = config, clock
        self.setup = arm_setup(config)
        self.channels = resolve_channels(config, self.setup)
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
                    plant=plant,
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

    def __enter__(self) -> Rig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --- probe and calibrate -------------------------------------------------------------------


def probe(
    config: RigConfig, *, emulate: bool = True, seed: int = 0, plant: str | None = None
) -> dict[str, Any]:
    """Read every channel's Jrk (feedback, target, error flags) and one mocap frame."""
    clock = time.monotonic
    kw = {"faults": HilFaults(), "seed": seed, "clock": clock, "plant": plant}
    with Rig(config, emulate=emulate, **kw) as rig:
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
            "plant": rig.world.plant.name if rig.world is not None else None,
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


#: A segment counts as settled when its curvature moves by less than this fraction of the
#: stepped range between the two halves of the last quarter of the settle time.
SETTLED_FRACTION = 0.02
#: A fitted gain more than this factor off the model's is reported (a rig with bad readings).
GAIN_MISMATCH = 2.0


def calibrate(
    config: RigConfig,
    *,
    emulate: bool = True,
    levels: int = 5,
    settle_s: float = 1.0,
    seed: int = 0,
    plant: str | None = None,
) -> dict[str, Any]:
    """Static gains per segment (7.2.2.2, Fig. 7-12): step the differential placement ``u``
    through ``levels`` values within the limits on every segment at once, let it settle, read
    the curvature from motion capture and fit ``q = g u + b`` by least squares. Also reports
    how closely each Jrk's feedback followed its target."""
    if isinstance(levels, bool) or not isinstance(levels, int) or not 2 <= levels <= 21:
        raise ValidationError(
            f"levels = {levels!r}: must be a whole number from 2 to 21",
            parameter="levels",
            value=levels,
        )
    if not (math.isfinite(settle_s) and 0 < settle_s <= 60):
        raise ValidationError(
            f"settle_s = {settle_s!r}: must be in (0, 60] s", parameter="settle_s", value=settle_s
        )
    clock = time.monotonic
    kw = {"faults": HilFaults(), "seed": seed, "clock": clock, "plant": plant}
    with Rig(config, emulate=emulate, **kw) as rig:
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
        drift = 0.0  # per segment, once read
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
            half = len(samples) // 2
            if half:  # still moving: the two halves of the settled quarter differ
                late = np.abs(np.mean(samples[half:], axis=0) - np.mean(samples[:half], axis=0))
                drift = np.maximum(drift, late)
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
        span = np.abs(coef[0]) * float(np.ptp(u_m))  # the curvature range the steps covered
        warnings = [
            f"segment {i}: still moving when read ({d:.3g} rad within the last quarter of the "
            f"settle time, {d / s_:.0%} of the range stepped): a longer --settle is needed"
            for i, (d, s_) in enumerate(zip(np.broadcast_to(drift, span.shape), span, strict=True))
            if d > SETTLED_FRACTION * s_
        ]
        warnings += [
            f"segment {i}: gain {g:.4g} rad/m is {g / setup.static_gain:.2g}x the model's "
            f"{setup.static_gain:.4g} rad/m; check the readings before using it"
            for i, g in enumerate(coef[0])
            if not 1 / GAIN_MISMATCH <= g / setup.static_gain <= GAIN_MISMATCH
        ]
        return {
            "warnings": warnings,
            "rig": config.name,
            "emulated": rig.world is not None,
            "plant": rig.world.plant.name if rig.world is not None else None,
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
