"""Pressure, chamber volume, bend angle and blocking force of a segment (thesis 3.2.2.4).

The model of one pressurised side of a generated actuator, as functions of the GAUGE channel
pressure ``p`` (the pressure difference across the walls, the one that deforms them and the one
eq. 3.1 integrates: the atmosphere on the back of the piston returns ``p_atm dV``):

**Bending law (one law for every morphology, the geometry of** :mod:`fabkit.analysis.fem` **).**
The fluid pushes on the chambers' end walls; on a pressurised cavity in a soft body the axial
force is ``p`` times the CURRENT cross-section of the cavity normal to the axis, acting at the
CURRENT centroid of that cross-section. With the lumen of the chamber's tube (below) at diameter
``h(p)`` (rest ``h_0``, linear stretch ``r = h / h_0``) the follower moment is

    M(p) = p A_end(p) e(p),    A_end(p) = A_end,0 r^k,    e(p) = e_0 + (d_u / 2)(r - 1) - delta(p)

with ``A_end,0 e_0`` the rest gain of :func:`fabkit.analysis.sections.section_properties`
(``gain_Nm_per_Pa``), ``k = 2`` where the tube runs along the actuator (the cylindrical channel:
its cross-section IS the end wall) and ``k = 1`` where it runs across (ribbed slots, pleat
pockets: the tube is in plane strain along the slot's long axis, so the end wall keeps its
length and its depth ``d_u`` along the bending direction grows with ``r``). The lumen grows away
from the constraint (its face on the constraint side stays put: the film, the stiffer constraint
layer, or the inner Mold Star tube of 12x the outer layer's modulus), so its centroid moves out
by ``(d_u/2)(r - 1)``; ``delta`` is the shift of the neutral axis toward it (below).

The moment acts over the chamber SPAN ``L_c``, from the first to the last station the chambers
are in (sliced from the generated solids): between the outermost end walls the fluid column
carries the couple; beyond them the body is unloaded and stays straight (for the cylindrical
segment the 40 mm channel in its 61 mm body, for the ribbed slots 34.5 of 37.8 mm, for the
pleats the whole length). Inside the span the moment is taken uniform: the ribs and pleats
between chambers bend by their ballooning walls, which a station-wise ``p A_c(x) e(x)`` cannot
show. A pure follower moment bends the span into an exact circular arc at any angle, so the free
bend angle of the neutral axis is ``theta = M L_c / EI_c(p)`` (``EI_c`` the span's series
stiffness) with no solve; results report it as ``M L / EI(p)`` with the actuation stiffness
``EI(p) = L EI_c(p) / L_c`` (:attr:`ChamberModel.actuation_EI_Nm2` at rest), the uniform beam
with the same angle, which is what the quasi-static plant uses. The structural stiffness
against external loads stays ``EI_Nm2`` (the whole length; ``analysis.impedance``).

**Stiffening by the ballooned channel** (thesis 3.2.2.4: "the radial expansion causes a
considerable increase in area moment of inertia"). Where the tube runs along the actuator its
wall is part of every cross-section of the chamber's span ``L_c``: a ring of conserved area
``A_w = pi t_0 (h_0 + t_0)`` (plane strain), inner and outer radii ``a = h/2``, ``b = a + t``,
centred on the lumen at ``y_c = e_0 + (h - h_0)/2`` from the neutral axis, second moment
``A_w (y_c^2 + (a^2 + b^2)/4)`` (an annulus). Moving it outward adds, with ``E_w`` the wall's
modulus and ``EA_c`` the axial stiffness there,

    dJ = A_w [(y_c^2 + (a^2 + b^2)/4) - (y_c0^2 + (a_0^2 + b_0^2)/4)],
    delta = E_w A_w (y_c - y_c0) / EA_c,
    EI_c(p) = EI_c + E_w dJ - EA_c delta^2                (parallel-axis theorem),

and the span's rotation becomes ``M L_c / EI_c(p)``, its compliance ``c(p) = EI_c / EI_c(p)``
times the rest value. Slot and
pocket walls lie mostly normal to the axis (they carry no bending stress in a section); for them
``dJ = delta = 0``. The ring keeps the small-strain modulus (secant law ``kappa = M / EI(p)``).

**Chamber compliance** ``V_ch(p) = V_0 s(p) + V_bend(p)``, two parts:

- *wall ballooning*: the walls that frame a chamber bulge under ``p``. Modelled as a tube with
  the chamber's hydraulic diameter ``4 A / P`` of its cross-section normal to its long axis and
  the real skin that carries the hoop tension, inflated by the EXACT thick-walled plane-strain
  solution (:mod:`fabkit.analysis.thick_tube`) on the material's hyperelastic fit;
  ``s(p) = A(p) / A_0`` is the lumen's areal stretch and the chamber volume (measured on the
  generated chamber solid) grows by that factor. The skins of the generated chambers are 0.9
  to 3.2 radii thick, outside Algorithm 3.1's thin-wall range: its single mid-wall stretch
  misses the steep fall of the hoop stretch through the wall, so it misjudges the lumen's
  growth and under-reports the strain of the inner surface, where a channel tears (the
  cylindrical segment's Ecoflex channel at 21.4 kPa: mid-wall strain 1.29, its lumen 4.85
  times wider, Algorithm 3.1 converged at each step).
  Algorithm 3.1 is the thick tube's thin-wall limit (tested) and stays the thesis' channel
  model of ``fabkit analyze channel``. For the cylindrical segment the tube is the round
  channel itself; for the ribbed slots and the pleat pockets it is the equivalent tube (see
  ``_TUBES``). The finger is its pleated section's pockets; the fish tail is the first (the
  largest) of its hollow sections under its skin, a tube for the whole tapering cavity (as
  ``control.fish.model`` takes its compliance): the thesis characterizes neither, so their
  curves are this model's extrapolation, not a reproduction.
- *bending*: the agonist side lengthens as the segment bends. Virtual work fixes this part: the
  fluid work ``p dV`` that goes into bending equals ``M d(theta)``, so ``dV = (M/p) d(theta)``
  (``= G d(theta)`` with the current gain ``G = A_end e``); it is integrated so that the
  trapezoid sums of ``p dV_bend`` and ``M d(theta)`` agree exactly. With the tip free
  ``theta_tip = theta``; blocked it is the linear clamped-plate value below (the chamber sees the
  span's rotation, the relative turn of its end walls).

**Blocking** (Fig. 3-6 bottom): a plate normal to the bending direction holds the tip's
deflection at zero and lets it slide and rotate. For the clamped beam (station stiffnesses of the
sections, span compliance scaled by ``c(p)``) under the span moment ``M`` and the plate force
``F`` at the tip, the tip deflection ``M a_M - F a_FF`` vanishes at ``F = M a_M / a_FF`` with

    a_M = sum_span w (L - x) / EI,    a_FF = sum_all w [(L - x)^2 / EI + 1 / (k G A)]

(unit-load integrals, with the Timoshenko shear term of the short, thick bodies, ``k G A`` as in
:mod:`fabkit.analysis.fem`; the span's terms scale with ``c``), and the span then turns by
``theta (1 - a_M^2 / (a_FF L_c / EI_c))``. For a uniform beam loaded over its whole length
without shear these are the classical ``F = 3 M / (2 L)`` and ``theta / 4`` (tested). ``F``
scales with ``M`` and only weakly with the stiffening (through the distribution of compliance),
so it rises mainly through the larger ``A_end(p) e(p)``. This small-deflection result is the
default; :func:`fabkit.analysis.fem.bend` with ``blocking=True`` is the large-deflection check
(at small load, where the rest geometry holds).

**Validity.** The equivalent tube is free: the restraint of a chamber by the rest of the body
(beyond its thinnest wall) and by its closed ends is not modelled, so chamber compliance and
angles are upper bounds once the lumen has grown several-fold. The ring stiffening keeps the
small-strain modulus.

**Limits** (the thesis inflated "to its maximum before the elastomer plastically deformed or to
the highest feasible bend angle"): the thick tube's ``rupture`` and ``instability`` (limit
point); ``strain_limit`` when the hoop strain of the inner surface leaves the range the
material fit was made on (its ``max_strain``: beyond it the model is an extrapolation, our
stated proxy for damage);
``max_angle`` when the free angle reaches ``max_angle_rad`` (default a half circle). The fit
range is a stricter bound than the data sheet's elongation at break (Ecoflex 00-30: fit 3.0,
break 9.0); it is kept because the model then leaves the data its coefficients were made on.

Units are SI; geometry is read in mm from the actuator and converted with :mod:`fabkit.units`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fabkit.analysis.channel import P_ATM_PA
from fabkit.analysis.fem import SHEAR_CORRECTION, SHEAR_MODULUS_RATIO
from fabkit.analysis.hyperelastic import strain_lookup
from fabkit.analysis.sections import section_properties
from fabkit.analysis.thick_tube import inflate_thick_tube
from fabkit.errors import ValidationError
from fabkit.materials import get_material
from fabkit.params import whole_number
from fabkit.units import mm3_to_m3, mm_to_m

if TYPE_CHECKING:
    from fabkit.actuators.base import Actuator

__all__ = [
    "MAX_ANGLE_RAD",
    "PRESSURE_STEPS",
    "BendingCurve",
    "ChamberModel",
    "Lumen",
    "bending_curve",
    "chamber_model",
    "hydraulic_diameter",
    "lumen_mechanics",
]

#: Default "highest feasible bend angle": a half circle of constant curvature (beyond it the
#: tip of the thesis' set-up would run back into the fixture; an assumption, not a thesis value).
MAX_ANGLE_RAD = math.pi
#: Pressure steps of the tube inflation up to the bound; 400 keep the chamber volume within
#: ~1.5 % of a 4x finer grid (checked in the tests).
PRESSURE_STEPS = 400


def hydraulic_diameter(a_mm: float, b_mm: float) -> float:
    """``4 A / P`` of an ``a x b`` rectangle (mm): the tube with the same area per wetted
    perimeter; its hoop tension is ``p D_h / 2 = 2 p A / P`` (``p r`` for a circle)."""
    return 4.0 * a_mm * b_mm / (2.0 * (a_mm + b_mm))


@dataclass(frozen=True)
class ChamberModel:
    """One pressurised side of a generated segment, everything in SI.

    ``tube_*`` is the thick-walled tube inflated to model the wall ballooning; ``tube``
    says how it was derived from the design parameters. ``EI_Nm2`` (structural, the whole
    length) and ``gain_Nm_per_Pa`` are REST values; :attr:`actuation_EI_Nm2` is the rest EI of
    the actuation law (what the quasi-static plant uses); the pressure
    dependence of both (module doc) is evaluated by :func:`bending_curve` from the lumen terms:
    ``end_wall_area_m2`` (``A_end,0``), ``lever_arm_m`` (``e_0 > 0``), ``tube_along_axis``
    (``k = 2`` and ring stiffening, else ``k = 1``), ``chamber_depth_m`` (``d_u``) and, for the
    stiffening, the chamber span's length, series ``EI_c``, mean ``EA_c`` and wall modulus.
    """

    morphology: str
    side: str
    length_m: float
    EI_Nm2: float
    gain_Nm_per_Pa: float
    chamber_volume_m3: float
    material: str
    tube_diameter_m: float
    tube_wall_m: float
    tube: str
    end_wall_area_m2: float
    lever_arm_m: float
    tube_along_axis: bool
    chamber_depth_m: float
    chamber_span_m: float
    chamber_EI_Nm2: float
    chamber_EA_N: float
    wall_modulus_pa: float
    tip_deflection_per_moment_m_per_Nm: float
    tip_compliance_in_span_m_per_N: float
    tip_compliance_outside_m_per_N: float

    @property
    def actuation_EI_Nm2(self) -> float:
        """``L EI_c / L_c``: the uniform stiffness whose angle under the moment over the whole
        length equals the span's rotation ``M L_c / EI_c`` (the actuation law's EI at rest)."""
        return self.length_m * self.chamber_EI_Nm2 / self.chamber_span_m

    @property
    def angle_per_pressure_rad_per_Pa(self) -> float:
        """Small-pressure slope ``G_0 L_c / EI_c`` (the rest geometry)."""
        return self.gain_Nm_per_Pa * self.chamber_span_m / self.chamber_EI_Nm2

    def blocking_force_per_moment(self, span_scale) -> np.ndarray:
        """Plate force over moment ``F / M = a_M c / (a_out + a_in c)`` (module doc), with
        ``c`` the span's compliance relative to rest (:attr:`Lumen.span_compliance_scale`)."""
        c = np.asarray(span_scale, float)
        a_m = self.tip_deflection_per_moment_m_per_Nm
        return (
            a_m
            * c
            / (self.tip_compliance_outside_m_per_N + self.tip_compliance_in_span_m_per_N * c)
        )

    def blocked_rotation_ratio(self, span_scale) -> np.ndarray:
        """The span's rotation with the tip on the plate over its free rotation (module doc);
        1/4 for a uniform beam loaded over its whole length."""
        c = np.asarray(span_scale, float)
        a_m = self.tip_deflection_per_moment_m_per_Nm
        a11 = self.tip_compliance_outside_m_per_N + self.tip_compliance_in_span_m_per_N * c
        return 1.0 - a_m**2 * c / (a11 * self.chamber_span_m / self.chamber_EI_Nm2)

    def to_dict(self) -> dict:
        return {
            "morphology": self.morphology,
            "side": self.side,
            "length_m": self.length_m,
            "bending_stiffness_Nm2": self.EI_Nm2,
            "actuation_gain_Nm_per_Pa": self.gain_Nm_per_Pa,
            "chamber_volume_m3": self.chamber_volume_m3,
            "material": self.material,
            "tube_diameter_m": self.tube_diameter_m,
            "tube_wall_m": self.tube_wall_m,
            "tube": self.tube,
            "end_wall_area_m2": self.end_wall_area_m2,
            "lever_arm_m": self.lever_arm_m,
            "tube_along_axis": self.tube_along_axis,
            "chamber_depth_m": self.chamber_depth_m,
            "chamber_span_m": self.chamber_span_m,
            "chamber_EI_Nm2": self.chamber_EI_Nm2,
            "chamber_EA_N": self.chamber_EA_N,
            "wall_modulus_pa": self.wall_modulus_pa,
            "actuation_EI_Nm2": self.actuation_EI_Nm2,
            "tip_deflection_per_moment_m_per_Nm": self.tip_deflection_per_moment_m_per_Nm,
            "tip_compliance_in_span_m_per_N": self.tip_compliance_in_span_m_per_N,
            "tip_compliance_outside_m_per_N": self.tip_compliance_outside_m_per_N,
        }


