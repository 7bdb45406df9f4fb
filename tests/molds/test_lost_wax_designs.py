"""Lost-wax mold sets of the SoFi fish tail (thesis 3.3.3.2, Fig. 3-12) and the pleated finger
(3.6.2.1, Fig. 3-21): every check, cores, pours, loose pieces and a CLI round trip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.actuators import get_morphology
from fabkit.actuators.finger import sensor_pockets
from fabkit.cli.main import cli
from fabkit.molds.export import make_mold_set
from fabkit.molds.verify import CHECK_NAMES, CORE_LIMIT, verify
from fabkit.solid import Solid

DESIGNS = ("fish_tail", "finger")


def _build(name):
    m = get_morphology(name)
    return m.build(m.params_class())


@pytest.fixture(scope="module")
def sets():
    return {name: make_mold_set(_build(name), "lost-wax") for name in DESIGNS}


@pytest.mark.parametrize("name", DESIGNS)
def test_default_design_passes_every_check(sets, name):
    report = sets[name].report
    assert [c.name for c in report.checks] == list(CHECK_NAMES)
    assert report.passed, [c.message for c in report.failures]


@pytest.mark.parametrize("name", DESIGNS)
def test_cores_with_rods_fill_the_chambers(sets, name):
    """Independently of the check: wax + rods inside the cast's box against the chambers."""
    ms = sets[name]
    cores = [p.assembled for p in ms.stage_parts() if p.role == "core"]
    rods = [p.assembled for p in ms.stage_parts() if p.name.startswith("support-rod")]
    assert len(cores) == len(ms.chambers) == len(rods)  # one core and one rod per cavity
    lo, hi = ms.cast.bounds
    filled = Solid.union_all([*cores, *rods]) & Solid.box_between(lo, hi)
    chambers = Solid.union_all(s for _, s in ms.chambers)
    sym = 2 * (filled + chambers).volume - filled.volume - chambers.volume
    assert sym / chambers.volume <= CORE_LIMIT
    # every rod lies in exactly one chamber, and in the wax core of that chamber
    for rod in rods:
        hits = [n for n, s in ms.chambers if (rod & s).volume > 1.0]
        assert len(hits) == 1


def test_fish_tail_halves_clamp_the_centre_constraint(sets):
    ms = sets["fish_tail"]
    normal = ms.cast_placement[:3, :3] @ np.array([0.0, 1.0, 0.0])  # the sheet's normal
    halves = [p for p in ms.stage_parts() if p.name.startswith("outer-mold-")]
    assert {p.name for p in halves} == {"outer-mold-agonist", "outer-mold-antagonist"}
    pulls = sorted(float(np.dot(p.pull_direction, normal)) for p in halves)
    assert pulls == pytest.approx([-1.0, 1.0])
    film = ms.part("centre-constraint").assembled
    k = int(np.argmax(np.abs(normal)))
    mid = float(film.bounds[0][k] + film.bounds[1][k]) / 2
    for p in halves:
        # each half lies on its own side of the sheet's mid-plane, keys aside
        side = float(np.dot(p.pull_direction, normal))
        b = p.assembled.bounds
        far = b[1][k] if side > 0 else b[0][k]
        near = b[0][k] if side > 0 else b[1][k]
        assert side * (far - mid) > 20.0
        assert side * (near - mid) >= -ms.features.key_height - 1e-6
    # the fin leaves the mold: the sheet reaches beyond every printed part
    assert film.bounds[0][2] < min(p.assembled.bounds[0][2] for p in halves) - 10.0


def test_fish_tail_plugs_are_not_cast_in(sets):
    ms = sets["fish_tail"]
    act = ms.actuator
    names = {p.name for p in ms.parts}
    plugs = [p for p in act.parts if p.role == "plug"]
    assert plugs and not names & {p.name for p in plugs}
    # the wax fills chamber + plug bore less the rod: each plug's volume is in its core
    for c in act.chambers:
        wax = ms.part(f"wax-core-{c.side}").assembled
        rod = ms.part(f"support-rod-{c.side}").assembled
        plug = next(p for p in plugs if p.name.endswith(c.side)).solid
        void = (c.solid + plug).transform(ms.cast_placement)
        assert wax.volume == pytest.approx(void.volume - (void & rod).volume, rel=0.01)
    assert any("priming plugs" in n for n in ms.notes)
    assert any("plug" in s.text and "self-priming" in s.text for s in ms.steps)


def test_fish_tail_rods_are_held_by_removable_spacers(sets):
    ms = sets["fish_tail"]
    pieces = {p.name: p for p in ms.stage_parts() if p.name.startswith("rod-")}
    assert set(pieces) == {"rod-bridge", "rod-spacer-agonist", "rod-spacer-antagonist"}
    halves = min(ms.part(n).withdraw_order for n in ("outer-mold-agonist", "outer-mold-antagonist"))
    for p in pieces.values():
        assert p.role == "mold" and p.material == "pla" and p.withdraw_order < halves
    for side in ("agonist", "antagonist"):
        rod = ms.part(f"support-rod-{side}")
        assert rod.withdraw_order > ms.part(f"wax-core-{side}").withdraw_order
        axis = np.argmax(rod.assembled.extents)
        assert axis == 2  # poured head up: the rods stand vertical


def test_fish_tail_pours_in_order_with_the_bubble_mix(sets):
    ms = sets["fish_tail"]
    p = ms.actuator.params
    pours = sorted(ms.pours, key=lambda q: q.order)
    # the core mold's two halves, the wax, then the body in one pour with every constraint in
    # place (3.3.3.2 steps C-D)
    assert [q.order for q in pours] == [1, 2, 3, 4]
    assert [q.material for q in pours] == [
        "mold-star-30",
        "mold-star-30",
        "beeswax",
        p.body_material,
    ]
    body = pours[3]
    assert p.filler_material in body.notes and f"{p.bubble_mass_ratio:g}:1" in body.notes
    tail = ms.actuator.part("tail-body").solid
    assert body.volume_mm3 == pytest.approx(tail.volume, rel=1e-9)
    assert body.removed == ()


def test_finger_pours_and_inserts(sets):
    ms = sets["finger"]
    act = ms.actuator
    pours = sorted(ms.pours, key=lambda q: q.order)
    assert [q.material for q in pours] == [
        "mold-star-30",
        "mold-star-30",
        "beeswax",
        act.params.body_material,
        act.params.base_material,
    ]
    # the softer base layer is poured on top of the cured pleats (Fig. 3-21)
    assert pours[4].solid.bounds[0][2] >= pours[3].solid.bounds[1][2] - 1e-6
    # the sensors fill their pockets and stay embedded
    pockets = sensor_pockets(act.params)
    for name, pocket in pockets.items():
        sensor = ms.part(name.removesuffix("-pocket").removesuffix("-seat"))
        assert sensor.role == "insert" and sensor.pull_direction is None
        assert sensor.volume_mm3 == pytest.approx(pocket.volume, rel=1e-6)
    text = " ".join(s.text for s in ms.steps)
    assert "bend-sensor" in text and "force-sensor" in text


