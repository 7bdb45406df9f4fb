"""Pleated segment (thesis 3.2.2.3, Fig. 3-5; Table 3.1 column "Pleated").

Evenly spaced pleats separated by gaps stand on a soft web above a stiffer constraint layer.
Each pleat holds a thin hollow channel; a centre channel along x joins them and runs through
both end walls: the front hole takes the supply tube (the inlet) and the back hole, left by the
lost-wax support rod, is plugged with silicone cord (Process 3.3, steps 12-13). The
``bidirectional`` variant mirrors pleats, web and channels about the constraint layer.

Axes: x along the segment (front/inlet at x = 0), y across, z normal to the constraint layer,
which is centred on z = 0. Table 3.1 names a pleat channel by length 12.9 mm (read here as y),
width 12.3 mm (z) and thickness 2.8 mm (x), the same reading as for the ribbed segment.
Inflation bends the tip toward -z (toward the constraint layer) for the agonist side.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from fabkit.errors import ValidationError
from fabkit.params import Params, param
from fabkit.solid import DEFAULT_SEGMENTS, MIN_FILLET_MM, Solid
from fabkit.units import mm3_to_ml

from .base import Actuator, Chamber, Part, Port, frames_along_x

#: The centre channel runs this far above the pleat channel floors, so its tangent line never
#: lies in a floor (coincident geometry pinches the mesh).
CENTRE_LIFT_MM = 0.1
#: How far the end walls reach past the body's ends before the trim (see ``_silhouette``); any
#: length well above the kernel's tolerance does.
END_OVERHANG_MM = 1.0
#: The centre channel is built this far past both end faces and trimmed with the body (see
#: ``_side``); any length well above the kernel's tolerance does, 1 mm as the old through-rod.
CHANNEL_PAST_MM = 1.0
#: The trim box's faces other than x = 0 and x = length clear the body's by this much; any
#: distance well above the kernel's tolerance does (see ``_side``).
TRIM_CLEARANCE_MM = 1.0


@dataclass(frozen=True)
class PleatedParams(Params):
    """Parameters of a pleated segment; defaults reproduce Table 3.1 (the pleated gripper)."""

    prefix = "pleated"

    variant: str = param(
        "unidirectional",
        kind=str,
        choices=("unidirectional", "bidirectional"),
        doc="pleats on one or both sides",
    )
    length: float = param(107.5, "mm", lo=5.0, hi=1000.0, doc="segment length (x)")
    width: float = param(44.4, "mm", lo=3.0, hi=300.0, doc="segment width (y)")
    thickness: float = param(25.4, "mm", lo=3.0, hi=300.0, doc="total thickness (z)")
    pleat_count: int = param(10, lo=1, hi=200, kind=int, doc="pleats (channels) per side")
    pleat_thickness: float = param(7.0, "mm", lo=0.5, hi=100.0, doc="pleat extent along x")
    gap: float = param(3.0, "mm", lo=0.3, hi=100.0, doc="gap between pleats (x)")
    constraint_thickness: float = param(3.0, "mm", lo=0.3, hi=50.0, doc="constraint layer (z)")
    web_thickness: float = param(
        6.0, "mm", lo=0.5, hi=100.0, doc="soft web under the gaps, above the constraint layer"
    )
    channel_length: float = param(12.9, "mm", lo=0.3, hi=300.0, doc="pleat channel across (y)")
    channel_width: float = param(12.3, "mm", lo=0.3, hi=300.0, doc="pleat channel height (z)")
    channel_thickness: float = param(2.8, "mm", lo=0.3, hi=100.0, doc="pleat channel along (x)")
    channel_floor: float = param(
        2.0, "mm", lo=0.3, hi=50.0, doc="constraint layer face to the channel floor"
    )
    centre_channel_diameter: float = param(
        2.8, "mm", lo=0.3, hi=50.0, doc="centre channel (and support rod) diameter"
    )
    pleat_radius: float = param(2.0, "mm", lo=0.0, hi=50.0, doc="rounding of pleat top edges")
    fillet: float = param(0.5, "mm", lo=0.0, hi=20.0, doc="radius of internal channel corners")
    min_wall: float = param(0.8, "mm", lo=0.5, hi=20.0, doc="castable minimum wall")
    body_material: str = param("mold-star-15", kind=str, doc="pleats and web")
    constraint_material: str = param("mold-star-30", kind=str, doc="constraint layer")

    @property
    def sides(self) -> int:
        return 2 if self.variant == "bidirectional" else 1

    @property
    def side_height(self) -> float:
        """Height of the soft body on one side, from the constraint layer face to the top."""
        return (self.thickness - self.constraint_thickness) / self.sides

    @property
    def end_wall(self) -> float:
        n = self.pleat_count
        return (self.length - n * self.pleat_thickness - (n - 1) * self.gap) / 2.0

    def rules(self) -> Iterator[ValidationError]:
        n, w = self.pleat_count, self.min_wall
        used = n * self.pleat_thickness + (n - 1) * self.gap
        if used + 2 * w > self.length + 1e-9:
            yield self.fail(
                "pleat_count",
                f"{n} pleats of {self.pleat_thickness:g} mm with {self.gap:g} mm gaps and "
                f"{w:g} mm end walls need {used + 2 * w:.1f} mm; the body is {self.length:g} mm",
            )
        if self.channel_thickness + 2 * w > self.pleat_thickness + 1e-9:
            yield self.fail(
                "channel_thickness",
                f"leaves pleat walls under {w:g} mm in {self.pleat_thickness:g} mm pleats",
            )
        if self.channel_length + 2 * w > self.width + 1e-9:
            yield self.fail(
                "channel_length",
                f"leaves side walls under {w:g} mm in a {self.width:g} mm wide body",
            )
        if self.channel_floor < w:
            yield self.fail("channel_floor", f"must be at least min_wall = {w:g} mm")
        top = self.channel_floor + self.channel_width + w
        if top > self.side_height + 1e-9:
            fits = self.constraint_thickness + self.sides * top
            yield self.fail(
                "channel_width",
                f"the channel top with a {w:g} mm skin reaches {top:.2f} mm above the "
                f"constraint layer; the {self.variant} body is {self.side_height:.2f} mm tall "
                f"per side (thickness {self.thickness:g} mm)",
                hint=f"a thickness of at least {fits:.2f} mm fits it (--set thickness="
                f"{math.ceil(fits * 10) / 10:g}mm), or a narrower channel_width",
            )
        roof = self.channel_floor + CENTRE_LIFT_MM + self.centre_channel_diameter + w
        if roof > self.web_thickness + 1e-9:
            yield self.fail(
                "web_thickness",
                f"the centre channel under the gaps needs a web of {roof:.2f} mm "
                f"(floor + diameter + min_wall)",
            )
        if self.web_thickness >= self.side_height:
            yield self.fail(
                "web_thickness", f"must be under the side height {self.side_height:.2f} mm"
            )
        if self.centre_channel_diameter + 2 * CENTRE_LIFT_MM > min(
            self.channel_length, self.channel_width
        ):
            yield self.fail("centre_channel_diameter", "must fit within the pleat channel")
        limit = 0.5 * min(self.channel_thickness, self.channel_width, self.channel_length)
        if self.fillet >= limit:
            yield self.fail(
                "fillet", f"must be under half the smallest channel side ({limit:g} mm)"
            )
        # the support rods lie on the centre channel's axis and the wax core's rubber mold
        # splits there (molds.lost_wax_steps): below the end of the floor's fillets, the top
        # half held their start, an undercut that locked the core model in (1.7 mm^3 at
        # centre_channel_diameter 0.3 mm)
        axis = CENTRE_LIFT_MM + self.centre_channel_diameter / 2
        if self.fillet > axis + 1e-9:
            yield self.fail(
                "fillet",
                f"the wax core's mold splits on the centre channel's axis, {axis:g} mm above the "
                f"pleat channel floors ({CENTRE_LIFT_MM:g} mm + half the "
                f"{self.centre_channel_diameter:g} mm centre_channel_diameter); the floors' "
                f"fillets must end below it: at most {axis:g} mm, or a centre_channel_diameter "
                f"of at least {2 * (self.fillet - CENTRE_LIFT_MM):g} mm",
            )
        most = min(self.pleat_thickness / 2, self.side_height - self.web_thickness)
        if self.pleat_radius > most:
            yield self.fail(
                "pleat_radius",
                f"must be at most half the pleat thickness and the pleat height above the web "
                f"({most:.2f} mm)",
            )


def build(params: PleatedParams | None = None, *, segments: int = DEFAULT_SEGMENTS) -> Actuator:
    """Generate the pleated segment: soft pleated body, constraint layer and chamber(s)."""
    p = params if params is not None else PleatedParams()
    half_c = p.constraint_thickness / 2.0
    constraint = Solid.box_between((0, -p.width / 2, -half_c), (p.length, p.width / 2, half_c))

    upper_body, upper_chamber = _side(p, segments, cut=True)
    bodies, chambers = [upper_body], []
    x_front, x_back = 0.0, p.length
    z_cc = half_c + p.channel_floor + CENTRE_LIFT_MM + p.centre_channel_diameter / 2
    d = p.centre_channel_diameter
    sides = [("agonist", 1.0, upper_chamber)]
    if p.sides == 2:
        lower_body = upper_body.mirror((0, 0, 1))
        bodies.append(lower_body)
        sides.append(("antagonist", -1.0, upper_chamber.mirror((0, 0, 1))))
    for side, sign, solid in sides:
        ports = (
            Port(f"inlet-{side}", (x_front, 0.0, sign * z_cc), (-1.0, 0.0, 0.0), d, "inlet"),
            Port(f"plug-{side}", (x_back, 0.0, sign * z_cc), (1.0, 0.0, 0.0), d, "plug"),
        )
        chambers.append(Chamber(f"chamber-{side}", side, solid, (0.0, 0.0, sign), ports))

    soft = Solid.union_all(bodies)  # the constraint layer keeps the sides apart
    parts = (
        Part("pleated-body", soft, p.body_material, "soft-body"),
        Part("constraint-layer", constraint, p.constraint_material, "constraint-layer"),
    )
    box = p.pleat_count * p.channel_length * p.channel_width * p.channel_thickness
    return Actuator(
        morphology="pleated",
        params=p,
        parts=parts,
        chambers=tuple(chambers),
        frames=frames_along_x(p.length, (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
        table_box_estimate_ml=mm3_to_ml(box),
        notes=(
            "chamber volume includes the centre channel through both end walls, before the "
            "inlet tube and plug are glued in",
        ),
    )


def _side(p: PleatedParams, segments: int, *, cut: bool = False) -> tuple[Solid, Solid]:
    """The +z soft body (web, end walls, pleats) and its chamber; with ``cut`` the chamber is
    cut out of the body.

    The centre channel is built CHANNEL_PAST_MM past both end faces, cut from the body before
    the trim at x = 0 and x = length and trimmed with it into the chamber, so the channel's ends
    and the body's openings are made by the same two planes and no face of the cut lies in an
    end face. The body's channel and pocket walls then are the chamber's own faces: a separate
    through-rod cut with it (as before) has the channel's lateral surface in a second
    triangulation, and the kernel's chamber-vs-body intersection then finds phantom slivers of
    ~3e-3 mm^3 between the pockets (found by a mold fuzz run).
    """
    half_c, W = p.constraint_thickness / 2.0, p.width
    pitch = p.pleat_thickness + p.gap
    pleats = [
        (p.end_wall + i * pitch, p.end_wall + i * pitch + p.pleat_thickness)
        for i in range(p.pleat_count)
    ]
    body = Solid.extrude(_silhouette(p, pleats, segments), W, axis="y", offset=-W / 2)
    body = body.translate((0.0, 0.0, half_c))
    # only the planes x = 0 and x = length trim; the other faces clear the body's by
    # TRIM_CLEARANCE_MM so none lies in (or ~1e-9 mm off) a face of the body
    c, z_top = TRIM_CLEARANCE_MM, half_c + p.side_height
    trim = Solid.box_between((0, -W / 2 - c, half_c - c), (p.length, W / 2 + c, z_top + c))

    z0 = half_c + p.channel_floor
    pockets = []
    for i in range(p.pleat_count):
        xc = p.end_wall + i * pitch + p.pleat_thickness / 2
        pockets.append(
            _pocket(
                (xc - p.channel_thickness / 2, -p.channel_length / 2, z0),
                (xc + p.channel_thickness / 2, p.channel_length / 2, z0 + p.channel_width),
                p.fillet,
                segments,
            )
        )
    d = p.centre_channel_diameter
    past = CHANNEL_PAST_MM
    centre = Solid.cylinder(
        d / 2,
        p.length + 2 * past,
        axis="x",
        base=(-past, 0.0, z0 + CENTRE_LIFT_MM + d / 2),
        segments=segments,
    )
    cavity = Solid.union_all([*pockets, centre])
    if cut:
        body = body - cavity
    return body & trim, cavity & trim


def _silhouette(
    p: PleatedParams, pleats: Sequence[tuple[float, float]], segments: int
) -> np.ndarray:
    """The +z soft body's side outline as a y-extrusion profile, (u, v) = (z - z_c, x) with
    z_c the constraint layer's face: web, end walls and pleats with rounded top edges.

    One outline, drawn so the faces that meet other solids' faces come out exact: the kernel
    snaps profile coordinates to its polygon grid (147.3 -> 147.29999999702, ~3e-9 mm off, 20
    times its tolerance), so a vertex meant to lie in a face made by a box or a translation lies
    beside it and leaves slivers whose vertices merge once stored as float32. The bottom is drawn
    at u = 0, which the grid keeps, and moved onto the constraint layer's face (a box's face a
    rounding error off it left slivers in the outer mold for off-round web thicknesses); the
    y faces are the extrusion's, the constraint layer's at +-width/2. The end walls overhang the
    body's ends by END_OVERHANG_MM, so the trim at x = 0 and x = length passes through their
    straight, square-topped walls. (Separate pleat blocks rounded at all four corners and sunk
    into a web box by their radius had their lower arcs' ends ~3e-9 mm off the web's top face:
    228 defective edges for off-round web thicknesses, found by a fuzz run.) An end wall and its
    abutting pleat share a square top edge: rounding both would leave a V notch between them
    whose mold is a knife ridge, under a nozzle's width for its top ~1 mm (0.5 mm wide, 44 mm
    long in the default outer mold), which a printer cannot make.
    """
    h_web, h_top, r = p.web_thickness, p.side_height, p.pleat_radius
    n = max(2, round(segments / 4))  # points per corner, as Solid.rounded_rect_profile
    ang = np.linspace(0.0, np.pi / 2, n + 1)[1:-1]

    def corner(x_side: float, sign: float) -> list[tuple[float, float]]:
        """Top edge at ``x_side`` rounded toward ``sign`` (+1: the edge faces -x, the arc is
        walked from the top down; -1: faces +x, walked up), as (x, z) points."""
        if r < MIN_FILLET_MM:
            return [(x_side, h_top)]
        xc = x_side + sign * r
        if sign > 0:  # from (xc, top) down to (x_side, top - r)
            mid = [(xc - r * np.sin(a), h_top - r + r * np.cos(a)) for a in ang]
            return [(xc, h_top), *mid, (x_side, h_top - r)]
        mid = [(xc + r * np.cos(a), h_top - r + r * np.sin(a)) for a in ang]
        return [(x_side, h_top - r), *mid, (xc, h_top)]

    # counter-clockwise in (x, z): along the bottom, up the back wall's overhang, then leftwards
    # over the top: back wall, pleats and gaps, front wall
    pts = [(-END_OVERHANG_MM, 0.0), (p.length + END_OVERHANG_MM, 0.0)]
    pts += [(p.length + END_OVERHANG_MM, h_top)]
    last = len(pleats) - 1
    for i in range(last, -1, -1):
        x0, x1 = pleats[i]
        # the edges the end walls abut stay square (no notch): the top runs straight on
        pts += (corner(x1, -1.0) if i < last else []) + (corner(x0, 1.0) if i > 0 else [])
        if i > 0:  # down into the gap before this pleat and up out of it
            pts += [(x0, h_web), (pleats[i - 1][1], h_web)]
    pts += [(-END_OVERHANG_MM, h_top)]
    outline = np.array(pts)
    keep = np.ones(len(outline), bool)
    # drop repeats: r = 0 (flat tops), a stadium's top, pleat tops level with the web
    keep[1:] = np.linalg.norm(np.diff(outline, axis=0), axis=1) > 1e-9
    outline = outline[keep]
    # swapping the columns mirrors the loop, so reverse it to stay counter-clockwise
    return outline[::-1, ::-1]


def _pocket(lo: Sequence[float], hi: Sequence[float], radius: float, segments: int) -> Solid:
    """A box from ``lo`` to ``hi`` with every edge and corner rounded by ``radius``, meshed
    exactly: eight sphere octants (rows of 1, 2, ... n + 1 vertices from each pole, n =
    segments / 4), the edge fillets as strips of planar quads between the octants' matching
    boundary vertices and the faces as flat quads. ``radius`` is clipped to just under half the
    smallest side, as in :func:`fabkit.solid.rounded_box`, which builds the same shape as the
    hull of eight spheres.

    That hull triangulates the fillet strips into fans of long, nearly coplanar triangles whose
    layout shifts with the box's position; the centre channel (and the mold's rods) cutting
    through such a fan leave vertices closer than float32 resolution and zero-volume slivers
    (found by a mold fuzz run). Here the two vertices of a strip's quad edge share their other
    two coordinates bit for bit, so every strip quad and face is exactly planar, and the pattern
    the x-axis channel cuts into the x-facing fillets is the same for every pocket position along
    x. Vertices are stored as float32 (:meth:`Solid.from_arrays`), moving them by at most 2**-24
    of their coordinates (< 1e-5 mm here).
    """
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    r = float(min(radius, *(0.5 * (hi_a - lo_a) * 0.999)))
    if r < MIN_FILLET_MM:
        return Solid.box_between(lo_a, hi_a)
    n = max(2, segments // 4)  # as the kernel's sphere (segments / 4 per quarter circle)

    def quarter(m: int) -> tuple[np.ndarray, np.ndarray]:
        t = np.linspace(0.0, np.pi / 2, m + 1)
        c, s = np.cos(t), np.sin(t)
        c[0], s[0], c[-1], s[-1] = 1.0, 0.0, 0.0, 1.0  # exact at both ends
        return c, s

    c_lat, s_lat = quarter(n)
    verts, normals, faces = [], [], []
    ids: dict[tuple[int, int, int, int, int], int] = {}
    octants = [(sx, sy, sz) for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)]
    for sx, sy, sz in octants:
        corner = np.where(np.array([sx, sy, sz]) > 0, hi_a - r, lo_a + r)
        for j in range(n + 1):  # row j: latitude 90 * (1 - j / n) deg, j + 1 vertices
            c_lon, s_lon = quarter(j) if j else (np.ones(1), np.zeros(1))
            for k in range(j + 1):
                u = np.array([sx, sy, sz]) * (
                    c_lat[n - j] * c_lon[k],
                    c_lat[n - j] * s_lon[k],
                    s_lat[n - j],
                )
                ids[(sx, sy, sz, j, k)] = len(verts)
                verts.append(corner + r * u)
                normals.append(u)
        for j in range(n):
            for k in range(j + 1):
                v = [ids[(sx, sy, sz, *jk)] for jk in ((j, k), (j + 1, k), (j + 1, k + 1))]
                faces.append(v)
                if k < j:
                    faces.append(
                        [ids[(sx, sy, sz, *jk)] for jk in ((j, k), (j + 1, k + 1), (j, k + 1))]
                    )

    def quad(a: list[int]) -> None:
        faces.extend(([a[0], a[1], a[2]], [a[0], a[2], a[3]]))

    # fillet strips between octants differing in one sign, along the arc they share
    arcs = {0: [(j, j) for j in range(n + 1)], 1: [(j, 0) for j in range(n + 1)]}
    arcs[2] = [(n, k) for k in range(n + 1)]
    for a, arc in arcs.items():
        for o in octants:
            if o[a] < 0:
                continue
            p = tuple(-v if i == a else v for i, v in enumerate(o))
            for e0, e1 in pairwise(arc):
                quad([ids[(*o, *e0)], ids[(*o, *e1)], ids[(*p, *e1)], ids[(*p, *e0)]])
    # flat faces: the four octants' poles towards each face
    poles = {0: (n, 0), 1: (n, n), 2: (0, 0)}
    ring = [(1, 1), (-1, 1), (-1, -1), (1, -1)]
    for a, pole in poles.items():
        for sign in (1, -1):
            corners = []
            for s1, s2 in ring:
                o = [s1, s2]
                o.insert(a, sign)
                corners.append(ids[(*o, *pole)])
            quad(corners)
    v = np.array(verts)
    f = np.array(faces)
    # orient each triangle outward: along the mean sphere normal of its vertices
    nrm = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    out = np.array(normals)[f].sum(axis=1)
    flip = np.einsum("ij,ij->i", nrm, out) < 0
    f[flip] = f[flip][:, ::-1]
    return Solid.from_arrays(v, f, "pocket")
