"""A NatNet 3.x server on loopback UDP streaming the marker groups of a simulated arm.

``NatNetEmulator`` answers NAT_CONNECT on its command socket with NAT_SERVERINFO (registering
the sender as a unicast subscriber) and sends NAT_FRAMEOFDATA packets, laid out as
``fabkit.control.hw.mocap`` documents, either to its unicast subscribers or to a multicast
group. A unicast subscriber stays subscribed while it keeps talking: NAT_CONNECT or
NAT_KEEPALIVE at least every ``keepalive_timeout_s`` (:data:`KEEPALIVE_TIMEOUT_S`, 3 s);
after that silence the emulator stops streaming to it (counted in ``stats.expired``). A
keep-alive from an address that is not (or no longer) subscribed subscribes it again: that
convention, like the timeout, is ours (NatNet documents the message, not the server's
policy). Each frame carries one marker set per segment end (``S0`` .. ``Sn``, four plate markers
each), Motive's ``all`` marker set, one rigid body per group (pose of the plate) and the
labeled markers.

What it streams comes from a *source*: a callable ``source(dt) -> poses`` returning the
segment-end poses ``(n+1, 3)`` ``[x, y, theta]`` (m, rad) of the simulated arm after advancing
it by ``dt`` seconds; :func:`pcc_source` makes one from a curvature trajectory through the PCC
forward kinematics (``fabkit.control.pcc``), and the hardware-in-the-loop runner passes one
that steps the arm plant with the emulated Jrk positions.

Faults, all from one seeded ``numpy.random.Generator``: ``loss`` drops that fraction of frames
(their frame numbers are still used, so the client sees the gaps), ``occlusion`` hides that
fraction of markers (reported at the origin), ``noise_m`` adds Gaussian marker noise, and
``inject(data)`` sends raw bytes (malformed packets) to the subscribers.
"""

from __future__ import annotations

import logging
import math
import select
import socket
import struct
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from fabkit.errors import ValidationError

from ..pcc import forward_kinematics
from .mocap import (
    _LABELED,
    _RIGID,
    _SUFFIX,
    MAX_PACKET,
    NAT_CONNECT,
    NAT_FRAMEOFDATA,
    NAT_KEEPALIVE,
    NAT_SERVERINFO,
    ArmMarkers,
    FrameOfData,
    LabeledMarker,
    MalformedPacketError,
    RigidBody,
    encode_sender,
    fit_plate,
    packet,
    parse_packet,
)

__all__ = [
    "KEEPALIVE_TIMEOUT_S",
    "EmulatorStats",
    "NatNetEmulator",
    "encode_frame",
    "pcc_source",
]

log = logging.getLogger(__name__)

_I32 = struct.Struct("<i")
MARKER_SIZE_M = 0.0127  # 1/2 in reflective markers, a common OptiTrack size (illustrative)
POLL_S = 0.005  # select() period of the command thread
#: Silence (s) after which a unicast subscriber is dropped: three keep-alive periods of the
#: client (``mocap.KEEPALIVE_PERIOD_S``, 1 s), so one or two lost keep-alives do no harm.
KEEPALIVE_TIMEOUT_S = 3.0


def _sets_bytes(sets: dict[str, np.ndarray]) -> bytes:
    out = bytearray(_I32.pack(len(sets)))
    for name, markers in sets.items():
        markers = np.asarray(markers, "<f4").reshape(-1, 3)
        out += name.encode("utf-8") + b"\0" + _I32.pack(len(markers)) + markers.tobytes()
    return bytes(out)


def encode_frame(frame: FrameOfData) -> bytes:
    """The NAT_FRAMEOFDATA packet of ``frame`` (NatNet 3.x; inverse of ``parse_packet``)."""
    out = bytearray(_I32.pack(frame.number))
    out += _sets_bytes(frame.marker_sets)
    unlabeled = np.asarray(frame.unlabeled, "<f4").reshape(-1, 3)
    out += _I32.pack(len(unlabeled)) + unlabeled.tobytes()
    out += _I32.pack(len(frame.rigid_bodies))
    for rb in frame.rigid_bodies:
        out += _RIGID.pack(rb.id, *rb.position, *rb.orientation, rb.mean_error, rb.tracking_valid)
    out += _I32.pack(0)  # skeletons
    out += _I32.pack(len(frame.labeled_markers))
    for m in frame.labeled_markers:
        out += _LABELED.pack(m.id, *m.position, m.size, int(m.occluded), m.residual)
    out += _I32.pack(0) + _I32.pack(0)  # force plates, devices
    out += _SUFFIX.pack(
        frame.timecode,
        frame.timecode_sub,
        frame.timestamp,
        frame.stamp_exposure,
        frame.stamp_received,
        frame.stamp_transmit,
        frame.params,
        0,
    )
    return packet(NAT_FRAMEOFDATA, bytes(out))


