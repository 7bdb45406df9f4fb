"""Thesis 7.1.3 in simulation: grasp-and-place trials with the Fig. 5-5 state machine.

Each trial places a round object (2-5 cm diameter) at one of the test locations with a hand
placement error, lets it settle under noisy motion capture, plans the approach (Algorithm 5.5),
drives the arm through the approach configurations with TRAJGEN, grasps, moves to the bin and
releases. The arm follows each TRAJGEN reference through a curvature-level tracking model: the
configuration controller (Fig. 5-3) is taken to settle with the segment's lag time constant,
and stick-slip at the rollers leaves each segment anywhere inside a static dead band around
its target (the thesis' failure cause, 7.1.3). A grasp succeeds when the gripper's capture
point ends within the capture region (half a gripper length) of the object's centre.

Every random draw comes from one seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fabkit.analysis.impedance import DAMPING_TIME_S
from fabkit.errors import ValidationError

from .ik import ArmKinematics, solve_ik
from .pcc import forward_kinematics
from .planning import plan_grasp
from .statemachines import GraspAndPlace, GraspInputs, GraspState
from .trajectory import trajgen

#: Motion-capture frame rate [Hz] and position noise [m] (an assumption: a typical OptiTrack
#: marker noise of a few tenths of a millimetre).
MOCAP_RATE_HZ = 20.0
MOCAP_NOISE_M = 3e-4
#: Hand placement error of the object [m, standard deviation] (an assumption).
PLACEMENT_SIGMA_M = 0.005
#: The placed object rolls to rest: initial offset [m] and decay time [s] (an assumption).
ROLL_OFFSET_M = 0.01
ROLL_TIME_S = 0.3
#: Five object locations in the workspace of the six-segment arm with its base at the origin
#: pointing +y (the thesis uses five locations, 7.1.3, without coordinates: our choice), each
#: at least one grid step inside the region where Algorithm 5.5 finds an approach at the rig's
#: 60 deg limit (a 5 cm grid scan of ``plan_grasp`` feasibility: y from ~0.20-0.25 to ~0.40 m).
LOCATIONS = ((0.15, 0.30), (-0.10, 0.32), (0.22, 0.27), (0.00, 0.34), (-0.20, 0.28))


@dataclass(frozen=True)
class Tracking:
    """Curvature tracking of the closed configuration loop: settling lag and stick-slip band.

    ``time_constant_s`` defaults to d/k identified in thesis 7.2.2.2 (``analysis.impedance``);
    ``dead_band_rad`` is the stick-slip band, a stated assumption (the thesis names the effect,
    not its size). ``v_max``/``a_max`` are TRAJGEN's limits per segment.
    """

    time_constant_s: float = DAMPING_TIME_S
    dead_band_rad: float = 0.02
    v_max_rad_s: float = 0.5
    a_max_rad_s2: float = 1.0

    def move(self, q0, q1, rng: np.random.Generator) -> tuple[np.ndarray, float]:
        """Reached configuration and the time to get there (TRAJGEN + 3 lag time constants)."""
        traj = trajgen(q0, q1, self.v_max_rad_s, self.a_max_rad_s2)
        err = rng.uniform(-self.dead_band_rad, self.dead_band_rad, size=len(q1))
        return np.asarray(q1) + err, traj.duration + 3.0 * self.time_constant_s


@dataclass(frozen=True)
class Trial:
    location: tuple[float, float]
    diameter_m: float
    success: bool
    reason: str
    settle_time_s: float
    approach_time_s: float
    return_time_s: float
    capture_error_m: float
    states: tuple[str, ...] = field(default=())


@dataclass(frozen=True)
class TrialsResult:
    trials: tuple[Trial, ...]

    @property
    def successes(self) -> int:
        return sum(t.success for t in self.trials)

    def to_dict(self) -> dict:
        ok = [t for t in self.trials if t.success]
        return {
            "trials": len(self.trials),
            "successes": self.successes,
            "thesis": {"successes": 23, "trials": 25},
            "mean_approach_time_s": float(np.mean([t.approach_time_s for t in ok])) if ok else None,
            "mean_return_time_s": float(np.mean([t.return_time_s for t in ok])) if ok else None,
            "per_trial": [t.__dict__ | {"states": list(t.states)} for t in self.trials],
        }


def _settle(sm: GraspAndPlace, obj: np.ndarray, rng) -> float:
    t, dt = 0.0, 1.0 / MOCAP_RATE_HZ
    direction = rng.normal(size=2)
    direction /= np.linalg.norm(direction)
    while sm.state is GraspState.WAIT_SETTLE:
        rolling = ROLL_OFFSET_M * np.exp(-t / ROLL_TIME_S) * direction
        sm.step(GraspInputs(object_xy=obj + rolling + rng.normal(0, MOCAP_NOISE_M, 2)))
        t += dt
        if t > 30.0:
            raise ValidationError("the object never settled", parameter="settle")
    return t


def grasp_and_place_trials(
    arm: ArmKinematics,
    gripper_length: float,
    locations=LOCATIONS,
    diameters=(0.02, 0.03, 0.04, 0.05, 0.035),
    repeats: int = 5,
    bin_pose=(-0.15, 0.25, np.pi / 2),
    tracking: Tracking | None = None,
    seed: int = 0,
) -> TrialsResult:
    """Run ``repeats`` trials at each location (objects cycle through ``diameters``)."""
    rng = np.random.default_rng(seed)
    track = tracking if tracking is not None else Tracking()
    home = np.zeros(arm.n)
    bin_q = solve_ik(arm, bin_pose).q
    trials = []
    for loc in locations:
        for k in range(repeats):
            diameter = float(diameters[k % len(diameters)])
            obj = np.asarray(loc, float) + rng.normal(0, PLACEMENT_SIGMA_M, 2)
            sm = GraspAndPlace()
            settle_t = _settle(sm, obj, rng)
            plan = plan_grasp(arm, home, obj, diameter / 2, gripper_length)
            sm.step(GraspInputs(plan_feasible=plan.feasible))
            if not plan.feasible:
                trials.append(
                    Trial(
                        tuple(loc),
                        diameter,
                        False,
                        "infeasible approach",
                        settle_t,
                        0.0,
                        0.0,
                        float("nan"),
                        tuple(s.value for s in sm.history),
                    )
                )
                continue
            q, approach_t = home, 0.0
            for target in plan.q:
                q, dt = track.move(q, target, rng)
                approach_t += dt
            tip = forward_kinematics(q, arm.lengths, arm.base_angle)[-1]
            capture = tip[:2] + gripper_length / 2 * np.array([np.cos(tip[2]), np.sin(tip[2])])
            error = float(np.linalg.norm(capture - obj))
            captured = error <= gripper_length / 2
            sm.step(GraspInputs(approach_done=True))
            if not captured:
                trials.append(
                    Trial(
                        tuple(loc),
                        diameter,
                        False,
                        "object outside the capture region",
                        settle_t,
                        approach_t,
                        0.0,
                        error,
                        tuple(s.value for s in sm.history),
                    )
                )
                continue
            sm.step(GraspInputs(gripper_closed=True))
            q, return_t = track.move(q, bin_q, rng)
            sm.step(GraspInputs(at_bin=True))
            sm.step(GraspInputs(gripper_open=True))
            trials.append(
                Trial(
                    tuple(loc),
                    diameter,
                    sm.state is GraspState.DONE,
                    "placed",
                    settle_t,
                    approach_t,
                    return_t,
                    error,
                    tuple(s.value for s in sm.history),
                )
            )
    return TrialsResult(tuple(trials))
