"""The mold checks pass on the default set and each fails on a broken one (the pour checks:
tests/molds/test_openings.py, tests/molds/test_trapped_air.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fabkit.actuators import get_morphology
from fabkit.molds.export import make_mold_set
from fabkit.molds.verify import (
    REMEDIES,
    MoldCheckError,
    check_bed,
    check_closed,
    check_cores,
    check_coverage,
    check_intrusion,
    check_overlap,
    check_withdrawal,
    points_inside,
    points_inside_any,
    verify,
)
from fabkit.solid import Solid


@pytest.fixture(scope="module")
def ms():
    m = get_morphology("pleated")
    return make_mold_set(m.build(m.params_class()), "lost-wax")


def test_closed_fails_on_an_empty_part(ms):
    broken = ms.with_part("wax-core", dataclasses.replace(ms.part("wax-core"), solid=Solid.empty()))
    r = check_closed(broken)
    assert not r.passed and r.part == "wax-core" and "empty" in r.message
    assert check_closed(ms).passed


def test_intrusion_fails_when_a_part_moves_2mm_into_the_cast(ms):
    broken = ms.with_part("outer-mold-top", ms.part("outer-mold-top").moved((0, 2.0, 0)))
    r = check_intrusion(broken, broken.assembled_parts())
    assert not r.passed and r.part == "outer-mold-top"
    assert r.value > r.limit
    with pytest.raises(MoldCheckError, match="no-intrusion failed: outer-mold-top intrudes"):
        verify(broken).raise_for_failures()


def test_parts_overlapping_outside_the_cast_fail_overlap_and_not_intrusion(ms):
    """The intrusion check's one union holds the cast and every part, so it also sees parts
    that overlap only each other; it must then measure each part against the cast."""
    rod = ms.part("support-rod")
    twin = dataclasses.replace(rod, name="support-rod-twin")
    doubled = ms.with_parts((*ms.parts, twin))
    parts = doubled.assembled_parts()
    intrusion = check_intrusion(doubled, parts)
    assert intrusion.passed and intrusion.part is None
    assert intrusion.value == pytest.approx(
        check_intrusion(ms, ms.assembled_parts()).value, abs=1e-6
    )
    overlap = check_overlap(doubled, parts)
    assert not overlap.passed and overlap.part == "support-rod+support-rod-twin"


def test_coverage_fails_without_the_bottom_mold(ms):
    broken = ms.with_parts(tuple(p for p in ms.parts if p.name != "outer-mold-bottom"))
    r = check_coverage(broken, broken.assembled_parts())
    assert not r.passed and r.value < 0.95
    assert check_coverage(ms, ms.assembled_parts()).value >= 0.95


def test_cores_fail_without_the_rod_and_with_a_shifted_core(ms):
    no_rod = ms.with_parts(tuple(p for p in ms.parts if p.name != "support-rod"))
    r = check_cores(no_rod, no_rod.assembled_parts())
    assert not r.passed and r.value > 0.02
    shifted = ms.with_part("wax-core", ms.part("wax-core").moved((2.0, 0, 0)))
    assert not check_cores(shifted, shifted.assembled_parts()).passed


def test_overlap_fails_when_the_bottom_moves_up(ms):
    broken = ms.with_part("outer-mold-bottom", ms.part("outer-mold-bottom").moved((0, 0, 2.0)))
    r = check_overlap(broken, broken.assembled_parts())
    assert not r.passed and "outer-mold-bottom" in r.part


def test_withdrawal_fails_along_a_wrong_direction_or_order(ms):
    wrong = ms.with_part(
        "outer-mold-top",
        dataclasses.replace(ms.part("outer-mold-top"), pull_direction=(0, 0, -1)),
    )
    r = check_withdrawal(wrong, wrong.assembled_parts())
    assert not r.passed and r.part == "outer-mold-top"
    # the rod cannot leave before the wax around it has melted
    early = ms.with_part(
        "support-rod", dataclasses.replace(ms.part("support-rod"), withdraw_order=1)
    )
    early = early.with_part(
        "outer-mold-top", dataclasses.replace(ms.part("outer-mold-top"), withdraw_order=5)
    )
    assert not check_withdrawal(early, early.assembled_parts()).passed


def test_bed_fit_fails_on_a_small_printer(ms):
    small = dataclasses.replace(ms, features=ms.features.replace(bed_x=100.0, bed_y=80.0))
    r = check_bed(small)
    assert not r.passed and r.value > 1.0 and r.part is not None


def test_points_inside_matches_a_box():
    box = Solid.box((2, 2, 2))
    pts = np.array([[0, 0, 0], [0.9, 0.9, 0.9], [1.1, 0, 0], [0, 0, -3]])
    assert points_inside(box, pts).tolist() == [True, True, False, False]


def test_a_check_error_hints_the_remedy_unless_told_the_cause(ms):
    small = dataclasses.replace(ms, features=ms.features.replace(bed_x=100.0, bed_y=80.0))
    report = verify(small)
    assert [c.name for c in report.failures] == ["bed-fit"]
    assert MoldCheckError("m", report, "other").hint == REMEDIES["bed-fit"]
    assert MoldCheckError("m", report, "other", overrides=True).hint == "other"


def test_points_inside_any_is_inside_the_union():
    a = Solid.box((2, 2, 2))
    b = Solid.box((2, 2, 2)).translate((1.5, 0, 0))
    pts = np.random.default_rng(0).uniform(-2, 4, (2000, 3))
    expected = points_inside(a + b, pts)
    assert 0 < expected.sum() < len(pts)
    assert points_inside_any([a, b], pts).tolist() == expected.tolist()
    assert points_inside_any([Solid.empty(), a], pts).tolist() == points_inside(a, pts).tolist()


def test_report_dict_shape(ms):
    d = ms.report.to_dict()
    for entry in d["checks"].values():
        assert {"passed", "value", "limit"} <= set(entry)
    assert any(w["code"] == "draft" for w in d["warnings"])
