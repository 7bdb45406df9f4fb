"""Trapped air (molds/trapped_air.py): the bubbles a pour seals off under its mold's ceilings,
and the trapped-air check of every mold set."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.actuators import get_morphology
from fabkit.errors import ValidationError
from fabkit.molds.export import make_mold_set
from fabkit.molds.trapped_air import MIN_POCKET_MM3, VOXEL_MM, air_pockets, rasterize
from fabkit.molds.verify import MoldCheckError, check_trapped_air, verify
from fabkit.solid import Solid

H = VOXEL_MM


def _basin_with_dome(dome_height: float = 3.0) -> Solid:
    """A 20 x 20 x 5 mm basin filled through a 4 x 4 mm chimney in one corner, with a 6 x 6 mm
    dome rising ``dome_height`` into the ceiling elsewhere: the dome holds its air."""
    basin = Solid.box_between((0, 0, 0), (20, 20, 5))
    chimney = Solid.box_between((0, 0, 4), (4, 4, 15))
    dome = Solid.box_between((10, 10, 4), (16, 16, 5 + dome_height))
    return basin + chimney + dome


def test_a_dome_in_the_ceiling_holds_exactly_its_own_air():
    (pocket,) = air_pockets(_basin_with_dome())
    assert pocket.volume_mm3 == pytest.approx(6 * 6 * 3)  # the grid is aligned with the dome
    assert pocket.height_mm == pytest.approx(3.0)
    x, y, z = pocket.top_mm
    assert 10 < x < 16 and 10 < y < 16 and 8 - H / 2 <= z < 8  # a cell centre under its top


def test_the_same_region_upside_down_or_without_its_dome_traps_nothing():
    assert air_pockets(_basin_with_dome().mirror((0, 0, 1))) == []
    basin = Solid.box_between((0, 0, 0), (20, 20, 5)) + Solid.box_between((0, 0, 4), (4, 4, 15))
    assert air_pockets(basin) == []


def test_a_dome_joined_sideways_to_the_chimney_lets_its_air_out():
    """A flat ceiling is no trap when it runs sideways into the way up: a 1 mm duct from the
    dome's top to the chimney vents it."""
    vent = Solid.box_between((1, 10, 7), (11, 11, 8)) + Solid.box_between((1, 2, 7), (2, 11, 8))
    assert air_pockets(_basin_with_dome() + vent) == []


def test_a_comb_with_short_teeth_traps_air_in_each_short_tooth():
    """A core laid out wrong: teeth rising from a spine at the bottom, only the tallest
    reaching the fill line. Each shorter tooth is a dome; its air is its whole volume above the
    spine."""
    spine = Solid.box_between((0, 0, 0), (40, 6, 2))
    heights = (10.0, 7.0, 5.0, 3.5)
    teeth = [
        Solid.box_between((2 + 10 * i, 0, 1), (6 + 10 * i, 6, 2 + h)) for i, h in enumerate(heights)
    ]
    pockets = air_pockets(Solid.union_all([spine, *teeth]))
    expected = sorted((4 * 6 * h for h in heights[1:]), reverse=True)
    assert [p.volume_mm3 for p in pockets] == pytest.approx(expected)


def test_tiny_pockets_are_grid_noise_and_not_reported():
    shallow = _basin_with_dome(dome_height=H)  # one layer: 144 voxels of 0.125 mm^3 = 18 mm^3
    (pocket,) = air_pockets(shallow)
    assert pocket.volume_mm3 == pytest.approx(18.0)
    assert air_pockets(shallow, min_volume_mm3=20.0) == []
    # a 1 x 0.5 x 0.5 mm dimple: two voxels, under the default MIN_POCKET_MM3
    basin = Solid.box_between((0, 0, 0), (20, 20, 5)) + Solid.box_between((0, 0, 4), (4, 4, 15))
    dimple = basin + Solid.box_between((10, 10, 4), (11, 10.5, 5.5))
    assert air_pockets(dimple) == []
    (tiny,) = air_pockets(dimple, min_volume_mm3=0.0)
    assert tiny.volume_mm3 == pytest.approx(2 * H**3)
    assert tiny.volume_mm3 < MIN_POCKET_MM3


_points = st.lists(st.tuples(*(st.floats(-8.0, 8.0) for _ in range(3))), min_size=8, max_size=16)


@settings(max_examples=25, deadline=None)
@given(points=_points)
def test_a_convex_region_traps_nothing_and_voxelizes_to_its_volume(points):
    """Every horizontal section of a convex region is one convex patch inside the one above it
    or joined to it: no dome. The voxel count matches the volume to within half a voxel layer
    of the surface."""
    pts = np.asarray(points, float)
    if np.linalg.matrix_rank(pts - pts.mean(axis=0)) < 3:
        return
    hull = Solid.hull_of([Solid.box((0.01, 0.01, 0.01), center=tuple(p)) for p in pts])
    if hull.volume < 1.0:
        return
    assert air_pockets(hull) == []
    grid, _ = rasterize(hull, H)
    assert grid.sum() * H**3 == pytest.approx(hull.volume, abs=hull.surface_area * H / 2 + 1.0)


