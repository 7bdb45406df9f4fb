"""Motion capture: NatNet 3.x packets and the UDP client that receives them (3.6.9, 7.2.2.1).

The thesis rig's OptiTrack system streams the marker groups with NaturalPoint's NatNet protocol
over UDP; this module decodes its packets into ``FrameOfData`` and receives them, unicast or
multicast. Turning the marker groups of a frame into the arm's configuration (Algorithm 5.1,
with hold and timeout) is ``mocap_frames``; its names are re-exported here.

Bitstream (NatNet 3.0/3.1; NatNet SDK ``PacketClient.cpp``, little-endian): every packet starts
with ``uint16 message id, uint16 payload bytes``. NAT_FRAMEOFDATA (7) is

    int32 frame number
    int32 marker sets; each: name (NUL-terminated), int32 markers, markers x float32[3]
    int32 unlabeled markers (deprecated); each float32[3]
    int32 rigid bodies; each: int32 id, float32[3] position, float32[4] quaternion (qx qy qz
        qw), float32 mean marker error, int16 params (bit 0: tracking valid)
    int32 skeletons; each: int32 id, int32 rigid bodies, rigid bodies as above
    int32 labeled markers; each: int32 id, float32[3], float32 size, int16 params (bit 0:
        occluded), float32 residual
    int32 force plates, then int32 devices; each: int32 id, int32 channels; each channel:
        int32 samples, samples x float32
    uint32 timecode, uint32 timecode sub-frame, float64 timestamp [s], uint64 mid-exposure,
        data-received and transmit stamps [host clock ticks], int16 params, int32 end tag (0)

NAT_CONNECT (0) and NAT_SERVERINFO (1) carry ``sSender``: a 256-byte NUL-padded application
name, uint8[4] application version and uint8[4] NatNet version. Only NatNet 3.x is supported:
4.x adds per-section byte counts and 2.x lays rigid bodies out differently, so a server that
answers with another major version is refused with ``UnsupportedVersionError``.

Transport: multicast (Motive's default: group 239.255.42.99, data port 1511) or unicast, where
the server streams to the address that sent NAT_CONNECT to its command port (1510), so the
client's command socket is also its data socket. A unicast client must tell the server it is
still there: NatNet 3.x unicast clients send NAT_KEEPALIVE (10, no payload, no reply) to the
command port, and the server stops streaming to a client it no longer hears from. The client
sends one every ``keepalive_period_s`` (:data:`KEEPALIVE_PERIOD_S`, 1 s) from ``receive``,
which the control loop calls every frame, so no thread is needed.
"""

from __future__ import annotations

import logging
import math
import select
import socket
import struct
import time
from dataclasses import dataclass, field

import numpy as np

from fabkit.errors import HardwareError, ValidationError

from .mocap_frames import (
    HOLD_TIMEOUT_S,
    LENGTH_TOL,
    MIN_MARKERS,
    RESIDUAL_TOL_M,
    ArmMarkers,
    ConfigurationEstimator,
    Estimate,
    arm_to_mocap,
    fit_plate,
    fit_plates,
    mocap_to_arm,
)

__all__ = [
    "DEFAULT_COMMAND_PORT",
    "DEFAULT_DATA_PORT",
    "DEFAULT_MULTICAST_GROUP",
    "HOLD_TIMEOUT_S",
    "KEEPALIVE_PERIOD_S",
    "LENGTH_TOL",
    "MIN_MARKERS",
    "NAT_CONNECT",
    "NAT_FRAMEOFDATA",
    "NAT_KEEPALIVE",
    "NAT_SERVERINFO",
    "RESIDUAL_TOL_M",
    "SUPPORTED_VERSION",
    "ArmMarkers",
    "ClientStats",
    "ConfigurationEstimator",
    "Estimate",
    "FrameOfData",
    "LabeledMarker",
    "MalformedPacketError",
    "NatNetClient",
    "RigidBody",
    "ServerInfo",
    "UnsupportedVersionError",
    "arm_to_mocap",
    "encode_sender",
    "fit_plate",
    "fit_plates",
    "mocap_to_arm",
    "parse_packet",
    "parse_sender",
]

