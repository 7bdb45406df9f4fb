"""Open trays for the cast parts a process embeds but does not pour in its own mold: made
beforehand, then laid in (the bidirectional pleated segment's Mold Star 30 constraint layer,
the cylindrical segment's inner layer and endplates when it is made by lost wax).

A part gets a tray when it is a prism: equal to its own section swept straight along one axis
(checked, not assumed). It stands in its pocket along that axis, the shortest such one (a
layer lies flat, a tube stands up); the pocket's rim is flush with the part's top, the pour
surface, and the tray's floor and bosses form its other faces and its through holes. The tray
leaves downward (the part is lifted out). A cast part that is no prism is listed as made
beforehand without a tray.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabkit.materials import get_material
from fabkit.solid import Solid, turn_to_z

from .base import MoldPart, OpenFace, Pour
from .features import MoldFeatures

__all__ = ["TRAY_STAGE", "Trays", "castable", "prism_turn", "top_face", "trays_for"]

#: Stage name of the trays (made before everything else).
TRAY_STAGE = "premade-tray"
#: A part is a prism when it differs from its swept section by less than this share of its
#: volume (round-off of the booleans).
PRISM_TOL = 1e-6
#: Pockets in one tray stand this far apart besides their walls (mm).
POCKET_GAP_MM = 2.0

#: The pour surface of a pocket: the part's top within this (mm).
OPEN_FACE_BAND_MM = 1e-3


def castable(material: str) -> bool:
    """Whether ``material`` is poured (a mixed rubber) rather than bought or cut."""
    return get_material(material).mix_ratio_by_mass is not None


def prism_turn(solid: Solid) -> np.ndarray | None:
    """The rotation (4x4) standing ``solid`` on the shortest axis along which it is a prism,
    or None when it is none."""
    for k in sorted(range(3), key=lambda i: float(solid.extents[i])):
        turn = turn_to_z(np.eye(3)[k])
        s = solid.transform(turn)
        lo, hi = s.bounds
        section = s.manifold.slice(float(lo[2] + hi[2]) / 2.0)
        if section.is_empty():
            continue
        sweep = Solid.extrude(
            list(section.to_polygons()), float(hi[2] - lo[2]), offset=float(lo[2])
        )
        if (sweep - s).volume + (s - sweep).volume <= PRISM_TOL * s.volume:
            return turn
    return None


@dataclass(frozen=True)
class Trays:
    """The tray stage: the tray part, one pour per part (its solid where the tray holds it),
    each part's placement from the cast frame into the tray's, and the parts without a tray."""

    parts: tuple[MoldPart, ...]
    pours: tuple[Pour, ...]
    placements: dict[str, np.ndarray]
    untrayed: tuple[str, ...]


def trays_for(items, f: MoldFeatures, print_material: str) -> Trays:
    """The tray of the ``(part, solid)`` pairs (solids in the cast frame) that are cast and
    prisms, pockets side by side along x."""
    placements, pours, pockets, untrayed = {}, [], [], []
    x_next = 0.0
    for part, solid in items:
        turn = prism_turn(solid)
        if turn is None:
            untrayed.append(part.name)
            continue
        lo, hi = solid.transform(turn).bounds
        move = np.eye(4)
        move[:3, 3] = (x_next - lo[0], -lo[1], -lo[2])
        placement = move @ turn
        placed = solid.transform(placement)
        placements[part.name] = placement
        p_lo, p_hi = placed.bounds
        w = f.wall
        pockets.append(
            Solid.box_between((p_lo[0] - w, p_lo[1] - w, -w), (p_hi[0] + w, p_hi[1] + w, p_hi[2]))
            - placed
        )
        pours.append(
            Pour(
                part.name,
                part.material,
                placed,
                0,
                TRAY_STAGE,
                f"made beforehand in the tray, then laid in: the {part.name}",
            )
        )
        x_next = float(p_hi[0]) + 2.0 * w + POCKET_GAP_MM
    parts: tuple[MoldPart, ...] = ()
    if pockets:
        # one floor under every pocket: one printed part
        lo = np.min([q.bounds[0] for q in pockets], axis=0)
        hi = np.max([q.bounds[1] for q in pockets], axis=0)
        floor = Solid.box_between(lo, (hi[0], hi[1], 0.0))
        parts = (
            MoldPart.from_assembled(
                "premade-tray",
                Solid.union_all([floor, *pockets]),
                "mold",
                print_material,
                pull=(0.0, 0.0, -1.0),
                order=1,
                stage=TRAY_STAGE,
                notes="open tray, one pocket per part made beforehand; its rims are the pour "
                "surfaces",
            ),
        )
    return Trays(parts, tuple(pours), placements, tuple(untrayed))


def top_face(name: str, solid: Solid) -> OpenFace:
    """The open pour surface of a part standing in its pocket: its top face."""
    lo, hi = solid.bounds
    return OpenFace(
        name,
        "pour",
        (float(lo[0] - 1), float(lo[1] - 1), float(hi[2] - OPEN_FACE_BAND_MM)),
        (float(hi[0] + 1), float(hi[1] + 1), float(hi[2] + 1)),
    )