def pcc_source(
    lengths: Sequence[float], q_of_t: Callable[[float], np.ndarray], base_angle: float = 0.0
) -> Callable[[float], np.ndarray]:
    """A source following the curvature trajectory ``q_of_t(t)`` (PCC forward kinematics)."""
    state = {"t": 0.0}

    def source(dt: float) -> np.ndarray:
        state["t"] += dt
        return forward_kinematics(np.asarray(q_of_t(state["t"]), float), lengths, base_angle)

    return source


@dataclass
class EmulatorStats:
    frames: int = 0
    sent: int = 0
    dropped: int = 0
    occluded_markers: int = 0
    injected: int = 0
    connects: int = 0
    keepalives: int = 0
    expired: int = 0


@dataclass
class NatNetEmulator:
    """NatNet server on ``127.0.0.1`` (see the module docstring); ``command_address`` is what
    clients connect to. ``multicast`` names a group to stream to at ``data_port``; otherwise
    frames go to every client that sent NAT_CONNECT or NAT_KEEPALIVE within the last
    ``keepalive_timeout_s`` (``None``: subscribers never expire). ``clock`` times it."""

    markers: ArmMarkers
    multicast: str | None = None
    data_port: int = 0
    loss: float = 0.0
    occlusion: float = 0.0
    noise_m: float = 0.0
    seed: int = 0
    natnet_version: tuple[int, int, int, int] = (3, 0, 0, 0)
    interface: str = "127.0.0.1"
    stats: EmulatorStats = field(default_factory=EmulatorStats)
    keepalive_timeout_s: float | None = KEEPALIVE_TIMEOUT_S
    clock: Callable[[], float] = time.monotonic

    def __post_init__(self) -> None:
        if self.keepalive_timeout_s is not None and not (
            isinstance(self.keepalive_timeout_s, int | float) and self.keepalive_timeout_s > 0
        ):
            raise ValidationError(
                f"natnet_emulator.keepalive_timeout_s = {self.keepalive_timeout_s!r}: must be "
                "> 0 (s) or None",
                parameter="natnet_emulator.keepalive_timeout_s",
                value=self.keepalive_timeout_s,
            )
        for name in ("loss", "occlusion"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 <= v < 1.0):
                raise ValidationError(
                    f"natnet_emulator.{name} = {v!r}: must be a fraction in [0, 1)",
                    parameter=f"natnet_emulator.{name}",
                    value=v,
                )
        if not (math.isfinite(self.noise_m) and self.noise_m >= 0):
            raise ValidationError(
                f"natnet_emulator.noise_m = {self.noise_m!r}: must be >= 0 (m)",
                parameter="natnet_emulator.noise_m",
                value=self.noise_m,
            )
        if self.multicast is not None and self.data_port <= 0:
            raise ValidationError(
                "natnet_emulator.data_port: a multicast stream needs the data port",
                parameter="natnet_emulator.data_port",
                value=self.data_port,
            )
        self._rng = np.random.default_rng(self.seed)
        self._lock = threading.Lock()
        # unicast destinations -> when last heard from (None: added by subscribe(), permanent)
        self._subscribers: dict[tuple[str, int], float | None] = {}
        self._number = 0
        self._t0 = time.perf_counter()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._command = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._command.bind((self.interface, 0))
        self._out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._out.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        if self.multicast is not None:
            self._out.setsockopt(
                socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(self.interface)
            )
            self._out.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            self._out.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)

    @property
    def command_address(self) -> tuple[str, int]:
        return self._command.getsockname()

    @property
    def frame_number(self) -> int:
        return self._number

    # ---- command socket ------------------------------------------------------------------
    def start(self) -> NatNetEmulator:
        """Serve NAT_CONNECT on the command socket from a background thread."""
        thread = threading.Thread(target=self._serve, name="natnet-command", daemon=True)
        self._threads.append(thread)
        thread.start()
        return self

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self._command], [], [], POLL_S)
                if not ready:
                    continue
                data, addr = self._command.recvfrom(MAX_PACKET)
            except OSError:
                return  # closed
            try:
                message, _content = parse_packet(data)
            except MalformedPacketError:
                continue
            if message == NAT_CONNECT:
                reply = packet(
                    NAT_SERVERINFO,
                    encode_sender("fabkit NatNet emulator", (3, 0, 0, 0), self.natnet_version),
                )
                with self._lock:
                    self.stats.connects += 1
                    self._heard(addr)
                self._command.sendto(reply, addr)
            elif message == NAT_KEEPALIVE:
                with self._lock:
                    self.stats.keepalives += 1
                    self._heard(addr)

    def _heard(self, addr: tuple[str, int]) -> None:
        """(Re)subscribe a unicast client that just spoke (call with the lock held)."""
        if self.multicast is None and self._subscribers.get(addr, 0.0) is not None:
            self._subscribers[addr] = self.clock()

    def subscribe(self, address: tuple[str, int]) -> None:
        """Add a unicast destination without the handshake (it never expires)."""
        with self._lock:
            self._subscribers[address] = None

    @property
    def subscribers(self) -> list[tuple[str, int]]:
        """The unicast destinations streamed to now (expired ones dropped)."""
        return self._destinations() if self.multicast is None else []

    def _destinations(self) -> list[tuple[str, int]]:
        if self.multicast is not None:
            return [(self.multicast, self.data_port)]
        with self._lock:
            if self.keepalive_timeout_s is not None:
                now = self.clock()
                for addr, heard in list(self._subscribers.items()):
                    if heard is not None and now - heard > self.keepalive_timeout_s:
                        del self._subscribers[addr]
                        self.stats.expired += 1
                        log.info("natnet emulator: %s:%d sent no keep-alive; dropped", *addr)
            return list(self._subscribers)

    # ---- frames --------------------------------------------------------------------------
    def make_frame(self, poses) -> FrameOfData:
        """The frame of data for segment-end poses ``(n+1, 3)``, with noise and occlusion."""
        mk = self.markers
        groups = mk.markers_at(poses)
        sets: dict[str, np.ndarray] = {}
        bodies, labeled = [], []
        plate = np.asarray(mk.plate, float)
        for g, name in enumerate(mk.names):
            pts = groups[name]
            if self.noise_m > 0:
                pts = pts + self._rng.normal(0.0, self.noise_m, pts.shape)
            hidden = self._rng.random(len(pts)) < self.occlusion if self.occlusion else None
            visible = pts.copy()
            if hidden is not None and hidden.any():
                visible[hidden] = 0.0
                self.stats.occluded_markers += int(hidden.sum())
            sets[name] = visible
            try:
                pose, resid = fit_plate(visible, plate)
                valid = True
            except ValueError:
                pose, resid, valid = np.zeros(3), 0.0, False
            centre = visible[visible.any(axis=1)].mean(axis=0) if valid else np.zeros(3)
            half = pose[2] / 2.0  # rotation about the arm's normal = Motive's +y
            bodies.append(
                RigidBody(
                    g + 1, tuple(centre), (0.0, math.sin(half), 0.0, math.cos(half)), resid, valid
                )
            )
            for k, p in enumerate(visible):
                occluded = bool(hidden is not None and hidden[k])
                labeled.append(
                    LabeledMarker(((g + 1) << 16) | (k + 1), tuple(p), MARKER_SIZE_M, occluded, 0.0)
                )
        sets["all"] = np.vstack([sets[name] for name in mk.names])
        self._number += 1
        now = time.perf_counter()
        return FrameOfData(
            number=self._number,
            marker_sets=sets,
            unlabeled=np.zeros((0, 3)),
            rigid_bodies=tuple(bodies),
            labeled_markers=tuple(labeled),
            timestamp=now - self._t0,
            stamp_exposure=time.perf_counter_ns(),
            stamp_received=time.perf_counter_ns(),
            stamp_transmit=time.perf_counter_ns(),
        )

    def publish(self, poses) -> bool:
        """Build and send one frame; ``False`` when the loss model dropped it."""
        frame = self.make_frame(poses)
        self.stats.frames += 1
        if self.loss and self._rng.random() < self.loss:
            self.stats.dropped += 1
            return False
        data = encode_frame(frame)
        for dest in self._destinations():
            try:
                self._out.sendto(data, dest)
            except OSError as exc:
                log.debug("natnet emulator: send to %s failed: %s", dest, exc)
        self.stats.sent += 1
        return True

    def inject(self, data: bytes) -> None:
        """Send raw bytes to the subscribers (malformed-packet tests)."""
        self.stats.injected += 1
        for dest in self._destinations():
            self._out.sendto(data, dest)

    # ---- streaming -----------------------------------------------------------------------
    def stream(self, source: Callable[[float], np.ndarray], rate_hz: float) -> None:
        """Call ``source(1 / rate_hz)`` and publish its poses every period, from a thread,
        on absolute deadlines (no drift) until ``stop()``."""
        if not (math.isfinite(rate_hz) and 0 < rate_hz <= 1000):
            raise ValidationError(
                f"natnet_emulator.rate_hz = {rate_hz!r}: must be in (0, 1000] Hz",
                parameter="natnet_emulator.rate_hz",
                value=rate_hz,
            )
        period = 1.0 / rate_hz

        def run() -> None:
            deadline = time.monotonic()
            while not self._stop.is_set():
                try:
                    self.publish(source(period))
                except Exception:  # a failing source ends the stream, loudly in the log
                    log.exception("natnet emulator: source failed; stream stopped")
                    return
                deadline += period
                delay = deadline - time.monotonic()
                if delay < -period:  # fell behind (a loaded machine): do not burst
                    deadline = time.monotonic()
                elif delay > 0 and self._stop.wait(delay):
                    return

        thread = threading.Thread(target=run, name="natnet-stream", daemon=True)
        self._threads.append(thread)
        thread.start()

    def stop(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=1.0)
        self._threads.clear()
        self._command.close()
        self._out.close()

    def __enter__(self) -> NatNetEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