log = logging.getLogger(__name__)

# NatNet message ids (NatNetTypes.h).
NAT_CONNECT = 0
NAT_SERVERINFO = 1
NAT_FRAMEOFDATA = 7
NAT_KEEPALIVE = 10
#: Period of the unicast keep-alives (s). NatNet defines the message, not its period; 1 s is
#: our choice: a few messages within any server timeout of seconds, negligible traffic.
KEEPALIVE_PERIOD_S = 1.0
DEFAULT_COMMAND_PORT = 1510  # Motive's default command port
DEFAULT_DATA_PORT = 1511  # Motive's default data port
DEFAULT_MULTICAST_GROUP = "239.255.42.99"  # Motive's default multicast group
SUPPORTED_VERSION = (3, 0)  # the NatNet bitstream this module parses (3.0 and 3.1 are equal)
MAX_NAME = 256  # NatNet MAX_NAMELENGTH
MAX_PACKET = 65507  # the largest UDP payload over IPv4
HEADER = struct.Struct("<HH")
SENDER = struct.Struct(f"<{MAX_NAME}s4B4B")

_I32 = struct.Struct("<i")
_RIGID = struct.Struct("<i3f4ffh")  # 38 bytes
_LABELED = struct.Struct("<i3ffhf")  # 26 bytes
_SUFFIX = struct.Struct("<IIdQQQhi")  # timecode .. end tag: 46 bytes


class MalformedPacketError(HardwareError):
    """A NatNet packet was truncated, had the wrong size or impossible contents."""


class UnsupportedVersionError(HardwareError):
    """The server speaks a NatNet version this client does not parse."""


@dataclass(frozen=True)
class RigidBody:
    id: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]  # qx, qy, qz, qw
    mean_error: float
    tracking_valid: bool


@dataclass(frozen=True)
class LabeledMarker:
    id: int
    position: tuple[float, float, float]
    size: float
    occluded: bool
    residual: float


@dataclass(frozen=True, eq=False)
class FrameOfData:
    """One NAT_FRAMEOFDATA packet (NatNet 3.x); marker coordinates in metres."""

    number: int
    marker_sets: dict[str, np.ndarray]
    unlabeled: np.ndarray
    rigid_bodies: tuple[RigidBody, ...]
    labeled_markers: tuple[LabeledMarker, ...]
    timecode: int = 0
    timecode_sub: int = 0
    timestamp: float = 0.0
    stamp_exposure: int = 0
    stamp_received: int = 0
    stamp_transmit: int = 0
    params: int = 0


@dataclass(frozen=True)
class ServerInfo:
    """``sSender``: application name and versions (of NAT_CONNECT and NAT_SERVERINFO)."""

    name: str
    app_version: tuple[int, int, int, int]
    natnet_version: tuple[int, int, int, int]


class _Reader:
    """Bounds-checked cursor over a payload; every overrun is a ``MalformedPacketError``."""

    def __init__(self, data: bytes | memoryview) -> None:
        self.data = memoryview(data)
        self.pos = 0

    def remaining(self) -> int:
        return len(self.data) - self.pos

    def unpack(self, st: struct.Struct) -> tuple:
        if self.remaining() < st.size:
            raise MalformedPacketError(
                f"natnet packet truncated at byte {self.pos}: need {st.size}, "
                f"have {self.remaining()}"
            )
        out = st.unpack_from(self.data, self.pos)
        self.pos += st.size
        return out

    def count(self, what: str, item_size: int) -> int:
        (n,) = self.unpack(_I32)
        if n < 0 or n * item_size > self.remaining():
            raise MalformedPacketError(
                f"natnet packet: {what} count {n} does not fit the {self.remaining()} bytes left"
            )
        return n

    def floats(self, n: int) -> np.ndarray:
        size = 4 * n
        if self.remaining() < size:
            raise MalformedPacketError(f"natnet packet truncated at byte {self.pos}")
        raw = np.frombuffer(self.data, dtype="<f4", count=n, offset=self.pos)
        # a signalling NaN (a corrupt packet) stays NaN: mocap_frames treats it as not seen
        with np.errstate(invalid="ignore"):
            out = raw.astype(float)
        self.pos += size
        return out

    def name(self) -> str:
        window = bytes(self.data[self.pos : self.pos + MAX_NAME])
        end = window.find(b"\0")
        if end < 0:
            raise MalformedPacketError(
                f"natnet packet: name at byte {self.pos} is not NUL-terminated within "
                f"{MAX_NAME} bytes"
            )
        try:
            text = window[:end].decode("utf-8")
        except UnicodeDecodeError as exc:
            raise MalformedPacketError(f"natnet packet: name is not UTF-8 ({exc})") from exc
        self.pos += end + 1
        return text


