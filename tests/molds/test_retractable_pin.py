"""Retractable-pin mold set of the default cylindrical segment (thesis Process 3.2, Fig. 3-10)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.actuators import get_morphology
from fabkit.cli.main import cli
from fabkit.errors import ValidationError
from fabkit.molds import get_process
from fabkit.molds.export import make_mold_set
from fabkit.molds.retractable_pin import pour_sets, to_pour_frame
from fabkit.molds.verify import (
    CHECK_NAMES,
    check_cores,
    check_coverage,
    check_intrusion,
    check_overlap,
    check_withdrawal,
    verify,
)


def _build(name: str):
    m = get_morphology(name)
    return m.build(m.params_class())


@pytest.fixture(scope="module")
def cyl():
    return _build("cylindrical")


@pytest.fixture(scope="module")
def ms(cyl):
    return make_mold_set(cyl, "retractable-pin")


def test_default_segment_passes_every_check(ms):
    # the first pour's checks, then the same checks for each later pour's own mold
    names = [c.name for c in ms.report.checks]
    assert names[: len(CHECK_NAMES)] == list(CHECK_NAMES)
    for pour in ("inner-layer", "endplates"):
        assert [n for n in names if n.startswith(pour + ":")] == [
            f"{pour}:{c}" for c in CHECK_NAMES
        ]
    assert ms.report.passed, [c.message for c in ms.report.failures]


@pytest.mark.parametrize("segments", [32, 48])
def test_the_cavity_is_the_segments_own_outline_at_any_segment_count(cyl, segments):
    """Halves, pins, core feature and sleeve come from the segment's own solids, so at every
    pour nothing of the mold intrudes into the cast or overlaps it, not even by a facet (the
    halves rebuilt at 32 segments around a segment made at 48 cut 8 mm^3 into the cast)."""
    ms = make_mold_set(cyl, "retractable-pin", segments=segments)
    for c in ms.report.checks:
        if c.name.split(":")[-1] in ("no-intrusion", "no-overlap"):
            assert c.value < 1e-12, (c.name, c.message)


def test_every_pour_passes_every_check(ms):
    sets = pour_sets(ms)
    assert len(sets) == 3
    for s in sets:
        report = verify(s)
        assert report.passed, (s.pours[0].name, [c.message for c in report.failures])
    # the second pour's mold is the cured first pour, and the sleeve is gone
    names = {p.name for p in sets[1].parts}
    assert "cured-outer-layer" in names and "centre-sleeve" not in names


def test_every_part_is_a_closed_manifold(ms):
    for p in ms.parts:
        p.solid.check(p.name)
        assert p.solid.stl_edge_defects() == 0, p.name


def test_four_piece_mold_pins_and_pull_directions(ms, cyl):
    rot = to_pour_frame(cyl)[:3, :3]
    normal = rot @ np.asarray(cyl.frames.bending_plane_normal, float)
    axis = rot @ np.array([1.0, 0.0, 0.0])
    molds = {p.name for p in ms.parts if p.role == "mold" and p.stage == "cast"}
    assert molds == {"outer-half-a", "outer-half-b", "bottom-piece", "centre-sleeve"}
    a, b = ms.part("outer-half-a"), ms.part("outer-half-b")
    assert abs(np.dot(a.pull_direction, normal)) == pytest.approx(1.0)
    assert np.dot(a.pull_direction, b.pull_direction) == pytest.approx(-1.0)
    assert ms.part("centre-sleeve").pull_direction == pytest.approx((0.0, 0.0, 1.0))
    assert ms.part("centre-sleeve").withdraw_order == 1
    p = cyl.params
    for side in ("agonist", "antagonist"):
        pin = ms.part(f"pin-{side}")
        assert pin.role == "insert" and pin.material == "steel"
        assert "bought, not printed" in pin.notes
        assert abs(np.dot(pin.pull_direction, axis)) == pytest.approx(1.0)
        ext = np.sort(pin.solid.extents)
        assert ext[0] == pytest.approx(p.channel_diameter, rel=1e-3)
        assert ext[2] == pytest.approx(p.channel_length + ms.features.seat_depth, rel=1e-9)
        assert ms.part(f"inlet-{side}").role == "insert"
    assert ms.part("endplate-tray").stage == "endplate-mold"


def test_pours_order_and_volumes(ms, cyl):
    pours = sorted(ms.pours, key=lambda q: q.order)
    assert [q.name for q in pours] == ["outer-layer", "inner-layer", "endplates"]
    assert [q.material for q in pours] == ["ecoflex-00-30", "mold-star-15", "mold-star-15"]
    assert pours[0].volume_mm3 == pytest.approx(cyl.part("outer-layer").solid.volume, rel=5e-3)
    assert pours[1].volume_mm3 == pytest.approx(cyl.part("inner-layer").solid.volume, rel=5e-3)
    plates = sum(q.solid.volume for q in cyl.parts if q.role == "endplate")
    assert pours[2].volume_mm3 == pytest.approx(plates, rel=5e-3)
    assert ms.cast.volume == pytest.approx(pours[0].volume_mm3, rel=1e-9)


def test_steps_are_process_3_2(ms):
    # the sockets are reamed (step 2) before the mold is assembled (step 1), the pins then go in
    order = [2, 1, 2, *range(3, 13)]
    assert [s.section for s in ms.steps] == [f"3.2 step {i}" for i in order]
    assert "sleeve upward" in ms.steps[7].text


def test_intrusion_and_cores_fail_when_a_pin_moves_2mm_into_the_cast(ms):
    pin = ms.part("pin-agonist")
    broken = ms.with_part(pin.name, pin.moved((2.0, 0, 0)))
    r = check_intrusion(broken, broken.assembled_parts())
    assert not r.passed and r.part == pin.name
    assert not check_cores(broken, broken.assembled_parts()).passed


def test_intrusion_fails_when_a_half_moves_into_the_cast(ms):
    half = ms.part("outer-half-b")
    broken = ms.with_part(half.name, half.moved((0, -2.0, 0)))
    r = check_intrusion(broken, broken.assembled_parts())
    assert not r.passed and r.part == half.name
    assert not check_overlap(broken, broken.assembled_parts()).passed


def test_withdrawal_fails_along_a_wrong_direction(ms):
    half = ms.part("outer-half-a")
    wrong = ms.with_part(half.name, dataclasses.replace(half, pull_direction=(0, 1, 0)))
    r = check_withdrawal(wrong, wrong.assembled_parts())
    assert not r.passed and r.part == half.name
    pin = ms.part("pin-agonist")
    sideways = ms.with_part(pin.name, dataclasses.replace(pin, pull_direction=(1, 0, 0)))
    assert not check_withdrawal(sideways, sideways.assembled_parts()).passed


def test_coverage_fails_without_the_sleeve(ms):
    broken = ms.with_parts(tuple(p for p in ms.parts if p.name != "centre-sleeve"))
    r = check_coverage(broken, broken.assembled_parts())
    assert not r.passed and r.value < 0.95


def test_refuses_a_ribbed_design():
    with pytest.raises(ValidationError) as err:
        get_process("retractable-pin").make(_build("ribbed"))
    msg = str(err.value)
    assert "cannot make a ribbed design" in msg
    assert "processes that can: lamination, lost-wax" in msg
    from fabkit.molds import retractable_pin

    with pytest.raises(ValidationError, match="processes that can: lost-wax"):
        retractable_pin.make(_build("pleated"))


def test_cli_round_trip(tmp_path):
    out = tmp_path / "cyl"
    runner = CliRunner()
    made = runner.invoke(
        cli,
        ["mold", "export", "cylindrical", "--process", "retractable-pin", "--out", str(out)],
    )
    assert made.exit_code == 0, made.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert [p["order"] for p in manifest["pours"]] == [1, 2, 3]
    checked = runner.invoke(cli, ["mold", "check", str(out), "--json"])
    assert checked.exit_code == 0, checked.output
    assert json.loads(checked.output)["passed"]


def _overhang_mm2(solid, limit_deg: float = 45.0) -> float:
    """Area of the faces that hang over more than ``limit_deg`` from vertical, off the bed."""
    v, f = solid.arrays()
    t = v[f]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    area = 0.5 * np.linalg.norm(n, axis=1)
    down = n[:, 2] / np.maximum(2.0 * area, 1e-30) < -np.cos(np.radians(limit_deg))
    return float(area[down & (t[:, :, 2].mean(axis=1) > 0.5)].sum())


def test_both_outer_halves_print_with_their_cavity_up(ms):
    """Half b is half a's mirror image, so it prints turned the other way: laid on the same
    side it had its cavity face on the bed and 1675 mm^2 of cavity to support."""
    a, b = (next(p for p in ms.parts if p.name == f"outer-half-{s}") for s in "ab")
    assert _overhang_mm2(b.solid) == pytest.approx(_overhang_mm2(a.solid), rel=1e-6)
    for half in (a, b):
        pull = np.asarray(half.pull_direction)
        # the cavity faces the cast, against the pull: in the print frame that is up
        print_rot = np.linalg.inv(half.placement)[:3, :3]
        assert (print_rot @ -pull)[2] == pytest.approx(1.0)


def test_the_bottom_pieces_rim_locates_the_halves(ms):
    """The halves stand in the bottom piece's rim (printer clearance all round): a shift of
    twice the clearance outward or along the split collides with it, so the cavity stays on
    the core feature and the pins; the rim is why the bottom piece comes off first."""
    from fabkit.molds.retractable_pin import rim_height

    c = ms.features.clearance
    parts = ms.assembled_parts()
    bottom = parts["bottom-piece"]
    assert rim_height(ms.features) > 1.0
    for name in ("outer-half-a", "outer-half-b"):
        half = parts[name]
        assert (bottom & half).volume == pytest.approx(0.0, abs=1e-6)
        out = np.asarray(ms.part(name).pull_direction)
        along = np.array([1.0, 0.0, 0.0])  # along the split plane, across the segment
        for shift in (2 * c * out, 2 * c * along, -2 * c * along):
            assert (bottom & half.translate(shift)).volume > 1e-2
        assert (bottom & half.translate(0.5 * c * out)).volume == pytest.approx(0.0, abs=1e-6)
    order = {p.name: p.withdraw_order for p in ms.parts if p.withdraw_order}
    assert order["bottom-piece"] < min(order["outer-half-a"], order["outer-half-b"])
    # opening the halves first, the rim holds them: the withdrawal check sees it
    late = ms.with_part(
        "bottom-piece", dataclasses.replace(ms.part("bottom-piece"), withdraw_order=9)
    )
    r = check_withdrawal(late, late.assembled_parts())
    assert not r.passed and r.part in ("outer-half-a", "outer-half-b")
    assert "Pull off the bottom piece" in ms.steps[9].text and "rim" in ms.steps[1].text


def test_the_pin_sockets_are_drawn_at_the_pins_size_and_reamed(ms, cyl):
    """The sockets hold the pins upright, so they are the pins' own size (no clearance: 0.1 mm
    of play in a 5 mm socket would tilt a pin's tip by 1 mm); printed holes come out
    undersize, so the steps say to ream them."""
    parts = ms.assembled_parts()
    bottom = parts["bottom-piece"]
    for side in ("agonist", "antagonist"):
        pin = parts[f"pin-{side}"]
        assert (bottom & pin).volume == pytest.approx(0.0, abs=1e-6)
        assert (bottom & pin.translate((0.0, 0.05, 0.0))).volume > 0  # no play sideways
    # reamed first, while the bottom piece stands alone; the pins go in once it is assembled
    assert ms.steps[0].text.startswith(
        f"Ream the bottom piece's 2 pin sockets to {cyl.params.channel_diameter:g} mm"
    )
    assert ms.steps[1].text.startswith("Spray mold release") and "Assemble" in ms.steps[1].text
    assert ms.steps[2].text.startswith("Push the 2 pins")


def test_the_endplates_are_glued_on_by_name_with_the_inlet_holes_over_the_inlets(ms, cyl):
    """The two endplates differ: the one at the inlets' end has their holes (genus 3: the core
    and two inlets), the other only the core's. The steps said "glue one to each end"."""
    base, tip = cyl.part("endplate-base").solid, cyl.part("endplate-tip").solid
    inlets = [q.position for c in cyl.chambers for q in c.ports]
    assert (base.genus, tip.genus) == (3, 1)
    assert all(base.bounds[0][0] <= x <= base.bounds[1][0] for x, _, _ in inlets)
    glue = next(s.text for s in ms.steps if "glue them on" in s.text)
    assert "the endplate-base, with the inlet holes, on the inlets' end" in glue
    assert "the endplate-tip on the other end" in glue
    # every part the draft warnings ask release for is sprayed
    text = " ".join(s.text for s in ms.steps)
    for name in ("outer halves", "bottom piece's core feature", "centre sleeve", "endplate tray"):
        assert name in text


def test_the_thinnest_inner_layer_the_rules_allow_is_poured():
    """The inner layer is poured as a tube through its ring-shaped top. Its wall bound is the
    1 mm stream a pour needs (fabkit.casting.MIN_POUR_OPENING_MM, which the check reads too):
    a 0.8 mm wall (min_wall) was accepted and then failed pour-access; the 1 mm one, faceted to
    0.985 mm, now passes in both processes and the thinner one is refused by name."""
    from fabkit.actuators.cylindrical import CylindricalParams
    from fabkit.casting import MIN_POUR_OPENING_MM

    with pytest.raises(ValidationError, match="stream it is poured with") as info:
        CylindricalParams(core_diameter=12.4)
    assert info.value.parameter == "cylindrical.core_diameter"
    m = get_morphology("cylindrical")
    act = m.build(CylindricalParams(core_diameter=14.0 - 2 * MIN_POUR_OPENING_MM))
    for process in ("retractable-pin", "lost-wax"):
        report = verify(make_mold_set(act, process))
        assert report.passed, (process, [c.message for c in report.failures])
