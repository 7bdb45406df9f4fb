"""Fish tail (thesis 3.6.1): geometry invariants, parameter rules and the bubble-rubber mix."""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fabkit.actuators import fish_tail
from fabkit.actuators.base import OVERLAP_TOL_MM3
from fabkit.errors import ValidationError
from fabkit.materials import get_material
from fabkit.solid import Solid

#: Thesis 3.6.1.2: 40:1 by mass gives 0.94 g/cm^3.
THESIS_DENSITY = 940.0


@pytest.fixture(scope="module")
def tail():
    return fish_tail.build(segments=32)


def test_default_dimensions(tail):
    p = tail.params
    dims = tail.dimensions_mm
    assert dims["length"] == pytest.approx(p.body_length + p.fin_length)
    assert dims["width"] == pytest.approx(p.head_width)
    assert dims["thickness"] == pytest.approx(max(p.fin_span, p.head_height))
    # about the rear half of SoFi's 0.47 m (ch. 4.2)
    assert 0.4 * 470 < dims["length"] < 0.6 * 470


def test_check_clean_and_watertight(tail):
    assert tail.check() == []
    for item in [*tail.parts, *tail.chambers]:
        mesh = item.solid.to_trimesh()
        mesh.merge_vertices()
        assert mesh.is_watertight and mesh.is_winding_consistent, item.name


def test_chambers_inside_body_and_mirrored(tail):
    hull = Solid.hull_of(p.solid for p in tail.parts)
    for c in tail.chambers:
        assert (c.solid - hull).volume < OVERLAP_TOL_MM3
        for part in tail.parts:
            assert (c.solid & part.solid).volume < OVERLAP_TOL_MM3
    vols = tail.chamber_volume_ml
    assert vols["agonist"] == pytest.approx(vols["antagonist"], rel=1e-9)
    a, b = (c.solid.bounds.mean(axis=0) for c in tail.chambers)
    assert a[1] > 0 > b[1]  # agonist at +y, split by the y = 0 constraint layer


def test_roles_ports_and_fin(tail):
    roles = {p.name: p.role for p in tail.parts}
    assert roles["centre-constraint"] == "film"
    assert roles["plug-agonist"] == roles["plug-antagonist"] == "plug"
    film = tail.part("centre-constraint").solid
    assert film.bounds[1][0] == pytest.approx(tail.params.body_length + tail.params.fin_length)
    assert film.extents[1] == pytest.approx(0.5)
    for c in tail.chambers:
        kinds = sorted(port.kind for port in c.ports)
        assert kinds == ["inlet", "plug"]
    assert fish_tail.fin_area_mm2(tail.params) > 0
    assert tail.min_wall_mm >= 0.95 * tail.params.skin


