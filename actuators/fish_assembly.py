"""SoFi, the soft robotic fish, as an assembly of rigid parts around the generated tail
(thesis 4.2-4.3, Fig. 4-1, 4-3, 4-4; 3.6.1).

Parts (4.3: "The nose of the fish is a waterproof housing for the fisheye camera, microcontroller,
computer, motor driver ... and depth sensor. Behind the nose is the dive plane assembly ... The
dive plane assembly is mounted to the end of the gear pump's DC motor. Motor and gear pump unit
are directly attached to the soft fish tail. Underneath the gear pump motor is a lithium polymer
battery ... Above the gear pump is the buoyancy control unit. The mass ... was adjusted to make it
almost neutrally buoyant using internal rigid urethane foam chambers and additional magnetic
weights placed underneath"):

- exterior: ``head`` (semi-ellipsoidal printed shell, oil-filled), ``hull`` (printed shell tapering
  from the tail's head section to the head), ``dorsal-fin``, two ``dive-plane`` s (NACA 00xx
  sections, symmetric: no lift at zero angle, 4.6), ``ballast`` (magnetic weights under the hull)
  and the generated ``tail`` (:func:`fabkit.actuators.fish_tail.build`);
- interior: ``gear-pump``, ``motor``, ``battery`` (below the motor), two ``bcu`` modules (above the
  pump, fore and aft of the centre of buoyancy, Fig. 4-4), two ``servo`` s, ``electronics`` (in
  the head), the head's ``oil`` fill and the hull's ``foam`` fill (everything left in the hull).

Neutral buoyancy and trim are computed, not assumed: the ballast volume makes the total mass equal
the displaced sea water, and its x position puts the centre of mass under the centre of buoyancy
(no pitch at rest). Both are reported with the metacentric height (CoB above CoM: stable).

Frame (mm): x forward (the swimming direction), y to port, z up; x = 0 is the tail's head face
(the tail/pump joint), the tail extends to x < 0 (its own frame turned 180 deg about z), the hull
and head to x > 0. The thesis gives the overall size (0.47 x 0.23 x 0.18 m), the mass (1.6 kg) and
the component list; every dimension below is our engineering choice, made to fit those.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from fabkit.errors import ValidationError
from fabkit.params import Params, param
from fabkit.solid import DEFAULT_SEGMENTS, Solid
from fabkit.units import mm3_to_ml

from .base import Actuator
from .fish_tail import FishTailParams, mass_ratio_for_density, mixed_density
from .fish_tail import build as build_tail

#: Sea water density (kg/m^3) at 20 degC, salinity 35 g/kg: ITTC Recommended Procedure
#: 7.5-02-01-03 (2011), "Fresh Water and Seawater Properties" (1024.8); the issue's 1025.
SEA_WATER_KG_M3 = 1025.0
#: Rigid urethane foam fill (4.3), Smooth-On FOAM-iT! 10 technical bulletin: 10 lb/ft^3, i.e.
#: 160 kg/m^3.
FOAM_KG_M3 = 160.0
#: Mineral oil filling the electronics housing (4.3, App. A.2: "oil-filled chamber"), typical
#: light mineral oil 0.85 g/cm^3 (e.g. CRC Handbook, paraffin oil 0.82-0.88).
OIL_KG_M3 = 850.0
#: Magnetic ballast (4.3), sintered NdFeB 7.5 g/cm^3 (e.g. Arnold Magnetic Technologies N42 data).
BALLAST_KG_M3 = 7500.0
#: Thickness of the end slabs whose hull is a tapered body (as in fish_tail.TAPER_SLAB_MM).
SLAB_MM = 0.01
#: Gap between touching parts so no two parts share a face (booleans along coincident faces
#: leave hairline shells).
GAP_MM = 0.05
#: Volume of an interior part allowed outside the hull's cavity (kernel round-off).
OUTSIDE_TOL_MM3 = 1e-3
#: Servo case to the hull's inner side wall (clears the section's rounded corners).
SERVO_CLEARANCE_MM = 4.0
#: Points along the chord of a dive-plane section.
AIRFOIL_POINTS = 40

#: Exterior parts: they displace water. Interior parts sit inside the hull or head shells.
EXTERIOR = ("head", "hull", "dorsal-fin", "dive-plane-port", "dive-plane-starboard", "ballast")


@dataclass(frozen=True)
class FishAssemblyParams(Params):
    """Dimensions (mm) and component masses (g) of SoFi around the tail (module docstring).

    Component masses are bought parts the thesis does not itemise; each doc names the part the
    estimate is for. Their solids give only their volume and position.
    """

    prefix = "fish"

    hull_length: float = param(140.0, "mm", lo=40.0, hi=1000.0, doc="tail joint to head (x)")
    hull_rear_width: float = param(62.0, "mm", lo=10.0, hi=500.0, doc="at the tail joint (y)")
    hull_rear_height: float = param(92.0, "mm", lo=10.0, hi=500.0, doc="at the tail joint (z)")
    hull_front_width: float = param(68.0, "mm", lo=10.0, hi=500.0, doc="at the head (y)")
    hull_front_height: float = param(95.0, "mm", lo=10.0, hi=500.0, doc="at the head (z)")
    hull_corner_radius: float = param(30.0, "mm", lo=0.0, hi=200.0, doc="section corners")
    head_length: float = param(100.0, "mm", lo=10.0, hi=500.0, doc="semi-ellipsoidal nose (x)")
    shell: float = param(2.0, "mm", lo=0.8, hi=10.0, doc="printed wall of hull and head")
    shell_material: str = param("pla", kind=str, doc="printed, epoxy-coated shells (4.3)")
    dorsal_height: float = param(103.0, "mm", lo=0.0, hi=500.0, doc="dorsal fin above the hull")
    dorsal_base: float = param(90.0, "mm", lo=5.0, hi=500.0, doc="dorsal fin root chord (x)")
    dorsal_thickness: float = param(4.0, "mm", lo=0.8, hi=30.0, doc="dorsal fin (y)")
    dive_plane_x: float = param(110.0, "mm", lo=0.0, hi=1000.0, doc="plane axis position (x)")
    dive_plane_chord: float = param(50.0, "mm", lo=5.0, hi=300.0, doc="plane chord (x)")
    dive_plane_tip: float = param(90.0, "mm", lo=10.0, hi=500.0, doc="tip from centreline (y)")
    dive_plane_thickness_ratio: float = param(
        0.12, lo=0.04, hi=0.3, doc="NACA 00xx thickness / chord (a symmetric profile, 4.6)"
    )
    pump_diameter: float = param(34.0, "mm", lo=5.0, hi=200.0, doc="external gear pump body")
    pump_length: float = param(30.0, "mm", lo=5.0, hi=200.0, doc="gear pump body (x)")
    pump_mass: float = param(60.0, "g", lo=1.0, hi=2000.0, doc="printed gear pump, gears, shafts")
    motor_diameter: float = param(28.0, "mm", lo=5.0, hi=200.0, doc="DC motor (a 28 mm can)")
    motor_length: float = param(50.0, "mm", lo=5.0, hi=300.0, doc="DC motor (x)")
    motor_mass: float = param(120.0, "g", lo=1.0, hi=2000.0, doc="28 mm brushed DC motor")
    battery_length: float = param(70.0, "mm", lo=5.0, hi=300.0, doc="LiPo pack (x)")
    battery_width: float = param(34.0, "mm", lo=5.0, hi=300.0, doc="LiPo pack (y)")
    battery_height: float = param(18.0, "mm", lo=2.0, hi=300.0, doc="LiPo pack (z)")
    battery_mass: float = param(110.0, "g", lo=1.0, hi=2000.0, doc="2S 1300 mAh LiPo pack")
    bcu_diameter: float = param(24.0, "mm", lo=5.0, hi=200.0, doc="BCU module cylinder")
    bcu_length: float = param(52.0, "mm", lo=10.0, hi=300.0, doc="BCU module (x)")
    bcu_spacing: float = param(58.0, "mm", lo=10.0, hi=500.0, doc="module axis to axis (x)")
    bcu_mass: float = param(35.0, "g", lo=1.0, hi=1000.0, doc="one module: PQ12 (15 g) + case")
    servo_mass: float = param(25.0, "g", lo=1.0, hi=500.0, doc="one waterproof micro servo")
    electronics_mass: float = param(
        80.0, "g", lo=1.0, hi=2000.0, doc="camera, computer, microcontroller, modem, IMU"
    )
    ballast_footprint: float = param(40.0, "mm", lo=5.0, hi=300.0, doc="ballast length and width")
    tail_density: float = param(
        0.0,
        "kg/m^3",
        lo=0.0,
        hi=5000.0,
        doc="tail rubber + bubbles target; 0 keeps the tail's bubble_mass_ratio (3.6.1.2: 40:1 "
        "for 0.94 g/cm^3)",
    )

    def rules(self) -> Iterator[ValidationError]:
        if self.hull_corner_radius > min(self.hull_rear_width, self.hull_rear_height) / 2:
            yield self.fail("hull_corner_radius", "must be at most half the rear section")
        if 2 * self.shell >= min(self.hull_rear_width, self.hull_rear_height) / 2:
            yield self.fail("shell", "leaves no room inside the hull")
        lo = self.dive_plane_chord / 2
        if not lo <= self.dive_plane_x <= self.hull_length - lo:
            yield self.fail(
                "dive_plane_x",
                f"the plane's chord must lie along the hull (x in {lo:g}.."
                f"{self.hull_length - lo:g} mm)",
            )
        if self.dive_plane_tip <= self.hull_front_width / 2:
            yield self.fail("dive_plane_tip", "must reach beyond the hull side")
        if self.bcu_spacing < self.bcu_length:
            yield self.fail("bcu_spacing", f"must be at least bcu_length = {self.bcu_length:g}")
        if self.pump_length + self.motor_length > self.hull_length - 2 * self.shell:
            yield self.fail("motor_length", "pump and motor must fit in the hull")


@dataclass(frozen=True)
class MassProperties:
    """Mass (kg), centre of mass (m) and inertia about it (kg m^2, 3x3) in the fish frame."""

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray

    @staticmethod
    def combine(items: list[MassProperties]) -> MassProperties:
        """Parallel-axis sum of several bodies."""
        m = sum(i.mass_kg for i in items)
        com = sum(i.mass_kg * i.com_m for i in items) / m
        inertia = np.zeros((3, 3))
        for i in items:
            r = i.com_m - com
            inertia += i.inertia_kg_m2 + i.mass_kg * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
        return MassProperties(float(m), com, inertia)


@dataclass(frozen=True, eq=False)
class FishPart:
    """A rigid part: solid (mm, fish frame), density it is made of (kg/m^3) or its fixed mass."""

    name: str
    solid: Solid
    material: str
    mass_kg: float
    exterior: bool

    @cached_property
    def volume_m3(self) -> float:
        return self.solid.volume * 1e-9

    @cached_property
    def mass_properties(self) -> MassProperties:
        """Uniform density over the solid (trimesh's mass properties of the closed mesh)."""
        mp = self.solid.to_trimesh().mass_properties
        vol = float(mp["volume"])
        com = np.asarray(mp["center_mass"], float) * 1e-3
        # trimesh: inertia for density 1 in mm^5 -> scale to this part's mass in kg m^2
        inertia = np.asarray(mp["inertia"], float) * (self.mass_kg / vol) * 1e-6
        return MassProperties(self.mass_kg, com, inertia)

    @cached_property
    def centroid_m(self) -> np.ndarray:
        return self.mass_properties.com_m


@dataclass(frozen=True, eq=False)
class FishAssembly:
    """The generated fish: parts, the tail, and the buoyancy balance (SI unless named mm)."""

    params: FishAssemblyParams
    tail: Actuator
    parts: tuple[FishPart, ...]
    tail_transform: np.ndarray  # 4x4, tail frame (mm) -> fish frame (mm)

    def part(self, name: str) -> FishPart:
        for p in self.parts:
            if p.name == name:
                return p
        raise KeyError(name)

    @cached_property
    def tail_mass_properties(self) -> MassProperties:
        """Tail parts (rubber at the bubble-mix density) plus the sea water priming its chambers
        (4.5: the chambers are filled from the surrounding water)."""
        items = []
        for p in self.tail.parts:
            rho = self.rubber_density if p.role == "soft-body" else _density(p.material)
            items.append(_solid_mass(p.solid.transform(self.tail_transform), rho))
        for c in self.tail.chambers:
            items.append(_solid_mass(c.solid.transform(self.tail_transform), SEA_WATER_KG_M3))
        return MassProperties.combine(items)

    @cached_property
    def rubber_density(self) -> float:
        """Density of the tail body rubber: the tail's own mix (its ``bubble_mass_ratio``)."""
        return self.tail.params.body_density_kg_m3

    @cached_property
    def tail_volume_m3(self) -> float:
        """Water the tail displaces: its parts and its (water-filled) chambers."""
        return self.tail.envelope.volume * 1e-9

    @cached_property
    def tail_centroid_m(self) -> np.ndarray:
        env = Solid.union_all([self.tail.envelope]).transform(self.tail_transform)
        return FishPart("tail-envelope", env, "", 1.0, True).centroid_m

    @cached_property
    def mass_properties(self) -> MassProperties:
        return MassProperties.combine(
            [p.mass_properties for p in self.parts] + [self.tail_mass_properties]
        )

    @property
    def mass_kg(self) -> float:
        return self.mass_properties.mass_kg

    @cached_property
    def displaced_volume_m3(self) -> float:
        """Every part displaces water: the interior parts fill the sealed shells (the foam and
        the oil take what the components leave), the tail's chambers are water-filled."""
        return sum(p.volume_m3 for p in self.parts) + self.tail_volume_m3

    @cached_property
    def centre_of_buoyancy_m(self) -> np.ndarray:
        moment = sum(p.volume_m3 * p.centroid_m for p in self.parts)
        moment = moment + self.tail_volume_m3 * self.tail_centroid_m
        return moment / self.displaced_volume_m3

    @property
    def net_buoyancy_n(self) -> float:
        """Buoyancy minus weight at g = 9.81 (0 for a neutral fish)."""
        return (SEA_WATER_KG_M3 * self.displaced_volume_m3 - self.mass_kg) * 9.81

    @property
    def metacentric_height_m(self) -> float:
        """CoB above CoM (z): positive is statically stable in roll and pitch."""
        return float(self.centre_of_buoyancy_m[2] - self.mass_properties.com_m[2])

    def assembly_solids(self) -> list[tuple[str, Solid]]:
        """Every exterior part and the tail's parts in the fish frame, each checked (the
        assembly STL is their meshes side by side: touching parts are not fused)."""
        out = [(p.name, p.solid) for p in self.parts if p.exterior]
        out += [(f"tail-{p.name}", p.solid.transform(self.tail_transform)) for p in self.tail.parts]
        for name, solid in out:
            solid.check(name)
        return out

    def assembly_mesh(self):
        """One trimesh of :meth:`assembly_solids` (several closed shells)."""
        import trimesh

        return trimesh.util.concatenate([s.to_trimesh() for _, s in self.assembly_solids()])

    @cached_property
    def dimensions_mm(self) -> dict[str, float]:
        boxes = [p.solid.bounds for p in self.parts if p.exterior]
        boxes.append(_transformed_bounds(self.tail.bounds, self.tail_transform))
        b = np.array(boxes)
        ext = b[:, 1].max(axis=0) - b[:, 0].min(axis=0)
        return {"length": float(ext[0]), "width": float(ext[1]), "height": float(ext[2])}

    def summary(self) -> dict[str, Any]:
        rows = [
            {
                "name": p.name,
                "material": p.material,
                "exterior": p.exterior,
                "volume_ml": mm3_to_ml(p.solid.volume),
                "mass_g": p.mass_kg * 1e3,
                "centroid_mm": (p.centroid_m * 1e3).tolist(),
            }
            for p in self.parts
        ]
        tail, tp = self.tail_mass_properties, self.tail.params
        rows.append(
            {
                "name": "tail",
                "material": f"{tp.body_material} + {tp.filler_material}",
                "exterior": True,
                "volume_ml": self.tail_volume_m3 * 1e6,
                "mass_g": tail.mass_kg * 1e3,
                "centroid_mm": (tail.com_m * 1e3).tolist(),
            }
        )
        mp = self.mass_properties
        return {
            "dimensions_mm": self.dimensions_mm,
            "mass_kg": mp.mass_kg,
            "displaced_volume_ml": self.displaced_volume_m3 * 1e6,
            "net_buoyancy_n": self.net_buoyancy_n,
            "centre_of_mass_mm": (mp.com_m * 1e3).tolist(),
            "centre_of_buoyancy_mm": (self.centre_of_buoyancy_m * 1e3).tolist(),
            "metacentric_height_mm": self.metacentric_height_m * 1e3,
            "tail_rubber_density_kg_m3": self.rubber_density,
            "tail_bubble_mass_ratio": self.tail.params.bubble_mass_ratio,
            "parts": rows,
            "params": self.params.to_dict(),
        }

    def check(self) -> list[str]:
        """Problems found: parts not closed manifolds, or exterior parts overlapping."""
        problems = []
        for p in self.parts:
            try:
                p.solid.check(p.name)
            except Exception as exc:  # GeometryError
                problems.append(str(exc))
        return problems


def _density(material: str) -> float:
    from fabkit.materials import get_material

    return get_material(material).density_kg_m3


def _solid_mass(solid: Solid, density: float) -> MassProperties:
    return FishPart("", solid, "", density * solid.volume * 1e-9, True).mass_properties


def _transformed_bounds(bounds: np.ndarray, mat: np.ndarray) -> np.ndarray:
    corners = np.array(
        [[x, y, z, 1.0] for x in bounds[:, 0] for y in bounds[:, 1] for z in bounds[:, 2]]
    )
    pts = (mat @ corners.T).T[:, :3]
    return np.array([pts.min(axis=0), pts.max(axis=0)])


def tail_params_for(
    params: FishAssemblyParams, tail: FishTailParams | None = None
) -> FishTailParams:
    """The tail's parameters with the glass-bubble ratio that gives ``params.tail_density``
    (:func:`fabkit.actuators.fish_tail.mass_ratio_for_density`, the inverse of the mix law)."""
    from fabkit.materials import get_material

    t = tail if tail is not None else FishTailParams()
    if params.tail_density == 0:
        return t
    rubber = get_material(t.body_material).density_kg_m3
    filler = get_material(t.filler_material).density_kg_m3
    ratio = mass_ratio_for_density(params.tail_density, rubber, filler)
    return t.replace(bubble_mass_ratio=ratio)


def naca_section(chord: float, ratio: float, points: int = AIRFOIL_POINTS) -> np.ndarray:
    """Counter-clockwise (x, z) outline of a NACA 00xx section, leading edge at x = 0, with the
    closed-trailing-edge thickness law (last coefficient -0.1036)."""
    beta = np.linspace(0.0, np.pi, points)
    x = (1 - np.cos(beta)) / 2  # cosine spacing
    t = (
        5
        * ratio
        * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    )
    upper = np.column_stack([x, t])[::-1]  # trailing edge -> leading edge
    lower = np.column_stack([x, -t])[1:-1]  # leading edge -> trailing edge (no duplicates)
    pts = np.vstack([upper, lower]) * chord
    return pts[::-1] if _area(pts) < 0 else pts


def _area(pts: np.ndarray) -> float:
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _tapered(p: FishAssemblyParams, inset: float, segments: int) -> Solid:
    """The hull body (inset by ``inset`` on every side) from x = inset to hull_length."""
    r = max(p.hull_corner_radius - inset, 0.5)
    rear = Solid.rounded_rect_profile(
        p.hull_rear_width - 2 * inset, p.hull_rear_height - 2 * inset, r, segments
    )
    front = Solid.rounded_rect_profile(
        p.hull_front_width - 2 * inset, p.hull_front_height - 2 * inset, r, segments
    )
    x1 = p.hull_length if inset == 0 else p.hull_length + GAP_MM
    return Solid.hull_of(
        [
            Solid.extrude(rear, SLAB_MM, axis="x", offset=inset),
            Solid.extrude(front, SLAB_MM, axis="x", offset=x1 - SLAB_MM),
        ]
    )


def _hull_half(p: FishAssemblyParams, x: float) -> tuple[float, float]:
    t = float(np.clip(x / p.hull_length, 0.0, 1.0))
    w = p.hull_rear_width + t * (p.hull_front_width - p.hull_rear_width)
    h = p.hull_rear_height + t * (p.hull_front_height - p.hull_rear_height)
    return w / 2, h / 2


def build(
    params: FishAssemblyParams | None = None,
    tail: FishTailParams | None = None,
    *,
    segments: int = DEFAULT_SEGMENTS,
) -> FishAssembly:
    """Generate SoFi around the tail: parts, neutral-buoyancy ballast and trim (module doc)."""
    p = params if params is not None else FishAssemblyParams()
    tail_actuator = build_tail(tail_params_for(p, tail), segments=segments)
    rot = np.diag([-1.0, -1.0, 1.0, 1.0])  # 180 deg about z: the tail points aft
    L, s = p.hull_length, p.shell

    hull_outer = _tapered(p, 0.0, segments)
    hull_inner = _tapered(p, s, segments)
    hull = hull_outer - hull_inner
    hw1, hh1 = p.hull_front_width / 2, p.hull_front_height / 2
    nose = (
        Solid.sphere(1.0, segments=segments).scale((p.head_length, hw1, hh1)).translate((L, 0, 0))
    )
    keep = Solid.box_between(
        (L + GAP_MM, -hw1 - 1, -hh1 - 1), (L + p.head_length + 1, hw1 + 1, hh1 + 1)
    )
    head_outer = nose & keep
    head_inner = Solid.sphere(1.0, segments=segments).scale(
        (p.head_length - s, hw1 - s, hh1 - s)
    ).translate((L, 0, 0)) & Solid.box_between(
        (L + GAP_MM + s, -hw1, -hh1), (L + p.head_length, hw1, hh1)
    )
    head = head_outer - head_inner

    # dorsal fin: a swept triangle rising from inside the hull, the hull cut away
    x0 = L / 2 - p.dorsal_base / 2
    top = hh1 + p.dorsal_height
    outline = np.array([[x0, 0.0], [x0 + p.dorsal_base, 0.0], [x0 + 0.35 * p.dorsal_base, top]])
    # extrude along y: profile (u, v) = (z, x); reverse to stay counter-clockwise
    dorsal = (
        Solid.extrude(outline[::-1, ::-1], p.dorsal_thickness, axis="y").translate(
            (0.0, -p.dorsal_thickness / 2, 0.0)
        )
        - hull_outer
    )

    sec = naca_section(p.dive_plane_chord, p.dive_plane_thickness_ratio)
    sec = sec - np.array([p.dive_plane_chord / 4, 0.0])  # quarter chord on the servo axis
    sec = sec * np.array([-1.0, 1.0]) + np.array([p.dive_plane_x, 0.0])  # leading edge forward
    sec = sec[::-1]
    root = 0.0
    planes = []
    for name, sign in (("dive-plane-port", 1.0), ("dive-plane-starboard", -1.0)):
        span = p.dive_plane_tip - root
        plane = Solid.extrude(sec[:, ::-1][::-1], span, axis="y", offset=root)
        if sign < 0:
            plane = plane.mirror((0, 1, 0))
        planes.append((name, plane - hull_outer))

    # interior components (fish frame, mm)
    pump = Solid.cylinder(p.pump_diameter / 2, p.pump_length, axis="x", base=(s + 1.0, 0, 0))
    x_m = s + 1.0 + p.pump_length + GAP_MM
    motor = Solid.cylinder(p.motor_diameter / 2, p.motor_length, axis="x", base=(x_m, 0, 0))
    bx, by, bz = p.battery_length, p.battery_width, p.battery_height
    z_bat = -p.motor_diameter / 2 - GAP_MM - bz / 2
    battery = Solid.box((bx, by, bz), (x_m + p.motor_length / 2, 0.0, z_bat))
    z_bcu = max(p.pump_diameter, p.motor_diameter) / 2 + GAP_MM + p.bcu_diameter / 2
    # the BCU sits symmetric about the centre of buoyancy (4.6); interior parts do not move it
    # (the foam fills what they leave), so it is the centroid of the outer envelope
    envelope = [hull_outer, head_outer, dorsal, *(pl for _, pl in planes)]
    tail_env = tail_actuator.envelope.transform(rot)
    vols = np.array([e.volume for e in [*envelope, tail_env]])
    cents = np.array([FishPart("", e, "", 1.0, True).centroid_m for e in [*envelope, tail_env]])
    x_c = float(vols @ cents[:, 0] / vols.sum()) * 1e3
    bcus = [
        Solid.cylinder(
            p.bcu_diameter / 2,
            p.bcu_length,
            axis="x",
            base=(x_c + k * p.bcu_spacing / 2 - p.bcu_length / 2, 0.0, z_bcu),
        )
        for k in (-1.0, 1.0)
    ]
    servo_size = (23.0, 12.0, 24.0)  # micro servo case (x, y, z)
    # inboard of the rounded corners: SERVO_CLEARANCE_MM from the side wall
    y_servo = _hull_half(p, p.dive_plane_x)[0] - s - SERVO_CLEARANCE_MM - servo_size[1] / 2
    servos = [Solid.box(servo_size, (p.dive_plane_x, k * y_servo, 0.0)) for k in (1.0, -1.0)]
    electronics = Solid.box(
        (0.45 * p.head_length, 0.8 * hw1, 0.8 * hh1), (L + 0.3 * p.head_length, 0.0, 0.0)
    )
    interior = [pump, motor, battery, *bcus, *servos]
    named = zip(
        ("gear-pump", "motor", "battery", "bcu-aft", "bcu-fore", "servo-port", "servo-starboard"),
        interior,
        strict=True,
    )
    for name, solid in named:
        outside = (solid - hull_inner).volume
        if outside > OUTSIDE_TOL_MM3:
            raise ValidationError(
                f"fish: the {name} sticks {outside:.0f} mm^3 out of the hull's inside; enlarge "
                "the hull or shrink the part",
                parameter="fish.hull_length",
                value=p.hull_length,
            )
    foam = hull_inner.cut_all(interior)
    oil = head_inner - electronics

    rho_shell = _density(p.shell_material)
    parts = [
        FishPart("head", head, p.shell_material, rho_shell * head.volume * 1e-9, True),
        FishPart("hull", hull, p.shell_material, rho_shell * hull.volume * 1e-9, True),
        FishPart("dorsal-fin", dorsal, p.shell_material, rho_shell * dorsal.volume * 1e-9, True),
        *[
            FishPart(n, pl, p.shell_material, rho_shell * pl.volume * 1e-9, True)
            for n, pl in planes
        ],
        FishPart("gear-pump", pump, "component", p.pump_mass * 1e-3, False),
        FishPart("motor", motor, "component", p.motor_mass * 1e-3, False),
        FishPart("battery", battery, "component", p.battery_mass * 1e-3, False),
        FishPart("bcu-aft", bcus[0], "component", p.bcu_mass * 1e-3, False),
        FishPart("bcu-fore", bcus[1], "component", p.bcu_mass * 1e-3, False),
        FishPart("servo-port", servos[0], "component", p.servo_mass * 1e-3, False),
        FishPart("servo-starboard", servos[1], "component", p.servo_mass * 1e-3, False),
        FishPart("electronics", electronics, "component", p.electronics_mass * 1e-3, False),
        FishPart("oil", oil, "mineral-oil", OIL_KG_M3 * oil.volume * 1e-9, False),
        FishPart("foam", foam, "urethane-foam", FOAM_KG_M3 * foam.volume * 1e-9, False),
    ]
    partial = FishAssembly(p, tail_actuator, tuple(parts), rot)
    ballast = _ballast(p, partial)
    return FishAssembly(p, tail_actuator, (*parts, ballast), rot)


def _ballast(p: FishAssemblyParams, fish: FishAssembly) -> FishPart:
    """The magnetic weight that makes ``fish`` neutral and trimmed (module docstring)."""
    rho = SEA_WATER_KG_M3
    m_r, v_r = fish.mass_kg, fish.displaced_volume_m3
    v_b = (rho * v_r - m_r) / (BALLAST_KG_M3 - rho)
    if v_b <= 0:
        raise ValidationError(
            f"fish: without ballast the fish weighs {m_r * 1e3:.0f} g but displaces only "
            f"{rho * v_r * 1e3:.0f} g of sea water; it would sink",
            parameter="fish.hull_length",
            value=p.hull_length,
            hint="enlarge the hull or lighten the components",
        )
    m_b = BALLAST_KG_M3 * v_b
    x_r = fish.mass_properties.com_m[0]
    c_r = fish.centre_of_buoyancy_m[0]
    x_b = (rho * v_r * c_r - m_r * x_r) / (m_b - rho * v_b)  # m
    lo, hi = 0.0, p.hull_length * 1e-3
    if not lo <= x_b <= hi:
        raise ValidationError(
            f"fish: trimming needs the ballast at x = {x_b * 1e3:.0f} mm, outside the hull "
            f"(0..{p.hull_length:g} mm)",
            parameter="fish.hull_length",
            value=p.hull_length,
        )
    f = p.ballast_footprint
    t = v_b * 1e9 / (f * f)
    x_mm = x_b * 1e3
    z_top = -_hull_half(p, x_mm + f / 2)[1] - GAP_MM
    solid = Solid.box((f, f, t), (x_mm, 0.0, z_top - t / 2))
    return FishPart("ballast", solid, "ndfeb", m_b, True)


def mix_for_density(target_kg_m3: float, tail: FishTailParams | None = None) -> dict[str, float]:
    """Rubber : bubble mass ratio for ``target_kg_m3`` and the density it gives back."""
    from fabkit.materials import get_material

    t = tail if tail is not None else FishTailParams()
    rubber = get_material(t.body_material).density_kg_m3
    filler = get_material(t.filler_material).density_kg_m3
    ratio = mass_ratio_for_density(target_kg_m3, rubber, filler)
    return {"mass_ratio": ratio, "density_kg_m3": mixed_density(rubber, filler, ratio)}
