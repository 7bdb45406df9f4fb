"""Build sheet of a mold set (thesis Process 3.3 with numbers; 3.6.1.2 glass bubbles)."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.actuators import get_morphology
from fabkit.errors import ValidationError
from fabkit.materials import get_material
from fabkit.molds import Pour, get_process
from fabkit.molds.buildsheet import (
    ASSEMBLED_PNG,
    EXPLODED_PNG,
    MIN_OVERFILL_G,
    OVERFILL,
    build_markdown,
    explode_distance,
    exploded_parts,
    filler_mix,
    is_printed,
    make_build_sheet,
    preview_pngs,
)
from fabkit.solid import Solid

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _mold_set(morphology: str):
    m = get_morphology(morphology)
    return get_process("lost-wax").make(m.build(m.params_class()))


@pytest.fixture(scope="module")
def pleated_ms():
    return _mold_set("pleated")


@pytest.fixture(scope="module")
def pleated_sheet(pleated_ms):
    return make_build_sheet(pleated_ms)


@pytest.fixture(scope="module")
def tail_ms():
    return _mold_set("fish_tail")


def _check_mix(p, overfill):
    """Mix parts (+ filler) sum to the cast mass plus the overfill (a share of it, at least
    MIN_OVERFILL_G) and follow the ratio."""
    filler = p.filler.filler_g if p.filler is not None else 0.0
    extra = max(p.mass_g * overfill, MIN_OVERFILL_G) if overfill > 0 else 0.0
    assert sum(p.mix_g) + filler == pytest.approx(p.mass_g + extra, rel=1e-12)
    assert p.mix_total_g == pytest.approx(p.mass_g + extra, rel=1e-12)
    a, b = p.mix_ratio
    assert p.mix_g[0] / p.mix_g[1] == pytest.approx(a / b, rel=1e-12)


def test_mix_masses_sum_and_ratio(pleated_ms, pleated_sheet):
    two_part = [p for p in pleated_sheet.pours if p.mix_g]
    assert {p.name for p in two_part} == {
        "core-mold-rubber-top",
        "core-mold-rubber-bottom",
        "pleated-body",
        "constraint-layer",
    }
    for p in two_part:
        _check_mix(p, OVERFILL)
        pour = next(q for q in pleated_ms.pours if q.name == p.name)
        # no filler: the cast mass is the mould set's pour mass (volume x material density)
        assert p.mass_g == pytest.approx(pour.mass_g, rel=1e-12)
        assert p.pot_life_min == get_material(p.material).pot_life_min
        assert p.cure_time_min == get_material(p.material).cure_time_min


@settings(max_examples=25, deadline=None)
@given(
    size=st.floats(1.0, 80.0),
    overfill=st.floats(0.0, 0.5),
    material=st.sampled_from(["sorta-clear-40", "ecoflex-00-30", "mold-star-15"]),
)
def test_mix_masses_any_ratio_and_overfill(pleated_ms, size, overfill, material):
    """A 10:1 material is split 10:1, whatever the volume and the overfill."""
    box = Solid.box((size, size / 2, 3.0))
    ms = dataclasses.replace(pleated_ms, pours=(Pour("test", material, box, 1),))
    (p,) = make_build_sheet(ms, overfill=overfill).pours
    rho = get_material(material).density_kg_m3
    assert p.mass_g == pytest.approx(box.volume * rho * 1e-6, rel=1e-12)
    _check_mix(p, overfill)


def test_overfill_must_be_a_fraction(pleated_ms):
    with pytest.raises(ValidationError, match="overfill"):
        make_build_sheet(pleated_ms, overfill=1.5)


def test_wax_core_mass_and_temperatures(pleated_ms, pleated_sheet):
    (core,) = pleated_sheet.wax_cores
    wax = get_material("beeswax")
    part = pleated_ms.part("wax-core")
    assert core.mass_g == pytest.approx(wax.density_kg_m3 * part.volume_mm3 * 1e-6, rel=1e-12)
    assert core.volume_ml == pytest.approx(part.volume_mm3 / 1000.0)
    # the one core melts what the wax pour weighs out: the 1 g least overfill over 4 g of wax
    # (the pour table's total; the wax table said 4.4 g beside it)
    (wax_pour,) = [p for p in pleated_sheet.pours if p.material == "beeswax"]
    assert core.melt_g == pytest.approx(wax_pour.mix_total_g)
    assert core.melt_g == pytest.approx(core.mass_g + max(OVERFILL * core.mass_g, 1.0))
    # and both tables print it alike (5.1 g weighed out beside "melt 5.0 g" before)
    row = next(
        r for r in build_markdown(pleated_sheet).splitlines() if r.startswith("| wax-core |")
    )
    assert f"| {wax_pour.weighed_total_g:.1f} |" in row
    # thesis 3.6.1.2: beeswax melts at 63 degC and is poured at 95 degC
    assert (core.melt_temperature_c, core.pour_temperature_c) == (63.0, 95.0)
    assert core.pieces == pleated_ms.actuator.params.pleat_count


def test_glass_bubbles_40_to_1_gives_thesis_density():
    """3.6.1.2: silicone and microbubbles 40:1 by mass for 0.94 g/cm^3; with the database's
    Dragon Skin 10 (1.07) and K15 bubbles (0.15) the rule of mixtures gives 0.93."""
    ds, gb = get_material("dragon-skin-10"), get_material("glass-bubbles")
    mix = filler_mix(41.0, ds, gb, mass_ratio=40.0)
    assert 925.0 <= mix.density_kg_m3 <= 940.0
    assert mix.rubber_g == pytest.approx(40.0) and mix.filler_g == pytest.approx(1.0)
    # volumes add: 40 g / 1.07 + 1 g / 0.15 hold 41 g
    assert 41.0 / mix.density_kg_m3 == pytest.approx(40 / 1070 + 1 / 150, rel=1e-12)
    # the inverse: the density reached at 40:1 asks for 40:1
    back = filler_mix(41.0, ds, gb, target_density_kg_m3=mix.density_kg_m3)
    assert back.mass_ratio == pytest.approx(40.0, rel=1e-9)
    # the thesis' 0.94 g/cm^3 with these densities needs a little fewer bubbles (~43:1)
    exact = filler_mix(100.0, ds, gb, target_density_kg_m3=940.0)
    assert exact.density_kg_m3 == pytest.approx(940.0, rel=1e-12)
    assert 40.0 < exact.mass_ratio < 46.0
    assert exact.rubber_g / exact.filler_g == pytest.approx(exact.mass_ratio)


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"mass_ratio": 40.0, "target_density_kg_m3": 940.0}, {"target_density_kg_m3": 1100.0}],
)
def test_filler_mix_rejects_bad_requests(kwargs):
    ds, gb = get_material("dragon-skin-10"), get_material("glass-bubbles")
    with pytest.raises(ValidationError):
        filler_mix(10.0, ds, gb, **kwargs)


def test_fish_tail_pour_lists_the_bubbles(tail_ms):
    sheet = make_build_sheet(tail_ms)
    body = next(p for p in sheet.pours if p.name == "tail-body")
    assert body.filler is not None and body.filler.filler == "glass-bubbles"
    assert body.filler.mass_ratio == pytest.approx(tail_ms.actuator.params.bubble_mass_ratio)
    assert body.density_kg_m3 == pytest.approx(tail_ms.actuator.params.body_density_kg_m3)
    _check_mix(body, OVERFILL)
    assert body.filler.rubber_g / body.filler.filler_g == pytest.approx(40.0)
    # the body is one pour with the head constraint in place; nothing else has bubbles
    assert all(p.filler is None for p in sheet.pours if p.name != "tail-body")
    text = build_markdown(sheet)
    assert f"{body.weighed_g[2]:.1f} g 3M Glass Bubbles" in text  # as weighed, rounded up
    # a target density instead of the design's ratio
    target = make_build_sheet(tail_ms, target_density_kg_m3=940.0)
    tb = next(p for p in target.pours if p.name == "tail-body")
    assert tb.density_kg_m3 == pytest.approx(940.0)
    assert tb.mass_g > body.mass_g  # denser mix, same volume


def test_the_manifest_gives_each_pour_the_mass_the_build_sheet_weighs_for(tail_ms):
    """The bubble-filled body weighs less than its rubber alone: the manifest says so too."""
    from fabkit.molds.export import package_files

    _, manifest = package_files(tail_ms)
    sheet = {p.name: p for p in make_build_sheet(tail_ms).pours}
    assert {p["name"] for p in manifest["pours"]} == set(sheet)
    for p in manifest["pours"]:
        assert p["mass_g"] == pytest.approx(sheet[p["name"]].mass_g, rel=1e-9), p["name"]
    body = next(p for p in manifest["pours"] if p["name"] == "tail-body")
    rubber = get_material(body["material"]).density_kg_m3 * body["volume_mm3"] * 1e-6
    assert body["mass_g"] < rubber


def test_printed_parts_volume_and_pla_mass(pleated_ms, pleated_sheet):
    names = {p.name for p in pleated_sheet.printed}
    assert names == {p.name for p in pleated_ms.parts if is_printed(p)}
    assert {"outer-mold-top", "outer-mold-bottom", "core-model", "core-mold-frame"} <= names
    assert "core-mold-plate" in names
    assert not {"core-mold-rubber-top", "core-mold-rubber-bottom"} & names
    assert "wax-core" not in names  # cast, not printed
    pla = get_material("pla").density_kg_m3
    for p in pleated_sheet.printed:
        part = pleated_ms.part(p.name)
        assert p.volume_ml == pytest.approx(part.volume_mm3 / 1000.0)
        assert p.mass_g == pytest.approx(part.volume_mm3 * pla * 1e-6)
    assert pleated_sheet.print_mass_g == pytest.approx(sum(p.mass_g for p in pleated_sheet.printed))
    assert "support-rod" in {p.name for p in pleated_sheet.other_parts}


def test_steps_carry_their_numbers(pleated_ms, pleated_sheet):
    assert [s.number for s in pleated_sheet.steps] == [s.number for s in pleated_ms.steps]
    assert [s.text for s in pleated_sheet.steps] == [s.text for s in pleated_ms.steps]
    body = next(p for p in pleated_sheet.pours if p.name == "pleated-body")
    mix_step = next(s for s in pleated_sheet.steps if s.section == "3.3 step 6")
    assert any(f"{body.weighed_g[0]:.1f} g part A" in n for n in mix_step.numbers)
    pour_step = next(s for s in pleated_sheet.steps if s.section == "3.3 step 7")
    assert any(f"cure {body.cure_time_min:g} min" in n for n in pour_step.numbers)
    wax_step = next(s for s in pleated_sheet.steps if s.section == "3.3 step 4")
    assert any("pour at 95 degC" in n for n in wax_step.numbers)
    # every pour's numbers appear in some step
    numbered = " ".join(n for s in pleated_sheet.steps for n in s.numbers)
    for p in pleated_sheet.pours:
        assert p.name in numbered


def test_build_md_has_the_parts_printed_before_anything_is_mixed(pleated_sheet):
    text = build_markdown(pleated_sheet)
    steps = text[text.index("## Steps") :]
    before = steps[: steps.index("1. ")]
    shortest = min(p.pot_life_min for p in pleated_sheet.pours if p.pot_life_min)
    assert f"print all {len(pleated_sheet.printed)} parts" in before
    assert f"{shortest:g} min" in before


def test_build_md_has_every_pour_and_step(pleated_sheet):
    text = build_markdown(pleated_sheet)
    for p in pleated_sheet.pours:
        assert f"| {p.name} |" in text
        assert f"{p.weighed_total_g:.1f}" in text
    numbers = [int(n) for n in re.findall(r"^(\d+)\. ", text, flags=re.M)]
    assert numbers == [s.number for s in pleated_sheet.steps]
    assert ASSEMBLED_PNG in text and EXPLODED_PNG in text
    assert f"{100 * OVERFILL:g} % overfill" in text
    assert text == build_markdown(pleated_sheet)  # reproducible


def test_to_dict_is_json_and_reproducible(pleated_ms, pleated_sheet):
    data = json.loads(json.dumps(pleated_sheet.to_dict()))
    assert data == json.loads(json.dumps(make_build_sheet(pleated_ms).to_dict()))
    assert [p["name"] for p in data["pours"]] == [p.name for p in pleated_sheet.pours]
    assert data["overfill"] == OVERFILL and data["process"] == "lost-wax"


def test_exploded_parts_move_along_their_pull(pleated_ms):
    step = explode_distance(pleated_ms, "cast")
    assert step > 0
    moved = {p.name: (p, s) for p, s in exploded_parts(pleated_ms, "cast")}
    for name, (p, s) in moved.items():
        shift = s.bounds[0] - p.assembled.bounds[0]
        if p.pull_direction is None:
            assert np.allclose(shift, 0.0), name
        else:
            along = float(shift @ np.asarray(p.pull_direction))
            assert np.allclose(shift, along * np.asarray(p.pull_direction), atol=1e-6)
            assert along == pytest.approx(step * round(along / step)) and along >= step


def test_previews_are_pngs(pleated_ms):
    pngs = preview_pngs(pleated_ms)
    assert set(pngs) == {ASSEMBLED_PNG, EXPLODED_PNG}
    assert all(data[:8] == PNG_MAGIC for data in pngs.values())


@pytest.mark.parametrize(
    ("morphology", "process"),
    [("pleated", "lost-wax"), ("ribbed", "lamination"), ("cylindrical", "retractable-pin")],
)
def test_each_pour_is_mixed_then_poured_once(morphology, process):
    proc = get_process(process)
    if not proc.available:
        pytest.skip(f"{process} is not available yet")
    m = get_morphology(morphology)
    sheet = make_build_sheet(proc.make(m.build(m.params_class())))
    for p in sheet.pours:
        if get_material(p.material).kind == "wax":
            continue
        # a mix line names the pour, alone or among those it is mixed with ("a + b: weigh")
        mixes = [
            s.number
            for s in sheet.steps
            for n in s.numbers
            if p.name in n.split(": ")[0].split(" + ") and n.split(": ")[1].startswith("w")
        ]
        pours = [s.number for s in sheet.steps for n in s.numbers if n.startswith(f"{p.name}: p")]
        assert len(mixes) == 1 and len(pours) == 1, (p.name, mixes, pours)
        assert mixes[0] <= pours[0]


def test_pours_of_one_material_in_one_step_share_a_mix():
    """The lamination's two channel layers are poured in one step: one mix of both (13.2 g),
    not two of 6.6 g each; the cylindrical segment's tray pockets (lost wax) likewise."""
    m = get_morphology("ribbed")
    sheet = make_build_sheet(get_process("lamination").make(m.build(m.params_class())))
    by_name = {p.name: p for p in sheet.pours}
    (line,) = [n for s in sheet.steps for n in s.numbers if n.startswith("channel-layer-top + ")]
    both = by_name["channel-layer-top"].mix_total_g + by_name["channel-layer-bottom"].mix_total_g
    total = float(re.search(r"; ([\d.]+) g in all", line).group(1))
    # the cup holds what the two rows of the pours table weigh, added
    rows = (
        by_name["channel-layer-top"].weighed_total_g
        + by_name["channel-layer-bottom"].weighed_total_g
    )
    assert total == pytest.approx(rows, abs=1e-9) and total >= both


