"""Trays for the cast parts lost wax embeds but does not pour (molds/trays.py): the
bidirectional pleated segment's constraint layer, the cylindrical segment's inner layer and
endplates. Each had no mold at all: the build sheet listed it as made beforehand."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from fabkit.actuators import get_morphology
from fabkit.molds.export import make_mold_set
from fabkit.molds.features import MoldFeatures
from fabkit.molds.trays import TRAY_STAGE, prism_turn, trays_for
from fabkit.solid import Solid, overlap_volume


def _set(name, **kw):
    m = get_morphology(name)
    return make_mold_set(m.build(m.params_class(**kw), segments=32), "lost-wax", segments=32)


@pytest.fixture(scope="module")
def cylindrical():
    return _set("cylindrical")


def test_prism_axis_is_the_shortest_one_a_solid_is_swept_along():
    plate = Solid.box((40.0, 20.0, 3.0), center=(5.0, 1.0, 2.0))
    turn = prism_turn(plate)
    assert plate.transform(turn).extents == pytest.approx([40.0, 20.0, 3.0])  # lies flat
    tube = Solid.cylinder(7.0, 57.0, axis="x", segments=48) - Solid.cylinder(
        3.0, 57.0, axis="x", segments=48
    )
    stood = tube.transform(prism_turn(tube))
    assert stood.extents[2] == pytest.approx(57.0)  # stands on its end: its bore is vertical
    for turn in (prism_turn(plate), prism_turn(tube)):
        rot = turn[:3, :3]
        assert rot @ rot.T == pytest.approx(np.eye(3)) and np.linalg.det(rot) == pytest.approx(1)
    assert prism_turn(Solid.sphere(5.0)) is None
    cone = Solid.cylinder(5.0, 10.0, radius_top=2.0, segments=48)
    assert prism_turn(cone) is None


def test_a_part_that_is_no_prism_gets_no_tray():
    part = SimpleNamespace(name="blob", material="mold-star-15")
    trays = trays_for([(part, Solid.sphere(5.0))], MoldFeatures(), "pla")
    assert trays.untrayed == ("blob",) and not trays.parts and not trays.pours


def test_cylindrical_by_lost_wax_casts_its_inner_layer_and_endplates_in_a_tray(cylindrical):
    ms = cylindrical
    assert ms.report.passed, [c.message for c in ms.report.failures]
    tray = ms.part("premade-tray")
    assert tray.stage == TRAY_STAGE and tray.pull_direction == (0.0, 0.0, -1.0)
    assert len(tray.assembled.components()) == 1  # one printed part
    pours = {p.name: p for p in ms.pours if p.stage == TRAY_STAGE}
    assert set(pours) == {"inner-layer", "endplate-base", "endplate-tip"}
    for name, pour in pours.items():
        part = ms.part(name)  # the embedded part, in the cast
        assert pour.volume_mm3 == pytest.approx(part.volume_mm3, rel=1e-9)
        assert overlap_volume(tray.assembled, pour.solid) < 1e-6
    assert pours["inner-layer"].solid.extents[2] == pytest.approx(57.2)  # the tube stands
    # the tray is verified as its own mold set: every check, named TRAY:CHECK
    tray_checks = [c for c in ms.report.checks if c.name.startswith("premade-tray:")]
    assert len(tray_checks) >= 7 and all(c.passed for c in tray_checks)
    # the tray's pours come first; the parts are then laid in with the cores
    texts = [s.text for s in ms.steps]
    assert texts[0] == "Print the premade-tray."
    inner_ml = pours["inner-layer"].volume_mm3 / 1000.0
    assert f"{inner_ml:.1f} ml into the tray's pocket for the inner-layer" in texts[1]
    close = next(t for t in texts if "Lay the wax core" in t)
    assert "inner-layer" in close and "endplate-base" in close


def test_bidirectional_pleated_constraint_layer_lies_flat_in_its_tray():
    ms = _set("pleated", variant="bidirectional", thickness=33.2)
    assert ms.report.passed, [c.message for c in ms.report.failures]
    (pour,) = [p for p in ms.pours if p.stage == TRAY_STAGE]
    assert pour.name == "constraint-layer" and pour.material == "mold-star-30"
    assert pour.solid.extents[2] == pytest.approx(ms.actuator.params.constraint_thickness)


def test_designs_without_cast_inserts_have_no_tray():
    ms = _set("pleated")
    assert not ms.stage_parts(TRAY_STAGE)
    assert all(p.stage != TRAY_STAGE for p in ms.pours)
