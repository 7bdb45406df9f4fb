"""The build sheet of a mold set: what to print, mix, melt and pour, in order (thesis 3.3).

:func:`make_build_sheet` turns a :class:`~fabkit.molds.base.MoldSet` into a frozen
:class:`BuildSheet`: per pour the material, cast volume, mass, the mix-part masses by the
material's mix ratio plus :data:`OVERFILL`, pot life and cure time; per wax core its volume, mass
and melt/pour temperatures (Process 3.3 step 4); the glass-bubble mass of a bubble-filled pour
(the SoFi tail, 3.6.1.2: 40:1 by mass for about 0.94 g/cm^3); the print volume and PLA mass per
printed part; and the process steps (Process 3.1-3.3) with these numbers attached.
:func:`build_markdown` renders ``BUILD.md``; the previews it links are drawn by
:mod:`fabkit.molds.build_preview` (its names are re-exported here). Everything is reproducible.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from fabkit import __version__
from fabkit.actuators.base import Part
from fabkit.errors import ValidationError
from fabkit.materials import Material, get_material, mix_masses
from fabkit.units import mm3_to_ml

from .base import AFTER_CAST_ROLES, MoldPart, MoldSet, Step
from .build_preview import (
    ASSEMBLED_PNG,
    CAST_COLOR,
    EXPLODE_FRACTION,
    EXPLODED_PNG,
    MOLD_ALPHA,
    ROLE_COLORS,
    SOLID_ALPHA,
    explode_distance,
    exploded_parts,
    preview_pngs,
    stages_in_order,
)
from .supplies import supplies

__all__ = [
    "ASSEMBLED_PNG",
    "CAST_COLOR",
    "EXPLODED_PNG",
    "EXPLODE_FRACTION",
    "G_PER_KG_M3_MM3",
    "MIN_OVERFILL_G",
    "MOLD_ALPHA",
    "OVERFILL",
    "PRINTED_KIND",
    "PRINTED_ROLES",
    "ROLE_COLORS",
    "SOLID_ALPHA",
    "BuildSheet",
    "FillerMix",
    "PourSheet",
    "SheetPart",
    "SheetStep",
    "WaxCore",
    "build_markdown",
    "build_sheet_files",
    "explode_distance",
    "exploded_parts",
    "filler_mix",
    "is_printed",
    "make_build_sheet",
    "overfill_g",
    "preview_pngs",
]

#: Extra mix per pour, as a fraction of the cast mass. The thesis states no figure; this covers
#: what stays on the cup walls and the stirrer, the last of a pour that will not leave the cup, and
#: degassing losses, for hand-mixed pours of 5-1000 g (our choice, a common casting allowance).
OVERFILL = 0.10
#: The least extra mix of a pour (g), when there is an overfill at all: what the cup walls and
#: the stirrer keep does not shrink with the batch, and 10 % of the cylindrical segment's 2.1 g
#: core-mold half is 0.2 g. Our choice.
MIN_OVERFILL_G = 1.0


def _up_to_tenth(grams: float) -> float:
    """``grams`` rounded up to 0.1 g (a hair of float noise over a tenth does not count)."""
    return math.ceil(round(grams * 10.0, 6)) / 10.0


def overfill_g(mass_g: float, overfill: float) -> float:
    """Extra mix for a pour of ``mass_g``: ``overfill`` of it, at least :data:`MIN_OVERFILL_G`
    (none when ``overfill`` is 0)."""
    return max(overfill * mass_g, MIN_OVERFILL_G) if overfill > 0 else 0.0


#: Kg/m^3 x mm^3 -> g.
G_PER_KG_M3_MM3 = 1e-6

#: Roles of parts that are 3D printed when their material is a plastic (the core model is a
#: ``core-mold`` part of PLA; the rubber core mold shares the role but is cast, not printed;
#: the lamination's channel-pattern plates are PLA ``core`` parts, the wax cores are not).
PRINTED_ROLES = ("mold", "core-mold", "support", "core")
PRINTED_KIND = "plastic"


def _grams(volume_mm3: float, density_kg_m3: float) -> float:
    return volume_mm3 * density_kg_m3 * G_PER_KG_M3_MM3


@dataclass(frozen=True)
class FillerMix:
    """A rubber filled with a light filler (glass bubbles), mixed by ``mass_ratio`` (rubber :
    filler by mass); masses include the overfill."""

    filler: str
    mass_ratio: float
    density_kg_m3: float
    rubber_g: float
    filler_g: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def filler_mix(
    total_g: float,
    rubber: Material,
    filler: Material,
    *,
    mass_ratio: float | None = None,
    target_density_kg_m3: float | None = None,
) -> FillerMix:
    """Split ``total_g`` of filled rubber into rubber and filler for a given rubber : filler
    ``mass_ratio`` or for a ``target_density_kg_m3`` (exactly one), by the rule of mixtures with
    additive volumes, 1/rho = w_r/rho_r + w_f/rho_f (thesis 3.6.1.2)."""
    from fabkit.actuators.fish_tail import mass_ratio_for_density, mixed_density

    if (mass_ratio is None) == (target_density_kg_m3 is None):
        raise ValidationError(
            "give exactly one of mass_ratio and target_density_kg_m3", parameter="mass_ratio"
        )
    rho_r, rho_f = rubber.density_kg_m3, filler.density_kg_m3
    if mass_ratio is None:
        mass_ratio = mass_ratio_for_density(target_density_kg_m3, rho_r, rho_f)
    density = mixed_density(rho_r, rho_f, mass_ratio)
    filler_g = total_g / (mass_ratio + 1.0)
    return FillerMix(filler.key, float(mass_ratio), density, total_g - filler_g, filler_g)


@dataclass(frozen=True)
class PourSheet:
    """One pour: cast volume and mass (at the mix density), and what to weigh out.

    ``mix_g`` is ``(part A, part B)`` of the rubber (empty for a one-part material such as wax);
    with a ``filler`` they are the rubber share. ``mix_total_g`` = mass + :func:`overfill_g` =
    sum of the mix parts (+ filler).
    """

    name: str
    order: int
    stage: str
    material: str
    material_name: str
    volume_ml: float
    density_kg_m3: float
    mass_g: float
    mix_total_g: float
    mix_ratio: tuple[float, float] | None
    mix_g: tuple[float, ...]
    filler: FillerMix | None
    pot_life_min: float | None
    cure_time_min: float | None
    notes: str = ""

    @property
    def weighed_g(self) -> tuple[float, ...]:
        """Parts A and B, then the filler if any, as the sheet prints them: each rounded up to
        the 0.1 g a kitchen scale shows, so that what is weighed is never under the cast plus
        its overfill (3.45 g printed as 3.4 g left 0.9 g over a stated 1 g least)."""
        amounts = [*self.mix_g, *((self.filler.filler_g,) if self.filler is not None else ())]
        return tuple(_up_to_tenth(m) for m in amounts)

    @property
    def weighed_total_g(self) -> float:
        """The total as the sheet prints it: the sum of :attr:`weighed_g`, so the amounts
        weighed add up to it (2.45 + 2.45 g printed "2.4 + 2.4" beside a total of "4.9"
        before); without parts, ``mix_total_g`` rounded up."""
        if not self.mix_g:
            return _up_to_tenth(self.mix_total_g)
        return round(sum(self.weighed_g), 1)

    def to_dict(self) -> dict[str, Any]:
        out = dict(self.__dict__)
        out["mix_ratio"] = list(self.mix_ratio) if self.mix_ratio is not None else None
        out["mix_g"] = list(self.mix_g)
        out["filler"] = self.filler.to_dict() if self.filler is not None else None
        out["weighed_total_g"] = self.weighed_total_g
        return out


@dataclass(frozen=True)
class WaxCore:
    """A wax core (Process 3.3 step 4): its volume and mass, and how much wax to melt (its
    share of the wax pour's total, mass plus overfill: hot wax is topped up while the core
    shrinks, 3.3.3.1)."""

    name: str
    material: str
    volume_ml: float
    mass_g: float
    melt_g: float
    pieces: int
    melt_temperature_c: float | None
    pour_temperature_c: float | None

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class SheetPart:
    """A part to print or to buy/cut (rods, films, plugs) with its volume and solid mass."""

    name: str
    stage: str
    role: str
    material: str
    volume_ml: float
    mass_g: float | None  # None: material not in the database
    extents_mm: tuple[float, float, float]
    notes: str = ""  # what the part is for (the mold set's note on it)

    def to_dict(self) -> dict[str, Any]:
        out = dict(self.__dict__)
        out["extents_mm"] = list(self.extents_mm)
        return out


@dataclass(frozen=True)
class SheetStep:
    """A process step with the quantities that belong to it."""

    number: int
    text: str
    section: str
    numbers: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {**self.__dict__, "numbers": list(self.numbers)}


@dataclass(frozen=True)
class BuildSheet:
    """Everything needed to make one mold set's actuator, computed from its geometry."""

    design: str
    morphology: str
    process: str
    overfill: float
    pours: tuple[PourSheet, ...]
    wax_cores: tuple[WaxCore, ...]
    printed: tuple[SheetPart, ...]
    other_parts: tuple[SheetPart, ...]
    steps: tuple[SheetStep, ...]
    explode_mm: Mapping[str, float]
    notes: tuple[str, ...] = ()
    supplies: tuple[str, ...] = ()  # tools and consumables the steps call for (molds.supplies)

    @property
    def print_volume_ml(self) -> float:
        return sum(p.volume_ml for p in self.printed)

    @property
    def print_mass_g(self) -> float:
        return sum(p.mass_g for p in self.printed)

    def to_dict(self) -> dict[str, Any]:
        return {
            "fabkit_version": __version__,
            "design": self.design,
            "morphology": self.morphology,
            "process": self.process,
            "overfill": self.overfill,
            "pours": [p.to_dict() for p in self.pours],
            "wax_cores": [w.to_dict() for w in self.wax_cores],
            "printed": [p.to_dict() for p in self.printed],
            "print_volume_ml": self.print_volume_ml,
            "print_mass_g": self.print_mass_g,
            "other_parts": [p.to_dict() for p in self.other_parts],
            "steps": [s.to_dict() for s in self.steps],
            "explode_mm": dict(self.explode_mm),
            "notes": list(self.notes),
            "supplies": list(self.supplies),
        }