@pytest.mark.parametrize(
    ("morphology", "process"),
    [
        ("pleated", "lost-wax"),
        ("ribbed", "lamination"),
        ("cylindrical", "retractable-pin"),
        ("cylindrical", "lost-wax"),
    ],
)
def test_the_amounts_a_sheet_prints_add_up_to_its_total(morphology, process):
    """What a technician weighs is the printed parts (and filler): their sum is the printed
    total, in the mix lines and the pours table (the cylindrical sheets printed 2.4 + 2.4 g
    beside 4.9 g, 3.2 + 3.2 beside 6.5), and never under the cast plus its overfill (each part
    is rounded up: 3.4 + 3.4 g was 0.9 g over a stated 1 g least)."""
    m = get_morphology(morphology)
    sheet = make_build_sheet(get_process(process).make(m.build(m.params_class())))
    lines = [n for s in sheet.steps for n in s.numbers]
    lines += build_markdown(sheet).splitlines()
    checked = 0
    for line in lines:
        weigh = re.search(r"weigh ([\d.]+) g part A \+ ([\d.]+) g part B", line)
        if weigh is None:
            continue
        parts = [float(weigh.group(1)), float(weigh.group(2))]
        filler = re.search(r"stir in ([\d.]+) g", line)
        parts += [float(filler.group(1))] if filler else []
        total = float(re.search(r"; ([\d.]+) g in all", line).group(1))
        assert round(sum(parts), 1) == pytest.approx(total, abs=1e-9), line
        checked += 1
    for p in sheet.pours:
        if p.mix_g:
            assert p.weighed_total_g == pytest.approx(round(sum(p.weighed_g), 1), abs=1e-9)
            assert all(
                w >= g - 1e-9 and w - g < 0.1
                for w, g in zip(
                    p.weighed_g, [*p.mix_g, *([p.filler.filler_g] if p.filler else [])], strict=True
                )
            )
            assert (
                p.mix_total_g - 1e-9 <= p.weighed_total_g < p.mix_total_g + 0.1 * len(p.weighed_g)
            )
    assert checked >= 1


