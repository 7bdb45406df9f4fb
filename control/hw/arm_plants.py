"""The simulated arms an emulated rig drives: the quasi-static plant or the MuJoCo chain.

Both take what the emulated Jrk controllers report, the piston positions ``(n, 2)`` [m]
(agonist, antagonist), advance by ``dt`` and return the segment-end poses ``(n+1, 3)``
``[x, y, theta]`` [m, rad] that the NatNet emulator turns into marker groups. The poses are in
the rig's arm plane: base at the origin, tangent along +x (the frame of
:func:`fabkit.control.pcc.forward_kinematics` with ``base_angle = 0``). ``q`` is the true
degree of curvature per segment, for the run's estimate-error check.

- ``"quasistatic"`` (:class:`QuasiStaticArm`): the pneumatic quasi-static plant of
  ``sim.quasistatic`` (gas law per chamber, the lumen of the analysis, first-order lag). Its
  inputs are piston positions. The poses are its PCC forward kinematics.
- ``"mujoco"`` (:class:`MujocoArm`): the 60-link chain of ``sim.mujoco_arm`` (10 rigid links
  per segment, 7.2.1.1), driven by segment torques through the actuation map (7.9):
  ``tau_i = zeta_i l_i`` with ``l_i = (a_i - b_i) / 2`` the differential placement [ticks] of
  the saturated piston placements ``a_i``, ``b_i`` (``model_control.ActuationMap``'s
  convention). The poses are read from the MuJoCo link frames at the segment ends, so Algorithm
  5.1 sees the chain's real shape, not a constant-curvature one.

Parameters of the MuJoCo arm, all from the same generated segment the rest of the rig uses
(``rig_setup.ArmSetup``), so both plants are the same arm to first order:

- ``zeta`` [N m/tick]: the quasi-static plant's static gain at the pre-load ``g = dq/du``
  [rad/m] times the segment's rotational stiffness ``k = EI / L`` [N m/rad], per tick
  (``stroke / 1000`` m): ``zeta = k g stroke / 1000``. The chain's static curvature is then
  ``zeta l / k = g u``, the quasi-static gain. The thesis' identified zeta (7.11,
  2.3-3.4e-5 N m/tick) is not used: it belongs to the thesis' physical arm, whose segments
  (0.06 m, k = 0.037-0.066 N m/rad, 7.11) are not the generated design whose limits and
  gains this rig uses.
- segment stiffness ``k = EI / L``, damping ``d = k tau``. ``tau`` is the plant time constant
  (the Kelvin-Voigt retardation time of ``analysis.impedance``, about 0.2 s in 7.2.2.2). The
  chain's hinges get ``links k`` and ``links d`` (10 springs in series, ``sim.mujoco_arm``).
- segment length and mass: the generated segment's length and elastomer mass, spread over
  the links.
- gravity 0: the rig's arm moves on a horizontal surface (7.2.2.2 sets ``G = 0``).

The chain runs about 100x real time (``sim.mujoco_arm``), so a 50 Hz stream costs well under
a millisecond per frame.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from fabkit.errors import ValidationError
from fabkit.suggest import did_you_mean

from ..controllers import TICKS_FULL_SCALE, to_ticks
from ..model_control import ActuationMap
from ..pcc import forward_kinematics

__all__ = [
    "ARMS",
    "LINKS_PER_SEGMENT",
    "ArmPlant",
    "MujocoArm",
    "QuasiStaticArm",
    "make_arm",
    "mujoco_params",
    "piston_torque",
    "torque_gain",
]

#: Rigid links per segment of the MuJoCo chain (thesis 7.2.1.1: each segment discretised into
#: 10 rigid links).
LINKS_PER_SEGMENT = 10
#: Gravity of the rig's arm (m/s^2): it moves on a horizontal surface (7.2.2.2: G = 0).
RIG_GRAVITY_M_S2 = 0.0
#: The MuJoCo arm hangs along -y at q = 0 (``sim.mujoco_arm``: base angle -pi/2). Turning its
#: plane by +pi/2 gives the rig's frame, with the base tangent along +x.
MUJOCO_BASE_ANGLE = -math.pi / 2


class ArmPlant(Protocol):
    """What the emulated rig needs of a simulated arm."""

    name: str

    @property
    def q(self) -> np.ndarray: ...

    def step(self, pistons_m: np.ndarray, dt: float) -> np.ndarray: ...

    def describe(self) -> dict[str, Any]: ...


class QuasiStaticArm:
    """The quasi-static pneumatic plant of ``sim.quasistatic`` with PCC poses."""

    name = "quasistatic"

    def __init__(self, setup, preload_fraction: float = 0.5) -> None:
        from ..sim.quasistatic import QuasiStaticArmPlant

        self.setup = setup
        self.plant = QuasiStaticArmPlant([setup.segment] * setup.n)
        self._lengths = np.asarray(setup.lengths, float)

    @property
    def q(self) -> np.ndarray:
        return self.plant.q

    def step(self, pistons_m: np.ndarray, dt: float) -> np.ndarray:
        self.plant.step(np.clip(pistons_m, 0.0, self.plant.stroke_m), dt)
        return forward_kinematics(self.plant.q, self._lengths)

    def describe(self) -> dict[str, Any]:
        return {"plant": self.name, "source": self.setup.source}


def torque_gain(setup) -> float:
    """``zeta = k g stroke / 1000`` [N m/tick] (module docstring): the quasi-static static
    gain at the pre-load converted to torque with ``k = EI / L`` of the same segment."""
    k = float(setup.segment.stiffness_Nm_per_rad)
    return k * float(setup.static_gain) * float(setup.stroke_m) / TICKS_FULL_SCALE


def piston_torque(amap: ActuationMap, placements_ticks: np.ndarray) -> np.ndarray:
    """Eq. 7.9 from measured placements: ``tau_i = zeta_i (a_i - b_i) / 2`` [N m] for the
    ``(n, 2)`` agonist and antagonist placements [ticks], each saturated to the stroke (the
    torque :meth:`ActuationMap.torque` says the saturated pistons produce)."""
    p = np.clip(np.asarray(placements_ticks, float), 0.0, amap.full_scale_ticks)
    return amap.gains_Nm_per_tick * (p[:, 0] - p[:, 1]) / 2.0


def mujoco_params(setup):
    """``FemArmParams`` of the rig's arm (module docstring): the generated segment's length,
    mass, stiffness ``EI / L`` and damping ``k tau``, 10 links per segment, no gravity."""
    from ..sim.mujoco_arm import FemArmParams

    links = LINKS_PER_SEGMENT
    k = float(setup.segment.stiffness_Nm_per_rad)
    d = k * float(setup.time_constant_s)
    mass = setup.segment_mass_kg
    if mass is None:  # no generated design to weigh: the thesis' 13 g links (7.2.1.1)
        mass = FemArmParams().segment_mass_kg
    lengths = set(setup.lengths)
    if len(lengths) != 1:
        raise ValidationError(
            f"arm lengths = {list(setup.lengths)}: the MuJoCo arm needs equal segments",
            parameter="arm.lengths",
            value=list(setup.lengths),
        )
    return FemArmParams(
        segments=setup.n,
        links_per_segment=links,
        segment_length_m=lengths.pop(),
        link_mass_kg=mass / links,
        joint_stiffness_Nm_per_rad=k * links,
        joint_damping_Nms_per_rad=d * links,
        gravity_m_s2=RIG_GRAVITY_M_S2,
    )


class MujocoArm:
    """The MuJoCo chain of ``sim.mujoco_arm`` driven through the actuation map (7.9)."""

    name = "mujoco"

    def __init__(self, setup, preload_fraction: float = 0.5) -> None:
        from ..sim.mujoco_arm import MujocoArmPlant

        self.setup = setup
        self.plant = MujocoArmPlant(mujoco_params(setup))
        self.actuation = ActuationMap(
            np.full(setup.n, torque_gain(setup)),
            preload_ticks=preload_fraction * TICKS_FULL_SCALE,
        )
        builder, model = self.plant.builder, self.plant.model
        links = self.plant.links
        # the site at the end of each segment's last link: the segment-end node
        self._ends = np.array(
            [model.site(builder.ends[(i + 1) * links - 1].name).id for i in range(setup.n)]
        )
        self.tau = np.zeros(setup.n)

    @property
    def q(self) -> np.ndarray:
        return self.plant.q()

    def poses(self) -> np.ndarray:
        """Segment-end poses ``(n+1, 3)`` in the rig's frame from the MuJoCo link frames."""
        import mujoco

        plant = self.plant
        mujoco.mj_kinematics(plant.model, plant.data)
        pos = plant.data.site_xpos[self._ends]
        x, y = pos[:, 0], pos[:, 2]  # the chain's plane: world x and z
        theta = MUJOCO_BASE_ANGLE + np.cumsum(plant.q())  # all hinges are parallel
        turn = -MUJOCO_BASE_ANGLE  # rotate the plane so the base points along +x
        c, s = math.cos(turn), math.sin(turn)
        ends = np.column_stack([c * x - s * y, s * x + c * y, theta + turn])
        return np.vstack([np.zeros((1, 3)), ends])

    def step(self, pistons_m: np.ndarray, dt: float) -> np.ndarray:
        ticks = to_ticks(pistons_m, self.setup.stroke_m)
        self.tau = piston_torque(self.actuation, ticks)
        self.plant.step(self.tau, dt)
        return self.poses()

    def describe(self) -> dict[str, Any]:
        p = self.plant.params
        return {
            "plant": self.name,
            "source": self.setup.source,
            "zeta_Nm_per_tick": float(self.actuation.gains_Nm_per_tick[0]),
            "segment_stiffness_Nm_per_rad": p.segment_stiffness_Nm_per_rad,
            "segment_damping_Nms_per_rad": p.segment_damping_Nms_per_rad,
            "segment_mass_kg": p.segment_mass_kg,
            "links": p.n_joints,
        }


#: The simulated arms by name (``[rig] plant``, ``fabkit hw run --plant``).
ARMS = {"quasistatic": QuasiStaticArm, "mujoco": MujocoArm}


def make_arm(kind: str, setup, preload_fraction: float = 0.5) -> ArmPlant:
    """The simulated arm ``kind`` (a key of :data:`ARMS`) for ``setup``."""
    try:
        cls = ARMS[kind]
    except KeyError:
        raise ValidationError(
            f"plant = {kind!r}: must be one of {', '.join(ARMS)}{did_you_mean(kind, ARMS)}",
            parameter="plant",
            value=kind,
        ) from None
    return cls(setup, preload_fraction)