# ---- computing the sheet -------------------------------------------------------------------


def _filler_of(ms: MoldSet, material: str) -> tuple[Material, float] | None:
    """(filler, rubber : filler mass ratio) when the design fills ``material`` with a light
    filler (the fish tail's ``body_material`` + ``filler_material`` at ``bubble_mass_ratio``)."""
    params = getattr(ms.actuator, "params", None)
    filler = getattr(params, "filler_material", None)
    ratio = getattr(params, "bubble_mass_ratio", None)
    if filler is None or ratio is None or getattr(params, "body_material", None) != material:
        return None
    return get_material(filler), float(ratio)


def pour_density_kg_m3(ms: MoldSet, pour, target: float | None = None) -> float:
    """The density ``pour`` goes in at: its rubber's, or the mix's where the design fills it
    with a light filler (the fish tail's bubble-filled body), at the design's mass ratio or at
    the ``target`` density."""
    mat = get_material(pour.material)
    filled = _filler_of(ms, pour.material)
    if filled is None:
        return mat.density_kg_m3
    return filler_mix(1.0, mat, filled[0], **_mix_by(filled, target)).density_kg_m3


def _mix_by(filled: tuple[Material, float], target: float | None) -> dict[str, float]:
    """How :func:`filler_mix` splits a filled pour: by ``target`` density, else by the
    design's mass ratio."""
    return {"target_density_kg_m3": target} if target is not None else {"mass_ratio": filled[1]}


