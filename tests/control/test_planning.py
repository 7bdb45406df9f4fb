from pathlib import Path

import numpy as np
import pytest

from fabkit.control.envelope import HullModel, arm_hull
from fabkit.control.environment import load_environment, parse_environment
from fabkit.control.ik import ArmKinematics
from fabkit.control.pcc import forward_kinematics
from fabkit.control.planning import plan_grasp, plan_whole_arm
from fabkit.errors import SpecError, ValidationError

MAZE = Path(__file__).resolve().parents[2] / "examples" / "maze.json"
HULL = HullModel(half_width=0.0168, bulge_gain=0.004)  # the cylindrical arm: 33.5 mm wide


@pytest.fixture(scope="module")
def env():
    return load_environment(MAZE)


def test_maze_has_four_goals_of_twelve_waypoints(env):
    assert len(env.goals) == 4
    assert all(len(g.waypoints) == 12 for g in env.goals)
    np.testing.assert_allclose(np.linalg.norm(env.normals, axis=1), 1.0)


def test_signed_clearance():
    env = parse_environment(
        {
            "boundary": {
                "points": [[0, 0.1], [0.004, 0.1], [-0.004, 0.1]],
                "normals": [[0, 1], [0, 1], [0, 1]],
            }
        }
    )
    c = env.signed_clearance(np.array([[0.0, 0.09], [0.0, 0.11], [0.0, -1.0], [0.5, 0.1]]))
    assert c[0] == pytest.approx(0.01) and c[1] == pytest.approx(-0.01)
    assert np.isinf(c[2]) and np.isinf(c[3])  # far from every wall: free


@pytest.mark.parametrize(
    "bad",
    [
        {},
        {"boundary": {"points": [[0, 0]], "normals": [[0, 0]]}},
        {"boundary": {"points": [[0, 0]], "normals": [[0, 1], [1, 0]]}},
        {"boundary": {"points": [[0, 0]], "normals": [[0, 1]]}, "goals": 5},
        {"boundary": {"points": [[0, 0]], "normals": [[0, 1]]}, "arm": 5},
        {"boundary": {"points": [[0, 0]], "normals": [[0, 1]]}, "goals": [{"waypoints": 1}]},
    ],
)
def test_environment_validation(bad):
    with pytest.raises(SpecError):
        parse_environment(bad)


@pytest.mark.parametrize(
    ("key", "message"),
    [("goals", r"goals = 5: must be a list"), ("arm", r"arm = 5: must be a table")],
)
def test_environment_names_a_key_of_the_wrong_type(key, message):
    data = {"boundary": {"points": [[0, 0]], "normals": [[0, 1]]}, key: 5}
    with pytest.raises(SpecError, match=message):
        parse_environment(data)


@pytest.mark.parametrize("goal", range(4))
def test_whole_arm_planner_reaches_every_goal_inside_the_walls(env, goal):
    arm = ArmKinematics.uniform(6, 0.063, np.deg2rad(60), env.base_angle)
    plan = plan_whole_arm(arm, HULL, env, goal)
    assert len(plan.steps) == 12
    for step, _target in zip(plan.steps, plan.waypoints, strict=True):
        assert step.position_error_m < 1e-4
        assert step.rotation_error_rad < 1e-3
        assert np.all(step.q <= arm.q_max[0] + 1e-6) and np.all(step.q >= arm.q_min[0] - 1e-6)
        # the hull never crosses a wall by more than the bulge model's own size
        assert step.min_clearance_m > -HULL.bulge_gain * np.deg2rad(60)
    tip = forward_kinematics(plan.final.q, arm.lengths, arm.base_angle)[-1]
    np.testing.assert_allclose(tip[:2], plan.waypoints[-1][:2], atol=1e-4)


def test_grasp_planner_approaches_on_shrinking_circles():
    arm = ArmKinematics.uniform(6, 0.063, np.deg2rad(60), np.pi / 2)
    obj, radius, gripper = np.array([0.15, 0.25]), 0.02, 0.06
    plan = plan_grasp(arm, np.zeros(6), obj, radius, gripper)
    assert plan.feasible and len(plan.q) >= 3
    assert np.all(np.diff(plan.radii) < 0)
    for q, r, _phi in zip(plan.q, plan.radii, plan.phi, strict=True):
        tip = forward_kinematics(q, arm.lengths, arm.base_angle)[-1]
        capture = tip[:2] + gripper / 2 * np.array([np.cos(tip[2]), np.sin(tip[2])])
        assert np.linalg.norm(capture - obj) == pytest.approx(r, abs=1e-5)
        # the gripper points at the object's centre
        to_obj = (obj - capture) / np.linalg.norm(obj - capture)
        assert to_obj @ [np.cos(tip[2]), np.sin(tip[2])] == pytest.approx(1.0, abs=1e-6)
    # the last approach leaves the capture point on the object's surface: inside the capture
    # region (half a gripper length) without pushing the object
    assert plan.capture_error_m == pytest.approx(radius, abs=1e-4)
    assert plan.capture_error_m < gripper / 2


def test_grasp_planner_reports_unreachable_objects():
    arm = ArmKinematics.uniform(6, 0.063, np.deg2rad(60), np.pi / 2)
    plan = plan_grasp(arm, np.zeros(6), [1.0, 1.0], 0.02, 0.06)
    assert not plan.feasible and len(plan.q) == 0
    # a kilometre away: the approach circles stop at the first out of reach (the 5e10 steps of
    # 2 cm it would take were once all allocated)
    far = plan_grasp(arm, np.zeros(6), [1e9, 0.0], 0.02, 0.06)
    assert not far.feasible and len(far.q) == 0 and far.solve_time_s < 1.0


@pytest.mark.parametrize(
    ("obj", "radius", "match"),
    [
        ([0.15, 0.25], -0.02, r"obj_radius = -0.02: must be a finite length > 0"),
        ([0.15, 0.25], float("inf"), r"obj_radius = inf"),
        ([0.15, float("nan")], 0.02, r"obj_xy = .*: must be a finite \(x, y\)"),
    ],
)
def test_grasp_planner_names_a_bad_object(obj, radius, match):
    arm = ArmKinematics.uniform(6, 0.063, np.deg2rad(60), np.pi / 2)
    with pytest.raises(ValidationError, match=match):
        plan_grasp(arm, np.zeros(6), obj, radius, 0.06)


def test_hull_of_planned_configuration_is_inside_the_pipe(env):
    arm = ArmKinematics.uniform(6, 0.063, np.deg2rad(60), env.base_angle)
    plan = plan_whole_arm(arm, HULL, env, 0)
    left, right, _ = arm_hull(plan.final.q, arm.lengths, HULL, arm.base_angle)
    assert env.signed_clearance(np.vstack([left, right])).min() > -0.003


def test_a_goal_is_found_by_the_label_in_its_name(env):
    """``arm plan --goal left`` failed although the help offers goals by name; the label in
    the name's brackets finds it, the full name still does, and "sharp" is not "sharp left"."""
    assert env.goal("left").name == "goal 2 (left)" == env.goal("goal 2 (left)").name
    assert env.goal("Sharp Left").name == "goal 4 (sharp left)"
    with pytest.raises(ValidationError, match="no goal named 'sharp'"):
        env.goal("sharp")
