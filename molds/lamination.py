"""Lamination casting with heterogeneous embeddings (thesis Process 3.1, Fig. 3-8, 3-9) for
layered designs (the ribbed segment).

Three open-top trays stand side by side on the bench, all in the pour frame (+z up, every
piece's lowest face at z = 0):

- the constraint-layer tray (Fig. 3-8 f) with seats for the two printed constraint supports
  (Fig. 3-8 d; for one segment a support at each end) and slots for the embedded supply lines,
  which are threaded through the base support, sealed at their inner ends; the laser-cut film
  (Fig. 3-8 c), which reaches no support, is laid on the layer's first pour (up to its
  underside; it would sink in the liquid rubber), and the second pour embeds it and the upper
  line (steps 1-9);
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
from fabkit.materials import get_material
from fabkit.meshio import dxf_bytes, svg_bytes
from fabkit.solid import DEFAULT_SEGMENTS, Solid
from fabkit.units import mm3_to_ml

from . import check_morphology
from .base import CAST_STAGE, PRINT_MATERIAL, MoldPart, MoldSet, OpenFace, Pour, Step
from .features import MoldFeatures, split_at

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
    s, cl, w = f.wall, f.clearance, f.wall
    socket = f.wall / 2  # the supports stand this deep in the floor; half the floor is left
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
    supports = []
    for name, x0, x1, with_holes in (
        ("constraint-support-base", -s, 0.0, True),
        ("constraint-support-tip", L, L + s, False),
    ):
        plate = Solid.box_between((x0, -W / 2 + cl, -half_c - socket), (x1, W / 2 - cl, half_c))
        plate = plate.transform(pc)
        if with_holes:
            plate = plate.cut_all([env for _, _, env in tube_inserts])
        supports.append((name, plate))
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
                notes="printed constraint support (Fig. 3-8 d) against the segment's end face",
            )
        )
    parts.append(
        MoldPart.from_assembled(
            film.name,
            film.solid.transform(pc),
            "film",
            film.material,
            notes="laser-cut from a 0.5 mm acetal sheet (step 4); outline in film_files()",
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
            (x0, -W / 2 + cl, -half_c - tl - w), (x1, W / 2 - cl, -half_c - socket)
        )
        parts.append(
            MoldPart.from_assembled(
                name,
                foot,
                "support",
                PRINT_MATERIAL,
                stage=FEET_STAGE,
                notes="glued under its support, one wall below the bottom channel layer, as a "
                "mount for a ball transfer (Fig. 3-8 e, 3-25)",
            )
        )

    # the film, denser than the rubber and held by nothing (it stops film_margin short of the
    # supports), would sink: the layer is poured up to its underside, the film laid on it
    film_bottom = float(film.solid.transform(pc).bounds[0][2])
    under, over = split_at(pieces["constraint-layer"], film_bottom)
    # the film and the lines over it go in once the lower pour has cured
    over_film = [t.name for t, _, env in tube_inserts if env.bounds[0][2] >= film_bottom - 1e-9]
    laid_later = (film.name, *over_film)
    pours = [
        Pour(
            "constraint-layer",
            constraint.material,
            under,
            1,
            CAST_STAGE,
            "up to the film's underside, around the lower supply line and the supports (step 7)",
            removed=laid_later,
        ),
        Pour(
            f"constraint-layer-over-{film.name}",
            constraint.material,
            over,
            2,
            CAST_STAGE,
            "over the film laid on the cured layer and the upper supply line (step 7); degassed "
            "again in the mold (step 8)",
        ),
    ]
    for i, layer in enumerate(layers):
        pours.append(
            Pour(
                layer.name,
                layer.material,
                pieces[layer.name],
                3 + i,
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
    steps = _steps(actuator, pieces, placed_chambers, supports, tube_inserts, pours[:2])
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
            "the three pieces are cast side by side in one layout; cast_placement places the "
            "constraint layer, the channel layers are placed by lamination.piece_placements",
            "the film is cut to the design's outline; with film_margin > 0 it does not reach "
            "the supports, so the constraint layer is poured in two, under and over it",
            "the supports are not embedded, as in Process 3.1 (film through them): they meet "
            "the layer's end faces, held by the supply lines through the base support and by "
            "the feet; Ecoflex does not bond to PLA: prime their inner faces with a silicone "
            "primer before the first pour, or they come off at demolding",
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
    """Outline polygons (mm, laser-cutter frame starting at the origin) of the film part:
    the projection of its print-frame solid on the sheet."""
    film = next(p for p in ms.parts if p.role == "film")
    return [np.asarray(poly, float) for poly in film.solid.manifold.project().to_polygons()]


def film_files(ms: MoldSet) -> dict[str, bytes]:
    """DXF and SVG of the film outline for laser cutting (step 4), keyed by file name."""
    film = next(p for p in ms.parts if p.role == "film")
    polys = film_outline(ms)
    return {f"film/{film.name}.dxf": dxf_bytes(polys), f"film/{film.name}.svg": svg_bytes(polys)}


def _steps(actuator, pieces, chambers, supports, tubes, layer_pours) -> list[Step]:
    """Process 3.1 steps 1-12 with this design's parts and quantities; ``layer_pours`` are the
    constraint layer's two pours, under and over the film."""
    p = actuator.params
    body = get_material(p.body_material)
    film = get_material(p.film_material)
    under_ml, over_ml = (mm3_to_ml(q.volume_mm3) for q in layer_pours)
    level = float(layer_pours[0].solid.bounds[1][2] - layer_pours[0].solid.bounds[0][2])
    layer_ml = [mm3_to_ml(pieces[n].volume) for n in pieces if n != "constraint-layer"]
    # laminated faces: the layers' open faces minus the channel openings
    open_area = sum(s.manifold.slice(float(s.bounds[0][2]) + 1e-3).area() for _, s in chambers)
    laminated = 2 * p.length * p.width - open_area
    x_feed = p.end_wall + p.channel_thickness / 2
    split = layer_pours[0].solid.bounds[1][2]
    lower = [t.name for t, _, env in tubes if float(env.bounds[1][2]) <= split + 1e-9]
    upper = [t.name for t, _, _ in tubes if t.name not in lower]
    line = f"{p.supply_tube_od:g}/{p.supply_tube_id:g} mm silicone tubing"
    # the printed plate's own size (its clearance to the tray and its seat in the floor
    # included), not the segment's width and layer thickness
    ext = sorted((float(v) for v in supports[0][1].extents), reverse=True)
    support_size = " x ".join(f"{v:.1f}" for v in ext)
    steps = [
        (
            f"Print the {len(supports)} constraint supports ({support_size} mm, one at each end "
            "of the segment).",
            "3.1 step 1",
        ),
        ("Print the constraint-layer tray.", "3.1 step 2"),
        ("Place the supports into their seats at both ends of the tray.", "3.1 step 3"),
        (
            f"Laser-cut the {p.length - 2 * p.film_margin:g} x {p.width - 2 * p.film_margin:g} mm "
            f"constraint film from {p.film_thickness:g} mm {film.name} (film DXF/SVG).",
            "3.1 step 4",
        ),
        (
            f"Seal one end of each of the {len(tubes)} supply lines ({line}) with "
            f"{LINE_PLUG_MM:g} mm of silicone sealant and let it set. Thread the "
            f"{' and '.join(lower)}, sealed end first, through the base support's lower hole "
            "and the tray's slot, and close the slot over it with modelling clay (the rubber "
            "seeps past the support's clearance).",
            "3.1 step 6",
        ),
        (
            f"Mix and degas {body.name}; pour {under_ml:.1f} ml into the constraint-layer tray, "
            f"up to the film's underside ({level:.2f} mm deep), degas it again and let it cure "
            f"({body.cure_time_min:g} min).",
            "3.1 step 7",
        ),
        (
            "Lay the film on the cured layer between the supports, "
            f"{p.film_margin:g} mm in from the tray's walls (it would sink in the liquid rubber).",
            "3.1 step 5",
        ),
        (
            f"Thread the {' and '.join(upper)} over the film through the base support's upper "
            "hole and the tray's slot, sealed end first, and clay the slot.",
            "3.1 step 6",
        ),
        (
            f"Mix and degas {body.name}; pour {over_ml:.1f} ml over the film and the line, "
            "embedding them, up to the supports' inner faces.",
            "3.1 step 7",
        ),
        (
            f"Degas the filled tray again and let it cure ({body.cure_time_min:g} min).",
            "3.1 step 8",
        ),
        (
            f"Pierce through the layer face into each line under its feed channel (x = "
            f"{x_feed:.1f} to {p.length - x_feed:.1f} mm) so each line supplies its side.",
            "3.1 step 9",
        ),
        (
            "Print the two channel trays and their pattern plates; lay each plate, channel "
            "positives up, in its tray's floor pocket.",
            "3.1 step 10",
        ),
        (
            f"Mix and degas {body.name}; pour {' and '.join(f'{v:.1f}' for v in layer_ml)} ml "
            f"into the channel trays and let them cure ({body.cure_time_min:g} min).",
            "3.1 step 11",
        ),
        (
            "Demold: lift the constraint layer, with its supports and lines, out of its tray; "
            "push each channel layer out of its tray and peel its pattern plate off.",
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