# --------------------------------------------------------------------------------------------
# equivalent tubes per morphology


@dataclass(frozen=True)
class _Tube:
    """The inflated tube of a chamber (mm): diameter, wall, material, whether it runs along
    the actuator (its section is the end wall) and the chamber's depth along the bending
    direction (the extent that grows with the lumen's linear stretch)."""

    diameter: float
    wall: float
    material: str
    along_axis: bool
    depth: float
    how: str


def _ribbed_tube(p) -> _Tube:
    # A slot is long across the body (channel_length, y); its x-z section is channel_thickness
    # by channel_width. The ribs between slots carry pressure on both faces (compression, no
    # hoop tension), so the hoop tension runs through the closed skin over the slot, whose
    # thickness is the channel layer minus the slot depth. The open face is bonded to the
    # constraint layer, which is thicker still: the slot deepens away from it (z).
    d = hydraulic_diameter(p.channel_thickness, p.channel_width)
    skin = p.layer_thickness - p.channel_width
    how = (
        f"slot {p.channel_thickness:g} x {p.channel_width:g} mm (D_h {d:.3g} mm), "
        f"skin {skin:.3g} mm"
    )
    return _Tube(d, skin, p.body_material, False, p.channel_width, how)


def _cylindrical_tube(p) -> _Tube:
    # The round channel itself, along the actuator. The ligament toward the axis is bonded to
    # the inner tube (Mold Star 15, E 12x the outer layer's), which does not stretch around
    # the channel: that side cannot carry the hoop strain of a ballooning lumen, so the lumen
    # balloons outward against the free outer wall, whose thickness is the tube's wall.
    r = p.channel_diameter / 2.0
    outer = p.wall_to_outline(p.channel_offset, r)
    inner = p.channel_offset - r - p.inner_layer_diameter / 2.0
    how = (
        f"channel {p.channel_diameter:g} mm, free outer wall {outer:.3g} mm "
        f"(the {inner:.3g} mm ligament to the inner tube is held by it)"
    )
    return _Tube(p.channel_diameter, outer, p.body_material, True, p.channel_diameter, how)


