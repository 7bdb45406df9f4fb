"""``hw.toml``: the rig description (ports, device numbers, channel map, calibration, limits).

A rig file has the tables below (every key is optional unless marked; ``examples/hw.toml`` is
a complete, commented example)::

    [rig]      name, rate_hz (control loop, 50), emulate (false),
               plant ("quasistatic" | "mujoco": the simulated arm of the emulated rig)
    [arm]      morphology ("ribbed"), segments (6)   # what the emulated plant and mocap use
    [ports.NAME]  path (required; "emulated" = a JrkEmulator pty), baudrate (9600),
                  timeout_s (0.05), protocol ("pololu" | "compact")
    [[channels]]  name, port, device, segment (0-based), side ("agonist" | "antagonist"),
                  target_at_min, target_at_max (Jrk targets at 0 and 1000 ticks),
                  limits ("auto", the default, or [lo, hi]) or lo, hi (numbers or "auto"),
                  max_rate, safe (ticks, ticks/s)
    [mocap]    server ("127.0.0.1"), command_port (1510), multicast (unset: unicast),
               data_port (1511), natnet_version ("3.0"), hold_timeout_s, marker_sets
    [link]     enabled (true), host ("127.0.0.1"), port (0: ephemeral), max_age_s
    [safety]   loop_timeout_s, measurement_timeout_s, stall_action ("hold" | "deflate")
    [control]  lambda_s (closed-loop time constant of the lambda tuning), time_constant_s,
               static_gain_rad_per_m (calibration gains, one per segment or one for all;
               unset: from the arm's quasi-static model), preload_fraction

Without ``[[channels]]`` the rig gets two channels per segment on the first port (device
numbers from 11, the Jrk default, upward) with the model-derived limits of
:func:`fabkit.control.hw.rig_setup.default_limits`. A channel whose limits are ``"auto"`` (or
not given) gets the same derived limits when the rig is assembled
(:func:`fabkit.control.hw.rig_setup.resolve_channels`); here they are ``None``. Unknown keys,
wrong types and broken rules raise ``ValidationError`` naming ``table.key``, the value and the
rule.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fabkit.errors import ValidationError
from fabkit.suggest import did_you_mean

from .jrk import DEFAULT_DEVICE_NUMBER, DEVICE_MAX, TARGET_MAX, TICKS_MAX
from .link import MAX_AGE_S
from .mocap import DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT, HOLD_TIMEOUT_S, SUPPORTED_VERSION

__all__ = [
    "AUTO",
    "EMULATED",
    "PLANTS",
    "ArmConfig",
    "ChannelConfig",
    "ControlConfig",
    "LinkConfig",
    "MocapConfig",
    "PortConfig",
    "RigConfig",
    "SafetySettings",
    "load_config",
    "loads_config",
]

EMULATED = "emulated"
SIDES = ("agonist", "antagonist")
#: The simulated arms an emulated rig can drive (``rig_setup``/``arm_plants`` implement them).
PLANTS = ("quasistatic", "mujoco")
#: The value of ``limits``/``lo``/``hi`` that asks for the limits derived from the analysis.
AUTO = "auto"
#: Closed-loop time constant of the lambda tuning (s): a design choice of ~1.5 plant time
#: constants (0.2 s, thesis 7.2.2.2), the value the controller tests use.
LAMBDA_S = 0.3


def _fail(where: str, value: object, rule: str) -> ValidationError:
    return ValidationError(f"{where} = {value!r}: {rule}", parameter=where, value=value)


class _Table:
    """Typed, strict access to one TOML table; ``done()`` rejects unknown keys."""

    def __init__(self, data: object, where: str) -> None:
        if not isinstance(data, dict):
            raise _fail(where, data, "must be a table")
        self.data, self.where, self.used = data, where, set()

    def _get(self, key: str, default: object) -> object:
        self.used.add(key)
        return self.data.get(key, default)

    def number(self, key, default, *, lo=None, hi=None, positive=False, integer=False):
        v = self._get(key, default)
        where = f"{self.where}.{key}"
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise _fail(where, v, "must be a number")
        if integer and not (isinstance(v, int) or float(v).is_integer()):
            raise _fail(where, v, "must be an integer")
        if not math.isfinite(v):
            raise _fail(where, v, "must be finite")
        if positive and v <= 0:
            raise _fail(where, v, "must be > 0")
        if lo is not None and v < lo:
            raise _fail(where, v, f"must be >= {lo}")
        if hi is not None and v > hi:
            raise _fail(where, v, f"must be <= {hi}")
        return int(v) if integer else float(v)

    def string(self, key, default, choices=None):
        v = self._get(key, default)
        where = f"{self.where}.{key}"
        if v is None:
            return None
        if not isinstance(v, str):
            raise _fail(where, v, "must be a string")
        if choices is not None and v not in choices:
            raise _fail(where, v, f"must be one of {', '.join(choices)}{did_you_mean(v, choices)}")
        return v

    def boolean(self, key, default):
        v = self._get(key, default)
        if not isinstance(v, bool):
            raise _fail(f"{self.where}.{key}", v, "must be true or false")
        return v

    def raw(self, key, default=None):
        return self._get(key, default)

    def done(self) -> None:
        for key in self.data:
            if key not in self.used:
                raise _fail(
                    f"{self.where}.{key}",
                    self.data[key],
                    "unknown key" + did_you_mean(key, sorted(self.used)),
                )


@dataclass(frozen=True)
class PortConfig:
    name: str
    path: str
    baudrate: int = 9600
    timeout_s: float = 0.05
    protocol: str = "pololu"

    @property
    def emulated(self) -> bool:
        return self.path == EMULATED


@dataclass(frozen=True)
class ChannelConfig:
    """One piston: where its Jrk is, which segment side it drives, its calibration (Jrk
    targets at 0 and 1000 ticks) and its safety limits in ticks (``None``: derived from the
    analysis when the rig is assembled, ``rig_setup.resolve_channels``)."""

    name: str
    port: str
    device: int
    segment: int
    side: str
    target_at_min: int = 0
    target_at_max: int = TARGET_MAX
    lo: float | None = 0.0
    hi: float | None = float(TICKS_MAX)
    max_rate: float = 2000.0
    safe: float | None = None


@dataclass(frozen=True)
class ArmConfig:
    morphology: str = "ribbed"
    segments: int = 6


@dataclass(frozen=True)
class MocapConfig:
    server: str = "127.0.0.1"
    command_port: int = DEFAULT_COMMAND_PORT
    multicast: str | None = None
    data_port: int = DEFAULT_DATA_PORT
    natnet_version: tuple[int, int] = SUPPORTED_VERSION
    hold_timeout_s: float = HOLD_TIMEOUT_S
    marker_sets: tuple[str, ...] = ()


@dataclass(frozen=True)
class LinkConfig:
    enabled: bool = True
    host: str = "127.0.0.1"
    port: int = 0
    max_age_s: float = MAX_AGE_S


@dataclass(frozen=True)
class SafetySettings:
    loop_timeout_s: float = 0.1
    measurement_timeout_s: float = 0.2
    stall_action: str = "hold"


@dataclass(frozen=True)
class ControlConfig:
    lambda_s: float = LAMBDA_S
    time_constant_s: float | None = None
    static_gain_rad_per_m: tuple[float, ...] | None = None
    preload_fraction: float = 0.5


@dataclass(frozen=True)
class RigConfig:
    """A validated rig (see the module docstring). ``channels`` may be empty: the runner then
    lays out the default two channels per segment."""

    name: str = "rig"
    rate_hz: float = 50.0
    emulate: bool = False
    plant: str = "quasistatic"
    arm: ArmConfig = field(default_factory=ArmConfig)
    ports: tuple[PortConfig, ...] = (PortConfig("jrk", EMULATED),)
    channels: tuple[ChannelConfig, ...] = ()
    mocap: MocapConfig = field(default_factory=MocapConfig)
    link: LinkConfig = field(default_factory=LinkConfig)
    safety: SafetySettings = field(default_factory=SafetySettings)
    control: ControlConfig = field(default_factory=ControlConfig)
    source: str = "<built-in>"

    @property
    def emulated(self) -> bool:
        """True when every port is emulated (then the mocap server is emulated too)."""
        return self.emulate or all(p.emulated for p in self.ports)

    def port(self, name: str) -> PortConfig:
        for p in self.ports:
            if p.name == name:
                return p
        raise _fail("channels.port", name, "names no [ports] table")


def _ports(data: object) -> tuple[PortConfig, ...]:
    if data is None:
        return (PortConfig("jrk", EMULATED),)
    if not isinstance(data, dict) or not data:
        raise _fail("ports", data, "must be a table of [ports.NAME] tables")
    out = []
    for name, raw in data.items():
        t = _Table(raw, f"ports.{name}")
        path = t.string("path", None)
        if path is None:
            raise _fail(f"ports.{name}.path", None, 'is required (a device path or "emulated")')
        out.append(
            PortConfig(
                name,
                path,
                t.number("baudrate", 9600, lo=300, hi=115200 * 8, integer=True),
                t.number("timeout_s", 0.05, positive=True, hi=10.0),
                t.string("protocol", "pololu", ("pololu", "compact")),
            )
        )
        t.done()
    return tuple(out)


def _limit(t: _Table, key: str, where: str) -> float | None:
    """One limit in ticks, or ``None`` for ``"auto"`` / not given."""
    v = t.raw(key)
    if v is None or v == AUTO:
        return None
    if isinstance(v, str):
        raise _fail(f"{where}.{key}", v, f'must be a number of ticks or "{AUTO}"')
    return t.number(key, None, lo=0, hi=TICKS_MAX)


def _limits(t: _Table, i: int) -> tuple[float | None, float | None]:
    """``limits = "auto" | [lo, hi]`` or the separate ``lo``/``hi`` keys (ticks); ``None``
    where the limit is to be derived from the analysis."""
    where = f"channels[{i}]"
    limits = t.raw("limits")
    if limits is None:
        return _limit(t, "lo", where), _limit(t, "hi", where)
    if "lo" in t.data or "hi" in t.data:
        raise _fail(f"{where}.limits", limits, "give either limits or lo/hi, not both")
    if limits == AUTO:
        return None, None
    if not (
        isinstance(limits, list)
        and len(limits) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in limits)
        and all(math.isfinite(v) and 0 <= v <= TICKS_MAX for v in limits)
    ):
        raise _fail(
            f"{where}.limits", limits, f'must be "{AUTO}" or [lo, hi] in 0..{TICKS_MAX} ticks'
        )
    return float(limits[0]), float(limits[1])


def _channels(data: object, ports: tuple[PortConfig, ...], segments: int):
    if data is None:
        return ()
    if not isinstance(data, list):
        raise _fail("channels", data, "must be an array of [[channels]] tables")
    names = {p.name for p in ports}
    out = []
    for i, raw in enumerate(data):
        t = _Table(raw, f"channels[{i}]")
        name = t.string("name", f"ch{i}")
        port = t.string("port", ports[0].name)
        if port not in names:
            raise _fail(
                f"channels[{i}].port",
                port,
                f"names no [ports] table{did_you_mean(port, sorted(names))}",
            )
        lo, hi = _limits(t, i)
        ch = ChannelConfig(
            name=name,
            port=port,
            device=t.number("device", DEFAULT_DEVICE_NUMBER, lo=0, hi=DEVICE_MAX, integer=True),
            segment=t.number("segment", None, lo=0, hi=segments - 1, integer=True),
            side=t.string("side", None, SIDES),
            target_at_min=t.number("target_at_min", 0, lo=0, hi=TARGET_MAX, integer=True),
            target_at_max=t.number("target_at_max", TARGET_MAX, lo=0, hi=TARGET_MAX, integer=True),
            lo=lo,
            hi=hi,
            max_rate=t.number("max_rate", 2000.0, positive=True),
            safe=t.number("safe", None, lo=0, hi=TICKS_MAX),
        )
        t.done()
        if ch.segment is None or ch.side is None:
            missing = "segment" if ch.segment is None else "side"
            raise _fail(f"channels[{i}].{missing}", None, "is required")
        if ch.target_at_min == ch.target_at_max:
            raise _fail(
                f"channels[{i}].target_at_max",
                ch.target_at_max,
                "must differ from target_at_min (the calibration must span a range)",
            )
        if ch.lo is not None and ch.hi is not None and not ch.lo < ch.hi:
            raise _fail(f"channels[{i}].hi", ch.hi, f"must be above lo = {ch.lo:g} ticks")
        if ch.safe is not None and (
            (ch.lo is not None and ch.safe < ch.lo) or (ch.hi is not None and ch.safe > ch.hi)
        ):
            span = "..".join(AUTO if v is None else f"{v:g}" for v in (ch.lo, ch.hi))
            raise _fail(f"channels[{i}].safe", ch.safe, f"must lie in lo..hi = {span}")
        out.append(ch)
    seen_names, seen_dev, seen_side = set(), set(), set()
    for i, ch in enumerate(out):
        for key, seen, what in (
            (ch.name, seen_names, "name"),
            ((ch.port, ch.device), seen_dev, "port and device"),
            ((ch.segment, ch.side), seen_side, "segment and side"),
        ):
            if key in seen:
                raise _fail(f"channels[{i}].{what.split()[0]}", key, f"duplicate {what}")
            seen.add(key)
    for port in ports:
        on_port = [c for c in out if c.port == port.name]
        if port.protocol == "compact" and len(on_port) > 1:
            raise _fail(
                f"ports.{port.name}.protocol",
                "compact",
                f"one device per line only; {len(on_port)} channels use this port (use pololu)",
            )
    missing = [(s, side) for s in range(segments) for side in SIDES if (s, side) not in seen_side]
    if missing:
        raise _fail(
            "channels",
            f"segment {missing[0][0]} {missing[0][1]}",
            f"is not mapped: every one of the {segments} segments needs an agonist and an "
            "antagonist channel",
        )
    return tuple(out)


def _version(text: object) -> tuple[int, int]:
    if not isinstance(text, str):
        raise _fail("mocap.natnet_version", text, 'must be a string like "3.0"')
    try:
        major, minor = (int(x) for x in text.split(".")[:2])
    except ValueError:
        raise _fail("mocap.natnet_version", text, 'must look like "3.0"') from None
    if major != SUPPORTED_VERSION[0]:
        raise _fail(
            "mocap.natnet_version", text, f"only NatNet {SUPPORTED_VERSION[0]}.x is supported"
        )
    return major, minor


def _build(data: dict[str, Any], source: str) -> RigConfig:
    root = _Table(data, "hw")
    rig = _Table(root.raw("rig", {}), "rig")
    name = rig.string("name", Path(source).stem if source != "<string>" else "rig")
    rate = rig.number("rate_hz", 50.0, positive=True, hi=1000.0)
    emulate = rig.boolean("emulate", False)
    plant = rig.string("plant", "quasistatic", PLANTS)
    rig.done()

    arm_t = _Table(root.raw("arm", {}), "arm")
    arm = ArmConfig(
        arm_t.string("morphology", "ribbed"), arm_t.number("segments", 6, lo=1, hi=12, integer=True)
    )
    arm_t.done()
    ports = _ports(root.raw("ports"))
    channels = _channels(root.raw("channels"), ports, arm.segments)

    m = _Table(root.raw("mocap", {}), "mocap")
    sets = m.raw("marker_sets", [])
    if not isinstance(sets, list) or not all(isinstance(s, str) for s in sets):
        raise _fail("mocap.marker_sets", sets, "must be an array of marker-set names")
    if sets and len(sets) != arm.segments + 1:
        raise _fail(
            "mocap.marker_sets",
            sets,
            f"needs {arm.segments + 1} names, one per segment end (base first)",
        )
    mocap = MocapConfig(
        m.string("server", "127.0.0.1"),
        m.number("command_port", DEFAULT_COMMAND_PORT, lo=1, hi=65535, integer=True),
        m.string("multicast", None),
        m.number("data_port", DEFAULT_DATA_PORT, lo=0, hi=65535, integer=True),
        _version(m.raw("natnet_version", "3.0")),
        m.number("hold_timeout_s", HOLD_TIMEOUT_S, positive=True, hi=10.0),
        tuple(sets),
    )
    m.done()

    lk = _Table(root.raw("link", {}), "link")
    link = LinkConfig(
        lk.boolean("enabled", True),
        lk.string("host", "127.0.0.1"),
        lk.number("port", 0, lo=0, hi=65535, integer=True),
        lk.number("max_age_s", MAX_AGE_S, positive=True, hi=10.0),
    )
    lk.done()

    s = _Table(root.raw("safety", {}), "safety")
    safety = SafetySettings(
        s.number("loop_timeout_s", 0.1, positive=True, hi=10.0),
        s.number("measurement_timeout_s", 0.2, positive=True, hi=10.0),
        s.string("stall_action", "hold", ("hold", "deflate")),
    )
    s.done()

    c = _Table(root.raw("control", {}), "control")
    gains = c.raw("static_gain_rad_per_m")
    if gains is not None:
        gl = gains if isinstance(gains, list) else [gains]
        if not all(
            isinstance(g, int | float) and not isinstance(g, bool) and math.isfinite(g) and g > 0
            for g in gl
        ) or len(gl) not in (1, arm.segments):
            raise _fail(
                "control.static_gain_rad_per_m",
                gains,
                f"must be one positive number or {arm.segments} (one per segment)",
            )
        gains = tuple(float(g) for g in gl) * (arm.segments if len(gl) == 1 else 1)
    control = ControlConfig(
        c.number("lambda_s", LAMBDA_S, positive=True, hi=100.0),
        c.number("time_constant_s", None, positive=True, hi=100.0),
        gains,
        c.number("preload_fraction", 0.5, lo=0.0, hi=1.0),
    )
    c.done()
    root.done()
    return RigConfig(
        name, rate, emulate, plant, arm, ports, channels, mocap, link, safety, control, source
    )


def loads_config(text: str, source: str = "<string>") -> RigConfig:
    """Parse and validate rig TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError(f"{source}: not valid TOML: {exc}", parameter="hw.toml") from exc
    try:
        return _build(data, source)
    except ValidationError as exc:
        raise ValidationError(
            f"{source}: {exc}", parameter=exc.parameter, value=exc.value, hint=exc.hint
        ) from exc


def load_config(path: str | Path) -> RigConfig:
    """Read and validate ``hw.toml``."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValidationError(
            f"cannot read rig config {p}: {exc.strerror}", parameter="--config", value=str(p)
        ) from exc
    except UnicodeDecodeError as exc:
        raise ValidationError(
            f"rig config {p} is not UTF-8 text (byte {exc.start}): not a TOML file",
            parameter="--config",
            value=str(p),
        ) from exc
    return loads_config(text, str(p))