def test_finger_socket_insert_leaves_through_the_socket_mouth(sets):
    ms = sets["finger"]
    ins = ms.part("socket-insert")
    mouth = tuple(ms.cast_placement[:3, :3] @ np.array([-1.0, 0.0, 0.0]))
    assert ins.pull_direction == pytest.approx(mouth)
    assert ins.withdraw_order < ms.part("outer-mold-top").withdraw_order
    # it fills the socket: the socket void inside the cast's box is covered by the insert
    from fabkit.actuators.finger import socket

    void = socket(ms.actuator.params).transform(ms.cast_placement)
    rod = ms.part("support-rod").assembled
    # what the insert leaves open is the clearance around the rod end it holds
    gap = (void - ins.assembled - rod).volume
    r, c = ms.actuator.params.inlet_diameter / 2, ms.features.clearance
    inside = (rod & void).volume / (np.pi * r**2)
    assert gap == pytest.approx(np.pi * ((r + c) ** 2 - r**2) * inside, rel=0.05, abs=0.1)


@pytest.fixture(scope="module")
def cylindrical_set():
    return make_mold_set(_build("cylindrical"), "lost-wax")


def test_cylindrical_by_lost_wax_passes_every_check(cylindrical_set):
    """Its hollow core runs through the inner tube and both endplates (inserts): mold material
    left there was locked in (the top half collided after 4.9 mm, 6 % of its volume)."""
    report = cylindrical_set.report
    assert report.passed, [c.message for c in report.failures]


def test_cylindrical_core_mandrel_fills_the_hollow_core(cylindrical_set):
    ms = cylindrical_set
    p = ms.actuator.params
    mandrel = ms.part("core-mandrel")
    base_end = tuple(ms.cast_placement[:3, :3] @ np.array([-1.0, 0.0, 0.0]))
    assert mandrel.pull_direction == pytest.approx(base_end)
    halves = [q for q in ms.parts if q.name.startswith("outer-mold-")]
    assert len(halves) == 2
    assert all(mandrel.withdraw_order < q.withdraw_order for q in halves)
    # the core, end to end, is free of mold halves and inserts, and the mandrel fills it
    core = Solid.cylinder(p.core_diameter / 2 - 0.2, p.length, axis="x", segments=48)
    core = core.transform(ms.cast_placement)
    for q in halves:
        assert (q.assembled & core).volume < 1e-6
    assert (mandrel.assembled & core).volume == pytest.approx(core.volume, rel=1e-9)
    for name in ("inner-layer", "endplate-base", "endplate-tip"):
        assert (mandrel.assembled & ms.part(name).assembled).volume < 1e-6


def test_cylindrical_wax_cores_stand_on_blind_rods(cylindrical_set):
    """Each channel is blind (one inlet): a rod half its radius enters through the inlet, runs
    to a channel diameter short of the far end and is pulled out through the inlet, which the
    wax then drains through."""
    ms = cylindrical_set
    p = ms.actuator.params
    r_ch = p.channel_diameter / 2
    inlet = tuple(ms.cast_placement[:3, :3] @ np.array([-1.0, 0.0, 0.0]))
    for name, chamber in ms.chambers:
        side = name.removeprefix("chamber-")
        rod = ms.part(f"support-rod-{side}")
        assert rod.pull_direction == pytest.approx(inlet)
        inside = (rod.assembled & chamber).volume / (np.pi * (r_ch / 2) ** 2)
        assert inside == pytest.approx(p.channel_length - p.channel_diameter, rel=0.02)
        wax = ms.part(f"wax-core-{side}").assembled
        assert (wax & rod.assembled).volume < 1e-6
        filled = (wax + rod.assembled) & chamber
        assert filled.volume == pytest.approx(chamber.volume, rel=0.01)
        halves = [q for q in ms.parts if q.name.startswith("outer-mold-")]
        assert all(rod.withdraw_order > q.withdraw_order for q in halves)


def test_a_rodless_core_mold_splits_at_the_cores_widest_section():
    """A 5.7 mm channel is too short for a blind rod, so its core mold has no rods' axes to
    split on. It splits where the lying channels are widest, their axis: at their undersides
    the top half held each channel's lower half (withdrawal, 8.6 mm^3)."""
    m = get_morphology("cylindrical")
    p = m.params_class(channel_length=5.7)
    ms = make_mold_set(m.build(p), "lost-wax")
    assert not [q for q in ms.parts if q.name.startswith("support-rod")]
    model = ms.part("core-model").assembled
    top = ms.part("core-mold-rubber-top").assembled
    wax = [ms.part(f"wax-core-{side}") for side in ("agonist", "antagonist")]
    axis = float(model.bounds[0][2]) + p.channel_diameter / 2
    assert float(top.bounds[0][2]) == pytest.approx(axis, abs=1e-6)
    assert all(w.role == "core" for w in wax)
    assert "widest section" in ms.part("core-mold-rubber-top").notes
    melt = next(s.text for s in ms.steps if s.text.startswith("Melt out"))
    assert "let it drain through the inlet(s)" in melt and "rod" not in melt
    report = verify(ms)
    assert report.passed, [c.message for c in report.failures]


@pytest.mark.parametrize("name", ["pleated", "fish_tail"])
def test_support_rods_are_the_passages_own_outline_at_any_segment_count(name):
    """A mold at 32 segments around a design made at 48: the support rods are swept from the
    passage's own section, so they do not poke into the cast (0.12-0.26 mm^3 each when they
    were cylinders rebuilt at 32)."""
    from fabkit.solid import overlap_volume

    ms = make_mold_set(_build(name), "lost-wax", segments=32)
    rods = [p.assembled for p in ms.parts if p.name.startswith("support-rod")]
    assert rods and all(overlap_volume(r, ms.cast) < 1e-4 for r in rods)  # mm^3
    assert ms.report.passed


@pytest.mark.parametrize("name", ["pleated", "fish_tail", "finger"])
@pytest.mark.parametrize("seat_depth", [0.5, 5.0])
def test_support_rods_reach_the_seat_depth_beyond_both_ports(name, seat_depth):
    """A through-passage's rod runs ``mold.seat_depth`` past each of its two ports into the
    seats. It once ran half a passage diameter short at the inlet (and as much long at the far
    end), so below a seat depth of that half diameter its end lay inside the passage and the
    printed core model was not a closed manifold."""
    from fabkit.molds.features import MoldFeatures

    act = _build(name)
    ms = make_mold_set(act, "lost-wax", MoldFeatures(seat_depth=seat_depth))
    assert ms.report.passed, [c.message for c in ms.report.failures]
    to_act = np.linalg.inv(ms.cast_placement)
    for c in act.chambers:
        rod = ms.part(f"support-rod-{c.side}" if len(act.chambers) > 1 else "support-rod")
        verts, _ = rod.assembled.transform(to_act).arrays()
        for port in c.ports:
            d = np.asarray(port.direction, float)
            reach = float(np.max((verts - np.asarray(port.position, float)) @ d))
            assert reach == pytest.approx(seat_depth, abs=1e-6), (c.name, port.name)


