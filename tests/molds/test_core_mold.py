"""The lost-wax core mold (thesis Process 3.3 steps 1-4, Fig. 3-11 A-B): a rubber mold in two
halves split on the support rods' axes, poured upside down on a plate that locates the core
model, so that the core model and then the wax core with its rod lift out of it."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fabkit.molds.lost_wax_steps as steps
from fabkit.actuators import get_morphology
from fabkit.errors import GeometryError
from fabkit.molds.export import export_mold_set, load_and_check, make_mold_set
from fabkit.molds.lost_wax_steps import BOSS_MM, CORE_STAGE
from fabkit.molds.verify import check_withdrawal
from fabkit.solid import Solid

DESIGNS = ("pleated", "finger", "fish_tail", "cylindrical")


def _lost_wax(name: str, **kw):
    m = get_morphology(name)
    return make_mold_set(m.build(m.params_class(**kw), segments=32), "lost-wax", segments=32)


@pytest.fixture(scope="module")
def sets():
    return {name: _lost_wax(name) for name in DESIGNS}


@pytest.mark.parametrize("name", DESIGNS)
def test_the_core_model_and_both_rubber_halves_lift_out(sets, name):
    """Every core-mold part but the frame has a pull, so the withdrawal check sees the core
    model (it had none, and its rod was locked in the one-piece rubber)."""
    ms = sets[name]
    stage = {p.name: p for p in ms.stage_parts(CORE_STAGE)}
    assert set(stage) == {
        "core-mold-plate",
        "core-mold-rubber-top",
        "core-model",
        "core-mold-rubber-bottom",
        "core-mold-frame",
    }
    pulled = sorted((p for p in stage.values() if p.pull_direction), key=lambda p: p.withdraw_order)
    assert [p.name for p in pulled] == [
        "core-mold-plate",
        "core-mold-rubber-top",
        "core-model",
        "core-mold-rubber-bottom",
    ]
    assert all(p.pull_direction == (0.0, 0.0, 1.0) for p in pulled)
    check = ms.report.check("withdrawal")
    assert check.passed, check.message


def test_a_one_piece_rubber_locks_the_core_model(sets, monkeypatch):
    """Split under the core model instead (one rubber piece around the rods): the withdrawal
    check finds the rubber's top half or the model locked on the rod's tunnels."""
    ms = sets["pleated"]
    wall = ms.features.core_mold_wall  # the rubber space reaches this far under the model
    monkeypatch.setattr(
        steps,
        "_below_the_rods",
        lambda axes, s_lo, s_hi, widest: Solid.box_between(
            s_lo - 1.0, (s_hi[0] + 1.0, s_hi[1] + 1.0, s_lo[2] + wall)
        ),
    )
    import fabkit.molds.lost_wax as lost_wax

    locked = lost_wax.make(ms.actuator, segments=32)
    check = check_withdrawal(locked, locked.assembled_parts())
    assert not check.passed
    assert check.part in ("core-mold-rubber-top", "core-model")
    assert check.value > 10.0  # mm^3 of rubber swept, not round-off


@pytest.mark.parametrize("name", DESIGNS)
def test_the_halves_split_on_the_rods_axes_and_fill_the_rubber_space(sets, name):
    ms = sets[name]
    top = ms.part("core-mold-rubber-top").assembled
    bottom = ms.part("core-mold-rubber-bottom").assembled
    model = ms.part("core-model").assembled
    rods = [p.assembled for p in ms.parts if p.name.startswith("support-rod")]
    z = float(bottom.bounds[1][2])
    assert float(top.bounds[0][2]) == pytest.approx(z, abs=1e-9)
    # the rods lie in the core mold as in the core model (thinned by a hair): their axes at z
    radius = max(float(np.sort(r.extents)[1]) / 2 for r in rods)
    assert model.bounds[0][2] < z - 0.5 * radius
    assert (top & bottom).volume == pytest.approx(0.0, abs=1e-6)
    space = Solid.box_between(np.minimum(top.bounds[0], bottom.bounds[0]), top.bounds[1])
    assert top.volume + bottom.volume + (space & model).volume == pytest.approx(
        space.volume, rel=1e-9
    )


def test_the_rod_grooves_are_half_in_each_half(sets):
    """The rubber around the rod beyond the cores is cut through the rod's axis: the two
    halves hold equal shares of a ring around the rod's end."""
    ms = sets["pleated"]
    model = ms.part("core-model").assembled
    top = ms.part("core-mold-rubber-top").assembled
    bottom = ms.part("core-mold-rubber-bottom").assembled
    lo, hi = model.bounds
    z = float(bottom.bounds[1][2])
    # a slab across the model's first 2 mm: only the rod passes there (before the cores)
    slab = Solid.box_between((lo[0], lo[1] - 3.0, z - 3.0), (lo[0] + 2.0, hi[1] + 3.0, z + 3.0))
    assert (slab & model).volume > 0
    assert (slab & top).volume == pytest.approx((slab & bottom).volume, rel=1e-3)


