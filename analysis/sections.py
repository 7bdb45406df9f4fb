"""Cross-section properties along a generated actuator (input to the beam models of
:mod:`fabkit.analysis.fem` and :mod:`fabkit.analysis.impedance`).

Each part's solid and each chamber is sliced at stations along x (the actuator axis). The slice
polygons give, per material, the area, its first and second moments about the bending axis; from
them, per station:

- the composite neutral axis: the modulus-weighted centroid along the bending direction,
  ``u_na = sum(E_k S_k) / sum(E_k A_k)``;
- the composite bending stiffness about it, ``EI = sum(E_k (J_k - 2 u_na S_k + u_na^2 A_k))``;
- the axial stiffness ``EA = sum(E_k A_k)`` and the mass per length ``sum(rho_k A_k)``;
- per chamber side, the chamber cross-section area (the area of the end walls the pressure acts
  on, thesis Fig. 3-3 to 3-5) and the lever arm from the neutral axis to its centroid.

Assumptions: plane sections stay plane (Euler-Bernoulli); each material is linear elastic with
its small-strain Young's modulus (``Material.youngs_modulus_pa``); parts are perfectly bonded.
Where a stiff film or constraint layer is present it dominates: in the ribbed segment the acetal
film (3 GPa against 45 kPa for Ecoflex 00-30) carries ~99.9 % of ``EA``, so the neutral axis
sits at the film, which is the thesis' reading of an "inextensible constraint layer".

Coordinates: ``u`` is the position along ``frames.bending_direction`` (the tip moves toward +u
when the agonist side is pressurised); geometry is sliced in mm and converted to SI with
:mod:`fabkit.units` before any result is formed.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from fabkit.errors import ValidationError
from fabkit.materials import get_material
from fabkit.params import whole_number
from fabkit.units import mm_to_m

if TYPE_CHECKING:
    from collections.abc import Mapping

    from fabkit.actuators.base import Actuator

log = logging.getLogger(__name__)

#: Default number of stations. The finest axial feature of the default designs is the ribbed
#: segment's 1.0 mm channel (pitch 2.8 mm over 37.8 mm); 160 stations sample it every 0.24 mm.
DEFAULT_STATIONS = 160

#: Bending direction and axis must be unit vectors perpendicular to x within this tolerance.
FRAME_TOL = 1e-6


@dataclass(frozen=True)
class SectionProperties:
    """Cross-section properties at stations along an actuator (SI; arrays of shape ``(n,)``).

    ``neutral_axis_m`` is the neutral axis' offset along the bending direction from the
    actuator's x axis. ``chamber_area_m2[side]`` is the pressurised cross-section of that side's
    chambers; ``lever_arm_m[side]`` is signed so that a positive value bends the tip toward the
    bending direction (agonist > 0, antagonist < 0); it is 0 where the side has no chamber.
    """

    morphology: str
    length_m: float
    x_m: np.ndarray
    EI_Nm2: np.ndarray
    EA_N: np.ndarray
    mass_per_length_kg_m: np.ndarray
    neutral_axis_m: np.ndarray
    area_m2: Mapping[str, np.ndarray]
    chamber_area_m2: Mapping[str, np.ndarray]
    lever_arm_m: Mapping[str, np.ndarray]
    half_depth_m: np.ndarray

    @property
    def sides(self) -> tuple[str, ...]:
        return tuple(self.chamber_area_m2)

    def station_width_m(self) -> np.ndarray:
        """Length of x each station stands for (stations are bin midpoints)."""
        return np.full(self.x_m.shape, self.length_m / self.x_m.size)

    @property
    def effective_neutral_axis_m(self) -> float:
        """Neutral axis of the stations in series: the height with zero mean axial strain under a
        uniform moment, ``integral(u_na / EI dx) / integral(dx / EI)`` (compliance-weighted)."""
        w = self.station_width_m() / self.EI_Nm2
        return float(np.sum(self.neutral_axis_m * w) / np.sum(w))

    def chamber_span(self, side: str = "agonist") -> np.ndarray:
        """Stations from the first to the last one a side's chambers are in, as a boolean mask
        (all False without chambers): where the pressure moment acts
        (:mod:`fabkit.analysis.bending`, :mod:`fabkit.analysis.fem`)."""
        stations = np.nonzero(self._side(self.chamber_area_m2, side) > 0)[0]
        inside = np.zeros(self.x_m.shape, dtype=bool)
        if stations.size:
            inside[stations[0] : stations[-1] + 1] = True
        return inside

    def span_compliance_rad_per_Nm(self, side: str = "agonist") -> float:
        """``L_c / EI_c``: the sum of ``dx / EI`` over the side's chamber span (rad per N m of a
        moment acting there; :mod:`fabkit.analysis.bending`, :mod:`fabkit.analysis.impedance`)."""
        inside = self.chamber_span(side)
        return float(np.sum((self.station_width_m() / self.EI_Nm2)[inside]))

    def end_wall_area_m2(self, side: str = "agonist") -> float:
        """Pressurised end-wall area of a side: its largest chamber cross-section."""
        return float(np.max(self._side(self.chamber_area_m2, side)))

    def effective_lever_arm_m(self, side: str = "agonist") -> float:
        """Signed offset from :attr:`effective_neutral_axis_m` to the side's chamber volume
        centroid (positive bends the tip toward the bending direction)."""
        area = self._side(self.chamber_area_m2, side)
        centroid = self.neutral_axis_m - self._side(self.lever_arm_m, side)
        return float(self.effective_neutral_axis_m - np.sum(area * centroid) / np.sum(area))

    def actuation_gain_Nm_per_Pa(self, side: str = "agonist") -> float:
        """Moment per pascal of the pressure law ``M = p A_end e`` (N m/Pa): the pressure on the
        chambers' end walls (area ``A_end``) acts at the lever arm ``e`` about the effective
        neutral axis; see :mod:`fabkit.analysis.fem` for the assumptions."""
        return self.end_wall_area_m2(side) * self.effective_lever_arm_m(side)

    @property
    def equivalent_EI_Nm2(self) -> float:
        """Series (compliance-averaged) bending stiffness, ``L / integral(dx / EI)``: the uniform
        EI with the same rotation under a uniform moment."""
        return float(self.length_m / np.sum(self.station_width_m() / self.EI_Nm2))

    @property
    def equivalent_EA_N(self) -> float:
        return float(self.length_m / np.sum(self.station_width_m() / self.EA_N))

    @property
    def mass_kg(self) -> float:
        return float(np.sum(self.mass_per_length_kg_m * self.station_width_m()))

    def _side(self, table: Mapping[str, np.ndarray], side: str) -> np.ndarray:
        if not table:
            raise ValidationError(
                f"the {self.morphology} design has no chamber: nothing pressurises it, so it "
                "has no bending law",
                parameter="morphology",
                value=self.morphology,
            )
        if side not in table:
            raise ValidationError(
                f"side = {side!r}: this {self.morphology} actuator has chambers on "
                f"{', '.join(table) or 'no side'}",
                parameter="side",
                value=side,
            )
        return table[side]

    def to_dict(self) -> dict:
        return {
            "morphology": self.morphology,
            "length_m": self.length_m,
            "x_m": self.x_m.tolist(),
            "EI_Nm2": self.EI_Nm2.tolist(),
            "EA_N": self.EA_N.tolist(),
            "mass_per_length_kg_m": self.mass_per_length_kg_m.tolist(),
            "neutral_axis_m": self.neutral_axis_m.tolist(),
            "area_m2": {k: v.tolist() for k, v in self.area_m2.items()},
            "chamber_area_m2": {k: v.tolist() for k, v in self.chamber_area_m2.items()},
            "lever_arm_m": {k: v.tolist() for k, v in self.lever_arm_m.items()},
            "equivalent_EI_Nm2": self.equivalent_EI_Nm2,
            "effective_neutral_axis_m": self.effective_neutral_axis_m,
            "actuation_gain_Nm_per_Pa": {s: self.actuation_gain_Nm_per_Pa(s) for s in self.sides},
            "mass_kg": self.mass_kg,
        }


def polygon_moments(polygons: list[np.ndarray]) -> tuple[float, float, float]:
    """Area ``A``, first moment ``S = integral(u dA)`` and second moment ``J = integral(u^2 dA)``
    of a region bounded by closed polygons in the (u, v) plane (outer loops counter-clockwise,
    holes clockwise, as manifold3d returns them); Green's theorem, vectorised per polygon."""
    area = first = second = 0.0
    for poly in polygons:
        pts = np.asarray(poly, float)
        if len(pts) < 3:
            continue
        u0, v0 = pts[:, 0], pts[:, 1]
        u1, v1 = np.roll(u0, -1), np.roll(v0, -1)
        cross = u0 * v1 - u1 * v0
        area += cross.sum() / 2.0
        first += ((u0 + u1) * cross).sum() / 6.0
        second += ((u0 * u0 + u0 * u1 + u1 * u1) * cross).sum() / 12.0
    return area, first, second


