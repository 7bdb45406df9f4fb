"""Every part and chamber is a checked closed manifold; chambers lie inside the body."""

import numpy as np
import pytest

from fabkit.actuators import REGISTRY
from fabkit.actuators.base import OVERLAP_TOL_MM3
from fabkit.actuators.pleated import PleatedParams
from fabkit.actuators.pleated import build as build_pleated
from fabkit.errors import GeometryError
from fabkit.materials import get_material
from fabkit.solid import Solid

NAMES = list(REGISTRY)


@pytest.mark.parametrize("name", NAMES)
def test_actuator_check_is_clean(default_actuators, name):
    assert default_actuators[name].check() == []


@pytest.mark.parametrize("name", NAMES)
def test_every_solid_is_watertight_and_oriented(default_actuators, name):
    act = default_actuators[name]
    for item in [*act.parts, *act.chambers]:
        mesh = item.solid.to_trimesh()
        mesh.merge_vertices()
        assert mesh.is_watertight, item.name
        assert mesh.is_winding_consistent, item.name
        assert mesh.volume > 0, item.name


@pytest.mark.parametrize("name", NAMES)
def test_parts_do_not_overlap_and_chambers_are_cavities(default_actuators, name):
    act = default_actuators[name]
    parts = act.parts
    for i, a in enumerate(parts):
        for b in parts[i + 1 :]:
            assert (a.solid & b.solid).volume < OVERLAP_TOL_MM3, (a.name, b.name)
    for c in act.chambers:
        for p in parts:
            assert (c.solid & p.solid).volume < OVERLAP_TOL_MM3, (c.name, p.name)


@pytest.mark.parametrize("name", NAMES)
def test_chambers_inside_body_hull(default_actuators, name):
    act = default_actuators[name]
    hull = Solid.hull_of(p.solid for p in act.parts)
    for c in act.chambers:
        assert (c.solid - hull).volume < OVERLAP_TOL_MM3