def _rigid_body(r: _Reader) -> RigidBody:
    rid, x, y, z, qx, qy, qz, qw, err, params = r.unpack(_RIGID)
    return RigidBody(rid, (x, y, z), (qx, qy, qz, qw), err, bool(params & 0x01))


def _skip_channels(r: _Reader, what: str) -> None:
    for _ in range(r.count(what, 8)):
        r.unpack(_I32)  # id
        for _ in range(r.count(f"{what} channel", 4)):
            r.floats(r.count(f"{what} sample", 4))


def _parse_frame(payload: memoryview) -> FrameOfData:
    r = _Reader(payload)
    (number,) = r.unpack(_I32)
    sets: dict[str, np.ndarray] = {}
    for _ in range(r.count("marker set", 5)):
        name = r.name()
        k = r.count(f"marker set {name!r} marker", 12)
        if name in sets:
            raise MalformedPacketError(f"natnet packet: marker set {name!r} appears twice")
        sets[name] = r.floats(3 * k).reshape(k, 3)
    n_unlabeled = r.count("unlabeled marker", 12)
    unlabeled = r.floats(3 * n_unlabeled).reshape(n_unlabeled, 3)
    bodies = [_rigid_body(r) for _ in range(r.count("rigid body", _RIGID.size))]
    for _ in range(r.count("skeleton", 8)):
        r.unpack(_I32)
        bodies.extend(_rigid_body(r) for _ in range(r.count("skeleton bone", _RIGID.size)))
    labeled = []
    for _ in range(r.count("labeled marker", _LABELED.size)):
        mid, x, y, z, size, params, residual = r.unpack(_LABELED)
        labeled.append(LabeledMarker(mid, (x, y, z), size, bool(params & 0x01), residual))
    _skip_channels(r, "force plate")
    _skip_channels(r, "device")
    tc, tc_sub, stamp, exposure, received, transmit, params, _eod = r.unpack(_SUFFIX)
    if r.remaining():
        raise MalformedPacketError(
            f"natnet packet: {r.remaining()} bytes after the end of the frame of data"
        )
    return FrameOfData(
        number,
        sets,
        unlabeled,
        tuple(bodies),
        tuple(labeled),
        tc,
        tc_sub,
        stamp,
        exposure,
        received,
        transmit,
        params,
    )


def encode_sender(
    name: str, app_version=(1, 0, 0, 0), natnet_version=(*SUPPORTED_VERSION, 0, 0)
) -> bytes:
    """The ``sSender`` block of NAT_CONNECT / NAT_SERVERINFO."""
    raw = name.encode("utf-8")[: MAX_NAME - 1]
    return SENDER.pack(raw, *app_version, *natnet_version)


def parse_sender(payload: bytes | memoryview) -> ServerInfo:
    """Decode ``sSender`` (later fields of a 3.x server description are ignored)."""
    if len(payload) < SENDER.size:
        raise MalformedPacketError(
            f"natnet server info: {len(payload)} bytes, need at least {SENDER.size}"
        )
    fields = SENDER.unpack_from(payload, 0)
    name = fields[0].split(b"\0", 1)[0].decode("utf-8", errors="replace")
    return ServerInfo(name, tuple(fields[1:5]), tuple(fields[5:9]))


