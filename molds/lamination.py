"""Lamination casting with heterogeneous embeddings (thesis Process 3.1, Fig. 3-8, 3-9) for
layered designs (the ribbed segment).

Three open-top trays stand side by side on the bench, all in the pour frame (+z up, every
piece's lowest face at z = 0):

- the constraint-layer tray (Fig. 3-8 f) with seats for the two printed constraint supports
  (Fig. 3-8 d; for one segment a support at each end) and slots for the embedded supply lines,
  which are threaded through the base support, sealed at their inner ends; the laser-cut film
  (Fig. 3-8 c) runs the segment's length and through a slot in each support on a tab at each
  end (step 5), so the supports ride on it and hold it at its height; one pour embeds film,
  lines and the supports' inner faces, running under the film past its long edges (steps 1-9);
- one channel-layer tray per channel layer (steps 10-11): a frame with a pocket in its floor
  holding a printed pattern plate that carries the channel positives, so each layer comes out
  with its channels open on the face that is laminated (that face lies on the plate, the outer
  skin is the free pour surface).

The three pieces are verified as one cast in one assembly (the stage mechanism allows one cast
per mold set); ``cast_placement`` is the constraint layer's placement, the channel layers are
placed by :func:`piece_placements`. The feet (Fig. 3-8 e) are printed parts of their own stage.
The film outline for the laser cutter comes from :func:`film_outline` / :func:`film_files`.
"""

from __future__ import annotations

import logging

import numpy as np

from fabkit.actuators.base import Actuator
from fabkit.errors import ValidationError
from fabkit.materials import get_material
from fabkit.meshio import dxf_bytes, svg_bytes
from fabkit.solid import DEFAULT_SEGMENTS, Solid
from fabkit.units import mm3_to_ml

from . import check_morphology
from .base import CAST_STAGE, PRINT_MATERIAL, MoldPart, MoldSet, OpenFace, Pour, Step
from .features import MoldFeatures

log = logging.getLogger(__name__)

PROCESS = "lamination"

#: Stage of the feet, attached to the supports after lamination (Fig. 3-8 e).
FEET_STAGE = "feet"

#: Bench gap between neighbouring trays (mm); any positive gap keeps them apart.
LAYOUT_GAP_MM = 10.0

#: Pour surface band: cast-surface points this close below a piece's top are on the open face.
OPEN_FACE_BAND_MM = 1e-3

#: Each supply line's inner end, inside the cast, is sealed with this much silicone sealant
#: (mm) before the pour; open, it would fill with rubber (the design's line ends flush there).
LINE_PLUG_MM = 3.0

#: The film's tabs through the supports (Fig. 3-8 c, d) are narrower than the film so each
#: support keeps its own thickness (``ribbed.support_thickness``) of plastic beside its slot,
#: but never under this share of the film's width (a narrow design's support then keeps less,
#: down to the printer's width).
MIN_TAB_SHARE = 0.5

#: How deep each constraint support stands in a pocket of the tray's floor (mm), which
#: locates it; less when the floor is thinner than twice this (half of it stays under the
#: support). Our choice: half the default 3 mm wall.
SUPPORT_SEAT_MM = 1.5

#: Actuator part role of the embedded supply lines; they run on ``features.seat_depth`` beyond
#: the tray's outer wall so they can be gripped.
TUBE_ROLE = "inlet"
CHANNEL_LAYER_PREFIX = "channel-layer"


#: The coat of uncured rubber the channel layers are laminated with (mm), brushed on each
#: laminated face ("a thin layer of silicone rubber", Process 3.1 step 12); sizes the amount
#: the build sheet gives. Our choice.
LAMINATION_COAT_MM = 0.2


