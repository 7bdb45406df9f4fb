"""Lost-wax casting (thesis Process 3.3, Fig. 3-11 A-H for the pleated gripper, Fig. 3-12 and
3-17 for the fish tail) from any actuator with chambers.

Two stages, both in the pour frame (+z up; for a one-sided design the chambers point down so
the stiffer constraint layer can be poured last, on top):

- ``core-mold`` (steps A-B): the printed core model (chambers plus the support-rod passages,
  which run on through the end walls into the core seats) standing on a printed plate in a
  printed frame; the Mold Star 30 rubber mold cast around it (thesis footnote 14) in two halves
  split on the rods' axes, so that the model and then the wax core with its rod lift out;
  the beeswax core is poured into it around the carbon rod.
- ``cast`` (steps C-H): the outer mold split on the plane through the rod axis into a bottom
  (carrying the pleats or ribs) and an upper half open at the pour face, both with half core
  seats holding the rod, conical alignment keys and clamp ears; one wax core and rod per
  chamber inside; the soft-body
  pour (D) and the optional stiffer constraint-layer pour on top (E); melt-out and plug/tube
  steps (G-H).

A film sheet that leaves the cast (the fish tail's centre constraint and caudal fin) is clamped
between two halves split on its mid-plane (Fig. 3-12 C); that cast is poured inlet end up, the
rods standing in a bridge over the open face and in spacers beside the sheet. Removable priming
plugs are not cast in: their bores are wax, the plugs go in after priming (thesis 4.5). Each
bore the actuator declares (:class:`~fabkit.actuators.base.Bore`) gets a pin pulled out of its
mouth, or room left in the halves: the finger's slip-on socket is formed by an insert (Fig. 3-21
f), the cylindrical segment's hollow core is held by a mandrel. The components in the actuator's
pockets are placed before the pour that closes them (the finger's sensors, glued onto the film
before the second pour, Fig. 3-21 d); the wax is melted out of the first layer before that pour,
so the sensors see neither the oven nor the boiling water (Fig. 3-21).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from fabkit.actuators.base import Actuator, Bore, Chamber
from fabkit.errors import ValidationError
from fabkit.solid import DEFAULT_SEGMENTS, Solid

from .base import (
    AFTER_CAST_ROLES,
    CAST_STAGE,
    PRINT_MATERIAL,
    SHEET_THICKNESS_RATIO,
    MoldPart,
    MoldSet,
    OpenFace,
    Pour,
    box_corners,
    cut_from_sheet,
)
from .core_layout import core_mold_layout, pour_openings
from .features import (
    MoldFeatures,
    clamp_ears,
    footprint,
    key_positions,
    key_solids,
    split_at,
)
from .lost_wax_steps import (
    CORE_STAGE,
    ROD,
    WAX,
    _closing_pour,
    _core_mold_stage,
    _rod_radius,
    _steps,
)
from .support_rods import AXIS_OFFSET_TOL_MM, blind_rod, grown_rod, support_rod
from .trays import TRAY_STAGE, castable, top_face, trays_for

log = logging.getLogger(__name__)

#: Actuator part roles that are poured in the lost-wax mold; other parts are placed as inserts.
POURED_ROLES = ("soft-body", "constraint-layer", "inner-layer")


#: The wax is cut this much wider than the rod (mm), well below a printer's resolution.
WAX_ROD_GAP_MM = 0.01


#: A layer spans the body when it reaches the body's bounds within this (mm).
SPAN_TOL_MM = 1e-6

#: Notches cut for loose pieces run this far into the cast (which is cavity anyway), so their
#: end faces never coincide with the cast's.
NOTCH_PAST_MM = 0.5
#: A bore's pin (socket insert, core mandrel) reaches this far out of the block: a handle to
#: pull it by (printed, so any length; 10 mm takes a grip).
PIN_HANDLE_MM = 10.0

#: Pour surface band: cast-surface points this close below the top face are on the open face.
OPEN_FACE_BAND_MM = 1e-3


def make(
    actuator: Actuator, features: MoldFeatures | None = None, *, segments: int = DEFAULT_SEGMENTS
) -> MoldSet:
    """The lost-wax mold set of ``actuator`` (unverified; see :func:`fabkit.molds.verify`)."""
    f = features if features is not None else MoldFeatures()
    if not actuator.chambers:
        raise ValidationError(
            f"lost-wax casting needs a chamber to make a core; the {actuator.morphology} design "
            "has none",
            parameter="process",
            value="lost-wax",
            hint=f"its parts are printed as they are: fabkit actuator export {actuator.morphology}",
        )
    layout = _layout(actuator)
    to_pour = layout.to_pour

    def place(s: Solid) -> Solid:
        return s.transform(to_pour)

    poured = [p for p in actuator.parts if p.role in POURED_ROLES]
    if not poured:
        raise ValidationError(
            f"the {actuator.morphology} design has no part to pour (roles {POURED_ROLES})",
            parameter="process",
            value="lost-wax",
        )
    layers, premade = _pour_layers([(p, place(p.solid)) for p in poured])
    # removable plugs are inserted after melt-out and priming (thesis 4.5): their bores are wax
    plugs = [p for p in actuator.parts if p.role in AFTER_CAST_ROLES]
    embedded = [
        (p, place(p.solid))
        for p in actuator.parts
        if p.role not in POURED_ROLES and p.role not in AFTER_CAST_ROLES
    ]
    embedded += premade
    sensors = _pocket_inserts(actuator, place)
    cast = Solid.union_all(s for layer in layers for _, s in layer)
    chambers = tuple((c.name, place(c.solid)) for c in actuator.chambers)

    rods, notes = [], []
    boxes = [cast.bounds, *(s.bounds for _, s in embedded)]
    held = np.array([np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)])
    for c in actuator.chambers:
        if not c.ports:
            raise _portless(actuator, c)
        rod = support_rod(c, to_pour, f, segments) or blind_rod(c, to_pour, held, f, segments)
        if rod is None:
            notes.append(f"{c.name}: no straight passage at a port, the wax core has no rod")
        else:
            rods.append(rod)
    rod_solids = [r[0] for r in rods]
    # cut with the rod grown by a hair: the rod fills the passage exactly, and cutting with
    # coincident surfaces leaves zero-thickness bridges between the pieces of wax
    bores = [grown_rod(r, WAX_ROD_GAP_MM, segments) for r in rod_solids]
    many = len(actuator.chambers) > 1
    wholes, core_spaces, plugged = [], [], []
    for c, (_, solid) in zip(actuator.chambers, chambers, strict=True):
        mine = [(p.name, place(p.solid)) for p in plugs if _plug_of(c, p, to_pour)]
        core_spaces += mine
        plugged.append(bool(mine))
        wholes.append((c, Solid.union_all([solid, *(s for _, s in mine)])))
    back = np.linalg.inv(to_pour)
    waxes, wells, move_of, shaved = _wax_cores(wholes, plugged, rods, bores, back, many, f)
    wax = Solid.union_all(w.core for w in waxes)
    if plugs:
        notes.append(
            "the priming plugs are not cast in: their bores are part of the wax cores and the "
            "plugs are inserted after melt-out and priming"
        )

    parts: list[MoldPart] = []
    order = _Order()
    halves, pieces, split_words = _outer_mold(
        cast, wax, rods, embedded + sensors, actuator, layout, f, segments
    )
    for name, solid, pull, note in pieces:
        parts.append(
            MoldPart.from_assembled(
                name, solid, "mold", PRINT_MATERIAL, pull=pull, order=order.next(), notes=note
            )
        )
    for name, solid, pull, note in halves:
        parts.append(
            MoldPart.from_assembled(
                name, solid, "mold", PRINT_MATERIAL, pull=pull, order=order.next(), notes=note
            )
        )
    for w in waxes:
        note = "melted out (step G)" + (", with the priming-plug bore" if w.with_plug else "")
        parts.append(
            MoldPart.from_assembled(w.name, w.core, "core", WAX, order=order.next(), notes=note)
        )
    for solid, pull, cname, port_names in rods:
        chamber = next(c for c in actuator.chambers if c.name == cname)
        side = chamber.side
        # a rod through a passage leaves by its back hole; a blind rod by the inlet it entered
        back = [q.name for q in chamber.ports if q.kind == "plug" and q.name in port_names]
        way = "the back hole" if back else f"the {' and '.join(port_names)}"
        parts.append(
            MoldPart.from_assembled(
                f"support-rod-{side}" if many else "support-rod",
                solid,
                "insert",
                ROD,
                pull=pull,
                order=order.next(),
                notes=f"pulled out through {way} after melt-out",
            )
        )
    for p, solid in embedded:
        role = "film" if p.role == "film" else "insert"
        cut = cut_from_sheet(role, p.material, solid)
        parts.append(
            MoldPart.from_assembled(
                p.name,
                solid,
                role,
                p.material,
                notes=(
                    f"laser-cut from {float(solid.extents.min()):g} mm sheet (film/{p.name}.dxf); "
                    if cut
                    else ""
                )
                + "stays embedded in the cast",
            )
        )
    for p, solid in sensors:
        parts.append(
            MoldPart.from_assembled(
                p.name,
                solid,
                "insert",
                p.material,
                notes="glued into its pocket before the pour that closes it (Fig. 3-21 d)",
            )
        )
    # the printed core model is each whole core and its rod thinned by a hair: one closed
    # part (the cut wax plus the rod would be pieces a hair apart, and the rod at its own
    # size would share the passage's surface); the rubber then grips the rod by that hair
    # (plus the wells over faces below the rubber's top: core_layout)
    core_parts, core_pours = _core_mold_stage(
        [*(w.whole_in_core_mold for w in waxes), *wells],
        [grown_rod(r[0], -WAX_ROD_GAP_MM, segments).transform(move_of[r[2]]) for r in rods],
        f,
    )
    parts.extend(core_parts)
    # the cast parts it embeds are made beforehand in a tray (molds.trays)
    trays = trays_for([(p, s) for p, s in embedded if castable(p.material)], f, PRINT_MATERIAL)
    parts.extend(trays.parts)
    if trays.untrayed:
        notes.append(f"made beforehand without a tray (not a prism): {', '.join(trays.untrayed)}")
    wax_poured = Solid.union_all(w.poured for w in waxes)
    pours = [
        *trays.pours,
        *core_pours,
        Pour(
            "wax-core",
            WAX,
            wax_poured,
            3,
            CORE_STAGE,
            "around the support rod(s)",
            removed=("core-mold-plate", "core-model", "core-mold-frame"),
        ),
    ]
    # a sheet nothing holds would sink through the liquid rubber: the pour stops under it
    floating, sinking_notes = _floating_parts(
        embedded, layout.sheet, cast, [*rod_solids, wax], layers[0][0][0].material
    )
    notes += sinking_notes
    layers, finishing = _split_under(layers, floating)
    filler = getattr(actuator.params, "filler_material", None)
    # the wax is melted out before the pour that embeds the sensors (lost_wax_steps._steps)
    sensor_pour = min(_closing_pour(layers, sensors), default=None)
    melted = tuple(p.name for p in parts if p.role == "core" or p.material == ROD)
    for i, layer in enumerate(layers):
        # a part laid on a cured pour is not in place yet while the pours under it go in
        laid_later = tuple(n for k, (_, laid) in finishing.items() if k > i for n in laid)
        if sensor_pour is not None and i >= sensor_pour:
            laid_later += melted
        material = layer[0][0].material
        names = ", ".join(p.name for p, _ in layer)
        when = "into the assembled mold" if i == 0 else "on top of the cured previous pour"
        mix = ""
        if filler is not None and material == getattr(actuator.params, "body_material", None):
            ratio = actuator.params.bubble_mass_ratio
            mix = f", mixed with {filler} at {ratio:g}:1 by mass (thesis 3.6.1.2)"
        pours.append(
            Pour(
                "+".join(p.name for p, _ in layer),
                material,
                Solid.union_all(s for _, s in layer),
                4 + i,
                CAST_STAGE,
                f"{names}: {when}{mix}",
                removed=laid_later,
            )
        )

    lo, hi = cast.bounds
    open_faces = [
        OpenFace(
            "pour-surface",
            "pour",
            (float(lo[0] - 1), float(lo[1] - 1), float(hi[2] - OPEN_FACE_BAND_MM)),
            (float(hi[0] + 1), float(hi[1] + 1), float(hi[2] + 1)),
        )
    ]
    covered = {name for rod in rods for name in rod[3]}
    for c in actuator.chambers:
        for port in c.ports:
            if port.name in covered:
                continue
            pos = (to_pour[:3, :3] @ np.asarray(port.position)) + to_pour[:3, 3]
            r = port.diameter / 2 + 0.5
            open_faces.append(OpenFace(port.name, "port", tuple(pos - r), tuple(pos + r)))

    steps = _steps(
        actuator,
        layers,
        wax_poured,
        rods,
        core_pours,
        split_words,
        pieces,
        plugs,
        sensors,
        shaved=shaved,
        wells=len(wells),
        placed=embedded,
        premade=trays.pours,
        finishing=finishing,
        opening=tuple(
            q.name
            for q in sorted(parts, key=lambda q: q.withdraw_order)
            if q.stage == CAST_STAGE and q.role == "mold" and q.withdraw_order > 0
        ),
        sheet=layout.sheet,
        hang_mm=_hang(layout.sheet, embedded, parts),
        features=f,
    )
    return MoldSet(
        design=actuator.morphology,
        process="lost-wax",
        actuator=actuator,
        parts=tuple(parts),
        cast=cast,
        cast_placement=to_pour,
        chambers=chambers,
        core_spaces=tuple(core_spaces),
        # numbered 1.. in the order they are made: the parts made beforehand in the tray first
        # (all three of the cylindrical segment's tray pours were "#0")
        pours=tuple(
            replace(q, order=i)
            for i, q in enumerate(sorted(pours, key=lambda q: (q.order, q.name)), start=1)
        ),
        open_faces=tuple(open_faces),
        steps=tuple(steps),
        features=f,
        notes=tuple(notes),
    )


@dataclass(frozen=True)
class _WaxCore:
    """One wax core: in the pour frame (``core``), as poured in the core mold (``poured``,
    flats included) and whole there (uncut by its rod's bore: the core model's share)."""

    name: str
    core: Solid
    with_plug: bool
    poured: Solid
    whole_in_core_mold: Solid


def _wax_cores(wholes, plugged, rods, bores, back, many, f: MoldFeatures):
    """The wax cores, laid out in the core mold (:mod:`fabkit.molds.core_layout`) with the
    flats and wells their pours need. Returns ``(waxes, wells, moves, shaved)``: one
    :class:`_WaxCore` per core, the wells (core mold frame), each chamber's move into the core
    mold by its name, and whether a core has a flat to shave off before the outer mold."""
    moves = core_mold_layout(wholes, rods, back, f)
    cores = [whole.cut_all(bores).without_slivers() for _, whole in wholes]
    flats_by_core, wells = pour_openings(
        [
            [q.transform(move) for q in core.components() if q.volume > 0]
            for core, move in zip(cores, moves, strict=True)
        ]
    )
    waxes = []
    for (c, whole), core, move, flats, with_plug in zip(
        wholes, cores, moves, flats_by_core, plugged, strict=True
    ):
        # the flats exist in the core mold only: shaved off the poured wax (flash, under
        # 0.2 mm) before the core goes into the outer mold, where it is the chamber again
        whole_cm = Solid.union_all([whole.transform(move), *flats])
        poured = core.transform(move)
        if flats:
            poured = whole_cm.cut_all(b.transform(move) for b in bores).without_slivers()
        name = f"wax-core-{c.side}" if many else "wax-core"
        waxes.append(_WaxCore(name, core, with_plug, poured, whole_cm))
    move_of = {c.name: m for (c, _), m in zip(wholes, moves, strict=True)}
    return waxes, wells, move_of, any(flats_by_core)


def pour_sets(ms: MoldSet) -> tuple[MoldSet, ...]:
    """The mold set and, when parts are made beforehand, their tray as a mold set of its own
    (verified by :func:`fabkit.molds.export.make_mold_set` as ``PART:CHECK``)."""
    trays = ms.stage_parts(TRAY_STAGE)
    if not trays:
        return (ms,)
    pours = tuple(replace(p, stage=CAST_STAGE) for p in ms.pours if p.stage == TRAY_STAGE)
    tray_set = replace(
        ms,
        parts=tuple(replace(p, stage=CAST_STAGE) for p in trays),
        cast=Solid.union_all(p.solid for p in pours),
        cast_placement=np.eye(4),
        chambers=(),
        pours=pours,
        open_faces=tuple(top_face(f"{p.name}-surface", p.solid) for p in pours),
        report=None,
        core_spaces=(),
    )
    return ms, tray_set


class _Order:
    def __init__(self) -> None:
        self.n = 0

    def next(self) -> int:
        self.n += 1
        return self.n


@dataclass(frozen=True)
class _Layout:
    """Pour frame (actuator -> pour, +z up) and split frame (pour -> split, a rotation that
    takes the split plane's normal to +z); ``sheet`` is the film clamped in the split."""

    to_pour: np.ndarray
    to_split: np.ndarray
    sheet: str | None = None


def _layout(actuator: Actuator) -> _Layout:
    """Where the mold splits and which way is up.

    A film sheet that leaves the cast (the fish tail's centre constraint continuing as the
    caudal fin) is clamped between two mold halves split on its mid-plane (Fig. 3-12 C); the
    cast is then poured with the inlet end up, the rods vertical, the fin hanging out of the
    bottom. A layer made beforehand that spans the body between its two sides (the
    bidirectional pleated segment's constraint layer) is held the same way: poured flat, the
    side under it would be sealed, and on end both sides fill from the top. Otherwise
    one-sided designs are flipped (180 deg about x) so the chambers point down and the
    constraint layer faces up (Fig. 3-11 D-E), and the mold splits at the rod axis.
    """
    sheet = _clamped_sheet(actuator)
    if sheet is not None:
        part, n = sheet
        inlet = next(
            (p for c in actuator.chambers for p in c.ports if p.kind != "plug"),
            actuator.chambers[0].ports[0] if actuator.chambers[0].ports else None,
        )
        u = np.asarray(inlet.direction if inlet is not None else (0.0, 0.0, 1.0), float)
        if abs(float(u @ n)) < 1e-9:
            rot = np.vstack([np.cross(n, u), n, u])
            to_pour, to_split = np.eye(4), np.eye(4)
            to_pour[:3, :3] = rot
            # split frame: (x, y, z) = (-pour z, -pour x, pour y): the sheet normal is up
            to_split[:3, :3] = np.array([[0.0, 0, -1], [-1.0, 0, 0], [0.0, 1, 0]])
            return _Layout(to_pour, to_split, part.name)
    mat = np.eye(4)
    if sum(c.direction[2] for c in actuator.chambers) > 0:
        mat[:3, :3] = np.diag([1.0, -1.0, -1.0])
    return _Layout(mat, np.eye(4))


def _clamped_sheet(actuator: Actuator):
    """(part, unit normal) of the layer the mold is split on, on a plane between two opposite
    chambers, or None: a flat film reaching beyond the cast (the fish tail's), or a layer not
    poured with the body that spans it (the bidirectional pleated segment's constraint layer),
    which would seal the body's lower side under it in a mold poured the other way up."""
    poured = [p.solid.bounds for p in actuator.parts if p.role in POURED_ROLES]
    body_lo = np.min([b[0] for b in poured], axis=0)
    body_hi = np.max([b[1] for b in poured], axis=0)
    dirs = [np.asarray(c.direction, float) for c in actuator.chambers]
    for p in actuator.parts:
        if p.role not in ("film", *POURED_ROLES) or p.role == "soft-body":
            continue
        lo, hi = p.solid.bounds
        ext = hi - lo
        k = int(np.argmin(ext))
        n = np.zeros(3)
        n[k] = 1.0
        if not {1.0, -1.0} <= {float(np.sign(d @ n)) for d in dirs}:
            continue
        if p.role == "film":
            thin = ext[k] <= SHEET_THICKNESS_RATIO * np.delete(ext, k).min()
            if thin and (np.any(hi > body_hi + 1.0) or np.any(lo < body_lo - 1.0)):
                return p, n
        elif all(
            lo[i] <= body_lo[i] + SPAN_TOL_MM and hi[i] >= body_hi[i] - SPAN_TOL_MM
            for i in range(3)
            if i != k
        ):
            return p, n
    return None


def _plug_of(chamber: Chamber, part, to_pour) -> bool:
    """Whether the removable ``part`` sits in one of ``chamber``'s plug ports."""
    lo, hi = part.solid.bounds
    for port in chamber.ports:
        if port.kind == "plug":
            x = np.asarray(port.position, float)
            if np.all(x >= lo - AXIS_OFFSET_TOL_MM) and np.all(x <= hi + AXIS_OFFSET_TOL_MM):
                return True
    return False


def _pocket_inserts(actuator: Actuator, place):
    """The components in the actuator's pockets as inserts filling them (the finger's sensors,
    Fig. 3-21 d): placed before the pour that closes them, so the pockets are never open to
    the mold. Each is the pocket as the body has it, not a rebuilt one."""
    return [(_Insert(q.insert, q.description, "insert"), place(q.solid)) for q in actuator.pockets]


@dataclass(frozen=True)
class _Insert:
    name: str
    material: str
    role: str


#: An embedded part within this of another held object, or of the cast's bounds, rests on it
#: or is held by the mold (mm).
HELD_TOL_MM = 0.05


def _floating_parts(embedded, sheet: str | None, cast: Solid, held: list[Solid], rubber: str):
    """The embedded parts that nothing holds during the pour (a sheet whose holes are wider
    than the rods, as the fish tail's head constraint was before its tabs): inside the cast's
    bounds, touching no rod, wax core or other embedded part. Returns those denser than the
    ``rubber`` poured around them (they sink: the pour is split under them,
    :func:`_split_under`) and notes naming the lighter ones, which would float up instead."""
    from fabkit.materials import get_material

    c_lo, c_hi = cast.bounds
    moves = [np.eye(3)[k] * sign * HELD_TOL_MM for k in range(3) for sign in (1.0, -1.0)]
    # the unfilled rubber's density: a filled mix (the fish tail's glass bubbles) is lighter,
    # so a part denser than the rubber sinks in either
    liquid = get_material(rubber).density_kg_m3
    sinking, notes = [], []
    for part, solid in embedded:
        lo, hi = solid.bounds
        if (
            part.name == sheet
            or np.any(lo <= c_lo + HELD_TOL_MM)
            or np.any(hi >= c_hi - HELD_TOL_MM)
        ):
            continue
        others = [*held, *(o for q, o in embedded if q is not part)]
        if any((solid.translate(d) & o).volume > 0 for o in others for d in moves):
            continue
        if get_material(part.material).density_kg_m3 < liquid:
            notes.append(
                f"{part.name} is held by nothing and lighter than the rubber: weigh it down "
                "or it floats up in the pour"
            )
        else:
            sinking.append((part, solid))
    return sinking, notes


def _split_under(layers, floating):
    """The first pour split at the underside of each floating part (lowest first): poured up
    to it and cured, the part is laid on it, and the next pour closes over it. Returns the
    layers and, per new layer's index, ``(name of the part it finishes, names laid on it)``."""
    if not floating:
        return layers, {}
    cuts = sorted({float(s.bounds[0][2]) for _, s in floating})
    out, finishing, rest = [], {}, layers[0]
    for k, z in enumerate([*cuts, None]):
        if z is None:
            below, rest = rest, []
        else:
            halves = [(p, *split_at(s, z)) for p, s in rest]
            below = [(p, lo) for p, lo, _ in halves if lo.volume > 0]
            rest = [(p, hi) for p, _, hi in halves if hi.volume > 0]
        if k > 0 and below:
            laid = [p.name for p, s in floating if float(s.bounds[0][2]) == cuts[k - 1]]
            finishing[len(out)] = (below[0][0].name, laid)
            below = [(replace(p, name=f"{p.name}-over-{laid[0]}"), b) for p, b in below]
        if below:
            out.append(below)
    return [*out, *layers[1:]], finishing


def _hang(sheet: str | None, embedded, parts) -> float:
    """How far the clamped ``sheet`` reaches below the cast stage's printed parts (mm, pour
    frame; 0 when it does not): the fish tail's fin, under the mold that must stand on it."""
    if sheet is None:
        return 0.0
    solid = next(s for p, s in embedded if p.name == sheet)
    mold = [p.assembled for p in parts if p.stage == CAST_STAGE and p.role == "mold"]
    if not mold:
        return 0.0
    bottom = min(float(m.bounds[0][2]) for m in mold)
    return max(bottom - float(solid.bounds[0][2]), 0.0)


def _pour_layers(poured):
    """Group the poured parts into pours, bottom up: a part of another material lying wholly
    on top of the rest is a later pour (step E); one embedded between others cannot be poured
    in this mold and is made beforehand and placed as an insert."""
    main_material = next((p.material for p, _ in poured if p.role == "soft-body"), None)
    if main_material is None:
        main_material = poured[0][0].material
    first = [(p, s) for p, s in poured if p.material == main_material]
    rest = [(p, s) for p, s in poured if p.material != main_material]
    layers, premade = [first], []
    top = max(s.bounds[1][2] for _, s in first)
    for p, s in sorted(rest, key=lambda item: item[1].bounds[0][2]):
        if s.bounds[0][2] >= top - 1e-6:
            layers.append([(p, s)])
            top = s.bounds[1][2]
        else:
            premade.append((p, s))
    return layers, premade


def _portless(actuator: Actuator, chamber: Chamber) -> ValidationError:
    from . import process_hint, processes_for  # the registry imports this module lazily

    others = [p for p in processes_for(actuator.morphology) if p != "lost-wax"]
    return ValidationError(
        f"process = 'lost-wax': {chamber.name} of this {actuator.morphology} design has no port, "
        "so its wax core could neither stand on a support rod nor be melted out",
        parameter="process",
        value="lost-wax",
        hint=process_hint(others),
    )


def _outer_mold(cast, wax, rods, embedded, actuator, layout: _Layout, f: MoldFeatures, segments):
    """The outer mold's two halves and its loose pieces (rod bridge and spacers, socket insert),
    each ``(name, solid, pull direction, note)`` in the pour frame, and where the halves meet in
    words: what the split runs through (the split frame's z is no axis of the files when the
    cast is poured on end: the fish tail's halves part along y). The block is the held objects'
    bounds (sheets clipped to the cast: a fin leaves the mold through the split) with a flange,
    topped by the open pour face."""
    rod_solids = [r[0] for r in rods]
    c_lo, c_hi = cast.bounds
    boxes = [(c_lo, c_hi), *(r.bounds for r in rod_solids)]
    boxes += [(np.maximum(s.bounds[0], c_lo), np.minimum(s.bounds[1], c_hi)) for _, s in embedded]
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    flange = f.flange
    block_lo = np.array([lo[0] - flange, lo[1] - flange, lo[2] - f.wall])
    block_hi = np.array([hi[0] + flange, hi[1] + flange, c_hi[2]])
    seats = [grown_rod(rod, f.clearance, segments) for rod in rod_solids]
    pieces, notches = _loose_pieces(
        cast, wax, rods, seats, embedded, actuator, layout, block_lo, block_hi, f, segments
    )
    # the cast and the wax cores meet face for face on the chamber walls; the union leaves those
    # faces behind as zero-volume shells, which the cut would carry into the mold halves
    cavity = Solid.union_all([cast, wax, *seats, *(s for _, s in embedded), *notches])
    cavity = cavity.without_slivers()
    rot = layout.to_split
    back = np.linalg.inv(rot)
    material = (Solid.box_between(block_lo, block_hi) - cavity).transform(rot)
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    corners = block_lo + corners * (block_hi - block_lo)
    s_corners = corners @ rot[:3, :3].T
    s_lo, s_hi = s_corners.min(axis=0), s_corners.max(axis=0)
    sheet = next((s for p, s in embedded if p.name == layout.sheet), None)
    if f.split_offset and (sheet is not None or rod_solids):
        through = f"the {layout.sheet} sheet's mid-plane" if sheet is not None else "its rods' axis"
        raise ValidationError(
            f"mold.split_offset = {f.split_offset:g} mm: this {actuator.morphology} mold splits "
            f"through {through}; off it the halves would lock on the "
            f"{'sheet' if sheet is not None else 'rod seats'} (an undercut)",
            parameter="mold.split_offset",
            value=f.split_offset,
            hint="leave mold.split_offset at 0 for this design",
        )
    if sheet is not None:
        b = sheet.transform(rot).bounds
        z_split = float((b[0][2] + b[1][2]) / 2)
        split_words = f"through the {layout.sheet}'s mid-plane"
    elif rod_solids:
        b = rod_solids[0].bounds
        z_split = float((b[0][2] + b[1][2]) / 2)
        split_words = "through the support rods' axes"
    else:
        z_split = float((lo[2] + hi[2]) / 2) + f.split_offset
        split_words = f"at z = {z_split:.2f} mm"
    # the keys stand on the bottom half into the top one, or hang from a top half too thin for
    # their sockets into the bottom one
    key_room = f.key_height + f.clearance + 0.5 if f.key_count else 0.0
    keys_down = s_hi[2] - z_split < key_room <= z_split - s_lo[2]
    if not (s_lo[2] + f.wall <= z_split and (keys_down or z_split <= s_hi[2] - key_room)):
        # the offset when one is set, else the keys (the split itself is fixed by the design)
        name, value = (
            ("split_offset", f.split_offset) if f.split_offset else ("key_height", f.key_height)
        )
        raise ValidationError(
            f"mold.{name} = {value:g} mm: the split plane at z = {z_split:.2f} mm leaves no "
            f"room for the {f.key_height:g} mm keys (and a {f.wall:g} mm wall below) in the "
            f"{s_hi[2] - s_lo[2]:.1f} mm tall mold",
            parameter=f"mold.{name}",
            value=value,
        )
    below, above = split_at(material, z_split)
    held = [cast, *rod_solids, *(s for _, s in embedded), *(s for _, s, _, _ in pieces)]
    positions = key_positions(footprint(h.transform(rot) for h in held), s_lo[:2], s_hi[:2], f)
    keys, sockets = key_solids(positions, z_split, f, down=keys_down)
    ears_lo, ears_hi = clamp_ears(s_lo, s_hi, z_split, f)
    if keys_down:
        bottom = (below + ears_lo).cut_all([sockets]).transform(back)
        top = Solid.union_all([above, keys, ears_hi]).transform(back)
    else:
        bottom = Solid.union_all([below, keys, ears_lo]).transform(back)
        top = (above + ears_hi).cut_all([sockets]).transform(back)
    up = tuple(float(v) for v in back[:3, 2])
    down = tuple(-v for v in up)
    if sheet is None:
        halves = [
            ("outer-mold-top", top, (0.0, 0.0, 1.0), "upper half, open at the pour face"),
            ("outer-mold-bottom", bottom, (0.0, 0.0, -1.0), "carries the pleats/ribs"),
        ]
    else:
        side = {
            float(np.sign(np.asarray(up) @ _pour_dir(c, layout))): c.side for c in actuator.chambers
        }
        note = f"mold half clamping the {layout.sheet} on the split plane (Fig. 3-12 C)"
        halves = [
            (f"outer-mold-{side.get(1.0, 'a')}", top, up, note),
            (f"outer-mold-{side.get(-1.0, 'b')}", bottom, down, note),
        ]
    return halves, pieces, split_words


def _pour_dir(chamber: Chamber, layout: _Layout) -> np.ndarray:
    return layout.to_pour[:3, :3] @ np.asarray(chamber.direction, float)


def _loose_pieces(cast, wax, rods, seats, embedded, actuator, layout, b_lo, b_hi, f, segments):
    """Printed pieces that must leave along another direction than the halves, and the notches
    (the pieces grown by the clearance) cut from the halves:

    - rod ends beyond the open pour face sit in a bridge across it, lifted off along the rods;
    - rod ends below the cast, beside a clamped sheet, sit in one spacer per rod (thesis
      3.3.3.2 step C: "spacers, positioning pins and screws") pulled down along the rod;
    - each bore the actuator declares gets its pin (``form``: an insert, ``locate``: a
      mandrel) and a notch, or only the notch (``open``), by :func:`_bore_pieces`.
    """
    c = f.clearance
    c_lo, c_hi = cast.bounds
    pieces, notches = [], []
    if layout.sheet is not None:
        rods_up = [
            (r, s) for r, s in zip(rods, seats, strict=True) if r[0].bounds[1][2] > c_hi[2] + 1e-6
        ]
        if rods_up:
            rad = max(_rod_radius(r[0]) for r, _ in rods_up) + f.wall
            xs = [float(r[0].bounds[0][0] + r[0].bounds[1][0]) / 2 for r, _ in rods_up]
            top = max(float(r[0].bounds[1][2]) for r, _ in rods_up)
            bridge = Solid.box_between(
                (min(xs) - rad, b_lo[1], c_hi[2]), (max(xs) + rad, b_hi[1], top)
            ).cut_all([s for _, s in rods_up])
            pieces.append(
                (
                    "rod-bridge",
                    bridge,
                    (0.0, 0.0, 1.0),
                    "holds the rods' inlet ends above the open pour face; lifted off first",
                )
            )
        sheet = next(s for p, s in embedded if p.name == layout.sheet)
        y0, y1 = (float(v) for v in (sheet.bounds[0][1], sheet.bounds[1][1]))
        for rod, seat in zip(rods, seats, strict=True):
            lo, hi = rod[0].bounds
            if lo[2] >= c_lo[2] - 1e-6:
                continue
            rad = _rod_radius(rod[0]) + f.wall
            xc, yc = float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2
            side = next(ch.side for ch in actuator.chambers if ch.name == rod[2])
            if yc > 0:
                ya, yb, na, nb = y1, b_hi[1], 0.0, b_hi[1] + c
            else:
                ya, yb, na, nb = b_lo[1], y0, b_lo[1] - c, 0.0
            spacer = Solid.box_between((xc - rad, ya, b_lo[2]), (xc + rad, yb, c_lo[2]))
            pieces.append(
                (
                    f"rod-spacer-{side}",
                    spacer - seat,
                    (0.0, 0.0, -1.0),
                    "holds the rod's back end beside the clamped sheet; slid off along the rod",
                )
            )
            notches.append(
                Solid.box_between((xc - rad - c, na, b_lo[2] - 1.0), (xc + rad + c, nb, c_lo[2]))
            )
    for bore in actuator.bores:
        piece, notch = _bore_pieces(bore, actuator, layout, b_lo, b_hi, f)
        if piece is not None:
            pull = tuple(float(v) for v in layout.to_pour[:3, :3] @ np.asarray(bore.pull, float))
            pieces.append(
                (_BORE_PIECE[bore.fit](bore.name), piece.cut_all([*seats, wax]), pull, bore.note)
            )
        notches.append(notch)
    return pieces, notches


#: Loose-piece name of a bore's pin, by its fit.
_BORE_PIECE = {"form": lambda name: f"{name}-insert", "locate": lambda name: f"{name}-mandrel"}


def _bore_pieces(bore: Bore, actuator: Actuator, layout, b_lo, b_hi, f: MoldFeatures):
    """The pin (or None) and the notch, in the pour frame, that keep ``bore`` free of mold
    material (see :class:`~fabkit.actuators.base.Bore`). Positions are taken along the bore's
    pull direction ``s``; the block's outer face is where ``s`` is largest on it, and the pin
    runs :data:`PIN_HANDLE_MM` beyond it, a handle to pull it by.

    - ``form``: the bore itself, its mouth face moved out to the handle's end (its outline is
      the body's, vertex for vertex); the notch is the outline grown by ``f.clearance``, from
      :data:`NOTCH_PAST_MM` inside the bore's floor (the cast, cavity anyway) out past the pin.
    - ``locate``: the outline shrunk by half the clearance (a slip fit on the diameter); through
      the segment it ends half a wall into the block's far end, blind at the bore's floor; the
      notch is the outline grown by half the clearance, ``f.clearance`` past the pin's end.
    - ``open``: no pin; the notch is the outline grown by ``f.clearance``, ``f.clearance``
      beyond both ends.
    """
    c = f.clearance
    d = np.asarray(bore.pull, float)
    to_act = np.linalg.inv(layout.to_pour)
    s_block = (box_corners(b_lo, b_hi) @ to_act[:3, :3].T + to_act[:3, 3]) @ d
    s_far, s_out = float(s_block.min()), float(s_block.max())
    inner, mouth = bore.span()
    handle = s_out + PIN_HANDLE_MM
    if bore.fit == "open":
        notch = bore.solid.prism_along(d, inner - c, mouth + c, grow=c)
        return None, notch.transform(layout.to_pour)
    if bore.fit == "form":
        pin = bore.solid.stretched(d, mouth, handle)
        notch = bore.solid.prism_along(d, inner - NOTCH_PAST_MM, handle + 1.0, grow=c)
        return pin.transform(layout.to_pour), notch.transform(layout.to_pour)
    through = inner <= float((box_corners(*actuator.bounds) @ d).min()) + 1e-6
    end = inner - f.wall / 2.0 if through else inner
    if end - c <= s_far:
        raise ValidationError(
            f"mold.wall = {f.wall:g}: the {bore.name} mandrel's blind end needs the block to "
            f"reach {c - end:.2f} mm along {[-v for v in bore.pull]}, it reaches "
            f"{-s_far:.2f} mm",
            parameter="mold.wall",
            value=f.wall,
        )
    pin = bore.solid.prism_along(d, end, handle, grow=-c / 2.0)
    notch = bore.solid.prism_along(d, end - c, handle + 1.0, grow=c / 2.0)
    return pin.transform(layout.to_pour), notch.transform(layout.to_pour)
