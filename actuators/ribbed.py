"""Ribbed segment (thesis 3.2.2.1, Fig. 3-3; Table 3.1 column "Ribbed").

Three layers stacked along z: a bottom and a top channel layer of soft elastomer, each holding a
row of thin rectangular channels separated by ribs and joined by a feed channel, and a centre
constraint layer that embeds the inextensible film and the two supply lines (one per side, above
and below the film). x runs along the segment, y across it. The film runs the whole length, out
through both end faces into the constraint supports (Process 3.1 step 5: it is inserted through
them), and stops ``film_margin`` short of the side faces, where the constraint layer's rubber
runs past it to fill under it.

Table 3.1 names a channel by length (25.4 mm), width (3.1 mm) and thickness (1.0 mm). Thirteen
channels only fit the 37.8 mm segment if the 1.0 mm is along the segment, so we read the table
as: ``channel_length`` across the body (y), ``channel_width`` into the layer (z) and
``channel_thickness`` along the body (x). Channels are cast open on the face that is laminated to
the constraint layer (Process 3.1, steps 10-12), so only their closed-side corners are filleted.
The supply lines are pierced into the feed channel after casting (Process 3.1, step 9); the
as-cast geometry therefore has no port.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from fabkit.casting import MIN_POUR_OPENING_MM
from fabkit.errors import ValidationError
from fabkit.params import Params, param
from fabkit.solid import DEFAULT_SEGMENTS, Solid, rounded_box
from fabkit.units import mm3_to_ml

from .base import Actuator, Chamber, Part, frames_along_x

#: The feed channel stays this much shallower and narrower than the channels it joins.
FEED_STEP_MM = 0.1


@dataclass(frozen=True)
class RibbedParams(Params):
    """Parameters of a ribbed segment; defaults reproduce Table 3.1."""

    prefix = "ribbed"

    length: float = param(37.8, "mm", lo=5.0, hi=1000.0, doc="segment length (x)")
    width: float = param(32.0, "mm", lo=3.0, hi=300.0, doc="segment width (y)")
    thickness: float = param(18.5, "mm", lo=3.0, hi=200.0, doc="total thickness of the 3 layers")
    channel_count: int = param(13, lo=1, hi=500, kind=int, doc="channels per side")
    channel_length: float = param(25.4, "mm", lo=0.5, hi=300.0, doc="channel extent across (y)")
    channel_width: float = param(3.1, "mm", lo=0.3, hi=100.0, doc="channel depth into layer (z)")
    channel_thickness: float = param(1.0, "mm", lo=0.3, hi=50.0, doc="channel extent along (x)")
    rib_thickness: float = param(1.8, "mm", lo=0.3, hi=50.0, doc="rib between channels (x)")
    feed_channel_size: float = param(1.0, "mm", lo=0.3, hi=20.0, doc="square feed channel side")
    constraint_thickness: float = param(7.5, "mm", lo=0.5, hi=100.0, doc="centre layer (z)")
    film_thickness: float = param(0.5, "mm", lo=0.05, hi=5.0, doc="inextensible film (acetal)")
    film_margin: float = param(
        1.5, "mm", lo=0.3, hi=50.0, doc="film inset from the side faces (y); it runs the length"
    )
    support_thickness: float = param(
        3.0,
        "mm",
        lo=0.8,
        hi=50.0,
        doc="printed constraint supports at both ends (x, Fig. 3-8 d), made with the lamination "
        "molds; they stay on the segment, as much plastic beside the film's slot",
    )
    supply_tube_od: float = param(1.6, "mm", lo=0.3, hi=20.0, doc="embedded supply line OD")
    supply_tube_id: float = param(0.8, "mm", lo=0.1, hi=19.0, doc="embedded supply line ID")
    fillet: float = param(0.3, "mm", lo=0.0, hi=10.0, doc="radius of internal channel corners")
    min_wall: float = param(0.8, "mm", lo=0.5, hi=20.0, doc="castable minimum wall")
    body_material: str = param("ecoflex-00-30", kind=str, doc="channel and centre layers")
    film_material: str = param("acetal", kind=str, doc="constraint film")
    tube_material: str = param("silicone-tubing", kind=str, doc="supply lines")

    @property
    def layer_thickness(self) -> float:
        """Thickness of each channel layer."""
        return (self.thickness - self.constraint_thickness) / 2.0

    @property
    def end_wall(self) -> float:
        """Wall between the outermost channel and the segment's end faces."""
        n = self.channel_count
        used = n * self.channel_thickness + (n - 1) * self.rib_thickness
        return (self.length - used) / 2.0

    def rules(self) -> Iterator[ValidationError]:
        n, w = self.channel_count, self.min_wall
        used = n * self.channel_thickness + (n - 1) * self.rib_thickness
        if used + 2 * w > self.length + 1e-9:
            yield self.fail(
                "channel_count",
                f"{n} channels of {self.channel_thickness:g} mm with {self.rib_thickness:g} mm "
                f"ribs and {w:g} mm end walls need {used + 2 * w:.1f} mm; the body is "
                f"{self.length:g} mm long",
            )
        if self.rib_thickness < w:
            yield self.fail("rib_thickness", f"ribs must be at least min_wall = {w:g} mm")
        if self.channel_length + 2 * w > self.width + 1e-9:
            yield self.fail(
                "channel_length",
                f"channels of {self.channel_length:g} mm leave side walls under {w:g} mm in a "
                f"{self.width:g} mm wide body",
            )
        if self.layer_thickness <= 0:
            yield self.fail(
                "constraint_thickness",
                f"must be less than the thickness {self.thickness:g} mm",
            )
        elif self.channel_width + w > self.layer_thickness + 1e-9:
            yield self.fail(
                "channel_width",
                f"channels {self.channel_width:g} mm deep leave a skin under {w:g} mm in "
                f"{self.layer_thickness:g} mm channel layers",
            )
        if self.feed_channel_size > min(self.channel_length, self.channel_width) - 2 * FEED_STEP_MM:
            yield self.fail(
                "feed_channel_size",
                f"must be at least {2 * FEED_STEP_MM:g} mm smaller than the channel section "
                "(coincident faces would pinch the cast skin)",
            )
        if self.supply_tube_id >= self.supply_tube_od:
            yield self.fail(
                "supply_tube_id", f"must be less than supply_tube_od = {self.supply_tube_od:g} mm"
            )
        half_gap = (self.constraint_thickness - self.film_thickness) / 2.0
        if self.supply_tube_od + 2 * w > half_gap + 1e-9:
            yield self.fail(
                "supply_tube_od",
                f"a {self.supply_tube_od:g} mm line between the film and the layer face needs "
                f"{self.supply_tube_od + 2 * w:.2f} mm; there are {half_gap:.2f} mm",
            )
        if self.film_margin < MIN_POUR_OPENING_MM - 1e-9:
            # the constraint layer is poured once, over the film held by the supports: the
            # rubber reaches under the film through the gap beside each of its long edges
            yield self.fail(
                "film_margin",
                f"must be at least {MIN_POUR_OPENING_MM:g} mm: the constraint layer's rubber runs "
                "under the film through the gap this wide beside each of its edges, and a pour "
                "needs that stream",
            )
        elif 2 * self.film_margin >= self.width:
            yield self.fail("film_margin", f"leaves no film across the {self.width:g} mm wide body")
        limit = 0.5 * min(self.channel_thickness, self.channel_width, self.channel_length)
        if self.fillet >= limit:
            yield self.fail(
                "fillet", f"must be under half the smallest channel side ({limit:g} mm)"
            )


