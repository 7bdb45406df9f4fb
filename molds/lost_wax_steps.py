"""Lost-wax casting, second half: the core-mold stage (Fig. 3-11 A-B), its vents, and the
numbered process steps (Process 3.3) instantiated with a mold set's numbers.

Split from :mod:`fabkit.molds.lost_wax` to keep each module to one job.
"""

from __future__ import annotations

import manifold3d as m3d
import numpy as np

from fabkit.errors import GeometryError
from fabkit.materials import get_material
from fabkit.solid import Solid
from fabkit.units import mm3_to_ml

from .base import PRINT_MATERIAL, MoldPart, Pour, Step, cut_from_sheet
from .features import MoldFeatures, closing_words
from .openings import OPENING_PROBE_MM

#: Stage name of the core-making assembly (steps A-B).
CORE_STAGE = "core-mold"

#: The materials named by the thesis (footnotes 14-16).
CORE_MOLD_MATERIAL = "mold-star-30"
WAX = "beeswax"
ROD = "carbon-fiber-rod"


#: The core model's registration bosses stand this far into the plate (mm).
BOSS_MM = 1.0
#: The plate's rim around the frame, which locates the frame on it, is this tall (mm).
RIM_MM = 3.0
#: A rod lies level in the core mold when its ends differ in height by at most this (mm).
LEVEL_ROD_TOL_MM = 1e-3
#: The most heights :func:`_widest_level` slices a rodless core at (each slice costs ~1 ms).
MAX_SPLIT_LEVELS = 400
#: A rubber core-mold top half thinner than this (mm) gets a handling caution in the steps
#: (peel it, do not lift it by an edge). Our choice, a handling rule and not a data-sheet
#: value: the default pleated, finger and fish-tail top halves are 10.8-17 mm thick, the
#: cylindrical segment's 1.4 mm.
THIN_HALF_MM = 3.0


