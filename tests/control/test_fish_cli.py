"""``fabkit fish build|swim|evaluate|depth``."""

from __future__ import annotations

import dataclasses
import json

import mujoco
import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.cli.main import cli as main


def run(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_build_writes_everything_and_refuses_to_overwrite(tmp_path):
    out = tmp_path / "sofi"
    r = run("fish", "build", "--out", str(out), "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    assert data["mold_checks_passed"]
    for name in (
        "manifest.json",
        "sofi.xml",
        "assembly.stl",
        "tail/manifest.json",
        "molds/manifest.json",
        "assembly/ballast.stl",
        "BUILD.md",
        "build_sheet.json",
        "build-assembled.png",
        "molds/film/head-constraint.dxf",
    ):
        assert (out / name).is_file(), name
    # the sheet is the tail's, with the assembly's bubble mix
    assert (
        "Pour " in (out / "BUILD.md").read_text()
        and "Glass Bubbles" in (out / "BUILD.md").read_text()
    )
    mujoco.MjModel.from_xml_path(str(out / "sofi.xml"))
    manifest = json.loads((out / "manifest.json").read_text())
    assert abs(manifest["fish"]["net_buoyancy_n"]) < 1e-9
    before = (out / "sofi.xml").read_bytes()
    r = CliRunner().invoke(main, ["fish", "build", "--out", str(out)])
    assert r.exit_code == 2 and "error:" in r.output
    assert (out / "sofi.xml").read_bytes() == before
    assert run("fish", "build", "--out", str(out), "--force").exit_code == 0


def test_swim_json_and_plot(tmp_path):
    png = tmp_path / "swim.png"
    r = run("fish", "swim", "--duration", "4", "--yaw", "2", "--plot", str(png), "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    assert {"speed_m_s", "turn_radius_m", "dive_speed_m_s", "real_time_factor"} <= set(data)
    assert data["dive_speed_m_s"] == abs(data["vertical_speed_m_s"])
    assert data["thesis"]["speed_m_s"] == 0.235 and data["thesis"]["turn_radius_m"] == 0.782
    assert data["thesis"]["dive_speed_m_s"] == 0.14
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = run("fish", "swim", "--duration", "2")
    assert r.exit_code == 0 and "speed" in r.output
    # the report starts at its title (no blank line where the progress bar was), and a run
    # too short for a tail beat says so instead of printing nan
    assert r.output.splitlines()[0] == "fish swim"
    assert "nan" not in r.output and "undefined (run too short to measure)" in r.output


def test_evaluate_reports_ours_beside_the_thesis():
    r = run("fish", "evaluate", "--duration", "6", "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    assert data["duration_s"] == 6.0 and data["settle_s"] == 3.0  # half the run at most
    for key in ("speed_m_s", "turn_radius_m", "dive_speed_m_s"):
        assert key in data and key in data["thesis"]
    assert data["dive_speed_m_s"] >= 0.0 and data["speed_m_s"] > 0.0
    # left and right turns are mirror images: the same radius within the path fit's noise
    assert data["turn_radius_left_m"] == pytest.approx(data["turn_radius_right_m"], rel=0.1)
    r = run("fish", "evaluate", "--duration", "2")
    assert r.exit_code == 0 and "thesis 0.235 m/s" in r.output
    r = CliRunner().invoke(main, ["fish", "evaluate", "--duration", "-3"])
    assert r.exit_code == 2 and "error: --duration = '-3': must be > 0" in r.output


def test_bad_input_is_one_line():
    r = CliRunner().invoke(main, ["fish", "swim", "--duration", "2", "--yaw", "5"])
    assert r.exit_code == 2
    r = CliRunner().invoke(main, ["fish", "swim", "--duration", "-1"])
    assert r.exit_code == 2 and "error: --duration = '-1': must be > 0" in r.output
    r = CliRunner().invoke(main, ["fish", "depth", "--steps", "80"])
    assert r.exit_code == 2 and "error:" in r.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--steps", "2.2", "--relay-duration", "5"],
            r"--relay-duration: duration_s = 5 s: .* needs 3",
        ),
        (["--steps", ","], r"--steps = '': expected a finite number"),
        (["--steps", "2.2,,2"], r"--steps = '': expected a finite number"),  # was run as 2 steps
        (["--steps", "-1,2"], r"error: --steps: depth -1 m must lie between"),  # not steps: steps:
    ],
)
def test_depth_errors_name_their_option(args, message):
    import re

    r = CliRunner().invoke(main, ["fish", "depth", *args])
    assert r.exit_code == 2 and re.search(message, r.output), r.output


def test_depth_steps(tmp_path):
    r = run("fish", "depth", "--steps", "2.2", "--relay-duration", "40", "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    assert len(data["relay_tests"]) == 2
    assert data["gains"]["kp_m_per_m"] > 0
    assert data["steps"][0]["to_m"] == 2.2


def test_the_tail_amplitude_leaves_out_the_start_and_the_yaw_offset():
    """Half the tail's swing per beat once settled: a yaw command shifts the swing's centre but
    hardly its size. Over the whole run (from rest, through the offset's settling) the yaw-3 run
    read 0.498 rad against 0.27 straight."""
    from fabkit.control.fish.swim import Command, swim

    straight = swim(Command(3, "medium", 0), 12.0)
    turning = swim(Command(3, "medium", 3), 12.0)
    a0, a3 = straight.tail_amplitude_rad(), turning.tail_amplitude_rad()
    assert a3 == pytest.approx(a0, rel=0.15)
    whole = float(np.ptp(turning.tail_angle) / 2)
    assert a3 < 0.8 * whole
    # a steady sine of known size about an offset reads as that size
    wave = 0.3 + 0.2 * np.sin(2 * np.pi * turning.command.frequency_hz * turning.t)
    sine = dataclasses.replace(turning, tail_angle=wave)
    assert sine.tail_amplitude_rad() == pytest.approx(0.2, rel=0.02)