def build(params: RibbedParams | None = None, *, segments: int = DEFAULT_SEGMENTS) -> Actuator:
    """Generate the ribbed segment's parts and its two chambers (agonist +z, antagonist -z)."""
    p = params if params is not None else RibbedParams()
    L, W, T, c = p.length, p.width, p.thickness, p.constraint_thickness
    half_c = c / 2.0

    top_chamber = _side_chamber(p, segments)
    bottom_chamber = top_chamber.mirror((0, 0, 1))

    top_layer = Solid.box_between((0, -W / 2, half_c), (L, W / 2, T / 2)) - top_chamber
    bottom_layer = Solid.box_between((0, -W / 2, -T / 2), (L, W / 2, -half_c)) - bottom_chamber

    m, half_f = p.film_margin, p.film_thickness / 2
    film = Solid.box_between((0, -W / 2 + m, -half_f), (L, W / 2 - m, half_f))
    # the film leaves through both end faces; cut past them, so no face is coplanar
    film_cut = Solid.box_between((-1.0, -W / 2 + m, -half_f), (L + 1.0, W / 2 - m, half_f))
    tube_y = p.channel_length / 2 - FEED_STEP_MM - p.feed_channel_size / 2
    tube_z = (p.film_thickness / 2 + half_c) / 2
    tube_len = L - p.end_wall
    tubes, bores = [], []
    for sign in (1.0, -1.0):
        base = (0.0, tube_y, sign * tube_z)
        outer = Solid.cylinder(
            p.supply_tube_od / 2, tube_len, axis="x", base=base, segments=segments
        )
        bore = Solid.cylinder(
            p.supply_tube_id / 2, tube_len, axis="x", base=base, segments=segments
        )
        tubes.append(outer - bore)
        bores.append(outer)
    centre = Solid.box_between((0, -W / 2, -half_c), (L, W / 2, half_c)).cut_all([film_cut, *bores])

    parts = (
        Part("channel-layer-top", top_layer, p.body_material, "soft-body"),
        Part("channel-layer-bottom", bottom_layer, p.body_material, "soft-body"),
        Part("constraint-layer", centre, p.body_material, "constraint-layer"),
        Part("constraint-film", film, p.film_material, "film"),
        Part("supply-line-agonist", tubes[0], p.tube_material, "inlet"),
        Part("supply-line-antagonist", tubes[1], p.tube_material, "inlet"),
    )
    chambers = (
        Chamber("chamber-agonist", "agonist", top_chamber, (0.0, 0.0, 1.0)),
        Chamber("chamber-antagonist", "antagonist", bottom_chamber, (0.0, 0.0, -1.0)),
    )
    box = p.channel_count * p.channel_length * p.channel_width * p.channel_thickness
    return Actuator(
        morphology="ribbed",
        params=p,
        parts=parts,
        chambers=chambers,
        frames=frames_along_x(L, (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
        table_box_estimate_ml=mm3_to_ml(box),
        notes=(
            "supply lines are pierced into the feed channels after casting "
            "(Process 3.1 step 9); the as-cast chambers have no port",
        ),
    )


def _side_chamber(p: RibbedParams, segments: int) -> Solid:
    """The +z side's channels and feed channel, open onto the constraint layer face."""
    half_c, r = p.constraint_thickness / 2.0, p.fillet
    y0, y1 = -p.channel_length / 2, p.channel_length / 2
    pitch = p.channel_thickness + p.rib_thickness
    slots = []
    for i in range(p.channel_count):
        x0 = p.end_wall + i * pitch
        # extend below the open face by twice the fillet so only the closed-side corners round
        # off and the cut passes through straight walls (not through the corner spheres)
        slots.append(
            rounded_box(
                (x0, y0, half_c - 2 * r),
                (x0 + p.channel_thickness, y1, half_c + p.channel_width),
                r,
                segments,
            )
        )
    f = p.feed_channel_size
    if p.channel_count > 1:
        # from the first slot's centre to the last one's and set back from the slot ends by
        # FEED_STEP_MM, so no face of the feed channel is coplanar with a slot face
        x_first = p.end_wall + p.channel_thickness / 2
        x_last = x_first + (p.channel_count - 1) * pitch
        rf = min(r, 0.45 * f)
        y_end = y1 - FEED_STEP_MM
        slots.append(
            rounded_box(
                (x_first, y_end - f, half_c - 2 * rf), (x_last, y_end, half_c + f), rf, segments
            )
        )
    open_side = Solid.box_between((0, y0 - 1, half_c), (p.length, y1 + 1, p.thickness))
    return Solid.union_all(slots) & open_side