@pytest.mark.parametrize(("name", "through"), [("pleated", "rods' axis"), ("fish_tail", "sheet")])
def test_lost_wax_refuses_a_split_off_the_rods_or_the_sheet(name, through):
    """Off the rods' axis the rod seats are undercuts in both halves (withdrawal collided by
    0.08-640 mm^3 at 1-3 mm); the fish tail's halves clamp the sheet on its mid-plane."""
    from fabkit.errors import ValidationError
    from fabkit.molds.features import MoldFeatures

    with pytest.raises(ValidationError, match=through) as err:
        make_mold_set(_build(name), "lost-wax", MoldFeatures(split_offset=1.0))
    assert err.value.parameter == "mold.split_offset" and err.value.value == 1.0


def test_keys_hang_from_a_top_half_too_thin_for_their_sockets():
    """The pleated mold's top half above its split is 6.5 mm: 10 mm keys cannot stand in it,
    so they hang from it into sockets in the bottom half (a thinner pleated design refused the
    default 4 mm keys before). Keys that fit neither half are refused, naming the keys."""
    from fabkit.errors import ValidationError
    from fabkit.molds.features import MoldFeatures

    act = _build("pleated")
    keyless = make_mold_set(act, "lost-wax", MoldFeatures(key_height=30.0, key_count=0))
    assert keyless.report.passed
    split = keyless.part("outer-mold-top").assembled.bounds[0][2]
    ms = make_mold_set(act, "lost-wax", MoldFeatures(key_height=10.0))
    assert ms.report.passed, [c.message for c in ms.report.failures]
    top = ms.part("outer-mold-top").assembled
    assert top.bounds[0][2] == pytest.approx(split - 10.0, abs=1e-6)  # the keys' tips
    assert len(top.components()) == 1  # fused to their half
    with pytest.raises(ValidationError, match="no room for the 30 mm keys") as err:
        make_mold_set(act, "lost-wax", MoldFeatures(key_height=30.0))
    assert err.value.parameter == "mold.key_height"


@pytest.fixture(scope="module")
def bidirectional_set():
    from fabkit.actuators.pleated import PleatedParams
    from fabkit.actuators.pleated import build as build_pleated

    act = build_pleated(PleatedParams(variant="bidirectional", thickness=33.2), segments=32)
    assert act.check() == []
    return make_mold_set(act, "lost-wax", segments=32)


def test_bidirectional_pleated_is_poured_on_end_so_both_sides_fill(bidirectional_set, monkeypatch):
    """The bidirectional segment's constraint layer (made beforehand) spans the body between
    its two sides. Poured flat, the lower side lay sealed under it: no silicone could reach it
    (the pour-access check). Poured on end, as the fish tail is, the mold splits on the
    layer's mid-plane and both sides fill from the top; every check passes."""
    import fabkit.molds.lost_wax as lost_wax

    ms = bidirectional_set
    assert ms.report.passed, [c.message for c in ms.report.failures]
    # split on the layer: each half holds one side's pleats
    assert {p.name for p in ms.parts if p.name.startswith("outer-mold-")} == {
        "outer-mold-agonist",
        "outer-mold-antagonist",
    }
    act = ms.actuator
    monkeypatch.setattr(lost_wax, "_clamped_sheet", lambda actuator: None)
    flat = verify(lost_wax.make(act, segments=32))
    assert not flat.check("pour-access").passed
    assert "pleated-body" in flat.check("pour-access").message


@pytest.mark.parametrize(
    ("name", "kw"),
    [
        ("pleated", {}),
        ("pleated", {"variant": "bidirectional", "thickness": 33.2}),
        ("fish_tail", {}),
        ("finger", {}),
        ("cylindrical", {}),
    ],
)
def test_every_wax_core_reaches_the_core_molds_top(name, kw):
    """The wax is poured into the rubber core mold from its open top: each core's far face
    must lie in that top, or the core is sealed in rubber."""
    from fabkit.molds.core_layout import core_mold_layout
    from fabkit.molds.openings import INSET_MM

    m = get_morphology(name)
    act = m.build(m.params_class(**kw), segments=32)
    ms = make_mold_set(act, "lost-wax", segments=32)
    rubber_top = ms.part("core-mold-rubber-top").assembled.bounds[1][2]
    back = np.linalg.inv(ms.cast_placement)

    def chamber_of(part):  # wax-core-SIDE / support-rod-SIDE, or the only chamber
        return next(c for c in act.chambers if len(act.chambers) == 1 or part.name.endswith(c.side))

    cast = [p for p in ms.parts if p.stage == "cast"]
    waxes = [(chamber_of(p), p.assembled) for p in cast if p.role == "core"]
    rods = [
        (p.assembled, p.pull_direction, chamber_of(p).name, ())
        for p in cast
        if p.name.startswith("support-rod")
    ]
    moves = core_mold_layout(waxes, rods, back, ms.features)
    assert len(moves) == len(act.chambers)
    for (chamber, core), move in zip(waxes, moves, strict=True):
        # (a round core's flat rises a hair over its crown: openings.INSET_MM)
        assert core.transform(move).bounds[1][2] == pytest.approx(rubber_top, abs=INSET_MM + 1e-6)
        # far face up: the chamber's direction turned to +z
        up = move[:3, :3] @ ms.cast_placement[:3, :3] @ np.asarray(chamber.direction)
        assert up == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)


def test_stacked_wax_cores_lie_side_by_side_in_the_core_mold(bidirectional_set):
    """In one rubber block the lower core would be sealed under the upper one: no wax could
    reach it. The core mold holds them side by side, each far face flush with the top."""
    ms = bidirectional_set
    model = ms.part("core-model").assembled
    top, mid = model.bounds[1][2], float(np.mean(model.bounds[:, 1]))
    sides = [[q for q in model.components() if (q.bounds[0][1] > mid) == up] for up in (0, 1)]
    assert all(sides)
    assert max(q.bounds[1][1] for q in sides[0]) < min(q.bounds[0][1] for q in sides[1])
    for side in sides:  # each core reaches the rubber's top
        assert max(q.bounds[1][2] for q in side) == pytest.approx(top)
    volumes = [sum(q.volume for q in side) for side in sides]
    assert volumes[0] == pytest.approx(volumes[1], rel=1e-6)


def test_lost_wax_refuses_a_chamber_without_a_port():
    """The ribbed segment's channels are pierced after casting (Process 3.1 step 9): a wax core
    there could be neither held nor melted out."""
    from fabkit.errors import ValidationError

    with pytest.raises(ValidationError, match="no port") as err:
        make_mold_set(_build("ribbed"), "lost-wax")
    assert err.value.hint == (
        "choose process 'lamination': [design] process in a spec, --process on mold export"
    )


def _drilled_pleated():
    """The default pleated segment with a blind 3 mm hole drilled into its body from the base
    face, above the chambers (a hole no morphology has: the mold must handle it from the
    actuator's declared bore alone)."""
    from dataclasses import replace

    act = _build("pleated")
    body = act.parts[0]
    tool = Solid.cylinder(1.5, 7.0, axis="x", base=(-1.0, 12.0, 19.0), segments=24)
    hole = tool & Solid.box_between((0.0, -50.0, -50.0), (10.0, 50.0, 50.0))
    drilled = replace(act, parts=(replace(body, solid=body.solid - tool), *act.parts[1:]))
    return drilled, hole