def _core_mold_stage(chambers, rod_solids, f: MoldFeatures):
    """Steps A-B in the core mold frame (+z up as the wax is poured; the cores' far faces at
    the rubber's top, open for the wax). The rubber core mold is two halves split on the
    rods' axes (one level, so every rod must lie at it): one piece would lock the core model,
    and the wax core after it, by the rod running through closed tunnels between the wax
    pieces and past the core's ends. Both halves come off along +z.

    Made upside down, open-topped: the core model stands on the plate far faces down, its
    registration bosses (its top outline, :data:`BOSS_MM` tall) in the plate's recesses; the
    frame (walls only) stands in the plate's rim; the top half is poured to the rods' axes,
    then the bottom half to the frame's rim. Turned over, the plate, top half and core model
    come off; the rods are laid into the bottom half's grooves, whose blind ends and the top
    half's register the halves, and the wax is poured with the frame off (a PLA frame would
    soften at the wax's pour temperature). Returns the parts and the two rubber pours."""
    model = Solid.union_all([*chambers, *rod_solids])
    lo, hi = model.bounds
    s, w, c = f.core_mold_wall, f.wall, f.clearance
    top_z = float(hi[2])
    s_lo, s_hi = lo - s, np.array([hi[0] + s, hi[1] + s, top_z])
    # the bosses: the far faces' outline carried up into the plate
    outline = model.manifold.slice(top_z - OPENING_PROBE_MM)
    boss = Solid.extrude(
        list(outline.to_polygons()), BOSS_MM + OPENING_PROBE_MM, offset=top_z - OPENING_PROBE_MM
    )
    recess = Solid.extrude(
        list(outline.offset(c, m3d.JoinType.Round).to_polygons()),
        BOSS_MM + c + 1.0,
        offset=top_z - 1.0,
    )
    model = model + boss
    rubber_space = Solid.box_between(s_lo, s_hi)
    rubber = rubber_space - model
    rod_axes = _rod_axes(rod_solids)
    widest = None if rod_axes else _widest_level(Solid.union_all(chambers))
    lower = _below_the_rods(rod_axes, s_lo, s_hi, widest)
    bottom_half, top_half = rubber & lower, rubber - lower
    f_lo = np.array([s_lo[0] - w, s_lo[1] - w, s_lo[2]])
    f_hi = np.array([s_hi[0] + w, s_hi[1] + w, top_z])
    frame = Solid.box_between(f_lo, f_hi) - rubber_space
    r_lo, r_hi = f_lo - (c + w), f_hi + (c + w)
    plate = Solid.box_between((r_lo[0], r_lo[1], top_z), (r_hi[0], r_hi[1], top_z + w))
    rim = Solid.box_between((r_lo[0], r_lo[1], top_z - RIM_MM), (r_hi[0], r_hi[1], top_z + 0.5))
    rim = rim - Solid.box_between(
        (f_lo[0] - c, f_lo[1] - c, top_z - RIM_MM - 1.0), (f_hi[0] + c, f_hi[1] + c, top_z)
    )
    plate = (plate + rim) - recess
    axes = sorted({f"{z:.2f}" for z in rod_axes})
    split = (
        f"the rods' axes (z = {', '.join(axes)} mm)"
        if axes
        else f"the cores' widest section (z = {widest:.2f} mm)"
    )
    upper, lower_name = "core-mold-rubber-top", "core-mold-rubber-bottom"
    parts = [
        MoldPart.from_assembled(
            "core-mold-plate",
            plate,
            "core-mold",
            PRINT_MATERIAL,
            pull=(0, 0, 1),
            order=1,
            stage=CORE_STAGE,
            notes="the core model stands on it far faces down, in its recesses; its rim "
            "locates the frame",
        ),
        MoldPart.from_assembled(
            upper,
            top_half,
            "core-mold",
            CORE_MOLD_MATERIAL,
            pull=(0, 0, 1),
            order=2,
            stage=CORE_STAGE,
            notes=f"from {split} up; poured first, upside down",
        ),
        MoldPart.from_assembled(
            "core-model",
            model,
            "core-mold",
            PRINT_MATERIAL,
            pull=(0, 0, 1),
            order=3,
            stage=CORE_STAGE,
            notes="printed positive of the wax core with its rod and registration bosses; "
            "print it solid (100 % infill) so it does not float in the rubber",
        ),
        MoldPart.from_assembled(
            lower_name,
            bottom_half,
            "core-mold",
            CORE_MOLD_MATERIAL,
            pull=(0, 0, 1),
            order=4,
            stage=CORE_STAGE,
            notes="below the rods' axes, with their grooves; poured second",
        ),
        MoldPart.from_assembled(
            "core-mold-frame",
            frame,
            "core-mold",
            PRINT_MATERIAL,
            stage=CORE_STAGE,
            notes="walls only, open at both ends; off for the wax pour",
        ),
    ]
    pours = (
        Pour(
            upper,
            CORE_MOLD_MATERIAL,
            top_half,
            1,
            CORE_STAGE,
            "step A, on the plate around the core model, to the rods' axes",
            removed=(upper, lower_name),
            upside_down=True,
        ),
        Pour(
            lower_name,
            CORE_MOLD_MATERIAL,
            bottom_half,
            2,
            CORE_STAGE,
            "step A, on the cured top half, to the frame's rim",
            removed=(lower_name,),
            upside_down=True,
        ),
    )
    return parts, pours


def _rod_axes(rod_solids) -> list[float]:
    """Each rod's axis height in the core mold; a rod must lie level there (the rubber splits
    on its axis)."""
    out = []
    for rod in rod_solids:
        verts = rod.arrays()[0]
        centred = verts - verts.mean(axis=0)
        axis = np.linalg.svd(centred, full_matrices=False)[2][0]  # a long rod's axis
        rise = abs(float(axis[2])) * float(np.ptp(centred @ axis))
        if rise > LEVEL_ROD_TOL_MM:
            raise GeometryError(
                f"a support rod runs {rise:.2f} mm up and down in the core mold; the rubber "
                "core mold splits on level rods' axes only"
            )
        lo, hi = rod.bounds
        out.append(float(lo[2] + hi[2]) / 2)
    return out


