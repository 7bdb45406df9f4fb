"""The workstation link: versioned binary UDP messages between the two PCs of the rig (7.2.2.1).

"The first workstation acquires in real-time data from the motion capture system, evaluates the
control action, and communicates it to the second workstation via User Datagram Protocol
(UDP) ... The second workstation receives the messages and interfaces with the motor control
boards" (thesis 7.2.2.1). This module is that message format and its two ends.

Wire format (network byte order, ``struct``)::

    2s   magic b"FK"
    B    version (LINK_VERSION)
    B    kind (1 command: piston placements in ticks, 2 heartbeat, 3 emergency stop)
    I    sequence number (wraps at 2**32; compared in serial-number arithmetic, RFC 1982)
    Q    sender timestamp [ns] on the sender's monotonic clock
    H    flags (bit 0 fresh measurement, bit 1 held estimate, bit 2 measurement timed out)
    H    value count
    f*   values (float32; placements in ticks for a command)
    I    CRC-32 of everything before it

The receiver drops and counts: malformed messages (size, magic, CRC), other versions, repeated
or out-of-order sequence numbers (older than the newest accepted one) and stale messages, whose
one-way age exceeds ``max_age_s``. The age is measured without synchronised clocks: the
smallest ``receive time - sender timestamp`` seen so far estimates the clock offset plus the
minimum delay, and a message's age is how much later than that it arrived. A sender clock jump
(its timestamps going backwards while the sequence advances) or ``REBASE_COUNT`` consecutive
stale messages agreeing on a new offset (a receiver clock jump, not a queue) re-baseline the
offset and are counted in ``clock_jumps``. Gaps in the sequence numbers count as ``lost``.
"""

from __future__ import annotations

import logging
import math
import select
import socket
import struct
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from fabkit.errors import HardwareError, ValidationError

__all__ = [
    "FLAG_FRESH",
    "FLAG_HELD",
    "FLAG_TIMED_OUT",
    "KIND_COMMAND",
    "KIND_ESTOP",
    "KIND_HEARTBEAT",
    "LINK_VERSION",
    "LinkReceiver",
    "LinkSender",
    "LinkStats",
    "MalformedMessageError",
    "Message",
    "decode_message",
    "encode_message",
]

log = logging.getLogger(__name__)

MAGIC = b"FK"
LINK_VERSION = 1
KIND_COMMAND, KIND_HEARTBEAT, KIND_ESTOP = 1, 2, 3
KINDS = (KIND_COMMAND, KIND_HEARTBEAT, KIND_ESTOP)
FLAG_FRESH, FLAG_HELD, FLAG_TIMED_OUT = 1, 2, 4
_HEAD = struct.Struct("!2sBBIQHH")
_CRC = struct.Struct("!I")
MAX_VALUES = 1024  # far more channels than any rig here; bounds a message to ~4 kB
SEQ_MOD = 1 << 32
#: Largest one-way age (s) a command may have: one control period of the thesis' curvature
#: controller (0.0169 s, 7.2.2.1) rounded up to 20 ms, plus margin for a loaded host.
MAX_AGE_S = 0.05
#: Consecutive stale messages agreeing on one offset that mean the receiver's clock jumped.
REBASE_COUNT = 3


class MalformedMessageError(HardwareError):
    """A link datagram with the wrong size, magic or CRC."""


@dataclass(frozen=True)
class Message:
    kind: int
    seq: int
    timestamp_ns: int
    values: tuple[float, ...] = ()
    flags: int = 0
    version: int = LINK_VERSION


def encode_message(msg: Message) -> bytes:
    """The datagram of ``msg`` (module docstring); values are sent as float32."""
    if msg.kind not in KINDS:
        raise ValidationError(
            f"link.kind = {msg.kind!r}: must be one of {KINDS}",
            parameter="link.kind",
            value=msg.kind,
        )
    if len(msg.values) > MAX_VALUES:
        raise ValidationError(
            f"link: {len(msg.values)} values exceed {MAX_VALUES}",
            parameter="link.values",
            value=len(msg.values),
        )
    with np.errstate(over="ignore"):
        values = np.asarray(msg.values, dtype=float).astype(">f4").tobytes()
    body = (
        _HEAD.pack(
            MAGIC,
            msg.version & 0xFF,
            msg.kind,
            msg.seq % SEQ_MOD,
            msg.timestamp_ns % (1 << 64),
            msg.flags & 0xFFFF,
            len(msg.values),
        )
        + values
    )
    return body + _CRC.pack(zlib.crc32(body))


def decode_message(data: bytes) -> Message:
    """Parse a datagram; ``MalformedMessageError`` for any inconsistency (the version is
    returned as sent, so the receiver can refuse it by name)."""
    if len(data) < _HEAD.size + _CRC.size:
        raise MalformedMessageError(f"link datagram of {len(data)} bytes is too short")
    body, (crc,) = data[: -_CRC.size], _CRC.unpack_from(data, len(data) - _CRC.size)
    if zlib.crc32(body) != crc:
        raise MalformedMessageError("link datagram fails its CRC-32")
    magic, version, kind, seq, stamp, flags, count = _HEAD.unpack_from(body, 0)
    if magic != MAGIC:
        raise MalformedMessageError(f"link datagram has magic {magic!r}, not {MAGIC!r}")
    if len(body) != _HEAD.size + 4 * count:
        raise MalformedMessageError(
            f"link datagram announces {count} values but carries {len(body) - _HEAD.size} bytes"
        )
    if kind not in KINDS:
        raise MalformedMessageError(f"link datagram of unknown kind {kind}")
    values = tuple(np.frombuffer(body, ">f4", count, _HEAD.size).astype(float).tolist())
    return Message(kind, seq, stamp, values, flags, version)