def test_a_declared_bore_gets_a_pin_and_an_undeclared_one_fails_withdrawal():
    """Mold material in a blind hole is locked in by the rubber around it: without a declared
    bore the withdrawal check fails (it sweeps ~9 mm^3 of cast, 0.006 % of the mold half);
    declared as a 'form' bore, the mold gets a pin of the hole's own outline, pulled out of
    its mouth, and every check passes."""
    from dataclasses import replace

    from fabkit.actuators.base import Bore
    from fabkit.molds.verify import WITHDRAW_LIMIT_MM3, MoldCheckError

    drilled, hole = _drilled_pleated()
    assert drilled.check() == []
    locked = make_mold_set(drilled, "lost-wax")
    failed = {c.name: c for c in locked.report.failures}
    assert set(failed) == {"withdrawal"}
    assert failed["withdrawal"].value > 100 * WITHDRAW_LIMIT_MM3
    with pytest.raises(MoldCheckError, match="withdrawal failed: outer-mold-") as err:
        locked.report.raise_for_failures("drilled", hint="nothing was written")
    assert "declare as a Bore" in err.value.hint  # the check's remedy, before the fallback

    bored = replace(drilled, bores=(Bore("hole", hole, (-1.0, 0.0, 0.0), "form", "test"),))
    ms = make_mold_set(bored, "lost-wax")
    assert ms.report.passed, [c.message for c in ms.report.failures]
    pin = next(p for p in ms.parts if p.name == "hole-insert")
    assert pin.pull_direction == pytest.approx((-1.0, 0.0, 0.0))
    # the pin fills the hole exactly and reaches out of the block to be pulled
    placed = ms.assembled_parts()["hole-insert"]
    in_hole = placed & hole.transform(ms.cast_placement)
    assert in_hole.volume == pytest.approx(hole.volume, rel=1e-9)
    assert placed.volume > 2 * hole.volume


def test_lost_wax_refuses_a_design_without_a_chamber():
    """The hand is a printed palm (its fingers are finger designs): nothing to cast."""
    from fabkit.errors import ValidationError

    with pytest.raises(ValidationError, match="has none") as err:
        make_mold_set(_build("hand"), "lost-wax")
    assert err.value.parameter == "process"
    assert "fabkit actuator export hand" in err.value.hint


