"""Lost-wax casting, second half: the core-mold stage (Fig. 3-11 A-B), its vents, and the
numbered process steps (Process 3.3) instantiated with a mold set's numbers.

Split from :mod:`fabkit.molds.lost_wax` to keep each module to one job.
"""

from __future__ import annotations

import numpy as np

from fabkit.materials import get_material
from fabkit.solid import Solid
from fabkit.units import mm3_to_ml

from .base import MoldPart, Pour, Step
from .features import MoldFeatures, highest_points, spout_position, spout_solid, vent_solids

#: Stage name of the core-making assembly (steps A-B).
CORE_STAGE = "core-mold"

#: Printed mold material and the materials named by the thesis (footnotes 14-16).
PRINT_MATERIAL = "pla"
CORE_MOLD_MATERIAL = "mold-star-30"
WAX = "beeswax"
ROD = "carbon-fiber-rod"


def _core_mold_stage(chambers, rod_solids, f: MoldFeatures):
    """Steps A-B: core model, box, lid (spout and vents) and the rubber core mold, in the
    actuator frame (the chambers' far faces flush with the rubber's top, open for the wax)."""
    model = Solid.union_all([*chambers, *rod_solids])
    lo, hi = model.bounds
    s = f.core_mold_wall
    s_lo, s_hi = lo - s, np.array([hi[0] + s, hi[1] + s, hi[2]])
    rubber_space = Solid.box_between(s_lo, s_hi)
    rubber = rubber_space - model
    w = f.wall
    box = Solid.box_between(s_lo - w, (s_hi[0] + w, s_hi[1] + w, s_hi[2])) - rubber_space
    lid = Solid.box_between(
        (s_lo[0] - w, s_lo[1] - w, s_hi[2]), (s_hi[0] + w, s_hi[1] + w, s_hi[2] + w)
    )
    top_z = float(s_hi[2])
    section = rubber.manifold.slice(top_z - 0.5)
    spout_xy = spout_position(section, f)
    holes = []
    if spout_xy is not None:
        holes.append(spout_solid(*spout_xy, top_z, top_z + w, f))
        vents = _vent_points(rubber, section, spout_xy, f)
        holes.append(vent_solids(vents, top_z + w + 0.1, f))
    lid = lid.cut_all(holes)
    parts = [
        MoldPart.from_assembled(
            "core-mold-lid",
            lid,
            "core-mold",
            PRINT_MATERIAL,
            pull=(0, 0, 1),
            order=1,
            stage=CORE_STAGE,
            notes="holds the core model; pour spout and vents",
        ),
        MoldPart.from_assembled(
            "core-model",
            model,
            "core-mold",
            PRINT_MATERIAL,
            order=2,
            stage=CORE_STAGE,
            notes="printed positive of the wax core with the rod passage; peeled out of the rubber",
        ),
        MoldPart.from_assembled(
            "core-mold-rubber",
            rubber,
            "core-mold",
            CORE_MOLD_MATERIAL,
            pull=(0, 0, 1),
            order=3,
            stage=CORE_STAGE,
            notes="cast around the core model (step A)",
        ),
        MoldPart.from_assembled(
            "core-mold-box",
            box,
            "core-mold",
            PRINT_MATERIAL,
            stage=CORE_STAGE,
        ),
    ]
    pour = Pour("core-mold-rubber", CORE_MOLD_MATERIAL, rubber, 1, CORE_STAGE, "step A")
    return parts, pour