def test_the_priming_plugs_are_listed_among_the_other_parts(tail_ms):
    """The fish tail's plugs go in after casting (thesis 4.5): a step inserts them, so the
    parts list names them with their tubing and size (no table did)."""
    sheet = make_build_sheet(tail_ms)
    plugs = {p.name: p for p in sheet.other_parts if p.role == "plug"}
    assert set(plugs) == {"plug-agonist", "plug-antagonist"}
    p = tail_ms.actuator.params
    for plug in plugs.values():
        assert plug.stage == "after-cast" and plug.material == p.plug_material
        assert sorted(plug.extents_mm) == pytest.approx(
            sorted([p.plug_length, p.plug_diameter, p.plug_diameter]), abs=0.05
        )
    md = build_markdown(sheet)
    assert "| plug-agonist | after-cast | plug |" in md
    assert any("insert the plug-agonist and plug-antagonist" in s.text for s in sheet.steps)


def test_a_small_pour_gets_the_least_overfill():
    """10 % of the cylindrical lost-wax core mold's 2.1 g top half is 0.2 g, less than a cup
    and stirrer keep: every rubber pour gets at least MIN_OVERFILL_G extra, and the sheet
    says so in grams where the share is less."""
    m = get_morphology("cylindrical")
    sheet = make_build_sheet(get_process("lost-wax").make(m.build(m.params_class())))
    small = [p for p in sheet.pours if p.mix_g and p.mass_g * OVERFILL < MIN_OVERFILL_G]
    assert small, "the cylindrical lost-wax set has pours under 10 g"
    for p in sheet.pours:
        assert p.mix_total_g - p.mass_g >= min(MIN_OVERFILL_G, p.mass_g * OVERFILL) - 1e-12
        assert p.mix_total_g - p.mass_g >= MIN_OVERFILL_G - 1e-12
    by_name = {p.name: p for p in sheet.pours}
    lines = [n for s in sheet.steps for n in s.numbers if ": weigh" in n]
    for p in small:
        # alone or in a batch mixed at once (the endplates), whose extras add up
        line = next(n for n in lines if p.name in n.split(": ")[0].split(" + "))
        batch = [by_name[q] for q in line.split(": ")[0].split(" + ")]
        extra = sum(q.mix_total_g - q.mass_g for q in batch)
        mass = sum(q.mass_g for q in batch)
        # the grams over are the printed total less the printed cast: at least the extras
        over = float(line.split(" g over the ")[0].rsplit(" ", 1)[1])
        total = float(line.split(" g in all")[0].rsplit(" ", 1)[1])
        assert f"g over the {mass:.1f} g cast" in line, line
        assert over == pytest.approx(total - round(mass, 1), abs=1e-9)
        assert over >= round(extra, 1) - 1e-9
    big = make_build_sheet(get_process("lost-wax").make(m.build(m.params_class())), overfill=0.0)
    assert all(p.mix_total_g == pytest.approx(p.mass_g) for p in big.pours)