def _pour_sheet(ms: MoldSet, pour, overfill: float, target: float | None) -> PourSheet:
    mat = get_material(pour.material)
    filled = _filler_of(ms, pour.material)
    volume = pour.volume_mm3
    density = pour_density_kg_m3(ms, pour, target)
    cast_g = _grams(volume, density)
    total = cast_g + overfill_g(cast_g, overfill)
    filler = None
    if filled is not None:
        filler = filler_mix(total, mat, filled[0], **_mix_by(filled, target))
    rubber_g = filler.rubber_g if filler is not None else total
    if mat.mix_ratio_by_mass is not None:
        mix = tuple(1000.0 * m for m in mix_masses(mat, rubber_g / 1000.0))
    else:
        mix = ()
    return PourSheet(
        name=pour.name,
        order=pour.order,
        stage=pour.stage,
        material=mat.key,
        material_name=mat.name,
        volume_ml=mm3_to_ml(volume),
        density_kg_m3=density,
        mass_g=_grams(volume, density),
        mix_total_g=total,
        mix_ratio=mat.mix_ratio_by_mass,
        mix_g=mix,
        filler=filler,
        pot_life_min=mat.pot_life_min,
        cure_time_min=mat.cure_time_min,
        notes=pour.notes,
    )


def _known_material(key: str) -> Material | None:
    """The material, or None when the database lacks it (a bought part such as a steel pin)."""
    try:
        return get_material(key)
    except ValidationError:
        return None