def parse_packet(data: bytes | memoryview) -> tuple[int, FrameOfData | ServerInfo | bytes]:
    """``(message id, content)`` of one NatNet 3.x packet.

    Frames of data become ``FrameOfData``, server info / connect packets ``ServerInfo``; other
    messages are returned as raw payload bytes. Any inconsistency (a payload size that does not
    match, a count that cannot fit, a truncated field, trailing bytes) raises
    ``MalformedPacketError``.
    """
    view = memoryview(data)
    if len(view) < HEADER.size:
        raise MalformedPacketError(f"natnet packet of {len(view)} bytes has no header")
    message, size = HEADER.unpack_from(view, 0)
    payload = view[HEADER.size :]
    if size != len(payload):
        raise MalformedPacketError(
            f"natnet packet (message {message}) says {size} payload bytes, carries {len(payload)}"
        )
    if message == NAT_FRAMEOFDATA:
        return message, _parse_frame(payload)
    if message in (NAT_CONNECT, NAT_SERVERINFO):
        return message, parse_sender(payload)
    return message, bytes(payload)


def packet(message: int, payload: bytes) -> bytes:
    """Header + payload."""
    if len(payload) > MAX_PACKET - HEADER.size:
        raise ValidationError(
            f"natnet payload of {len(payload)} bytes exceeds a UDP datagram",
            parameter="natnet.payload",
            value=len(payload),
        )
    return HEADER.pack(message, len(payload)) + payload


# --- the UDP client ----------------------------------------------------------------------------


@dataclass
class ClientStats:
    """Counters of one client: packets, frames, malformed packets, frames lost (gaps in the
    frame numbers), stale or repeated frames, other messages, keep-alives sent."""

    packets: int = 0
    frames: int = 0
    malformed: int = 0
    lost: int = 0
    out_of_order: int = 0
    other: int = 0
    keepalives: int = 0


