"""Result types of every casting process: :class:`MoldPart`, :class:`Pour`, :class:`MoldSet`.

A part's solid is stored in its file (print) frame, the frame its STL is written in; its
``placement`` (4x4, mm) maps that frame into the assembled frame of its ``stage`` (the assembly
it belongs to: ``"cast"`` for the assembly the actuator is poured in, other names for auxiliary
assemblies such as the box in which a lost-wax core mold is cast). The assembled frame of the
``cast`` stage is the pour frame: +z points up, against gravity.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from fabkit.errors import GeometryError
from fabkit.solid import Solid

#: Roles a mold-set part may have.
MOLD_ROLES = ("mold", "core", "core-mold", "insert", "film", "support")

#: A part is a sheet when its thickness is at most this fraction of its smaller other extent
#: (the film a lost-wax mold is split on, a part cut from sheet).
SHEET_THICKNESS_RATIO = 0.05


def cut_from_sheet(role: str, material: str, solid: Solid) -> bool:
    """Whether a part is laser-cut from sheet, so its outline is exported as DXF/SVG: a film,
    or a thin plastic insert (the fish tail's acetal head constraint; 3.6.1.2: "Both
    constraint layers are laser-cut")."""
    from fabkit.materials import all_materials

    if role == "film":
        return True
    plastics = {m.key for m in all_materials() if m.kind == "plastic"}
    if role not in ("insert", "constraint-layer") or material not in plastics:
        return False  # a bought component (the finger's sensors) names no database material
    ext = np.sort(solid.extents)
    return bool(ext[0] <= SHEET_THICKNESS_RATIO * ext[1])


#: The stage of the assembly in which the actuator itself is poured.
CAST_STAGE = "cast"
#: The material of every printed part (molds, trays, core models, supports): PLA; the thesis
#: prints on a Fortus 400mc (footnotes 1 and 6).
PRINT_MATERIAL = "pla"

#: Named print orientations: rotation applied to the assembled solid before it is laid on the
#: bed (the part is then moved so its bounding box starts at the bed origin).
ORIENTATIONS: dict[str, np.ndarray] = {
    "as-assembled": np.eye(3),
    "flipped": np.diag([1.0, -1.0, -1.0]),  # 180 deg about x: the top face goes on the bed
    "on-side": np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]),  # +90 deg about x
    "on-other-side": np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]),  # -90 deg about x
}


def box_corners(lo, hi) -> np.ndarray:
    """The eight corners (8 x 3) of the axis-aligned box from ``lo`` to ``hi``."""
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float
    )


def print_transform(solid_assembled: Solid, orientation: str | np.ndarray) -> np.ndarray:
    """4x4 transform from the assembled frame to the print frame for ``orientation`` (a name
    from :data:`ORIENTATIONS` or a 4x4 matrix): rotate, then put the bounds' minimum at 0."""
    if isinstance(orientation, str):
        if orientation not in ORIENTATIONS:
            raise GeometryError(
                f"unknown print orientation {orientation!r}; known: {', '.join(ORIENTATIONS)}"
            )
        mat = np.eye(4)
        mat[:3, :3] = ORIENTATIONS[orientation]
    else:
        mat = np.asarray(orientation, float).reshape(4, 4).copy()
    lo = solid_assembled.transform(mat).bounds[0]
    mat[:3, 3] -= lo
    return mat


#: Roles of an actuator's parts that are not cast in: removable plugs, inserted after melt-out
#: and priming (thesis 4.5).
AFTER_CAST_ROLES = ("plug",)


@dataclass(frozen=True, eq=False)
class MoldPart:
    """One object of a mold set (printed mold, wax core, rod, silicone core mold, ...).

    ``pull_direction`` is a unit vector in the assembled frame along which the part leaves the
    assembly, or ``None`` for parts that are not withdrawn rigidly (a wax core melts out, a
    silicone core mold is peeled). Parts leave in increasing ``withdraw_order``.
    """

    name: str
    solid: Solid
    role: str
    material: str
    print_orientation: str
    placement: np.ndarray
    pull_direction: tuple[float, float, float] | None = None
    withdraw_order: int = 0
    stage: str = CAST_STAGE
    notes: str = ""

    def __post_init__(self) -> None:
        if self.role not in MOLD_ROLES:
            raise GeometryError(
                f"mold part {self.name}: unknown role {self.role!r}; known: {', '.join(MOLD_ROLES)}"
            )
        mat = np.asarray(self.placement, float)
        if mat.shape != (4, 4):
            raise GeometryError(f"mold part {self.name}: placement must be 4x4, got {mat.shape}")
        object.__setattr__(self, "placement", mat)
        if self.pull_direction is not None:
            d = np.asarray(self.pull_direction, float)
            n = float(np.linalg.norm(d))
            if not np.isfinite(n) or n < 1e-12:
                raise GeometryError(f"mold part {self.name}: pull direction must be non-zero")
            object.__setattr__(self, "pull_direction", tuple(float(v) for v in d / n))

    @staticmethod
    def from_assembled(
        name: str,
        solid: Solid,
        role: str,
        material: str,
        *,
        orientation: str = "as-assembled",
        pull: tuple[float, float, float] | None = None,
        order: int = 0,
        stage: str = CAST_STAGE,
        notes: str = "",
    ) -> MoldPart:
        """A part given in the assembled frame; it is stored laid on the bed in ``orientation``,
        cleaned for float32 there (:meth:`~fabkit.solid.Solid.for_stl`)."""
        to_print = print_transform(solid, orientation)
        return MoldPart(
            name,
            solid.transform(to_print).for_stl(),
            role,
            material,
            orientation,
            np.linalg.inv(to_print),
            pull,
            order,
            stage,
            notes,
        )

    @cached_property
    def assembled(self) -> Solid:
        """The solid in the assembled frame of its stage."""
        return self.solid.transform(self.placement)

    @property
    def volume_mm3(self) -> float:
        return self.solid.volume

    def moved(self, offset) -> MoldPart:
        """A copy displaced by ``offset`` (mm) in the assembled frame."""
        from dataclasses import replace

        shift = np.eye(4)
        shift[:3, 3] = offset
        return replace(self, placement=shift @ self.placement)


