"""Property-based tests: valid parameters give checked manifolds; invalid ones fail early."""

import os

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fabkit.actuators import cylindrical, pleated, ribbed
from fabkit.errors import ValidationError
from fabkit.solid import Solid

SETTINGS = settings(
    max_examples=int(os.environ.get("FABKIT_GEOMETRY_EXAMPLES", "12")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


def _try(cls, **kw):
    try:
        return cls(**kw)
    except ValidationError:
        assume(False)


@SETTINGS
@given(
    count=st.integers(1, 16),
    thick=st.floats(0.6, 2.0),
    rib=st.floats(0.8, 3.0),
    clen=st.floats(5.0, 30.0),
    cwid=st.floats(1.0, 4.0),
    fillet=st.floats(0.0, 0.25),
)
def test_ribbed_valid_params_give_clean_geometry(count, thick, rib, clen, cwid, fillet):
    p = _try(
        ribbed.RibbedParams,
        channel_count=count,
        channel_thickness=thick,
        rib_thickness=rib,
        channel_length=clen,
        channel_width=cwid,
        fillet=fillet,
    )
    act = ribbed.build(p, segments=16)
    assert act.check() == []
    assert act.min_wall_mm >= p.min_wall - 1e-3


@SETTINGS
@given(
    d=st.floats(1.0, 4.0),
    off=st.floats(8.0, 14.0),
    cl=st.floats(10.0, 50.0),
    core=st.floats(4.0, 10.0),
)
def test_cylindrical_valid_params_give_clean_geometry(d, off, cl, core):
    p = _try(
        cylindrical.CylindricalParams,
        channel_diameter=d,
        channel_offset=off,
        channel_length=cl,
        core_diameter=core,
    )
    act = cylindrical.build(p, segments=16)
    assert act.check() == []
    assert act.min_wall_mm >= p.min_wall - 1e-3


@SETTINGS
@given(
    n=st.integers(1, 14),
    pt=st.floats(4.0, 9.0),
    gap=st.floats(1.0, 5.0),
    ct=st.floats(1.5, 4.0),
    cw=st.floats(4.0, 14.0),
    variant=st.sampled_from(["unidirectional", "bidirectional"]),
)
def test_pleated_valid_params_give_clean_geometry(n, pt, gap, ct, cw, variant):
    thickness = 25.4 if variant == "unidirectional" else 48.0
    p = _try(
        pleated.PleatedParams,
        pleat_count=n,
        pleat_thickness=pt,
        gap=gap,
        channel_thickness=ct,
        channel_width=cw,
        variant=variant,
        thickness=thickness,
    )
    # 24 segments: at 16 the union that min_wall_mm measures on can leave a zero-width crack
    # along the centre channel (two coincident, differently triangulated cylinder walls), which
    # reads as a wall of 0 mm although every part and chamber checks clean
    act = pleated.build(p, segments=24)
    assert act.check() == []
    assert act.min_wall_mm >= p.min_wall - 1e-3


@settings(max_examples=40, deadline=None)
@given(count=st.integers(14, 500), clen=st.floats(31.0, 300.0))
def test_invalid_params_fail_before_any_geometry(monkeypatch_session, count, clen):
    with pytest.raises(ValidationError) as info:
        ribbed.RibbedParams(channel_count=count, channel_length=clen)
    assert info.value.parameter.startswith("ribbed.")


@pytest.fixture(scope="module")
def monkeypatch_session():
    """Any geometry call during parameter validation is an error."""
    mp = pytest.MonkeyPatch()

    def boom(*args, **kwargs):
        raise AssertionError("geometry was built during validation")

    for name in ("box", "box_between", "cylinder", "extrude"):
        mp.setattr(Solid, name, staticmethod(boom))
    yield mp
    mp.undo()


def test_error_message_names_parameter_value_and_rule():
    with pytest.raises(ValidationError) as info:
        ribbed.RibbedParams(channel_count=100)
    msg = str(info.value)
    assert msg.startswith("ribbed.channel_count = 100:")
    assert "the body is 37.8 mm long" in msg
