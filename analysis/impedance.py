"""Stiffness and damping of a constant-curvature segment (thesis 6.2.3, eq. 6.11-6.17).

The thesis models a segment of length ``L`` and thickness ``2 Delta_imp`` (Fig. 6-5) as a
continuum of axial springs and dampers across its thickness. A fibre at ``delta`` from the
central axis changes length by ``delta q`` (eq. 6.11), so with a spring density ``varrho``
(stiffness per unit thickness) the stored energy is ``E = 1/3 varrho Delta^3 q^2`` (eq. 6.13) and

    k = 2/3 varrho Delta_imp^3                      (eq. 6.16)
    d = 2/3 varsigma Delta_imp^3                    (eq. 6.17)

We take the springs from Hooke's law: a fibre of width ``b`` (across the bending plane) and
length ``L`` has axial stiffness ``E b d(delta) / L``, hence ``varrho = E b / L`` with ``E`` the
Young's modulus of the segment's soft body. The dampers are Kelvin-Voigt: ``varsigma = tau
varrho`` with the retardation time ``tau = d / k`` the thesis identified on the ribbed arm
(7.2.2.2). For a homogeneous rectangle eq. 6.16 equals the beam-theory rotational stiffness
``E I / L`` with ``I = b (2 Delta)^3 / 12``; the composite ``EI / L`` from the generated
geometry (:mod:`fabkit.analysis.sections`) is reported beside it as the cross-check (a stiff
film or constraint layer makes it differ). The actuation gain (moment per pressure) comes from
the sections too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from fabkit.errors import ValidationError
from fabkit.materials import get_material
from fabkit.params import finite_number
from fabkit.units import mm_to_m

if TYPE_CHECKING:
    from collections.abc import Mapping

    from fabkit.actuators.base import Actuator
    from fabkit.analysis.sections import SectionProperties

#: Identified stiffness of the six ribbed-arm segments and their common damping (thesis
#: 7.2.2.2, physical prototype): k = [6.0 6.5 6.5 6.6 5.7 3.7] 1e-2 N m/rad, d = 0.0119 N m s/rad.
THESIS_K_NM_PER_RAD = (6.0e-2, 6.5e-2, 6.5e-2, 6.6e-2, 5.7e-2, 3.7e-2)
THESIS_D_NMS_PER_RAD = 0.0119
#: Kelvin-Voigt retardation time tau = d / mean(k) from those values (about 0.20 s).
DAMPING_TIME_S = float(THESIS_D_NMS_PER_RAD / np.mean(THESIS_K_NM_PER_RAD))
DAMPING_SOURCE = (
    "thesis 7.2.2.2: d = 0.0119 N m s/rad over the mean identified k = 0.0583 N m/rad of the "
    "ribbed arm segments (tau = d / k)"
)


@dataclass(frozen=True)
class SegmentImpedance:
    """Eq. 6.16-6.17 for one segment, with the beam-theory cross-check (SI)."""

    morphology: str
    length_m: float
    half_thickness_m: float
    width_m: float
    material: str
    youngs_modulus_pa: float
    damping_time_s: float
    damping_source: str
    spring_density_N_m2: float
    damper_density_Ns_m2: float
    stiffness_Nm_per_rad: float
    damping_Nms_per_rad: float
    beam_stiffness_Nm_per_rad: float
    beam_damping_Nms_per_rad: float
    bending_stiffness_Nm2: float
    actuation_gain_Nm_per_Pa: Mapping[str, float]
    #: Per side, ``L_c / EI_c`` of the chamber span the pressure moment acts on (rad/(N m),
    #: :mod:`fabkit.analysis.bending`); empty: use the whole beam.
    span_compliance_rad_per_Nm: Mapping[str, float] = field(
        default_factory=lambda: MappingProxyType({})
    )

    @property
    def stiffness_ratio(self) -> float:
        """Composite beam stiffness over the eq. 6.16 estimate."""
        return self.beam_stiffness_Nm_per_rad / self.stiffness_Nm_per_rad

    def angle_per_pressure_rad_per_Pa(self, side: str = "agonist", beam: bool = True) -> float:
        """Static small-angle gain: with the beam, ``G L_c / EI_c`` over the chamber span the
        moment acts on (as :mod:`fabkit.analysis.bending` and the FEM; ``G / (EI / L)`` when
        the span is the whole segment); else ``G / k`` with eq. 6.16's k, a moment over the
        whole length."""
        if side not in self.actuation_gain_Nm_per_Pa:
            raise ValidationError(
                f"side = {side!r}: this {self.morphology} actuator has chambers on "
                f"{', '.join(self.actuation_gain_Nm_per_Pa)}",
                parameter="side",
                value=side,
            )
        gain = self.actuation_gain_Nm_per_Pa[side]
        if beam and side in self.span_compliance_rad_per_Nm:
            return gain * self.span_compliance_rad_per_Nm[side]
        k = self.beam_stiffness_Nm_per_rad if beam else self.stiffness_Nm_per_rad
        return gain / k

    def to_dict(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["actuation_gain_Nm_per_Pa"] = dict(self.actuation_gain_Nm_per_Pa)
        out["span_compliance_rad_per_Nm"] = dict(self.span_compliance_rad_per_Nm)
        out["stiffness_ratio"] = self.stiffness_ratio
        out["angle_per_pressure_rad_per_Pa"] = {
            s: self.angle_per_pressure_rad_per_Pa(s) for s in self.actuation_gain_Nm_per_Pa
        }
        return out


def distributed_impedance(
    spring_density: float, damper_density: float, half_thickness: float
) -> tuple[float, float]:
    """``(k, d)`` of eq. 6.16-6.17 from the spring and damper densities and ``Delta_imp``."""
    for name, value in (
        ("spring_density", spring_density),
        ("damper_density", damper_density),
        ("half_thickness", half_thickness),
    ):
        finite_number(name, value, at_least=0.0)
    cube = half_thickness**3
    return 2.0 / 3.0 * spring_density * cube, 2.0 / 3.0 * damper_density * cube


def _extent_mm(actuator: Actuator, direction: tuple[float, float, float]) -> float:
    """Extent of the actuator's bounding box along a unit direction (mm)."""
    lo, hi = actuator.bounds
    return float(np.abs(np.asarray(direction, float)) @ (hi - lo))


