"""Ribbed fish tail of SoFi (thesis 3.6.1, Fig. 3-16 and 3-18; 3.3.3.2, Fig. 3-12; ch. 4).

One ribbed segment split along a vertical plane by an inextensible centre constraint layer
that continues past the body as the caudal fin. Each half holds a lateral cavity: evenly spaced
hollow sections between ribs, joined by a centre channel with a front inlet for a pump outlet
(3.6.1.1) and a removable priming plug at the caudal end (4.5: "removable plugs at the caudal
fin ... inserted to seal the chambers"). A head constraint near the front face is where the
tail mounts to the pump and hull (3.3.3.2 step C); two tabs at its top and bottom edges run
out through the skin, so that the mold halves hold it while the body is poured over it in one
go ("combined with the surrounding tail mold halves using spacers, positioning pins and
screws": our tabs are those positioning features; the acetal would sink in the rubber). Both
constraint layers are laser-cut from 0.5 mm acetal sheet (3.6.1.2). The body rubber is Dragon
Skin 10 (3.3.3.2, footnote 23) mixed with glass microbubbles 40:1 by mass for 0.94 g/cm^3
(3.6.1.2): see :func:`mixed_density`.

Axes: x from the head (x = 0) to the peduncle (x = ``body_length``) and on to the fin's
trailing edge; y lateral (the bending direction); z vertical. The constraint layer is the plane
y = 0. Pressurising the +y cavity (agonist) bends the tail toward -y.

Default dimensions. Thesis: SoFi is 0.47 m x 0.23 m x 0.18 m (ch. 4.2); sheets are 0.5 mm
(3.6.1.2); the cavity pattern is a ribbed segment (3.2.2.1). Our engineering choices (the thesis
gives no tail drawing): the tail is about the rear half of the 0.47 m fish, 150 mm of body plus an
80 mm fin (230 mm); a 60 x 90 mm head section (about a third of the 0.18 m width and 0.4 of the
0.23 m height, which include dive planes and dorsal fin) tapering linearly to a 24 x 40 mm
peduncle; a 160 mm caudal fin span with a 30 mm fork; 10 hollow sections of 5 mm with 6 mm ribs;
a 2 mm skin; a 4 mm centre channel (gear-pump flow); 6 x 10 mm plugs.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from fabkit.casting import MIN_POUR_OPENING_MM
from fabkit.errors import ValidationError
from fabkit.params import Params, param
from fabkit.solid import DEFAULT_SEGMENTS, Solid
from fabkit.units import mm3_to_ml

from .base import Actuator, Chamber, Part, Port, frames_along_x

#: Thickness of the two end slabs whose hull is the tapered body (a hull needs volume at each
#: end); the taper is linear between them. Far below any printable feature.
TAPER_SLAB_MM = 0.01

#: Free space between the centre channel and the faces it must not touch (slot faces, plug seat);
#: coincident faces between united cavities pinch the mesh.
CHANNEL_STEP_MM = 0.1

#: The thinnest wall of wax around a support rod in a plug bore (mm): the lost-wax core fills
#: the bore the plug is later pushed into, as a tube on the rod (molds.lost_wax). One voxel of
#: the trapped-air analysis (molds.trapped_air.VOXEL_MM), which reads a thinner tube as voxel
#: noise (ten false bubbles at 0.1 mm); a thinner shell of wax would also be fragile as the core
#: is lifted out of its rubber mold. Our choice.
PLUG_WAX_WALL_MM = 0.5

#: Length of the fluid-filled seat in front of each priming plug (plug diameter), so the centre
#: channel ends inside the seat rather than on the plug's face.
PLUG_SEAT_MM = 1.0

#: How far the head constraint's tabs start inside its outline (mm), so that each tab and the
#: sheet overlap as one solid instead of meeting face to face.
TAB_OVERLAP_MM = 1.0

#: How far the centre channel runs into the plug seat (must stay under PLUG_SEAT_MM).
CHANNEL_INTO_SEAT_MM = 0.5


def mixed_density(rubber_kg_m3: float, filler_kg_m3: float, mass_ratio: float) -> float:
    """Density of rubber mixed with a filler at ``mass_ratio`` (rubber : filler by mass), from
    additive volumes (rule of mixtures): 1/rho = w_r/rho_r + w_f/rho_f (thesis 3.6.1.2)."""
    if min(rubber_kg_m3, filler_kg_m3, mass_ratio) <= 0:
        raise ValidationError(
            "densities and the mass ratio must be positive",
            parameter="bubble_mass_ratio",
            value=mass_ratio,
        )
    w_r = mass_ratio / (mass_ratio + 1.0)
    return 1.0 / (w_r / rubber_kg_m3 + (1.0 - w_r) / filler_kg_m3)


def mass_ratio_for_density(target_kg_m3: float, rubber_kg_m3: float, filler_kg_m3: float) -> float:
    """Rubber : filler mass ratio that gives ``target_kg_m3``; inverse of :func:`mixed_density`.

    The target must lie strictly between the filler and the rubber density.
    """
    if not filler_kg_m3 < target_kg_m3 < rubber_kg_m3:
        raise ValidationError(
            f"target density {target_kg_m3:g} kg/m^3 must lie between the filler "
            f"({filler_kg_m3:g}) and the rubber ({rubber_kg_m3:g})",
            parameter="target_density",
            value=target_kg_m3,
        )
    return (1.0 / filler_kg_m3 - 1.0 / target_kg_m3) / (1.0 / target_kg_m3 - 1.0 / rubber_kg_m3)


@dataclass(frozen=True)
class FishTailParams(Params):
    """Parameters of the SoFi tail; defaults in the module docstring (thesis vs our choice)."""

    prefix = "fish_tail"

    body_length: float = param(150.0, "mm", lo=20.0, hi=2000.0, doc="head face to peduncle (x)")
    head_width: float = param(60.0, "mm", lo=5.0, hi=1000.0, doc="body width at the head (y)")
    head_height: float = param(90.0, "mm", lo=5.0, hi=1000.0, doc="body height at the head (z)")
    peduncle_width: float = param(24.0, "mm", lo=3.0, hi=1000.0, doc="width at the peduncle (y)")
    peduncle_height: float = param(40.0, "mm", lo=3.0, hi=1000.0, doc="height at the peduncle")
    corner_radius: float = param(6.0, "mm", lo=0.0, hi=500.0, doc="cross-section corner radius")
    channel_count: int = param(10, lo=1, hi=200, kind=int, doc="hollow sections per side")
    channel_thickness: float = param(5.0, "mm", lo=0.5, hi=100.0, doc="hollow section along x")
    rib_thickness: float = param(6.0, "mm", lo=0.5, hi=100.0, doc="rib between sections (x)")
    front_wall: float = param(20.0, "mm", lo=1.0, hi=500.0, doc="head face to the first section")
    skin: float = param(2.0, "mm", lo=0.3, hi=50.0, doc="outer skin over the hollow sections")
    inner_wall: float = param(
        2.0, "mm", lo=0.3, hi=50.0, doc="rubber between the sections and the centre layer"
    )
    fillet: float = param(
        1.0, "mm", lo=0.0, hi=50.0, doc="least corner radius of a hollow section's outline"
    )
    centre_channel_diameter: float = param(4.0, "mm", lo=0.5, hi=50.0, doc="joins the sections")
    centre_channel_offset: float = param(
        8.0, "mm", lo=0.5, hi=500.0, doc="centre channel axis from the centre layer (y)"
    )
    plug_diameter: float = param(6.0, "mm", lo=0.5, hi=50.0, doc="priming plug diameter")
    plug_length: float = param(10.0, "mm", lo=0.5, hi=200.0, doc="priming plug length")
    film_thickness: float = param(0.5, "mm", lo=0.05, hi=5.0, doc="centre layer and fin sheet")
    film_margin: float = param(3.0, "mm", lo=0.5, hi=100.0, doc="centre layer inset (top/bottom)")
    film_start: float = param(8.0, "mm", lo=0.5, hi=500.0, doc="head face to the centre layer")
    fin_length: float = param(80.0, "mm", lo=1.0, hi=1000.0, doc="caudal fin beyond the body (x)")
    fin_span: float = param(160.0, "mm", lo=1.0, hi=2000.0, doc="fin height at trailing edge")
    fin_fork_depth: float = param(30.0, "mm", lo=0.0, hi=1000.0, doc="trailing-edge fork (x)")
    head_thickness: float = param(0.5, "mm", lo=0.05, hi=20.0, doc="head constraint sheet (x)")
    head_inset: float = param(3.0, "mm", lo=0.5, hi=100.0, doc="head face to head constraint")
    head_margin: float = param(3.0, "mm", lo=0.5, hi=100.0, doc="head constraint outline inset")
    head_tab_width: float = param(
        8.0,
        "mm",
        lo=0.5,
        hi=500.0,
        doc="tabs at the head constraint's top and bottom edges (z), through the skin into the "
        "mold halves, which hold it in the pour (3.3.3.2 step C)",
    )
    head_tab_reach: float = param(
        2.0, "mm", lo=0.2, hi=100.0, doc="how far the head constraint's tabs stand out of the skin"
    )
    head_hole_diameter: float = param(
        6.0, "mm", lo=0.5, hi=100.0, doc="inlet holes in the head constraint (rubber-lined)"
    )
    min_wall: float = param(0.8, "mm", lo=0.5, hi=20.0, doc="castable minimum wall")
    bubble_mass_ratio: float = param(
        40.0, lo=1.0, hi=10000.0, doc="rubber : glass bubbles by mass (thesis 3.6.1.2: 40:1)"
    )
    body_material: str = param("dragon-skin-10", kind=str, doc="tail rubber (3.3.3.2, fn. 23)")
    filler_material: str = param("glass-bubbles", kind=str, doc="microbubbles (fn. 24)")
    film_material: str = param("acetal", kind=str, doc="centre constraint and fin (3.6.1.2)")
    head_material: str = param("acetal", kind=str, doc="head constraint (3.6.1.2)")
    plug_material: str = param("silicone-tubing", kind=str, doc="priming plugs")

    # ---- derived ------------------------------------------------------------------------
    def half_extents(self, x: float) -> tuple[float, float]:
        """Half width (y) and half height (z) of the body's cross-section at ``x``."""
        span = self.body_length - 2 * TAPER_SLAB_MM
        t = float(np.clip((x - TAPER_SLAB_MM) / span, 0.0, 1.0))
        hw = (self.head_width + t * (self.peduncle_width - self.head_width)) / 2
        hh = (self.head_height + t * (self.peduncle_height - self.head_height)) / 2
        return hw, hh

    @property
    def pitch(self) -> float:
        return self.channel_thickness + self.rib_thickness

    @property
    def sections_end(self) -> float:
        """x of the back face of the last hollow section."""
        n = self.channel_count
        return self.front_wall + n * self.channel_thickness + (n - 1) * self.rib_thickness

    @property
    def plug_seat_x(self) -> float:
        """x where the plug seat (and the plug bore) begins."""
        return self.body_length - self.plug_length - PLUG_SEAT_MM

    @property
    def inner_y(self) -> float:
        """y of the hollow sections' inner face (toward the centre layer)."""
        return self.film_thickness / 2 + self.inner_wall

    @property
    def section_corner_radius(self) -> float:
        """Corner radius of a section's outline: at least the outline's, less the skin, so the
        skin keeps its thickness around the corners."""
        return max(self.fillet, self.corner_radius - self.skin)

    def section_extent(self, x_back: float) -> tuple[float, float]:
        """(y, z) extent of a hollow section whose back face is at ``x_back``."""
        hw, hh = self.half_extents(x_back)
        return hw - self.skin - self.inner_y, 2 * (hh - self.skin)

    @property
    def body_density_kg_m3(self) -> float:
        """Density of the bubble-filled body rubber (materials database densities)."""
        from fabkit.materials import get_material

        rubber = get_material(self.body_material).density_kg_m3
        filler = get_material(self.filler_material).density_kg_m3
        return mixed_density(rubber, filler, self.bubble_mass_ratio)

    def rules(self) -> Iterator[ValidationError]:
        w, n = self.min_wall, self.channel_count
        if self.peduncle_width > self.head_width:
            yield self.fail("peduncle_width", f"must not exceed head_width = {self.head_width:g}")
        if self.peduncle_height > self.head_height:
            yield self.fail(
                "peduncle_height", f"must not exceed head_height = {self.head_height:g}"
            )
        if self.corner_radius > min(self.peduncle_width, self.peduncle_height) / 2:
            yield self.fail(
                "corner_radius",
                f"must be at most half the smaller peduncle extent "
                f"({min(self.peduncle_width, self.peduncle_height) / 2:g} mm)",
            )
        for name in ("skin", "inner_wall", "rib_thickness"):
            if getattr(self, name) < w:
                yield self.fail(name, f"must be at least min_wall = {w:g} mm")
        if self.channel_thickness < MIN_POUR_OPENING_MM - 1e-9:
            # each section's wax is poured through its outer face, channel_thickness wide
            yield self.fail(
                "channel_thickness",
                f"must be at least {MIN_POUR_OPENING_MM:g} mm: each hollow section's wax core is "
                "poured through its outer face, this wide, and a pour needs that stream",
            )
        head_back = self.head_inset + self.head_thickness
        if self.front_wall < head_back + w:
            yield self.fail(
                "front_wall",
                f"the first section must start at least {w:g} mm behind the head constraint "
                f"(x = {head_back:g} mm)",
            )
        need_back = self.plug_length + PLUG_SEAT_MM + w
        if self.sections_end + need_back > self.body_length + 1e-9:
            yield self.fail(
                "channel_count",
                f"{n} sections of {self.channel_thickness:g} mm with {self.rib_thickness:g} mm "
                f"ribs from x = {self.front_wall:g} mm end at {self.sections_end:.1f} mm; the "
                f"plug needs {need_back:.1f} mm more and the body is {self.body_length:g} mm",
            )
            return
        ey, ez = self.section_extent(self.sections_end)
        r_s = self.section_corner_radius
        if min(ey, ez) <= 2 * r_s + 1e-6:
            yield self.fail(
                "skin",
                f"the last hollow section would be {ey:.2f} x {ez:.2f} mm (y x z), not more than "
                f"twice its corner radius {r_s:.2f} mm; widen the peduncle or thin the walls",
            )
            return
        off, r_c = self.centre_channel_offset, self.centre_channel_diameter / 2
        if off - r_c < self.inner_y + CHANNEL_STEP_MM or off + r_c > (
            self.inner_y + ey - CHANNEL_STEP_MM
        ):
            yield self.fail(
                "centre_channel_offset",
                f"the centre channel must lie within the hollow sections, y from "
                f"{self.inner_y + CHANNEL_STEP_MM:.2f} to {self.inner_y + ey - CHANNEL_STEP_MM:.2f}"
                " mm",
            )
        else:
            # the support rods lie on the channel's axis and the wax core's rubber mold splits
            # there (molds.lost_wax_steps): inside a corner's arc, the half beyond it holds the
            # arc's start, an undercut that locks the core model in (0.03 mm deep at 0.4 mm
            # in, with body_length = 135.8)
            low, high = self.inner_y + r_s, self.inner_y + ey - r_s
            if not low - 1e-9 <= off <= high + 1e-9:
                yield self.fail(
                    "centre_channel_offset",
                    f"the wax core's mold splits on the centre channel's axis, which must lie "
                    f"where the hollow sections' sides are straight: y from {low:.2f} to "
                    f"{high:.2f} mm (their {r_s:g} mm corners; the last section is "
                    f"{ey:.2f} mm wide in y)",
                )
        if 2 * r_c + 2 * CHANNEL_STEP_MM > ez:
            yield self.fail("centre_channel_diameter", "must fit within the hollow sections")
        r_p = self.plug_diameter / 2
        hw1, hh1 = self.half_extents(self.body_length)
        if self.plug_diameter < self.centre_channel_diameter + 2 * PLUG_WAX_WALL_MM - 1e-9:
            yield self.fail(
                "plug_diameter",
                f"must exceed centre_channel_diameter = {self.centre_channel_diameter:g} mm by "
                f"{2 * PLUG_WAX_WALL_MM:g} mm: the wax core fills the plug bore as a tube on the "
                f"support rod, at least {PLUG_WAX_WALL_MM:g} mm thick",
            )
        if off + r_p + w > hw1 + 1e-9 or off - r_p < self.film_thickness / 2 + w - 1e-9:
            yield self.fail(
                "plug_diameter",
                f"leaves under {w:g} mm of rubber beside the plug at the {2 * hw1:g} mm wide "
                "peduncle",
            )
        if r_p + w > hh1:
            yield self.fail("plug_diameter", "is too large for the peduncle height")
        if self.film_margin >= hh1 - w:
            yield self.fail("film_margin", "leaves no centre layer at the peduncle")
        if self.film_start < head_back + w:
            yield self.fail("film_start", f"must be at least {w:g} mm behind the head constraint")
        if self.film_start >= self.front_wall:
            yield self.fail("film_start", "the centre layer must start before the first section")
        if self.film_thickness / 2 + w > self.inner_y + 1e-9:
            yield self.fail("inner_wall", "must be at least min_wall")
        if self.fin_fork_depth >= self.fin_length:
            yield self.fail("fin_fork_depth", f"must be under fin_length = {self.fin_length:g}")
        hw_h, hh_h = self.half_extents(self.head_inset)
        r_h = self.head_hole_diameter / 2
        if self.head_hole_diameter < self.centre_channel_diameter + 2 * w:
            yield self.fail(
                "head_hole_diameter",
                f"must leave {w:g} mm of rubber around the {self.centre_channel_diameter:g} mm "
                "centre channel",
            )
        if off + r_h + w > hw_h - self.head_margin or 2 * self.head_margin >= 2 * hh_h:
            yield self.fail(
                "head_hole_diameter",
                "the inlet holes must lie inside the head constraint with min_wall to its edge",
            )
        if self.head_inset < w:
            yield self.fail("head_inset", f"must be at least min_wall = {w:g} mm")
        if self.head_margin < MIN_POUR_OPENING_MM:
            yield self.fail(
                "head_margin",
                f"must be at least {MIN_POUR_OPENING_MM:g} mm: the body is poured from the head "
                "end with the head constraint in place, and the rubber runs down past its edge",
            )
        straight = hw_h - self.head_margin - max(self.corner_radius - self.head_margin, 0.0)
        if self.head_tab_width / 2 > straight + 1e-9:
            yield self.fail(
                "head_tab_width",
                f"must be at most {2 * straight:.2f} mm, the straight part of the head "
                "constraint's top and bottom edges",
            )


