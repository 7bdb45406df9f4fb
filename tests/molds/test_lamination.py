"""Lamination mold set of the default ribbed segment (thesis Process 3.1, Fig. 3-8)."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.actuators import get_morphology
from fabkit.cli.main import cli
from fabkit.errors import ValidationError
from fabkit.molds import get_process
from fabkit.molds.export import make_mold_set
from fabkit.molds.lamination import film_files, film_outline, piece_placements
from fabkit.molds.verify import (
    CHECK_NAMES,
    check_bed,
    check_closed,
    check_cores,
    check_coverage,
    check_intrusion,
    check_overlap,
    check_withdrawal,
)
from fabkit.solid import Solid


def _build(name: str):
    m = get_morphology(name)
    return m.build(m.params_class())


@pytest.fixture(scope="module")
def ribbed():
    return _build("ribbed")


@pytest.fixture(scope="module")
def ms(ribbed):
    return make_mold_set(ribbed, "lamination")


def test_default_segment_passes_every_check(ms):
    assert [c.name for c in ms.report.checks] == list(CHECK_NAMES)
    assert ms.report.passed, [c.message for c in ms.report.failures]


def test_every_part_is_a_closed_manifold(ms):
    for p in ms.parts:
        p.solid.check(p.name)
        assert p.solid.stl_edge_defects() == 0, p.name
        assert np.allclose(p.solid.bounds[0], 0.0, atol=1e-6)


def test_parts_and_roles(ms, ribbed):
    roles = {p.name: p.role for p in ms.parts}
    assert roles["constraint-layer-tray"] == "mold"
    assert roles["constraint-support-base"] == roles["constraint-support-tip"] == "support"
    assert roles["foot-base"] == roles["foot-tip"] == "support"
    assert roles["constraint-film"] == "film"
    assert roles["channel-pattern-top"] == roles["channel-pattern-bottom"] == "core"
    assert roles["supply-line-agonist"] == "insert"
    assert {p.stage for p in ms.parts} == {"cast", "feet"}
    # the supply lines pass through the base support and out of the tray
    line = ms.part("supply-line-agonist").assembled
    assert line.bounds[0][0] < ms.part("constraint-layer-tray").assembled.bounds[0][0]
    design = ribbed.part("supply-line-agonist").solid.transform(ms.cast_placement)
    assert (line & design).volume == pytest.approx(design.volume, rel=1e-6)


def test_pours_order_and_volumes(ms, ribbed):
    pours = sorted(ms.pours, key=lambda p: p.order)
    assert [p.name for p in pours] == [
        "constraint-layer",
        "channel-layer-top",
        "channel-layer-bottom",
    ]
    for pour in pours:
        design = ribbed.part(pour.name)
        assert pour.material == design.material == "ecoflex-00-30"
        assert pour.volume_mm3 == pytest.approx(design.solid.volume, rel=5e-3)
        assert pour.removed == ()  # the film, lines and supports are all in place
    assert ms.cast.volume == pytest.approx(sum(p.volume_mm3 for p in pours), rel=1e-6)


def test_the_film_runs_through_the_supports_on_its_tabs(ms, ribbed):
    """Process 3.1 step 5: the film is inserted through the supports, which ride on it. Its
    tabs pass through a slot in each support to the support's outer face, narrower than the
    film so the support keeps a wall beside the slot; film and supports do not touch."""
    p, f = ribbed.params, ms.features
    film = ms.part("constraint-film").assembled
    layer = ribbed.part("constraint-layer").solid.transform(ms.cast_placement)
    for name in ("constraint-support-base", "constraint-support-tip"):
        support = ms.part(name).assembled
        (slo, shi), (flo, fhi) = support.bounds, film.bounds
        # the film reaches the support's outer face at each end
        assert min(abs(slo[0] - flo[0]), abs(shi[0] - fhi[0])) == pytest.approx(0, abs=1e-6)
        pad = np.array([0.0, 1.0, 1.0])
        tab = film & Solid.box_between(slo - pad, shi + pad)
        assert tab.volume == pytest.approx(f.wall * tab.extents[1] * p.film_thickness, rel=1e-6)
        assert tab.extents[1] == pytest.approx(p.width - 2 * (f.wall + 2 * f.clearance))
        assert (support & film).volume < 1e-9
        # the slot leaves at least a wall of plastic beside the tab on each side
        strip = support.extents[1] / 2 - tab.extents[1] / 2 - f.clearance
        assert strip == pytest.approx(f.wall)
    # inside the segment the film is the design's: the whole length, film_margin from the sides
    pad = np.array([0.0, 1.0, 1.0])
    inside = film & Solid.box_between(layer.bounds[0] - pad, layer.bounds[1] + pad)
    assert inside.extents[0] == pytest.approx(p.length)
    assert inside.extents[1] == pytest.approx(p.width - 2 * p.film_margin)


def test_the_constraint_layer_is_one_pour_around_the_hung_film(ms, ribbed):
    """The film hangs between the supports at its height, so the layer is poured once (3.1
    step 7), as in the thesis, along one side so it runs under the film and the air leaves by
    the other; both lines are threaded before it."""
    texts = [s.text for s in ms.steps]
    pour = next(i for i, t in enumerate(texts) if t.startswith("Mix and degas"))
    assert "along one long side" in texts[pour] and "1.5 mm gap" in texts[pour]
    slide = next(i for i, t in enumerate(texts) if "through the supports' slots" in t)
    seat = next(i for i, t in enumerate(texts) if t.startswith("Place the supports, the film"))
    thread = next(i for i, t in enumerate(texts) if "through the base support's holes" in t)
    assert slide < seat < thread < pour
    assert "supply-line-agonist above the film" in texts[thread]
    assert "supply-line-antagonist below the film" in texts[thread]


def test_a_film_margin_under_the_pour_stream_is_refused():
    """The rubber under the film comes in through the gaps beside its long edges: under
    MIN_POUR_OPENING_MM the design is refused, naming the parameter and the limit."""
    m = get_morphology("ribbed")
    with pytest.raises(ValidationError, match=r"film_margin.*at least 1 mm.*under the film"):
        m.params_class(film_margin=0.9)
    ms = make_mold_set(m.build(m.params_class(film_margin=1.0)), "lamination")
    assert ms.report.passed, [c.message for c in ms.report.failures]


def test_a_support_too_narrow_beside_the_film_slot_is_refused():
    """The tabs keep at least MIN_TAB_SHARE of the film's width; a support then left under the
    printer's width beside its slot is refused with the numbers (a 6 mm wide segment at 1 mm
    printer clearance keeps none), and the default segment at that clearance is not."""
    from fabkit.molds import lamination
    from fabkit.molds.features import MoldFeatures

    m = get_morphology("ribbed")
    loose = MoldFeatures(clearance=1.0)
    narrow = m.build(m.params_class(width=6.0, channel_length=2.0, film_margin=1.0))
    with pytest.raises(ValidationError, match=r"ribbed.width = 6: .* keeps 0.00 mm beside"):
        lamination.make(narrow, loose)
    lamination.make(narrow)  # at the default 0.2 mm it keeps 1.6 mm
    lamination.make(m.build(m.params_class()), loose)


def test_channel_layers_cast_open_face_down(ms, ribbed):
    """Each layer lies laminated face down on its pattern plate; its chamber touches z = 0."""
    place = piece_placements(ribbed, ms.features)
    for name, chamber in ms.chambers:
        assert chamber.bounds[0][2] == pytest.approx(0.0, abs=1e-6), name
        assert chamber.bounds[1][2] == pytest.approx(ribbed.params.channel_width, abs=1e-6)
    flip = place["channel-layer-bottom"][:3, :3]
    assert np.allclose(flip, np.diag([1.0, -1.0, -1.0]))


def test_film_outline_has_the_film_dimensions(ms, ribbed):
    p = ribbed.params
    polys = film_outline(ms)
    assert len(polys) == 1
    ext = np.ptp(np.vstack(polys), axis=0)
    wall = ms.features.wall
    assert ext == pytest.approx([p.length + 2 * wall, p.width - 2 * p.film_margin])
    files = film_files(ms)
    dxf = files["film/constraint-film.dxf"].decode()
    xs = [float(v) for v in re.findall(r"\n10\n([-0-9.]+)", dxf)]
    ys = [float(v) for v in re.findall(r"\n20\n([-0-9.]+)", dxf)]
    assert max(xs) - min(xs) == pytest.approx(p.length + 2 * wall, abs=1e-5)
    assert max(ys) - min(ys) == pytest.approx(p.width - 2 * p.film_margin, abs=1e-5)
    svg = files["film/constraint-film.svg"].decode()
    assert f'width="{p.length + 2 * wall:.6f}mm"' in svg
    assert f'height="{p.width - 2 * p.film_margin:.6f}mm"' in svg


def test_steps_are_process_3_1(ms):
    assert [s.number for s in ms.steps] == list(range(1, len(ms.steps) + 1))
    sections = [int(s.section.removeprefix("3.1 step ")) for s in ms.steps]
    assert set(sections) == set(range(1, 13))  # every step of Process 3.1
    # in its order, but for the film, cut and slid through the supports before they are
    # seated (steps 4, 5, 3: the tray's wall stands behind a seated support), and the demolding
    # the thesis leaves unsaid, after the channel layers cure (step 11)
    assert sections == [1, 2, 4, 5, 3, 6, 7, 8, 9, 10, 11, 11, 12]
    last = ms.steps[-1].text
    assert "thin layer" in last and "mm^2" in last and "cure (240 min)" in last
    assert "pattern plate off" in ms.steps[-2].text
    assert "floor pocket" in ms.steps[-4].text  # the plates are laid before the pour


def test_the_lines_are_pierced_out_of_the_tray_each_from_its_own_face(ms):
    """The line below the film lies just over the tray's floor: it is pierced from the bottom
    face, so the constraint layer leaves its tray first (the sheet pierced it in the tray and
    demolded it three steps later); each line from the face of the side it supplies."""
    parts = ms.assembled_parts()
    film = parts["constraint-film"]
    mid = float(film.bounds[0][2] + film.bounds[1][2]) / 2
    assert (
        parts["supply-line-agonist"].bounds[0][2]
        > mid
        > parts["supply-line-antagonist"].bounds[1][2]
    )
    pierce = next(s for s in ms.steps if s.section == "3.1 step 9").text
    assert pierce.startswith(
        "Lift the constraint layer, with its supports and lines, out of its tray"
    )
    assert (
        "the supply-line-agonist from the top face, the supply-line-antagonist from the bottom face"
        in pierce
    )
    assert "from the base support's inner face" in pierce
    # the trays and plates get release: the draft warnings ask for it
    text = " ".join(s.text for s in ms.steps)
    assert "spray mold release into it" in text and "into the trays and on the plates" in text


def test_intrusion_fails_when_a_pattern_moves_2mm_into_the_cast(ms):
    broken = ms.with_part("channel-pattern-top", ms.part("channel-pattern-top").moved((0, 0, 2)))
    r = check_intrusion(broken, broken.assembled_parts())
    assert not r.passed and r.part == "channel-pattern-top"


def test_intrusion_fails_when_a_support_moves_into_the_cast(ms):
    part = ms.part("constraint-support-tip")
    broken = ms.with_part(part.name, part.moved((-2.0, 0, 0)))
    r = check_intrusion(broken, broken.assembled_parts())
    assert not r.passed and r.part == part.name


def test_coverage_fails_without_a_channel_tray(ms):
    broken = ms.with_parts(tuple(p for p in ms.parts if p.name != "channel-tray-top"))
    r = check_coverage(broken, broken.assembled_parts())
    assert not r.passed and r.value < 0.95


def test_cores_fail_with_a_shifted_pattern(ms):
    broken = ms.with_part("channel-pattern-top", ms.part("channel-pattern-top").moved((1.0, 0, 0)))
    assert not check_cores(broken, broken.assembled_parts()).passed


def test_overlap_fails_when_a_tray_moves_up(ms):
    broken = ms.with_part("channel-tray-top", ms.part("channel-tray-top").moved((0, 0, 1.0)))
    r = check_overlap(broken, broken.assembled_parts())
    assert not r.passed and "channel-tray-top" in r.part


def test_withdrawal_fails_along_a_wrong_direction(ms):
    tray = ms.part("constraint-layer-tray")
    wrong = ms.with_part(tray.name, dataclasses.replace(tray, pull_direction=(0, 0, 1)))
    r = check_withdrawal(wrong, wrong.assembled_parts())
    assert not r.passed and r.part == tray.name
    # the pattern cannot leave sideways out of the channels
    pat = ms.part("channel-pattern-top")
    side = ms.with_part(pat.name, dataclasses.replace(pat, pull_direction=(1, 0, 0)))
    assert not check_withdrawal(side, side.assembled_parts()).passed


def test_closed_and_bed_fail_on_broken_sets(ms):
    empty = ms.with_part("foot-tip", dataclasses.replace(ms.part("foot-tip"), solid=Solid.empty()))
    assert not check_closed(empty).passed
    small = dataclasses.replace(ms, features=ms.features.replace(bed_x=40.0, bed_y=40.0))
    r = check_bed(small)
    assert not r.passed and r.part is not None


def test_refuses_a_cylindrical_design():
    with pytest.raises(ValidationError) as err:
        get_process("lamination").make(_build("cylindrical"))
    msg = str(err.value)
    assert "cannot make a cylindrical design" in msg
    assert "processes that can: retractable-pin, lost-wax" in msg
    from fabkit.molds import lamination

    with pytest.raises(ValidationError, match="processes that can"):
        lamination.make(_build("pleated"))


def test_cli_round_trip(tmp_path):
    out = tmp_path / "lam"
    runner = CliRunner()
    made = runner.invoke(
        cli, ["mold", "export", "ribbed", "--process", "lamination", "--out", str(out), "--json"]
    )
    assert made.exit_code == 0, made.output
    manifest = json.loads(made.output)
    assert manifest["process"] == "lamination"
    assert [p["order"] for p in manifest["pours"]] == [1, 2, 3]
    checked = runner.invoke(cli, ["mold", "check", str(out), "--json"])
    assert checked.exit_code == 0, checked.output
    report = json.loads(checked.output)
    assert report["passed"] and set(report["checks"]) == set(CHECK_NAMES)


def test_export_writes_the_film_outline_for_laser_cutting(tmp_path):
    from click.testing import CliRunner

    from fabkit.cli.main import cli

    out = tmp_path / "lam"
    result = CliRunner().invoke(
        cli, ["mold", "export", "ribbed", "--process", "lamination", "--out", str(out), "--json"]
    )
    assert result.exit_code == 0, result.output
    svg = (out / "film" / "constraint-film.svg").read_text()
    # 37.8 mm and a 3 mm tab at each end
    assert 'width="43.800000mm"' in svg and 'height="29.000000mm"' in svg
    dxf = (out / "film" / "constraint-film.dxf").read_text()
    assert dxf.count("POLYLINE") == 1


def test_off_round_design_stays_closed_once_stored_as_float32():
    """A design found by fuzzing (three parameters off by a few per cent): the slot walls cut
    the feed channel's fillet next to zero-area hull triangles, leaving vertex pairs ~1e-6 mm
    apart, one float32 value once the pattern plate is laid at y ~ 48 mm. Parts are now
    cleaned for float32 where they are stored (Solid.for_stl), and rounded_box no longer
    leaves those triangles."""
    m = get_morphology("ribbed")
    design = m.params_class(
        rib_thickness=1.7835079080313103,
        feed_channel_size=1.048262745580751,
        constraint_thickness=7.450812659174976,
    )
    act = m.build(design)
    ms = make_mold_set(act, "lamination")
    checks = ms.report.to_dict()["checks"]
    assert all(c["passed"] for c in checks.values()), {
        k: c["message"] for k, c in checks.items() if not c["passed"]
    }
    # and at the source: the feed channel's hull has no zero-area triangles left to cut
    # (rounded_box), so the chamber moved to the plate is sound without cleaning
    place = piece_placements(act, ms.features)["channel-layer-top"]
    raw = act.chambers[0].solid.transform(place)
    assert raw.stl_edge_defects() == 0


def test_each_supply_line_is_sealed_at_its_inner_end(ms, ribbed):
    """The lines end inside the cast: an open end would fill with rubber (the design's lumen
    ends flush there). The insert is the tube with LINE_PLUG_MM of sealant at that end: a full
    disc in section there, an annulus before it; the steps say to seal and to clay the slots."""
    import math

    from fabkit.molds.lamination import LINE_PLUG_MM

    p = ribbed.params
    r_out, r_in = p.supply_tube_od / 2, p.supply_tube_id / 2
    turn = np.array([[0.0, 0, -1, 0], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])  # x -> z
    for side in ("agonist", "antagonist"):
        tube = ms.part(f"supply-line-{side}").assembled.transform(turn)
        end = float(tube.bounds[1][2])

        def area(x, tube=tube):
            return tube.manifold.slice(x).area()

        disc, ring = math.pi * r_out**2, math.pi * (r_out**2 - r_in**2)
        assert area(end - LINE_PLUG_MM / 2) == pytest.approx(disc, rel=0.02)
        assert area(end - LINE_PLUG_MM - 1.0) == pytest.approx(ring, rel=0.03)
    text = " ".join(s.text for s in ms.steps)
    assert f"with {LINE_PLUG_MM:g} mm of silicone sealant" in text and "modelling clay" in text


def test_the_segments_own_printed_parts_do_not_follow_the_molds_wall():
    """The supports, the feet and the film's tabs stay on the segment (Fig. 3-8 d, e): their
    sizes are the design's (ribbed.support_thickness), so a thicker mold wall changes the trays
    only. mold.wall = 4 mm made the supports 4 mm thick and the tabs 2 mm narrower."""
    from fabkit.molds.features import MoldFeatures

    m = get_morphology("ribbed")
    act = m.build(m.params_class())
    kept = ("constraint-support-base", "constraint-support-tip", "foot-base", "constraint-film")
    base = get_process("lamination").make(act)
    thick = get_process("lamination").make(act, MoldFeatures(wall=4.0))
    for name in kept:
        a, b = base.part(name).solid, thick.part(name).solid
        assert a.extents == pytest.approx(b.extents, abs=1e-9), name
        assert a.volume == pytest.approx(b.volume, rel=1e-9), name
    assert (
        thick.part("constraint-layer-tray").solid.volume
        > base.part("constraint-layer-tray").solid.volume
    )
    # the design's own thickness does move them
    wide = get_process("lamination").make(m.build(m.params_class(support_thickness=4.0)))
    ext = sorted(wide.part("constraint-support-base").solid.extents)
    assert ext[0] == pytest.approx(4.0)