def _body_material(actuator: Actuator) -> str:
    """Material of the largest soft-body part (the elastomer the springs of eq. 6.12 model)."""
    soft = [p for p in actuator.parts if p.role == "soft-body"]
    if not soft:
        raise ValidationError(
            f"{actuator.morphology}: no part with role 'soft-body' to take the modulus from",
            parameter="material",
        )
    return max(soft, key=lambda p: p.solid.volume).material


def segment_impedance(
    actuator: Actuator,
    *,
    sections: SectionProperties | None = None,
    material: str | None = None,
    damping_time_s: float = DAMPING_TIME_S,
    damping_source: str = DAMPING_SOURCE,
) -> SegmentImpedance:
    """k and d (eq. 6.16-6.17) of a generated segment, beside ``EI / L`` from its sections."""
    from fabkit.analysis.sections import section_properties

    finite_number("damping_time_s", damping_time_s, at_least=0.0, unit="s")
    sections = sections if sections is not None else section_properties(actuator)
    key = material if material is not None else _body_material(actuator)
    modulus = get_material(key).youngs_modulus_pa
    if modulus is None:
        raise ValidationError(
            f"material {key!r} has no Young's modulus", parameter="material", value=key
        )
    frames = actuator.frames
    length = sections.length_m
    half = mm_to_m(_extent_mm(actuator, frames.bending_direction)) / 2.0
    width = mm_to_m(_extent_mm(actuator, frames.bending_plane_normal))
    varrho = modulus * width / length
    varsigma = damping_time_s * varrho
    k, d = distributed_impedance(varrho, varsigma, half)
    ei = sections.equivalent_EI_Nm2
    return SegmentImpedance(
        morphology=actuator.morphology,
        length_m=length,
        half_thickness_m=float(half),
        width_m=float(width),
        material=key,
        youngs_modulus_pa=float(modulus),
        damping_time_s=float(damping_time_s),
        damping_source=damping_source,
        spring_density_N_m2=float(varrho),
        damper_density_Ns_m2=float(varsigma),
        stiffness_Nm_per_rad=float(k),
        damping_Nms_per_rad=float(d),
        beam_stiffness_Nm_per_rad=ei / length,
        beam_damping_Nms_per_rad=damping_time_s * ei / length,
        bending_stiffness_Nm2=ei,
        actuation_gain_Nm_per_Pa=MappingProxyType(
            {s: sections.actuation_gain_Nm_per_Pa(s) for s in sections.sides}
        ),
        span_compliance_rad_per_Nm=MappingProxyType(
            {s: sections.span_compliance_rad_per_Nm(s) for s in sections.sides}
        ),
    )
