"""Mold feature parameters and solids."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fabkit.errors import ValidationError
from fabkit.molds.features import (
    MoldFeatures,
    axis_cylinder,
    clamp_ears,
    footprint,
    key_positions,
    key_solids,
    split_at,
)
from fabkit.solid import Solid


def test_defaults_and_validation():
    f = MoldFeatures()
    assert (f.wall, f.clearance, f.draft_angle) == (3.0, 0.2, 1.0)
    assert f.bed == (250.0, 210.0, 210.0)
    with pytest.raises(ValidationError, match=r"mold\.wall = 0\.1 mm: must be at least 0\.8"):
        MoldFeatures(wall=0.1)
    with pytest.raises(ValidationError, match=r"mold\.ear_length = 3: must leave 0\.8 mm"):
        MoldFeatures(ear_length=3.0)
    assert MoldFeatures.from_mapping({"wall": "4mm"}).wall == 4.0
    # at zero clearance mating printed parts share faces (non-manifold edges, colliding keys)
    with pytest.raises(ValidationError, match=r"mold\.clearance = 0 mm: must be at least 0\.05"):
        MoldFeatures(clearance=0.0)


def test_keys_stay_clear_of_the_cavity():
    f = MoldFeatures()
    cavity = Solid.box_between((0, 0, 0), (60, 20, 10))
    lo, hi = np.array([-f.flange, -f.flange]), np.array([60 + f.flange, 20 + f.flange])
    pos = key_positions(footprint([cavity]), lo, hi, f)
    assert len(pos) == f.key_count
    r = f.key_diameter / 2 + f.clearance
    for x, y in pos:
        dx = max(0 - x, 0, x - 60)
        dy = max(0 - y, 0, y - 20)
        assert math.hypot(dx, dy) >= f.wall + r - 1e-6  # clear of the cavity by a wall
        assert lo[0] + f.wall + r - 1e-6 <= x <= hi[0] - f.wall - r + 1e-6
    keys, sockets = key_solids(pos, 0.0, f)
    assert len(keys.components()) == f.key_count
    above = split_at(keys, 0.0)[1]  # the keys reach a little into their own part
    assert (above - sockets).volume == pytest.approx(0.0, abs=1e-6)  # sockets hold the keys


def test_hanging_keys_mirror_standing_ones():
    f = MoldFeatures()
    pos = [(0.0, 0.0), (20.0, 5.0)]
    up_keys, up_sockets = key_solids(pos, 2.0, f)
    keys, sockets = key_solids(pos, 2.0, f, down=True)
    assert keys.volume == pytest.approx(up_keys.volume, rel=1e-9)
    assert sockets.volume == pytest.approx(up_sockets.volume, rel=1e-9)
    below = split_at(keys, 2.0)[0]  # the part of the keys in the lower half
    assert below.bounds[0][2] == pytest.approx(2.0 - f.key_height)
    assert (below - sockets).volume == pytest.approx(0.0, abs=1e-6)  # sockets hold the keys
    assert (sockets - split_at(sockets, 2.0 + 1e-3 + 1e-9)[0]).volume < 1e-6  # none above


def test_no_room_means_no_keys():
    f = MoldFeatures()
    cavity = Solid.box_between((0, 0, 0), (60, 20, 10))
    assert key_positions(footprint([cavity]), (0, 0), (60, 20), f) == []


def test_split_conserves_volume():
    s = Solid.sphere(5.0)
    lo, hi = split_at(s, 1.0)
    assert lo.volume + hi.volume == pytest.approx(s.volume, rel=1e-9)
    assert lo.bounds[1][2] == pytest.approx(1.0) and hi.bounds[0][2] == pytest.approx(1.0)


@pytest.mark.parametrize("reach", [10.0, 60.0, 100.0])
def test_clamp_ears_stay_within_the_block_less_a_wall(reach):
    """Ears grow two thirds as wide as they reach; a 100 mm reach made them 67 mm wide, past
    the far end's wall on a 60 mm block, where the retractable pin's bottom piece stands."""
    f = MoldFeatures(ear_length=reach)
    lower, upper = clamp_ears((0, 0, 0), (60, 40, 20), 10.0, f)
    for ears in (lower, upper):
        lo, hi = ears.bounds
        assert lo[0] >= f.wall - 1e-9 and hi[0] <= 60 - f.wall + 1e-9
        assert hi[1] == pytest.approx(40 + reach) and lo[1] == pytest.approx(-reach)


def test_a_long_clamp_ear_clears_the_bottom_piece():
    from fabkit.actuators import get_morphology
    from fabkit.molds.export import make_mold_set

    m = get_morphology("cylindrical")
    f = MoldFeatures(ear_length=100.0, bed_x=2000.0, bed_y=2000.0, bed_z=2000.0)
    report = make_mold_set(m.build(m.params_class()), "retractable-pin", f).report
    assert report.passed, [c.message for c in report.failures]


def test_clamp_ears_have_screw_holes():
    f = MoldFeatures()
    lower, upper = clamp_ears((0, 0, 0), (80, 40, 20), 10.0, f)
    assert len(lower.components()) == 4 and len(upper.components()) == 4
    assert lower.bounds[1][2] == pytest.approx(10.0) and upper.bounds[0][2] == pytest.approx(10.0)
    assert [c.genus for c in lower.components()] == [1, 1, 1, 1]  # one hole per ear
    assert clamp_ears((0, 0, 0), (1, 1, 1), 0.5, f.replace(ear_length=0.0))[0].is_empty


@pytest.mark.parametrize("d", [(1, 0, 0), (0, -1, 0), (1, 1, 1)])
def test_axis_cylinder(d):
    c = axis_cylinder(1.0, (1, 2, 3), d, 10.0, segments=64)
    area = 0.5 * 64 * math.sin(2 * math.pi / 64)
    assert c.volume == pytest.approx(area * 10.0, rel=1e-6)
    u = np.asarray(d, float) / np.linalg.norm(d)
    centre = (c.bounds[0] + c.bounds[1]) / 2
    assert np.allclose(centre, np.array([1, 2, 3]) + 5.0 * u, atol=1e-6)