def make(
    actuator: Actuator, features: MoldFeatures | None = None, *, segments: int = DEFAULT_SEGMENTS
) -> MoldSet:
    """The lamination mold set of a layered ``actuator`` (unverified; see ``verify``)."""
    check_morphology(PROCESS, actuator.morphology)
    f = features if features is not None else MoldFeatures()
    p = actuator.params
    L, W, c = p.length, p.width, p.constraint_thickness
    half_c, tl = c / 2.0, p.layer_thickness
    place = piece_placements(actuator, f)

    constraint = actuator.part("constraint-layer")
    film = next(q for q in actuator.parts if q.role == "film")
    tubes = [q for q in actuator.parts if q.role == TUBE_ROLE]
    layers = [q for q in actuator.parts if q.name.startswith(CHANNEL_LAYER_PREFIX)]

    pc = place["constraint-layer"]
    pieces = {q.name: q.solid.transform(place[q.name]) for q in [constraint, *layers]}
    cast = Solid.union_all(pieces.values())

    # ---- constraint-layer tray, supports, lines, film (steps 1-8) ---------------------------
    # the supports (and the feet under them) are the segment's own, as thick as it says; the
    # tray around them is the mold's
    s, cl, w = p.support_thickness, f.clearance, f.wall
    # the supports stand this deep in the floor, half the floor left under them at most
    socket = min(SUPPORT_SEAT_MM, f.wall / 2)
    tube_start = -(s + cl + w + f.seat_depth)
    tube_inserts = []
    for t in tubes:
        tb = t.solid.bounds
        r_out = p.supply_tube_od / 2
        centre = (tb[0] + tb[1]) / 2
        base = (tube_start, centre[1], centre[2])
        length = float(tb[1][0]) - tube_start
        outer = Solid.cylinder(r_out, length, axis="x", base=base, segments=segments)
        # the inner end is sealed (step 6), or the rubber would run into the lumen
        bore = Solid.cylinder(
            p.supply_tube_id / 2, length - LINE_PLUG_MM, axis="x", base=base, segments=segments
        )
        tube_inserts.append((t, (outer - bore).transform(pc), outer.transform(pc)))
    tab_half = _tab_half_width(p, f)
    half_f = p.film_thickness / 2
    supports = []
    for name, x0, x1, with_holes in (
        ("constraint-support-base", -s, 0.0, True),
        ("constraint-support-tip", L, L + s, False),
    ):
        plate = Solid.box_between((x0, -W / 2 + cl, -half_c - socket), (x1, W / 2 - cl, half_c))
        slot = Solid.box_between(
            (x0 - 1.0, -tab_half - cl, -half_f - cl), (x1 + 1.0, tab_half + cl, half_f + cl)
        )
        plate = (plate - slot).transform(pc)
        if with_holes:
            plate = plate.cut_all([env for _, _, env in tube_inserts])
        supports.append((name, plate))
    # the film with its tabs, through the supports' slots to their outer faces
    tabs = [
        Solid.box_between((x0, -tab_half, -half_f), (x1, tab_half, half_f))
        for x0, x1 in ((-s, 0.0), (L, L + s))
    ]
    film_solid = Solid.union_all([film.solid, *tabs]).transform(pc)
    tray_lo = np.array([-s - cl - w, -W / 2 - w, -half_c - socket - w])
    tray_hi = np.array([L + s + cl + w, W / 2 + w, half_c])
    cavity = Solid.box_between((-s - cl, -W / 2, -half_c), (L + s + cl, W / 2, half_c + 1))
    sockets = [
        Solid.box_between((x0 - cl, -W / 2, -half_c - socket - cl), (x1 + cl, W / 2, -half_c + 0.1))
        for x0, x1 in ((-s, 0.0), (L, L + s))
    ]
    slots = []
    for t, _, _ in tube_inserts:
        tb = t.solid.bounds
        yc, zc = (tb[0][1] + tb[1][1]) / 2, (tb[0][2] + tb[1][2]) / 2
        r = p.supply_tube_od / 2 + cl
        slots.append(
            Solid.box_between((tray_lo[0] - 1, yc - r, zc - r), (-s - cl + 0.1, yc + r, half_c + 1))
        )
    tray = Solid.box_between(tray_lo, tray_hi).cut_all([cavity, *sockets, *slots]).transform(pc)

    parts: list[MoldPart] = [
        MoldPart.from_assembled(
            "constraint-layer-tray",
            tray,
            "mold",
            PRINT_MATERIAL,
            pull=(0, 0, -1),
            order=1,
            notes="open-top tray with seats for the supports and slots for the supply lines "
            "(Fig. 3-8 f); the composite constraint layer is lifted out of it",
        )
    ]
    for name, solid in supports:
        parts.append(
            MoldPart.from_assembled(
                name,
                solid,
                "support",
                PRINT_MATERIAL,
                notes="printed constraint support (Fig. 3-8 d) against the segment's end face, "
                "riding on the film's tab through its slot",
            )
        )
    parts.append(
        MoldPart.from_assembled(
            film.name,
            film_solid,
            "film",
            film.material,
            notes=f"laser-cut from a {p.film_thickness:g} mm sheet (Process 3.1 step 4), with a "
            f"tab at each end through a support (film/{film.name}.dxf)",
        )
    )
    for t, solid, _ in tube_inserts:
        parts.append(
            MoldPart.from_assembled(
                t.name,
                solid,
                "insert",
                t.material,
                notes=f"silicone tubing {p.supply_tube_od:g}/{p.supply_tube_id:g} mm, its inner "
                f"end sealed ({LINE_PLUG_MM:g} mm), threaded through the base support; stays "
                "embedded",
            )
        )

    # ---- channel-layer trays with pattern plates (steps 10-11) ------------------------------
    pt = f.wall  # pattern plate thickness
    chamber_of = {
        "channel-layer-top": "chamber-agonist",
        "channel-layer-bottom": "chamber-antagonist",
    }
    placed_chambers = []
    for layer in layers:
        m = place[layer.name]
        chamber = next(ch for ch in actuator.chambers if ch.name == chamber_of[layer.name])
        positive = chamber.solid.transform(m)
        placed_chambers.append((chamber.name, positive))
        lo, hi = pieces[layer.name].bounds
        plate = Solid.box_between((lo[0], lo[1], -pt), (hi[0], hi[1], 0.0)) + positive
        pocket = Solid.box_between((lo[0] - cl, lo[1] - cl, -pt - cl), (hi[0] + cl, hi[1] + cl, 0))
        room = Solid.box_between((lo[0], lo[1], -pt / 2), (hi[0], hi[1], hi[2] + 1))
        frame = Solid.box_between(
            (lo[0] - cl - w, lo[1] - cl - w, -pt - cl - w), (hi[0] + cl + w, hi[1] + cl + w, tl)
        ).cut_all([room, pocket])
        side = layer.name.removeprefix(CHANNEL_LAYER_PREFIX + "-")
        parts.append(
            MoldPart.from_assembled(
                f"channel-tray-{side}",
                frame,
                "mold",
                PRINT_MATERIAL,
                pull=(0, 0, -1),
                order=2,
                notes=f"tray for the {side} channel layer (step 10)",
            )
        )
        parts.append(
            MoldPart.from_assembled(
                f"channel-pattern-{side}",
                plate,
                "core",
                PRINT_MATERIAL,
                pull=(0, 0, -1),
                order=3,
                notes="printed plate carrying the channel positives; lies in the tray's floor "
                "pocket and is peeled off the cured layer",
            )
        )

    # ---- feet (Fig. 3-8 e), attached to the supports after lamination -----------------------
    for name, x0, x1 in (("foot-base", -s, 0.0), ("foot-tip", L, L + s)):
        foot = Solid.box_between(
            (x0, -W / 2 + cl, -half_c - tl - s), (x1, W / 2 - cl, -half_c - socket)
        )
        parts.append(
            MoldPart.from_assembled(
                name,
                foot,
                "support",
                PRINT_MATERIAL,
                stage=FEET_STAGE,
                notes="glued under its support, reaching a support's thickness below the bottom "
                "channel layer, as a mount for a ball transfer (Fig. 3-8 e, 3-25)",
            )
        )

    # the film hangs between the supports, so the layer is one pour around everything; the
    # rubber reaches under the film through the film_margin gap beside each long edge
    pours = [
        Pour(
            "constraint-layer",
            constraint.material,
            pieces["constraint-layer"],
            1,
            CAST_STAGE,
            "around the film held in the supports' slots, the supply lines and the supports' "
            "inner faces, under the film past its long edges (step 7); degassed again in the "
            "mold (step 8)",
        )
    ]
    for i, layer in enumerate(layers):
        pours.append(
            Pour(
                layer.name,
                layer.material,
                pieces[layer.name],
                2 + i,
                CAST_STAGE,
                "into its channel tray, laminated face down on the pattern plate (step 11)",
            )
        )

    open_faces = []
    for name, piece in pieces.items():
        lo, hi = piece.bounds
        open_faces.append(
            OpenFace(
                f"pour-surface-{name}",
                "pour",
                (float(lo[0] - 1), float(lo[1] - 1), float(hi[2] - OPEN_FACE_BAND_MM)),
                (float(hi[0] + 1), float(hi[1] + 1), float(hi[2] + 1)),
            )
        )
    steps = _steps(actuator, pieces, placed_chambers, supports, tube_inserts, pours[0], tabs[0])
    return MoldSet(
        design=actuator.morphology,
        process=PROCESS,
        actuator=actuator,
        parts=tuple(parts),
        cast=cast,
        cast_placement=pc,
        chambers=tuple(placed_chambers),
        pours=tuple(pours),
        open_faces=tuple(open_faces),
        steps=tuple(steps),
        features=f,
        notes=(
            "the three pieces are cast side by side, each in its own tray, and laminated "
            "afterwards (Process 3.1 step 12)",
            "the film runs the segment's length and on through the supports on a tab at each "
            "end, as Process 3.1 inserts it through them: the supports ride on it (the base one "
            "on the supply lines too) and it hangs at its height while the layer is poured once",
            "Ecoflex does not bond to PLA: the supports are held by the film's tabs, not by the "
            "rubber against their inner faces; prime those faces with a silicone primer before "
            "the pour to bond them as well",
        ),
    )


