import json

import numpy as np
import pytest
from click.testing import CliRunner

from fabkit.cli.main import cli
from fabkit.control.simulate import simulate_arm
from fabkit.errors import ValidationError


@pytest.mark.parametrize(
    ("plant", "controller"), [("pcc", "curvature"), ("mujoco", "pid"), ("mujoco", "curvature")]
)
def test_sim_arm_tracks_a_slow_sine(plant, controller):
    result = CliRunner().invoke(
        cli,
        [
            "sim",
            "arm",
            "--plant",
            plant,
            "--controller",
            controller,
            "--omega",
            "0.5",
            "--duration",
            "3s",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    # the reference's own L2 norm is ~0.45 rad: every controller does much better than nothing
    assert 0.0 < data["l2_rad"] < 0.25
    # and stays near it: the peak curvature within twice the reference's (pi/12)
    assert data["peak_abs_q_ref_rad"] == pytest.approx(np.pi / 12, rel=0.01)  # sampled
    assert data["peak_abs_q_rad"] < 2 * data["peak_abs_q_ref_rad"]


def test_impedance_reaches_the_tip_target():
    result = simulate_arm("pcc", "impedance", "step", duration_s=4.0)
    assert result["final_error_m"] < 0.02


def test_bad_choices_are_named():
    with pytest.raises(ValidationError, match="plant = 'rigid'"):
        simulate_arm("rigid")
    bad = CliRunner().invoke(cli, ["sim", "arm", "--duration", "-1s"])
    assert bad.exit_code == 2 and "error:" in bad.output


@pytest.mark.parametrize("plant", ["pcc", "mujoco", "generated"])
def test_every_plant_runs_every_controller(plant):
    """The impedance run on the MuJoCo chain reset with 6 values where it wants 60 hinges, and
    the SIMC PID on the generated arm (tau_c 1.4 ms against fitted delays to 42 ms) diverged to
    3e101 rad; tau_c is now held at SIMC's bound theta + dt / 2."""
    for controller in ("impedance", "pid"):
        result = simulate_arm(plant, controller, "sine", omega=0.5, duration_s=2.0)
        values = [result.get("l2_rad", 0.0), result.get("final_error_m", 0.0)]
        assert all(np.isfinite(values)) and max(values) < 10.0, (controller, result)
        if controller == "pid":
            assert result["simc_tau_c_s"] >= 0.005  # at least dt / 2


def test_a_diverging_loop_is_an_error_not_a_number():
    from fabkit.control.sim.pcc_plant import DIVERGED_RAD, PccPlant
    from fabkit.control.simulate import _plant
    from fabkit.errors import SolverError

    plant, _ = _plant("pcc")
    assert isinstance(plant, PccPlant)
    with pytest.raises(SolverError, match=f"bent past {DIVERGED_RAD:g} rad"):
        for _ in range(200):
            plant.step(np.full(plant.n, 1e6), 0.01)  # a torque no segment can hold


def test_a_sine_above_the_nyquist_limit_is_refused():
    with pytest.raises(ValidationError, match=r"omega = 1e\+09: .* Nyquist") as err:
        simulate_arm("pcc", "curvature", "sine", omega=1e9)
    assert err.value.parameter == "omega"
    # a long period breaks it too, and is named: it was blamed on omega
    with pytest.raises(ValidationError, match=r"dt = 20: .* Nyquist") as err:
        simulate_arm("pcc", "curvature", "sine", dt=20.0, duration_s=50.0)
    assert err.value.parameter == "dt"
    assert simulate_arm("pcc", "curvature", "step", omega=1e9, duration_s=0.1)["l2_rad"] >= 0