@dataclass
class NatNetClient:
    """Receives NatNet 3.x frames of data over UDP.

    ``multicast=None`` is unicast: ``connect()`` sends NAT_CONNECT from the command socket to
    ``server`` and the frames come back to it. With a multicast group the data socket binds
    ``data_port`` and joins the group on ``interface``. ``connect()`` checks the server's NatNet
    version (raising ``UnsupportedVersionError``); ``receive(timeout)`` returns the newest
    frame that arrived (older ones waiting in the socket are counted as superseded, not lost)
    and, once connected over unicast, sends NAT_KEEPALIVE every ``keepalive_period_s``
    (``None``: never; multicast needs none).
    """

    server: tuple[str, int] = ("127.0.0.1", DEFAULT_COMMAND_PORT)
    multicast: str | None = None
    data_port: int = DEFAULT_DATA_PORT
    interface: str = "127.0.0.1"
    version: tuple[int, int] = SUPPORTED_VERSION
    stats: ClientStats = field(default_factory=ClientStats)
    keepalive_period_s: float | None = KEEPALIVE_PERIOD_S

    def __post_init__(self) -> None:
        if tuple(self.version[:1]) != SUPPORTED_VERSION[:1]:
            raise ValidationError(
                f"mocap.natnet_version = {'.'.join(map(str, self.version))}: only NatNet "
                f"{SUPPORTED_VERSION[0]}.x is supported",
                parameter="mocap.natnet_version",
                value=self.version,
            )
        if self.keepalive_period_s is not None and not self.keepalive_period_s > 0:
            raise ValidationError(
                f"mocap.keepalive_period_s = {self.keepalive_period_s!r}: must be > 0 (s)",
                parameter="mocap.keepalive_period_s",
                value=self.keepalive_period_s,
            )
        self.server_info: ServerInfo | None = None
        self._last_keepalive = -math.inf
        self._last_number: int | None = None
        self.superseded = 0
        self._command = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._command.bind((self.interface, 0))
        self._command.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        if self.multicast is None:
            self._data = self._command
        else:
            self._data = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._data.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._data.bind(("", self.data_port))
            group = socket.inet_aton(self.multicast) + socket.inet_aton(self.interface)
            try:
                self._data.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, group)
            except OSError as exc:
                self.close()
                raise HardwareError(
                    f"cannot join multicast group {self.multicast} on {self.interface}: {exc}"
                ) from exc

    @property
    def address(self) -> tuple[str, int]:
        """Where unicast frames must be sent (the command socket)."""
        return self._command.getsockname()

    @property
    def data_address(self) -> tuple[str, int]:
        """Where the data socket is bound (its port is what a multicast server sends to)."""
        return self._data.getsockname()

    def fileno(self) -> int:
        return self._data.fileno()

    def connect(self, timeout: float = 1.0, name: str = "fabkit") -> ServerInfo:
        """NAT_CONNECT -> NAT_SERVERINFO; refuses a server of another NatNet major version."""
        self._command.sendto(packet(NAT_CONNECT, encode_sender(name)), self.server)
        ready, _, _ = select.select([self._command], [], [], timeout)
        while ready:
            data, _ = self._command.recvfrom(MAX_PACKET)
            try:
                message, content = parse_packet(data)
            except MalformedPacketError:
                self.stats.malformed += 1
                message, content = -1, None
            if message == NAT_SERVERINFO and isinstance(content, ServerInfo):
                major = content.natnet_version[0]
                if major != SUPPORTED_VERSION[0]:
                    raise UnsupportedVersionError(
                        f"natnet server {content.name!r} speaks NatNet "
                        f"{'.'.join(map(str, content.natnet_version))}; this client parses "
                        f"{SUPPORTED_VERSION[0]}.x only",
                        hint="set Motive's streaming bitstream version to 3.x",
                    )
                self.server_info = content
                self._last_keepalive = time.monotonic()  # the connect says we are here
                return content
            ready, _, _ = select.select([self._command], [], [], timeout)
        raise HardwareError(
            f"no NatNet server answered at {self.server[0]}:{self.server[1]} within {timeout:g} s",
            hint="check Motive's streaming settings (command port, interface)",
        )

    def _accept(self, data: bytes) -> FrameOfData | None:
        self.stats.packets += 1
        try:
            message, content = parse_packet(data)
        except MalformedPacketError as exc:
            self.stats.malformed += 1
            log.debug("mocap: %s", exc)
            return None
        if message != NAT_FRAMEOFDATA or not isinstance(content, FrameOfData):
            self.stats.other += 1
            return None
        last = self._last_number
        if last is not None and content.number <= last:
            self.stats.out_of_order += 1
            return None
        if last is not None:
            self.stats.lost += content.number - last - 1
        self._last_number = content.number
        self.stats.frames += 1
        return content

    def keep_alive(self) -> None:
        """Send NAT_KEEPALIVE to the server's command port (unicast liveness)."""
        try:
            self._command.sendto(packet(NAT_KEEPALIVE, b""), self.server)
        except OSError as exc:
            raise HardwareError(
                f"motion-capture keep-alive to {self.server[0]}:{self.server[1]} failed: {exc}"
            ) from exc
        self._last_keepalive = time.monotonic()
        self.stats.keepalives += 1

    def _keep_alive_due(self) -> None:
        if (
            self.multicast is None
            and self.keepalive_period_s is not None
            and self.server_info is not None
            and time.monotonic() - self._last_keepalive >= self.keepalive_period_s
        ):
            self.keep_alive()

    def receive(self, timeout: float) -> FrameOfData | None:
        """Wait up to ``timeout`` s for frames; the newest valid one, or ``None``. Sends the
        unicast keep-alive when it is due."""
        self._keep_alive_due()
        newest = None
        deadline = time.monotonic() + max(timeout, 0.0)
        while True:
            wait = 0.0 if newest is not None else max(deadline - time.monotonic(), 0.0)
            ready, _, _ = select.select([self._data], [], [], wait)
            if not ready:
                return newest
            try:
                data = self._data.recv(MAX_PACKET)
            except OSError as exc:
                raise HardwareError(f"motion-capture socket failed: {exc}") from exc
            frame = self._accept(data)
            if frame is not None:
                if newest is not None:
                    self.superseded += 1
                newest = frame

    def close(self) -> None:
        for sock in {id(self._command): self._command, id(self._data): self._data}.values():
            sock.close()

    def __enter__(self) -> NatNetClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