def _pleated_tube(p) -> _Tube:
    # A pleat pocket is long across the body (channel_length, y); its x-z section is
    # channel_thickness by channel_width. The thin skins are the pleat walls facing the gaps,
    # free to balloon (thesis 3.2.2.3); the roof above the pocket is thicker. The pocket's
    # floor sits on the web over the constraint layer: it deepens away from it (z).
    d = hydraulic_diameter(p.channel_thickness, p.channel_width)
    side_wall = (p.pleat_thickness - p.channel_thickness) / 2.0
    roof = p.side_height - p.channel_floor - p.channel_width
    wall = min(side_wall, roof)
    how = (
        f"pocket {p.channel_thickness:g} x {p.channel_width:g} mm (D_h {d:.3g} mm), "
        f"skin {wall:.3g} mm"
    )
    return _Tube(d, wall, p.body_material, False, p.channel_width, how)


def _finger_tube(p) -> _Tube:
    # The finger's pleated section is a pleated segment (FingerParams.pleated_params).
    return _pleated_tube(p.pleated_params())


def _fish_tail_tube(p) -> _Tube:
    # A tail cavity is a stack of hollow sections along x (channel_thickness thick), each
    # spanning the body's section less the skin; the first (largest) section sets the tube, as
    # control.fish.model does for the chamber compliance. The skin carries the hoop tension.
    ey, _ = p.section_extent(p.front_wall + p.channel_thickness)  # (y, z): y is the bend
    d = hydraulic_diameter(p.channel_thickness, ey)
    how = f"section {p.channel_thickness:g} x {ey:.3g} mm (D_h {d:.3g} mm), skin {p.skin:g} mm"
    return _Tube(d, p.skin, p.body_material, False, ey, how)


