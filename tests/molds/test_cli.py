"""``fabkit mold processes|export|check`` round trip."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from fabkit.cli.main import cli
from fabkit.meshio import load_mesh
from fabkit.molds.verify import CHECK_NAMES


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("mold") / "pleated"
    result = CliRunner().invoke(
        cli, ["mold", "export", "pleated", "--process", "lost-wax", "--out", str(out), "--json"]
    )
    assert result.exit_code == 0, result.output
    return out, json.loads(result.output)


def test_processes_json():
    result = CliRunner().invoke(cli, ["mold", "processes", "--json"])
    assert result.exit_code == 0
    rows = {r["name"]: r for r in json.loads(result.output)}
    assert rows["lost-wax"]["accepts"] == ["*"] and rows["lost-wax"]["available"]
    assert rows["retractable-pin"]["accepts"] == ["cylindrical"]


def test_export_manifest(exported):
    out, manifest = exported
    assert manifest["design"] == "pleated" and manifest["process"] == "lost-wax"
    assert set(manifest["checks"]) == set(CHECK_NAMES)
    assert all(c["passed"] for c in manifest["checks"].values())
    on_disk = json.loads((out / "manifest.json").read_text())
    # the output is the manifest and the printability report (a report, not written)
    shown = dict(manifest)
    assert shown.pop("printability") == [] and on_disk == shown
    for part in manifest["parts"]:
        assert len(part["placement"]) == 4 and len(part["placement"][0]) == 4
        mesh = load_mesh(out / part["file"], merge=True)
        assert mesh.is_watertight
        assert abs(mesh.volume - part["volume_mm3"]) < 1e-3 * part["volume_mm3"]
    assert (out / manifest["cast"]["file"]).is_file()
    assert [p["order"] for p in manifest["pours"]] == [1, 2, 3, 4, 5]
    assert [p["upside_down"] for p in manifest["pours"]] == [True, True, False, False, False]


def test_check_round_trip(exported):
    out, _ = exported
    result = CliRunner().invoke(cli, ["mold", "check", str(out), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["passed"] and set(report["checks"]) == set(CHECK_NAMES)


def test_check_fails_on_a_tampered_manifest(exported, tmp_path):
    out, manifest = exported
    broken = tmp_path / "broken"
    broken.mkdir()
    for sub in ("parts", "chambers", "pours"):
        (broken / sub).mkdir()
        for f in (out / sub).iterdir():
            (broken / sub / f.name).write_bytes(f.read_bytes())
    (broken / "cast.stl").write_bytes((out / "cast.stl").read_bytes())
    for part in manifest["parts"]:
        if part["name"] == "outer-mold-bottom":
            part["placement"][2][3] += 2.0  # 2 mm up into the cast
    (broken / "manifest.json").write_text(json.dumps(manifest))
    result = CliRunner().invoke(cli, ["mold", "check", str(broken)])
    assert result.exit_code == 2
    assert "no-intrusion failed: outer-mold-bottom" in result.output
    # --json: exactly one object on stdout, the error carrying the report and printability
    machine = CliRunner().invoke(cli, ["mold", "check", str(broken), "--json"])
    assert machine.exit_code == 2
    err = json.loads(machine.stdout)["error"]
    assert not err["report"]["passed"] and err["printability"] == []
    assert not err["report"]["checks"]["no-intrusion"]["passed"]


def test_export_text_lists_the_warnings(tmp_path):
    out = tmp_path / "cyl"
    args = ["mold", "export", "cylindrical", "--process", "retractable-pin", "--out", str(out)]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["warnings"]  # the draft report on the halves' vertical walls
    for w in manifest["warnings"]:
        assert f"warning [mold-{w['code']}]: {w['message']}" in result.output


def test_export_refuses_existing_and_wrong_process(exported):
    out, _ = exported
    again = CliRunner().invoke(
        cli, ["mold", "export", "pleated", "--process", "lost-wax", "--out", str(out)]
    )
    assert again.exit_code == 2 and "exists" in again.output
    wrong = CliRunner().invoke(
        cli, ["mold", "export", "ribbed", "--process", "retractable-pin", "--out", str(out)]
    )
    assert wrong.exit_code == 2
    assert "processes that can: lamination, lost-wax" in wrong.output
    bad = CliRunner().invoke(
        cli,
        [
            "mold",
            "export",
            "pleated",
            "--process",
            "lost-wax",
            "--set",
            "mold.wall=0.1",
            "--out",
            str(out),
        ],
    )
    assert bad.exit_code == 2 and "mold.wall" in bad.output


def test_a_design_too_big_for_the_bed_names_the_size_and_how_to_fix_it(tmp_path):
    """The cylindrical lost-wax mold on a 40 mm bed: exit 2, the part's printed size and the
    bed in the message, the mold.bed_* settings as the hint, nothing written; with the bed set,
    the same export passes."""
    out = tmp_path / "cyl"
    args = ["mold", "export", "cylindrical", "--process", "lost-wax", "--out", str(out)]
    small = CliRunner().invoke(cli, [*args, "--set", "mold.bed_x=40mm", "--set", "mold.bed_y=4cm"])
    assert small.exit_code == 2
    assert "bed-fit failed" in small.output and "as printed" in small.output
    assert "(40 x 40 x 210 mm; limit 100 %)" in small.output
    assert "hint: print on a larger printer: --set mold.bed_x=" in small.output
    assert not out.exists()
    assert CliRunner().invoke(cli, args).exit_code == 0


def test_build_and_mold_check_run_the_later_pours_checks_too(tmp_path):
    """The retractable-pin process pours its inner layer and endplates in molds of their own:
    `fabkit build` and `fabkit mold check` run their checks as `mold export` does."""
    spec = tmp_path / "cyl.toml"
    spec.write_text('[design]\nname = "cyl"\nmorphology = "cylindrical"\n')
    out = tmp_path / "b"
    built = CliRunner().invoke(cli, ["build", str(spec), "--out", str(out), "--json"])
    assert built.exit_code == 0, built.output
    names = set(json.loads((out / "molds" / "manifest.json").read_text())["checks"])
    later = {n for n in names if ":" in n}
    assert {n.split(":")[0] for n in later} == {"inner-layer", "endplates"}
    assert {n.split(":")[1] for n in later} == set(CHECK_NAMES)
    checked = CliRunner().invoke(cli, ["mold", "check", str(out / "molds"), "--json"])
    assert checked.exit_code == 0, checked.output
    assert set(json.loads(checked.output)["checks"]) == names


def test_mold_check_names_a_broken_file_not_the_design(exported, tmp_path):
    import shutil

    out, manifest = exported
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    part = copy / manifest["parts"][0]["file"]
    data = part.read_bytes()
    n = int.from_bytes(data[80:84], "little")  # drop a triangle: an open mesh
    part.write_bytes(data[:80] + (n - 1).to_bytes(4, "little") + data[84 : 84 + 50 * (n - 1)])
    result = CliRunner().invoke(cli, ["mold", "check", str(copy)])
    assert result.exit_code == 2
    assert f"not as written ({manifest['parts'][0]['file']})" in result.output
    assert "re-export the mold set" in result.output and "report the design" not in result.output