def test_a_volume_ratio_is_said_to_be_weighed_at_equal_densities(pleated_sheet):
    """Mold Star's data sheet gives 1A:1B by volume; the sheet weighs it 1:1 and says so."""
    line = next(n for s in pleated_sheet.steps for n in s.numbers if "Mold Star 30 (1:1" in n)
    assert "1:1 by mass: the data sheet gives 1:1 by volume, weighed here at equal part" in line
    eco = [n for s in pleated_sheet.steps for n in s.numbers if "Ecoflex" in n]
    assert all("data sheet" not in n for n in eco)


@pytest.mark.parametrize(
    ("morphology", "process"), [("pleated", "lost-wax"), ("cylindrical", "retractable-pin")]
)
def test_mold_release_goes_on_before_the_cast_is_poured(morphology, process):
    """The draft warnings ask for mold release on the cavity walls that slide on the cast; the
    steps put it on when the mold is assembled, before the first pour of the cast."""
    m = get_morphology(morphology)
    ms = get_process(process).make(m.build(m.params_class()))
    texts = [s.text for s in ms.steps]
    release = next(i for i, t in enumerate(texts) if "mold release on the" in t and "cavity" in t)
    cast = next(p for p in sorted(ms.pours, key=lambda p: p.order) if p.stage == "cast")
    first_pour = next(i for i, t in enumerate(texts) if f"{cast.volume_mm3 / 1000:.1f} ml" in t)
    assert release < first_pour


