"""The thesis' finite element soft arm (7.2.1.1) in Exudyn, a cross-check of the MuJoCo chain.

The same mechanism as :mod:`fabkit.control.sim.mujoco_arm`, built from the same
:class:`~fabkit.control.sim.mujoco_arm.FemArmParams` but by an independent multibody code: one
``ObjectKinematicTree`` (minimal coordinates, one ``RevoluteZ`` joint per link, 60 in all) on a
``NodeGenericODE2`` that holds the 60 hinge angles ``q_FEM``.

Frames. Exudyn's global x-y plane *is* the planar frame of :mod:`fabkit.control` (no axis
swap): gravity is ``(0, -g, 0)``, every link hangs along its local ``-y`` at ``q_FEM = 0`` and
turns about ``+z``, so a positive angle is counter-clockwise, the convention of the MuJoCo plant
(whose hinge axis ``-y_world`` gives the same sense in its x-z plane).

Links (as the MuJoCo builder places them). Joint offsets from the parent joint: the first
hinge half a link below the base with ``layout = "staggered"`` (at the base with
``"link-start"``), then one link length ``l`` apart; each link's mass ``m`` sits ``l / 2``
below its hinge with a thin-rod inertia ``m l^2 / 12`` about the hinge-parallel and in-plane
axes and ``m l^2 / 1200`` about the rod axis (the values ``mujoco_arm`` compiles; the tests read
the compiled ``body_inertia``). The "end" of a link is ``l / 2`` (staggered) or ``l``
(link-start) below its hinge, the MuJoCo sites; the tip is the last link's end.

Spring-dampers and actuation. The tree's joint PD terms ``P (u_o - q) + D (v_o - dq)`` with
zero offsets are exactly the linear torsional spring-damper ``-k q - d dq`` of every hinge
(``P = k_joint``, ``D = d_joint``). The segment torque ``tau_i`` enters through the tree's
``jointForceVector`` on every hinge of segment ``i`` (Exudyn applies it ``+`` on the link and
``-`` on its parent), the generalised force of the MuJoCo plant's torque pair (6.2.3).

Integration. Exudyn's implicit generalised-alpha (spectral radius 0.9, modified Newton, dense
LU) at ``params.timestep_s`` (5 ms) or finer. The chain is overdamped and stiff (link inertia
~1e-6 kg m^2 against 20 N m s/rad: after a torque change the hinge rates settle to ``tau / d``
within ~1e-7 s), which an implicit scheme handles at any step; the step is limited by the
accuracy of the slow ``d / k = 4`` s hinge mode, the gravity coupling and that unresolved rate
jump, which generalised-alpha spreads over the first step after each torque change (about half
a step of lag: ~1e-3 rad on a 1 N m step at 5 ms, ~2e-4 rad at 1 ms, against MuJoCo at 0.5 ms).
The solver starts from zero accelerations rather than the true ones (``INITIAL_ACCELERATIONS``):
the true initial acceleration of a torque step (~1e6 rad/s^2) belongs to that unresolved mode and
makes the scheme ring (measured on a 1 N m step against MuJoCo at 0.5 ms: a maximum deviation
of 1.6e-3 rad at 5 ms steps and 2.1e-3 rad at 1 ms with them, 1.1e-3 and 2.3e-4 rad without;
with spectral radius 0 and them it diverged). The torque is held over each output interval
``dt`` (zero-order hold, sampled at its start), as a loop of :meth:`MujocoArmPlant.step` calls
holds it. Exudyn's console output is switched off and nothing is written to disk (no solution or
sensor files).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from fabkit.analysis.fem import quiet_exudyn
from fabkit.control.sim.mujoco_arm import SUBSTEP_SLACK, FemArmParams, check_per_segment
from fabkit.errors import SolverError, ValidationError

__all__ = ["ExudynArmPlant", "link_inertia_kg_m2"]


#: Axial inertia as a fraction of the transverse thin-rod value, as ``mujoco_arm`` builds it (a
#: small term that keeps the 3D inertia tensor positive definite; it has no planar effect).
AXIAL_INERTIA_FRACTION = 1e-2

#: Start generalised-alpha from the true accelerations? No: see the module docstring.
INITIAL_ACCELERATIONS = False
#: Fraction of ``dt`` by which a step start may precede ``t0 + k dt`` and still start
#: interval ``k`` (float noise of the accumulated step times, far below one substep).
HOLD_SLACK = 1e-6

Torque = np.ndarray | Callable[[float], np.ndarray]


def link_inertia_kg_m2(params: FemArmParams) -> np.ndarray:
    """Principal inertia ``(3,)`` [kg m^2] of one link about its centre: ``(transverse in-plane,
    hinge axis, rod axis)`` = ``m l^2 / 12 * (1, 1, 1/100)``, the MuJoCo link's thin rod."""
    m, length = params.link_mass_kg, params.link_length_m
    transverse = m * length**2 / 12.0
    return np.array([transverse, transverse, transverse * AXIAL_INERTIA_FRACTION])


