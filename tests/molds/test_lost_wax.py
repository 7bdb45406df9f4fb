"""Lost-wax mold set of the default pleated gripper (thesis Process 3.3, Fig. 3-11)."""

from __future__ import annotations

import numpy as np
import pytest

from fabkit.actuators import get_morphology
from fabkit.errors import ValidationError
from fabkit.materials import get_material
from fabkit.molds import REGISTRY, Process, check_morphology, get_process, processes_for
from fabkit.molds.export import make_mold_set
from fabkit.molds.verify import CHECK_NAMES


@pytest.fixture(scope="module")
def pleated():
    m = get_morphology("pleated")
    return m.build(m.params_class())


@pytest.fixture(scope="module")
def mold_set(pleated):
    return make_mold_set(pleated, "lost-wax")


def test_default_gripper_passes_every_check(mold_set):
    report = mold_set.report
    assert [c.name for c in report.checks] == list(CHECK_NAMES)
    assert report.passed, [c.message for c in report.failures]
    assert set(report.to_dict()["checks"]) == set(CHECK_NAMES)


def test_parts_roles_and_materials(mold_set, pleated):
    roles = {p.name: (p.role, p.material) for p in mold_set.parts}
    assert roles["wax-core"] == ("core", "beeswax")
    assert roles["support-rod"] == ("insert", "carbon-fiber-rod")
    assert roles["core-mold-rubber-top"] == ("core-mold", "mold-star-30")
    assert roles["outer-mold-bottom"][0] == roles["outer-mold-top"][0] == "mold"
    assert mold_set.part("wax-core").pull_direction is None
    rod = mold_set.part("support-rod")
    ext = np.sort(rod.solid.extents)
    d = pleated.params.centre_channel_diameter
    assert ext[0] == pytest.approx(d, rel=1e-3)
    seat = mold_set.features.seat_depth
    assert ext[2] == pytest.approx(pleated.params.length + 2 * seat, rel=1e-6)


def test_wax_core_is_chamber_minus_rod(mold_set):
    chamber = mold_set.chambers[0][1]
    rod = mold_set.part("support-rod").assembled
    wax = mold_set.part("wax-core").assembled
    expected = chamber.volume - (chamber & rod).volume
    assert wax.volume == pytest.approx(expected, rel=0.01)
    # one wax piece per pleat, threaded on the rod
    assert len(wax.components()) == mold_set.actuator.params.pleat_count


def test_pours_in_order_with_constraint_layer_on_top(mold_set, pleated):
    pours = sorted(mold_set.pours, key=lambda p: p.order)
    assert [p.order for p in pours] == [1, 2, 3, 4, 5]  # rubber halves, wax, body, layer
    assert [p.name for p in pours[:3]] == [
        "core-mold-rubber-top",
        "core-mold-rubber-bottom",
        "wax-core",
    ]
    body, constraint = pours[3], pours[4]
    assert body.material == pleated.part("pleated-body").material
    assert body.volume_mm3 == pytest.approx(pleated.part("pleated-body").solid.volume, rel=1e-6)
    assert constraint.material == "mold-star-30"
    layer = pleated.part("constraint-layer").solid
    assert constraint.volume_mm3 == pytest.approx(layer.volume, rel=1e-6)
    # step E: the constraint layer lies on top of the first pour in the pour frame
    assert constraint.solid.bounds[0][2] >= body.solid.bounds[1][2] - 1e-6
    assert constraint.solid.bounds[1][2] == pytest.approx(mold_set.cast.bounds[1][2])


def test_wax_mass_uses_beeswax_density(mold_set):
    wax = next(p for p in mold_set.pours if p.material == "beeswax")
    rho = get_material("beeswax").density_kg_m3
    assert wax.mass_g == pytest.approx(wax.volume_mm3 * 1e-9 * rho * 1e3)
    assert wax.volume_mm3 == pytest.approx(mold_set.part("wax-core").volume_mm3)


def test_steps_numbered_with_wax_temperatures(mold_set):
    steps = mold_set.steps
    assert [s.number for s in steps] == list(range(1, len(steps) + 1))
    # Process 3.3 with the optional step 8, step 2 as printing and two pours
    assert len(steps) == 15
    # the core mold is printed and set up before its rubber is mixed (pot life)
    first_mix = next(i for i, s in enumerate(steps) if s.text.startswith("Mix and degas"))
    assert steps[first_mix - 1].text.startswith("Print the core model")
    text = " ".join(s.text for s in steps)
    assert "63 degC" in text and "95 degC" in text


def test_placement_maps_print_frame_to_assembly(mold_set):
    for p in mold_set.parts:
        assert np.allclose(p.solid.bounds[0], 0.0, atol=1e-6)  # laid on the bed origin
        back = p.assembled.transform(np.linalg.inv(p.placement))
        assert back.volume == pytest.approx(p.solid.volume, rel=1e-9)
    cast = mold_set.cast
    design = mold_set.actuator.body.transform(mold_set.cast_placement)
    assert cast.volume == pytest.approx(design.volume, rel=1e-9)


def test_process_mismatch_lists_capable_processes():
    with pytest.raises(ValidationError) as err:
        check_morphology("retractable-pin", "pleated")
    msg = str(err.value)
    assert "cannot make a pleated design" in msg and "lost-wax" in msg
    assert "retractable-pin" not in msg.split("processes that can:")[1]
    assert processes_for("cylindrical") == ["retractable-pin", "lost-wax"]
    with pytest.raises(ValidationError, match="did you mean 'lost-wax'"):
        get_process("lost-wa")


def test_registry_tolerates_missing_modules(pleated):
    ghost = Process("ghost", "-", "no_such_module", ("*",), "missing")
    assert ghost.available is False
    with pytest.raises(ValidationError, match="not implemented"):
        ghost.make(pleated)
    assert REGISTRY["lost-wax"].available
    assert set(REGISTRY) == {"lamination", "retractable-pin", "lost-wax"}


def test_a_layer_between_others_is_made_beforehand():
    """A two-sided design has no top for a second pour: its constraint layer, between the two
    soft sides, is made beforehand and placed as an insert (the whole bidirectional mold set:
    test_lost_wax_designs.py)."""
    from fabkit.molds.lost_wax import _layout, _pour_layers

    def pour_plan(act):
        to_pour = _layout(act).to_pour
        return _pour_layers([(p, p.solid.transform(to_pour)) for p in act.parts])

    m = get_morphology("pleated")
    act = m.build(m.params_class(variant="bidirectional", thickness=45.0), segments=24)
    layers, premade = pour_plan(act)
    assert [p.name for p, _ in premade] == ["constraint-layer"]
    assert [[p.role for p, _ in layer] for layer in layers] == [["soft-body"]]
    one_sided = m.build(m.params_class(), segments=24)
    layers, premade = pour_plan(one_sided)  # chambers down: the constraint layer poured on top
    assert premade == [] and [[p.name for p, _ in layer] for layer in layers][1] == [
        "constraint-layer"
    ]
