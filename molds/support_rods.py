"""Support rods of lost-wax cores (thesis Process 3.3, Fig. 3-11 A-B, Fig. 3-12): the rod a
wax core stands on in the core mold and in the cast, measured on the chamber it is made from.

A chamber with a straight passage through it (two opposite, colinear ports) gets a rod of the
passage's own outline through both ends into the core seats (:func:`support_rod`); a blind
chamber gets a thinner rod from near its far end out through its port (:func:`blind_rod`).
Both return ``(solid, pull direction, chamber name, port names)`` in the pour frame.
"""

from __future__ import annotations

import numpy as np

from fabkit.actuators.base import Chamber
from fabkit.errors import GeometryError
from fabkit.solid import Solid

from .base import box_corners
from .features import MoldFeatures, axis_cylinder

#: Two ports count as the two ends of one straight passage within this angle/offset.
COLINEAR_TOL = 1e-6
AXIS_OFFSET_TOL_MM = 0.5

#: Measured rod axes are rounded to 0.1 um and radii within 0.1 % of the port's taken as the
#: port's (the section is measured on a float mesh; printers resolve ~0.1 mm).
SNAP_DECIMALS = 4
SNAP_REL = 1e-3

#: A blind chamber's support rod is this fraction of its passage's radius (the wax around it is
#: then half the radius thick) and stops this many passage diameters short of the far end.
BLIND_ROD_RATIO = 0.5
BLIND_ROD_COVER = 1.0


def support_rod(chamber: Chamber, to_pour: np.ndarray, f: MoldFeatures, segments: int):
    """The support rod along the chamber's straight through-passage (two opposite, colinear
    ports), extended by ``f.seat_depth`` into the core seats at both ends. Returns ``(solid,
    pull direction, chamber name, port names)`` or None. The rod's axis and radius are measured
    on the chamber's section inside the first port, so the rod fills the passage exactly."""
    rot, shift = to_pour[:3, :3], to_pour[:3, 3]
    ports = [
        (p, rot @ np.asarray(p.position, float) + shift, rot @ np.asarray(p.direction, float))
        for p in chamber.ports
    ]
    for i, (pa, xa, da) in enumerate(ports):
        for pb, xb, db in ports[i + 1 :]:
            if abs(float(da @ db) + 1.0) > COLINEAR_TOL:
                continue
            off = (xb - xa) - ((xb - xa) @ da) * da
            if np.linalg.norm(off) > AXIS_OFFSET_TOL_MM:
                continue
            solid = chamber.solid.transform(to_pour)
            centre, radius = passage_section(solid, xa - da * pa.diameter / 2, da)
            # snap to the design values so the rod's surface coincides with the passage's
            # instead of lying a rounding error inside or outside it
            centre = np.round(centre, SNAP_DECIMALS)
            if abs(radius - pa.diameter / 2) < SNAP_REL * pa.diameter:
                radius = pa.diameter / 2
            length = float(abs((xb - xa) @ da))
            # from f.seat_depth beyond port a (the section was taken half a diameter inside it)
            start = centre + da * (float((xa - centre) @ da) + f.seat_depth)
            rod = passage_rod(solid, centre, radius, -da, length + 2 * f.seat_depth, start)
            if rod is None:
                rod = axis_cylinder(radius, start, -da, length + 2 * f.seat_depth, segments)
            pull = tuple(float(v) for v in db) if pb.kind == "plug" else tuple(map(float, da))
            return rod, pull, chamber.name, (pa.name, pb.name)
    return None


def passage_rod(solid: Solid, centre, radius: float, d, length: float, start) -> Solid | None:
    """The rod as the passage's own outline swept along unit ``d`` from ``start`` for
    ``length``: the section of ``solid`` (the chamber) in a thin slab at ``centre``, seen along
    ``d``. A rod rebuilt at the mold's segment count pokes out of a passage made at another
    (0.1-0.3 mm^3 along its length). None when the slab meets more than the passage."""
    d = np.asarray(d, float)
    half = np.full(3, 1.5 * radius)
    k = int(np.argmax(np.abs(d)))
    half[k] = 1e-3
    piece = solid & Solid.box_between(centre - half, centre + half)
    if piece.is_empty or len(piece.components()) != 1:
        return None
    s0 = float(np.asarray(start, float) @ d)
    return piece.prism_along(tuple(d), s0, s0 + length)


