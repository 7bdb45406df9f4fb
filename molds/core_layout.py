"""Where the rubber core mold holds the wax cores (thesis Process 3.3 steps 2-4, Fig. 3-11
A-B, Fig. 3-17), and the openings through which the wax gets into each of them.

The wax is injected into the rubber from its open top after the lid and the core model are
taken out. Each core is turned far face up (its chamber's direction to +z): in the actuator
frame the bidirectional pleated segment's lower core would lie sealed under the upper one.
Several cores are laid side by side along y, two rubber walls apart, their far faces on one
level, the rubber's top.

The support rod splits a core into pieces where it fills the passage between its pockets (the
pleats, the fish tail's slots), and each piece takes its own wax. A piece whose top is a crown
gets a flat there (:func:`fabkit.molds.openings.crown_flat`; 0.09 mm on the 2.8 mm channel),
in the core mold only: it is shaved off the wax before the core goes into the outer mold. A
piece whose top lies below the rubber's (the fish tail's slots follow its taper) gets a well:
the core model carries a column from that face up to the lid, so the rubber leaves it open and
the wax is filled to the face through it.
"""

from __future__ import annotations

import manifold3d as m3d
import numpy as np

from fabkit.solid import Solid, turn_to_z

from .features import MoldFeatures
from .openings import INSET_MM, OPENING_PROBE_MM, crown_flat

__all__ = ["LEVEL_TOL_MM", "core_mold_layout", "pour_openings"]

#: A piece's top within this of the rubber's top lies in it (mm).
LEVEL_TOL_MM = 1e-6


def core_mold_layout(cores, rods, back: np.ndarray, f: MoldFeatures) -> list[np.ndarray]:
    """One transform per core (``(chamber, whole core)`` pairs in the pour frame) from the pour
    frame into the core mold's (module doc); ``back`` takes the pour frame to the actuator
    frame. A core's rod (``rods``: the support-rod tuples) moves with it."""
    rod_of = {cname: solid for solid, _, cname, _ in rods}
    turned, spans, tops = [], [], []
    for chamber, whole in cores:
        t = turn_to_z(chamber.direction) @ back
        group = [whole] + ([rod_of[chamber.name]] if chamber.name in rod_of else [])
        lows, highs = zip(*(g.transform(t).bounds for g in group), strict=True)
        turned.append(t)
        spans.append((min(float(b[1]) for b in lows), max(float(b[1]) for b in highs)))
        tops.append(float(whole.transform(t).bounds[1][2]))
    moves, y_next = [], None
    for t, (lo, hi), core_top in zip(turned, spans, tops, strict=True):
        shift = np.eye(4)
        shift[2, 3] = max(tops) - core_top  # far faces on one level, the top
        if y_next is not None:
            shift[1, 3] = y_next - lo
        moves.append(shift @ t)
        y_next = hi + shift[1, 3] + 2.0 * f.core_mold_wall
    return moves


def pour_openings(pieces_by_core: list[list[Solid]]) -> tuple[list[list[Solid]], list[Solid]]:
    """The flats and wells (module doc) of each core's wax pieces (core mold frame): ``(flats
    per core, wells)``. The rubber's top is the highest piece's, flats included. A flat belongs
    to the wax; a well to the core model."""
    flats_by_core = [[crown_flat(piece) for piece in pieces] for pieces in pieces_by_core]
    tops = [
        float((piece if flat is None else flat).bounds[1][2])
        for pieces, flats in zip(pieces_by_core, flats_by_core, strict=True)
        for piece, flat in zip(pieces, flats, strict=True)
    ]
    top = max(tops)
    wells = []
    for pieces, flats in zip(pieces_by_core, flats_by_core, strict=True):
        for piece, flat in zip(pieces, flats, strict=True):
            # the face a well rises from: the flat's own (a clean prism), else the piece's top
            face_of = piece if flat is None else flat
            z = float(face_of.bounds[1][2])
            if z < top - LEVEL_TOL_MM:
                # from just under the face (so the column joins the core) up to the rubber's
                # top, drawn a hair inside the face: walls along the piece's own would leave
                # edges an STL cannot close
                z0 = z - OPENING_PROBE_MM
                face = face_of.manifold.slice(z0).offset(-INSET_MM, m3d.JoinType.Miter)
                wells.append(Solid.extrude(list(face.to_polygons()), top - z0, offset=z0))
    return [[f for f in flats if f is not None] for flats in flats_by_core], wells