def piece_placements(actuator: Actuator, features: MoldFeatures) -> dict[str, np.ndarray]:
    """4x4 placements (actuator frame -> layout frame) of the three cast pieces: the
    constraint layer in the middle, the top channel layer beside it at +y as built, the bottom
    one at -y turned over (180 deg about x) so its laminated face is down too."""
    p = actuator.params
    half_c = p.constraint_thickness / 2.0
    pitch = p.width + 2 * (features.wall + features.clearance) + LAYOUT_GAP_MM

    def shifted(y: float, z: float, flip: bool = False) -> np.ndarray:
        mat = np.eye(4)
        if flip:
            mat[:3, :3] = np.diag([1.0, -1.0, -1.0])
        mat[:3, 3] = (0.0, y, z)
        return mat

    return {
        "constraint-layer": shifted(0.0, half_c),
        "channel-layer-top": shifted(pitch, -half_c),
        "channel-layer-bottom": shifted(-pitch, -half_c, flip=True),
    }


def film_outline(ms: MoldSet) -> list[np.ndarray]:
    """Outline polygons (mm, laser-cutter frame starting at the origin) of the film part
    (:meth:`~fabkit.solid.Solid.sheet_outline`)."""
    return next(p for p in ms.parts if p.role == "film").solid.sheet_outline()