@pytest.mark.parametrize("name", NAMES)
def test_volume_bookkeeping(default_actuators, name):
    """The envelope is exactly the parts plus the chambers (no overlaps, no double counting)."""
    act = default_actuators[name]
    total = sum(p.solid.volume for p in act.parts) + sum(c.solid.volume for c in act.chambers)
    assert act.envelope.volume == pytest.approx(total, rel=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_min_wall_respects_declared_minimum(default_actuators, name):
    act = default_actuators[name]
    assert act.min_wall_mm >= act.params.min_wall - 1e-4


@pytest.mark.parametrize("name", NAMES)
def test_materials_exist_and_masses_positive(default_actuators, name):
    act = default_actuators[name]
    for row in act.part_summary():
        get_material(row["material"])
        assert row["mass_g"] > 0


def test_bidirectional_chambers_mirror(default_actuators):
    for name in ("ribbed", "cylindrical"):
        vols = default_actuators[name].chamber_volume_ml
        assert vols["agonist"] == pytest.approx(vols["antagonist"], rel=1e-9)
        a, b = (c.solid for c in default_actuators[name].chambers)
        centroid_a = a.bounds.mean(axis=0)
        centroid_b = b.bounds.mean(axis=0)
        direction = np.asarray(default_actuators[name].chambers[0].direction)
        assert np.dot(centroid_a - centroid_b, direction) > 0


def test_bidirectional_pleated_variant():
    act = build_pleated(PleatedParams(variant="bidirectional", thickness=48.0), segments=24)
    assert act.check() == []
    vols = act.chamber_volume_ml
    assert vols["agonist"] == pytest.approx(vols["antagonist"], rel=1e-9)


def test_fillet_reduces_channel_volume():
    from fabkit.actuators.ribbed import RibbedParams
    from fabkit.actuators.ribbed import build as build_ribbed

    sharp = build_ribbed(RibbedParams(fillet=0.0), segments=24).chamber_volume_ml["agonist"]
    round_ = build_ribbed(RibbedParams(fillet=0.4), segments=24).chamber_volume_ml["agonist"]
    assert round_ < sharp
    # sharp slots plus feed channel: n*l*w*t plus the feed channel between slots
    p = RibbedParams(fillet=0.0)
    slots = p.channel_count * p.channel_length * p.channel_width * p.channel_thickness
    feed = (
        p.length - 2 * p.end_wall - p.channel_count * p.channel_thickness
    ) * p.feed_channel_size**2
    assert sharp * 1000 == pytest.approx(slots + feed, rel=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_material_totals_add_up(default_actuators, name):
    act = default_actuators[name]
    totals = act.material_totals()
    assert sum(t["volume_mm3"] for t in totals.values()) == pytest.approx(
        sum(p.solid.volume for p in act.parts)
    )
    assert sum(t["mass_g"] for t in totals.values()) == pytest.approx(act.mass_g)


#: Ribbed designs from fuzz runs: the feed channel's hull-of-spheres fillet kept zero-area
#: triangles along its length, which the slot walls cut into vertex pairs ~1e-7 mm apart; the
#: channel layers and chambers had 6-12 defective edges once stored as float32 (and would not
#: export). Parts and chambers are now kept as an STL stores them (Solid.for_stl), and
#: rounded_box hulls only the spheres' outward octants (the last design, +-15 %, needed that).
RIBBED_FUZZED = (
    dict(rib_thickness=1.8308665227034862, fillet=0.2801772400318035),
    dict(
        channel_length=24.34667359031574,
        feed_channel_size=1.008315601690834,
        constraint_thickness=7.021068519462158,
        fillet=0.2807467855062635,
    ),
    dict(
        width=35.91413352592124,
        thickness=20.331461543829665,
        channel_width=2.788965130854436,
        channel_thickness=1.0677322851400435,
        feed_channel_size=1.132111512137505,
        supply_tube_od=1.633071825992926,
        fillet=0.28423599640602987,
    ),
)


@pytest.mark.parametrize("kw", RIBBED_FUZZED, ids=["rib", "channel", "wide"])
def test_fuzzed_ribbed_designs_are_sound(kw):
    m = REGISTRY["ribbed"]
    act = m.build(m.params_class(**kw))
    assert act.check() == []
    for item in [*act.parts, *act.chambers]:
        assert item.solid.stl_edge_defects() == 0, item.name


def _broken(act, parts=None, chambers=None):
    from dataclasses import replace

    return replace(
        act,
        parts=act.parts if parts is None else tuple(parts),
        chambers=act.chambers if chambers is None else tuple(chambers),
    )


def test_check_reports_each_kind_of_defect(default_actuators):
    """check() is not vacuous: each rule it states is broken once and named in its report."""
    from dataclasses import replace

    act = default_actuators["ribbed"]
    a, b = act.chambers
    body = act.parts[0]
    lo, hi = act.bounds

    # two chambers that overlap are one cavity
    merged = replace(b, solid=b.solid + a.solid)
    problems = _broken(act, chambers=[a, merged]).check()
    assert any("chambers chamber-agonist and chamber-antagonist overlap" in s for s in problems)

    # a part that overlaps another
    problems = _broken(act, parts=[*act.parts, replace(body, name="copy")]).check()
    assert any(f"parts {body.name} and copy overlap" in s for s in problems)

    # a chamber that reaches out of the body and into a part
    out = Solid.box_between(hi - 2.0, hi + 2.0)
    problems = _broken(act, chambers=[a, replace(b, solid=b.solid + out)]).check()
    assert any("pokes" in s and "outside the body" in s for s in problems)
    assert any("chamber chamber-antagonist intrudes into part" in s for s in problems)

    # a part with a zero-volume sliver beside it, and an empty part
    flake = Solid.box_between(lo - 10.0, lo - 10.0 + np.array([1.0, 1.0, 1e-4]))
    flaked = replace(body, solid=body.solid + flake)
    problems = _broken(act, parts=[flaked, *act.parts[1:]]).check()
    assert any(f"{body.name} has 1 zero-volume sliver" in s for s in problems)
    empty = replace(body, name="nothing", solid=body.solid - body.solid)
    assert "nothing is empty" in _broken(act, parts=[*act.parts, empty]).check()

    # a bore a part fills, and one that runs into a chamber
    from fabkit.actuators.base import Bore

    through_body = Bore("solid", Solid.box_between(lo + 1.0, lo + 3.0), (-1.0, 0.0, 0.0), "open")
    problems = replace(act, bores=(through_body,)).check()
    assert any("bore solid is filled by part" in s for s in problems)
    c_lo, c_hi = a.solid.bounds
    into = Bore("wet", Solid.box_between(c_lo, c_hi), (-1.0, 0.0, 0.0), "open")
    assert any(
        "bore wet cuts into chamber chamber-agonist" in s
        for s in replace(act, bores=(into,)).check()
    )
    from fabkit.actuators.base import Pocket

    filled = Pocket("gauge", through_body.solid, "strain gauge")
    problems = replace(act, pockets=(filled,)).check()
    assert any("pocket gauge is filled by part" in s for s in problems)
    with pytest.raises(GeometryError, match="fit 'press'"):
        Bore("x", through_body.solid, (-1.0, 0.0, 0.0), "press")
    with pytest.raises(GeometryError, match="unit 3-vector"):
        Bore("x", through_body.solid, (-2.0, 0.0, 0.0), "form")
    # a mouth that is not one flat face normal to the pull would hold the pin
    box = Solid.box_between((0.0, 0.0, 0.0), (10.0, 4.0, 4.0))
    slant = Solid.box_between((-5.0, -1.0, -1.0), (5.0, 5.0, 10.0)).rotate((0.0, 0.0, 20.0))
    with pytest.raises(GeometryError, match="must be one flat face normal to pull"):
        Bore("slanted", box - slant.translate((-2.0, 0.0, 0.0)), (-1.0, 0.0, 0.0), "form")
    assert Bore("square", box, (-1.0, 0.0, 0.0), "form").span() == (-10.0, 0.0)

    assert act.check() == []


@pytest.mark.parametrize("name", ["finger", "cylindrical"])
def test_declared_bores_are_open_and_end_at_the_base_face(default_actuators, name):
    """The finger's socket and the cylindrical segment's core and inlet holes are declared as
    bores, empty (check), with their mouths on the base face x = 0, pulled along -x."""
    act = default_actuators[name]
    assert act.bores
    for bore in act.bores:
        inner, mouth = bore.span()
        assert bore.pull == (-1.0, 0.0, 0.0)
        assert mouth == 0.0  # pull -x: the mouth is the face at x = 0
        assert inner < 0.0
    hi = act.bounds[1]
    if name == "cylindrical":
        core = next(b for b in act.bores if b.name == "core")
        assert core.fit == "locate" and core.span()[0] == -hi[0]  # through the whole segment
