import dataclasses
import json

import click
import numpy as np
import pytest
from click.testing import CliRunner

from fabkit import __version__
from fabkit.cli.main import cli
from fabkit.meshio import load_mesh


@pytest.fixture
def runner():
    return CliRunner()


def test_version(runner):
    result = runner.invoke(cli, ["--version"])
    assert result.exit_code == 0 and __version__ in result.output


def test_actuator_list(runner):
    result = runner.invoke(cli, ["actuator", "list", "--json"])
    assert result.exit_code == 0
    names = {r["name"] for r in json.loads(result.output)}
    assert {"ribbed", "cylindrical", "pleated", "fish_tail", "finger", "hand"} == names


def test_show_json_keys(runner):
    result = runner.invoke(cli, ["actuator", "show", "ribbed", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert set(data["dimensions_mm"]) == {"length", "width", "thickness"}
    assert set(data["chamber_volume_ml"]) == {"agonist", "antagonist"}
    assert all({"name", "volume_mm3", "mass_g"} <= set(p) for p in data["parts"])


def test_show_lists_the_openings_a_mold_keeps_free(runner):
    data = json.loads(runner.invoke(cli, ["actuator", "show", "finger", "--json"]).output)
    assert [(b["name"], b["fit"]) for b in data["bores"]] == [("socket", "form")]
    assert {q["insert"] for q in data["pockets"]} == {"bend-sensor", "force-sensor"}
    assert all(q["volume_mm3"] > 0 for q in data["pockets"])
    text = runner.invoke(cli, ["actuator", "show", "finger"]).output
    assert "bore socket" in text and "pocket force-sensor" in text
    assert (
        json.loads(runner.invoke(cli, ["actuator", "show", "ribbed", "--json"]).output)["bores"]
        == []
    )


def test_an_error_under_json_is_a_json_object_on_stdout(runner):
    """Machines get the error as JSON on stdout (type, message, parameter, value, hint) and
    exit 2; people get the one-line message on stderr, as without --json."""
    bad = runner.invoke(cli, ["actuator", "show", "ribbed", "--set", "channel_count=-3", "--json"])
    assert bad.exit_code == 2
    err = json.loads(bad.stdout)["error"]
    assert err["type"] == "ValidationError"
    assert (err["parameter"], err["value"]) == ("ribbed.channel_count", -3)
    assert "must be at least 1" in err["message"]
    assert bad.stderr.startswith("error: ribbed.channel_count = -3")
    plain = runner.invoke(cli, ["actuator", "show", "ribbed", "--set", "channel_count=-3"])
    assert plain.exit_code == 2 and plain.stdout == ""


@pytest.mark.parametrize(
    ("args", "parameter"),
    [
        (["arm", "grasp-trials", "--seed", "-1", "--json"], "--seed"),
        (
            ["analyze", "channel", "--json", "--material", "ecoflex-00-30", "--steps", "0"],
            "--steps",
        ),
        (["actuator", "show", "ribbed", "--json", "--no-such-option"], None),
    ],
)
def test_a_usage_error_under_json_is_a_json_object_too(runner, args, parameter):
    """click's own checks (ranges, choices, unknown options) fail before --json is read; the
    JSON caller still gets one error object on stdout, and the usage text goes to stderr."""
    bad = runner.invoke(cli, args)
    assert bad.exit_code == 2
    err = json.loads(bad.stdout)["error"]
    assert err["parameter"] == parameter and err["message"]
    assert set(err) == {"type", "message", "hint", "parameter", "value"}  # the README's five
    assert "Usage:" in bad.stderr


def test_every_json_error_object_has_the_five_keys(runner, tmp_path):
    """A file error (an export into a folder that is there) left out parameter and value."""
    out = tmp_path / "x"
    assert runner.invoke(cli, ["actuator", "export", "ribbed", "--out", str(out)]).exit_code == 0
    bad = runner.invoke(cli, ["actuator", "export", "ribbed", "--out", str(out), "--json"])
    assert bad.exit_code == 2
    err = json.loads(bad.stdout)["error"]
    assert set(err) >= {"type", "message", "hint", "parameter", "value"}, err


def test_an_os_error_under_json_is_a_json_object_naming_the_file(runner, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    spec = tmp_path / "t.toml"
    spec.write_text(
        '[sweep]\nname = "t"\nbase = "ribbed"\n[axes]\nchannel_count = { values = [5] }\n'
        '[metrics]\nnames = ["chamber_volume_ml"]\n'
    )
    bad = runner.invoke(cli, ["sweep", str(spec), "--out", str(blocker / "sub"), "--json"])
    assert bad.exit_code == 2
    err = json.loads(bad.stdout)["error"]  # an OSError, not a fabkit error
    assert err["type"] == "NotADirectoryError" and err["value"] == str(blocker / "sub")


def test_a_closed_pipe_stops_the_command_quietly():
    """``fabkit ... | head``: the reader goes away before the output is written. The command
    stops with the shell's SIGPIPE status and no error line (it printed
    ``error: [Errno 32] Broken pipe``)."""
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "fabkit.cli.main", "actuator", "show", "ribbed", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # nobody reads: the first write meets a closed pipe
    stderr = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141 and stderr == ""


def test_show_with_set_units(runner):
    result = runner.invoke(cli, ["actuator", "show", "pleated", "--set", "length=12cm", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["dimensions_mm"]["length"] == pytest.approx(120.0)


def test_bad_value_exits_2_with_one_line_and_writes_nothing(runner, tmp_path):
    out = tmp_path / "out"
    result = runner.invoke(
        cli, ["actuator", "export", "ribbed", "--out", str(out), "--set", "channel_count=100"]
    )
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert lines[0].startswith("error: ribbed.channel_count = 100:")
    assert "Traceback" not in result.output
    assert not out.exists()


def test_unknown_parameter_did_you_mean(runner):
    result = runner.invoke(cli, ["actuator", "show", "ribbed", "--set", "chanel_count=3"])
    assert result.exit_code == 2
    assert "did you mean 'channel_count'" in result.output


def test_debug_shows_traceback(runner):
    """--debug adds the traceback on stderr and changes nothing else: the same exit code 2,
    error line and JSON error object (it re-raised: exit 1, and no JSON)."""
    args = ["actuator", "show", "ribbed", "--set", "channel_count=100", "--json"]
    plain = runner.invoke(cli, args)
    result = runner.invoke(cli, ["--debug", *args])
    assert result.exit_code == plain.exit_code == 2
    assert "Traceback (most recent call last)" in result.stderr
    assert "Traceback" not in plain.stderr
    assert json.loads(result.stdout) == json.loads(plain.stdout)
    assert result.stderr.rstrip().endswith(plain.stderr.rstrip())


@pytest.mark.parametrize("fmt", ["stl", "3mf"])
def test_export_round_trip(runner, tmp_path, fmt):
    out = tmp_path / "cyl"
    result = runner.invoke(
        cli, ["actuator", "export", "cylindrical", "--out", str(out), "--format", fmt, "--json"]
    )
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["morphology"] == "cylindrical"
    assert {
        "morphology",
        "params",
        "parts",
        "chambers",
        "bounding_box_mm",
        "fabkit_version",
    } <= set(manifest)
    for part in manifest["parts"]:
        mesh = load_mesh(out / part["file"], merge=True)
        assert mesh.is_watertight
        assert mesh.volume == pytest.approx(part["volume_mm3"], rel=1e-5)
    for chamber in manifest["chambers"]:
        mesh = load_mesh(out / chamber["file"], merge=True)
        assert mesh.volume / 1000 == pytest.approx(chamber["volume_ml"], rel=1e-5)
    assert {b["name"]: b["fit"] for b in manifest["bores"]} == {
        "core": "locate",
        "inlet-hole-agonist": "open",
        "inlet-hole-antagonist": "open",
    }
    assert manifest["pockets"] == []


def test_export_refuses_overwrite_without_force(runner, tmp_path):
    out = tmp_path / "p"
    args = ["actuator", "export", "ribbed", "--out", str(out)]
    assert runner.invoke(cli, args).exit_code == 0
    before = (out / "manifest.json").read_bytes()
    again = runner.invoke(cli, args)
    assert again.exit_code == 2 and "--force" in again.output
    assert runner.invoke(cli, [*args, "--force"]).exit_code == 0
    assert (out / "manifest.json").read_bytes() == before  # reproducible output


def test_build_default_design(runner, tmp_path):
    from fabkit.build import STAGES

    out = tmp_path / "build"
    result = runner.invoke(cli, ["build", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["morphology"] == "pleated" and data["design"] == "pleated-gripper"
    assert data["process"] == "lost-wax"
    assert set(data["timings_s"]) == set(STAGES)
    for name in (
        "SUMMARY.md",
        "summary.json",
        "design.toml",
        "preview.png",
        "actuator/manifest.json",
        "actuator/pleated-body.stl",
        "molds/manifest.json",
        "molds/cast.stl",
        "molds/parts/wax-core.stl",
        "BUILD.md",
        "build-assembled.png",
        "build-exploded.png",
        "build_sheet.json",
    ):
        assert (out / name).is_file(), name
    for png in ("preview.png", "build-assembled.png", "build-exploded.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    manifest = json.loads((out / "molds/manifest.json").read_text())
    assert manifest["process"] == "lost-wax"
    assert all(c["passed"] for c in manifest["checks"].values())
    sheet = json.loads((out / "build_sheet.json").read_text())
    text = (out / "BUILD.md").read_text()
    for pour in sheet["pours"]:
        assert pour["name"] in text
    assert 'process = "lost-wax"' in (out / "design.toml").read_text()
    check = runner.invoke(cli, ["mold", "check", str(out / "molds")])
    assert check.exit_code == 0, check.output


def test_build_records_its_mold_features_so_design_toml_rebuilds_it(runner, tmp_path):
    """``--set mold.wall=4mm`` lands in design.toml's [mold] table; building from that file
    gives the same molds (it was silently dropped: the rebuild had 3 mm walls)."""
    first, second = tmp_path / "a", tmp_path / "b"
    made = runner.invoke(
        cli, ["build", "--out", str(first), "--set", "mold.wall=4mm", "--set", "length=100mm"]
    )
    assert made.exit_code == 0, made.output
    toml = (first / "design.toml").read_text()
    assert "[mold]" in toml and 'wall = "4mm"' in toml
    again = runner.invoke(cli, ["build", str(first / "design.toml"), "--out", str(second)])
    assert again.exit_code == 0, again.output
    walls = [
        json.loads((d / "molds/manifest.json").read_text())["features"]["wall"]
        for d in (first, second)
    ]
    assert walls == [4.0, 4.0]
    assert (first / "molds/cast.stl").read_bytes() == (second / "molds/cast.stl").read_bytes()


def test_build_fails_on_a_mold_check_and_writes_nothing(runner, tmp_path, monkeypatch):
    """A mold part moved 2 mm into the cast fails verification: exit 2, one line, no files."""
    from fabkit.molds import lost_wax

    make = lost_wax.make

    def broken(actuator, features=None, **kwargs):
        ms = make(actuator, features, **kwargs)
        parts = []
        for p in ms.parts:
            if p.name == "outer-mold-top":
                shift = np.eye(4)
                shift[2, 3] = -2.0
                p = dataclasses.replace(p, placement=shift @ p.placement)
            parts.append(p)
        return ms.with_parts(tuple(parts))

    monkeypatch.setattr(lost_wax, "make", broken)
    out = tmp_path / "o"
    result = runner.invoke(cli, ["build", "--out", str(out)])
    assert result.exit_code == 2
    assert "error: pleated-gripper (pleated by lost-wax): no-overlap failed" in result.output
    assert "outer-mold-top" in result.output and "limit" in result.output
    assert not out.exists()


def test_build_from_spec_file(runner, tmp_path):
    spec = tmp_path / "d.toml"
    spec.write_text('[design]\nname = "rib"\nmorphology = "ribbed"\n[params]\nchannel_count = 9\n')
    result = runner.invoke(cli, ["build", str(spec), "--out", str(tmp_path / "o"), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["summary"]["params"]["channel_count"] == 9
    from fabkit.molds import REGISTRY

    # no process in the spec: the first registered, available process that makes ribbed designs
    first = next(p for p in REGISTRY.values() if p.can_make("ribbed") and p.available)
    assert data["process"] == first.name
    assert (tmp_path / "o" / "molds" / "manifest.json").is_file()
    # the default design built over it with --force replaces it: no ribbed part is left
    (tmp_path / "o" / "my-notes.txt").write_text("kept")
    result = runner.invoke(cli, ["build", "--out", str(tmp_path / "o"), "--force", "--json"])
    assert result.exit_code == 0, result.output
    on_disk = {
        str(f.relative_to(tmp_path / "o")) for f in (tmp_path / "o").rglob("*") if f.is_file()
    }
    written = set(json.loads(result.output)["files"])
    assert on_disk == written | {".fabkit-files.json", "my-notes.txt"}
    assert not any("ribbed" in name for name in on_disk)


def test_build_takes_a_morphology_name_for_its_defaults(runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(cli, ["build", "cylindrical", "--out", "cylindrical", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["summary"]["morphology"] == "cylindrical"
    assert 'morphology = "cylindrical"' in (tmp_path / "cylindrical" / "design.toml").read_text()
    # a misspelt name: no such file and no such morphology, with a suggestion; nothing written
    result = runner.invoke(cli, ["build", "cylindricl", "--out", "p"])
    assert result.exit_code == 2
    assert "no such spec file" in result.output and "did you mean 'cylindrical'" in result.output
    assert not (tmp_path / "p").exists()
    # a folder of that name (an earlier --out) is no spec: the morphology is built
    result = runner.invoke(cli, ["build", "cylindrical", "--out", "o2", "--json"])
    assert result.exit_code == 0 and (tmp_path / "o2" / "design.toml").is_file(), result.output
    # a file of that name wins over the morphology (here: not a valid spec)
    (tmp_path / "ribbed").write_text("not toml [")
    result = runner.invoke(cli, ["build", "ribbed", "--out", "q"])
    assert result.exit_code == 2 and "not valid TOML" in result.output
    # a path-like name is a spec file, missing or not
    result = runner.invoke(cli, ["build", "ribbed.toml", "--out", "q"])
    assert result.exit_code == 2 and "cannot read spec" in result.output


def test_build_bad_spec_names_file_and_line(runner, tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('[design]\nmorphology = "ribbed"\n[params]\nchannel_count = 100\n')
    result = runner.invoke(cli, ["build", str(spec), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert f"{spec}:4:" in result.output
    assert not (tmp_path / "o").exists()


def test_materials_plot_json_and_refusal(runner, tmp_path):
    out = tmp_path / "ds30.png"
    result = runner.invoke(
        cli, ["materials", "plot", "dragon-skin-30", "--out", str(out), "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["material"] == "dragon-skin-30" and data["fits"]
    assert out.read_bytes()[:4] == b"\x89PNG"
    again = runner.invoke(cli, ["materials", "plot", "dragon-skin-30", "--out", str(out)])
    assert again.exit_code == 2 and "--force" in again.output


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["actuator", "show", "pleated", "--set", "pleat_count=nan"], "must be finite"),
        (["actuator", "show", "pleated", "--set", "mold.key_count=inf"], ""),
        (["arm", "show", "--q-limit", "45"], "at most pi rad"),
        (["arm", "show", "--q-limit", "-45deg"], "above 0"),
        (["arm", "grasp-trials", "--dead-band", "-0.02rad"], "0 or more"),
        (["arm", "grasp-trials", "--repeats", "0"], "--repeats"),
        (["modem", "simulate", "--doppler", "nan"], "finite"),
        (["fish", "depth", "--steps", "2.2", "--baseline", "-3"], "--baseline"),
        (["sim", "arm", "--dt", "1e-9s"], "controller periods"),
        (["analyze", "fem", "pleated", "--pressure", "-600kPa"], "vacuum"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(runner, args, says):
    result = runner.invoke(cli, args)
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)  # no traceback
    assert says in result.output


def test_a_spec_that_is_not_text_is_refused(runner, tmp_path):
    spec = tmp_path / "binary.toml"
    spec.write_bytes(b"\xff\xfe\x00binary")
    result = runner.invoke(cli, ["actuator", "show", "--spec", str(spec)])
    assert result.exit_code == 2 and "not UTF-8 text" in result.output


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["actuator", "show", "foo", "--debug"], ["--debug", "actuator", "show", "foo"]),
        (["--debug", "build"], ["--debug", "build"]),
        (["build", "--out", "x"], ["build", "--out", "x"]),
        (["sweep", "s.toml", "--", "--debug"], ["sweep", "s.toml", "--", "--debug"]),
    ],
)
def test_debug_is_read_wherever_it_is_typed(args, expected):
    from fabkit.cli.main import debug_first

    assert debug_first(args) == expected


@pytest.mark.parametrize(
    ("args", "option", "internal"),
    [
        (["arm", "show", "--segments", "0"], "--segments", "arm.segment_count = 0"),
        (["analyze", "fem", "ribbed", "--elements", "0"], "--elements", "fem.elements = 0"),
        (["modem", "range", "--distances", "0.01"], "--distances", "channel.distance_m = 0.01"),
    ],
)
def test_errors_name_the_option_that_set_the_parameter(runner, args, option, internal):
    bad = runner.invoke(cli, [*args, "--json"])
    assert bad.exit_code == 2
    err = json.loads(bad.stdout)["error"]
    assert err["parameter"] == option and err["message"].startswith(f"{option}: {internal}")


def test_a_finite_float_option_with_a_unit_takes_units():
    from fabkit.cli.common import FiniteFloat

    metres = FiniteFloat(lo=0.1, unit="m")
    assert metres.convert("10m", None, None) == 10.0
    assert metres.convert("250cm", None, None) == 2.5
    assert metres.convert("3", None, None) == 3.0  # a bare number is in the option's unit
    for bad, why in (("10kPa", "not a length"), ("1e999m", "finite"), ("5cm", r"\[0.1, inf\]")):
        with pytest.raises(click.BadParameter, match=why):
            metres.convert(bad, None, None)


def test_the_modem_and_rig_options_take_their_units(runner):
    """--rate 250kHz, --doppler 1m/s, --snr 10dB and --mocap-loss 30% were refused as not
    numbers; a unit of the wrong kind is named with one that fits."""
    bad = runner.invoke(cli, ["modem", "simulate", "--doppler", "1kPa"])
    assert bad.exit_code == 2 and "unit 'kPa' is not a velocity (want e.g. m/s)" in bad.output
    ok = runner.invoke(
        cli, ["modem", "simulate", "--doppler", "1m/s", "--snr", "10dB", "--words", "5"]
    )
    assert ok.exit_code == 0, ok.output
    half = runner.invoke(cli, ["modem", "encode", "--rate", "2.5Hz", "--out", "x.wav"])
    assert half.exit_code == 2 and "whole number of Hz" in half.output


def test_library_warnings_print_in_the_cli_style_and_repeats_are_held_back(runner):
    """A lost mocap stream warned every period as raw ``WARNING:fabkit.control...`` lines."""
    from fabkit.cli.main import LOG_REPEATS

    res = runner.invoke(cli, ["hw", "run", "--emulate", "--duration", "2s", "--mocap-loss", "0.9"])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stderr.splitlines() if "no good frame for" in ln]
    assert lines and all(ln.startswith("warning [mocap_frames]: ") for ln in lines)
    assert "WARNING:fabkit" not in res.stderr
    assert len(lines) <= LOG_REPEATS + 1 and "further ones not shown" in lines[-1]


def test_actuator_show_json_gives_each_parameters_unit(runner):
    """The README said the units were listed under params, which holds bare values."""
    res = runner.invoke(cli, ["actuator", "show", "ribbed", "--json"])
    assert res.exit_code == 0
    data = json.loads(res.stdout)
    specs = {row["name"]: row for row in data["param_specs"]}
    assert specs["length"]["unit"] == "mm" and specs["length"]["min"] == 5.0
    assert set(specs) == set(data["params"])


def test_a_channel_run_past_its_limit_in_one_step_says_so(runner):
    """A p_max so high that the first increment jumps past the limit point printed the rest
    state alone under 'instability at step 0'; a note says how to see the curve."""
    args = ["analyze", "channel", "--material", "ecoflex-00-30", "--diameter", "3mm"]
    res = runner.invoke(cli, [*args, "--wall", "1mm", "--p-max", "1e9kPa"])
    assert res.exit_code == 0, res.output
    assert "note: the first pressure step is past the limit" in res.output
    ok = runner.invoke(cli, [*args, "--wall", "1mm", "--p-max", "5kPa"])
    assert "first pressure step" not in ok.output
