"""The common result type of every generator: :class:`Actuator`.

An actuator is named parts (solid, material, role), chambers (one closed fluid volume per
independently pressurised side), bores (openings a mold must keep free), pockets (voids for
components placed before a pour), frames (base, tip, bending plane, neutral axis) and derived
properties computed once from the geometry.
Coordinates are millimetres: x runs from the base (x = 0) to the tip; each actuator states its
bending direction and bending-plane normal.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from fabkit.errors import GeometryError
from fabkit.params import Params
from fabkit.solid import Solid, min_gap, unit_vector
from fabkit.units import mm3_to_ml

#: Roles a part may have.
PART_ROLES = (
    "soft-body",
    "constraint-layer",
    "inner-layer",
    "endplate",
    "inlet",
    "film",
    "plug",
    "interface",
)

#: How a mold keeps a bore free of its own material (see :class:`Bore`).
BORE_FITS = ("form", "locate", "open")

#: Overlap below this many mm^3 counts as touching, not overlapping (kernel round-off).
OVERLAP_TOL_MM3 = 1e-3

#: Walls thicker than this are not searched further when measuring the minimum wall.
WALL_SEARCH_MM = 5.0


@dataclass(frozen=True, eq=False)
class Part:
    """A solid made of one material with one role. Parts and chambers keep their solid as an
    STL stores it (:meth:`~fabkit.solid.Solid.for_stl`): a boolean of a long faceted fillet
    can leave vertex pairs ~1e-7 mm apart that float32 merges (fuzzed ribbed feed channels)."""

    name: str
    solid: Solid
    material: str
    role: str
    #: The density as cast (kg/m^3) when it is not the material's: a filled mix (the fish
    #: tail's rubber with glass bubbles). None: the material's.
    cast_density_kg_m3: float | None = None

    def __post_init__(self) -> None:
        if self.role not in PART_ROLES:
            raise GeometryError(f"part {self.name}: unknown role {self.role!r}")
        object.__setattr__(self, "solid", self.solid.for_stl())

    @property
    def density_kg_m3(self) -> float:
        """The part's density: as cast, else its material's."""
        if self.cast_density_kg_m3 is not None:
            return self.cast_density_kg_m3
        from fabkit.materials import get_material

        return get_material(self.material).density_kg_m3


@dataclass(frozen=True)
class Port:
    """An opening of a chamber through the outer surface (inlet, plug or pierce point)."""

    name: str
    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    diameter: float
    kind: str = "inlet"


@dataclass(frozen=True, eq=False)
class Chamber:
    """One independently pressurised fluid volume.

    ``side`` is ``"agonist"`` or ``"antagonist"``; ``direction`` points from the neutral axis
    toward the chamber, so inflating it bends the tip toward ``-direction``.
    """

    name: str
    side: str
    solid: Solid
    direction: tuple[float, float, float]
    ports: tuple[Port, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "solid", self.solid.for_stl())

    @property
    def volume_ml(self) -> float:
        return mm3_to_ml(self.solid.volume)


@dataclass(frozen=True, eq=False)
class Bore:
    """A straight opening of the actuator that a mold must keep free of its own material
    (mold material there would be locked in once the rubber or the inserts close around it).

    ``solid`` is the opening (a prism along ``pull``, mm, actuator frame) and ``pull`` the unit
    direction out of its mouth, the face furthest along ``pull``. ``fit`` says how a mold
    holds it:

    - ``"form"``: poured rubber surrounds it; a printed pin of its exact shape forms it and is
      pulled out of the mouth after curing (the finger's slip-on socket, Fig. 3-21 f);
    - ``"locate"``: it runs through inserts; a pin with a slip fit holds them on one axis
      during the pour and is pulled out first (the cylindrical segment's hollow core);
    - ``"open"``: it lies in an insert and is closed at its inner end; the mold is cut back
      around it and nothing goes in (the cylindrical segment's inlet holes).
    """

    name: str
    solid: Solid
    pull: tuple[float, float, float]
    fit: str
    note: str = ""

    def __post_init__(self) -> None:
        if self.fit not in BORE_FITS:
            raise GeometryError(f"bore {self.name}: fit {self.fit!r} not in {BORE_FITS}")
        d = unit_vector(self.pull, f"bore {self.name}: pull")
        # a pin leaves through the mouth: it must be one flat face normal to ``pull`` that
        # covers the bore's whole outline (a slanted or stepped mouth would hold the pin)
        mesh = self.solid.manifold.to_mesh64()
        verts = np.asarray(mesh.vert_properties, float)[:, :3]
        tris = verts[np.asarray(mesh.tri_verts)]
        s = tris @ d
        on_mouth = np.all(np.abs(s - s.max()) <= 1e-9, axis=1)
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        mouth_area = 0.5 * float(np.sum(normals[on_mouth] @ d))
        outline_area = self.solid.prism_along(d, 0.0, 1.0).volume  # unit-length prism
        if not mouth_area >= outline_area * (1.0 - 1e-6):
            raise GeometryError(
                f"bore {self.name}: its mouth (the face furthest along pull {self.pull}) covers "
                f"{mouth_area:.4g} of its {outline_area:.4g} mm^2 outline; it must be one flat "
                "face normal to pull"
            )

    def span(self) -> tuple[float, float]:
        """(inner end, mouth) as positions along ``pull`` (mm)."""
        verts = np.asarray(self.solid.manifold.to_mesh64().vert_properties, float)[:, :3]
        s = verts @ np.asarray(self.pull, float)
        return float(s.min()), float(s.max())


@dataclass(frozen=True, eq=False)
class Pocket:
    """A closed void in the body for a component placed before the pour that closes it over
    (the finger's bend and force sensors beneath its film, Fig. 3-21 d): not a chamber, never
    pressurised. ``solid`` is the void as the body has it (mm, actuator frame); a mold places
    the component ``insert`` (a name; ``description`` says what it is) there as an insert."""

    insert: str
    solid: Solid
    description: str


@dataclass(frozen=True)
class Frames:
    """Reference frames of an actuator (4x4 homogeneous, mm)."""

    base: np.ndarray
    tip: np.ndarray
    bending_direction: tuple[float, float, float]
    bending_plane_normal: tuple[float, float, float]
    neutral_axis_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "base": self.base.tolist(),
            "tip": self.tip.tolist(),
            "bending_direction": list(self.bending_direction),
            "bending_plane_normal": list(self.bending_plane_normal),
            "neutral_axis_offset_mm": list(self.neutral_axis_offset),
        }


def frames_along_x(length: float, bend: tuple, normal: tuple, offset=(0.0, 0.0, 0.0)) -> Frames:
    """Frames of a straight actuator whose neutral axis runs along x through ``offset``."""
    base = np.eye(4)
    base[:3, 3] = offset
    tip = base.copy()
    tip[0, 3] += length
    return Frames(base, tip, tuple(map(float, bend)), tuple(map(float, normal)), tuple(offset))


@dataclass(frozen=True, eq=False)
class Actuator:
    """A generated actuator design. Immutable; derived data is computed once."""

    morphology: str
    params: Params
    parts: tuple[Part, ...]
    chambers: tuple[Chamber, ...]
    frames: Frames
    table_box_estimate_ml: float | None = None
    notes: tuple[str, ...] = field(default=())
    bores: tuple[Bore, ...] = field(default=())
    pockets: tuple[Pocket, ...] = field(default=())

    # ---- lookups ------------------------------------------------------------------------
    def part(self, name: str) -> Part:
        for p in self.parts:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def sides(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c.side for c in self.chambers))

    # ---- derived properties -------------------------------------------------------------
    @cached_property
    def body(self) -> Solid:
        """Union of all parts (the cast and assembled actuator, cavities empty)."""
        return Solid.union_all(p.solid for p in self.parts)

    @cached_property
    def envelope(self) -> Solid:
        """Parts plus chambers: the space the actuator occupies."""
        return Solid.union_all([p.solid for p in self.parts] + [c.solid for c in self.chambers])

    @cached_property
    def bounds(self) -> np.ndarray:
        """``[[min xyz], [max xyz]]`` of all parts and chambers (no boolean needed)."""
        items = (*self.parts, *self.chambers)
        boxes = np.array([item.solid.bounds for item in items if not item.solid.is_empty])
        return np.array([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])

    @cached_property
    def dimensions_mm(self) -> dict[str, float]:
        """Outer extents: ``length`` (x), ``width`` (y), ``thickness`` (z)."""
        ext = self.bounds[1] - self.bounds[0]
        return {"length": float(ext[0]), "width": float(ext[1]), "thickness": float(ext[2])}

    @cached_property
    def chamber_volume_ml(self) -> dict[str, float]:
        """Total chamber volume per side in millilitres."""
        out: dict[str, float] = {}
        for c in self.chambers:
            out[c.side] = out.get(c.side, 0.0) + c.volume_ml
        return out

    @cached_property
    def min_wall_mm(self) -> float:
        """Thinnest wall measured on the geometry, chamber to outside (or to an unfilled bore)
        and chamber to chamber; walls over :data:`WALL_SEARCH_MM` are reported as that cap."""
        lo, hi = self.bounds
        outside = (Solid.box_between(lo - 5.0, hi + 5.0) - self.envelope).without_slivers()
        gaps = []
        for c in self.chambers:
            skin = _without_ports(c) if c.ports else c.solid
            gaps.append(min_gap(skin, outside, WALL_SEARCH_MM))
        for i, a in enumerate(self.chambers):
            for b in self.chambers[i + 1 :]:
                gaps.append(min_gap(a.solid, b.solid, WALL_SEARCH_MM))
        return float(min(gaps)) if gaps else WALL_SEARCH_MM

    def part_summary(self) -> list[dict[str, Any]]:
        """Per part: name, role, material, volume (mm^3) and mass (g) from its density (as
        cast: :attr:`Part.density_kg_m3`)."""
        rows = []
        for p in self.parts:
            density = p.density_kg_m3
            rows.append(
                {
                    "name": p.name,
                    "role": p.role,
                    "material": p.material,
                    "volume_mm3": p.solid.volume,
                    "mass_g": p.solid.volume * 1e-9 * density * 1e3,
                }
            )
        return rows

    def material_totals(self) -> dict[str, dict[str, float]]:
        """Per material: total volume (mm^3) and mass (g) over all parts made of it."""
        totals: dict[str, dict[str, float]] = {}
        for row in self.part_summary():
            entry = totals.setdefault(row["material"], {"volume_mm3": 0.0, "mass_g": 0.0})
            entry["volume_mm3"] += row["volume_mm3"]
            entry["mass_g"] += row["mass_g"]
        return totals

    @cached_property
    def mass_g(self) -> float:
        return float(sum(r["mass_g"] for r in self.part_summary()))

    def openings(self) -> dict[str, list[dict[str, Any]]]:
        """JSON-ready bores and pockets: what a mold must keep free or fill with an insert."""
        return {
            "bores": [
                {"name": b.name, "fit": b.fit, "pull": list(b.pull), "volume_mm3": b.solid.volume}
                for b in self.bores
            ],
            "pockets": [
                {"insert": q.insert, "description": q.description, "volume_mm3": q.solid.volume}
                for q in self.pockets
            ],
        }

    def summary(self) -> dict[str, Any]:
        """JSON-ready derived properties (what ``fabkit actuator show`` prints)."""
        measured = self.chamber_volume_ml
        return {
            "morphology": self.morphology,
            "params": self.params.to_dict(),
            "dimensions_mm": self.dimensions_mm,
            "chamber_volume_ml": measured,
            "table_box_estimate_ml": self.table_box_estimate_ml,
            "parts": self.part_summary(),
            "materials": self.material_totals(),
            "chambers": [
                {
                    "name": c.name,
                    "side": c.side,
                    "volume_ml": c.volume_ml,
                    "ports": [p.__dict__ for p in c.ports],
                }
                for c in self.chambers
            ],
            **self.openings(),
            "mass_g": self.mass_g,
            "min_wall_mm": self.min_wall_mm,
            "bounding_box_mm": self.bounds.tolist(),
            "frames": self.frames.to_dict(),
            "notes": list(self.notes),
        }

    # ---- checks -------------------------------------------------------------------------
    def check(self) -> list[str]:
        """Problems found on the geometry (empty when sound): every part and chamber a closed
        manifold, parts pairwise disjoint, chambers pairwise disjoint (two overlapping chambers
        would be one cavity), disjoint from parts and enclosed by them, bores and pockets empty."""
        problems: list[str] = []
        for item in [*self.parts, *self.chambers]:
            try:
                item.solid.check(item.name)
            except GeometryError as exc:
                problems.append(str(exc))
            slivers = np.flatnonzero(np.abs(item.solid.shell_volumes()) < OVERLAP_TOL_MM3)
            if len(slivers):
                problems.append(f"{item.name} has {len(slivers)} zero-volume sliver(s)")
        for i, a in enumerate(self.parts):
            for b in self.parts[i + 1 :]:
                v = (a.solid & b.solid).volume
                if v > OVERLAP_TOL_MM3:
                    problems.append(f"parts {a.name} and {b.name} overlap by {v:.4g} mm^3")
        for i, a in enumerate(self.chambers):
            for b in self.chambers[i + 1 :]:
                v = (a.solid & b.solid).volume
                if v > OVERLAP_TOL_MM3:
                    problems.append(f"chambers {a.name} and {b.name} overlap by {v:.4g} mm^3")
        voids = [(f"bore {b.name}", b.solid) for b in self.bores]
        voids += [(f"pocket {q.insert}", q.solid) for q in self.pockets]
        for label, void in voids:
            for p in self.parts:
                v = (void & p.solid).volume
                if v > OVERLAP_TOL_MM3:
                    problems.append(f"{label} is filled by part {p.name} ({v:.4g} mm^3)")
            for c in self.chambers:
                v = (void & c.solid).volume
                if v > OVERLAP_TOL_MM3:
                    problems.append(f"{label} cuts into chamber {c.name} ({v:.4g} mm^3)")
        hull = Solid.hull_of(p.solid for p in self.parts)
        for c in self.chambers:
            for p in self.parts:
                v = (c.solid & p.solid).volume
                if v > OVERLAP_TOL_MM3:
                    problems.append(f"chamber {c.name} intrudes into part {p.name} by {v:.4g} mm^3")
            outside = (c.solid - hull).volume
            if outside > OVERLAP_TOL_MM3:
                problems.append(f"chamber {c.name} pokes {outside:.4g} mm^3 outside the body")
        return problems


def _without_ports(chamber: Chamber) -> Solid:
    """The chamber minus a short plug of each port passage (so the port opening is not
    mistaken for a zero-thickness wall)."""
    cut = []
    for port in chamber.ports:
        d = np.asarray(port.direction, float)
        pos = np.asarray(port.position, float)
        depth = 3.0 * port.diameter
        lo = np.minimum(pos, pos - d * depth) - port.diameter
        hi = np.maximum(pos, pos - d * depth) + port.diameter
        cut.append(Solid.box_between(lo, hi))
    return chamber.solid.cut_all(cut)