#: Morphology -> equivalent-tube extractor (registry, STYLE.md item 9).
_TUBES: dict[str, Callable[..., _Tube]] = {
    "ribbed": _ribbed_tube,
    "cylindrical": _cylindrical_tube,
    "pleated": _pleated_tube,
    "finger": _finger_tube,
    "fish_tail": _fish_tail_tube,
}


def chamber_model(actuator: Actuator, side: str = "agonist") -> ChamberModel:
    """The :class:`ChamberModel` of ``side`` of a generated ribbed, cylindrical, pleated,
    finger or fish-tail segment: stiffness, gain and lever arm from its sliced sections, volume
    from its chamber solids, tube from its parameters."""
    tube_of = _TUBES.get(actuator.morphology)
    if tube_of is None:
        raise ValidationError(
            f"morphology = {actuator.morphology!r}: the characterization covers "
            f"{', '.join(sorted(_TUBES))}",
            parameter="morphology",
            value=actuator.morphology,
        )
    chambers = [c for c in actuator.chambers if c.side == side]
    if not actuator.chambers:
        raise ValidationError(
            f"the {actuator.morphology} design has no chamber: nothing pressurises it, so it "
            "has no bending law",
            parameter="morphology",
            value=actuator.morphology,
        )
    if not chambers:
        have = sorted({c.side for c in actuator.chambers})
        raise ValidationError(
            f"side = {side!r}: this {actuator.morphology} segment has chambers on "
            f"{', '.join(have) or 'no side'}",
            parameter="side",
            value=side,
        )
    sections = section_properties(actuator)
    tube = tube_of(actuator.params)
    if not (tube.diameter > 0 and tube.wall > 0):
        raise ValidationError(
            f"{actuator.morphology}: the equivalent tube ({tube.how}) needs a positive diameter "
            "and wall",
            parameter=f"{actuator.morphology}.channel_width",
        )
    # the chamber's span: from the first to the last station its cross-section is in; the
    # moment acts there and the ring stiffening too
    width = sections.station_width_m()
    inside = sections.chamber_span(side)
    span = float(np.sum(width[inside]))
    ei_c = span / sections.span_compliance_rad_per_Nm(side)
    ea_c = float(np.mean(sections.EA_N[inside]))
    # clamped beam, unit loads (module doc, Blocking): tip deflection per span moment and per
    # tip force, split into the span and the rest
    # (Timoshenko: the tip force also shears the short, thick body, GA as in analysis.fem)
    arm = sections.length_m - sections.x_m
    flex = width / sections.EI_Nm2
    shear = width / (SHEAR_CORRECTION * SHEAR_MODULUS_RATIO * sections.EA_N)
    a_m = float(np.sum((arm * flex)[inside]))
    a_in = float(np.sum((arm**2 * flex + shear)[inside]))
    a_out = float(np.sum((arm**2 * flex + shear)[~inside]))
    area = sections.end_wall_area_m2(side)
    signed = sections.actuation_gain_Nm_per_Pa(side)
    # the agonist bends the tip toward the bending direction (a positive gain), the antagonist
    # away from it; a chamber that would bend its segment the other way is not modelled here
    gain = signed if side == "agonist" else -signed
    if not gain > 0:
        raise ValidationError(
            f"{actuator.morphology} {side}: its pressure moment is {signed:.3g} N m/Pa, which "
            f"bends the segment {'away from' if side == 'agonist' else 'toward'} the bending "
            "direction: the chambers' volume centroid lies on the wrong side of the neutral axis "
            "(with few pleats the centre channel dominates)",
            parameter="side",
            value=side,
            hint="more or larger chambers on the bending side, or a thinner constraint layer",
        )
    return ChamberModel(
        morphology=actuator.morphology,
        side=side,
        length_m=sections.length_m,
        EI_Nm2=sections.equivalent_EI_Nm2,
        gain_Nm_per_Pa=gain,
        chamber_volume_m3=float(mm3_to_m3(sum(c.solid.volume for c in chambers))),
        material=tube.material,
        tube_diameter_m=float(mm_to_m(tube.diameter)),
        tube_wall_m=float(mm_to_m(tube.wall)),
        tube=tube.how,
        end_wall_area_m2=area,
        lever_arm_m=gain / area,
        tube_along_axis=tube.along_axis,
        chamber_depth_m=float(mm_to_m(tube.depth)),
        chamber_span_m=span,
        chamber_EI_Nm2=ei_c,
        chamber_EA_N=ea_c,
        wall_modulus_pa=float(get_material(tube.material).youngs_modulus_pa),
        tip_deflection_per_moment_m_per_Nm=a_m,
        tip_compliance_in_span_m_per_N=a_in,
        tip_compliance_outside_m_per_N=a_out,
    )