@pytest.mark.parametrize(
    "name",
    [pytest.param("fish_tail", marks=pytest.mark.slow), "finger"],  # the fish: 15-28 s
)
def test_cli_export_and_check_round_trip(tmp_path, name):
    out = tmp_path / name
    runner = CliRunner()
    result = runner.invoke(
        cli, ["mold", "export", name, "--process", "lost-wax", "--out", str(out), "--json"]
    )
    assert result.exit_code == 0, result.output
    manifest = json.loads(result.output)
    assert all(c["passed"] for c in manifest["checks"].values())
    result = runner.invoke(cli, ["mold", "check", str(out), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["passed"] and set(report["checks"]) == set(CHECK_NAMES)
    # the re-read check sees what the export saw, the plug bores the wax holds included
    assert report["checks"]["cores-match-chambers"]["value"] == pytest.approx(
        manifest["checks"]["cores-match-chambers"]["value"], abs=1e-6
    )


@pytest.mark.parametrize("channel_thickness", [1.0, 5.0])
def test_fish_tail_wax_holds_the_plug_bores(channel_thickness):
    """The priming plugs go in after casting, so the wax fills their bores as well as the
    chambers (thesis 4.5). The cores check compares the wax with both: it counted the bores'
    564 mm^3 as a mismatch (0.53 % at the default, 3.3 % and a failure with 0.5 mm hollow
    sections). Those are refused now: 20 of their 26 wax regions had no 1 mm opening
    (pour-access). The thinnest the rules allow, 1 mm (fabkit.casting.MIN_POUR_OPENING_MM),
    casts, and its cores match as the default's do."""
    m = get_morphology("fish_tail")
    act = m.build(m.params_class(channel_thickness=channel_thickness), segments=32)
    ms = make_mold_set(act, "lost-wax", segments=32)
    assert [name for name, _ in ms.core_spaces] == ["plug-agonist", "plug-antagonist"]
    report = ms.report
    assert report.passed, [c.message for c in report.failures]
    assert report.check("cores-match-chambers").value < 1e-3


# Pleated designs off round numbers. Fuzz runs (random pleat counts, lengths and channel
# thicknesses, 48 segments) found them failing the closed-manifold and overlap checks: distinct
# vertices closer than float32 resolution merge in an STL reader into non-manifold edges. The
# causes, each fixed at the source:
# - end faces built to meet landing ~1e-9 mm apart: the end walls overhang and are trimmed;
# - the hull of eight spheres behind each channel pocket triangulates its fillets into fans of
#   long, nearly coplanar triangles that the centre channel and the rods cut at grazing angles:
#   the pockets are meshed exactly (``pleated._pocket``);
# - a through-rod cut with the chamber gave the body's channel a second triangulation of the
#   chamber's surface (phantom chamber-vs-body overlap): the chamber is built past the end faces,
#   cut from the body and trimmed with it;
# - the cast and the wax meeting face for face on the chamber walls left zero-volume shells in
#   the outer mold: the cavity is cut without them.
FIXED_OFF_ROUND = (
    dict(pleat_count=8, length=117.95580913582201, channel_thickness=3.0005220753306237),
    dict(pleat_count=9, length=108.44472539101655, channel_thickness=1.7753297509686423),
    # the pocket fillet fan vs the centre channel (the actuator's own check failed)
    dict(pleat_count=10, length=101.46004454481742, channel_thickness=3.941701073690054),
    # outer-mold-top defects at a pocket fillet
    dict(pleat_count=12, length=118.73523729560083, channel_thickness=3.09216667098377),
)
#: More designs from the fuzz runs (rod-and-chamber overlap; outer-mold-bottom at the pocket
#: tops; zero-volume shells of the cast-wax union), slower to run all.
MORE_OFF_ROUND = (
    dict(pleat_count=8, length=125.85881566229776, channel_thickness=2.244699514356295),
    dict(pleat_count=10, length=100.71569996503871, channel_thickness=1.9325185039476274),
    dict(pleat_count=7, length=84.69297933871175, channel_thickness=1.5708686913050158),
    dict(pleat_count=8, length=85.47443136471797, channel_thickness=3.062005210381191),
    dict(pleat_count=8, length=92.4108185540324, channel_thickness=3.3739420279743917),
)


def _pleated_molds_verify(kw) -> bool:
    m = get_morphology("pleated")
    act = m.build(m.params_class(**kw))
    return act.check() == [] and make_mold_set(act, "lost-wax").report.passed


@pytest.mark.slow
@pytest.mark.parametrize(
    "kw", FIXED_OFF_ROUND, ids=[f"{kw['pleat_count']}-pleats" for kw in FIXED_OFF_ROUND]
)
def test_pleated_molds_off_round_numbers_verify(kw):
    assert _pleated_molds_verify(kw)


@pytest.mark.slow
@pytest.mark.parametrize(
    "kw",
    MORE_OFF_ROUND,
    ids=[f"{kw['pleat_count']}-pleats-{kw['length']:.0f}" for kw in MORE_OFF_ROUND],
)
def test_more_pleated_molds_off_round_numbers_verify(kw):
    assert _pleated_molds_verify(kw)


#: Off-round pleated designs from a fuzz run (seed 1, +-7 % on ~40 % of the float parameters):
#: the body's pleat blocks had their lower arcs' ends ~3e-9 mm off the web's top face (the kernel
#: snaps profile coordinates to its grid; outer-mold-bottom: 228 defective edges) and the web's
#: bottom an ulp off the constraint layer's face (outer-mold-top: 10 defective edges, coverage
#: 75 %). The body is now one extruded outline with its bottom drawn at 0
#: (``pleated._silhouette``).
#: (the designs of tests/actuators/test_pleated_pocket.py's actuator-level test; the first two
#: failed the outer-mold halves)
PLEATED_FUZZ = {
    k: v
    for k, v in json.loads(
        (Path(__file__).resolve().parents[1] / "data" / "pleated_off_round.json").read_text()
    ).items()
    if k in ("web-floor", "web-radius")
}


@pytest.mark.slow
@pytest.mark.parametrize("kw", PLEATED_FUZZ.values(), ids=["outer-mold-bottom", "outer-mold-top"])
def test_pleated_molds_off_round_sections_verify(kw):
    assert _pleated_molds_verify(kw)


#: Off-round fish tails from a fuzz run (seed 1). The fin outline's kink, where the centre
#: constraint leaves the body, is drawn in the body's back face; the kernel snapped it to its
#: polygon grid, ~3e-9 mm off that face: inside, the tail body had 18 defective edges; outside,
#: the cast-film union left a sliver in the outer mold halves (12 or 20 defective edges). The
#: kink and the face are now made at one coordinate (``fish_tail.build``).
FISH_OFF_ROUND = (
    # outer-mold-agonist: 20 defective edges
    dict(
        body_length=143.78219505917028,
        head_width=58.13201851351915,
        centre_channel_diameter=3.8153751821194395,
        plug_length=9.304926938935873,
        film_thickness=0.49481086304725624,
    ),
    # the tail body: 18 defective edges
    dict(body_length=147.3),
    # core-mold-lid (now the plate, without vents): 6 defective edges where its top face cut
    # the union of 23 coaxial vents (one per enclosed wax section, all at one point)
    dict(
        head_height=85.37263131926039,
        peduncle_width=24.65436190768508,
        corner_radius=5.69495566182366,
        front_wall=18.693598992143812,
        skin=1.9364440922341128,
        inner_wall=1.900699873239939,
        centre_channel_diameter=3.9754680005279353,
        plug_length=9.487145068856936,
        film_margin=2.9781274690249795,
        film_start=7.972210872530317,
        fin_span=153.9505625931378,
        head_margin=3.2057585022937287,
        head_hole_diameter=6.24042196821813,
        min_wall=0.8237110837393301,
    ),
)
#: More from the same run (outer-mold-agonist: 12 defective edges; tail body), slower to run all.
MORE_FISH_OFF_ROUND = (
    dict(
        body_length=151.80049975146216,
        head_width=61.54162808172204,
        inner_wall=1.9395332848053968,
        fillet=1.0430568725122593,
        centre_channel_diameter=4.138468531425304,
        film_margin=3.0001560190093928,
        fin_length=80.03396386791279,
        fin_span=160.63602495827234,
        fin_fork_depth=29.757720194872203,
        head_inset=2.957749153990547,
    ),
    dict(
        body_length=160.34341165569737,
        head_height=87.89195933553763,
        skin=2.024522569720197,
        plug_diameter=5.783901577776177,
        film_margin=3.0204954797830244,
        fin_span=158.63274051299823,
        head_margin=2.9956712785941484,
        head_hole_diameter=5.616529323899483,
    ),
    dict(
        body_length=156.69475611731534,
        rib_thickness=5.863835225292427,
        inner_wall=2.0887563326973733,
        plug_length=10.69048609527333,
        film_margin=3.0506639720755087,
        film_start=8.209304238646776,
        fin_fork_depth=29.66183841583337,
        head_inset=3.110299767057052,
    ),
)


def _fish_molds_verify(kw) -> bool:
    m = get_morphology("fish_tail")
    act = m.build(m.params_class(**kw))
    return act.check() == [] and make_mold_set(act, "lost-wax").report.passed


@pytest.mark.slow
@pytest.mark.parametrize("kw", FISH_OFF_ROUND, ids=["mold-20", "body-18", "lid-6"])
def test_fish_tail_molds_off_round_numbers_verify(kw):
    assert _fish_molds_verify(kw)


@pytest.mark.slow
@pytest.mark.parametrize(
    "kw", MORE_FISH_OFF_ROUND, ids=[f"{kw['body_length']:.1f}" for kw in MORE_FISH_OFF_ROUND]
)
def test_more_fish_tail_molds_off_round_numbers_verify(kw):
    assert _fish_molds_verify(kw)


# Designs from a lost-wax fuzz of the finger and the ribbed segment (110 of 180 fuzzed fingers
# failed before). Causes, fixed at the source: Solid.box_between put faces up to 3 ulps off
# its corners; the finger's base block top was an exact box face beside the pleats' grid-snapped
# profile top; the finger's sensor inserts were rebuilt at the mold's segment count, another
# polygon than the pocket cut at the actuator's.
FUZZED_LOST_WAX = (
    ("finger", dict(base_layer_thickness=3.7358745868523235), 48),
    ("finger", {}, 32),
)


@pytest.mark.parametrize(("name", "kw", "segments"), FUZZED_LOST_WAX, ids=["finger-base", "32"])
def test_fuzzed_lost_wax_designs_verify(name, kw, segments):
    m = get_morphology(name)
    act = m.build(m.params_class(**kw))
    assert act.check() == []
    report = make_mold_set(act, "lost-wax", segments=segments).report
    assert report.passed, [c.message for c in report.failures]


def test_a_pocket_insert_is_glued_in_before_the_pour_that_reaches_it():
    from fabkit.molds.lost_wax_steps import _closing_pour

    insert = Solid.box_between((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    far = Solid.box_between((10.0, 10.0, 10.0), (11.0, 11.0, 11.0))
    touching = Solid.box_between((1.0, 0.0, 0.0), (2.0, 1.0, 1.0))  # face to face
    layers = [[(None, touching)], [(None, far)], [(None, touching)]]
    assert _closing_pour(layers, [(None, insert)]) == [2]  # the first pour does not count
    assert _closing_pour(layers[:2], [(None, insert)]) == [1]  # none reaches it: the second


@pytest.mark.parametrize(
    ("name", "kw"),
    [("pleated", {}), ("fish_tail", {}), ("finger", {}), ("cylindrical", {})],
)
def test_the_printed_core_model_is_one_closed_body_per_core(name, kw):
    """The core model is printed as one part per wax core, its rod included: a core cut by its
    rod and the rod added back would be pieces a hair apart (the pleated model was 11)."""
    m = get_morphology(name)
    act = m.build(m.params_class(**kw), segments=32)
    ms = make_mold_set(act, "lost-wax", segments=32)
    model = ms.part("core-model").assembled
    bodies = model.components()
    assert len(bodies) == len(act.chambers)
    assert all(b.volume > 0 for b in bodies)
    assert model.stl_edge_defects() == 0


@pytest.mark.parametrize(
    ("name", "with_cores", "on_a_layer"),
    [
        ("fish_tail", ["centre-constraint", "head-constraint"], []),
        ("finger", [], ["constraint-film"]),
        ("cylindrical", ["inlet-agonist", "inlet-antagonist", "inner-layer"], []),
        ("pleated", [], []),
    ],
)
def test_the_steps_say_where_each_embedded_part_goes(name, with_cores, on_a_layer):
    """A part that stays in the cast is laid in with the wax cores when the first pour reaches
    under it (the fish tail's centre film, the cylindrical segment's inlets and inner layer), or
    on the cured layer before the pour that covers it (the finger's film, Fig. 3-21 d; the fish
    tail's head constraint, which nothing else holds). The steps named neither."""
    m = get_morphology(name)
    ms = make_mold_set(m.build(m.params_class(), segments=32), "lost-wax", segments=32)
    close = next(s.text for s in ms.steps if s.text.count("Lay the wax core"))
    laid = " ".join(s.text for s in ms.steps if "on the cured layer" in s.text)
    for part in with_cores:
        assert part in close and part not in laid
    for part in on_a_layer:
        # laid bare, threaded over the rods (the fish tail's head constraint), or with the
        # sensors glued onto it first (the finger's film)
        assert (
            f"Lay the {part} on the cured layer" in laid
            or f"thread the {part} over the rods by its holes, lay it on the cured layer" in laid
            or f"onto the {part} (Fig. 3-21 d), their leads taped along it to its end at the "
            "base, and lay it, sensors up, on the cured layer"
            in laid
        )
    if name == "fish_tail":  # over the rods' ends once the cores lie in the half
        assert (
            "with their rods and the centre-constraint into one mold half, thread the "
            "head-constraint over the rods' ends by its holes, its tabs in the half's slots, and "
            "fit the rod-bridge" in close
        )
    if name == "finger":  # the sensors' leads leave the cast at the base, not inside it
        assert "hold the leads up out of the mold there" in laid
        assert part not in close
    if not with_cores:
        assert "Lay the wax core(s) with their rods into" in close


def test_the_head_constraint_is_held_by_its_tabs_in_one_pour(sets):
    """Thesis 3.3.3.2 step C: the head constraint is combined with the mold halves and poured
    over in one go (D). Its acetal (1.41 g/cm^3) would sink in the 0.93 g/cm^3 bubble mix, so
    its two tabs run out through the skin into slots of both halves, which close on them; the
    pour runs down past its edge. Before, it was laid on a cured first pour (two pours)."""
    from fabkit.molds.lost_wax import _floating_parts

    ms = sets["fish_tail"]
    act, p = ms.actuator, ms.actuator.params
    head = ms.part("head-constraint").assembled
    cast = ms.cast
    # the tabs stand head_tab_reach out of the skin where they leave it, and out of the cast
    # (the pour frame's x is the tail's z)
    reach = p.half_extents(p.head_inset)[1] + p.head_tab_reach
    assert head.bounds[0][0] == pytest.approx(-reach) and head.bounds[1][0] == pytest.approx(reach)
    assert head.bounds[0][0] < cast.bounds[0][0] and head.bounds[1][0] > cast.bounds[1][0]
    # each tab lies across the split: both halves hold it, from above and from below
    outside = head - Solid.box_between(cast.bounds[0] - [0, 1, 1], cast.bounds[1] + [0, 1, 1])
    assert len(outside.components()) == 2
    for half in ("outer-mold-agonist", "outer-mold-antagonist"):
        mold = ms.part(half).assembled
        for d in ((0, 0, 0.05), (0, 0, -0.05)):
            assert (outside.translate(d) & mold).volume > 0, (half, d)
    # nothing is left floating: one pour, with the sheet in place
    parts = ms.assembled_parts()
    rods = [parts[n] for n in parts if n.startswith("support-rod")]
    wax = Solid.union_all(parts[n] for n in parts if n.startswith("wax-core"))
    embedded = [(act.part(n), parts[n]) for n in ("centre-constraint", "head-constraint")]
    body = next(q for q in ms.pours if q.name == "tail-body")
    assert _floating_parts(embedded, "centre-constraint", cast, [*rods, wax], body.material) == (
        [],
        [],
    )
    text = " ".join(s.text for s in ms.steps)
    assert "slowly beside one edge of the head-constraint: the rubber runs down past it" in text
    assert "cured layer" not in text and "pull out the 2 support rods" in text


def test_a_sheet_nothing_holds_splits_the_pour_under_it():
    """The mechanism for an embedded part nothing holds (no design makes one since the fish
    tail's head constraint has tabs): the first pour stops at its underside, and a pour of the
    same rubber, named after the part, closes over it once it lies on the cured layer."""
    from fabkit.actuators.base import Part
    from fabkit.molds.lost_wax import _split_under

    block = Solid.box_between((0, 0, 0), (40, 40, 40))
    sheet = Solid.box_between((10, 10, 20), (30, 30, 21))
    body = Part("body", block - sheet, "dragon-skin-10", "soft-body")
    layers, finishing = _split_under(
        [[(body, body.solid)]], [(Part("sheet", sheet, "acetal", "film"), sheet)]
    )
    assert [[p.name for p, _ in layer] for layer in layers] == [["body"], ["body-over-sheet"]]
    (_, lower), (_, upper) = layers[0][0], layers[1][0]
    assert lower.bounds[1][2] == pytest.approx(20.0) and upper.bounds[0][2] == pytest.approx(20.0)
    assert lower.volume + upper.volume == pytest.approx(body.solid.volume, rel=1e-9)
    assert finishing == {1: ("body", ["sheet"])}


def test_a_light_loose_part_gets_a_note_and_a_held_one_nothing():
    from fabkit.actuators.base import Part
    from fabkit.molds.lost_wax import _floating_parts

    cast = Solid.box_between((0, 0, 0), (40, 40, 40))
    plate = Solid.box_between((10, 10, 20), (30, 30, 21))
    post = Solid.box_between((19, 19, 0), (21, 21, 20))  # under the plate, touching it
    light = [(Part("float", plate, "glass-bubbles", "film"), plate)]
    heavy = [(Part("sheet", plate, "acetal", "film"), plate)]
    assert _floating_parts(heavy, None, cast, [], "dragon-skin-10") == (heavy, [])
    sinking, notes = _floating_parts(light, None, cast, [], "dragon-skin-10")
    assert sinking == [] and "float" in notes[0] and "lighter than the rubber" in notes[0]
    assert _floating_parts(heavy, None, cast, [post], "dragon-skin-10") == ([], [])


def test_the_pour_fills_past_a_head_constraint_at_its_narrowest_margin():
    """At head_margin = 1 mm (the rule's bound, MIN_POUR_OPENING_MM) the one body pour still
    runs down past the head constraint's edge and fills under it (pour-access, trapped air);
    below it the design is refused by name."""
    from fabkit.errors import ValidationError

    m = get_morphology("fish_tail")
    ms = make_mold_set(m.build(m.params_class(head_margin=1.0)), "lost-wax")
    report = verify(ms)
    assert report.passed, [c.message for c in report.failures]
    with pytest.raises(ValidationError, match="runs down past its edge") as info:
        m.params_class(head_margin=0.9)
    assert info.value.parameter == "fish_tail.head_margin"


def test_the_wax_core_molds_split_lies_on_the_sections_straight_sides():
    """The rubber core mold splits on the rods' axes, the centre channel's. At body_length =
    135.8 mm the last section's corner arc starts 0.44 mm under the default 8 mm offset: its
    lower half held the arc's start and locked the core model in (withdrawal, 0.125 mm^3).
    The design is refused by name; the offset moved onto the straight sides casts."""
    from fabkit.errors import ValidationError

    m = get_morphology("fish_tail")
    with pytest.raises(ValidationError, match="sides are straight") as info:
        m.params_class(body_length=135.8)
    assert info.value.parameter == "fish_tail.centre_channel_offset"
    assert "6.25 to 7.56 mm" in str(info.value)
    ms = make_mold_set(
        m.build(m.params_class(body_length=135.8, centre_channel_offset=7.5)), "lost-wax"
    )
    report = verify(ms)
    assert report.passed, [c.message for c in report.failures]


def test_the_thinnest_wax_tube_in_a_plug_bore_casts():
    """The wax core fills each plug bore as a tube on the support rod. At plug_diameter 4.2 mm
    on the 4 mm channel (the bound before) it was 0.1 mm thick, which the trapped-air grid read
    as ten bubbles; the bound is now a 0.5 mm tube (PLUG_WAX_WALL_MM), and that one casts."""
    from fabkit.actuators.fish_tail import PLUG_WAX_WALL_MM

    m = get_morphology("fish_tail")
    p = m.params_class(plug_diameter=4.0 + 2 * PLUG_WAX_WALL_MM)
    report = verify(make_mold_set(m.build(p), "lost-wax"))
    assert report.passed, [c.message for c in report.failures]


@pytest.mark.parametrize(
    ("name", "casts", "refused"),
    [
        ("pleated", {"centre_channel_diameter": 0.8}, {"centre_channel_diameter": 0.3}),
        ("finger", {"fillet": 1.35}, {"fillet": 1.49}),
    ],
)
def test_the_pleat_core_molds_split_lies_above_the_floor_fillets(name, casts, refused):
    """The rubber core mold splits on the centre channel's axis, CENTRE_LIFT_MM + d/2 above the
    pleat channels' floors. Under the end of the floors' fillets the top half held their
    start (withdrawal: 1.7 mm^3 at pleated centre_channel_diameter 0.3, 0.15 mm^3 at finger
    fillet 1.49). At the bound (axis = fillet) the set casts; past it the rules refuse it."""
    from fabkit.errors import ValidationError

    m = get_morphology(name)
    with pytest.raises(ValidationError, match="floors' fillets must end below it") as info:
        m.params_class(**refused)
    assert info.value.parameter == f"{name}.fillet"
    report = make_mold_set(m.build(m.params_class(**casts)), "lost-wax").report
    assert report.passed, [c.message for c in report.failures]


def test_a_blind_chamber_has_no_back_hole_to_plug(cylindrical_set):
    """The cylindrical channels are blind: their rods enter through the inlets and leave the
    same way, and there is no back hole to plug (the sheet told both before)."""
    ms = cylindrical_set
    for side in ("agonist", "antagonist"):
        assert ms.part(f"support-rod-{side}").notes == (
            f"pulled out through the inlet-{side} after melt-out"
        )
    text = " ".join(s.text for s in ms.steps)
    assert "back hole" not in text
    assert ms.steps[-1].section == "3.3 step 13"
    assert ms.steps[-2].section == "3.3 step 11"


def test_the_finger_sensors_go_in_after_the_wax_is_out(sets):
    """Fig. 3-21: the wax is melted and cooked out of the first layer, the piece goes back into
    its mold, and only then are the sensors glued onto the film and the base layer poured. The
    sheet melted the wax out at the end, through the sensors (oven above 63 degC, boiling
    water). The base-layer pour has no wax or rod in place."""
    ms = sets["finger"]
    text = [s.text for s in ms.steps]
    glue = next(i for i, t in enumerate(text) if "Glue the bend-sensor and force-sensor" in t)
    melt = next(i for i, t in enumerate(text) if t.startswith("Melt out the wax core"))
    cook = next(i for i, t in enumerate(text) if t.startswith("Cook out"))
    back = next(i for i, t in enumerate(text) if t.startswith("Put the rubber piece"))
    assert melt < cook < back < glue
    assert "onto the constraint-film" in text[glue] and "base-layer and let it cure" in text[glue]
    assert not any(t.startswith("Melt out") for t in text[glue:])
    base = next(p for p in ms.pours if p.name == "base-layer")
    assert set(base.removed) == {"wax-core", "support-rod"}
    body = next(p for p in ms.pours if p.name == "pleated-body")
    assert body.removed == ()


@pytest.mark.parametrize(
    ("name", "words"),
    [("fish_tail", "centre-constraint's mid-plane"), ("finger", "support rods' axes")],
)
def test_the_steps_say_where_the_halves_split_in_words(sets, name, words):
    """The fish tail's halves part along y, through its centre film: "split at z = 0.00 mm"
    (the split frame's height) named no axis of its files."""
    text = next(s.text for s in sets[name].steps if "close the other half" in s.text)
    assert f"(split through the {words})" in text
    assert "split at z" not in text


def test_pours_are_numbered_in_the_order_they_are_made(cylindrical_set):
    """The parts made beforehand in the tray come first; every pour has its own number (the
    cylindrical segment's three tray pours were all #0, and so were their file prefixes)."""
    pours = sorted(cylindrical_set.pours, key=lambda p: p.order)
    assert [p.order for p in pours] == list(range(1, len(pours) + 1))
    stages = [p.stage for p in pours]
    assert stages[:3] == ["premade-tray"] * 3 and stages[-1] == "cast"


def test_the_opening_step_names_the_mold_parts_in_withdraw_order(sets):
    """The order the withdrawal check proves was only in the manifest."""
    ms = sets["fish_tail"]
    text = next(s.text for s in ms.steps if s.text.startswith("Open the mold: remove the"))
    mold = sorted(
        (p for p in ms.stage_parts("cast") if p.role == "mold" and p.withdraw_order > 0),
        key=lambda p: p.withdraw_order,
    )
    names = [p.name for p in mold]
    listed = ", ".join(names[:-1]) + " and " + names[-1]
    assert f"remove the {listed}, in that order" in text


def test_both_acetal_constraints_get_laser_cutting_outlines(sets):
    """Thesis 3.6.1.2: "Both constraint layers are laser-cut" from 0.5 mm acetal. The package
    has each one's outline lying flat (the centre constraint's was its 160 x 0.5 mm edge), its
    area the sheet's face, with the head constraint's two inlet holes, and a step to cut them."""
    from fabkit.molds.export import package_files

    ms = sets["fish_tail"]
    files, manifest = package_files(ms)
    listed = {p["name"]: p.get("outline_files") for p in manifest["parts"]}
    for name, holes in (("centre-constraint", 0), ("head-constraint", 2)):
        assert listed[name] == [f"film/{name}.dxf", f"film/{name}.svg"]
        solid = ms.part(name).solid
        loops = solid.sheet_outline()
        area = sum(
            0.5 * float(np.sum(x * np.roll(y, -1) - y * np.roll(x, -1)))
            for x, y in (q.T for q in loops)
        )
        assert len(loops) == 1 + holes
        assert area == pytest.approx(solid.volume / ms.actuator.params.film_thickness, rel=1e-6)
        assert files[f"film/{name}.dxf"].count(b"POLYLINE") == 1 + holes
    # nothing else of the tail is cut from sheet (the rods and plugs are bought)
    assert {n for n, f in listed.items() if f} == {"centre-constraint", "head-constraint"}
    cut = next(s.text for s in ms.steps if s.text.startswith("Laser-cut"))
    assert "the centre-constraint and the head-constraint from 0.5 mm Acetal sheet" in cut
    lay = next(s.number for s in ms.steps if "Lay the wax core" in s.text)
    assert next(s.number for s in ms.steps if s.text.startswith("Laser-cut")) == lay - 1


def test_the_fish_tail_is_primed_by_its_pump_after_the_inlets_are_connected(sets):
    """Thesis 3.6.1 / 4.5: the pump's outlets attach to the body and the chambers fill by
    running the self-priming pump with the plugs out; the plugs go in last. The sheet had the
    priming before the inlet tubing was glued in."""
    texts = [s.text for s in sets["fish_tail"].steps]
    tubing = next(i for i, t in enumerate(texts) if t.startswith("Glue silicone tubing"))
    prime = next(i for i, t in enumerate(texts) if "self-priming pump" in t)
    assert prime == tubing + 1 == len(texts) - 1
    assert "insert the plug-agonist and plug-antagonist" in texts[prime]
    # without plugs (the finger) the tubing is still the last step; the sizes are the bores'
    assert "of 4 mm outer diameter (the inlet's bore)" in texts[tubing]
    finger = sets["finger"].steps
    assert finger[-1].text.startswith("Glue silicone tubing of 2 mm outer diameter")
    assert "Plug the back hole with 2.5 mm silicone cord" in finger[-2].text


def test_the_finger_mold_is_closed_again_with_its_socket_insert(sets):
    """The socket insert comes off for melt-out (Fig. 3-21) but reaches into the base layer's
    pour: closing the mold "as before, without the wax core and the rod" left it out, and the
    Ecoflex would fill the socket and run out through the mold's end wall."""
    ms = sets["finger"]
    insert = ms.part("socket-insert").assembled
    base = next(q for q in ms.pours if q.name == "base-layer")
    near = Solid.box_between(insert.bounds[0] - 0.05, insert.bounds[1] + 0.05)
    assert (near & base.solid).volume > 0  # the insert bounds the base layer's pour
    again = next(s.text for s in ms.steps if s.text.startswith("Put the rubber piece"))
    assert "refit the socket-insert and close it as before" in again


def test_the_steps_stand_the_fish_tail_mold_clear_of_its_fin(sets):
    """The fin hangs below the mold (it leaves through the split): the mold cannot stand on the
    bench. The steps give blocks taller than the overhang, measured on the parts."""
    from fabkit.molds.lost_wax_steps import STAND_CLEARANCE_MM

    ms = sets["fish_tail"]
    film = ms.part("centre-constraint").assembled
    molds = [p.assembled for p in ms.stage_parts() if p.role == "mold"]
    hang = min(m.bounds[0][2] for m in molds) - film.bounds[0][2]
    assert hang > 50.0
    close = next(s.text for s in ms.steps if "Lay the wax core" in s.text)
    assert f"hangs {hang:.0f} mm below the mold" in close
    assert f"at least {hang + STAND_CLEARANCE_MM:.0f} mm tall, one under each half" in close
    # a mold with nothing hanging below it says nothing of the kind
    assert "hangs" not in " ".join(s.text for s in sets["finger"].steps)


def test_the_first_pour_stops_where_the_later_layer_begins(sets):
    """The mix is weighed with 10 % over and the mold is open-topped: a first pour filled to
    the rim leaves no room for the layer poured on it (the finger's 4 mm base layer, Fig. 3-21).
    The step gives the depth to leave free, measured on the pours."""
    ms = sets["finger"]
    body, base = (next(q for q in ms.pours if q.name == n) for n in ("pleated-body", "base-layer"))
    free = base.solid.bounds[1][2] - body.solid.bounds[1][2]
    assert free == pytest.approx(ms.actuator.params.base_layer_thickness, abs=0.05)
    pour = next(
        s.text for s in ms.steps if s.text.startswith(f"Pour {body.volume_mm3 / 1e3:.1f} ml")
    )
    assert f"up to {free:.1f} mm below the mold's rim (the base-layer fills the rest" in pour
    # one pour alone fills to the rim: the fish tail's step names no depth
    assert "below the mold's rim" not in " ".join(s.text for s in sets["fish_tail"].steps)


def test_the_film_and_sensors_are_placed_by_measure(sets):
    """Fig. 3-21 d-e: the film and the sensors on it go where the design has them; the step
    gave no position. Their spans along the finger, from its base end, as the parts have them."""
    ms = sets["finger"]
    act = ms.actuator
    step = next(s.text for s in ms.steps if "Positions, from the base end" in s.text)
    spans = {q.insert: q.solid.bounds for q in act.pockets}
    spans["constraint-film"] = act.part("constraint-film").solid.bounds
    x0 = act.bounds[0][0]
    for name, b in spans.items():
        assert f"the {name} at {b[0][0] - x0:.1f} to {b[1][0] - x0:.1f} mm, centred across" in step
    assert len(spans) == 3


def test_the_wax_step_says_each_pocket_is_filled_on_its_own():
    """The pleated core is ten pieces the rod splits, each in a pocket of the rubber with its
    own opening; the step said only "inject 4.2 ml"."""
    m = get_morphology("pleated")
    ms = make_mold_set(m.build(m.params_class()), "lost-wax")
    wax = ms.part("wax-core").assembled
    inject = next(s.text for s in ms.steps if "inject" in s.text)
    assert f"the rubber holds the wax in {len(wax.components())} separate pockets" in inject
    assert len(wax.components()) == m.params_class().pleat_count