def film_files(ms: MoldSet) -> dict[str, bytes]:
    """DXF and SVG of the film outline for laser cutting (step 4), keyed by file name."""
    film = next(p for p in ms.parts if p.role == "film")
    polys = film_outline(ms)
    return {f"film/{film.name}.dxf": dxf_bytes(polys), f"film/{film.name}.svg": svg_bytes(polys)}


def _tab_half_width(p, f: MoldFeatures) -> float:
    """Half the width of the film's tabs (mm): narrower than the film by what leaves each
    support ``ribbed.support_thickness`` beside its slot, but at least :data:`MIN_TAB_SHARE`
    of the film.
    A support left under the printer's width beside the slot is refused."""
    film_half = p.width / 2 - p.film_margin
    support_half = p.width / 2 - f.clearance  # the supports stand in the tray with clearance
    side = p.support_thickness
    tab_half = min(film_half, max(support_half - f.clearance - side, MIN_TAB_SHARE * film_half))
    beside = support_half - f.clearance - tab_half
    if beside < f.min_print_width - 1e-9:
        raise ValidationError(
            f"ribbed.width = {p.width:g}: a constraint support, {2 * support_half:.2f} mm wide, "
            f"keeps {beside:.2f} mm beside the slot for the film's {2 * tab_half:.2f} mm tab; "
            f"it needs mold.min_print_width = {f.min_print_width:g} mm (widen the segment, or "
            "lower mold.clearance)",
            parameter="ribbed.width",
            value=p.width,
        )
    return tab_half


