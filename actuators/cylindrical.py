"""Cylindrical segment (thesis 3.2.2.2, Fig. 3-4; Table 3.1 column "Cyl.").

Concentric layers along x: a soft outer layer (rounded-rectangle section, ``width`` in y by
``thickness`` in z) with two lateral cylindrical channels at +-y, a slightly stiffer inner tube
that acts as the partial constraint, and a hollow core for the tubing bundle. Stiffer inlet
tube sections sit in the channel mouths at the base, and endplates close both ends (the core
stays open through them, the base plate has a hole per inlet). The segment bends in the x-y
plane: pressurising the +y channel bends the tip toward -y.

Table 3.1's 0.31 ml per side is the box estimate 40 x 2.8 x 2.8 mm^3; the true 2.8 mm circular
channel of 40 mm holds pi/4 of that (0.25 ml). We build the true cylinder.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

from fabkit.casting import MIN_POUR_OPENING_MM
from fabkit.errors import ValidationError
from fabkit.params import Params, param
from fabkit.solid import DEFAULT_SEGMENTS, Solid
from fabkit.units import mm3_to_ml

from .base import Actuator, Bore, Chamber, Part, Port, frames_along_x


@dataclass(frozen=True)
class CylindricalParams(Params):
    """Parameters of a cylindrical segment; defaults reproduce Table 3.1."""

    prefix = "cylindrical"

    length: float = param(61.2, "mm", lo=5.0, hi=1000.0, doc="total length incl. endplates (x)")
    width: float = param(33.5, "mm", lo=3.0, hi=300.0, doc="outer extent in the bending plane (y)")
    thickness: float = param(19.6, "mm", lo=3.0, hi=300.0, doc="outer extent across it (z)")
    corner_radius: float = param(
        9.8, "mm", lo=0.0, hi=150.0, doc="outline corner radius (thickness/2: stadium)"
    )
    channel_diameter: float = param(2.8, "mm", lo=0.3, hi=50.0, doc="lateral channel diameter")
    channel_length: float = param(40.0, "mm", lo=1.0, hi=1000.0, doc="lateral channel length")
    channel_offset: float = param(11.5, "mm", lo=0.5, hi=150.0, doc="axis to channel centre (y)")
    inner_layer_diameter: float = param(14.0, "mm", lo=1.0, hi=300.0, doc="inner tube OD")
    core_diameter: float = param(9.0, "mm", lo=0.5, hi=300.0, doc="hollow core diameter")
    endplate_thickness: float = param(2.0, "mm", lo=0.5, hi=50.0, doc="each endplate")
    inlet_outer_diameter: float = param(4.8, "mm", lo=0.5, hi=50.0, doc="inlet tube section OD")
    inlet_length: float = param(5.0, "mm", lo=0.5, hi=100.0, doc="inlet tube section length")
    fillet: float = param(
        0.7, "mm", lo=0.0, hi=25.0, doc="rounding of the channel's closed-end edge"
    )
    min_wall: float = param(0.8, "mm", lo=0.5, hi=20.0, doc="castable minimum wall")
    body_material: str = param("ecoflex-00-30", kind=str, doc="soft outer layer")
    inner_material: str = param("mold-star-15", kind=str, doc="inner constraint tube")
    endplate_material: str = param("mold-star-15", kind=str, doc="endplates")
    inlet_material: str = param("silicone-tubing", kind=str, doc="inlet tube sections")

    @property
    def body_length(self) -> float:
        return self.length - 2.0 * self.endplate_thickness

    def wall_to_outline(self, y: float, radius: float) -> float:
        """Wall between a circle of ``radius`` at (y, 0) and the outer outline."""
        return (
            _distance_to_rounded_rect(y, 0.0, self.width, self.thickness, self.corner_radius)
            - radius
        )

    def rules(self) -> Iterator[ValidationError]:
        w = self.min_wall
        if self.body_length <= self.channel_length + w:
            yield self.fail(
                "channel_length",
                f"a {self.channel_length:g} mm channel needs a body of at least "
                f"{self.channel_length + w:g} mm; with two {self.endplate_thickness:g} mm "
                f"endplates the body is {self.body_length:g} mm",
            )
        if self.corner_radius > min(self.width, self.thickness) / 2 + 1e-9:
            yield self.fail(
                "corner_radius",
                f"must be at most half the smaller outer extent "
                f"({min(self.width, self.thickness) / 2:g} mm)",
            )
        if self.inlet_outer_diameter <= self.channel_diameter:
            yield self.fail(
                "inlet_outer_diameter",
                f"must exceed channel_diameter = {self.channel_diameter:g} mm",
            )
        if self.fillet > self.channel_diameter / 2:
            yield self.fail(
                "fillet", f"must be at most the channel radius {self.channel_diameter / 2:g} mm"
            )
        if self.inlet_length >= self.channel_length:
            yield self.fail("inlet_length", "must be shorter than the channel")
        widest = max(self.channel_diameter, self.inlet_outer_diameter) / 2
        outer_wall = self.wall_to_outline(self.channel_offset, widest)
        if outer_wall < w - 1e-9:
            yield self.fail(
                "channel_offset",
                f"leaves {outer_wall:.2f} mm between the channel (or inlet) and the outer "
                f"surface; min_wall is {w:g} mm",
            )
        inner_wall = self.channel_offset - widest - self.inner_layer_diameter / 2
        if inner_wall < w - 1e-9:
            yield self.fail(
                "channel_offset",
                f"leaves {inner_wall:.2f} mm between the channel (or inlet) and the inner "
                f"layer; min_wall is {w:g} mm",
            )
        # both processes pour the inner layer as a tube, through its ring-shaped top, into the
        # space the centre sleeve (or the core mandrel) leaves around the core
        least = max(w, MIN_POUR_OPENING_MM)
        if (self.inner_layer_diameter - self.core_diameter) / 2 < least - 1e-9:
            why = "min_wall" if w >= MIN_POUR_OPENING_MM else "the stream it is poured with"
            yield self.fail(
                "core_diameter",
                f"leaves an inner layer of {(self.inner_layer_diameter - self.core_diameter) / 2:g}"
                f" mm around the core in the {self.inner_layer_diameter:g} mm inner_layer_diameter;"
                f" it must be at least {least:g} mm ({why})",
            )
        if self.wall_to_outline(0.0, self.inner_layer_diameter / 2) < w - 1e-9:
            yield self.fail(
                "inner_layer_diameter", f"leaves an outer layer under {w:g} mm across the thickness"
            )


def _distance_to_rounded_rect(y: float, z: float, width: float, height: float, r: float) -> float:
    """Distance from an interior point to the outline of a centred rounded rectangle."""
    hw, hh = width / 2 - r, height / 2 - r
    dy, dz = abs(y) - hw, abs(z) - hh
    if dy > 0 and dz > 0:
        return r - math.hypot(dy, dz)
    return min(width / 2 - abs(y), height / 2 - abs(z))


def build(params: CylindricalParams | None = None, *, segments: int = DEFAULT_SEGMENTS) -> Actuator:
    """Generate the cylindrical segment: outer layer, inner tube, inlets, endplates, chambers."""
    p = params if params is not None else CylindricalParams()
    ep, L = p.endplate_thickness, p.length
    outline = Solid.rounded_rect_profile(p.width, p.thickness, p.corner_radius, segments * 2)

    def prism(x0: float, x1: float) -> Solid:
        return Solid.extrude(outline, x1 - x0, axis="x", offset=x0)

    def rod(radius: float, x0: float, x1: float, y: float = 0.0) -> Solid:
        return Solid.cylinder(radius, x1 - x0, axis="x", base=(x0, y, 0.0), segments=segments)

    x_body0, x_body1 = ep, L - ep
    # Cutting tools run 1 mm past the faces they open through, so no tool face is coplanar
    # with a face of the solid it cuts (coincident faces pinch the mesh); the parts and
    # chambers themselves keep their exact extents.
    inner_outer = rod(p.inner_layer_diameter / 2, x_body0, x_body1)
    core = rod(p.core_diameter / 2, -1.0, L + 1.0)
    inner_layer = inner_outer - core
    tools = [rod(p.inner_layer_diameter / 2, x_body0 - 1.0, x_body1 + 1.0)]

    chambers, inlets = [], []
    for side, sign in (("agonist", 1.0), ("antagonist", -1.0)):
        y = sign * p.channel_offset

        def channel_rod(start: float, y=y) -> Solid:
            return Solid.rod(
                p.channel_diameter / 2,
                x_body0 + p.channel_length - start,
                end_fillet=p.fillet,
                axis="x",
                base=(start, y, 0.0),
                segments=segments,
            )

        channel, channel_tool = channel_rod(x_body0), channel_rod(x_body0 - 1.0)
        ring = rod(p.inlet_outer_diameter / 2, x_body0, x_body0 + p.inlet_length, y)
        inlets.append(ring - channel_tool)
        tools += [
            rod(p.inlet_outer_diameter / 2, x_body0 - 1.0, x_body0 + p.inlet_length, y),
            channel_tool,
        ]
        port = Port(f"inlet-{side}", (x_body0, y, 0.0), (-1.0, 0.0, 0.0), p.channel_diameter)
        chambers.append(Chamber(f"chamber-{side}", side, channel, (0.0, sign, 0.0), (port,)))

    soft = prism(x_body0, x_body1).cut_all(tools)
    port_holes = [
        rod(p.inlet_outer_diameter / 2, -1.0, ep + 1.0, s * p.channel_offset) for s in (1.0, -1.0)
    ]
    base_plate = prism(0.0, ep).cut_all([core, *port_holes])
    tip_plate = prism(L - ep, L) - core

    parts = (
        Part("outer-layer", soft, p.body_material, "soft-body"),
        Part("inner-layer", inner_layer, p.inner_material, "inner-layer"),
        Part("inlet-agonist", inlets[0], p.inlet_material, "inlet"),
        Part("inlet-antagonist", inlets[1], p.inlet_material, "inlet"),
        Part("endplate-base", base_plate, p.endplate_material, "endplate"),
        Part("endplate-tip", tip_plate, p.endplate_material, "endplate"),
    )
    # the openings as the body has them: the cutting tools clipped to the segment's length
    within = Solid.box_between((0.0, -p.width, -p.thickness), (L, p.width, p.thickness))
    out = (-1.0, 0.0, 0.0)
    bores = (
        Bore(
            "core",
            core & within,
            out,
            "locate",
            "keeps the hollow core open and locates the inner tube and both endplates on one "
            "axis; pulled out through the base end first",
        ),
        *(
            Bore(
                f"inlet-hole-{side}",
                hole & Solid.box_between((0.0, -p.width, -p.thickness), (ep, p.width, p.thickness)),
                out,
                "open",
                "the base endplate's hole for the inlet tube (closed inside by the inlet)",
            )
            for side, hole in zip(("agonist", "antagonist"), port_holes, strict=True)
        ),
    )
    box = p.channel_length * p.channel_diameter**2
    return Actuator(
        morphology="cylindrical",
        params=p,
        parts=parts,
        chambers=tuple(chambers),
        frames=frames_along_x(L, (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
        table_box_estimate_ml=mm3_to_ml(box),
        notes=(
            "Table 3.1 quotes the box estimate length x diameter^2; a circular channel holds "
            "pi/4 of it",
        ),
        bores=bores,
    )
