"""Printability (molds.printability): the default mold sets' printed parts have no ridges
narrower than two perimeters of a 0.4 mm nozzle; a ridge, a narrow fin and a pleated design
with gaps under that width are found; a rod on the bed is not."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from fabkit.actuators import get_morphology
from fabkit.cli.main import cli
from fabkit.molds import REGISTRY, processes_for
from fabkit.molds.base import PRINT_MATERIAL
from fabkit.molds.printability import (
    LAYER_MM,
    RIDGE_LAYERS,
    narrow_layers,
    narrow_ridges,
    printability_warnings,
)
from fabkit.solid import Solid

WIDTH = 0.8

CASES = [
    (m, p)
    for m in ("ribbed", "cylindrical", "pleated", "finger", "fish_tail")
    for p in processes_for(m)
    if REGISTRY[p].available and not (m == "ribbed" and p == "lost-wax")
]


@pytest.mark.parametrize(("morphology", "process"), CASES)
def test_default_sets_have_no_narrow_ridges(morphology, process):
    """The pleated and finger outer molds had one at each end (0.5 mm wide, 44 mm long), the
    V notch between an end wall and its pleat; the end walls now abut square."""
    m = get_morphology(morphology)
    ms = REGISTRY[process].make(m.build(m.params_class()))
    printed = [p for p in ms.parts if p.material == PRINT_MATERIAL]
    assert printed
    assert printability_warnings(ms) == []


def test_a_ridge_is_found_and_a_wide_one_and_a_rod_on_the_bed_are_not():
    plate = Solid.box_between((0, 0, 0), (20, 20, 2))
    thin = plate + Solid.box_between((5, 2, 2), (5.5, 18, 4))  # a 0.5 mm fin, 2 mm tall
    thick = plate + Solid.box_between((5, 2, 2), (6.6, 18, 4))
    rod = Solid.cylinder(0.6, 30.0, axis="x", base=(0, 0, 0.6), segments=48)
    (ridge,) = narrow_ridges(thin, WIDTH)
    assert ridge.pieces == 1
    assert 2.0 < ridge.z_mm[0] < ridge.z_mm[1] < 4.0
    assert ridge.z_mm[1] - ridge.z_mm[0] >= (RIDGE_LAYERS - 1) * LAYER_MM
    assert ridge.area_mm2 == pytest.approx(0.5 * 16, rel=1e-6)  # the whole fin's section
    x0, y0, x1, y1 = ridge.box_mm
    assert (x0, x1) == pytest.approx((5.0, 5.5)) and (y0, y1) == pytest.approx((2.0, 18.0))
    assert narrow_ridges(thick, WIDTH) == []
    assert narrow_ridges(rod, WIDTH) == []
    assert len(narrow_layers(rod, WIDTH)) == 2  # where it meets the bed, and at its top
    assert narrow_ridges(thin, 0.4) == []  # a printer that makes 0.4 mm walls makes it


def test_a_row_of_fins_is_one_ridge_of_many_pieces_boxed_together():
    """Fins side by side (a pleated outer mold's, between its pleats) are one ridge: the box
    holds them all and the count says how many, so no tie between equal fins picks one."""
    plate = Solid.box_between((0, 0, 0), (30, 20, 2))
    fins = plate
    for x in (4.0, 12.0, 20.0):
        fins = fins + Solid.box_between((x, 2, 2), (x + 0.5, 18, 4))
    fins = fins + Solid.box_between((26, 8, 2), (26.5, 9, 4))  # 0.5 mm^2: counted too
    (ridge,) = narrow_ridges(fins, WIDTH)
    assert ridge.pieces == 4
    assert ridge.box_mm == pytest.approx((4.0, 2.0, 26.5, 18.0))
    assert ridge.area_mm2 == pytest.approx(0.5 * 16, rel=1e-6)  # the largest fin's


def test_a_right_angled_corner_is_not_narrow():
    """Mitred offsets: the opening of an L-shaped section gives back its corners."""
    ell = Solid.box_between((0, 0, 0), (10, 2, 3)) + Solid.box_between((0, 0, 0), (2, 10, 3))
    assert narrow_layers(ell, WIDTH) == []


def test_pleated_gaps_under_the_width_leave_narrow_fins_in_the_outer_mold():
    m = get_morphology("pleated")
    design = m.build(m.params_class(gap=0.5))
    ms = REGISTRY["lost-wax"].make(design)
    (warning,) = [w for w in printability_warnings(ms) if w["part"] == "outer-mold-bottom"]
    assert warning["code"] == "narrow" and warning["width_mm"] == WIDTH
    assert len(warning["ridges"]) >= 1 and "narrower than 0.8 mm" in warning["message"]
    # one fin between each pair of its ten pleats, the row boxed together
    assert max(r["pieces"] for r in warning["ridges"]) == design.params.pleat_count - 1
    assert printability_warnings(ms, width=0.4) == []  # 0.5 mm fins suit a finer printer
    assert printability_warnings(ms, width=0.0) == []


def test_build_reports_narrow_ridges_as_warnings(tmp_path):
    spec = tmp_path / "narrow.toml"
    spec.write_text('[design]\nname = "narrow"\nmorphology = "pleated"\n\n[params]\ngap = 0.5\n')
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["build", str(spec), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    codes = [w["code"] for w in json.loads(result.output)["warnings"]]
    assert "mold-narrow" in codes


def test_mold_export_reports_them_too(tmp_path):
    out = tmp_path / "molds"
    args = ["mold", "export", "pleated", "--set", "gap=0.5", "--out", str(out)]
    result = CliRunner().invoke(cli, [*args, "--json"])
    assert result.exit_code == 0, result.output
    (narrow,) = json.loads(result.output)["printability"]
    assert narrow["part"] == "outer-mold-bottom"
    assert "printability" not in json.loads((out / "manifest.json").read_text())
    text = CliRunner().invoke(cli, [*args[:-1], str(tmp_path / "again")])
    assert text.exit_code == 0 and "warning [mold-narrow]: outer-mold-bottom" in text.output
    # `mold check` re-reads the files and reports the same ridge, at the manifest's width
    checked = CliRunner().invoke(cli, ["mold", "check", str(out), "--json"])
    assert checked.exit_code == 0, checked.output
    (again,) = json.loads(checked.output)["printability"]  # the files are float32
    assert again["message"] == narrow["message"] and again["width_mm"] == 0.8
    assert [r["z_mm"] for r in again["ridges"]] == [r["z_mm"] for r in narrow["ridges"]]
    assert again["ridges"][0]["area_mm2"] == pytest.approx(narrow["ridges"][0]["area_mm2"], 1e-4)
    checked = CliRunner().invoke(cli, ["mold", "check", str(out)])
    assert checked.exit_code == 0 and "warn narrow" in checked.output
    assert narrow["message"] in checked.output
    finer = CliRunner().invoke(cli, ["mold", "check", str(out), "--min-print-width", "0.4mm"])
    assert finer.exit_code == 0 and "narrow" not in finer.output
    bad = CliRunner().invoke(cli, ["mold", "check", str(out), "--min-print-width", "-1mm"])
    assert bad.exit_code == 2 and "--min-print-width = '-1mm': must be" in bad.output