def _sheet_part(p: MoldPart | Part, stage: str | None = None) -> SheetPart:
    """The row of a part (a mold-set part, or an actuator part put in after casting, listed
    under ``stage``)."""
    mat = _known_material(p.material)
    volume = p.solid.volume
    return SheetPart(
        p.name,
        p.stage if stage is None else stage,
        p.role,
        mat.key if mat is not None else p.material,
        mm3_to_ml(volume),
        _grams(volume, mat.density_kg_m3) if mat is not None else None,
        tuple(float(v) for v in p.solid.extents),
        getattr(p, "notes", ""),
    )


#: The stage the build sheet names for the actuator's parts put in after casting
#: (:data:`~fabkit.molds.base.AFTER_CAST_ROLES`: the fish tail's priming plugs).
AFTER_CAST_STAGE = "after-cast"


def _after_cast_parts(ms: MoldSet) -> tuple[SheetPart, ...]:
    held = {p.name for p in ms.parts}
    return tuple(
        _sheet_part(part, AFTER_CAST_STAGE)
        for part in getattr(ms.actuator, "parts", ())
        if part.role in AFTER_CAST_ROLES and part.name not in held
    )


def is_printed(p: MoldPart) -> bool:
    """Whether a mold-set part is 3D printed (a plastic part of a printed role)."""
    mat = _known_material(p.material)
    return p.role in PRINTED_ROLES and mat is not None and mat.kind == PRINTED_KIND


def make_build_sheet(
    ms: MoldSet,
    *,
    design_name: str | None = None,
    overfill: float = OVERFILL,
    target_density_kg_m3: float | None = None,
) -> BuildSheet:
    """The build sheet of ``ms``. ``target_density_kg_m3`` overrides the design's filler ratio
    for bubble-filled pours (the bubble mass is then found from the densities)."""
    if not 0 <= overfill < 1:
        raise ValidationError(
            f"overfill = {overfill:g}: must be a fraction in [0, 1)",
            parameter="overfill",
            value=overfill,
        )
    pours = tuple(
        _pour_sheet(ms, p, overfill, target_density_kg_m3)
        for p in sorted(ms.pours, key=lambda q: (q.order, q.name))
    )
    cores = []
    for p in ms.parts:
        mat = _known_material(p.material)
        if p.role != "core" or mat is None or mat.kind != "wax":
            continue
        mass = _grams(p.volume_mm3, mat.density_kg_m3)
        cores.append(
            WaxCore(
                p.name,
                mat.key,
                mm3_to_ml(p.volume_mm3),
                mass,
                mass + overfill_g(mass, overfill),
                len(p.solid.components()),
                mat.melt_temperature_c,
                mat.pour_temperature_c,
            )
        )
    cores = _melt_shares(cores, pours)
    printed = tuple(_sheet_part(p) for p in ms.parts if is_printed(p))
    others = tuple(
        _sheet_part(p)
        for p in ms.parts
        if not is_printed(p) and p.role in ("insert", "film", "support")
    ) + _after_cast_parts(ms)
    steps = _annotate_steps(ms.steps, pours, tuple(cores), overfill)
    morphology = getattr(ms.actuator, "morphology", None) or ms.design
    return BuildSheet(
        design=design_name if design_name is not None else ms.design,
        morphology=morphology,
        process=ms.process,
        overfill=overfill,
        pours=pours,
        wax_cores=tuple(cores),
        printed=printed,
        other_parts=others,
        steps=steps,
        explode_mm={s: explode_distance(ms, s) for s in stages_in_order(ms)},
        # the checks' reports a technician acts on at the bench (the draft ones are the
        # release the steps already spray)
        notes=tuple(ms.notes)
        + tuple(
            w["message"]
            for w in (ms.report.warnings if ms.report is not None else ())
            if w["code"] == "ceiling"
        ),
        supplies=supplies(
            ms,
            [s.text for s in steps],
            oven_c=min((c.melt_temperature_c for c in cores if c.melt_temperature_c), default=None),
        ),
    )