@pytest.mark.parametrize("name", ["pleated", "fish_tail"])
def test_the_plate_locates_the_core_model_and_the_frame(sets, name):
    """The model's bosses sit in the plate's recesses and the frame in its rim, with the
    printer clearance: a shift of twice the clearance collides, one of half does not."""
    ms = sets[name]
    c = ms.features.clearance
    plate = ms.part("core-mold-plate").assembled
    model = ms.part("core-model").assembled
    frame = ms.part("core-mold-frame").assembled
    assert model.bounds[1][2] == pytest.approx(plate.bounds[0][2] + 3.0 + BOSS_MM)  # rim 3 mm
    for part in (model, frame):
        assert (plate & part).volume == pytest.approx(0.0, abs=1e-6)
        for axis in (0, 1):
            shift = np.zeros(3)
            shift[axis] = 2.0 * c
            assert (plate & part.translate(shift)).volume > 1e-3
            assert (plate & part.translate(-shift)).volume > 1e-3
            shift[axis] = 0.5 * c
            assert (plate & part.translate(shift)).volume == pytest.approx(0.0, abs=1e-6)


def test_the_rubber_pours_are_upside_down_and_checked_so(sets, tmp_path):
    """Both rubber halves are poured with the plate at the bottom (``upside_down``); read back
    from the files as written, the pours pass; claiming they were poured the wax's way up,
    the top half lies sealed under the plate."""
    ms = sets["pleated"]
    rubber = {p.name: p for p in ms.pours if p.material == "mold-star-30" and p.stage == CORE_STAGE}
    assert set(rubber) == {"core-mold-rubber-top", "core-mold-rubber-bottom"}
    assert all(p.upside_down for p in rubber.values())
    assert rubber["core-mold-rubber-top"].order < rubber["core-mold-rubber-bottom"].order
    wax = next(p for p in ms.pours if p.name == "wax-core")
    assert set(wax.removed) == {"core-mold-plate", "core-model", "core-mold-frame"}
    export_mold_set(ms, tmp_path)
    again = load_and_check(tmp_path)
    assert again.check("pour-access").passed and again.check("trapped-air").passed
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    for pour in manifest["pours"]:
        if pour["name"] in rubber:
            assert pour["upside_down"] is True
            pour["upside_down"] = False
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    wrong = load_and_check(tmp_path).check("pour-access")
    assert not wrong.passed and "core-mold-rubber-top" in wrong.message


def test_the_steps_pour_each_half_and_take_the_frame_off_for_the_wax(sets):
    ms = sets["pleated"]
    text = " ".join(s.text for s in ms.steps)
    for name in ("core-mold-rubber-top", "core-mold-rubber-bottom"):
        ml = next(p.volume_mm3 for p in ms.pours if p.name == name) / 1000
        assert f"{ml:.1f} ml of Mold Star 30" in text
    assert "far faces down in the plate's recesses" in text
    assert "Spray mold release" in text
    assert "out of the frame" in text and "blind grooves" in text


@pytest.mark.parametrize("name", DESIGNS)
def test_only_a_thin_top_half_gets_the_peeling_caution(sets, name):
    ms = sets[name]
    top = next(p for p in ms.pours if p.name == "core-mold-rubber-top")
    thin = top.solid.extents[2] < steps.THIN_HALF_MM
    assert thin == (name == "cylindrical")  # 1.4 mm over its round cores
    text = " ".join(s.text for s in ms.steps)
    assert ("peel it off the core model" in text) == thin
    if thin:
        assert f"only {top.solid.extents[2]:.1f} mm thick" in text


def test_rods_at_two_heights_are_refused():
    rods = [
        Solid.cylinder(1.0, 50.0, axis="x", base=(0, 0, 5.0)),
        Solid.cylinder(1.0, 50.0, axis="x", base=(0, 10.0, 6.0)),
    ]
    with pytest.raises(GeometryError, match=r"z = 5\.00, 6\.00 mm.*one level"):
        axes = steps._rod_axes(rods)
        steps._below_the_rods(axes, np.array([-5.0, -5, 0]), np.array([55.0, 15, 10]), 3.0)
    tilted = [Solid.cylinder(1.0, 50.0, axis="x").transform(_tilt(0.1))]
    with pytest.raises(GeometryError, match="up and down"):
        steps._rod_axes(tilted)


def _tilt(angle: float) -> np.ndarray:
    mat = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    mat[:3, :3] = [[c, 0, -s], [0, 1, 0], [s, 0, c]]
    return mat


def test_the_widest_level_of_a_lying_cylinder_is_its_axis_and_of_a_box_its_underside():
    from fabkit.molds.lost_wax_steps import MAX_SPLIT_LEVELS, _widest_level

    lying = Solid.cylinder(1.4, 6.0, axis="x", base=(0.0, 0.0, 11.5), segments=48)
    assert _widest_level(lying) == pytest.approx(11.5, abs=1e-6)
    box = Solid.box_between((0.0, 0.0, 2.0), (5.0, 3.0, 7.0))
    assert _widest_level(box) == pytest.approx(2.0, abs=1e-6)
    # a finely faceted core is sliced at MAX_SPLIT_LEVELS heights, still close to its axis
    fine = Solid.cylinder(1.4, 6.0, axis="x", base=(0.0, 0.0, 11.5), segments=2 * MAX_SPLIT_LEVELS)
    assert _widest_level(fine) == pytest.approx(11.5, abs=0.02)