def _section_frame(actuator: Actuator) -> np.ndarray:
    """A proper rotation taking (x, y, z) to (u, v, x): u along the bending direction, the
    actuator axis onto z so that ``Manifold.slice(x)`` cuts a cross-section."""
    b = np.asarray(actuator.frames.bending_direction, float)
    ex = np.array([1.0, 0.0, 0.0])
    if abs(np.linalg.norm(b) - 1.0) > FRAME_TOL or abs(b @ ex) > FRAME_TOL:
        raise ValidationError(
            f"frames.bending_direction = {tuple(b)}: must be a unit vector perpendicular to x",
            parameter="frames.bending_direction",
            value=tuple(b),
        )
    mat = np.zeros((4, 4))
    mat[:3, :3] = np.vstack([b, np.cross(ex, b), ex])
    mat[3, 3] = 1.0
    return mat


def _modulus(material: str, part: str) -> float:
    e = get_material(material).youngs_modulus_pa
    if e is None or not e > 0:
        raise ValidationError(
            f"part {part}: material {material!r} has no Young's modulus; the section stiffness "
            "needs one",
            parameter=f"{part}.material",
            value=material,
            hint="choose a material with youngs_modulus_pa in fabkit/data/materials.toml",
        )
    return float(e)


def section_properties(actuator: Actuator, stations: int = DEFAULT_STATIONS) -> SectionProperties:
    """Slice every part and chamber of ``actuator`` at ``stations`` bin midpoints along x and
    return the composite section properties (module docstring for the formulas)."""
    stations = whole_number("stations", stations, 2)
    frame = _section_frame(actuator)
    x0, x1 = float(actuator.bounds[0][0]), float(actuator.bounds[1][0])
    length_mm = x1 - x0
    x_mm = x0 + (np.arange(stations) + 0.5) * length_mm / stations

    # per part and station: A [mm^2], S [mm^3], J [mm^4]
    n = stations
    ea = np.zeros(n)
    es = np.zeros(n)
    ej = np.zeros(n)
    rho_a = np.zeros(n)
    area_by_material: dict[str, np.ndarray] = {}
    u_lo = np.full(n, np.inf)
    u_hi = np.full(n, -np.inf)
    for part in actuator.parts:
        e = _modulus(part.material, part.name)
        rho = part.density_kg_m3
        a, s, j, lo, hi = _slice_moments(part.solid.transform(frame).manifold, x_mm)
        ea += e * a
        es += e * s
        ej += e * j
        rho_a += rho * a
        area_by_material[part.material] = area_by_material.get(part.material, 0.0) + a
        u_lo, u_hi = np.minimum(u_lo, lo), np.maximum(u_hi, hi)
    if np.any(ea <= 0):
        bad = float(x_mm[np.argmin(ea)])
        raise ValidationError(
            f"{actuator.morphology}: no load-carrying material at x = {bad:.2f} mm",
            parameter="stations",
            value=stations,
        )
    u_na = es / ea
    ei_mm = ej - 2.0 * u_na * es + u_na**2 * ea  # N mm^2 (E in Pa times mm^4 -> scaled below)

    chamber_area: dict[str, np.ndarray] = {}
    chamber_first: dict[str, np.ndarray] = {}
    for chamber in actuator.chambers:
        a, s, _, _, _ = _slice_moments(chamber.solid.transform(frame).manifold, x_mm)
        chamber_area[chamber.side] = chamber_area.get(chamber.side, 0.0) + a
        chamber_first[chamber.side] = chamber_first.get(chamber.side, 0.0) + s
    lever: dict[str, np.ndarray] = {}
    for side, a in chamber_area.items():
        centroid = np.divide(chamber_first[side], a, out=u_na.copy(), where=a > 0)
        # the pressure elongates the chamber's side, so the tip turns away from the chamber:
        # a chamber at u < u_na drives the tip toward +u (positive lever arm)
        lever[side] = mm_to_m(u_na - centroid)

    half_depth = (u_hi - u_lo) / 2.0  # thesis Fig. 6-5: the section is 2 Delta_imp thick
    log.debug("sections of %s: %d stations over %.2f mm", actuator.morphology, n, length_mm)
    mm2_to_m2 = mm_to_m(1.0) ** 2
    return SectionProperties(
        morphology=actuator.morphology,
        length_m=float(mm_to_m(length_mm)),
        x_m=mm_to_m(x_mm - x0),
        EI_Nm2=ei_mm * mm_to_m(1.0) ** 4,
        EA_N=ea * mm2_to_m2,
        mass_per_length_kg_m=rho_a * mm2_to_m2,
        neutral_axis_m=mm_to_m(u_na),
        area_m2=MappingProxyType({k: v * mm2_to_m2 for k, v in area_by_material.items()}),
        chamber_area_m2=MappingProxyType({k: v * mm2_to_m2 for k, v in chamber_area.items()}),
        lever_arm_m=MappingProxyType(lever),
        half_depth_m=mm_to_m(half_depth),
    )


def _slice_moments(manifold, x_mm: np.ndarray):
    """A, S, J (mm^2, mm^3, mm^4) and the u extent of ``manifold`` sliced at each height."""
    n = len(x_mm)
    a, s, j = np.zeros(n), np.zeros(n), np.zeros(n)
    lo, hi = np.full(n, np.inf), np.full(n, -np.inf)
    zlo, zhi = manifold.bounding_box()[2], manifold.bounding_box()[5]
    for i, x in enumerate(x_mm):
        if x < zlo or x > zhi:
            continue
        polys = [np.asarray(p, float) for p in manifold.slice(float(x)).to_polygons()]
        polys = [p for p in polys if len(p) >= 3]
        if not polys:
            continue
        a[i], s[i], j[i] = polygon_moments(polys)
        us = np.concatenate([p[:, 0] for p in polys])
        lo[i], hi[i] = us.min(), us.max()
    return a, s, j, lo, hi