def _melt_shares(cores: list[WaxCore], pours) -> list[WaxCore]:
    """Each core's wax to melt as its share (by mass) of what the pour of that wax weighs out:
    the wax is melted in one pot, so the cores' amounts add up to the pour table's total (the
    pleated core said 4.4 g beside the table's 5.0 g, the 1 g least overfill counted once)."""
    from dataclasses import replace

    out = []
    for c in cores:
        pour = next((q for q in pours if q.material == c.material), None)
        mine = sum(k.mass_g for k in cores if k.material == c.material)
        if pour is None or mine <= 0:
            out.append(c)
            continue
        out.append(replace(c, melt_g=pour.mix_total_g * c.mass_g / mine))
    return out


def _mix_text(p: PourSheet, overfill: float) -> str:
    extra = p.mix_total_g - p.mass_g
    # the least overfill in grams as the printed numbers give it (rounded-up parts included)
    shown = round(p.weighed_total_g, 1) - round(p.mass_g, 1)
    pct = f"{100 * overfill:g} %" if extra <= overfill * p.mass_g + 1e-9 else f"{shown:.1f} g"
    if p.mix_g:
        ratio = ":".join(f"{r:g}" for r in p.mix_ratio)
        basis = get_material(p.material).mix_ratio_basis
        text = (
            f"weigh {p.weighed_g[0]:.1f} g part A + {p.weighed_g[1]:.1f} g part B of "
            f"{p.material_name} "
            f"({ratio} by mass"
            + (
                f": the data sheet gives {ratio} by {basis}, weighed here at equal part densities"
                if basis is not None
                else ""
            )
        )
        if p.filler is not None:
            f = p.filler
            text += (
                f"), then stir in {p.weighed_g[2]:.1f} g {get_material(f.filler).name} "
                f"({f.mass_ratio:.3g}:1 rubber : filler by mass, mix density "
                f"{f.density_kg_m3 / 1000:.3f} g/cm^3"
            )
        text += f"; {p.weighed_total_g:.1f} g in all, {pct} over the {p.mass_g:.1f} g cast)"
    else:
        text = f"{p.weighed_total_g:.1f} g of {p.material_name} ({p.mass_g:.1f} g cast + {pct})"
    if p.pot_life_min is not None:
        text += f"; pot life {p.pot_life_min:g} min"
    return text


#: Volumes quoted in a step: a number followed by "ml", or a list of them ("5.6 and 5.6 ml").
_VOLUMES_RE = re.compile(r"(\d+(?:\.\d+)?)(?=(?:\s*(?:,|and)\s*\d+(?:\.\d+)?)*\s*ml\b)")


