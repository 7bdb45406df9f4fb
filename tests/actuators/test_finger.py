"""Pleated finger (thesis 3.6.2): dimensions, invariants, sensor pockets, parameter rules."""

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fabkit.actuators import finger
from fabkit.actuators.base import OVERLAP_TOL_MM3
from fabkit.errors import ValidationError
from fabkit.solid import Solid


@pytest.fixture(scope="module")
def act():
    return finger.build(segments=24)


def test_thesis_dimensions(act):
    """3.6.2.1: 1.8 cm wide by 2.7 cm tall by 10 cm long."""
    dims = act.dimensions_mm
    assert dims["length"] == pytest.approx(100.0, abs=0.01)
    assert dims["width"] == pytest.approx(18.0, abs=0.01)
    assert dims["thickness"] == pytest.approx(27.0, abs=0.01)


def test_check_clean_and_watertight(act):
    assert act.check() == []
    for item in [*act.parts, *act.chambers]:
        mesh = item.solid.to_trimesh()
        mesh.merge_vertices()
        assert mesh.is_watertight and mesh.is_winding_consistent, item.name


def test_chamber_inside_body(act):
    hull = Solid.hull_of(p.solid for p in act.parts)
    (c,) = act.chambers
    assert (c.solid - hull).volume < OVERLAP_TOL_MM3
    assert act.min_wall_mm >= act.params.min_wall - 1e-3


def test_sensor_pockets_are_empty_voids_under_the_film(act):
    p = act.params
    pockets = finger.sensor_pockets(p, 24)
    film = act.part("constraint-film").solid
    for name, pocket in pockets.items():
        for part in act.parts:
            assert (pocket & part.solid).volume < OVERLAP_TOL_MM3, (name, part.name)
        assert (pocket & act.chambers[0].solid).volume < OVERLAP_TOL_MM3
        # enclosed: the pocket is inside the envelope's hull and capped by the film
        assert pocket.bounds[1][2] == pytest.approx(film.bounds[0][2])
        assert any(name in note for note in act.notes)
    # the base layer lost exactly the pockets' volume (plus film, socket) - it is not a chamber
    assert "agonist" in act.chamber_volume_ml and len(act.chambers) == 1
    assert pockets["bend-sensor-pocket"].extents == pytest.approx([60.0, 7.0, 1.0])


def test_fillet_rounds_the_channels():
    sharp = finger.build(finger.FingerParams(fillet=0.0), segments=16).chamber_volume_ml
    round_ = finger.build(finger.FingerParams(fillet=1.2), segments=16).chamber_volume_ml
    assert round_["agonist"] < sharp["agonist"]


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"socket_width": 17.5}, "finger.socket_width"),
        ({"channel_width": 30.0}, "finger.channel_width"),
        ({"bend_pocket_length": 80.0}, "finger.bend_pocket_length"),
        ({"inlet_diameter": 2.5}, "finger.inlet_diameter"),
        ({"pleat_count": 30}, "finger.pleat_count"),
    ],
)
def test_invalid_parameters_name_the_culprit(kw, name):
    with pytest.raises(ValidationError) as info:
        finger.FingerParams(**kw)
    assert info.value.parameter == name


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    n=st.integers(1, 10),
    pt=st.floats(4.0, 8.0),
    gap=st.floats(1.0, 5.0),
    ct=st.floats(1.5, 4.0),
    fillet=st.floats(0.0, 0.5),
)
def test_valid_params_give_clean_geometry(n, pt, gap, ct, fillet):
    try:
        p = finger.FingerParams(
            pleat_count=n, pleat_thickness=pt, gap=gap, channel_thickness=ct, fillet=fillet
        )
    except ValidationError:
        assume(False)
    act = finger.build(p, segments=16)
    assert act.check() == []


def test_a_film_too_thick_for_the_base_layer_names_the_limit():
    """The message gave min_wall alone (``must exceed film + min_wall = 0.8 mm`` beside a 4 mm
    layer); it gives the sum it compares against."""
    with pytest.raises(ValidationError, match=r"base_layer_thickness = 4: .* = 5\.8 mm"):
        finger.FingerParams(film_thickness=5.0)
    finger.FingerParams(film_thickness=1.0)  # 1.0 + 0.8 under 4: allowed
