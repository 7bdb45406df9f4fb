"""Task-space planners of the quasi-static arm (thesis 5.4): the whole-arm planner
(Algorithm 5.4) for confined environments and the grasp approach planner (Algorithm 5.5).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize

from fabkit.errors import ValidationError

from .envelope import HullModel, arm_hull, hull_jacobians
from .environment import Environment
from .ik import ArmKinematics, solve_ik
from .model_control import ContactInfo, ContactPlanner, PlanStep, contact_plan
from .pcc import forward_kinematics, tip_jacobian, wrap_angle

# Algorithm 6.1 (contact planning) lives in model_control beside the impedance controller it
# feeds; re-exported here with the other planners (model_control does not import this module)
__all__ = [
    "BARRIER_SCALE_M",
    "PLANNER_FTOL",
    "PLANNER_MAXITER",
    "ContactInfo",
    "ContactPlanner",
    "GraspPlan",
    "PlanResult",
    "PlanStep",
    "WaypointResult",
    "contact_plan",
    "plan_goals",
    "plan_grasp",
    "plan_whole_arm",
]

#: Length scale [m] of the log barrier's argument: ln(a.b / BARRIER_SCALE + 1). Algorithm 5.4
#: writes ln(a.b + 1) in the thesis' working unit; we measure b in arm half-widths (1 cm by
#: default), so the barrier's singularity sits one scale length inside the wall.
BARRIER_SCALE_M = 0.01

#: SLSQP stopping rule of the whole-arm planner. The barrier is only piecewise smooth (the
#: nearest hull point jumps), so line searches stall near the optimum; the pose constraint is
#: met exactly whatever the iteration count (a failed solve falls back to Algorithm 5.3).
#: Measured on examples/maze.json: maxiter 100 / ftol 1e-7 gave 184 ms per waypoint, these give
#: ~75 ms with the same goals reached and no contacts (benchmarks/bench_planning.py).
#: The thesis' fmincon ran up to 2000 function evaluations (5.4.1).
PLANNER_MAXITER = 30
PLANNER_FTOL = 1e-4


@dataclass(frozen=True)
class WaypointResult:
    q: np.ndarray
    solve_time_s: float
    position_error_m: float
    rotation_error_rad: float
    contacts: int
    min_clearance_m: float


@dataclass(frozen=True)
class PlanResult:
    goal: str
    waypoints: np.ndarray
    steps: tuple[WaypointResult, ...] = field(default_factory=tuple)

    @property
    def final(self) -> WaypointResult:
        return self.steps[-1]

    def summary(self) -> dict:
        """Table 7.1's columns: mean planner time per waypoint, final errors, contacts."""
        return {
            "mean_solve_time_s": float(np.mean([s.solve_time_s for s in self.steps])),
            "final_position_error_m": self.final.position_error_m,
            "final_rotation_error_deg": float(np.rad2deg(self.final.rotation_error_rad)),
            "contacts": int(sum(s.contacts for s in self.steps)),
            "min_clearance_m": float(min(s.min_clearance_m for s in self.steps)),
        }

    def to_dict(self) -> dict:
        return {
            "goal": self.goal,
            "waypoints": [
                {
                    "target": self.waypoints[i].tolist(),
                    "q": s.q.tolist(),
                    "solve_time_s": s.solve_time_s,
                    "position_error_m": s.position_error_m,
                    "rotation_error_rad": s.rotation_error_rad,
                    "contacts": s.contacts,
                    "min_clearance_m": s.min_clearance_m,
                }
                for i, s in enumerate(self.steps)
            ],
        }


def _sides(env: Environment, w: np.ndarray) -> tuple[int, int]:
    """Indices of the closest boundary points left and right of the approach vector at w."""
    d = env.points - w[:2]
    heading = np.array([np.cos(w[2]), np.sin(w[2])])
    cross = heading[0] * d[:, 1] - heading[1] * d[:, 0]  # sin(alpha) * |d|
    dist = np.einsum("ij,ij->i", d, d)
    left = np.where(cross > 0, dist, np.inf)
    right = np.where(cross <= 0, dist, np.inf)
    return int(np.argmin(left)), int(np.argmin(right))


def _contacts(env: Environment, q, arm: ArmKinematics, hull: HullModel) -> tuple[int, float]:
    left, right, _ = arm_hull(q, arm.lengths, hull, arm.base_angle)
    pts = np.vstack([left, right])
    clearance = env.signed_clearance(pts)
    # a contact is a run of hull points beyond the wall; count runs per side
    count = 0
    for side in (clearance[: len(left)], clearance[len(left) :]):
        inside = side < 0
        count += int(np.sum(inside[1:] & ~inside[:-1]) + inside[0])
    return count, float(clearance.min())


