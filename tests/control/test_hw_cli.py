"""``fabkit hw``: run, probe and calibrate against the emulated rig; errors exit 2."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from fabkit.cli.main import cli

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "hw.toml"


def invoke(*args):
    return CliRunner().invoke(cli, list(args))


def test_hw_run_json_reports_the_issue_fields():
    res = invoke("hw", "run", "--emulate", "--controller", "curvature", "--duration", "1", "--json")
    assert res.exit_code == 0, res.output
    report = json.loads(res.output)
    for key in ("loop_rate_hz", "latency_ms", "dropped_packets", "limit_violations"):
        assert key in report
    assert report["emulated"] and report["limits_exceeded"] == 0
    assert report["latency_ms"]["samples"] > 0


def test_hw_run_with_the_example_config_prints_a_table():
    res = invoke("hw", "run", "--config", str(EXAMPLE), "--emulate", "--duration", "1s")
    assert res.exit_code == 0, res.output
    assert "six-segment arm (emulated, quasistatic arm)" in res.output and "latency" in res.output


def unstalled_json_run(*args, attempts: int = 3):
    """``fabkit hw run ... --json``, run again (up to ``attempts``) while the machine stalled
    the loop; the last run's result and report."""
    for _ in range(attempts):
        res = invoke(*args, "--json")
        if res.exit_code != 0:
            return res, None
        report = json.loads(res.output)
        if not report["jitter_ms"]["stalled"]:  # hil.STALL_PERIODS
            break
    return res, report


def test_hw_run_on_the_mujoco_arm():
    res, report = unstalled_json_run(
        "hw", "run", "--emulate", "--plant", "mujoco", "--duration", "1"
    )
    assert res.exit_code == 0, res.output
    assert report["plant"]["plant"] == "mujoco" and report["plant"]["links"] == 60
    assert report["limits_exceeded"] == 0 and report["safety"]["final_state"] == "ok"
    assert 40 < report["loop_rate_hz"] < 60
    res = invoke("hw", "run", "--plant", "pcc", "--duration", "1")
    assert res.exit_code == 2 and "Traceback" not in res.output


def test_hw_probe_json():
    res = invoke("hw", "probe", "--json")
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert len(data["channels"]) == 12 and data["mocap"]["natnet_version"] == "3.0.0.0"


def test_hw_calibrate_prints_the_toml_line():
    res = invoke("hw", "calibrate", "--levels", "2", "--settle", "0.6s")
    assert res.exit_code == 0, res.output
    assert "static_gain_rad_per_m = [" in res.output


def test_errors_exit_2_with_one_line(tmp_path):
    res = invoke("hw", "run", "--duration", "-1")
    # the option the user typed first, then the library parameter it set
    assert res.exit_code == 2 and res.output.startswith("error: --duration: duration_s = -1")
    res = invoke("hw", "run", "--config", str(tmp_path / "nope.toml"))
    assert res.exit_code == 2 and "cannot read rig config" in res.output
    res = invoke("hw", "run", "--mocap-loss", "1.5", "--duration", "1")
    assert res.exit_code == 2 and "loss" in res.output
    assert "Traceback" not in res.output


def test_a_real_port_without_pyserial_names_the_package(tmp_path):
    cfg = tmp_path / "hw.toml"
    cfg.write_text('[ports.jrk]\npath = "/dev/ttyFABKIT-NONE"\n[mocap]\ncommand_port = 9\n')
    res = invoke("hw", "probe", "--config", str(cfg))
    assert res.exit_code == 2
    assert "pyserial" in res.output or "cannot open serial port" in res.output


def test_hw_run_says_when_the_machine_stalled_the_loop(monkeypatch):
    """With the stall threshold at 0 every run reads as stalled: the table says its timing is
    the machine's, and the JSON carries the flag."""
    from fabkit.control.hw import hil

    monkeypatch.setattr(hil, "STALL_PERIODS", 0.0)
    res = invoke("hw", "run", "--config", str(EXAMPLE), "--emulate", "--duration", "0.5s")
    assert res.exit_code == 0, res.output
    assert "(stalled: the machine held the loop" in res.output
    res = invoke("hw", "run", "--config", str(EXAMPLE), "--emulate", "--duration", "0.5s", "--json")
    assert json.loads(res.output)["jitter_ms"]["stalled"] is True
