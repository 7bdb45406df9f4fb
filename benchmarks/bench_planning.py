"""Kinematics and planning timings beside their peers and targets, in one run.

Run: ``python benchmarks/bench_planning.py`` (roboticstoolbox-python is optional: without it
the forward-kinematics comparison is skipped).

- forward kinematics of 6 segments: ours versus roboticstoolbox-python's ``fkine`` on the
  equivalent rigid chain (four DH joints per segment, Table 6.1, joint values from the map
  m(q) of eq. 6.3); the tip positions are checked equal;
- optimisation IK (Algorithm 5.3) per solve;
- whole-arm planner (Algorithm 5.4) per waypoint on examples/maze.json: thesis 0.9-1.1 s with
  MATLAB fmincon, target 50 ms;
- grasp plan (Algorithm 5.5) for all approach waypoints: thesis about 1 s, target 50 ms.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.timing import best_of
from fabkit.control.envelope import HullModel
from fabkit.control.environment import load_environment
from fabkit.control.ik import ArmKinematics, solve_ik
from fabkit.control.pcc import forward_kinematics
from fabkit.control.planning import plan_grasp, plan_whole_arm

MAZE = Path(__file__).resolve().parents[1] / "examples" / "maze.json"
L = 0.063


def rtb_chain(n: int):
    import roboticstoolbox as rtb

    links = []
    for _ in range(n):
        links += [
            rtb.RevoluteDH(alpha=np.pi / 2),
            rtb.PrismaticDH(),
            rtb.PrismaticDH(alpha=-np.pi / 2),
            rtb.RevoluteDH(),
        ]
    return rtb.DHRobot(links)


def xi_of(q: np.ndarray) -> np.ndarray:
    """Eq. 6.3: joint values of the RPPR chain for degrees of curvature q."""
    half = q / 2
    d = L * np.sinc(half / np.pi) / 2  # L sin(q/2)/q
    return np.column_stack([half, d, d, half]).ravel()


def row(name: str, ours: float, peer: float | None, peer_name: str) -> None:
    if peer is None:
        print(f"{name:<34}{ours * 1e6:>12.1f} us   {peer_name}: n/a")
    else:
        print(
            f"{name:<34}{ours * 1e6:>12.1f} us   {peer_name}: {peer * 1e6:10.1f} us   "
            f"ratio {peer / ours:8.1f}x"
        )


def main() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, 6)
    ours = best_of(
        lambda: forward_kinematics(q, [L] * 6),
    )
    try:
        robot = rtb_chain(6)
        xi = xi_of(q)
        peer = best_of(
            lambda: robot.fkine(xi),
        )
        # the equivalent chain's frame: x is the chain's z; check the tip agrees (planar map)
        tip = robot.fkine(xi).t
        fk = forward_kinematics(q, [L] * 6)[-1]
        agree = np.isclose(np.hypot(*fk[:2]), np.linalg.norm(tip), atol=1e-12)
    except ImportError:
        peer, agree = None, None
    row("forward kinematics, 6 segments", ours, peer, "roboticstoolbox fkine")
    if agree is not None:
        print(f"{'':<34}tip distance from base agrees: {bool(agree)}")
    arm = ArmKinematics.uniform(6, L, np.deg2rad(60), 0.0)
    targets = forward_kinematics(rng.uniform(-0.8, 0.8, (20, 6)), arm.lengths)[:, -1]
    ik = best_of(lambda: [solve_ik(arm, t) for t in targets], repeat=2) / len(targets)
    print(f"{'optimisation IK (Algorithm 5.3)':<34}{ik * 1e3:>12.2f} ms per solve")
    env = load_environment(MAZE)
    hull = HullModel(0.01675, 0.004)
    times = []
    for goal in range(len(env.goals)):
        plan = plan_whole_arm(arm, hull, env, goal)
        times += [s.solve_time_s for s in plan.steps]
    per = float(np.mean(times))
    print(
        f"{'whole-arm planner, per waypoint':<34}{per * 1e3:>12.1f} ms   thesis 900-1100 ms   "
        f"target 50 ms   ratio to target {per / 0.05:.2f} (median "
        f"{np.median(times) * 1e3:.1f} ms)"
    )
    grasp_arm = ArmKinematics.uniform(6, L, np.deg2rad(60), np.pi / 2)
    g = best_of(lambda: plan_grasp(grasp_arm, np.zeros(6), [0.15, 0.25], 0.02, 0.06), repeat=3)
    print(
        f"{'grasp plan, all approach waypoints':<34}{g * 1e3:>12.1f} ms   thesis ~1000 ms   "
        f"target 50 ms   ratio to target {g / 0.05:.2f}"
    )


if __name__ == "__main__":
    main()
