"""The thesis' finite element soft arm (7.2.1.1) as a MuJoCo chain, built with ``mujoco.MjSpec``.

Model (thesis 7.2.1.1): ``n`` actuated segments (default 6) of ``L = 0.175`` m, each discretised
into 10 rigid links of 13 g joined by parallel revolute joints with a linear torsional
spring-damper of 5 N m/rad and 20 N m s/rad; 60 hinges ``q_FEM`` in all. The base is rotated
so that at ``q_FEM = 0`` the arm hangs straight down along gravity.

Frames. The arm moves in the world x-z plane; the *planar* coordinates used everywhere else in
:mod:`fabkit.control` are ``(x, y) = (world x, world z)`` with gravity along ``-y``. The hinge
axes are ``-y_world`` so that a positive angle turns the arm counter-clockwise in the planar
frame, the sign convention of :mod:`fabkit.control.pcc` with ``base_angle = -pi/2`` (tip down).
Each link body carries its mass at its centre with the inertia of a thin rod (``m l^2 / 12``;
the thesis does not state the link inertia). With ``layout = "staggered"`` (default) the mass
nodes sit at arc lengths ``j l`` (j = 1..60) and each hinge halfway between two nodes (the first
half a link below the base), so a segment with equal hinge angles puts its end node on the
constant-curvature arc to second order in the curvature; ``"link-start"`` puts every hinge at
its link's upper end (nodes at ``(j - 1/2) l``). The two are the same mechanism shifted by half
a link along the arm (identical ``q_FEM`` dynamics); they differ only in where the segment ends
and the tip are read. The thesis gives 0.175 m segments and a 1 m arm; 6 x 0.175 m = 1.05 m,
so the segment length is the parameter and the total follows from it.

PCC state (7.2.1.1). Segment ``i``'s degree of curvature is the sum of its 10 hinge angles
(the orientation change across the segment) and ``dq_i`` the sum of their rates. The model
carries this map itself: one fixed tendon per segment with coefficient 1 on each of its hinges,
so ``ten_length`` is ``q`` and ``ten_velocity`` is ``dq``.

Actuation (6.2.3, Fig. 6-5): a pair of internal torques ``+tau_i`` on the segment's last link
and ``-tau_i`` on the link before its first hinge (the world for segment 1). By virtual work a
body torque ``T`` produces the generalised force ``T`` on every hinge between the world and that
body, so the pair loads every hinge *of the segment* with ``tau_i`` and no other hinge. The
model realises it with a motor on each segment tendon (moment arm 1 on each of its hinges);
:meth:`MujocoArmPlant.torque_pair_wrenches` gives the same pair as body wrenches for checking.
Consequently a segment behaves like 10 spring-dampers in series under one torque: the static
curvature is ``q_i = 10 tau_i / k_joint`` and the curvature rate ``10 tau_i / d_joint``, i.e. an
equivalent segment stiffness ``k_joint / 10 = 0.5`` N m/rad and damping ``d_joint / 10 = 2.0``
N m s/rad, the values the thesis identifies (7.2.1.2).

Surface (7.2.1.5, eq. 7.8): :class:`RepellingSurface` pushes along its outward normal with
``f_mag / (1 + exp(-a_gain delta_pen))``; the plant applies it through ``xfrc_applied`` at the
tip, or at every link end, re-evaluated every substep (``mj_step1``/``mj_step2``).

Integration: MuJoCo's semi-implicit Euler, which treats the joint damping implicitly. The chain
is strongly overdamped (link inertia ~1e-6 kg m^2 against 20 N m s/rad), so an explicit scheme
would need steps far below a microsecond; with implicit damping the step is limited by the
accuracy of the slow (d/k ~ 4 s) and gravity dynamics: the 5 ms default differs from a 1 ms
step by 3e-4 rad after 10 s of random-sign 1 N m torques (measured while choosing it), and runs
about 100x real time on one core (``benchmarks/bench_mujoco.py``). The field (7.8) is stiff
(``a_gain f_mag / 4 = 2.5e4`` N/m at the surface) and is explicit, so contact needs a smaller
``contact_timestep_s``, used while any loaded point is within ``CONTACT_BAND_M`` of the surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from scipy.special import expit

from fabkit.errors import ValidationError
from fabkit.params import Params, param

__all__ = [
    "FemArmParams",
    "FemArmSpec",
    "MujocoArmPlant",
    "RepellingSurface",
    "check_per_segment",
]

#: Field (7.8) parameters of thesis 7.2.1.5.
SURFACE_GAIN_PER_M = 1e4
SURFACE_MAGNITUDE_N = 10.0
#: The wall of 7.2.1.5: vertical, 0.4 m from the rest position (planar x).
WALL_X_M = 0.4
#: Distance (m) from the surface within which the plant uses ``contact_timestep_s``: the field
#: is below 10 N * exp(-20) ~ 2e-8 N beyond 20 / a_gain = 2 mm; 1 cm leaves room for one coarse
#: step of approach at the arm's speeds (< 1 m/s at the 5 ms default step).
CONTACT_BAND_M = 1e-2
#: Relative slack when splitting ``dt`` into whole substeps (float noise of dt / timestep).
SUBSTEP_SLACK = 1e-9


@dataclass(frozen=True)
class FemArmParams(Params):
    """Dimensions, masses and joint impedance of the chain (thesis 7.2.1.1)."""

    prefix = "mujoco"

    segments: int = param(6, "", lo=1, hi=20, kind=int, doc="actuated segments")
    links_per_segment: int = param(10, "", lo=1, hi=50, kind=int, doc="rigid links per segment")
    segment_length_m: float = param(
        0.175, "m", lo=1e-3, hi=2.0, doc="segment length (7.2.1.1: 0.175 m)"
    )
    link_mass_kg: float = param(0.013, "kg", lo=1e-5, hi=10.0, doc="mass of each link (13 g)")
    joint_stiffness_Nm_per_rad: float = param(
        5.0, "N m/rad", lo=0.0, hi=1e4, doc="torsional spring of every hinge"
    )
    joint_damping_Nms_per_rad: float = param(
        20.0, "N m s/rad", lo=0.0, hi=1e4, doc="torsional damper of every hinge"
    )
    layout: str = param(
        "staggered",
        "",
        kind=str,
        choices=("staggered", "link-start"),
        doc="hinges between mass nodes (staggered) or at each link's upper end (module docstring)",
    )
    gravity_m_s2: float = param(9.81, "m/s^2", lo=0.0, hi=100.0, doc="along the arm at rest")
    link_radius_m: float = param(
        0.01, "m", lo=1e-4, hi=0.2, doc="capsule radius (drawing only; contacts are off)"
    )
    timestep_s: float = param(
        5e-3, "s", lo=1e-6, hi=0.05, doc="MuJoCo step away from the surface (module docstring)"
    )
    contact_timestep_s: float = param(
        5e-5, "s", lo=1e-7, hi=0.05, doc="step near the surface (stiff field 7.8)"
    )

    def rules(self):
        if self.contact_timestep_s > self.timestep_s:
            yield self.fail(
                "contact_timestep_s", f"must not exceed timestep_s = {self.timestep_s:g} s"
            )

    @property
    def link_length_m(self) -> float:
        return self.segment_length_m / self.links_per_segment

    @property
    def n_joints(self) -> int:
        return self.segments * self.links_per_segment

    @property
    def segment_stiffness_Nm_per_rad(self) -> float:
        """The series stiffness a segment torque sees: ``k_joint / links`` (module docstring)."""
        return self.joint_stiffness_Nm_per_rad / self.links_per_segment

    @property
    def segment_damping_Nms_per_rad(self) -> float:
        return self.joint_damping_Nms_per_rad / self.links_per_segment

    @property
    def segment_mass_kg(self) -> float:
        return self.link_mass_kg * self.links_per_segment


@dataclass(frozen=True)
class RepellingSurface:
    """A plane that repels points with the sigmoidal field of eq. (7.8).

    ``point`` lies on the surface and ``normal`` points out of it into free space (planar
    coordinates, m). The penetration depth is ``delta = (point - p) . normal`` (positive
    inside) and the force ``f_mag / (1 + exp(-a_gain delta)) * normal``.
    """

    point: tuple[float, float]
    normal: tuple[float, float]
    gain_per_m: float = SURFACE_GAIN_PER_M
    magnitude_N: float = SURFACE_MAGNITUDE_N
    _n: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=float)
        norm = float(np.linalg.norm(n))
        if n.shape != (2,) or not norm > 0.0:
            raise ValidationError(
                f"normal = {self.normal}: must be a non-zero planar vector", parameter="normal"
            )
        if np.asarray(self.point, dtype=float).shape != (2,):
            raise ValidationError(f"point = {self.point}: must be planar", parameter="point")
        if not self.gain_per_m > 0.0 or not self.magnitude_N >= 0.0:
            raise ValidationError(
                f"gain_per_m = {self.gain_per_m}, magnitude_N = {self.magnitude_N}: the gain "
                "must be positive and the magnitude non-negative",
                parameter="gain_per_m",
            )
        object.__setattr__(self, "_n", n / norm)

    @classmethod
    def wall(cls, x_m: float = WALL_X_M) -> RepellingSurface:
        """The vertical wall of 7.2.1.5 at planar ``x = x_m``, the material at larger x."""
        return cls(point=(x_m, 0.0), normal=(-1.0, 0.0))

    @property
    def unit_normal(self) -> np.ndarray:
        return self._n.copy()

    def penetration(self, p) -> np.ndarray:
        """Penetration depth [m] of planar points ``p`` ``(2,)`` or ``(m, 2)``."""
        p = np.asarray(p, dtype=float)
        return (np.asarray(self.point, dtype=float) - p) @ self._n

    def magnitude(self, p) -> np.ndarray:
        """Eq. (7.8) [N]; ``expit`` keeps it finite for any depth."""
        return self.magnitude_N * expit(self.gain_per_m * self.penetration(p))

    def force(self, p) -> np.ndarray:
        """Planar force vectors [N] on points ``p``, shape like ``p``."""
        return np.multiply.outer(self.magnitude(p), self._n)


def check_per_segment(
    values, n: int, name: str, what: str = "values (one per segment)"
) -> np.ndarray:
    """``values`` as a float array of shape ``(n,)``, all finite; else a
    :class:`~fabkit.errors.ValidationError` naming ``name``, the ``what`` expected and the shape
    received. Shared by the MuJoCo and Exudyn arms for the segment curvatures, rates and torques
    they take (and, with ``what="hinge values"``, the per-hinge states)."""
    v = np.asarray(values, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValidationError(
            f"{name}: expected {n} finite {what}, got shape {v.shape}", parameter=name
        )
    return v


class FemArmSpec:
    """Builds the chain as an ``MjSpec`` and keeps its elements (dm_control-style builder).

    ``links[i][j]`` is the body of link ``j`` of segment ``i``, ``joints``, ``tendons`` and
    ``motors`` likewise; ``tip`` is the site at the free end and ``ends`` the sites at every
    link end (base to tip).
    """

    def __init__(self, params: FemArmParams | None = None) -> None:
        self.params = params if params is not None else FemArmParams()
        p = self.params
        spec = mujoco.MjSpec()
        spec.modelname = "fabkit_fem_arm"
        spec.option.gravity = [0.0, 0.0, -p.gravity_m_s2]
        spec.option.timestep = p.timestep_s
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.spec = spec
        self.links: list[list] = []
        self.joints: list[list] = []
        self.ends: list = []
        parent = spec.worldbody
        for i in range(p.segments):
            seg_links, seg_joints = [], []
            for j in range(p.links_per_segment):
                body, joint, end = self._add_link(parent, f"s{i}l{j}", index=len(self.ends))
                seg_links.append(body)
                seg_joints.append(joint)
                self.ends.append(end)
                parent = body
            self.links.append(seg_links)
            self.joints.append(seg_joints)
        self.tip = parent.add_site(name="tip", pos=list(self.ends[-1].pos), size=[0.005] * 3)
        self.tendons = []
        self.motors = []
        for i, seg_joints in enumerate(self.joints):
            tendon = spec.add_tendon(name=f"curvature{i}")
            for joint in seg_joints:
                tendon.wrap_joint(joint.name, 1.0)
            self.tendons.append(tendon)
            motor = spec.add_actuator(
                name=f"torque{i}",
                trntype=mujoco.mjtTrn.mjTRN_TENDON,
                target=tendon.name,
            )
            motor.set_to_motor()
            motor.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            self.motors.append(motor)

    def _add_link(self, parent, name: str, *, index: int):
        p = self.params
        length = p.link_length_m
        staggered = p.layout == "staggered"
        first, last = index == 0, index == p.n_joints - 1
        # staggered: the first hinge sits half a link below the base and the last body ends at
        # its mass node, so every node j (mass) is at arc length j * l, hinges between nodes
        hinge_drop = (length / 2.0 if staggered else 0.0) if first else length
        end_drop = length / 2.0 if staggered else length
        body = parent.add_body(
            name=name,
            pos=[0.0, 0.0, -hinge_drop],
            mass=p.link_mass_kg,
            ipos=[0.0, 0.0, -length / 2.0],
            # thin rod about its centre; a small axial term keeps the inertia positive definite
            inertia=[p.link_mass_kg * length**2 / 12.0] * 2 + [p.link_mass_kg * length**2 / 1200.0],
            explicitinertial=True,
        )
        joint = body.add_joint(
            name=f"{name}_hinge",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0.0, -1.0, 0.0],
            stiffness=p.joint_stiffness_Nm_per_rad,
            damping=p.joint_damping_Nms_per_rad,
        )
        body.add_geom(
            name=f"{name}_geom",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0.0, 0.0, 0.0, 0.0, 0.0, -(end_drop if last else length)],
            size=[p.link_radius_m, 0.0, 0.0],
            contype=0,
            conaffinity=0,
            mass=0.0,
        )
        end = body.add_site(name=f"{name}_end", pos=[0.0, 0.0, -end_drop], size=[0.003] * 3)
        return body, joint, end

    def compile(self) -> mujoco.MjModel:
        return self.spec.compile()


class MujocoArmPlant:
    """Segment torques in, PCC curvatures out, on the 60-hinge MuJoCo chain (module docstring).

    ``surface`` adds the field (7.8); ``contact_points`` is ``"tip"`` or ``"links"`` (every link
    end, so the whole arm is repelled). Shapes: ``tau``, ``q``, ``dq`` are ``(n,)`` [N m, rad,
    rad/s]; ``q_fem`` is ``(n * links,)``; positions are planar ``(x, y)`` [m].
    """

    def __init__(
        self,
        params: FemArmParams | None = None,
        *,
        surface: RepellingSurface | None = None,
        contact_points: str = "tip",
    ) -> None:
        if contact_points not in ("tip", "links"):
            raise ValidationError(
                f"contact_points = {contact_points!r}: must be 'tip' or 'links'",
                parameter="contact_points",
            )
        self.builder = FemArmSpec(params)
        self.params = self.builder.params
        self.model = self.builder.compile()
        self.data = mujoco.MjData(self.model)
        self.surface = surface
        p = self.params
        self.n = p.segments
        self.links = p.links_per_segment
        self.lengths = np.full(self.n, p.segment_length_m)
        self.masses = np.full(self.n, p.segment_mass_kg)
        site = self.builder.tip.name if contact_points == "tip" else None
        names = [site] if site is not None else [s.name for s in self.builder.ends]
        self._sites = np.array([self.model.site(nm).id for nm in names])
        self._site_bodies = self.model.site_bodyid[self._sites]
        self._tip_site = self.model.site(self.builder.tip.name).id
        self._seg_last_body = np.array(
            [self.model.body(seg[-1].name).id for seg in self.builder.links]
        )
        self.reset()

    # ---- state ---------------------------------------------------------------------------
    def reset(self, q_fem=None, dq_fem=None) -> None:
        """Back to ``t = 0`` at ``q_FEM`` (default 0, hanging straight) with ``dq_FEM``."""
        mujoco.mj_resetData(self.model, self.data)
        if q_fem is not None:
            self.data.qpos[:] = self._check_fem(q_fem, "q_fem")
        if dq_fem is not None:
            self.data.qvel[:] = self._check_fem(dq_fem, "dq_fem")
        mujoco.mj_forward(self.model, self.data)

    def reset_curvature(self, q, dq=None) -> None:
        """Reset to constant-curvature segments: each hinge gets ``q_i / links``."""
        q = check_per_segment(q, self.n, "q")
        dq = np.zeros(self.n) if dq is None else check_per_segment(dq, self.n, "dq")
        self.reset(np.repeat(q / self.links, self.links), np.repeat(dq / self.links, self.links))

    @property
    def time(self) -> float:
        return float(self.data.time)

    def q_fem(self) -> np.ndarray:
        return self.data.qpos.copy()

    def dq_fem(self) -> np.ndarray:
        return self.data.qvel.copy()

    def q(self) -> np.ndarray:
        """The 6 PCC curvatures: hinge angles summed per segment (7.2.1.1)."""
        return self.data.qpos.reshape(self.n, self.links).sum(axis=1)

    def dq(self) -> np.ndarray:
        return self.data.qvel.reshape(self.n, self.links).sum(axis=1)

    def tip(self) -> np.ndarray:
        """Planar tip position ``(x, y)`` [m] at the current state."""
        mujoco.mj_kinematics(self.model, self.data)
        x = self.data.site_xpos[self._tip_site]
        return np.array([x[0], x[2]])

    def link_ends(self) -> np.ndarray:
        """Planar positions ``(n * links, 2)`` of every link end, base to tip."""
        mujoco.mj_kinematics(self.model, self.data)
        ids = [self.model.site(s.name).id for s in self.builder.ends]
        return self.data.site_xpos[ids][:, [0, 2]].copy()

    def contact_force(self) -> np.ndarray:
        """Planar forces ``(m, 2)`` [N] the surface applies now at the loaded points."""
        if self.surface is None:
            return np.zeros((len(self._sites), 2))
        mujoco.mj_kinematics(self.model, self.data)
        return self.surface.force(self.data.site_xpos[self._sites][:, [0, 2]])

    # ---- actuation -----------------------------------------------------------------------
    def torque_pair_wrenches(self, tau) -> np.ndarray:
        """The internal torque pairs of ``tau`` as ``(nbody, 6)`` body wrenches (force, torque;
        world frame, the layout of ``xfrc_applied``): ``+tau_i`` about the hinge axis on the
        segment's last link, ``-tau_i`` on the link before it (nothing on the world)."""
        tau = check_per_segment(tau, self.n, "tau")
        axis = np.array([0.0, -1.0, 0.0])
        out = np.zeros((self.model.nbody, 6))
        for i, b in enumerate(self._seg_last_body):
            out[b, 3:] += tau[i] * axis
            if i > 0:
                out[self._seg_last_body[i - 1], 3:] -= tau[i] * axis
        return out

    def step(self, tau, dt: float) -> np.ndarray:
        """Hold the segment torques ``tau`` [N m] for ``dt`` [s]; returns ``q`` afterwards."""
        self.data.ctrl[:] = check_per_segment(tau, self.n, "tau")
        if not dt > 0.0:
            raise ValidationError(f"dt = {dt}: must be positive (s)", parameter="dt")
        if self.surface is None:
            self._advance(dt, self.params.timestep_s)
            return self.q()
        t_end = self.data.time + dt
        coarse = self.params.timestep_s
        while self.data.time < t_end - SUBSTEP_SLACK * dt:
            chunk = min(t_end - self.data.time, coarse)
            # the band test runs once per coarse step: near the surface the chunk is covered in
            # contact steps with the field re-evaluated at each (leaving the band is noticed at
            # the next coarse boundary, so the fine steps may only last longer)
            if self._near_surface():
                self._advance_with_field(chunk, self.params.contact_timestep_s)
            else:
                self._advance(chunk, coarse)
        return self.q()

    def _advance(self, dt: float, h_max: float) -> None:
        nstep = max(1, math.ceil(dt / h_max - SUBSTEP_SLACK))
        self.model.opt.timestep = dt / nstep
        self.data.xfrc_applied[:] = 0.0
        mujoco.mj_step(self.model, self.data, nstep)

    def _advance_with_field(self, dt: float, h_max: float) -> None:
        nstep = max(1, math.ceil(dt / h_max - SUBSTEP_SLACK))
        self.model.opt.timestep = dt / nstep
        self.data.xfrc_applied[:] = 0.0
        for _ in range(nstep):
            mujoco.mj_step1(self.model, self.data)  # positions of the current state
            self._apply_field()
            mujoco.mj_step2(self.model, self.data)

    def _near_surface(self) -> bool:
        mujoco.mj_kinematics(self.model, self.data)
        pts = self.data.site_xpos[self._sites][:, [0, 2]]
        return bool(np.max(self.surface.penetration(pts)) > -CONTACT_BAND_M)

    def _apply_field(self) -> None:
        """Eq. (7.8) at the loaded sites as ``xfrc_applied`` (force plus its moment about the
        body's centre of mass, where MuJoCo applies the wrench)."""
        xfrc = self.data.xfrc_applied
        if len(self._sites) == 1:  # the tip alone (default): scalar arithmetic, no temporaries
            self._apply_field_at_tip(xfrc)
            return
        xfrc[:] = 0.0
        pos = self.data.site_xpos[self._sites]
        f2 = self.surface.force(pos[:, [0, 2]])
        f3 = np.zeros((len(self._sites), 3))
        f3[:, 0], f3[:, 2] = f2[:, 0], f2[:, 1]
        arm = pos - self.data.xipos[self._site_bodies]
        np.add.at(xfrc[:, :3], self._site_bodies, f3)
        np.add.at(xfrc[:, 3:], self._site_bodies, np.cross(arm, f3))

    def _apply_field_at_tip(self, xfrc) -> None:
        """:meth:`_apply_field` for one site (the same force and moment, in floats)."""
        srf = self.surface
        (nx, ny), (ox, oy) = srf._n.tolist(), srf.point
        px, py, pz = self.data.site_xpos[self._sites[0]].tolist()
        body = self._site_bodies[0]
        cx, cy, cz = self.data.xipos[body].tolist()
        u = srf.gain_per_m * ((ox - px) * nx + (oy - pz) * ny)
        # the logistic of eq. (7.8) without overflow for any depth (as scipy's expit)
        mag = (
            srf.magnitude_N / (1.0 + math.exp(-u))
            if u >= 0
            else (srf.magnitude_N * math.exp(u) / (1.0 + math.exp(u)))
        )
        fx, fz = mag * nx, mag * ny
        ax, ay, az = px - cx, py - cy, pz - cz
        # force (fx, 0, fz) at arm (ax, ay, az): moment arm x force
        xfrc[body] = (fx, 0.0, fz, ay * fz, az * fx - ax * fz, -ay * fx)

    # ---- validation ----------------------------------------------------------------------
    def _check_fem(self, v, name: str) -> np.ndarray:
        return check_per_segment(v, self.model.nq, name, "hinge values")