def test_the_parts_tables_say_what_each_part_is_for(tail_ms):
    """The notes on the loose pieces (the rod bridge, the spacers), the core model's solid
    infill and the sheets' cut files were only in manifest.json; the tables carry them."""
    text = build_markdown(make_build_sheet(tail_ms))
    tables = text[text.index("## Printed parts") : text.index("## Steps")]
    rows = {r.split(" | ")[0].lstrip("| "): r for r in tables.splitlines() if r.startswith("| ")}
    for part in tail_ms.parts:
        if part.name in rows and part.notes:
            assert rows[part.name].endswith(f"| {part.notes} |"), part.name
    assert "100 % infill" in rows["core-model"]
    assert "film/head-constraint.dxf" in rows["head-constraint"]


def test_the_supplies_are_what_the_steps_call_for(tail_ms, pleated_ms):
    """Screws for the ears, the oven above the wax's melting point, a laser cutter for the cut
    sheets: each listed because a step uses it, and none that no step uses."""
    from fabkit.molds.features import MoldFeatures
    from fabkit.molds.supplies import screw_name

    sheet = make_build_sheet(tail_ms)
    text = " ".join(s.text for s in sheet.steps)
    listed = " ".join(sheet.supplies)
    assert "4 M3 screws" in listed and "clamp the ears" in text
    assert "oven that holds above 63 degC" in listed and "laser cutter" in listed
    assert "## Tools and supplies" in build_markdown(sheet)
    # the pleated gripper cuts no sheet and stands on no blocks
    pleated = " ".join(make_build_sheet(pleated_ms).supplies)
    assert "laser cutter" not in pleated and "blocks" not in pleated
    # no ears, no screws
    m = get_morphology("pleated")
    bare = get_process("lost-wax").make(m.build(m.params_class()), MoldFeatures(ear_length=0))
    assert "screws" not in " ".join(make_build_sheet(bare).supplies)
    close = next(s.text for s in bare.steps if "close the other half" in s.text)
    assert "hold them shut with clamps" in close and "ears" not in close
    assert [screw_name(d) for d in (3.4, 4.5, 3.3)] == ["M3", "M4", "M3"]
    assert screw_name(10.0) == "screws for 10 mm holes"
    odd = get_process("lost-wax").make(m.build(m.params_class()), MoldFeatures(screw_diameter=8.0))
    assert "4 screws for 8 mm holes, at least" in " ".join(make_build_sheet(odd).supplies)


def test_the_steps_name_the_thesis_tube_cord_and_sealant(pleated_ms):
    """Thesis 3.3.3.1 step H (footnotes 20-22) and 3.2 step 4 (footnotes 12-13): the parts the
    thesis bought, beside our sizes from the bores."""
    text = " ".join(s.text for s in pleated_ms.steps)
    assert "McMaster 51845K53" in text and "McMaster 9808K21" in text
    assert "Dow Corning 732" in text
    m = get_morphology("cylindrical")
    cyl = get_process("retractable-pin").make(m.build(m.params_class()))
    assert "McMaster 51845K52" in " ".join(s.text for s in cyl.steps)
    assert "Dow Corning 732" in " ".join(make_build_sheet(pleated_ms).supplies)
