"""Pour openings (molds/openings.py), the core mold's layout (molds/core_layout.py) and the
pour-access check: every poured region must open to the air at its top."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.actuators import get_morphology
from fabkit.molds.export import make_mold_set
from fabkit.molds.openings import (
    INSET_MM,
    MIN_POUR_OPENING_MM,
    admits_opening,
    crown_flat,
    opens_to_air,
)
from fabkit.molds.verify import check_pour_access, verify
from fabkit.solid import Solid, turn_to_z


def _channel(radius: float, segments: int = 64) -> Solid:
    """A round channel 30 mm long lying along x, as a wax core lies in its core mold."""
    return Solid.cylinder(radius, 30.0, axis="x", segments=segments)


def test_a_flat_top_admits_the_opening_and_a_round_crown_does_not():
    assert admits_opening(Solid.box((10.0, 3.0, 3.0)))
    assert not admits_opening(_channel(1.4))
    assert not admits_opening(Solid.box((10.0, 0.5, 3.0)))  # a 0.5 mm slot
    assert crown_flat(Solid.box((10.0, 3.0, 3.0))) is None  # nothing to flatten
    assert crown_flat(Solid.box((10.0, 0.5, 3.0))) is None  # no flat can widen it


@settings(max_examples=12, deadline=None)
@given(radius=st.floats(0.8, 5.0), segments=st.sampled_from([24, 32, 48, 64]))
def test_a_round_crown_gets_a_flat_at_the_depth_of_its_chord(radius, segments):
    """The flat lies where the chord first reaches the opening (plus the inset both sides):
    ``d = r - sqrt(r^2 - (w/2)^2)``, within the facets' sag; the core then admits the opening,
    stays a closed manifold, and grows by less than the flat's own box."""
    core = _channel(radius, segments)
    flat = crown_flat(core)
    assert flat is not None
    united = core + flat
    assert admits_opening(united)
    assert united.stl_edge_defects() == 0
    top = float(core.bounds[1][2])
    # the flat's prism rises a hair over the crown and reaches a little under the chord
    assert float(flat.bounds[1][2]) == pytest.approx(top + INSET_MM, abs=1e-9)
    half = MIN_POUR_OPENING_MM * 1.02 / 2 + INSET_MM
    depth = radius - math.sqrt(radius**2 - half**2)
    sag = radius * (1 - math.cos(math.pi / segments))
    width = float(flat.extents[1])
    assert MIN_POUR_OPENING_MM < width < 2 * math.sqrt(radius**2 - (radius - depth - 0.2) ** 2)
    added = united.volume - core.volume
    assert 0 < added < width * (depth + sag + INSET_MM) * 30.0


def test_an_opening_under_a_lid_is_covered_unless_the_lid_has_a_hole():
    pocket = Solid.box_between((0, 0, 0), (10, 10, 5))
    lid = Solid.box_between((-5, -5, 5), (15, 15, 8))
    assert opens_to_air(pocket, [], 9.0)
    assert not opens_to_air(pocket, [lid], 9.0)
    for diameter, opens in ((2.0, True), (0.8, False)):
        hole = Solid.cylinder(diameter / 2, 10.0, base=(5, 5, 0), segments=48)
        assert opens_to_air(pocket, [lid - hole], 9.0) is opens
    # a part beside the opening casts no shadow on it
    assert opens_to_air(pocket, [Solid.box_between((20, 0, 5), (30, 10, 8))], 9.0)