def _vent_points(cavity: Solid, section, spout_xy, f: MoldFeatures) -> list[np.ndarray]:
    """A vent at the highest region of each connected part of the cavity, as far from the spout
    as the section allows (air is pushed away from the incoming pour)."""
    import manifold3d as m3d

    out = []
    eroded = section.offset(-(f.vent_diameter / 2 + 0.1), m3d.JoinType.Round)
    pts = (
        np.vstack([np.asarray(p) for p in eroded.to_polygons()]) if not eroded.is_empty() else None
    )
    for top in highest_points(cavity):
        if pts is None:
            continue
        far = pts[np.argmax(np.linalg.norm(pts - np.asarray(spout_xy), axis=1))]
        out.append(np.array([far[0], far[1], top[2]]))
    # one vent per (x, y), from the lowest start: coaxial vents of one diameter are one hole,
    # and the union of many (one per enclosed section of a fish tail) meshes their common wall
    # as fans of slivers that the lid's top face cut into float32-coincident vertices
    lowest: dict[tuple[float, float], np.ndarray] = {}
    for p in out:
        key = (float(p[0]), float(p[1]))
        if key not in lowest or p[2] < lowest[key][2]:
            lowest[key] = p
    return list(lowest.values())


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
            f"{mm3_to_ml(q.volume_mm3):.1f} ml into the pocket of the {q.name}" for q in mine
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
    core_pour,
    z_split,
    pieces,
    plugs,
    sensors,
    *,
    shaved=False,
    wells=0,
    placed=(),
    premade=(),
) -> list[Step]:
    """Process 3.3 steps 1-13 with this design's materials and quantities (``wax`` as poured).
    ``shaved``: a core has a pour flat to shave off first; ``wells`` counts the pockets
    filled through a well in the rubber (core_layout); ``placed`` holds the ``(part, solid)``
    that stay embedded (films, layers made beforehand, inlets): laid in with the cores, or on
    the cured layer under a later pour (:func:`_placing_pour`); ``premade`` the pours of the
    parts made beforehand in the tray (molds.trays)."""
    bw = get_material(WAX)
    cm = get_material(CORE_MOLD_MATERIAL)
    wax_ml = mm3_to_ml(wax.volume)
    wax_g = wax.volume * bw.density_kg_m3 * 1e-6
    rod_txt = (
        ", ".join(
            f"{2 * _rod_radius(r[0]):.2f} mm x {float(r[0].extents.max()):.1f} mm" for r in rods
        )
        or "none"
    )
    body = layers[0]
    body_mat = get_material(body[0][0].material)
    body_ml = mm3_to_ml(sum(s.volume for _, s in body))
    placing = _placing_pour(layers, placed)
    with_cores = [p.name for (p, _), k in zip(placed, placing, strict=True) if k == 0]
    steps = [
        *_premade_steps(premade),
        (f"Mix and degas {cm.name} for the rubber core mold.", "3.3 step 1"),
        (
            f"Print the core model, box and lid; pour {mm3_to_ml(core_pour.volume_mm3):.1f} ml "
            f"of {cm.name} through the lid's spout and let it cure; remove lid and core model "
            "(Fig. 3-11 A).",
            "3.3 step 2",
        ),
        (f"Lay the carbon-fibre support rod(s) ({rod_txt}) into the rubber mold.", "3.3 step 3"),
        (
            f"Heat {bw.name} (melts at {bw.melt_temperature_c:g} degC) to "
            f"{bw.pour_temperature_c:g} degC and the mold to the same temperature; inject "
            f"{wax_ml:.1f} ml ({wax_g:.1f} g) with a syringe, topping up while it shrinks"
            + (
                f"; fill each pocket only up to its face, the {wells} below the rubber's top "
                "through their wells"
                if wells
                else ""
            )
            + "; demold when cool (Fig. 3-11 B).",
            "3.3 step 4",
        ),
        (
            (
                "Shave the pour flat (under 0.2 mm) off the crown of the wax core(s). "
                if shaved
                else ""
            )
            + "Lay the wax core(s) with their rods"
            + (f" and the {', '.join(with_cores)}" if with_cores else "")
            + (
                " into one mold half and fit the " + ", ".join(n for n, _, _, _ in pieces) + ";"
                if pieces
                else " into the core seats of one mold half,"
            )
            + f" close the other half (split at z = {z_split:.2f} mm) on the alignment keys and "
            "clamp the ears with screws (Fig. 3-11 C, 3-12 C).",
            "3.3 step 5",
        ),
        (f"Mix and degas {body_mat.name}.", "3.3 step 6"),
        (f"Pour {body_ml:.1f} ml of {body_mat.name} and let it cure (Fig. 3-11 D).", "3.3 step 7"),
    ]
    closes = _closing_pour(layers, sensors)
    for k, layer in enumerate(layers[1:], start=1):
        m = get_material(layer[0][0].material)
        ml = mm3_to_ml(sum(s.volume for _, s in layer))
        glued = [p.name for (p, _), c in zip(sensors, closes, strict=True) if c == k]
        laid = [p.name for (p, _), c in zip(placed, placing, strict=True) if c == k]
        steps.append(
            (
                (f"Lay the {', '.join(laid)} on the cured layer. " if laid else "")
                + (
                    f"Glue the {' and '.join(glued)} into "
                    f"{'their pockets' if len(glued) > 1 else 'its pocket'} on the cured "
                    "layer (Fig. 3-21 d). "
                    if glued
                    else ""
                )
                + f"Pour {ml:.1f} ml of {m.name} on top of the cured pleats to form the "
                f"{layer[0][0].name} (Fig. 3-11 E).",
                "3.3 step 8",
            )
        )
    steps += [
        (
            "Remove the loose pieces and open the mold in the parts' withdraw order (Fig. 3-11 F).",
            "3.3 step 9",
        ),
        (
            f"Melt out the wax core upright in an oven above {bw.melt_temperature_c:g} degC "
            "and pull out the support rod (Fig. 3-11 G).",
            "3.3 step 10",
        ),
        ("Cook out the remaining wax in boiling water.", "3.3 step 11"),
        (
            f"Prime the cavities through the open plug bores, then insert the "
            f"{', '.join(p.name for p in plugs)} (thesis 4.5)."
            if plugs
            else "Plug the back hole(s) with silicone cord and adhesive (Fig. 3-11 H).",
            "3.3 step 12",
        ),
        ("Glue silicone tubing into the inlet(s) (Fig. 3-11 H).", "3.3 step 13"),
    ]
    return [Step(i + 1, text, section) for i, (text, section) in enumerate(steps)]


def _rod_radius(rod: Solid) -> float:
    ext = np.sort(rod.extents)
    return float(ext[1] / 2)