@settings(max_examples=15, deadline=None)
@given(
    size=st.tuples(st.floats(2.0, 8.0), st.floats(2.0, 8.0), st.floats(1.5, 5.0)),
    shift=st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)),
)
def test_a_dome_holds_its_volume_wherever_it_lies(size, shift):
    """A box dome of any size, anywhere in the grid, holds its volume within one voxel shell."""
    a, b, c = size
    basin = Solid.box_between((-12, -12, -4), (12, 12, 0))
    chimney = Solid.box_between((-12, -12, -1), (-8, -8, 10))
    dome = Solid.box_between((0, 0, -1), (a, b, c))
    region = (basin + chimney + dome).translate(shift)
    (pocket,) = air_pockets(region)
    shell = 2 * (a * b + b * c + a * c) * H
    assert pocket.volume_mm3 == pytest.approx(a * b * c, abs=shell)


@settings(max_examples=12, deadline=None)
@given(radius=st.floats(1.5, 6.0), wall=st.floats(0.15, 1.4))  # a bore of 0.1 mm at least
def test_a_thin_horizontal_ring_traps_nothing(radius, wall):
    """Wax around a rod lying along x (the fuzzed fish tail's 0.61 mm plug rings): the air
    leaves up both sides. Walls under a voxel break into cells touching only at corners (air
    may step diagonally) or nowhere (the part is looked at again finer, to a quarter voxel)."""
    ring = Solid.cylinder(radius, 11.0, axis="x", segments=64) - Solid.cylinder(
        radius - wall, 12.0, base=(-0.5, 0, 0), axis="x", segments=64
    )
    assert air_pockets(ring) == []


def test_rasterize_names_a_bad_pitch():
    with pytest.raises(ValidationError, match="pitch"):
        rasterize(Solid.box((1, 1, 1)), 0.0)


@pytest.fixture(scope="module")
def pleated():
    m = get_morphology("pleated")
    return make_mold_set(m.build(m.params_class()), "lost-wax", segments=32)


def test_default_designs_trap_no_air(pleated):
    check = pleated.report.check("trapped-air")
    assert check.passed and check.value == 0.0 and "no pour traps" in check.message
    assert "details" not in check.to_dict()


def test_a_pour_with_a_dome_fails_the_check_and_the_report_says_where(pleated):
    pours = tuple(
        replace(p, solid=_basin_with_dome()) if p.name == "constraint-layer" else p
        for p in pleated.pours
    )
    ms = replace(pleated, pours=pours)
    check = check_trapped_air(ms)
    assert not check.passed and check.part is None  # a pour, not a part
    assert check.value == pytest.approx(108.0)
    assert "108.0 mm^3 in constraint-layer" in check.message
    (bubble,) = check.to_dict()["details"]  # for machines: where each bubble is
    assert bubble["pour"] == "constraint-layer" and bubble["volume_mm3"] == pytest.approx(108.0)
    assert 10 < bubble["top_mm"][0] < 16 and bubble["height_mm"] == pytest.approx(3.0)
    report = verify(ms)
    with pytest.raises(MoldCheckError) as err:
        report.raise_for_failures("pleated")
    assert "bubble" in str(err.value.hint)


@given(
    w=st.floats(6.0, 30.0),
    d=st.floats(6.0, 30.0),
    z=st.floats(3.0, 15.0),
    tilt=st.floats(0.0, 30.0),
)
@settings(max_examples=25, deadline=None)
def test_a_sheet_in_the_pour_is_a_level_ceiling_unless_it_slopes(w, d, z, tilt):
    """A plate inside a box of rubber, clear of the walls: joined sideways to the top, the
    voxel analysis traps nothing under it, but while it lies level (within 5 deg) its underside
    is a ceiling a film of air can stay under, of the plate's area; tilted more, none. The box's
    floor and its free top are never ceilings."""
    from fabkit.molds.trapped_air import LEVEL_CEILING_DEG, level_ceilings

    box = Solid.box_between((-20.0, -20.0, 0.0), (20.0, 20.0, 20.0))
    plate = Solid.box_between((-w / 2, -d / 2, -0.25), (w / 2, d / 2, 0.25))
    plate = plate.rotate((tilt, 0.0, 0.0)).translate((0.0, 0.0, z))
    region = box - plate
    found = level_ceilings(region)
    if tilt <= LEVEL_CEILING_DEG - 0.01:
        assert len(found) == 1
        assert found[0].area_mm2 == pytest.approx(w * d, rel=1e-6)
        assert found[0].height_mm == pytest.approx(z - 0.25 * np.cos(np.radians(tilt)), abs=0.3)
        assert plate.manifold.winding_number([found[0].probe_mm])[0] != 0  # the plate is above
    elif tilt > LEVEL_CEILING_DEG + 0.01:
        assert found == []
    assert level_ceilings(box) == []


def test_the_reports_name_what_the_air_stays_under():
    """The ribbed film's underside in its layer's pour, the fish tail's head constraint (the
    largest of its ceilings: the wax sections' undersides are the others); the pleated gripper
    poured chambers down has none. The build sheet's notes carry them."""
    from fabkit.molds.buildsheet import make_build_sheet

    for name, process, part in (
        ("ribbed", "lamination", "constraint-film"),
        ("fish_tail", "lost-wax", "head-constraint"),
    ):
        m = get_morphology(name)
        ms = make_mold_set(m.build(m.params_class()), process)
        (w,) = [w for w in ms.report.warnings if w["code"] == "ceiling"]
        assert w["part"] == part and f"under the {part}" in w["message"]
        assert w["message"] in make_build_sheet(ms).notes
    m = get_morphology("pleated")
    ms = make_mold_set(m.build(m.params_class()), "lost-wax")
    assert not [w for w in ms.report.warnings if w["code"] == "ceiling"]