@settings(max_examples=40, deadline=None)
@given(
    v=st.tuples(*(st.floats(-1, 1) for _ in range(3))).filter(lambda v: np.linalg.norm(v) > 1e-3)
)
def test_turn_to_z_is_a_rotation_that_turns_the_direction_up(v):
    turn = turn_to_z(v)
    rot = turn[:3, :3]
    d = np.asarray(v) / np.linalg.norm(v)
    assert rot @ d == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)
    assert rot @ rot.T == pytest.approx(np.eye(3), abs=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    assert np.all(turn[:3, 3] == 0)


def test_half_turn_keeps_rods_along_x():
    assert turn_to_z((0.0, 0.0, -1.0))[:3, :3] @ np.array([1.0, 0, 0]) == pytest.approx([1.0, 0, 0])


def _lost_wax(name, **kw):
    m = get_morphology(name)
    return make_mold_set(m.build(m.params_class(**kw), segments=32), "lost-wax", segments=32)


@pytest.fixture(scope="module")
def fish():
    return _lost_wax("fish_tail")


def test_the_fish_tails_lower_slots_fill_through_wells(fish):
    """Laid far face up, the fish tail's slots follow its taper: only the tallest reaches the
    rubber's top. The core model carries a well from each lower slot's face up to the lid, so
    the rubber leaves each open; the build sheet says to fill them to their faces."""
    assert fish.report.check("pour-access").passed
    wax = next(p for p in fish.pours if p.name == "wax-core")
    top = fish.part("core-mold-rubber-top").assembled.bounds[1][2]
    pieces = [q for q in wax.solid.components() if q.volume > 0]
    lower = [q for q in pieces if q.bounds[1][2] < top - 1e-6]
    assert len(lower) >= len(pieces) // 2  # most slots lie below the top
    rubber = fish.part("core-mold-rubber-top").assembled
    for q in lower:  # nothing of the rubber over a lower face
        assert opens_to_air(q, [rubber], top + 1.0)
    step = next(s.text for s in fish.steps if "inject" in s.text)
    below = f"and fill the {len(lower)} whose faces lie below the rubber's top through the well"
    assert below in step


def test_pour_access_finds_the_wax_sealed_without_the_wells(fish, monkeypatch):
    import fabkit.molds.lost_wax as lost_wax

    real = lost_wax.pour_openings
    monkeypatch.setattr(lost_wax, "pour_openings", lambda pieces: (real(pieces)[0], []))
    ms = lost_wax.make(fish.actuator, segments=32)
    sealed = check_pour_access(ms, ms.assembled_parts())
    assert not sealed.passed
    assert "covered" in sealed.message and "wax-core" in sealed.message
    details = sealed.to_dict()["details"]
    assert len(details) == sealed.value and {d["reason"] for d in details} == {"covered"}
    assert all(d["pour"] == "wax-core" and d["volume_mm3"] > 0 for d in details)


def test_pour_access_sees_the_plate_if_it_stayed_on(monkeypatch):
    """The wax goes in after the plate, core model and frame are taken off (``Pour.removed``);
    were the plate left on, the wax pockets would lie covered."""
    from dataclasses import replace

    ms = _lost_wax("pleated")
    pours = tuple(replace(p, removed=()) if p.name == "wax-core" else p for p in ms.pours)
    report = verify(replace(ms, pours=pours))
    assert not report.check("pour-access").passed
    assert "wax-core" in report.check("pour-access").message


def test_a_round_core_is_sealed_without_its_flat(monkeypatch):
    """The cylindrical segment's round channel lies in the core mold with its crown at the
    rubber's top: a line, through which no wax gets in. Its flat (0.1 mm) makes the opening;
    the build sheet says to shave it off before the core goes into the outer mold."""
    import fabkit.molds.lost_wax as lost_wax

    ms = _lost_wax("cylindrical")
    assert ms.report.passed, [c.message for c in ms.report.failures]
    assert any("Shave the pour flat" in s.text for s in ms.steps)
    monkeypatch.setattr(lost_wax, "pour_openings", lambda pieces: ([[] for _ in pieces], []))
    bare = lost_wax.make(ms.actuator, segments=32)
    flat_less = check_pour_access(bare, bare.assembled_parts())
    # the flat exists in the core mold only: the wax in the cast is the same without it
    for name in ("wax-core-agonist", "wax-core-antagonist"):
        assert ms.part(name).volume_mm3 == pytest.approx(bare.part(name).volume_mm3, rel=1e-12)
    poured = {p.name: p.volume_mm3 for p in ms.pours}["wax-core"]
    assert poured > {p.name: p.volume_mm3 for p in bare.pours}["wax-core"]
    assert not flat_less.passed and "too narrow" in flat_less.message


def test_default_designs_have_every_pour_open(fish):
    for ms in (fish, _lost_wax("finger"), _lost_wax("pleated")):
        check = ms.report.check("pour-access")
        assert check.passed and "regions open to the air" in check.message


def test_pour_access_is_rechecked_from_the_written_files(tmp_path):
    """The pours are written (``pours/``, in their stage's frame) and read back, so `fabkit
    mold check` re-runs pour access on the files; a manifest claiming the lid stays on for the
    wax fails it."""
    import json

    from fabkit.molds.export import export_mold_set, load_and_check

    ms = _lost_wax("pleated")
    export_mold_set(ms, tmp_path)
    again = load_and_check(tmp_path).check("pour-access")
    assert again.passed and again.message == ms.report.check("pour-access").message
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    for pour in manifest["pours"]:
        assert (tmp_path / pour["file"]).is_file()
        if pour["name"] == "wax-core":
            assert pour["removed"] == ["core-mold-plate", "core-model", "core-mold-frame"]
            pour["removed"] = []
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    assert not load_and_check(tmp_path).check("pour-access").passed