def plan_whole_arm(
    arm: ArmKinematics,
    hull: HullModel,
    env: Environment,
    goal: int | str = 0,
    q_start=None,
    *,
    barrier_scale: float = BARRIER_SCALE_M,
) -> PlanResult:
    """Algorithm 5.4: advance the end effector through the waypoints of ``goal`` while keeping
    the hull away from the walls (log barrier over the environment points of all past steps)."""
    g = env.goal(goal)
    lengths = np.asarray(arm.lengths, float)
    bounds = list(zip(arm.q_min, arm.q_max, strict=True))
    q = np.zeros(arm.n) if q_start is None else np.asarray(q_start, float)
    remembered: list[int] = []  # e_{i,j} indices over all past waypoints
    steps = []
    for t, w in enumerate(g.waypoints):
        start = time.perf_counter()
        if t == 0:
            res = solve_ik(arm, w, q0=None if q_start is None else q)
            q = res.q
        else:
            for idx in _sides(env, w):
                if idx not in remembered:
                    remembered.append(idx)
            e = env.points[remembered]
            a = env.normals[remembered]

            def objective(qq, e=e, a=a):
                left, right, _ = arm_hull(qq, lengths, hull, arm.base_angle)
                h_all = np.vstack([left, right])
                d = e[:, None, :] - h_all[None, :, :]
                nearest = np.argmin(np.einsum("ijk,ijk->ij", d, d), axis=1)
                b = e - h_all[nearest]
                ab = np.einsum("ij,ij->i", a, b) / barrier_scale
                norm = np.linalg.norm(b, axis=1)
                side = np.where(nearest < len(left), 1.0, -1.0)
                index = np.where(nearest < len(left), nearest, nearest - len(left))
                dh = hull_jacobians(qq, lengths, hull, index, side, arm.base_angle)
                if np.any(ab <= -1.0):
                    # outside the barrier's domain: a steep linear penalty leads back
                    viol = np.maximum(0.0, -ab)
                    grad = 1e6 * np.einsum("i,ij,ijk->k", (viol > 0) / barrier_scale, a, dh)
                    return 1e6 * float(viol.sum()), grad
                value = norm / barrier_scale * np.log(ab + 1.0)
                # d/dq of -sum(|b|/s ln(a.b/s + 1)) with db/dq = -dh/dq (nearest points fixed)
                unit = b / np.maximum(norm, 1e-15)[:, None]
                coef_b = np.log(ab + 1.0)[:, None] / barrier_scale * unit
                coef_a = (norm / barrier_scale / (ab + 1.0) / barrier_scale)[:, None] * a
                grad = np.einsum("ij,ijk->k", coef_b + coef_a, dh)
                return -float(value.sum()), grad

            def pose(qq, w=w):
                tip = forward_kinematics(qq, lengths, arm.base_angle)[-1]
                r = tip - w
                r[2] = wrap_angle(r[2])
                return r

            def pose_jac(qq):
                return tip_jacobian(qq, lengths, arm.base_angle)

            out = minimize(
                objective,
                q,
                jac=True,
                method="SLSQP",
                bounds=bounds,
                constraints=[{"type": "eq", "fun": pose, "jac": pose_jac}],
                options={"maxiter": PLANNER_MAXITER, "ftol": PLANNER_FTOL},
            )
            candidate = out.x
            if np.linalg.norm(pose(candidate)[:2]) > 1e-4:
                # the barrier problem failed to meet the pose: fall back to Algorithm 5.3
                candidate = solve_ik(arm, w, q0=q).q
            q = candidate
        elapsed = time.perf_counter() - start
        tip = forward_kinematics(q, lengths, arm.base_angle)[-1]
        contacts, clearance = _contacts(env, q, arm, hull)
        steps.append(
            WaypointResult(
                q.copy(),
                elapsed,
                float(np.hypot(*(tip[:2] - w[:2]))),
                float(abs(wrap_angle(tip[2] - w[2]))),
                contacts,
                clearance,
            )
        )
    return PlanResult(g.name, g.waypoints, tuple(steps))


def plan_goals(
    arm: ArmKinematics, hull: HullModel, env: Environment, goal: int | str = "all"
) -> list[PlanResult]:
    """Plan one goal (index or name) or every goal (``"all"``) of ``env``."""
    if goal == "all":
        return [plan_whole_arm(arm, hull, env, i) for i in range(len(env.goals))]
    if isinstance(goal, str) and goal.isdigit():
        goal = int(goal)
    return [plan_whole_arm(arm, hull, env, goal)]


@dataclass(frozen=True)
class GraspPlan:
    """Approach configurations of Algorithm 5.5 and what they achieve."""

    q: np.ndarray  # (numMoves, n)
    radii: np.ndarray  # approach circle radii [m]
    phi: np.ndarray  # approach angles [rad]
    feasible: bool
    capture_error_m: float  # distance of the object centre from the gripper's capture point
    solve_time_s: float


