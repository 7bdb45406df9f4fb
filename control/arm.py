"""The control model of a generated arm: what the planners and controllers need, in SI, with
every number traced to the design or its analysis.

- lengths, masses and the hull half-width come from the generated segments
  (``fabkit.actuators.assembly.Arm``);
- the curvature limit of a segment is where the Fig. 3-6 fill (``analysis.characterize``) stops:
  the lower of the cylinder displacement limit (stroke) and the segment's material limit
  (rupture, instability or the end of the fit's strain range) — the rule of thesis 5.4.1;
- the skin's bulge at full actuation is the growth of the channel wall's outer radius at the
  limit pressure (the thick-walled tube of ``analysis.bending``); ARMHULL scales it linearly
  with curvature, so its gain is that bulge over the curvature limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fabkit.errors import ValidationError
from fabkit.units import mm_to_m

from .envelope import HullModel
from .ik import ArmKinematics

#: The thesis' measured bend limit of its cylindrical arm segments (3.6.6: "can be actuated up
#: to a bend angle of about 60 deg", set on the rig as the lower of the stroke and the
#: over-inflation limit, 5.4.1). A rig parameter for reproductions of its experiments, not a
#: prediction: :func:`arm_model` derives the limit of a generated design from its analysis.
THESIS_Q_LIMIT_RAD = float(np.deg2rad(60.0))
THESIS_Q_LIMIT_SOURCE = "thesis 3.6.6: measured limit of the cylindrical segments, about 60 deg"


@dataclass(frozen=True)
class ArmModel:
    """SI model of an arm; ``sources`` says where each number came from."""

    lengths_m: tuple[float, ...]
    masses_kg: tuple[float, ...]
    q_limit_rad: float
    half_width_m: float
    bulge_at_limit_m: float
    effector_length_m: float
    effector_mass_kg: float
    base_angle: float = 0.0
    sources: dict[str, str] = field(default_factory=dict)

    @property
    def bulge_gain_m_per_rad(self) -> float:
        """ARMHULL's linear bulge gain: the skin's growth at the limit over the limit."""
        return self.bulge_at_limit_m / self.q_limit_rad if self.q_limit_rad > 0 else 0.0

    def kinematics(self) -> ArmKinematics:
        n = len(self.lengths_m)
        return ArmKinematics(
            self.lengths_m, (-self.q_limit_rad,) * n, (self.q_limit_rad,) * n, self.base_angle
        )

    def hull(self) -> HullModel:
        return HullModel(self.half_width_m, self.bulge_gain_m_per_rad)

    def with_limit(self, q_limit_rad: float, source: str) -> ArmModel:
        """This model with the curvature limit ``q_limit_rad`` per segment, in (0, pi]: a
        segment bent further than a half circle folds onto itself. ``source`` names where the
        value came from (and the parameter an error names)."""
        from dataclasses import replace

        if not (math.isfinite(q_limit_rad) and 0.0 < q_limit_rad <= math.pi):
            raise ValidationError(
                f"{source} = {q_limit_rad:g} rad ({math.degrees(q_limit_rad):g} deg): the "
                "curvature limit per segment must be above 0 and at most pi rad (180 deg)",
                parameter=source,
                value=q_limit_rad,
                hint="give the unit: 45deg or 0.79rad",
            )
        return replace(
            self, q_limit_rad=float(q_limit_rad), sources={**self.sources, "q_limit_rad": source}
        )

    def to_dict(self) -> dict:
        return {
            "lengths_m": list(self.lengths_m),
            "masses_kg": list(self.masses_kg),
            "q_limit_rad": self.q_limit_rad,
            "q_limit_deg": float(np.rad2deg(self.q_limit_rad)),
            "half_width_m": self.half_width_m,
            "bulge_at_limit_m": self.bulge_at_limit_m,
            "bulge_gain_m_per_rad": self.bulge_gain_m_per_rad,
            "effector_length_m": self.effector_length_m,
            "effector_mass_kg": self.effector_mass_kg,
            "base_angle_rad": self.base_angle,
            "sources": dict(self.sources),
        }


def arm_model(arm, *, base_angle: float = 0.0) -> ArmModel:
    """Analyse one segment of ``arm`` (all segments share a design) and build the model."""
    from fabkit.analysis.bending import bending_curve, chamber_model, pressure_bound_pa
    from fabkit.analysis.characterize import characterize

    segment = arm.segments[0]
    char = characterize(segment)
    q_limit = float(np.max(char.angle_rad))
    model = chamber_model(segment, "agonist")
    supply = char.supply
    curve = bending_curve(
        model, pressure_bound_pa(model, supply.dead_volume_m3, supply.stroke_volume_m3)
    )
    p_at_limit = float(np.max(char.pressure_pa))
    strain = float(np.interp(p_at_limit, curve.pressure_pa, curve.outer_hoop_strain))
    bulge = (model.tube_diameter_m / 2.0 + model.tube_wall_m) * strain
    return ArmModel(
        lengths_m=tuple(mm_to_m(arm.segment_lengths_mm).tolist()),
        masses_kg=tuple((arm.segment_masses_g * 1e-3).tolist()),
        q_limit_rad=q_limit,
        half_width_m=float(mm_to_m(arm.half_width_mm)),
        bulge_at_limit_m=float(bulge),
        effector_length_m=float(mm_to_m(arm.effector_length_mm)),
        effector_mass_kg=arm.effector_mass_g * 1e-3,
        base_angle=base_angle,
        sources={
            "lengths_m": "generated segment length + joint gap",
            "masses_kg": "generated parts x material densities",
            "q_limit_rad": f"characterize({segment.morphology}): fill stopped by {char.stopped}",
            "half_width_m": "generated segment extent in the bending plane",
            "bulge_at_limit_m": "thick-tube outer radius growth at the limit pressure",
        },
    )