@dataclass(frozen=True)
class Lumen:
    """The deformed lumen's mechanics on a pressure grid (module doc; arrays ``(n,)``, SI):
    end-wall area ``A_end(p)``, lever arm ``e(p)`` to the (shifted) neutral axis, the current
    gain ``A_end e`` and the series bending stiffness ``EI(p)``."""

    end_wall_area_m2: np.ndarray
    lever_arm_m: np.ndarray
    gain_Nm_per_Pa: np.ndarray
    EI_Nm2: np.ndarray
    span_compliance_scale: np.ndarray


def lumen_mechanics(model: ChamberModel, diameter_m: np.ndarray, wall_m: np.ndarray) -> Lumen:
    """``A_end``, ``e`` and ``EI`` of ``model`` with its tube's lumen at ``diameter_m`` and wall
    ``wall_m`` (the tube's lumen ``h`` and wall ``t``): the equations of the module docstring."""
    h = np.asarray(diameter_m, float)
    t = np.asarray(wall_m, float)
    h0, t0 = model.tube_diameter_m, model.tube_wall_m
    r = h / h0
    area = model.end_wall_area_m2 * (r**2 if model.tube_along_axis else r)
    y_c = model.lever_arm_m + model.chamber_depth_m / 2.0 * (r - 1.0)
    ei_c = np.full(h.shape, model.chamber_EI_Nm2)
    delta = np.zeros(h.shape)
    if model.tube_along_axis:
        a_w = math.pi * t0 * (h0 + t0)
        y0 = model.lever_arm_m
        # annulus about the neutral axis: A_w (y_c^2 + (a^2 + b^2) / 4), a = h/2, b = h/2 + t
        dj = a_w * (
            (y_c**2 + ((h / 2.0) ** 2 + (h / 2.0 + t) ** 2) / 4.0)
            - (y0**2 + ((h0 / 2.0) ** 2 + (h0 / 2.0 + t0) ** 2) / 4.0)
        )
        delta = model.wall_modulus_pa * a_w * (y_c - y0) / model.chamber_EA_N
        ei_c = model.chamber_EI_Nm2 + model.wall_modulus_pa * dj - model.chamber_EA_N * delta**2
    lever = y_c - delta
    ei = model.length_m * ei_c / model.chamber_span_m
    return Lumen(area, lever, area * lever, ei, model.chamber_EI_Nm2 / ei_c)