def test_density_mix_matches_thesis():
    rubber = get_material("dragon-skin-10").density_kg_m3
    filler = get_material("glass-bubbles").density_kg_m3
    rho = fish_tail.mixed_density(rubber, filler, 40.0)
    # K15 bubbles (0.15 g/cm^3) give 0.931 g/cm^3; K1 (0.125) would give 0.903: the thesis'
    # 0.94 is within 2 % of the K15 value
    assert rho == pytest.approx(THESIS_DENSITY, rel=0.02)
    assert fish_tail.FishTailParams().body_density_kg_m3 == pytest.approx(rho)
    ratio = fish_tail.mass_ratio_for_density(rho, rubber, filler)
    assert ratio == pytest.approx(40.0, rel=1e-9)
    # limits: no filler gives the rubber; more filler lowers the density
    assert fish_tail.mixed_density(rubber, filler, 1e9) == pytest.approx(rubber, rel=1e-6)
    assert fish_tail.mixed_density(rubber, filler, 20.0) < rho
    with pytest.raises(ValidationError):
        fish_tail.mass_ratio_for_density(1200.0, rubber, filler)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"channel_count": 40}, "fish_tail.channel_count"),
        ({"peduncle_width": 80.0}, "fish_tail.peduncle_width"),
        ({"plug_diameter": 3.0}, "fish_tail.plug_diameter"),
        ({"plug_diameter": 4.9}, "fish_tail.plug_diameter"),  # wax tube under 0.5 mm
        ({"channel_thickness": 0.9}, "fish_tail.channel_thickness"),  # wax pour under 1 mm
        ({"fin_fork_depth": 90.0}, "fish_tail.fin_fork_depth"),
        ({"front_wall": 2.0}, "fish_tail.front_wall"),
        ({"centre_channel_offset": 30.0}, "fish_tail.centre_channel_offset"),
    ],
)
def test_invalid_parameters_name_the_culprit(kw, name):
    with pytest.raises(ValidationError) as info:
        fish_tail.FishTailParams(**kw)
    assert info.value.parameter == name


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    n=st.integers(1, 14),
    t=st.floats(2.0, 8.0),
    rib=st.floats(1.0, 8.0),
    ped=st.floats(20.0, 40.0),
    skin=st.floats(1.0, 3.0),
    length=st.floats(120.0, 180.0),
)
def test_valid_params_give_clean_geometry(n, t, rib, ped, skin, length):
    try:
        p = fish_tail.FishTailParams(
            channel_count=n,
            channel_thickness=t,
            rib_thickness=rib,
            peduncle_width=ped,
            skin=skin,
            body_length=length,
        )
    except ValidationError:
        assume(False)
    act = fish_tail.build(p, segments=16)
    assert act.check() == []


#: Off-round body lengths from a fuzz run: the fin outline's kink, snapped to the kernel's
#: polygon grid, landed ~3e-9 mm inside the body's back face and left a sliver (18 defective
#: edges in the tail body once vertices are merged by position); 145 and 150 mm were clean.
OFF_ROUND_LENGTHS = (147.3, 160.34341165569737, 149.89651726503624, 143.78219505917028)


def _x_near(solid: Solid, x: float) -> np.ndarray:
    verts = np.asarray(solid.manifold.to_mesh64().vert_properties)[:, 0]
    return np.unique(verts[np.abs(verts - x) < 1e-3])


@pytest.mark.parametrize("length", OFF_ROUND_LENGTHS)
def test_fin_root_lies_in_the_back_face_bit_for_bit(length):
    act = fish_tail.build(fish_tail.FishTailParams(body_length=length), segments=16)
    assert act.check() == []
    body = act.part("tail-body").solid
    film = act.part("centre-constraint").solid
    # the film's kink where it leaves the body and the body's back face: one coordinate
    assert body.bounds[1][0] == length
    assert _x_near(film, length).tolist() == [length]
    assert _x_near(body, length).tolist() == [length]


#: Fuzz-found designs whose antagonist chamber, then a transformed copy of the agonist's,
#: "intruded" into the body by a phantom tetrahedron (0.03 mm^3 between two fillet quads when
#: mirrored; 2.6 and 6.6 mm^3 when turned 180 deg about x) though ``body & chamber`` was empty:
#: the kernel's booleans with a transformed copy. Each side is now built in place.
TRANSFORM_PHANTOMS = (
    dict(
        head_height=87.13534313888616,
        peduncle_width=24.218057306853595,
        corner_radius=6.281188386879576,
        channel_thickness=5.119640657512592,
        rib_thickness=5.8767951003611545,
        plug_diameter=6.047783254879405,
        film_margin=3.024028107269679,
        fin_length=77.52406575254072,
        head_inset=3.0440575175284996,
    ),
    dict(
        peduncle_width=25.38257794491947,
        peduncle_height=41.58456651101264,
        rib_thickness=6.011376026033668,
        skin=1.925111625062958,
        film_margin=2.8751052159424075,
        film_start=8.050602490790338,
        fin_length=80.28608672468582,
        min_wall=0.8152309476813994,
    ),
    dict(
        head_height=94.5561347383242,
        peduncle_width=23.439123754789172,
        channel_thickness=4.845653731429339,
        front_wall=19.7017671075971,
        skin=2.1373495592961764,
        fillet=1.0692182841328641,
        centre_channel_offset=7.524135089038549,
        film_thickness=0.46560502596160075,
        film_margin=3.1815867983891155,
        fin_fork_depth=31.594786320366982,
    ),
)