def _steps(actuator, pieces, chambers, supports, tubes, layer_pour, tab) -> list[Step]:
    """Process 3.1 steps 1-12 with this design's parts and quantities; ``layer_pour`` is the
    constraint layer's pour, ``tab`` one of the film's tabs."""
    p = actuator.params
    body = get_material(p.body_material)
    film = get_material(p.film_material)
    layer_ml = {n: mm3_to_ml(pieces[n].volume) for n in pieces if n != "constraint-layer"}
    # laminated faces: the layers' open faces minus the channel openings
    open_area = sum(s.manifold.slice(float(s.bounds[0][2]) + 1e-3).area() for _, s in chambers)
    laminated = 2 * p.length * p.width - open_area
    x_feed = p.end_wall + p.channel_thickness / 2
    film_split = layer_pour.solid.bounds[0][2] + p.constraint_thickness / 2
    above = {t.name: float(env.bounds[0][2]) > film_split for t, _, env in tubes}
    lines = [f"the {n} {'above' if up else 'below'} the film" for n, up in above.items()]
    faces = [f"the {n} from the {'top' if up else 'bottom'} face" for n, up in above.items()]
    line = f"{p.supply_tube_od:g}/{p.supply_tube_id:g} mm silicone tubing"
    # the printed plate's own size (its clearance to the tray and its seat in the floor
    # included), not the segment's width and layer thickness
    ext = sorted((float(v) for v in supports[0][1].extents), reverse=True)
    support_size = " x ".join(f"{v:.1f}" for v in ext)
    tab_x, tab_y = (float(v) for v in tab.extents[:2])
    steps = [
        (
            f"Print the {len(supports)} constraint supports ({support_size} mm, one at each end "
            "of the segment, each with a slot for the film).",
            "3.1 step 1",
        ),
        (
            # the tray's walls are vertical (the draft warnings ask for release)
            "Print the constraint-layer tray and spray mold release into it.",
            "3.1 step 2",
        ),
        (
            f"Laser-cut the constraint film from {p.film_thickness:g} mm {film.name} (film "
            f"DXF/SVG): {p.length:g} x {p.width - 2 * p.film_margin:g} mm, with a "
            f"{tab_x:g} x {tab_y:.1f} mm tab at each end.",
            "3.1 step 4",
        ),
        (
            "Slide the film's tabs through the supports' slots: the base support (the one with "
            "the holes for the lines) on one end, the tip support on the other.",
            "3.1 step 5",
        ),
        (
            "Place the supports, the film between them, into their seats at both ends of the "
            f"tray; the film hangs level, {p.film_margin:g} mm in from the tray's side walls.",
            "3.1 step 3",
        ),
        (
            f"Seal one end of each of the {len(tubes)} supply lines ({line}) with "
            f"{LINE_PLUG_MM:g} mm of silicone sealant and let it set. Thread "
            f"{' and '.join(lines)}, sealed end first, through the base support's holes and "
            "the tray's slots, and close the slots over them with modelling clay (the rubber "
            "seeps past the support's clearance).",
            "3.1 step 6",
        ),
        (
            f"Mix and degas {body.name}; pour {mm3_to_ml(layer_pour.volume_mm3):.1f} ml into "
            "the constraint-layer tray along one long side, so that it runs under the film "
            f"through the {p.film_margin:g} mm gap beside its edge while the air leaves by the "
            "other, until it covers the film and the lines and reaches the supports' tops.",
            "3.1 step 7",
        ),
        (
            f"Degas the filled tray again and let it cure ({body.cure_time_min:g} min).",
            "3.1 step 8",
        ),
        (
            # the line below the film lies just over the tray's floor: it is reached from the
            # bottom face, so the layer comes out of its tray first
            "Lift the constraint layer, with its supports and lines, out of its tray. Pierce "
            f"into each line with a needle through the face on its side ({', '.join(faces)}), "
            "one hole where its side's feed channel will lie (anywhere from "
            f"{x_feed:.1f} to {p.length - x_feed:.1f} mm from the base support's inner face), "
            "so that each line supplies its side.",
            "3.1 step 9",
        ),
        (
            "Print the two channel trays and their pattern plates and spray mold release "
            "into the trays and on the plates; lay each plate, channel positives up, in its "
            "tray's floor pocket.",
            "3.1 step 10",
        ),
        (
            f"Mix and degas {body.name}; pour "
            + " and ".join(
                f"{v:.1f} ml into the {n.removeprefix(CHANNEL_LAYER_PREFIX).strip('-')} "
                "channel tray"
                for n, v in layer_ml.items()
            )
            + f" and let them cure ({body.cure_time_min:g} min).",
            "3.1 step 11",
        ),
        (
            "Demold the channel layers: push each one out of its tray and peel its pattern "
            "plate off.",
            "3.1 step 11",
        ),
        (
            f"Laminate the channel layers to both faces of the constraint layer with a thin "
            f"layer of uncured {body.name} brushed over the {laminated:.0f} mm^2 of laminated "
            f"faces (about {mm3_to_ml(laminated * LAMINATION_COAT_MM):.1f} ml at "
            f"{LAMINATION_COAT_MM:g} mm), channels aligned over their feed piercings, and let "
            f"it cure ({body.cure_time_min:g} min); then glue the feet under the supports.",
            "3.1 step 12",
        ),
    ]
    return [Step(i + 1, text, section) for i, (text, section) in enumerate(steps)]