def blind_rod(chamber: Chamber, to_pour: np.ndarray, held, f: MoldFeatures, segments: int):
    """A support rod for a blind chamber (one inlet, no passage through): a thinner rod
    (:data:`BLIND_ROD_RATIO` of the passage) from :data:`BLIND_ROD_COVER` passage diameters short
    of the chamber's far end, out through the port and past everything held in the mold
    (``held``: bounds of cast and inserts) into a seat ``f.seat_depth`` deep. The wax stands on
    it in the core mold and the cast, and drains through the port once it is pulled. Same
    return as :func:`support_rod`, or None when the passage is not straight along an axis."""
    rot, shift = to_pour[:3, :3], to_pour[:3, 3]
    solid = chamber.solid.transform(to_pour)
    verts, _ = solid.arrays()
    corners = box_corners(*held)
    for port in chamber.ports:
        if port.kind == "plug":
            continue
        x = rot @ np.asarray(port.position, float) + shift
        d = rot @ np.asarray(port.direction, float)  # outward
        try:
            centre, radius = passage_section(solid, x - d * port.diameter / 2, d)
        except GeometryError:
            continue
        centre = np.round(centre, SNAP_DECIMALS)
        depth = float(np.max((verts - centre) @ -d))  # port to the chamber's far end
        inner = depth - BLIND_ROD_COVER * 2 * radius
        if inner < 2 * radius:
            continue
        outer = float(np.max((corners - centre) @ d)) + f.seat_depth
        start = centre - d * inner
        rod = axis_cylinder(BLIND_ROD_RATIO * radius, start, d, inner + outer, segments)
        return rod, tuple(float(v) for v in d), chamber.name, (port.name,)
    return None


def passage_section(solid: Solid, point: np.ndarray, d: np.ndarray):
    """Centre (on the plane through ``point`` normal to ``d``) and circumradius of the section
    of ``solid`` nearest ``point``."""
    k = int(np.argmax(np.abs(d)))
    if abs(abs(d[k]) - 1.0) > 1e-9:
        raise GeometryError("support rods need an axis-aligned passage")
    perm = [(k + 1) % 3, (k + 2) % 3, k]
    mat = np.zeros((4, 4))
    for row, col in enumerate(perm):
        mat[row, col] = 1.0
    mat[3, 3] = 1.0
    local = solid.transform(mat)
    q = point[perm]
    polys = local.manifold.slice(float(q[2])).to_polygons()
    if not polys:
        raise GeometryError("the chamber has no section at its port")
    best = min(polys, key=lambda pg: np.linalg.norm(_area_centroid(np.asarray(pg)) - q[:2]))
    pts = np.asarray(best)
    c2 = _area_centroid(pts)
    radius = float(np.max(np.linalg.norm(pts - c2, axis=1)))
    centre = np.empty(3)
    centre[perm] = [c2[0], c2[1], q[2]]
    return centre, radius


def grown_rod(rod: Solid, by: float, segments: int) -> Solid:
    """An axis-aligned rod with its radius grown by ``by`` (same axis and length; a negative
    ``by`` thins it)."""
    b = rod.bounds
    axis = int(np.argmax(b[1] - b[0]))
    r = float(np.delete(b[1] - b[0], axis).max()) / 2
    if by == 0:
        return rod
    if r + by <= 0:
        raise ValueError(f"by = {by}: a rod of radius {r:.4g} mm cannot be thinned that much")
    d = np.zeros(3)
    d[axis] = 1.0
    start = (b[0] + b[1]) / 2
    start[axis] = b[0][axis]
    return axis_cylinder(r + by, start, d, float(b[1][axis] - b[0][axis]), segments)


def _area_centroid(pts: np.ndarray) -> np.ndarray:
    """Area centroid of a simple polygon (shoelace formula)."""
    x, y = pts[:, 0], pts[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6 * area)