# --------------------------------------------------------------------------------------------
# the curve in pressure


@dataclass(frozen=True, eq=False)
class BendingCurve:
    """The model on a rising gauge-pressure grid up to the first limit (arrays ``(n,)``).

    ``chamber_volume_m3`` is the free-tip chamber volume, ``blocked_chamber_volume_m3`` the one
    with the tip against the plate; ``stopped`` is the limit that ended the grid (``"p_max"``
    when the requested bound came first). ``end_wall_area_m2``, ``lever_arm_m`` and ``EI_Nm2``
    are the deformed lumen's values (:func:`lumen_mechanics`), ``moment_Nm`` their product
    with the pressure.
    """

    model: ChamberModel
    pressure_pa: np.ndarray
    areal_stretch: np.ndarray
    hoop_strain: np.ndarray
    outer_hoop_strain: np.ndarray
    moment_Nm: np.ndarray
    angle_rad: np.ndarray
    chamber_volume_m3: np.ndarray
    blocked_chamber_volume_m3: np.ndarray
    blocking_force_n: np.ndarray
    stopped: str
    end_wall_area_m2: np.ndarray
    lever_arm_m: np.ndarray
    EI_Nm2: np.ndarray


def _first_over(values: np.ndarray, limit: float) -> int | None:
    over = np.nonzero(values > limit)[0]
    return int(over[0]) if over.size else None