@dataclass(frozen=True)
class Pour:
    """One pour, in order: a material filling ``solid`` (assembled frame of ``stage``, +z up).
    ``removed`` names the stage's parts not in place during it: taken out before it (the core
    model and the lid before the wax goes into the rubber core mold) or laid in only after it
    has cured (a sheet nothing holds, laid on the pour that stops under it); every
    other part of the stage is in place.
    ``upside_down``: the stage is turned over (180 deg about x) for this pour, so up is -z of
    its frame (the rubber core mold is poured onto the plate that lies on top as the wax goes
    in)."""

    name: str
    material: str
    solid: Solid
    order: int
    stage: str = CAST_STAGE
    notes: str = ""
    removed: tuple[str, ...] = ()
    upside_down: bool = False

    @property
    def as_poured(self) -> np.ndarray:
        """The 4x4 turn from the pour's stage frame into the frame it is poured in (+z up)."""
        return np.diag([1.0, -1.0, -1.0, 1.0]) if self.upside_down else np.eye(4)

    @property
    def volume_mm3(self) -> float:
        return self.solid.volume

    @property
    def mass_g(self) -> float:
        """Mass from the material's density (kg/m^3 * mm^3 * 1e-6 = g)."""
        from fabkit.materials import get_material

        return self.volume_mm3 * get_material(self.material).density_kg_m3 * 1e-6

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "material": self.material,
            "order": self.order,
            "stage": self.stage,
            "volume_mm3": self.volume_mm3,
            "mass_g": self.mass_g,
            "notes": self.notes,
            "removed": list(self.removed),
            "upside_down": self.upside_down,
        }


@dataclass(frozen=True)
class OpenFace:
    """A region of the cast surface that legitimately touches no mold (pour surface, port):
    the cast-surface points inside the axis-aligned box ``lo``..``hi`` (assembled frame)."""

    name: str
    kind: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def contains(self, points: np.ndarray) -> np.ndarray:
        lo, hi = np.asarray(self.lo), np.asarray(self.hi)
        return np.all((points >= lo) & (points <= hi), axis=1)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind, "lo": list(self.lo), "hi": list(self.hi)}


@dataclass(frozen=True)
class Step:
    """A numbered process step (``section`` names the thesis process step it instantiates)."""

    number: int
    text: str
    section: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"number": self.number, "text": self.text, "section": self.section}


@dataclass(frozen=True, eq=False)
class MoldSet:
    """Everything a process makes from one actuator design.

    ``cast`` is the designed cast part (the union of the actuator parts poured in this process)
    and ``chambers`` the designed cavities, both in the assembled frame of the cast stage;
    ``cast_placement`` maps the actuator frame to that frame. ``core_spaces`` are the spaces
    outside the chambers that a core holds open for a part put in after casting (the fish
    tail's priming plugs: their bores are wax); the cores must fill chambers and these.
    ``report`` is filled by :func:`fabkit.molds.verify.verify` (``with_report``).
    """

    design: str
    process: str
    actuator: Any
    parts: tuple[MoldPart, ...]
    cast: Solid
    cast_placement: np.ndarray
    chambers: tuple[tuple[str, Solid], ...]
    pours: tuple[Pour, ...]
    open_faces: tuple[OpenFace, ...] = ()
    steps: tuple[Step, ...] = ()
    features: Any = None
    report: Any = None
    notes: tuple[str, ...] = field(default=())
    core_spaces: tuple[tuple[str, Solid], ...] = ()

    def part(self, name: str) -> MoldPart:
        for p in self.parts:
            if p.name == name:
                return p
        raise KeyError(name)

    def stage_parts(self, stage: str = CAST_STAGE) -> tuple[MoldPart, ...]:
        return tuple(p for p in self.parts if p.stage == stage)

    @property
    def stages(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(p.stage for p in self.parts))

    def with_parts(self, parts: tuple[MoldPart, ...]) -> MoldSet:
        """A copy with other parts (the report is dropped: it no longer applies)."""
        return _replace(self, parts=tuple(parts), report=None)

    def with_part(self, name: str, part: MoldPart) -> MoldSet:
        """A copy with part ``name`` replaced by ``part`` (report dropped)."""
        return self.with_parts(tuple(part if p.name == name else p for p in self.parts))

    def assembled_parts(self) -> dict[str, Solid]:
        """Part name -> solid in the assembled frame of its stage."""
        return {p.name: p.assembled for p in self.parts}

    def with_report(self, report: Any) -> MoldSet:
        return _replace(self, report=report)


def _replace(ms: MoldSet, **changes: Any) -> MoldSet:
    from dataclasses import replace

    return replace(ms, **changes)