def _annotate_steps(
    steps: tuple[Step, ...],
    pours: tuple[PourSheet, ...],
    cores: tuple[WaxCore, ...],
    overfill: float,
) -> tuple[SheetStep, ...]:
    """Attach each pour's numbers to its steps, in pour order. A step quoting a pending pour's
    volume (in ml, as the process writes it: one decimal) pours it (cast mass, cure time); a
    step naming the material of a pour not yet mixed is its mix step (mix masses, filler, pot
    life), and a pour with no earlier mix step gets its mix where it is poured. Wax pours are
    described by the cores (volume, mass, temperatures) in the steps naming the wax. A step that
    pours a material mixes nothing else of it; several pours of one unfilled material in one
    step share one mix (the lamination's channel layers, a tray's pockets)."""
    pending = [p for p in pours if get_material(p.material).kind != "wax"]
    mixed: set[str] = set()
    out = []
    for step in steps:
        numbers: list[str] = []
        quoted = _VOLUMES_RE.findall(step.text)
        poured = []
        for value in quoted:
            hit = next((p for p in pending if f"{p.volume_ml:.1f}" == value), None)
            if hit is not None:
                pending.remove(hit)
                poured.append(hit)
        # a step that pours a material mixes only what it pours
        done = {p.material for p in poured}
        named = [
            p
            for p in pending
            if p.material_name in step.text and p.name not in mixed and p.material not in done
        ]
        # several pours of one unfilled material in one step (a tray's pockets) share a mix
        batches = {}
        for q in poured:
            if q.name not in mixed and q.filler is None:
                batches.setdefault(q.material, []).append(q)
        for batch in batches.values():
            if len(batch) > 1:
                numbers.append(
                    f"{' + '.join(q.name for q in batch)}: {_mix_text(_one_mix(batch), overfill)}"
                )
                mixed.update(q.name for q in batch)
        for p in sorted({q.name: q for q in [*named[:1], *poured]}.values(), key=_order):
            if p.name not in mixed:
                numbers.append(f"{p.name}: {_mix_text(p, overfill)}")
                mixed.add(p.name)
            if p in poured:
                cure = f"; cure {p.cure_time_min:g} min" if p.cure_time_min is not None else ""
                numbers.append(
                    f"{p.name}: pour {p.volume_ml:.2f} ml = {p.mass_g:.1f} g "
                    f"({p.density_kg_m3 / 1000:.3f} g/cm^3){cure}"
                )
        for c in cores:
            if get_material(c.material).name in step.text:
                temps = ""
                if c.melt_temperature_c is not None and c.pour_temperature_c is not None:
                    temps = (
                        f"; melts at {c.melt_temperature_c:g} degC, pour at "
                        f"{c.pour_temperature_c:g} degC"
                    )
                numbers.append(
                    f"{c.name}: {c.volume_ml:.2f} ml = {c.mass_g:.1f} g in {c.pieces} piece(s); "
                    f"melt {_up_to_tenth(c.melt_g):.1f} g to top up while it shrinks{temps}"
                )
        out.append(SheetStep(step.number, step.text, step.section, tuple(numbers)))
    return tuple(out)


def _one_mix(batch: list[PourSheet]) -> PourSheet:
    """The pours of ``batch`` (one unfilled material) as one mix: masses summed."""
    return replace(
        batch[0],
        name=" + ".join(q.name for q in batch),
        volume_ml=sum(q.volume_ml for q in batch),
        mass_g=sum(q.mass_g for q in batch),
        mix_total_g=sum(q.mix_total_g for q in batch),
        # what each pour's row weighs, added: the shared cup holds the pours table's amounts
        # (7.1 + 7.1 g beside rows of 3.6 + 3.6 g each, from rounding the sum up once)
        mix_g=tuple(sum(parts) for parts in zip(*(q.weighed_g[:2] for q in batch), strict=True)),
    )


def _order(p: PourSheet) -> tuple[int, str]:
    return (p.order, p.name)


# ---- BUILD.md ------------------------------------------------------------------------------


def _opt(value: float | None, fmt: str = "g") -> str:
    return "-" if value is None else format(value, fmt)


