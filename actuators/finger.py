"""Pleated finger of the soft hand (thesis 3.6.2, Fig. 3-20 to 3-22; Process in Fig. 3-21).

A pleated segment (3.2.2.3; built here with :mod:`fabkit.actuators.pleated`'s own side
generator and rules) on a base layer of softer rubber that embeds an inextensible constraint
film. A resistive bend sensor lies beneath the film and a force sensor sits at the tip
(3.6.2, 3.6.2.3); both are glued onto the constraint layer before the second, softer layer is
poured (Fig. 3-21), so both pockets are modelled on the film's contact side, in the base layer.
The pockets are voids, not chambers: they are declared as the actuator's ``pockets`` (a mold
places the sensors there as inserts), listed by :func:`sensor_pockets` and in the notes.
A solid base block at x = 0 holds the slip-on socket that takes a palm mount of
:mod:`fabkit.actuators.hand` (3.6.2: "easily slipped onto a 3D-printed interface"); the supply
passage opens into the socket floor and the tip hole left by the wax-core rod is plugged with
solid tubing (Fig. 3-21).

Axes as in :mod:`~fabkit.actuators.pleated`: x from the base to the tip, y across, z normal to
the constraint layer (pleats at +z). Inflation bends the tip toward -z (the contact side).

Defaults. Thesis: 1.8 cm wide (y) by 2.7 cm tall (z) by 10 cm long (x) (3.6.2.1); rounded
internal channels and outer shape (3.6.2.1); Bendshort-2.0 bend sensor and FlexiForce force
sensor (3.6.2.3, footnotes 28-29). Our engineering choices: nine 6 mm pleats with 3 mm gaps on
an 85 mm pleated section (the pleated gripper's proportions scaled to 18 mm width); a 4 mm base
layer with a 0.5 mm acetal film; a 60 x 7 x 1 mm bend-sensor pocket (a 2.2-inch class flex
strip, 6.4 mm wide); an 11 mm, 1.5 mm deep force-sensor seat (FlexiForce A201 sensing area
9.5 mm plus the metal backing piece of 3.6.2.3); a 12 x 12 x 10 mm socket.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from fabkit.errors import ValidationError
from fabkit.params import Params, param
from fabkit.solid import DEFAULT_SEGMENTS, Solid
from fabkit.units import mm3_to_ml

from . import pleated
from .base import Actuator, Bore, Chamber, Part, Pocket, Port, frames_along_x

#: The inlet passage starts this far inside the socket, so its end face does not lie in the
#: socket floor (coincident faces pinch); a palm mount's tube bore takes the stub.
INLET_STUB_MM = 0.5

#: The inlet passage runs this far into the pleated centre channel (both coaxial, the passage
#: narrower) so that no two faces of the chamber coincide.
INLET_OVERLAP_MM = 1.0

#: Sensor pocket cutters reach this far into the film's cutter, and stay this far inside the
#: film's outline, so no cutter faces coincide.
POCKET_STEP_MM = 0.1

#: What each pocket holds (3.6.2.3, footnotes 28-29), by the insert's name.
SENSORS = {
    "bend-sensor": "Bendshort-2.0 resistive bend sensor",
    "force-sensor": "FlexiForce A201 force sensor",
}


@dataclass(frozen=True)
class FingerParams(Params):
    """Parameters of a pleated finger; defaults in the module docstring (thesis vs choice)."""

    prefix = "finger"

    length: float = param(100.0, "mm", lo=20.0, hi=500.0, doc="base to tip (x), thesis 10 cm")
    width: float = param(18.0, "mm", lo=5.0, hi=200.0, doc="finger width (y), thesis 1.8 cm")
    thickness: float = param(27.0, "mm", lo=5.0, hi=200.0, doc="height (z), thesis 2.7 cm")
    base_length: float = param(15.0, "mm", lo=2.0, hi=200.0, doc="solid base with the socket")
    pleat_count: int = param(9, lo=1, hi=100, kind=int, doc="pleats (channels)")
    pleat_thickness: float = param(6.0, "mm", lo=0.5, hi=50.0, doc="pleat extent along x")
    gap: float = param(3.0, "mm", lo=0.3, hi=50.0, doc="gap between pleats (x)")
    base_layer_thickness: float = param(
        4.0, "mm", lo=1.0, hi=50.0, doc="softer layer under the pleats, film and pockets inside"
    )
    web_thickness: float = param(6.0, "mm", lo=0.5, hi=100.0, doc="soft web under the gaps")
    channel_length: float = param(14.0, "mm", lo=0.3, hi=200.0, doc="pleat channel across (y)")
    channel_width: float = param(16.0, "mm", lo=0.3, hi=200.0, doc="pleat channel height (z)")
    channel_thickness: float = param(3.0, "mm", lo=0.3, hi=50.0, doc="pleat channel along (x)")
    channel_floor: float = param(2.0, "mm", lo=0.3, hi=50.0, doc="base layer to channel floor")
    centre_channel_diameter: float = param(2.5, "mm", lo=0.3, hi=20.0, doc="joins the pleats")
    inlet_diameter: float = param(2.0, "mm", lo=0.2, hi=20.0, doc="supply passage in the base")
    pleat_radius: float = param(2.0, "mm", lo=0.0, hi=50.0, doc="rounding of pleat tops")
    fillet: float = param(1.0, "mm", lo=0.0, hi=20.0, doc="rounding of the channel corners")
    film_thickness: float = param(0.5, "mm", lo=0.05, hi=5.0, doc="inextensible film (z)")
    film_margin: float = param(1.5, "mm", lo=0.3, hi=50.0, doc="film inset from the sides/tip")
    bend_pocket_start: float = param(16.0, "mm", lo=0.5, hi=500.0, doc="x of the bend pocket")
    bend_pocket_length: float = param(60.0, "mm", lo=1.0, hi=500.0, doc="bend sensor pocket (x)")
    bend_pocket_width: float = param(7.0, "mm", lo=0.5, hi=100.0, doc="bend sensor pocket (y)")
    bend_pocket_thickness: float = param(1.0, "mm", lo=0.1, hi=20.0, doc="bend pocket (z)")
    force_seat_diameter: float = param(11.0, "mm", lo=1.0, hi=100.0, doc="force sensor seat")
    force_seat_depth: float = param(1.5, "mm", lo=0.1, hi=20.0, doc="sensor + backing plate")
    force_seat_inset: float = param(4.0, "mm", lo=0.5, hi=100.0, doc="tip end to the seat edge")
    socket_width: float = param(12.0, "mm", lo=1.0, hi=100.0, doc="slip-on socket (y)")
    socket_height: float = param(12.0, "mm", lo=1.0, hi=100.0, doc="slip-on socket (z)")
    socket_depth: float = param(10.0, "mm", lo=1.0, hi=100.0, doc="slip-on socket (x)")
    socket_radius: float = param(2.0, "mm", lo=0.0, hi=50.0, doc="socket corner radius")
    min_wall: float = param(0.8, "mm", lo=0.5, hi=20.0, doc="castable minimum wall")
    body_material: str = param("mold-star-15", kind=str, doc="pleats and base block")
    base_material: str = param("ecoflex-00-30", kind=str, doc="softer second layer (Fig. 3-21)")
    film_material: str = param("acetal", kind=str, doc="inextensible constraint film")

    # ---- derived ------------------------------------------------------------------------
    def pleated_params(self) -> pleated.PleatedParams:
        """The pleated section (x from ``base_length`` to ``length``) as pleated parameters."""
        return pleated.PleatedParams(
            length=self.length - self.base_length,
            width=self.width,
            thickness=self.thickness,
            pleat_count=self.pleat_count,
            pleat_thickness=self.pleat_thickness,
            gap=self.gap,
            constraint_thickness=self.base_layer_thickness,
            web_thickness=self.web_thickness,
            channel_length=self.channel_length,
            channel_width=self.channel_width,
            channel_thickness=self.channel_thickness,
            channel_floor=self.channel_floor,
            centre_channel_diameter=self.centre_channel_diameter,
            pleat_radius=self.pleat_radius,
            fillet=self.fillet,
            min_wall=self.min_wall,
            body_material=self.body_material,
        )

    @property
    def inlet_z(self) -> float:
        """z of the supply passage and centre channel axis (the socket's centre)."""
        return (
            self.base_layer_thickness / 2
            + self.channel_floor
            + pleated.CENTRE_LIFT_MM
            + self.centre_channel_diameter / 2
        )

    @property
    def socket_center(self) -> tuple[float, float, float]:
        """Centre of the socket mouth on the base face: where a palm mount's axis enters."""
        return (0.0, 0.0, self.inlet_z)

    @property
    def film_z(self) -> tuple[float, float]:
        """(bottom, top) of the film: its top face carries the pleated body."""
        top = self.base_layer_thickness / 2
        return top - self.film_thickness, top

    @property
    def film_x(self) -> tuple[float, float]:
        return self.socket_depth + self.film_margin, self.length - self.film_margin

    @property
    def force_seat_x(self) -> float:
        return self.length - self.force_seat_inset - self.force_seat_diameter / 2

    def rules(self) -> Iterator[ValidationError]:
        w = self.min_wall
        if self.base_length >= self.length - 2 * w:
            yield self.fail("base_length", f"leaves no pleated section in {self.length:g} mm")
            return
        try:
            self.pleated_params()
        except ValidationError as exc:
            name = str(exc.parameter).removeprefix("pleated.")
            name = name if name in self.specs() else "length"
            rule = str(exc).split(": ", 1)[-1]
            yield self.fail(name, f"(pleated section) {rule}")
            return
        c, b = self.base_layer_thickness, self.film_z[0]
        lo_x, hi_x = self.film_x
        if lo_x >= hi_x:
            yield self.fail("film_margin", "leaves no film")
        if 2 * self.film_margin >= self.width:
            yield self.fail("film_margin", "leaves no film across the width")
        if self.film_thickness + w > c:
            yield self.fail(
                "base_layer_thickness",
                f"must be at least film_thickness + min_wall = {self.film_thickness:g} + {w:g} "
                f"= {self.film_thickness + w:g} mm",
            )
        deepest = max(self.bend_pocket_thickness, self.force_seat_depth)
        if b - deepest < -c / 2 + w - 1e-9:
            yield self.fail(
                "base_layer_thickness",
                f"leaves under {w:g} mm below the {deepest:g} mm deep sensor pockets",
            )
        film_half_w = self.width / 2 - self.film_margin - POCKET_STEP_MM
        if self.bend_pocket_width / 2 > film_half_w:
            yield self.fail("bend_pocket_width", "must lie within the film's width")
        if self.force_seat_diameter / 2 > film_half_w:
            yield self.fail("force_seat_diameter", "must lie within the film's width")
        if self.bend_pocket_start < lo_x + POCKET_STEP_MM:
            yield self.fail(
                "bend_pocket_start", f"must lie on the film, which starts at x = {lo_x:g} mm"
            )
        seat_lo = self.force_seat_x - self.force_seat_diameter / 2
        if self.force_seat_x + self.force_seat_diameter / 2 > hi_x - POCKET_STEP_MM:
            yield self.fail("force_seat_inset", f"the seat must lie on the film (x <= {hi_x:g})")
        if self.bend_pocket_start + self.bend_pocket_length + w > seat_lo + 1e-9:
            yield self.fail(
                "bend_pocket_length",
                f"the bend pocket must end {w:g} mm before the force seat at x = {seat_lo:.2f}",
            )
        if self.inlet_diameter > self.centre_channel_diameter - 2 * POCKET_STEP_MM:
            yield self.fail(
                "inlet_diameter",
                f"must be at least {2 * POCKET_STEP_MM:g} mm under centre_channel_diameter",
            )
        z = self.inlet_z
        if z - self.socket_height / 2 < -c / 2 + w - 1e-9:
            yield self.fail(
                "socket_height",
                f"a socket centred on the inlet at z = {z:.2f} mm leaves under {w:g} mm to the "
                "contact face",
            )
        if self.socket_width + 2 * w > self.width + 1e-9:
            yield self.fail("socket_width", f"leaves side walls under {w:g} mm")
        if z + self.socket_height / 2 + w > self.thickness - c / 2 + 1e-9:
            yield self.fail("socket_height", f"leaves a top wall under {w:g} mm")
        if self.socket_depth + INLET_OVERLAP_MM + w > self.base_length:
            yield self.fail("socket_depth", f"must leave {w:g} mm of base block behind it")
        if self.socket_radius > min(self.socket_width, self.socket_height) / 2:
            yield self.fail("socket_radius", "must be at most half the smaller socket side")


def sensor_pockets(
    p: FingerParams, segments: int = DEFAULT_SEGMENTS, *, lift: float = 0.0
) -> dict[str, Solid]:
    """The empty sensor pockets beneath the film (voids, not chambers), by name; ``lift``
    raises their tops into the film (for cutters)."""
    bottom = p.film_z[0]
    bend = Solid.box_between(
        (p.bend_pocket_start, -p.bend_pocket_width / 2, bottom - p.bend_pocket_thickness),
        (p.bend_pocket_start + p.bend_pocket_length, p.bend_pocket_width / 2, bottom + lift),
    )
    seat = Solid.cylinder(
        p.force_seat_diameter / 2,
        p.force_seat_depth + lift,
        axis="z",
        base=(p.force_seat_x, 0.0, bottom - p.force_seat_depth),
        segments=segments,
    )
    return {"bend-sensor-pocket": bend, "force-sensor-seat": seat}


def socket(p: FingerParams, segments: int = DEFAULT_SEGMENTS, *, through: float = 0.0) -> Solid:
    """The slip-on socket void (x from ``-through`` to ``socket_depth``)."""
    prof = Solid.rounded_rect_profile(p.socket_width, p.socket_height, p.socket_radius, segments)
    prof = prof + np.array([0.0, p.inlet_z])
    return Solid.extrude(prof, p.socket_depth + through, axis="x", offset=-through)


def build(params: FingerParams | None = None, *, segments: int = DEFAULT_SEGMENTS) -> Actuator:
    """Generate the finger: pleated body with base block and socket, base layer, film."""
    p = params if params is not None else FingerParams()
    pp = p.pleated_params()
    L, W, bl = p.length, p.width, p.base_length
    half_c = p.base_layer_thickness / 2

    pleats, pleat_chamber = pleated._side(pp, segments)
    pleats, pleat_chamber = pleats.translate((bl, 0, 0)), pleat_chamber.translate((bl, 0, 0))
    inlet_x0 = p.socket_depth - INLET_STUB_MM
    inlet = Solid.cylinder(
        p.inlet_diameter / 2,
        bl + INLET_OVERLAP_MM - inlet_x0,
        axis="x",
        base=(inlet_x0, 0.0, p.inlet_z),
        segments=segments,
    )
    chamber_solid = pleat_chamber + inlet
    cut_socket = socket(p, segments, through=1.0)

    # the block's top is the pleated body's own top face (an extrusion-profile coordinate the
    # kernel snaps to its grid, ~1e-9 mm off thickness - half_c): an exact box top beside it
    # left a sliver step along x = base_length (found by a mold fuzz run)
    block = Solid.box_between((0, -W / 2, half_c), (bl, W / 2, float(pleats.bounds[1][2])))
    soft = (block + pleats).cut_all([cut_socket, chamber_solid])

    f_lo, f_hi = p.film_z
    x0, x1 = p.film_x
    m = p.film_margin
    film = Solid.box_between((x0, -W / 2 + m, f_lo), (x1, W / 2 - m, f_hi))
    film_cut = Solid.box_between((x0, -W / 2 + m, f_lo), (x1, W / 2 - m, f_hi + 1.0))
    pockets = sensor_pockets(p, segments)
    pocket_cuts = sensor_pockets(p, segments, lift=POCKET_STEP_MM).values()
    base = Solid.box_between((0, -W / 2, -half_c), (L, W / 2, half_c)).cut_all(
        [film_cut, cut_socket, *pocket_cuts]
    )

    d = p.centre_channel_diameter
    ports = (
        Port("inlet-agonist", (p.socket_depth, 0.0, p.inlet_z), (-1.0, 0.0, 0.0), p.inlet_diameter),
        Port("plug-agonist", (L, 0.0, p.inlet_z), (1.0, 0.0, 0.0), d, "plug"),
    )
    chamber = Chamber("chamber-agonist", "agonist", chamber_solid, (0.0, 0.0, 1.0), ports)
    parts = (
        Part("pleated-body", soft, p.body_material, "soft-body"),
        Part("base-layer", base, p.base_material, "soft-body"),
        Part("constraint-film", film, p.film_material, "film"),
    )
    box = p.pleat_count * p.channel_length * p.channel_width * p.channel_thickness
    pocket_notes = tuple(
        f"{name} (empty void, not a chamber): {s.extents[0]:.1f} x {s.extents[1]:.1f} x "
        f"{s.extents[2]:.1f} mm at x {s.bounds[0][0]:.1f}-{s.bounds[1][0]:.1f} mm"
        for name, s in pockets.items()
    )
    # each sensor pocket as the body has it: its box grown into the base layer and the film,
    # less both (rebuilt elsewhere at another segment count, the force seat would be another
    # polygon than the one cut from the base layer: 16 defective edges in a mold at 32)
    g = POCKET_STEP_MM / 4  # under the thinnest film (0.05 mm): the grown box ends inside it
    filled = base + film
    pocket_voids = []
    for name, pocket in pockets.items():
        lo, hi = pocket.bounds
        void = (Solid.box_between(lo - g, hi + g) - filled).without_slivers()
        sensor = name.removesuffix("-pocket").removesuffix("-seat")
        pocket_voids.append(Pocket(sensor, void, SENSORS[sensor]))
    # the socket as the body has it: the cutting tool clipped at the base face, less the inlet
    # passage's stub in its floor (chamber: the wax core fills it)
    socket_void = (cut_socket & Solid.box_between((0.0, -W, -L), (L, W, L))) - chamber_solid
    bore = Bore(
        "socket",
        socket_void,
        (-1.0, 0.0, 0.0),
        "form",
        "forms the slip-on socket; pulled out of its mouth (Fig. 3-21 f)",
    )
    return Actuator(
        morphology="finger",
        params=p,
        parts=parts,
        chambers=(chamber,),
        frames=frames_along_x(L, (0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (0.0, 0.0, f_lo)),
        table_box_estimate_ml=mm3_to_ml(box),
        notes=(
            *pocket_notes,
            f"slip-on socket {p.socket_width:g} x {p.socket_height:g} x {p.socket_depth:g} mm "
            f"centred at {p.socket_center} on the base face",
            "the tip hole is plugged with solid tubing after casting (Fig. 3-21)",
        ),
        bores=(bore,),
        pockets=tuple(pocket_voids),
    )