def _widest_level(cores: Solid) -> float:
    """The height of the cores' widest horizontal section, where a rodless core mold splits:
    the section at each of the cores' vertex heights (a faceted solid's sections change shape
    only there), the largest by area, the lowest of equals (a prism's underside). Above it the
    sections of a round core shrink and below it too, so neither half holds an undercut; split
    at the underside, the top half held a lying channel's lower half (withdrawal, 8.6 mm^3 at
    cylindrical channel_length = 5.7 mm, too short for a blind rod)."""
    levels = np.unique(np.round(cores.arrays()[0][:, 2], 6))
    if len(levels) > MAX_SPLIT_LEVELS:  # a finely faceted core: evenly spaced among its heights
        levels = levels[np.linspace(0, len(levels) - 1, MAX_SPLIT_LEVELS).round().astype(int)]
    areas = np.array([cores.manifold.slice(float(z)).area() for z in levels])
    return float(levels[int(np.argmax(areas >= areas.max() * (1.0 - 1e-9)))])


def _below_the_rods(axes: list[float], s_lo, s_hi, widest: float | None) -> Solid:
    """The region under the split: below the rods' axes (:func:`_rod_axes`), or, with no rod,
    below the cores' ``widest`` section (:func:`_widest_level`). The top half is poured to that
    level, so every rod must lie at it."""
    z = min(axes) if axes else widest
    if axes and max(axes) - z > LEVEL_ROD_TOL_MM:
        raise GeometryError(
            f"the support rods lie at z = {', '.join(f'{a:.2f}' for a in axes)} mm in the core "
            "mold; the rubber core mold is poured to one level, through every rod's axis"
        )
    return Solid.box_between(s_lo - 1.0, (s_hi[0] + 1.0, s_hi[1] + 1.0, z))


def _closing_pour(layers, inserts) -> list[int]:
    """For each pocket insert, the index of the first later pour whose rubber reaches it (the
    pour it is glued in before); the second pour when none does."""
    out = []
    for _, solid in inserts:
        lo, hi = solid.bounds
        near = Solid.box_between(lo - 0.01, hi + 0.01)
        touching = [
            k
            for k, layer in enumerate(layers)
            if k > 0 and any((near & s).volume > 0 for _, s in layer)
        ]
        out.append(touching[0] if touching else 1)
    return out


#: What the thesis' lost-wax gripper used for its inlet tube, back-hole cord and their glue
#: (3.3.3.1, footnotes 20-22); our sizes come from the design's bores.
THESIS_TUBING = "silicone tube McMaster 51845K53"
THESIS_CORD = "silicone cord McMaster 9808K21"
THESIS_ADHESIVE = "Dow Corning 732 silicone sealant"

#: How much taller than the hanging sheet the blocks a mold stands on are (mm): the fin
#: swings clear of the bench. Our choice.
STAND_CLEARANCE_MM = 10.0