class ExudynArmPlant:
    """Segment torques in, PCC curvatures out, on the 60-hinge Exudyn kinematic tree.

    Shapes as :class:`~fabkit.control.sim.mujoco_arm.MujocoArmPlant`: ``tau``, ``q``, ``dq`` are
    ``(n,)`` [N m, rad, rad/s], ``q_fem`` ``(n * links,)``, positions planar ``(x, y)`` [m].
    """

    def __init__(self, params: FemArmParams | None = None) -> None:
        import exudyn as exu
        from exudyn import itemInterface as ei

        self.exu = exu
        self.params = params if params is not None else FemArmParams()
        p = self.params
        self.n = p.segments
        self.links = p.links_per_segment
        self.lengths = np.full(self.n, p.segment_length_m)
        self.masses = np.full(self.n, p.segment_mass_kg)
        nj, length = p.n_joints, p.link_length_m
        staggered = p.layout == "staggered"
        end_drop = length / 2.0 if staggered else length
        offsets = [[0.0, -(length / 2.0 if staggered else 0.0), 0.0]]
        offsets += [[0.0, -length, 0.0]] * (nj - 1)
        ix, iz, iaxial = link_inertia_kg_m2(p)  # MuJoCo order: in-plane, hinge, rod axis
        inertia = np.diag([ix, iaxial, iz])  # Exudyn link frame: x in-plane, y rod, z hinge

        self.sc = exu.SystemContainer()
        mbs = self.mbs = self.sc.AddSystem()
        zeros = [0.0] * nj
        self.node = mbs.AddNode(
            ei.NodeGenericODE2(
                numberOfODE2Coordinates=nj,
                referenceCoordinates=zeros,
                initialCoordinates=zeros,
                initialCoordinates_t=zeros,
            )
        )
        self.tree = mbs.AddObject(
            ei.ObjectKinematicTree(
                nodeNumber=self.node,
                gravity=[0.0, -p.gravity_m_s2, 0.0],
                jointTypes=[exu.JointType.RevoluteZ] * nj,
                linkParents=list(range(-1, nj - 1)),
                jointTransformations=exu.Matrix3DList([np.eye(3)] * nj),
                jointOffsets=exu.Vector3DList(offsets),
                linkInertiasCOM=exu.Matrix3DList([inertia] * nj),
                linkCOMs=exu.Vector3DList([[0.0, -length / 2.0, 0.0]] * nj),
                linkMasses=[p.link_mass_kg] * nj,
                jointForceVector=zeros,
                jointPositionOffsetVector=zeros,
                jointVelocityOffsetVector=zeros,
                jointPControlVector=[p.joint_stiffness_Nm_per_rad] * nj,
                jointDControlVector=[p.joint_damping_Nms_per_rad] * nj,
                visualization=ei.VObjectKinematicTree(show=False),
            )
        )
        out = exu.OutputVariableType
        self._ends = [
            mbs.AddSensor(
                ei.SensorKinematicTree(
                    objectNumber=self.tree,
                    linkNumber=j,
                    localPosition=[0.0, -end_drop, 0.0],
                    outputVariableType=out.Position,
                    storeInternal=False,
                    writeToFile=False,
                    visualization=ei.VSensorKinematicTree(show=False),
                )
            )
            for j in range(nj)
        ]
        self._sensor_q = self._node_sensor(ei, out.Coordinates)
        self._sensor_dq = self._node_sensor(ei, out.Coordinates_t)
        mbs.SetPreStepUserFunction(self._pre_step)
        self._hold: dict | None = None
        self.reset()

    def _node_sensor(self, ei, variable):
        return self.mbs.AddSensor(
            ei.SensorNode(
                nodeNumber=self.node,
                outputVariableType=variable,
                storeInternal=True,
                writeToFile=False,
                visualization=ei.VSensorNode(show=False),
            )
        )

    # ---- state ---------------------------------------------------------------------------
    def reset(self, q_fem=None, dq_fem=None) -> None:
        """Back to ``t = 0`` at ``q_FEM`` (default 0, hanging straight) with ``dq_FEM``."""
        nj = self.params.n_joints
        self._q = np.zeros(nj) if q_fem is None else self._check_fem(q_fem, "q_fem")
        self._dq = np.zeros(nj) if dq_fem is None else self._check_fem(dq_fem, "dq_fem")
        self._time = 0.0
        self._load_state()

    def reset_curvature(self, q, dq=None) -> None:
        """Reset to constant-curvature segments: each hinge gets ``q_i / links``."""
        q = check_per_segment(q, self.n, "q")
        dq = np.zeros(self.n) if dq is None else check_per_segment(dq, self.n, "dq")
        self.reset(np.repeat(q / self.links, self.links), np.repeat(dq / self.links, self.links))

    def _load_state(self, *, at_rest: bool = False) -> None:
        """Make the stored state (with zero rates if ``at_rest``) the initial and current
        configuration of the system."""
        dq = np.zeros_like(self._dq) if at_rest else self._dq
        self.mbs.SetNodeParameter(self.node, "initialCoordinates", self._q.tolist())
        self.mbs.SetNodeParameter(self.node, "initialCoordinates_t", dq.tolist())
        with quiet_exudyn(self.exu):
            self.mbs.Assemble()

    @property
    def n_dof(self) -> int:
        """Degrees of freedom of the assembled system (ODE2 coordinates)."""
        return len(self.mbs.systemData.GetODE2Coordinates())

    @property
    def time(self) -> float:
        return self._time

    def q_fem(self) -> np.ndarray:
        return self._q.copy()

    def dq_fem(self) -> np.ndarray:
        return self._dq.copy()

    def q(self) -> np.ndarray:
        """The PCC curvatures: hinge angles summed per segment (7.2.1.1)."""
        return self._q.reshape(self.n, self.links).sum(axis=1)

    def dq(self) -> np.ndarray:
        return self._dq.reshape(self.n, self.links).sum(axis=1)

    def link_ends(self) -> np.ndarray:
        """Planar positions ``(n * links, 2)`` of every link end, base to tip (Exudyn's own
        kinematics of the tree at the current state)."""
        current = self.exu.ConfigurationType.Current
        self.mbs.systemData.SetODE2Coordinates(self._q.tolist(), configuration=current)
        pos = [self.mbs.GetSensorValues(s, configuration=current) for s in self._ends]
        return np.asarray(pos, dtype=float)[:, :2]

    def tip(self) -> np.ndarray:
        """Planar tip position ``(x, y)`` [m] at the current state."""
        current = self.exu.ConfigurationType.Current
        self.mbs.systemData.SetODE2Coordinates(self._q.tolist(), configuration=current)
        return np.asarray(self.mbs.GetSensorValues(self._ends[-1], configuration=current))[:2]

    # ---- simulation ----------------------------------------------------------------------
    def simulate(
        self, tau: Torque, duration: float, dt: float, *, max_step: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate ``duration`` [s] from the current state; returns ``(t, q)``.

        ``tau`` is a constant ``(n,)`` [N m] or a function of the plant time ``tau(t) -> (n,)``,
        sampled at ``t_k = t_0 + k dt`` and held over ``[t_k, t_k + dt)``. ``t`` is ``(m,)``
        with ``m = duration / dt + 1`` (``duration`` must be a whole number of ``dt``), ``q``
        the summed curvatures ``(m, n)``. Integration steps are ``dt`` split into equal substeps
        no longer than ``max_step`` (default ``params.timestep_s``). The state carries over to
        the next call.
        """
        if not dt > 0.0 or not duration > 0.0:
            raise ValidationError(
                f"duration = {duration}, dt = {dt}: both must be positive (s)", parameter="dt"
            )
        samples = round(duration / dt)
        if samples < 1 or abs(samples * dt - duration) > SUBSTEP_SLACK * duration + 1e-12:
            raise ValidationError(
                f"duration = {duration} s is not a whole number of dt = {dt} s",
                parameter="duration",
                value=duration,
            )
        h_max = self.params.timestep_s if max_step is None else float(max_step)
        if not h_max > 0.0:
            raise ValidationError(
                f"max_step = {max_step}: must be positive (s)", parameter="max_step"
            )
        substeps = max(1, math.ceil(dt / h_max - SUBSTEP_SLACK))
        tau_fn = tau if callable(tau) else self._constant(tau)
        t0 = self._time
        first = check_per_segment(tau_fn(t0), self.n, "tau")
        self._hold = {"fn": tau_fn, "t0": t0, "dt": dt, "h": dt / substeps, "k": 0, "error": None}
        self._set_torque(first)

        exu = self.exu
        ss = exu.SimulationSettings()
        ss.solution.file.write = False  # no hidden file writes (default: solution/...)
        ss.solution.sensors.writePeriod = dt
        ss.timeIntegration.verboseMode = 0
        ss.timeIntegration.startTime = t0
        ss.timeIntegration.endTime = t0 + samples * dt
        ss.timeIntegration.numberOfSteps = samples * substeps
        ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = INITIAL_ACCELERATIONS
        ss.linearSolver.solverType = exu.LinearSolverType.EXUdense
        self._load_state()
        with quiet_exudyn(exu):
            try:
                ok = exu.SolveDynamic(self.mbs, ss)
            except exu.SolverError as exc:
                raise SolverError(f"Exudyn arm: dynamic solve failed ({exc})") from exc
        hold, self._hold = self._hold, None
        if hold["error"] is not None:
            raise hold["error"]
        if not ok:
            raise SolverError(f"Exudyn arm: dynamic solve over {duration:g} s did not converge")
        q_data = np.asarray(self.mbs.GetSensorStoredData(self._sensor_q), dtype=float)
        dq_data = np.asarray(self.mbs.GetSensorStoredData(self._sensor_dq), dtype=float)
        if q_data.shape[0] != samples + 1:
            raise SolverError(
                f"Exudyn arm: {q_data.shape[0]} sensor samples for {samples + 1} expected"
            )
        self._q, self._dq = q_data[-1, 1:].copy(), dq_data[-1, 1:].copy()
        self._time = t0 + samples * dt
        t = t0 + dt * np.arange(samples + 1)
        q = q_data[:, 1:].reshape(-1, self.n, self.links).sum(axis=2)
        return t, q

    def step(self, tau, dt: float) -> np.ndarray:
        """Hold ``tau`` [N m] for ``dt`` [s]; returns ``q`` afterwards (one Exudyn solve per
        call: for long runs prefer :meth:`simulate`)."""
        self.simulate(check_per_segment(tau, self.n, "tau"), dt, dt)
        return self.q()

    def equilibrium(self, tau) -> np.ndarray:
        """Static curvatures ``(n,)`` under constant ``tau`` (Exudyn's static Newton solve from
        the current angles; gravity included). The state is left unchanged.

        The rates are zeroed for the solve: Exudyn's static solver keeps the initial velocities
        in the joint D terms, so a moving state would balance ``tau`` against its own damping
        (measured: from a 1 N m step at 5 s it returned the 5 s angles, not the rest state)."""
        tau = check_per_segment(tau, self.n, "tau")
        self._set_torque(tau)
        exu = self.exu
        ss = exu.SimulationSettings()
        ss.solution.file.write = False
        ss.staticSolver.verboseMode = 0
        ss.linearSolver.solverType = exu.LinearSolverType.EXUdense
        self._load_state(at_rest=True)
        with quiet_exudyn(exu):
            try:
                ok = exu.SolveStatic(self.mbs, ss)
            except exu.SolverError as exc:
                raise SolverError(f"Exudyn arm: static solve failed ({exc})") from exc
        if not ok:
            raise SolverError("Exudyn arm: static solve did not converge")
        q_fem = np.asarray(self.mbs.systemData.GetODE2Coordinates(), dtype=float)
        self._load_state()
        return q_fem.reshape(self.n, self.links).sum(axis=1)

    # ---- torque input --------------------------------------------------------------------
    def _constant(self, tau) -> Callable[[float], np.ndarray]:
        tau = check_per_segment(tau, self.n, "tau")
        return lambda _t: tau

    def _set_torque(self, tau: np.ndarray) -> None:
        """Segment torque ``tau_i`` on every hinge of segment ``i`` (module docstring)."""
        self.mbs.SetObjectParameter(
            self.tree, "jointForceVector", np.repeat(tau, self.links).tolist()
        )

    def _pre_step(self, mbs, t: float) -> bool:
        """Exudyn's pre-step hook: update the held torque when a new ``dt`` interval starts.
        Exudyn passes the time at the *end* of the step about to be taken (measured)."""
        hold = self._hold
        if hold is None:
            return True
        k = math.floor((t - hold["h"] - hold["t0"]) / hold["dt"] + HOLD_SLACK)
        if k == hold["k"]:
            return True
        hold["k"] = k
        try:
            self._set_torque(
                check_per_segment(hold["fn"](hold["t0"] + k * hold["dt"]), self.n, "tau")
            )
        except Exception as exc:  # re-raised after the solve; returning False stops it
            hold["error"] = exc
            return False
        return True

    # ---- validation ----------------------------------------------------------------------
    def _check_fem(self, v, name: str) -> np.ndarray:
        return check_per_segment(v, self.params.n_joints, name, "hinge values")