@pytest.mark.parametrize("kw", TRANSFORM_PHANTOMS, ids=["mirrored-1", "mirrored-2", "turned"])
def test_antagonist_chamber_does_not_intrude(kw):
    act = fish_tail.build(fish_tail.FishTailParams(**kw))
    body = act.part("tail-body").solid
    for c in act.chambers:
        assert (c.solid & body).volume < OVERLAP_TOL_MM3, c.name
    assert act.check() == []


def test_antagonist_side_is_the_agonist_mirrored(tail):
    agonist, antagonist = (c.solid for c in tail.chambers)
    a = np.asarray(agonist.manifold.to_mesh64().vert_properties)[:, :3]
    b = np.asarray(antagonist.manifold.to_mesh64().vert_properties)[:, :3]
    # built in place, yet bit for bit the agonist's mirror image in y = 0
    assert sorted(map(tuple, a * (1.0, -1.0, 1.0))) == sorted(map(tuple, b))


def test_the_head_constraints_tabs_stand_out_of_the_skin_on_its_straight_edges():
    """The tabs that hold the head constraint in the mold (3.3.3.2 step C) leave the skin by
    head_tab_reach, at the top and bottom, and are refused where the edge is no longer straight
    (they would leave through the rounded corner)."""
    p = fish_tail.FishTailParams()
    act = fish_tail.build(p)
    head = act.part("head-constraint").solid
    hh = p.half_extents(p.head_inset)[1]
    assert head.bounds[1][2] == pytest.approx(hh + p.head_tab_reach)
    assert head.bounds[0][2] == pytest.approx(-hh - p.head_tab_reach)
    # out of the body, the tabs are head_tab_width wide and the sheet's thickness
    out = head - Solid.box_between((-1, -100, -hh), (10, 100, hh))
    assert out.volume == pytest.approx(2 * p.head_tab_width * p.head_thickness * p.head_tab_reach)
    hw = p.half_extents(p.head_inset)[0]
    straight = 2 * (hw - p.head_margin - (p.corner_radius - p.head_margin))
    fish_tail.FishTailParams(head_tab_width=straight)
    with pytest.raises(ValidationError, match="straight part") as info:
        fish_tail.FishTailParams(head_tab_width=straight + 0.1)
    assert info.value.parameter == "fish_tail.head_tab_width"


def test_the_body_is_weighed_at_its_bubble_mix_density():
    """The tail body is cast from the 40:1 glass-bubble mix (3.6.1.2), so its mass is its
    volume at the mix density (the build sheet's pour), not the unfilled rubber's; the summary
    said 348 g against the sheet's 304 g."""
    p = fish_tail.FishTailParams()
    act = fish_tail.build(p)
    row = next(r for r in act.part_summary() if r["name"] == "tail-body")
    body = act.part("tail-body")
    assert body.density_kg_m3 == pytest.approx(p.body_density_kg_m3)
    assert row["mass_g"] == pytest.approx(body.solid.volume * p.body_density_kg_m3 * 1e-6)
    rubber = get_material(p.body_material).density_kg_m3
    assert p.body_density_kg_m3 < 0.9 * rubber  # the bubbles make a difference worth counting
    # every other part at its material's density
    for r in act.part_summary():
        if r["name"] != "tail-body":
            part = act.part(r["name"])
            density = get_material(part.material).density_kg_m3
            assert r["mass_g"] == pytest.approx(part.solid.volume * density * 1e-6)
