"""Retractable pin casting (thesis Process 3.2, Fig. 3-10) for straight cylindrical channels.

The segment is cast upright in the pour frame (+z up along the segment axis, the base end down;
x across the bending plane's in-plane direction, y along its normal). The four-piece mold:

- two outer halves split on the bending plane (y = 0), pulled apart along its normal, with
  conical keys and clamp ears on the split face;
- the bottom piece with the extruded core feature (the segment's hollow interior core) and the
  pin sockets;
- the removable centre sleeve over the core feature, which keeps the inner layer's space free
  during the first (soft) pour and is pulled upward before the second (stiffer) pour.

Steel pins (bought, not printed) stand in the sockets and form the lateral channels; the inlet
tube sections sit on the pins at the base. The endplates are cast flat in a separate tray.

The ``cast`` stage is the assembly of the first pour (its cast is the soft outer layer); the
second pour and the endplate pour are verified through :func:`pour_sets`, which builds one
mold set per pour (the cured outer layer is the mold of the second pour).
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from fabkit.actuators.base import Actuator
from fabkit.materials import get_material
from fabkit.solid import DEFAULT_SEGMENTS, Solid
from fabkit.units import mm3_to_ml

from . import check_morphology
from .base import CAST_STAGE, PRINT_MATERIAL, MoldPart, MoldSet, Pour, Step
from .features import (
    EMBED_MM,
    MoldFeatures,
    clamp_ears,
    closing_words,
    footprint,
    key_positions,
    key_solids,
    split_at,
)
from .trays import top_face

log = logging.getLogger(__name__)

PROCESS = "retractable-pin"

#: The pins are "metal rods" (Fig. 3-10, pink); we specify ground steel rod.
PIN_MATERIAL = "steel"

#: Stage of the endplate tray.
ENDPLATE_STAGE = "endplate-mold"

#: The bottom piece's rim around the outer halves stands this tall (mm) where the ears allow.
RIM_MM = 2.0

#: Bench gap between the two endplate pockets (mm); any positive gap keeps them apart.
LAYOUT_GAP_MM = 10.0


def to_pour_frame(actuator: Actuator) -> np.ndarray:
    """Actuator frame -> pour frame: (x, y, z) -> (y, z, x - endplate): the segment axis up,
    the base end (with the inlets) on the bottom piece, the bending-plane normal along y."""
    ep = actuator.params.endplate_thickness
    return np.array(
        [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, -ep], [0.0, 0.0, 0.0, 1.0]]
    )


def make(
    actuator: Actuator, features: MoldFeatures | None = None, *, segments: int = DEFAULT_SEGMENTS
) -> MoldSet:
    """The retractable-pin mold set of a cylindrical ``actuator`` (unverified)."""
    check_morphology(PROCESS, actuator.morphology)
    f = features if features is not None else MoldFeatures()
    p = actuator.params
    ep, L = p.endplate_thickness, p.length
    x0, x1 = ep, L - ep
    w, cl = f.wall, f.clearance
    to_pour = to_pour_frame(actuator)
    rot = to_pour[:3, :3]

    def pour_dir(d) -> tuple[float, float, float]:
        return tuple(float(v) for v in rot @ np.asarray(d, float))

    outer = actuator.part("outer-layer")
    inner = actuator.part("inner-layer")
    inlets = [q for q in actuator.parts if q.role == "inlet"]
    endplates = [q for q in actuator.parts if q.role == "endplate"]

    # ---- outer halves, split on the bending plane (actuator z = 0) --------------------------
    # the cavity is the outer layer's own outline (its convex hull: the rounded-rectangle
    # prism), not one rebuilt at the mold's segment count: rebuilt at 32 segments against a
    # segment made at 48, the halves' facets cut 8 mm^3 into the cast
    prism = Solid.hull_of([outer.solid])
    flange = f.flange
    block_lo = np.array([x0, -p.width / 2 - flange, -p.thickness / 2 - w])
    block_hi = np.array([x1, p.width / 2 + flange, p.thickness / 2 + w])
    below, above = split_at(Solid.box_between(block_lo, block_hi) - prism, 0.0)
    positions = key_positions(footprint([prism]), block_lo[:2], block_hi[:2], f)
    keys, key_sockets = key_solids(positions, 0.0, f)
    ears_lo, ears_hi = clamp_ears(block_lo, block_hi, 0.0, f)
    half_lo = Solid.union_all([below, keys, ears_lo])
    half_hi = (above + ears_hi).cut_all([key_sockets])

    # ---- pins, bottom piece with core feature and sockets, sleeve ---------------------------
    # Pins, core feature and sleeve are the segment's own channels, core and inner-layer
    # outline lengthened where they continue into the mold (Solid.stretched keeps every outline
    # vertex), not rebuilt at the mold's segment count (their facets cut into the cast).
    out, up = (-1.0, 0.0, 0.0), (1.0, 0.0, 0.0)
    pins = [(ch, ch.solid.stretched(out, -x0, f.seat_depth - x0)) for ch in actuator.chambers]
    # the plate reaches a clearance and a wall past the halves, and its rim around them
    # locates them on the core feature and the pins (it is pulled off before they part)
    rim_lo, rim_hi = block_lo - (cl + w), block_hi + (cl + w)
    plate = Solid.box_between(
        (x0 - f.seat_depth - w, rim_lo[1], rim_lo[2]), (x0, rim_hi[1], rim_hi[2])
    )
    rim_h = rim_height(f)
    if rim_h > 0:
        plate = plate + (
            Solid.box_between(
                (x0 - EMBED_MM, rim_lo[1], rim_lo[2]), (x0 + rim_h, rim_hi[1], rim_hi[2])
            )
            - Solid.box_between(
                (x0 - 1.0, block_lo[1] - cl, block_lo[2] - cl),
                (x0 + rim_h + 1.0, block_hi[1] + cl, block_hi[2] + cl),
            )
        )
    inner_hull = Solid.hull_of([inner.solid])
    core = (inner_hull - inner.solid).without_slivers().stretched(out, -x0, EMBED_MM - x0)
    bottom = (plate + core).cut_all([pin for _, pin in pins])
    sleeve = inner_hull.stretched(up, x1, x1 + w) - Solid.cylinder(
        p.core_diameter / 2 + cl, x1 - x0 + cl + 1, axis="x", base=(x0 - 1, 0, 0), segments=segments
    )

    def placed(s: Solid) -> Solid:
        return s.transform(to_pour)

    parts = [
        MoldPart.from_assembled(
            "centre-sleeve",
            placed(sleeve),
            "mold",
            PRINT_MATERIAL,
            pull=pour_dir((1, 0, 0)),
            order=1,
            notes="slipped over the core feature; pulled upward after the first pour (step 7)",
        ),
        MoldPart.from_assembled(
            "outer-half-a",
            placed(half_lo),
            "mold",
            PRINT_MATERIAL,
            orientation="on-side",
            pull=pour_dir((0, 0, -1)),
            order=3 + len(pins),
            notes="outer half on the -normal side of the bending plane; keys",
        ),
        MoldPart.from_assembled(
            "outer-half-b",
            placed(half_hi),
            "mold",
            PRINT_MATERIAL,
            orientation="on-other-side",  # its cavity face up, as half a's
            pull=pour_dir((0, 0, 1)),
            order=4 + len(pins),
            notes="outer half on the +normal side of the bending plane; key sockets",
        ),
        MoldPart.from_assembled(
            "bottom-piece",
            placed(bottom),
            "mold",
            PRINT_MATERIAL,
            pull=pour_dir((-1, 0, 0)),
            order=2,
            notes="extruded core feature (the hollow interior core), pin sockets and a rim "
            "locating the outer halves; pulled off before they part",
        ),
    ]
    for i, (ch, pin) in enumerate(pins):
        parts.append(
            MoldPart.from_assembled(
                f"pin-{ch.side}",
                placed(pin),
                "insert",
                PIN_MATERIAL,
                pull=pour_dir((-1, 0, 0)),
                order=3 + i,
                notes=f"bought, not printed: {pin_spec(actuator, f)}; withdrawn through the "
                "inlet along the segment axis",
            )
        )
    for q in inlets:
        parts.append(
            MoldPart.from_assembled(
                q.name,
                placed(q.solid),
                "insert",
                q.material,
                notes=f"short {q.material} tube section slid onto the pin at the base (step 3); "
                "stays embedded",
            )
        )

    # ---- endplate tray --------------------------------------------------------------------
    flat = _endplate_layout(actuator, f)
    plates = Solid.union_all(q.solid.transform(flat[q.name]) for q in endplates)
    lo, hi = plates.bounds
    tray = Solid.box_between((lo[0] - w, lo[1] - w, -w), (hi[0] + w, hi[1] + w, hi[2])) - plates
    parts.append(
        MoldPart.from_assembled(
            "endplate-tray",
            tray,
            "mold",
            PRINT_MATERIAL,
            pull=(0, 0, -1),
            order=1,
            stage=ENDPLATE_STAGE,
            notes="open tray with both endplate pockets; bosses form the core and inlet holes",
        )
    )

    outer_cast = placed(outer.solid)
    pours = (
        Pour(
            "outer-layer",
            outer.material,
            outer_cast,
            1,
            CAST_STAGE,
            "soft outer layer, with the centre sleeve in place (step 6)",
        ),
        Pour(
            "inner-layer",
            inner.material,
            placed(inner.solid),
            2,
            CAST_STAGE,
            "stiffer inner layer into the space the sleeve left, around the core feature (step 8)",
            removed=("centre-sleeve",),
        ),
        Pour(
            "endplates",
            endplates[0].material,
            plates,
            3,
            ENDPLATE_STAGE,
            "both endplates in the endplate tray (step 9)",
        ),
    )
    return MoldSet(
        design=actuator.morphology,
        process=PROCESS,
        actuator=actuator,
        parts=tuple(parts),
        cast=outer_cast,
        cast_placement=to_pour,
        chambers=tuple((c.name, placed(c.solid)) for c in actuator.chambers),
        pours=pours,
        open_faces=(top_face("pour-surface", outer_cast),),
        steps=tuple(_steps(actuator, pours, f)),
        features=f,
        notes=(
            "the cast stage is the first pour's assembly; pour_sets() gives the mold sets of "
            "the second pour (the cured outer layer is its mold) and of the endplates",
            f"pins are bought, not printed: {pin_spec(actuator, f)}",
        ),
    )


def rim_height(f: MoldFeatures) -> float:
    """How tall the bottom piece's rim stands around the outer halves: :data:`RIM_MM`, or less
    where the clamp ears (a wall above the bottom piece) leave less, a clearance below them;
    0 (no rim) where they leave none."""
    return max(0.0, min(RIM_MM, f.wall - 2.0 * f.clearance))


def pin_spec(actuator: Actuator, features: MoldFeatures) -> str:
    """The rod specification of one pin (diameter, length, tip, material)."""
    p = actuator.params
    return (
        f"{p.channel_diameter:g} mm {PIN_MATERIAL} rod, {p.channel_length + features.seat_depth:g}"
        f" mm long ({p.channel_length:g} mm channel + {features.seat_depth:g} mm in the socket), "
        f"tip edge rounded to {p.fillet:g} mm"
    )


def pour_sets(ms: MoldSet) -> tuple[MoldSet, ...]:
    """One mold set per pour, each with its own cast and the parts in place at that pour:
    the first pour (``ms`` itself), the second pour (the sleeve withdrawn, the cured outer
    layer as mold) and the endplates (the endplate tray)."""
    by_name = {p.name: p for p in ms.pours}
    outer, inner, plates = by_name["outer-layer"], by_name["inner-layer"], by_name["endplates"]
    kept = tuple(p for p in ms.stage_parts(CAST_STAGE) if p.name != "centre-sleeve")
    cured = MoldPart.from_assembled(
        "cured-outer-layer",
        outer.solid,
        "mold",
        outer.material,
        notes="the first pour, cured: the mold of the second pour",
    )
    second = dataclasses.replace(
        ms,
        parts=(cured, *kept),
        cast=inner.solid,
        chambers=(),
        pours=(inner,),
        open_faces=(top_face("pour-surface", inner.solid),),
        report=None,
    )
    trays = tuple(dataclasses.replace(p, stage=CAST_STAGE) for p in ms.stage_parts(ENDPLATE_STAGE))
    third = dataclasses.replace(
        ms,
        parts=trays,
        cast=plates.solid,
        cast_placement=np.eye(4),
        chambers=(),
        pours=(dataclasses.replace(plates, stage=CAST_STAGE),),
        open_faces=(top_face("pour-surface", plates.solid),),
        report=None,
    )
    return ms, second, third


def _endplate_layout(actuator: Actuator, f: MoldFeatures) -> dict[str, np.ndarray]:
    """Placements of the endplates lying flat in their tray (actuator x up), side by side."""
    p = actuator.params
    pitch = p.width + f.wall + LAYOUT_GAP_MM
    out = {}
    for i, q in enumerate(q for q in actuator.parts if q.role == "endplate"):
        x_lo = float(q.solid.bounds[0][0])
        mat = np.array(
            [[0.0, 1.0, 0.0, i * pitch], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, -x_lo],
             [0.0, 0.0, 0.0, 1.0]]
        )  # fmt: skip
        out[q.name] = mat
    return out


def _steps(actuator: Actuator, pours, f: MoldFeatures) -> list[Step]:
    """Process 3.2 steps 1-12 with this design's materials and quantities."""
    p = actuator.params
    soft = get_material(pours[0].material)
    stiff = get_material(pours[1].material)
    plate_m = get_material(pours[2].material)
    ml = [mm3_to_ml(q.volume_mm3) for q in pours]
    n = len(actuator.chambers)
    # the endplate at the inlets' end has their holes: the one nearest the inlet ports
    inlet_x = np.mean([q.position[0] for c in actuator.chambers for q in c.ports])
    plates = sorted(
        (q for q in actuator.parts if q.role == "endplate"),
        key=lambda q: abs(float(np.mean(q.solid.bounds[:, 0])) - inlet_x),
    )
    base, tip = plates[0].name, plates[-1].name
    steps = [
        (
            # before the halves stand in its rim, where a reamer no longer reaches square
            f"Ream the bottom piece's {n} pin sockets to {p.channel_diameter:g} mm (printed "
            "holes come out undersize; the sockets, drawn at the pin's size, hold the pins "
            "upright).",
            "3.2 step 2",
        ),
        (
            "Spray mold release on the outer halves' cavity faces, the bottom piece's core "
            "feature and the centre sleeve (they slide on the cast with little draft). Assemble "
            f"the outer mold: close the two outer halves {closing_words(f)}, and set them into "
            "the rim of the bottom piece with the extruded core feature.",
            "3.2 step 1",
        ),
        (f"Push the {n} pins ({pin_spec(actuator, f)}) into the sockets.", "3.2 step 2"),
        (
            f"Slide the {p.inlet_outer_diameter:g} mm x {p.inlet_length:g} mm inlet tube "
            "sections onto the pins down to the bottom piece.",
            "3.2 step 3",
        ),
        ("Slip the centre sleeve over the core feature.", "3.2 step 4"),
        (f"Mix and degas {soft.name}.", "3.2 step 5"),
        (
            f"Pour {ml[0]:.1f} ml into the outer mold and let it cure "
            f"({soft.cure_time_min:g} min).",
            "3.2 step 6",
        ),
        ("Pull the centre sleeve upward off the core feature.", "3.2 step 7"),
        (
            f"Mix and degas {stiff.name}; pour {ml[1]:.1f} ml into the centre cavity and let it "
            f"cure ({stiff.cure_time_min:g} min).",
            "3.2 step 8",
        ),
        (
            f"Pull off the bottom piece, withdraw the pins along the axis and open the halves; "
            f"cast the endplates ({ml[2]:.1f} ml of {plate_m.name} in the endplate tray, "
            f"sprayed with mold release) and glue them on with silicone adhesive: the {base}, "
            f"with the inlet holes, on the inlets' end, its holes over the inlets, and the "
            f"{tip} on the other end.",
            "3.2 step 9",
        ),
        (
            "Join soft silicone tubes to the inlets of each channel (the thesis: McMaster "
            "51845K52, with Dow Corning 732 silicone sealant).",
            "3.2 step 10",
        ),
        ("Pass the bundle of tubes through the segment's hollow core.", "3.2 step 11"),
        ("Attach further segments at their endplates with adhesive.", "3.2 step 12"),
    ]
    return [Step(i + 1, text, section) for i, (text, section) in enumerate(steps)]