def _cut(rows: dict[str, np.ndarray], key: str, limit: float) -> bool:
    """End every row where ``rows[key]`` first passes ``limit``, interpolating the last sample
    to ``rows[key] == limit`` exactly; True when it cut."""
    values = rows[key]
    cut = _first_over(values, limit)
    if cut is None or cut == 0:
        return False
    f = (limit - values[cut - 1]) / (values[cut] - values[cut - 1])
    for name, a in rows.items():
        rows[name] = np.append(a[:cut], a[cut - 1] + f * (a[cut] - a[cut - 1]))
    return True


def _bend_volume(pressure: np.ndarray, moment: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """``V_bend`` from ``dV = (M / p) d(theta)``, stepped so that the trapezoid sum of
    ``p dV`` equals that of ``M d(theta)`` exactly."""
    inc = np.diff(angle) * (moment[1:] + moment[:-1]) / (pressure[1:] + pressure[:-1])
    return np.concatenate([[0.0], np.cumsum(inc)])


def bending_curve(
    model: ChamberModel,
    p_max_pa: float,
    *,
    max_angle_rad: float = MAX_ANGLE_RAD,
    max_strain: float | None = None,
    steps: int = PRESSURE_STEPS,
) -> BendingCurve:
    """Evaluate the model (module docstring) on ``steps`` pressure increments up to
    ``p_max_pa`` or the first limit. ``max_strain`` defaults to the fit's ``max_strain``."""
    if not (math.isfinite(p_max_pa) and p_max_pa > 0):
        raise ValidationError(
            f"p_max_pa = {p_max_pa}: must be finite and > 0", parameter="p_max_pa", value=p_max_pa
        )
    if not max_angle_rad > 0:  # inf: no angle limit
        raise ValidationError(
            f"max_angle_rad = {max_angle_rad}: must be > 0",
            parameter="max_angle_rad",
            value=max_angle_rad,
        )
    if max_strain is not None and not (math.isfinite(max_strain) and max_strain > 0):
        raise ValidationError(
            f"max_strain = {max_strain}: must be a finite engineering strain > 0",
            parameter="max_strain",
            value=max_strain,
        )
    steps = whole_number("steps", steps, 1)
    lookup = strain_lookup(model.material)
    limit_strain = lookup.model.max_strain if max_strain is None else max_strain
    # the rest gain over the rest stiffness is the smallest angle per pressure (the lumen only
    # grows), so this pressure bounds the one at max_angle from above; the curve is cut there
    p_angle = max_angle_rad / model.angle_per_pressure_rad_per_Pa
    bounds = {"p_max": p_max_pa, "max_angle": p_angle}
    bound = min(bounds, key=bounds.__getitem__)
    tube = inflate_thick_tube(
        model.tube_diameter_m, model.tube_wall_m, lookup, bounds[bound], steps=steps
    )
    rows = {
        "p": tube.pressure_pa,
        "stretch": tube.area_m2 / tube.area_m2[0],
        "strain": tube.strain,
        "outer": tube.outer_strain,
        "h": tube.diameter_m,
        "t": tube.wall_m,
    }
    stopped = bound if tube.stopped == "p_max" else tube.stopped
    if stopped == "max_angle":
        stopped = "p_max"  # only a bound: the cut below decides whether the angle is reached
    if limit_strain is not None and _cut(rows, "strain", limit_strain):
        stopped = "strain_limit"
    lumen = lumen_mechanics(model, rows["h"], rows["t"])
    rows["area"], rows["lever"], rows["ei"], rows["scale"] = (
        lumen.end_wall_area_m2,
        lumen.lever_arm_m,
        lumen.EI_Nm2,
        lumen.span_compliance_scale,
    )
    rows["moment"] = rows["p"] * lumen.gain_Nm_per_Pa
    rows["angle"] = rows["moment"] * model.length_m / rows["ei"]
    if _cut(rows, "angle", max_angle_rad):
        stopped = "max_angle"
    elif stopped == "p_max" and bound == "max_angle":
        stopped = "max_angle" if rows["angle"][-1] >= max_angle_rad * (1 - 1e-9) else "p_max"
    p, moment, angle = rows["p"], rows["moment"], rows["angle"]
    wall = model.chamber_volume_m3 * rows["stretch"]
    return BendingCurve(
        model=model,
        pressure_pa=p,
        areal_stretch=rows["stretch"],
        hoop_strain=rows["strain"],
        outer_hoop_strain=rows["outer"],
        moment_Nm=moment,
        angle_rad=angle,
        chamber_volume_m3=wall + _bend_volume(p, moment, angle),
        blocked_chamber_volume_m3=wall
        + _bend_volume(p, moment, model.blocked_rotation_ratio(rows["scale"]) * angle),
        blocking_force_n=model.blocking_force_per_moment(rows["scale"]) * moment,
        stopped=stopped,
        end_wall_area_m2=rows["area"],
        lever_arm_m=rows["lever"],
        EI_Nm2=rows["ei"],
    )


def pressure_bound_pa(
    model: ChamberModel,
    dead_volume_m3: float,
    supply_m3: float,
    p_atm_pa: float = P_ATM_PA,
) -> float:
    """Upper bound on the (gauge) pressure a supply can reach: the isothermal compression of
    the dead air plus the unswollen chamber, from ``p_atm_pa``, by the whole stroke (any
    chamber growth only lowers it)."""
    gas = dead_volume_m3 + model.chamber_volume_m3
    if supply_m3 >= dead_volume_m3:
        raise ValidationError(
            f"stroke volume {supply_m3:.4g} m^3 must be less than the dead volume "
            f"{dead_volume_m3:.4g} m^3 it is swept from",
            parameter="stroke_volume_m3",
            value=supply_m3,
        )
    return p_atm_pa * (gas / (gas - supply_m3) - 1.0)