def _section(p: FishTailParams, x: float, segments: int) -> np.ndarray:
    hw, hh = p.half_extents(x)
    return Solid.rounded_rect_profile(2 * hw, 2 * hh, p.corner_radius, segments)


def fin_outline(p: FishTailParams) -> np.ndarray:
    """Counter-clockwise (x, z) outline of the centre constraint layer and caudal fin."""
    L, m, tail = p.body_length, p.film_margin, p.body_length + p.fin_length
    hh0 = p.half_extents(p.film_start)[1] - m
    hh1 = p.half_extents(L)[1] - m
    s = p.fin_span / 2
    pts = [(p.film_start, -hh0), (L, -hh1), (tail, -s)]
    if p.fin_fork_depth > 0:
        pts.append((tail - p.fin_fork_depth, 0.0))
    pts += [(tail, s), (L, hh1), (p.film_start, hh0)]
    return np.array(pts, float)


def fin_area_mm2(p: FishTailParams) -> float:
    """Area of the caudal fin outside the body (one face), from :func:`fin_outline`."""
    xz = fin_outline(p)
    x, z = xz[:, 0], xz[:, 1]
    whole = 0.5 * float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1)))
    L = p.body_length
    hh0 = p.half_extents(p.film_start)[1] - p.film_margin
    hh1 = p.half_extents(L)[1] - p.film_margin
    inside = (L - p.film_start) * (hh0 + hh1)
    return whole - inside


