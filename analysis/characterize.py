"""Comparative characterization of a segment under volume control (thesis 3.2.2.4, Fig. 3-6/3-7).

The thesis fills the agonist channel from a pneumatic cylinder under closed-loop volume control
and waits for the pressure to equalise before each reading (3.2.2.4, 3.5). The actuation system
is the segment plus the compressible transmission fluid (air). Isothermal ideal gas (quasi-static
fill, equalised): with ``V_d`` the air in cylinder and line before the fill, ``V_ch(p)`` the
chamber volume (:mod:`fabkit.analysis.bending`) and ``V_c`` the piston's displacement,

    (p_atm + p) (V_d - V_c + V_ch(p)) = p_atm (V_d + V_ch(0)),

which is the brief's ``p_abs (V_dead + V_ch) = p_atm (V_dead + V_ch0 + V_c)`` with
``V_dead = V_d - V_c`` the air left in cylinder and line. It is explicit in ``p``:
``V_c(p) = V_d + V_ch(p) - p_atm (V_d + V_ch(0)) / (p_atm + p)``, strictly rising whenever
``V_ch`` does not fall, so the pressure at a supplied volume is a monotone root, found by
bracketing on the model's pressure grid and interpolating (vectorised).

Fluid energy, eq. 3.1: ``V_Elastic = integral p dV_c`` with the gauge ``p`` (the piston's back
face sees the atmosphere), trapezoid rule on the volume samples. It includes the work stored in
the compressed air, as the thesis' "actuation system" does.

The bending test (Fig. 3-6 top) leaves the tip free; the blocking test (bottom) holds it against
a plate, where the chamber gains less volume (the tip turns only a quarter as far), so the
blocked pressure and energy at a supplied volume differ; both are reported.

Default supply (an assumption from the thesis' own hardware; the characterization cylinder is
not named): the 2-1/2" bore Bimba cylinder with a 3" stroke the thesis uses for its volumetric
control (3.6.2.2, footnote 25), starting fully retracted, driven by a linear actuator of 2"
stroke (footnote 26), plus 1 m of 1/8" inner-diameter line (our assumption).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fabkit.analysis.bending import (
    MAX_ANGLE_RAD,
    BendingCurve,
    ChamberModel,
    bending_curve,
    chamber_model,
    pressure_bound_pa,
)
from fabkit.analysis.channel import P_ATM_PA
from fabkit.errors import ValidationError
from fabkit.params import finite_number, whole_number
from fabkit.units import mm_to_m

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fabkit.actuators.base import Actuator

__all__ = [
    "DEFAULT_POINTS",
    "Characterization",
    "Supply",
    "characterization_png",
    "characterize",
    "supplied_volume",
]

_INCH_MM = 25.4
#: Bore 2-1/2", 3" stroke: thesis 3.6.2.2, footnote 25 (Bimba cylinder).
CYLINDER_BORE_M = float(mm_to_m(2.5 * _INCH_MM))
CYLINDER_STROKE_M = float(mm_to_m(3.0 * _INCH_MM))
#: Linear actuator stroke 2": thesis 3.6.2.2, footnote 26 (Pololu LACT2P).
ACTUATOR_STROKE_M = float(mm_to_m(2.0 * _INCH_MM))
#: Supply line: 1 m of 1/8" ID tubing (assumption: the thesis gives no line length).
LINE_LENGTH_M = 1.0
LINE_ID_M = float(mm_to_m(0.125 * _INCH_MM))
_BORE_AREA_M2 = math.pi * CYLINDER_BORE_M**2 / 4.0
#: ~249 ml: the full cylinder (241 ml) plus the line (7.9 ml).
DEFAULT_DEAD_VOLUME_M3 = (
    _BORE_AREA_M2 * CYLINDER_STROKE_M + math.pi * LINE_ID_M**2 / 4 * LINE_LENGTH_M
)
#: ~161 ml: what the 2" actuator can sweep.
DEFAULT_STROKE_VOLUME_M3 = _BORE_AREA_M2 * ACTUATOR_STROKE_M
#: Volume samples of a default characterization (Fig. 3-7 shows ~20-40 readings per curve).
DEFAULT_POINTS = 61


@dataclass(frozen=True)
class Supply:
    """The volume-controlled air supply: dead air before the fill, sweepable volume, ambient."""

    dead_volume_m3: float = DEFAULT_DEAD_VOLUME_M3
    stroke_volume_m3: float = DEFAULT_STROKE_VOLUME_M3
    p_atm_pa: float = P_ATM_PA

    def __post_init__(self) -> None:
        for name in ("dead_volume_m3", "stroke_volume_m3", "p_atm_pa"):
            finite_number(f"supply.{name}", getattr(self, name), above=0.0)
        if self.stroke_volume_m3 >= self.dead_volume_m3:
            raise ValidationError(
                f"supply.stroke_volume_m3 = {self.stroke_volume_m3:.4g}: must be less than the "
                f"dead volume {self.dead_volume_m3:.4g} m^3 it is swept from",
                parameter="supply.stroke_volume_m3",
                value=self.stroke_volume_m3,
            )


def supplied_volume(
    pressure_pa: np.ndarray, chamber_volume_m3: np.ndarray, supply: Supply
) -> np.ndarray:
    """Piston displacement ``V_c`` that brings the system to gauge ``pressure_pa`` (module doc)."""
    v0 = float(np.asarray(chamber_volume_m3).ravel()[0])
    gas = supply.dead_volume_m3 + v0
    return (
        supply.dead_volume_m3
        + np.asarray(chamber_volume_m3)
        - supply.p_atm_pa * gas / (supply.p_atm_pa + np.asarray(pressure_pa))
    )


def _invert(volumes: np.ndarray, v_grid: np.ndarray, values: list[np.ndarray]) -> list[np.ndarray]:
    """Values at ``volumes`` on a monotone grid ``v_grid`` (bracket + linear interpolation)."""
    if np.any(np.diff(v_grid) <= 0):
        raise ValidationError(
            "the supplied volume does not rise with pressure (a chamber that shrinks under "
            "pressure); cannot solve for the pressure",
            parameter="volumes_m3",
        )
    return [np.interp(volumes, v_grid, v) for v in values]


def _energy(pressure: np.ndarray, volume: np.ndarray) -> np.ndarray:
    """Cumulative eq. 3.1 by the trapezoid rule."""
    inc = 0.5 * (pressure[1:] + pressure[:-1]) * np.diff(volume)
    return np.concatenate([[0.0], np.cumsum(inc)])


@dataclass(frozen=True, eq=False)
class Characterization:
    """Fig. 3-7 for one morphology, per supplied volume (arrays ``(n,)``, SI, gauge pressure).

    ``pressure_pa``, ``angle_rad`` and ``energy_j`` are the bending test (tip free);
    ``blocking_*`` the blocking test at the same supplied volumes. ``stopped`` names what ended
    the shared fill (the lower of the two tests' limits): ``"volume"`` (the requested volumes
    all fit), ``"stroke"`` (the supply), or the segment's limit (``rupture``, ``instability``,
    ``strain_limit``, ``max_angle``, see :mod:`fabkit.analysis.bending`); ``blocking_stopped``
    is the blocking test's own limit.
    """

    morphology: str
    volume_m3: np.ndarray
    pressure_pa: np.ndarray
    angle_rad: np.ndarray
    energy_j: np.ndarray
    blocking_pressure_pa: np.ndarray
    blocking_force_n: np.ndarray
    blocking_energy_j: np.ndarray
    stopped: str
    blocking_stopped: str
    model: ChamberModel
    supply: Supply
    info: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "morphology": self.morphology,
            "volume_m3": self.volume_m3.tolist(),
            "pressure_pa": self.pressure_pa.tolist(),
            "angle_rad": self.angle_rad.tolist(),
            "energy_j": self.energy_j.tolist(),
            "blocking_pressure_pa": self.blocking_pressure_pa.tolist(),
            "blocking_force_n": self.blocking_force_n.tolist(),
            "blocking_energy_j": self.blocking_energy_j.tolist(),
            "stopped": self.stopped,
            "blocking_stopped": self.blocking_stopped,
            "model": self.model.to_dict(),
            "supply": {
                "dead_volume_m3": self.supply.dead_volume_m3,
                "stroke_volume_m3": self.supply.stroke_volume_m3,
                "p_atm_pa": self.supply.p_atm_pa,
            },
        }


def _limit_volume(curve: BendingCurve, chamber: np.ndarray, supply: Supply) -> tuple[float, str]:
    v = supplied_volume(curve.pressure_pa, chamber, supply)
    if v[-1] >= supply.stroke_volume_m3:
        return supply.stroke_volume_m3, "stroke"
    return float(v[-1]), curve.stopped


def characterize(
    actuator: Actuator,
    volumes_m3: Sequence[float] | np.ndarray | None = None,
    *,
    supply: Supply | None = None,
    side: str = "agonist",
    max_angle_rad: float = MAX_ANGLE_RAD,
    points: int = DEFAULT_POINTS,
) -> Characterization:
    """Pressure, bend angle, fluid energy (eq. 3.1) and blocking force of ``actuator`` against
    the supplied volume. Without ``volumes_m3`` the fill runs from 0 to the segment's own limit
    (or the stroke) in ``points`` samples; given volumes beyond the limit are dropped."""
    supply = supply if supply is not None else Supply()
    model = chamber_model(actuator, side)
    p_bound = pressure_bound_pa(
        model, supply.dead_volume_m3, supply.stroke_volume_m3, supply.p_atm_pa
    )
    curve = bending_curve(model, p_bound, max_angle_rad=max_angle_rad)
    v_free_max, stop_free = _limit_volume(curve, curve.chamber_volume_m3, supply)
    # the blocked tip never reaches max_angle; its own walls limit it, at a higher fill
    blocked = bending_curve(model, p_bound, max_angle_rad=math.inf)
    v_block_max, stop_block = _limit_volume(blocked, blocked.blocked_chamber_volume_m3, supply)
    v_max = min(v_free_max, v_block_max)
    if volumes_m3 is None:
        points = whole_number("points", points, 2)
        volumes = np.linspace(0.0, v_max, points)
    else:
        volumes = np.atleast_1d(np.asarray(volumes_m3, dtype=float))
        if volumes.ndim != 1 or volumes.size == 0 or not np.all(np.isfinite(volumes)):
            raise ValidationError(
                "volumes_m3: expected a 1-D array of finite volumes", parameter="volumes_m3"
            )
        if volumes[0] < 0 or np.any(np.diff(volumes) <= 0):
            raise ValidationError(
                "volumes_m3 must start at >= 0 and rise strictly", parameter="volumes_m3"
            )
        keep = volumes <= v_max * (1 + 1e-12)
        if keep.all():
            stop_free = stop_block = "volume"
        volumes = volumes[keep]
    # the shared fill ends at the lower of the two tests' limits (the free test's on a tie)
    stopped = stop_free if v_free_max <= v_block_max else stop_block
    blocking_stopped = stop_block
    v_free = supplied_volume(curve.pressure_pa, curve.chamber_volume_m3, supply)
    p, angle = _invert(volumes, v_free, [curve.pressure_pa, curve.angle_rad])
    v_block = supplied_volume(blocked.pressure_pa, blocked.blocked_chamber_volume_m3, supply)
    pb, force = _invert(volumes, v_block, [blocked.pressure_pa, blocked.blocking_force_n])
    # energy from the volume samples; a leading 0 volume anchors eq. 3.1 at the empty state
    anchor = volumes.size == 0 or volumes[0] > 0
    vv = np.concatenate([[0.0], volumes]) if anchor else volumes
    e_free = _energy(np.concatenate([[0.0], p]) if anchor else p, vv)
    e_block = _energy(np.concatenate([[0.0], pb]) if anchor else pb, vv)
    if anchor:
        e_free, e_block = e_free[1:], e_block[1:]
    return Characterization(
        morphology=actuator.morphology,
        volume_m3=volumes,
        pressure_pa=p,
        angle_rad=angle,
        energy_j=e_free,
        blocking_pressure_pa=pb,
        blocking_force_n=force,
        blocking_energy_j=e_block,
        stopped=stopped,
        blocking_stopped=blocking_stopped,
        model=model,
        supply=supply,
        info={"pressure_bound_pa": p_bound, "limit_volume_m3": v_max},
    )


def characterization_png(
    results: Characterization | Sequence[Characterization], *, dpi: int = 110
) -> bytes:
    """The four panels of Fig. 3-7 (pressure and angle vs volume, angle vs energy, blocking
    force vs energy) for one or several morphologies; PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    items = [results] if isinstance(results, Characterization) else list(results)
    if not items:
        raise ValidationError("results: nothing to plot", parameter="results")
    fig, axes = plt.subplots(2, 2, figsize=(9.6, 7.2), dpi=dpi)
    (ax_p, ax_a), (ax_e, ax_f) = axes
    for r in items:
        ml = r.volume_m3 * 1e6
        label = f"{r.morphology} ({r.stopped})"
        ax_p.plot(ml, r.pressure_pa / 1e3, label=label)
        ax_a.plot(ml, np.degrees(r.angle_rad), label=label)
        ax_e.plot(r.energy_j, np.degrees(r.angle_rad), label=label)
        ax_f.plot(r.blocking_energy_j, r.blocking_force_n, label=r.morphology)
    ax_p.set(xlabel="supplied volume (ml)", ylabel="channel pressure (kPa)", title="(a)")
    ax_a.set(xlabel="supplied volume (ml)", ylabel="bend angle (deg)", title="(b)")
    ax_e.set(xlabel="fluid energy (J)", ylabel="bend angle (deg)", title="(c)")
    ax_f.set(xlabel="fluid energy (J)", ylabel="blocking force (N)", title="(d)")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    ax_p.legend(fontsize=8)
    fig.suptitle("Comparative characterization (thesis Fig. 3-7), model")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