def seq_newer(a: int, b: int) -> bool:
    """RFC 1982 serial-number comparison: is ``a`` after ``b`` (mod 2**32)?"""
    d = (a - b) % SEQ_MOD
    return 0 < d < SEQ_MOD // 2


@dataclass
class LinkSender:
    """Sends messages to ``address`` with increasing sequence numbers and timestamps."""

    address: tuple[str, int]
    clock_ns: Callable[[], int] = time.monotonic_ns
    seq: int = 0
    sent: int = 0

    def __post_init__(self) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(self, kind: int, values: Sequence[float] = (), flags: int = 0) -> Message:
        self.seq = (self.seq + 1) % SEQ_MOD
        msg = Message(kind, self.seq, int(self.clock_ns()), tuple(values), flags)
        self._sock.sendto(encode_message(msg), self.address)
        self.sent += 1
        return msg

    def send_raw(self, data: bytes) -> None:
        """Send bytes as they are (fault injection)."""
        self._sock.sendto(data, self.address)

    def close(self) -> None:
        self._sock.close()


@dataclass
class LinkStats:
    received: int = 0
    accepted: int = 0
    malformed: int = 0
    bad_version: int = 0
    out_of_order: int = 0
    stale: int = 0
    lost: int = 0
    clock_jumps: int = 0

    @property
    def dropped(self) -> int:
        return self.malformed + self.bad_version + self.out_of_order + self.stale


@dataclass
class LinkReceiver:
    """The motor workstation's end: ``accept(data, now_s)`` filters one datagram (pure logic,
    testable without sockets); ``receive(timeout)`` reads the socket bound at ``bind``."""

    bind: tuple[str, int] = ("127.0.0.1", 0)
    max_age_s: float = MAX_AGE_S
    clock: Callable[[], float] = time.monotonic
    stats: LinkStats = field(default_factory=LinkStats)
    open_socket: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_age_s) and self.max_age_s > 0):
            raise ValidationError(
                f"link.max_age_s = {self.max_age_s!r}: must be positive",
                parameter="link.max_age_s",
                value=self.max_age_s,
            )
        self._last_seq: int | None = None
        self._last_stamp: int | None = None
        self._offset: float | None = None
        self._pending: list[float] = []
        self._sock = None
        if self.open_socket:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.bind(self.bind)

    @property
    def address(self) -> tuple[str, int]:
        if self._sock is None:
            raise HardwareError("link receiver has no socket")
        return self._sock.getsockname()

    def _rebase(self, offset: float) -> None:
        self.stats.clock_jumps += 1
        self._offset = offset
        self._pending.clear()
        log.warning("link: clock jump detected; offset re-baselined")

    def accept(self, data: bytes, now: float) -> Message | None:
        """The message in ``data`` if it is well formed, current and newer than the last."""
        self.stats.received += 1
        try:
            msg = decode_message(data)
        except MalformedMessageError as exc:
            self.stats.malformed += 1
            log.debug("link: %s", exc)
            return None
        if msg.version != LINK_VERSION:
            self.stats.bad_version += 1
            log.debug("link: version %d refused (this end speaks %d)", msg.version, LINK_VERSION)
            return None
        if self._last_seq is not None and not seq_newer(msg.seq, self._last_seq):
            self.stats.out_of_order += 1
            return None
        offset = float(now) - msg.timestamp_ns * 1e-9
        if self._last_stamp is not None and msg.timestamp_ns < self._last_stamp:
            self._rebase(offset)  # sender clock went backwards while its sequence advanced
        elif self._offset is None or offset < self._offset:
            self._offset = offset
        age = offset - self._offset
        if age > self.max_age_s:
            self._pending.append(offset)
            if len(self._pending) >= REBASE_COUNT and (
                max(self._pending) - min(self._pending) <= self.max_age_s
            ):
                self._rebase(min(self._pending))
            else:
                self.stats.stale += 1
                return None
        else:
            self._pending.clear()
        if self._last_seq is not None:
            self.stats.lost += (msg.seq - self._last_seq) % SEQ_MOD - 1
        self._last_seq, self._last_stamp = msg.seq, msg.timestamp_ns
        self.stats.accepted += 1
        return msg

    def fileno(self) -> int:
        if self._sock is None:
            raise HardwareError("link receiver has no socket")
        return self._sock.fileno()

    def receive(self, timeout: float) -> Message | None:
        """Wait up to ``timeout`` s; the newest accepted message of those waiting."""
        if self._sock is None:
            raise HardwareError("link receiver has no socket")
        newest = None
        deadline = time.monotonic() + max(timeout, 0.0)
        while True:
            wait = 0.0 if newest is not None else max(deadline - time.monotonic(), 0.0)
            ready, _, _ = select.select([self._sock], [], [], wait)
            if not ready:
                return newest
            data = self._sock.recv(65535)
            msg = self.accept(data, self.clock())
            if msg is not None:
                newest = msg

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