def build(params: FishTailParams | None = None, *, segments: int = DEFAULT_SEGMENTS) -> Actuator:
    """Generate the fish tail: bubble-filled body, centre constraint with fin, head constraint,
    two priming plugs and two cavities (agonist +y, antagonist -y)."""
    p = params if params is not None else FishTailParams()
    L = p.body_length
    # The fin outline's kink (where the film leaves the body) lies in the body's back face by
    # design, so both must be at x = L bit for bit: the kernel snaps profile coordinates to its
    # polygon grid (147.3 -> 147.29999999702, 3e-9 mm off: 20 times the kernel's tolerance of
    # 1e-10 times the size), and a kink that far inside the face leaves a sliver whose vertices
    # merge once stored as float32 (18-20 defective edges in the tail body or the outer mold for
    # off-round lengths). Both are therefore made at x = 0 and moved by L: the back slab mirrored
    # onto x <= 0 (the hull is rebuilt from its points), the outline drawn from the peduncle
    # (its kink at x = 0, which the grid keeps).
    back_slab = Solid.extrude(_section(p, L, segments), TAPER_SLAB_MM, axis="x")
    hull = Solid.hull_of(
        [
            Solid.extrude(_section(p, 0.0, segments), TAPER_SLAB_MM, axis="x"),
            back_slab.mirror((1.0, 0.0, 0.0)).translate((L, 0.0, 0.0)),
        ]
    )

    # centre constraint layer + caudal fin: (u, v) = (z, x) for a y extrusion; swapping the
    # coordinates mirrors the loop, so reverse it to stay counter-clockwise
    fin_xz = fin_outline(p) - np.array([L, 0.0])
    fin = Solid.extrude(fin_xz[::-1, ::-1], p.film_thickness, axis="y")
    film = fin.translate((L, -p.film_thickness / 2, 0.0))

    # head constraint: the local section inset by head_margin, with a hole per inlet
    hw_h, hh_h = p.half_extents(p.head_inset)
    outline = Solid.rounded_rect_profile(
        2 * (hw_h - p.head_margin),
        2 * (hh_h - p.head_margin),
        max(p.corner_radius - p.head_margin, 0.0),
        segments,
    )
    holes = [
        Solid.cylinder(
            p.head_hole_diameter / 2,
            p.head_thickness + 2.0,
            axis="x",
            base=(p.head_inset - 1.0, s * p.centre_channel_offset, 0.0),
            segments=segments,
        )
        for s in (1.0, -1.0)
    ]
    # a tab at the top and bottom edge, centred on the centre layer's plane, out through the
    # skin by head_tab_reach: the mold halves close on them (molds.lost_wax)
    x0, x1, y_tab = p.head_inset, p.head_inset + p.head_thickness, p.head_tab_width / 2
    z_in, z_out = hh_h - p.head_margin - TAB_OVERLAP_MM, hh_h + p.head_tab_reach
    tabs = [
        Solid.box_between((x0, -y_tab, z_in), (x1, y_tab, z_out)),
        Solid.box_between((x0, -y_tab, -z_out), (x1, y_tab, -z_in)),
    ]
    head = Solid.union_all(
        [Solid.extrude(outline, p.head_thickness, axis="x", offset=p.head_inset), *tabs]
    ).cut_all(holes)

    chambers, plugs, cutters = [], [], []
    for side, sign in (("agonist", 1.0), ("antagonist", -1.0)):
        cavity, core, plug, plug_bore = _side(p, segments, sign)
        y = sign * p.centre_channel_offset
        ports = (
            Port(f"inlet-{side}", (0.0, y, 0.0), (-1.0, 0.0, 0.0), p.centre_channel_diameter),
            Port(f"plug-{side}", (L, y, 0.0), (1.0, 0.0, 0.0), p.plug_diameter, "plug"),
        )
        chambers.append(Chamber(f"chamber-{side}", side, cavity, (0.0, sign, 0.0), ports))
        plugs.append(Part(f"plug-{side}", plug, p.plug_material, "plug"))
        # the body is cut by the bore (seat + plug) and the cavity without its seat, so no two
        # cutters share a face
        cutters += [plug_bore, core]

    body = hull.cut_all([film, head, *cutters])
    parts = (
        Part("tail-body", body, p.body_material, "soft-body", p.body_density_kg_m3),
        Part("centre-constraint", film, p.film_material, "film"),
        Part("head-constraint", head, p.head_material, "constraint-layer"),
        *plugs,
    )
    ey, ez = p.section_extent(p.front_wall + p.channel_thickness)
    box = p.channel_count * p.channel_thickness * ey * ez
    return Actuator(
        morphology="fish_tail",
        params=p,
        parts=parts,
        chambers=tuple(chambers),
        frames=frames_along_x(L, (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
        table_box_estimate_ml=mm3_to_ml(box),
        notes=(
            f"body rubber is {p.body_material} with {p.filler_material} at "
            f"{p.bubble_mass_ratio:g}:1 by mass, {p.body_density_kg_m3:.0f} kg/m^3, the density "
            "its mass is counted with",
            "the centre constraint continues past the body as the caudal fin "
            f"({fin_area_mm2(p):.0f} mm^2 per face outside the body)",
            "chamber volume includes the centre channel through the head face (pump outlet) "
            "and the plug seat; the priming plugs are removable",
        ),
    )


def _side(p: FishTailParams, segments: int, sign: float = 1.0) -> tuple[Solid, Solid, Solid, Solid]:
    """The cavity on the ``sign`` side (+1: +y, agonist; -1: -y, antagonist), the cavity without
    its plug seat, its priming plug, and the plug bore (seat and plug) cut into the body.

    Each side is built in place, not as the mirror (or a turned copy) of the other: the kernel
    (manifold3d 3.5) intersecting a transformed copy with a solid cut by it found phantom
    overlaps, ``chamber & body`` a tetrahedron of 0.02-6.6 mm^3 between the antagonist's walls
    while ``body & chamber`` was empty and the volumes added up (11 of ~400 fuzzed designs, none
    on the agonist side; rebuilding either operand from its mesh made them vanish).
    """
    sections = []
    for i in range(p.channel_count):
        x0 = p.front_wall + i * p.pitch
        ey, ez = p.section_extent(x0 + p.channel_thickness)
        prof = Solid.rounded_rect_profile(ey, ez, p.section_corner_radius, segments)
        prof = prof + np.array([sign * (p.inner_y + ey / 2), 0.0])
        sections.append(Solid.extrude(prof, p.channel_thickness, axis="x", offset=x0))
    y, x_seat = sign * p.centre_channel_offset, p.plug_seat_x
    r_c, r_p = p.centre_channel_diameter / 2, p.plug_diameter / 2
    channel = Solid.cylinder(
        r_c, x_seat + CHANNEL_INTO_SEAT_MM, axis="x", base=(0.0, y, 0.0), segments=segments
    )
    seat = Solid.cylinder(r_p, PLUG_SEAT_MM, axis="x", base=(x_seat, y, 0.0), segments=segments)
    x_plug = x_seat + PLUG_SEAT_MM
    plug = Solid.cylinder(
        r_p, p.body_length - x_plug, axis="x", base=(x_plug, y, 0.0), segments=segments
    )
    bore = Solid.cylinder(
        r_p, p.body_length - x_seat + 1.0, axis="x", base=(x_seat, y, 0.0), segments=segments
    )
    core = Solid.union_all([*sections, channel])
    return core + seat, core, plug, bore