def build_markdown(sheet: BuildSheet) -> str:
    """``BUILD.md``: previews, pours, wax cores, printed parts, other parts and the steps."""
    pct = f"{100 * sheet.overfill:g} %"
    lines = [
        f"# Build sheet: {sheet.design} ({sheet.morphology}) by {sheet.process}",
        "",
        "Every quantity is computed from the generated geometry and the materials database "
        "(`fabkit materials show KEY` gives the sources). Molds and cores are in `molds/` "
        "(`molds/manifest.json`; re-check with `fabkit mold check molds`).",
        "",
        f"![assembled mold set]({ASSEMBLED_PNG})",
        "",
        f"![exploded mold set]({EXPLODED_PNG})",
        "",
        "Colours: "
        + ", ".join(f"{role} {color.removeprefix('tab:')}" for role, color in ROLE_COLORS.items())
        + f", cast {CAST_COLOR.removeprefix('tab:')}. Exploded view: each withdrawn part moves "
        "along its pull direction by the stated step times its rank among the parts leaving the "
        "same way ("
        + ", ".join(f"{stage}: {d:g} mm" for stage, d in sheet.explode_mm.items())
        + "); parts with no pull direction (wax cores, embedded parts) stay in place.",
        "",
        "## Pours",
        "",
        f"Mix masses include a {pct} overfill, at least {MIN_OVERFILL_G:g} g a pour (cup walls, "
        "stirrer, degassing).",
        "",
        "| # | pour | stage | material | volume [ml] | density [g/cm^3] | mass [g] | "
        "part A [g] | part B [g] | filler [g] | total to mix [g] | pot life [min] | "
        "cure [min] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in sheet.pours:
        a, b = (f"{m:.1f}" for m in p.weighed_g[:2]) if p.mix_g else ("-", "-")
        fill = f"{p.weighed_g[2]:.1f}" if p.filler is not None else "-"
        lines.append(
            f"| {p.order} | {p.name} | {p.stage} | {p.material_name} | {p.volume_ml:.2f} | "
            f"{p.density_kg_m3 / 1000:.3f} | {p.mass_g:.1f} | {a} | {b} | {fill} | "
            f"{p.weighed_total_g:.1f} | {_opt(p.pot_life_min)} | {_opt(p.cure_time_min)} |"
        )
    for p in sheet.pours:
        if p.filler is not None:
            f = p.filler
            lines += [
                "",
                f"{p.name}: {sum(p.weighed_g[:2]):.1f} g {p.material_name} with "
                f"{p.weighed_g[2]:.1f} g "
                f"{get_material(f.filler).name} ({f.mass_ratio:.3g}:1 by mass) gives "
                f"{f.density_kg_m3 / 1000:.3f} g/cm^3 by the rule of mixtures (thesis 3.6.1.2: "
                "40:1 for 0.94 g/cm^3, neutral buoyancy in salt water).",
            ]
    if sheet.wax_cores:
        lines += [
            "",
            "## Wax cores",
            "",
            "| core | material | pieces | volume [ml] | mass [g] | melt [g] | melts at [degC] "
            "| pour at [degC] |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for c in sheet.wax_cores:
            lines.append(
                f"| {c.name} | {get_material(c.material).name} | {c.pieces} | {c.volume_ml:.2f} "
                f"| {c.mass_g:.1f} | {_up_to_tenth(c.melt_g):.1f} | {_opt(c.melt_temperature_c)} | "
                f"{_opt(c.pour_temperature_c)} |"
            )
    lines += [
        "",
        "## Printed parts",
        "",
        "Masses are for solid (100 % infill) prints, an upper bound.",
        "",
        "| part | stage | role | material | size [mm] | volume [ml] | mass [g] | notes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in sheet.printed:
        lines.append(_part_row(p))
    lines.append(f"| total | | | | | {sheet.print_volume_ml:.1f} | {sheet.print_mass_g:.1f} | |")
    if sheet.other_parts:
        lines += [
            "",
            "## Other parts (cut, bought or made beforehand)",
            "",
            "| part | stage | role | material | size [mm] | volume [ml] | mass [g] | notes |",
            "|---|---|---|---|---|---|---|---|",
        ]
        lines += [_part_row(p) for p in sheet.other_parts]
    if sheet.supplies:
        lines += ["", "## Tools and supplies", "", *(f"- {item}" for item in sheet.supplies)]
    lines += ["", "## Steps", ""]
    lives = [p.pot_life_min for p in sheet.pours if p.pot_life_min is not None]
    if sheet.printed and lives:
        # the steps follow the thesis' process, which mixes before it names the printed molds
        lines += [
            f"Before step 1, print all {len(sheet.printed)} parts under Printed parts: mixed "
            f"rubber is workable for as little as {min(lives):g} min.",
            "",
        ]
    for s in sheet.steps:
        where = f" ({s.section})" if s.section else ""
        lines.append(f"{s.number}. {s.text}{where}")
        lines += [f"   - {n}" for n in s.numbers]
    if sheet.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in sheet.notes]
    lines += ["", f"Made by fabkit {__version__}.", ""]
    return "\n".join(lines)


def _part_row(p: SheetPart) -> str:
    size = " x ".join(f"{v:.1f}" for v in p.extents_mm)
    mat = _known_material(p.material)
    return (
        f"| {p.name} | {p.stage} | {p.role} | {mat.name if mat is not None else p.material} | "
        f"{size} | {p.volume_ml:.2f} | {_opt(p.mass_g, '.1f')} | {p.notes.replace('|', '/')} |"
    )


def build_sheet_files(
    ms: MoldSet, *, design_name: str | None = None, previews: bool = True, **kwargs: Any
) -> tuple[BuildSheet, dict[str, bytes]]:
    """The sheet and its files: ``BUILD.md`` and (with ``previews``) the two PNGs."""
    sheet = make_build_sheet(ms, design_name=design_name, **kwargs)
    files = {"BUILD.md": build_markdown(sheet).encode()}
    if previews:
        files.update(preview_pngs(ms))
    return sheet, files
