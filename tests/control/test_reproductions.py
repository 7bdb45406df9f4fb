import json

import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.cli.main import cli


def test_reproduce_identification_cli_puts_ours_beside_the_thesis():
    result = CliRunner().invoke(cli, ["reproduce", "identification", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    k = np.array(data["ours"]["stiffness_Nm_per_rad"])
    d = np.array(data["ours"]["damping_Nms_per_rad"])
    assert data["thesis"]["stiffness_Nm_per_rad"] == [0.498, 0.510]
    # the augmented model as the known-force model gives the same answer as the test's
    # point-mass reference (tests/control/test_identification.py): about 0.5 and 2.0
    np.testing.assert_allclose(k[1:], 0.5, rtol=0.03)
    np.testing.assert_allclose(k[0], 0.5, rtol=0.15)
    np.testing.assert_allclose(d, 2.0, rtol=0.05)
    text = CliRunner().invoke(cli, ["reproduce", "identification"])
    assert text.exit_code == 0 and "0.498-0.510" in text.output


def test_fig7_6_quick_curvature_controller_beats_the_pid_at_1_rad_s():
    from fabkit.control.reproductions import THESIS_SIMC_KP, fig7_6

    omega = 1.0
    result = fig7_6([omega], duration_s=2 * 2 * np.pi / omega)  # two periods from rest
    ours = result["ours"]
    assert ours["omega_rad_s"] == [1.0]
    # measured 0.040 rad (6.29) against 0.138 rad (PID); the reference's own rms is 0.45 rad
    assert ours["l2_curvature_rad"][0] < 0.5 * ours["l2_pid_rad"][0]
    assert ours["curvature_beats_pid_from_1_rad_s"] is True
    # the SIMC gains come from our identified models; tau_c from the thesis' kP (7.4) makes
    # our kP straddle the thesis' values (same median ratio by construction)
    kp = np.array(result["setup"]["pid_kp"])
    assert np.median(kp / np.array(THESIS_SIMC_KP)) == pytest.approx(1.0, rel=0.2)
    assert result["thesis"]["curvature_beats_pid_from_rad_s"] == 1.0


def test_fig7_6_rejects_bad_frequencies():
    from fabkit.control.reproductions import fig7_6
    from fabkit.errors import ValidationError

    with pytest.raises(ValidationError, match="frequencies"):
        fig7_6([0.0])


@pytest.mark.slow
def test_surface_tracing_reduced_impedance_reaches_the_wall_and_beats_the_benchmark():
    from fabkit.control.reproductions import SURFACE_WALL_X_M, surface_tracing

    result = surface_tracing(2, 6.0, contact_step_s=1e-3)
    imp, pid = result["ours"]["impedance"], result["ours"]["pid"]
    assert len(imp["runs"]) == len(pid["runs"]) == 2
    for run in imp["runs"]:
        assert run["contact_at_s"] is not None and run["contact_at_s"] < 3.0
        # pressed against the wall (the field 7.8 holds it within a few mm)
        assert abs(run["final_tip_m"][0] - SURFACE_WALL_X_M) < 0.01
    # after 6 s the impedance runs are still sliding toward their targets; the benchmark is stuck
    assert imp["final_error_m"]["mean"] < 0.5 * pid["final_error_m"]["mean"]
    e = imp["final_error_m"]
    assert e["min"] <= e["mean"] <= e["max"]
    assert result["thesis"]["impedance_final_error_m"]["mean"] == 2e-3


@pytest.mark.slow
def test_surface_tracing_mid_span_target_holds_the_contact_and_arrives():
    """The mid-span target (y = -0.5 m) used to bounce off the wall at ~8 Hz (touching ~10 % of
    the samples) and end 1-2 cm away; with the integral of 6.6 held through the exploration
    and the thesis' loop period it stays on the wall and slides to the target."""
    from fabkit.control import reproductions as rp

    run = rp._surface_trial(
        (rp.SURFACE_WALL_X_M, -0.5),
        "impedance",
        12.0,
        rp.SURFACE_CONTROL_PERIOD_S,
        None,
        rp.SURFACE_CONTACT_STEP_S,
    )
    assert run["touching_fraction"] > 0.8  # measured 0.96; 0.10 before
    assert run["final_error_m"] < 3e-3  # measured 8e-4 m after 12 s; 1.2 cm before


@pytest.mark.slow
def test_reproduce_fig7_6_quick_cli_json_and_plot(tmp_path):
    png = tmp_path / "fig7-6.png"
    result = CliRunner().invoke(
        cli, ["reproduce", "fig7-6", "--quick", "--json", "--plot", str(png)]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert len(data["ours"]["l2_pid_rad"]) == 4 and "claim" in data["thesis"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = CliRunner().invoke(cli, ["reproduce", "fig7-6", "--quick", "--plot", str(png)])
    assert again.exit_code == 2 and "error:" in again.output  # no overwrite without --force


# -- physical (7.2.2.3, Fig. 7-13) ---------------------------------------------------------------


def test_physical_saturation_is_what_limits_the_thesis_parameters():
    from fabkit.control.model_control import ActuationMap
    from fabkit.control.reproduce_physical import (
        PHYSICAL_ZETA_NM_PER_TICK,
        physical,
        physical_cases,
        physical_model,
        raised_cosine_reference,
    )

    kwargs = {
        "amplitudes_deg": (13.0,),
        "omega_multiples": (8,),
        "duration_s": 8.0,
        "controllers": ("curvature",),
    }
    real = physical(**kwargs, seed=0)
    ideal = physical(**kwargs, seed=None, saturate=False)
    assert [r["case"] for r in real["ours"]["cases"]][1:] == ["7.13", "7.14"]
    assert "claim" in real["thesis"] and real["thesis"]["parameters"]["mass_kg"] == 0.334
    # (6.29)'s feed-forward for (7.12) needs more than zeta * 500 ticks on segment 1: the
    # inertia of 0.334 kg segments at omega = 2.5 rad/s (B ddq_r) dwarfs k q_r
    _, alpha, omega = physical_cases((13.0,), (8,))[0]
    m, ref = physical_model(), raised_cosine_reference(alpha, omega)
    peak = max(
        abs(m.B(ref(t)[0]) @ ref(t)[2] + m.C(ref(t)[0], ref(t)[1]) @ ref(t)[1])[0]
        for t in np.linspace(0, 2 * np.pi / omega, 50)
    )
    limit = ActuationMap(np.array(PHYSICAL_ZETA_NM_PER_TICK)).torque_limit_Nm[0]
    assert peak > 5 * limit
    for r_real, r_ideal in zip(real["ours"]["cases"], ideal["ours"]["cases"], strict=True):
        assert r_real["saturated_fraction_curvature"] > 0.5
        assert r_ideal["saturated_fraction_curvature"] == 0.0
        # unlimited pistons and the exact model track better than the saturated arm
        assert r_ideal["l2_curvature_rad"] < 0.8 * r_real["l2_curvature_rad"]
    (hold,) = [r for r in ideal["ours"]["cases"] if r["case"] == "7.14"]
    # (7.14): the model anticipates the torque that keeps segments 1-2 near 0 (their rms stays
    # well below the 13 deg amplitude the others swing with) with larger tau_1, tau_2
    assert hold["q12_rms_rad"] < 0.5 * np.radians(13.0)
    assert hold["tau12_to_tau36_amplitude"] > 1.0


@pytest.mark.slow
def test_reproduce_physical_quick_cli_json_and_plot(tmp_path):
    png = tmp_path / "fig7-13.png"
    result = CliRunner().invoke(
        cli, ["reproduce", "physical", "--quick", "--json", "--plot", str(png)]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert {"ours", "thesis", "setup"} <= set(data)
    cases = data["ours"]["cases"]
    assert len(cases) == 3 and all(c["l2_pid_rad"] > 0 for c in cases)
    assert len(data["setup"]["pid_kp"]) == 6  # SIMC gains identified on the plant
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
