"""The arm as the rig sees it, and the channel layout derived from it (3.5, 3.6.9, 7.2.2).

``arm_setup`` turns ``[arm]`` of a rig (a morphology and a segment count) into the numbers every
rig needs, emulated or real: the segment physics of the quasi-static plant (generated design ->
sections -> :class:`fabkit.control.sim.quasistatic.SegmentModel`), the static gain ``dq/du`` at
the pre-load and the plant's time constant (for the controller's lambda tuning), the segment
mass of the generated design (for the MuJoCo arm of ``arm_plants``) and the *safe excursion*:
the largest differential placement whose equilibrium curvature stays within the bend at which
``analysis.characterize`` stops the fill (its strain or rupture limit, thesis 3.5).

``default_limits`` turns the safe excursion into channel limits in ticks (``pre-load -/+
excursion``); ``default_channels`` lays out two channels per segment when a rig has no
``[[channels]]``; ``resolve_channels`` fills the limits a ``hw.toml`` left ``"auto"``.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from fabkit.errors import ValidationError

from ..controllers import to_ticks
from .config import SIDES, ChannelConfig, RigConfig
from .jrk import DEFAULT_DEVICE_NUMBER, TICKS_MAX

__all__ = [
    "ArmSetup",
    "arm_setup",
    "default_channels",
    "default_limits",
    "resolve_channels",
]


@dataclass(frozen=True)
class ArmSetup:
    """The arm as the rig sees it: the segment model of the quasi-static plant, lengths [m],
    stroke [m], the controller's static gain dq/du [rad/m] and time constant [s], the
    largest safe piston excursion [m] from the analysis (strain/rupture limit, 3.5) and the
    mass of one generated segment [kg] (``None`` when not known)."""

    segment: Any
    n: int
    lengths: tuple[float, ...]
    stroke_m: float
    static_gain: float
    time_constant_s: float
    safe_excursion_m: float
    source: str
    segment_mass_kg: float | None = None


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
    mass_kg = actuator.mass_g * 1e-3  # g -> kg (the elastomer parts at their densities)
    return segment, float(limit.angle_rad[-1]), limit.stopped, mass_kg


def arm_setup(config: RigConfig) -> ArmSetup:
    """Segment physics of ``config.arm`` (generated design -> sections -> plant), the static
    gain dq/du at the pre-load (central differences on the plant's equilibrium) and the safe
    excursion: the largest differential placement ``u`` about the pre-load whose equilibrium
    curvature stays within the bend at which ``analysis.characterize`` stops the fill (its
    rupture or strain limit, thesis 3.5), found by bisection."""
    from ..sim.quasistatic import QuasiStaticArmPlant

    segment, q_limit, stopped, mass_kg = _segment_physics(config.arm.morphology)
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
        mass_kg,
    )


def default_limits(config: RigConfig, setup: ArmSetup) -> tuple[float, float]:
    """``pre-load -/+ safe excursion`` in ticks, within 0..1000."""
    pre = float(to_ticks(config.control.preload_fraction * setup.stroke_m, setup.stroke_m))
    d = float(to_ticks(setup.safe_excursion_m, setup.stroke_m))
    return max(0.0, round(pre - d, 1)), min(float(TICKS_MAX), round(pre + d, 1))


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


def resolve_channels(config: RigConfig, setup: ArmSetup) -> tuple[ChannelConfig, ...]:
    """The rig's channels with every ``"auto"`` limit (``None``) replaced by
    :func:`default_limits`, the derivation the built-in rig uses; explicit limits are kept.
    A rig without ``[[channels]]`` gets :func:`default_channels`. Raises ``ValidationError``
    when a derived limit leaves the channel empty or its ``safe`` placement outside."""
    if not config.channels:
        return default_channels(config, setup)
    auto_lo, auto_hi = default_limits(config, setup)
    out = []
    for i, ch in enumerate(config.channels):
        lo = auto_lo if ch.lo is None else ch.lo
        hi = auto_hi if ch.hi is None else ch.hi
        derived = "derived from the analysis: limits = 'auto'"
        if not lo < hi:
            raise ValidationError(
                f"channels[{i}].hi = {hi:g}: must be above lo = {lo:g} ticks "
                f"({'lo' if ch.lo is None else 'hi'} {derived})",
                parameter=f"channels[{i}].hi",
                value=hi,
            )
        if ch.safe is not None and not lo <= ch.safe <= hi:
            raise ValidationError(
                f"channels[{i}].safe = {ch.safe:g}: must lie in lo..hi = {lo:g}..{hi:g} "
                f"ticks ({derived})",
                parameter=f"channels[{i}].safe",
                value=ch.safe,
            )
        out.append(dataclasses.replace(ch, lo=lo, hi=hi))
    return tuple(out)