def plan_grasp(
    arm: ArmKinematics,
    q_meas,
    obj_xy,
    obj_radius: float,
    gripper_length: float,
    *,
    gripper_offset: float | None = None,
    step: float = 0.02,
    weights=None,
    q_off=None,
) -> GraspPlan:
    """Algorithm 5.5 (PLANGRASPAPPROACH / FINDOPTIMALCONFIG).

    The gripper is mounted at the arm tip along the tip tangent; its capture point lies
    ``gripper_offset`` (default half the gripper length: the thesis' capture region) beyond the
    tip. Each approach pose puts the capture point on a circle of shrinking radius around the
    object with the gripper pointing at the object's centre, minimising the weighted deviation
    from ``q_off``. A feasibility check by forward kinematics (reach of the arm) runs before
    every optimisation.
    """
    start = time.perf_counter()
    q_meas = np.asarray(q_meas, float)
    lengths = np.asarray(arm.lengths, float)
    obj = np.asarray(obj_xy, float)
    g_off = gripper_length / 2.0 if gripper_offset is None else gripper_offset
    for name, value in (("obj_radius", obj_radius), ("step", step)):
        if not (math.isfinite(value) and value > 0):
            raise ValidationError(
                f"{name} = {value!r}: must be a finite length > 0 (m)", parameter=name, value=value
            )
    if obj.shape != (2,) or not np.all(np.isfinite(obj)):
        raise ValidationError(
            f"obj_xy = {obj_xy!r}: must be a finite (x, y) in metres", parameter="obj_xy"
        )
    w_off = q_meas if q_off is None else np.asarray(q_off, float)
    wts = np.ones(arm.n) if weights is None else np.asarray(weights, float)
    tip = forward_kinematics(q_meas, lengths, arm.base_angle)[-1]
    capture = tip[:2] + g_off * np.array([np.cos(tip[2]), np.sin(tip[2])])
    d1 = float(np.linalg.norm(obj - capture))
    d2 = d1 - obj_radius
    reach = float(lengths.sum())
    phi0 = float(np.arctan2(*(capture - obj)[::-1]))
    moves = max(1, int(np.floor(max(d2, 0.0) / step)))
    # a circle point lies at least |obj| - r from the base, so radii below r_min are out of
    # reach: keep the radii down to the first of them (where the loop stops), not every step
    # toward an object kilometres away
    r_min = float(np.linalg.norm(obj)) - reach - g_off
    if d2 > 0 and r_min > d1 - d2:
        moves_kept = max(1, min(moves, math.floor((d1 - r_min) * moves / d2) + 1))
    else:
        moves_kept = moves
    radii = d1 - np.arange(1, moves_kept + 1) * d2 / moves
    qs, phis = [], []
    q = q_meas.copy()
    feasible = True
    for r in radii:
        phi = phi0

        def residual(x, r=r):
            qq, ph = x[:-1], x[-1]
            t = forward_kinematics(qq, lengths, arm.base_angle)[-1]
            cap = t[:2] + g_off * np.array([np.cos(t[2]), np.sin(t[2])])
            target = obj + r * np.array([np.cos(ph), np.sin(ph)])
            return np.concatenate([cap - target, [wrap_angle(t[2] - (ph + np.pi))]])

        def cost(x):
            dq = x[:-1] - w_off
            return float(wts @ dq**2), np.concatenate([2 * wts * dq, [0.0]])

        # feasibility by forward kinematics: the capture circle must be within reach
        if np.linalg.norm(obj + r * np.array([np.cos(phi), np.sin(phi)])) > reach + g_off:
            feasible = False
            break
        lo = np.append(arm.q_min, -np.inf)
        hi = np.append(arm.q_max, np.inf)
        x0 = np.append(q, phi)
        for attempt in range(2):
            out = minimize(
                lambda x: cost(x)[0],
                x0,
                jac=lambda x: cost(x)[1],
                method="SLSQP",
                bounds=list(zip(lo, hi, strict=True)),
                constraints=[{"type": "eq", "fun": residual}],
                options={"maxiter": PLANNER_MAXITER, "ftol": PLANNER_FTOL},
            )
            if np.linalg.norm(residual(out.x)) <= 1e-5 or attempt == 1:
                break
            # a straight or far-off start is a singular point of the pose constraint: first
            # reach the circle by bounded least squares, then minimise the deformation again
            x0 = least_squares(residual, np.clip(x0 + 0.05, lo, hi), bounds=(lo, hi)).x
        if np.linalg.norm(residual(out.x)) > 1e-5:
            feasible = False
            break
        q, phi0 = out.x[:-1], float(out.x[-1])
        qs.append(q.copy())
        phis.append(phi0)
    final_q = qs[-1] if qs else q_meas
    t = forward_kinematics(final_q, lengths, arm.base_angle)[-1]
    cap = t[:2] + g_off * np.array([np.cos(t[2]), np.sin(t[2])])
    return GraspPlan(
        np.array(qs).reshape(-1, arm.n),
        radii[: len(qs)],
        np.array(phis),
        feasible,
        float(np.linalg.norm(cap - obj)),
        time.perf_counter() - start,
    )