def _cast_bounds(layers) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` of all the pours' solids together (the cast)."""
    lo = np.min([q.bounds[0] for layer in layers for _, q in layer], axis=0)
    hi = np.max([q.bounds[1] for layer in layers for _, q in layer], axis=0)
    return lo, hi


def _positions(items, layers) -> str:
    """Where the parts laid on a cured layer go: each one's span along the cast's length (x,
    from its base end at the smallest x) and across it (centred, or its span), in mm."""
    if not items:
        return ""
    lo, hi = _cast_bounds(layers)
    mid = float(lo[1] + hi[1]) / 2
    where = []
    for p, q in items:
        (x0, y0, _), (x1, y1, _) = (q.bounds[0] - lo), (q.bounds[1] - lo)
        off = float(q.bounds[0][1] + q.bounds[1][1]) / 2 - mid
        across = "centred across" if abs(off) < 0.05 else f"{y0:.1f} to {y1:.1f} mm across"
        where.append(f"the {p.name} at {x0:.1f} to {x1:.1f} mm, {across}")
    return f"Positions, from the base end along the length: {'; '.join(where)}. "


def _listed(names) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _cutting_steps(placed) -> list[tuple[str, str]]:
    """One step per sheet the embedded parts are laser-cut from (material and thickness)."""
    sheets: dict[tuple[str, float], list[str]] = {}
    for p, s in placed:
        if cut_from_sheet(p.role, p.material, s):
            sheets.setdefault((p.material, round(float(s.extents.min()), 3)), []).append(p.name)
    return [
        (
            f"Laser-cut the {' and the '.join(names)} from {t:g} mm "
            f"{get_material(material).name} (outline{'s' if len(names) > 1 else ''} as DXF and "
            "SVG in the mold set's film/ folder).",
            "3.3 step 5",
        )
        for (material, t), names in sheets.items()
    ]


def _threaded(solid: Solid, rods) -> bool:
    """Whether the rods run through holes of ``solid`` (its hull meets a rod)."""
    return any((Solid.hull_of([solid]) & r[0]).volume > 0 for r in rods)


def _leaves(solid: Solid, layers) -> bool:
    """Whether ``solid`` reaches out of the cast's bounds sideways (into the mold halves)."""
    lo, hi = _cast_bounds(layers)
    b_lo, b_hi = solid.bounds
    return bool(np.any(b_lo[:2] < lo[:2] - 1e-6) or np.any(b_hi[:2] > hi[:2] + 1e-6))


def _placing_pour(layers, parts) -> list[int]:
    """For each embedded part, the pour before which it is placed: 0 (with the cores) when it
    reaches under the first pour's top, else the first later pour that reaches it."""
    top = max(float(s.bounds[1][2]) for _, s in layers[0])
    later = _closing_pour(layers, list(parts))
    return [
        0 if float(s.bounds[0][2]) < top - 1e-6 else k
        for (_, s), k in zip(parts, later, strict=True)
    ]


def _premade_steps(premade) -> list[tuple[str, str]]:
    """The tray pours first, one step per material (the parts made beforehand)."""
    if not premade:
        return []
    steps = [("Print the premade-tray.", "made beforehand")]
    for material in dict.fromkeys(q.material for q in premade):
        mine = [q for q in premade if q.material == material]
        into = ", ".join(
            f"{mm3_to_ml(q.volume_mm3):.1f} ml into the tray's pocket for the {q.name}"
            for q in mine
        )
        them = "them" if len(mine) > 1 else "it"
        steps.append(
            (
                f"Mix and degas {get_material(material).name}; pour {into}; let {them} cure "
                f"and demold {them} (made beforehand: laid in with the cores later).",
                "made beforehand",
            )
        )
    return steps


def _steps(
    actuator,
    layers,
    wax,
    rods,
    core_pours,
    split_words,
    pieces,
    plugs,
    sensors,
    *,
    shaved=False,
    wells=0,
    placed=(),
    premade=(),
    finishing=None,
    opening=(),
    sheet=None,
    hang_mm=0.0,
    features=None,
) -> list[Step]:
    """Process 3.3 steps 1-13 with this design's materials and quantities (``wax`` as poured).
    ``shaved``: a core has a pour flat to shave off first; ``wells`` counts the pockets
    filled through a well in the rubber (core_layout); ``placed`` holds the ``(part, solid)``
    that stay embedded (films, layers made beforehand, inlets): laid in with the cores, or on
    the cured layer under a later pour (:func:`_placing_pour`); ``premade`` the pours of the
    parts made beforehand in the tray (molds.trays); ``finishing`` maps a later layer's index
    to the part it finishes and the parts laid on the layer under it (a pour split under a
    sheet nothing holds: lost_wax._split_under); ``opening`` names the mold's parts in the
    order they come off the cast (their withdraw order); ``sheet`` the part clamped on the
    split plane, if any, and ``hang_mm`` how far it hangs below the mold (the fish tail's
    fin); ``features`` the mold features (how the halves close: :func:`closing_words`)."""
    finishing = finishing or {}
    features = features if features is not None else MoldFeatures()
    bw = get_material(WAX)
    cm = get_material(CORE_MOLD_MATERIAL)
    top_pour, bottom_pour = core_pours
    level = "rods' axes" if rods else "cores' widest section"
    wax_ml = mm3_to_ml(wax.volume)
    wax_pieces = len(wax.components())
    wax_g = wax.volume * bw.density_kg_m3 * 1e-6
    # one size per kind of rod, with how many of it
    sizes = [f"{2 * _rod_radius(r[0]):.2f} mm x {float(r[0].extents.max()):.1f} mm" for r in rods]
    rod_txt = (
        ", ".join(
            size if sizes.count(size) == 1 else f"{sizes.count(size)} of {size}"
            for size in dict.fromkeys(sizes)
        )
        or "none"
    )
    body = layers[0]
    body_mat = get_material(body[0][0].material)
    body_ml = mm3_to_ml(sum(s.volume for _, s in body))
    placing = _placing_pour(layers, placed)
    # the first pour's top stands this far under the cast's (the later layers' room)
    top_of = [max(float(q.bounds[1][2]) for _, q in layer) for layer in layers]
    free_mm = max(top_of) - top_of[0] if len(layers) > 1 else 0.0
    with_cores = [p.name for (p, _), k in zip(placed, placing, strict=True) if k == 0]
    # a sheet across the rods, held by tabs out of the cast in the halves' slots (the fish
    # tail's head constraint, 3.3.3.2 step C), goes in over the rods' ends once the cores lie
    # in the half; a part the halves clamp on the split (the centre constraint) is not one
    tabbed = [
        p.name
        for (p, s), k in zip(placed, placing, strict=True)
        if k == 0 and p.name != sheet and _threaded(s, rods) and _leaves(s, layers)
    ]
    with_cores = [n for n in with_cores if n not in tabbed]
    steps = [
        *_premade_steps(premade),
        (
            "Print the core model solid (100 % infill, so that it sinks in the rubber), the "
            "plate and the frame. Stand the core model far faces down in the plate's recesses "
            "and the frame in the plate's rim.",
            "3.3 step 2",
        ),
        # mixed once the mold is ready: the rubber's pot life runs from the mix
        (f"Mix and degas {cm.name} for the top half of the rubber core mold.", "3.3 step 1"),
        (
            f"Pour {mm3_to_ml(top_pour.volume_mm3):.1f} ml of {cm.name} around the core "
            f"model, up to the {level} {_level(top_pour)} mm above the plate, and let it cure "
            "(Fig. 3-11 A).",
            "3.3 step 2",
        ),
        (
            "Spray mold release on the cured rubber (silicone sticks to silicone); pour "
            f"{mm3_to_ml(bottom_pour.volume_mm3):.1f} ml of {cm.name} on it, to the frame's "
            "rim, and let it cure.",
            "3.3 step 2",
        ),
        (
            "Turn the core mold over; lift off the plate and the top half, take out the core "
            "model, and push the bottom half out of the frame (a PLA frame would soften at "
            "the wax's temperature). "
            + (
                f"Lay the carbon-fibre support rod(s) ({rod_txt}) into the bottom half's "
                "grooves and close the top half on them: the rods' ends, in blind grooves of "
                "both halves, register them."
                if rods
                else "The cores have no support rod (too short for one): close the top half on "
                "the bottom half with their outer faces flush, as no rod registers them."
            )
            + (
                f" The top half is only {_level(top_pour)} mm thick: peel it off the core "
                "model from one end, never lift it by an edge, and lay it back flat, from the "
                "same end."
                if top_pour.solid.extents[2] < THIN_HALF_MM
                else ""
            ),
            "3.3 step 3",
        ),
        (
            f"Heat {bw.name} (melts at {bw.melt_temperature_c:g} degC) to "
            f"{bw.pour_temperature_c:g} degC and the closed rubber mold to the same "
            f"temperature; inject {wax_ml:.1f} ml ({wax_g:.1f} g) with a syringe, topping up "
            "while it shrinks"
            + (
                f"; fill each pocket of the rubber only up to its face, and fill the {wells} "
                "whose faces lie below the rubber's top through the well over each"
                if wells
                else f"; the rubber holds the wax in {wax_pieces} separate pockets: fill each "
                "through its own opening"
                if wax_pieces > 1
                else ""
            )
            + "; when cool, lift off the top half and the wax core(s) (Fig. 3-11 B).",
            "3.3 step 4",
        ),
        *_cutting_steps(placed),
        (
            (
                "Shave the pour flat (under 0.2 mm) off the crown of the wax core(s). "
                if shaved
                else ""
            )
            # the halves' walls slide on the cast with little draft (the design's walls are
            # vertical): the draft warnings ask for release, and this is where it goes on
            + "Spray mold release on the mold halves' cavity faces. "
            + "Lay the wax core(s) with their rods"
            + (f" and the {_listed(with_cores)}" if with_cores else "")
            + (" into one mold half" if pieces else " into the core seats of one mold half")
            + (
                f", thread the {_listed(tabbed)} over the rods' ends by its holes, its tabs "
                "in the half's slots,"
                if tabbed
                else ""
            )
            + (" and fit the " + _listed(n for n, _, _, _ in pieces) + ";" if pieces else ",")
            + f" close the other half (split {split_words}) {closing_words(features)} "
            "(Fig. 3-11 C, 3-12 C)."
            + (
                f" The {sheet} hangs {hang_mm:.0f} mm below the mold: stand it, pour face up, "
                f"on two blocks at least {hang_mm + STAND_CLEARANCE_MM:.0f} mm tall, one under "
                f"each half, clear of the {sheet}."
                if sheet is not None and hang_mm > 0
                else ""
            ),
            "3.3 step 5",
        ),
        (f"Mix and degas {body_mat.name}.", "3.3 step 6"),
        (
            f"Pour {body_ml:.1f} ml of {body_mat.name}"
            + (
                f", up to the underside of the {' and '.join(finishing[1][1])} (a sheet that "
                "nothing holds sinks in the liquid rubber),"
                if 1 in finishing
                else f", slowly beside one edge of the {' and '.join(tabbed)}: the rubber runs "
                "down past it and rises under it from that side while the air leaves by the "
                "other; degas the filled mold once more (air left under the sheet's flat "
                "underside escapes past its edge),"
                if tabbed
                else f", up to {free_mm:.1f} mm below the mold's rim (the "
                f"{' and '.join(p.name for p, _ in layers[1])} fills the rest: the mix is "
                "weighed out with some over),"
                if free_mm > 0
                else ""
            )
            + " and let it cure (Fig. 3-11 D).",
            "3.3 step 7",
        ),
    ]
    closes = _closing_pour(layers, sensors)
    melt_out = [
        (
            (
                f"Open the mold: remove the {_listed(opening)}, in that order (Fig. 3-11 F)."
                if opening
                else "Remove the loose pieces and open the mold (Fig. 3-11 F)."
            ),
            "3.3 step 9",
        ),
        (
            f"Melt out the wax {'cores' if len(actuator.chambers) > 1 else 'core'} upright in an "
            f"oven above {bw.melt_temperature_c:g} degC "
            + (
                "and pull out the support rod"
                if len(rods) == 1
                else f"and pull out the {len(rods)} support rods"
                if rods
                else "and let it drain through the inlet(s)"
            )
            + " (Fig. 3-11 G).",
            "3.3 step 10",
        ),
        ("Cook out the remaining wax in boiling water.", "3.3 step 11"),
    ]
    # sensors would go through the oven and the boiling water: the wax comes out of the first
    # layer before the pour that embeds them, and the piece goes back into its mold (Fig. 3-21)
    sensor_pour = min(closes, default=None)
    for k, layer in enumerate(layers[1:], start=1):
        m = get_material(layer[0][0].material)
        ml = mm3_to_ml(sum(s.volume for _, s in layer))
        glued = [p.name for (p, _), c in zip(sensors, closes, strict=True) if c == k]
        laid_here = [(p, s) for (p, s), c in zip(placed, placing, strict=True) if c == k]
        films = [p.name for p, _ in laid_here if p.role == "film"]
        laid = [p.name for p, _ in laid_here if not (glued and p.role == "film")]
        # a part whose holes the rods run through is threaded over them, from above: whatever
        # holds the rods' upper ends (the fish tail's rod bridge) comes off for it
        threaded = [p.name for p, s in laid_here if p.name in laid and _threaded(s, rods)]
        holders = [n for n, *_ in pieces if "bridge" in n]
        if k == sensor_pour:
            steps += melt_out
            steps.append(
                (
                    "Put the rubber piece, its cavities empty, back into the mold"
                    + (f", refit the {_listed(n for n, _, _, _ in pieces)}" if pieces else "")
                    + " and close it as before, without the wax core and the rod (Fig. 3-21).",
                    "3.6.2.1",
                )
            )
        steps.append(
            (
                (
                    f"Lift off the {' and '.join(holders)}, thread the {', '.join(threaded)} "
                    "over the rods by its holes, lay it on the cured layer and refit the "
                    f"{' and '.join(holders)}. "
                    if threaded and holders
                    else f"Thread the {', '.join(threaded)} over the rods by its holes and lay "
                    "it on the cured layer. "
                    if threaded
                    else ""
                )
                + (
                    f"Lay the {', '.join(n for n in laid if n not in threaded)} on the cured "
                    "layer. "
                    if any(n not in threaded for n in laid)
                    else ""
                )
                + (
                    f"Glue the {' and '.join(glued)} onto the {' and '.join(films)} (Fig. 3-21 "
                    "d), their leads taped along it to its end at the base, and lay it, sensors "
                    "up, on the cured layer (Fig. 3-21 e); hold the leads up out of the mold "
                    "there, so that they leave the cast at the base. "
                    if glued and films
                    else f"Glue the {' and '.join(glued)} onto the cured layer (Fig. 3-21 d). "
                    if glued
                    else ""
                )
                + _positions(
                    [(p, q) for p, q in laid_here if p.name in laid or p.name in films]
                    + [(p, q) for p, q in sensors if p.name in glued],
                    layers,
                )
                + (
                    f"Mix and degas {m.name}; pour {ml:.1f} ml over the "
                    f"{' and '.join(finishing[k][1])} to finish the {finishing[k][0]} and let it "
                    "cure."
                    if k in finishing
                    else f"Mix and degas {m.name}; pour {ml:.1f} ml on top of the cured pleats to "
                    f"form the {layer[0][0].name} and let it cure (Fig. 3-11 E)."
                ),
                "3.3 step 7" if k in finishing else "3.3 step 8",
            )
        )
    if sensor_pour is None:
        steps += melt_out
    else:
        steps.append(("Open the mold and take the part out (Fig. 3-21).", "3.3 step 9"))
    back_holes = [q for c in actuator.chambers for q in c.ports if q.kind == "plug"]
    inlets = sorted({q.diameter for c in actuator.chambers for q in c.ports if q.kind == "inlet"})
    sizes = " / ".join(f"{d:g}" for d in inlets)
    tubing = (
        "Glue silicone tubing"
        + (f" of {sizes} mm outer diameter (the inlet's bore)" if inlets else "")
        + " into the inlet(s) with silicone sealant (Fig. 3-11 H; the thesis' gripper: "
        f"{THESIS_TUBING}, {THESIS_ADHESIVE}).",
        "3.3 step 13",
    )
    if plugs:
        # primed by the pump itself (4.5), so the inlets are connected first
        steps.append(tubing)
        steps.append(
            (
                "Connect the pump's outlets to the inlet tubing and, under water with the plug "
                "bores open, run the self-priming pump at a low frequency until no more air "
                f"leaves them; then insert the {_listed(p.name for p in plugs)} (thesis 4.5).",
                "3.3 step 12",
            )
        )
        return [Step(i + 1, text, section) for i, (text, section) in enumerate(steps)]
    elif back_holes:  # a blind chamber has no outlet to plug
        steps.append(
            (
                (
                    "Plug the back hole"
                    if len(back_holes) == 1
                    else f"Plug the {len(back_holes)} back holes"
                )
                + " with "
                + " / ".join(f"{d:g}" for d in sorted({q.diameter for q in back_holes}))
                + f" mm silicone cord and silicone sealant (Fig. 3-11 H; the thesis' gripper: "
                f"{THESIS_CORD}).",
                "3.3 step 12",
            )
        )
    steps.append(tubing)
    return [Step(i + 1, text, section) for i, (text, section) in enumerate(steps)]


def _level(top_pour) -> str:
    """How high the top half stands on the plate (its pour's depth, as poured upside down)."""
    lo, hi = top_pour.solid.bounds
    return f"{float(hi[2] - lo[2]):.1f}"


def _rod_radius(rod: Solid) -> float:
    ext = np.sort(rod.extents)
    return float(ext[1] / 2)
