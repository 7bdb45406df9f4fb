"""Pour openings: whether the top of a poured region lets the liquid in, and the flat that does.

A pour fills its region from above, through the region's top: the liquid's free surface. A
region whose top is a point or a line (a round channel's crown lying at the face of a one-piece
mold) is sealed, however the mold around it is drawn: a pour needs an opening that admits a
stream, here a disc of :data:`MIN_POUR_OPENING_MM` in the region's section just under its top.
"""

from __future__ import annotations

import manifold3d as m3d
import numpy as np

from fabkit.casting import MIN_POUR_OPENING_MM
from fabkit.solid import Solid

__all__ = [
    "INSET_MM",
    "MIN_POUR_OPENING_MM",
    "OPENING_PROBE_MM",
    "OPENING_TOL_MM",
    "admits_opening",
    "crown_flat",
    "opens_to_air",
]

#: An opening narrower than asked by less than this passes the checks (mm), a printer's
#: resolution: a faceted circle's chords lie inside it by r (1 - cos(pi / n)), 0.015 mm at
#: r = 7 mm with 48 segments, so a ring drawn exactly 1 mm wide measures 0.985 mm. It covers
#: the sag of radii up to 23 mm at 48 segments. Our choice.
OPENING_TOL_MM = 0.05
#: Depth under the top at which the opening is measured (mm): a section exactly at the top is
#: degenerate.
OPENING_PROBE_MM = 0.01
#: A flat is made this much wider than asked, so that it passes the check it is made for.
_FLAT_MARGIN = 0.02
#: The depth of a flat is found to this precision (mm).
_DEPTH_TOL_MM = 1e-3
#: A flat's prism is drawn this much inside the section it is made from and reaches this much
#: deeper (mm): its walls then cross the solid's surface instead of running along it, which
#: would leave edges an STL cannot close.
INSET_MM = 0.005
#: (inset, extra depth) of the flat prisms tried in turn (mm), each within a printer's
#: resolution of the first.
_FLAT_TRIES = ((INSET_MM, 0.05), (0.013, 0.07), (0.029, 0.11), (0.047, 0.13))


def _holds_disc(section, width: float) -> bool:
    """Whether the cross-section (a manifold3d CrossSection) contains a disc of ``width``."""
    return not section.offset(-width / 2.0, m3d.JoinType.Round).is_empty()


def _admits_at(solid: Solid, z: float, width: float) -> bool:
    return _holds_disc(solid.manifold.slice(float(z)), width)


def admits_opening(solid: Solid, width: float = MIN_POUR_OPENING_MM) -> bool:
    """Whether ``solid``'s section :data:`OPENING_PROBE_MM` under its top contains a disc of
    diameter ``width`` (less :data:`OPENING_TOL_MM`)."""
    return _admits_at(solid, float(solid.bounds[1][2]) - OPENING_PROBE_MM, width - OPENING_TOL_MM)


def opens_to_air(piece: Solid, obstacles, roof: float, width: float = MIN_POUR_OPENING_MM) -> bool:
    """Whether the top of ``piece`` (one connected region of a pour) opens to the air through
    a disc of ``width``: its section :data:`OPENING_PROBE_MM` under its top, less the shadow of
    every solid of ``obstacles`` (the parts in place during the pour) between its top and
    ``roof``, seen from above (less :data:`OPENING_TOL_MM`)."""
    lo, hi = piece.bounds
    z = float(hi[2])
    section = piece.manifold.slice(z - OPENING_PROBE_MM)
    if roof > z + OPENING_PROBE_MM:
        above = Solid.box_between(
            (lo[0] - 1.0, lo[1] - 1.0, z + OPENING_PROBE_MM), (hi[0] + 1.0, hi[1] + 1.0, roof)
        )
        a_lo, a_hi = above.bounds
        for solid in obstacles:
            s_lo, s_hi = solid.bounds
            if np.all(s_lo <= a_hi) and np.all(a_lo <= s_hi):
                shadow = (solid & above).manifold.project()
                if not shadow.is_empty():
                    section = section - shadow
    return _holds_disc(section, width - OPENING_TOL_MM)


def crown_flat(solid: Solid, width: float = MIN_POUR_OPENING_MM) -> Solid | None:
    """The prism that flattens ``solid``'s crown into an opening of ``width`` (None when its top
    admits it already, or when no section near the top is that wide): its section at the
    shallowest depth ``d`` where a disc of ``width`` fits, extruded from there up to
    :data:`INSET_MM` over the top. A round channel of radius ``r`` gets a flat at
    ``d = r - sqrt(r^2 - width^2 / 4)`` under its crown: 0.09 mm on the 2.8 mm channel."""
    top = float(solid.bounds[1][2])
    if _admits_at(solid, top - OPENING_PROBE_MM, width * (1.0 + _FLAT_MARGIN)):
        return None
    # the prism's walls cross the solid's facets; where a crossing falls next to a facet's
    # vertex the union keeps vertex pairs an STL merges into broken edges, so the first of a
    # few slightly different prisms that unites cleanly is taken
    flat = None
    for inset, deeper in _FLAT_TRIES:
        w = width * (1.0 + _FLAT_MARGIN) + 2.0 * inset
        d = _shallowest_depth(solid, top, w)
        if d is None:
            return None  # nowhere near the top is it that wide (the check says so)
        # the section opened by the disc (eroded, then grown back less the inset): round
        # ends instead of the section's own corners, which lie on the solid's edges
        section = (
            solid.manifold.slice(top - d)
            .offset(-w / 2.0, m3d.JoinType.Round)
            .offset(w / 2.0 - inset, m3d.JoinType.Round)
        )
        base = top - d - deeper
        # up to a hair over the crown: a prism topped at the crown would hold the crown's edge
        # in its top face, a contact an STL cannot close
        flat = Solid.extrude(list(section.to_polygons()), top + INSET_MM - base, offset=base)
        if (solid + flat).stl_edge_defects() == 0:
            return flat
    return flat  # the closed-manifold check reports it


def _shallowest_depth(solid: Solid, top: float, width: float) -> float | None:
    """The depth under ``top`` from which ``solid``'s section admits a disc of ``width``: the
    first of depths doubling from :data:`OPENING_PROBE_MM` that admits it (deeper sections of a
    tube around a rod are thin again), refined by bisection to :data:`_DEPTH_TOL_MM`; None when
    none within the solid's height does."""
    lo, hi = OPENING_PROBE_MM, 2.0 * OPENING_PROBE_MM
    extent = float(solid.extents[2])
    while not _admits_at(solid, top - hi, width):
        lo, hi = hi, 2.0 * hi
        if hi >= extent:
            return None
    while hi - lo > _DEPTH_TOL_MM:
        mid = (lo + hi) / 2.0
        lo, hi = (lo, mid) if _admits_at(solid, top - mid, width) else (mid, hi)
    return hi
