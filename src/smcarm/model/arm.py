"""`smcarm.Arm`: any serial arm -- planar, from a URDF, or a shipped model -- and its
public dynamics and kinematics API.

Three ways to describe an arm, each giving the same methods on joint vectors of
length ``n_joints``:

* planar parameters (``masses``, ``lengths``, ``inertias``): point masses at the
  link ends in a vertical plane (``Arm(...)``, `Arm.planar`); a two-link planar arm
  runs on the closed-form equations of `smcarm.model.two_link`, which also carry the
  thesis's printed and code models (``model``; the thesis's arm itself:
  `smcarm.thesis.arm`);
* a URDF file (`Arm.from_urdf`, ``urdf``/``base``/``tip``): the chain from link
  ``base`` to link ``tip``; with mimic joints, the arm's joints are the independent
  ones and the rest follow them (`smcarm.model.coupled`: ``n_joints``, names, limits
  and every method are the independent joints', the chain keeps every joint);
* a shipped model (`Arm.robot`, ``robot``): "thesis", "planar3", "ur5", "panda", or
  one of the example-robot-data catalogue (`smcarm.model.catalogue`: "ur10",
  "kinova", "xarm7", ...; ``pip install 'smcarm[robots]'``).

Chains run on the recursive algorithms of `smcarm.model.rbda`; all kernels go
through `smcarm.model.arm_dynamics`, the one dispatch between both forms.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from smcarm import _checks as v
from smcarm.model import arm_dynamics as ad
from smcarm.model import two_link as dyn
from smcarm.model import kinematics as kin
from smcarm.model.disturbance import Disturbance
from smcarm.model.friction import Friction


@dataclass(frozen=True, kw_only=True)
class Arm:
    """A serial arm of n joints (revolute or prismatic).

    Parameters
    ----------
    masses : sequence of n floats, kg, > 0
        Planar arm: point mass at the far end of each link (n = len(masses)).
    lengths : sequence of n floats, m, > 0
        Planar arm: link lengths.
    inertias : float or n floats, kg·m², >= 0
        Planar arm: rotational inertia of link i about its mass point.
    gravity : float (m/s², >= 0) or 3 floats (m/s²)
        Planar arm: a magnitude acting along −y, q1 measured from the horizontal.
        URDF or shipped arm: a magnitude acting along −z of the world, or the gravity
        vector in the world frame.
    mount : 3 floats, rad
        URDF or shipped arm: the base's orientation in the world as URDF roll, pitch,
        yaw (R = Rz(yaw) Ry(pitch) Rx(roll)): a wall- or ceiling-mounted arm. Gravity
        in the base frame is Rᵀ g; kinematics stay in the base frame. Default: upright.
    model : {"physical", "thesis-printed", "thesis-code"}
        Equations of motion of a planar two-link arm (see `smcarm.model.two_link`);
        other arms are always "physical".
    robot : str, optional
        A shipped model by name, or a catalogued one (`smcarm.model.robots.NAMES`).
    urdf, base, tip : str, optional
        A URDF file and the links that start and end the chain (defaults: the
        root link, the single end of the chain of moving joints). A file whose name
        ends in ``.xacro`` is expanded first (`smcarm.model.xacro_expand`).
    xacro_args : dict of str to str, optional
        A xacro file's arguments, name -> value (``$(arg NAME)``); only with a xacro
        ``urdf``.
    armature : float or n floats, kg·m² (kg for a prismatic joint), >= 0
        Any arm: the rotor inertia reflected through each joint's gear, N² J_rotor,
        added to the mass matrix's diagonal, M(q) + diag(armature) -- MuJoCo's joint
        ``armature``, Pinocchio's ``model.armature``. One number for every joint or
        one per joint; default 0 (no motor modelled). The physical model only: the
        thesis's two models have no rotor inertia. It belongs to the motors, so
        `scaled` leaves it as it is and `with_payload` keeps it.

    Notes
    -----
    Every joint-vector argument of the methods has shape (n_joints,).
    """

    masses: tuple[float, ...] | None = None
    lengths: tuple[float, ...] | None = None
    inertias: float | tuple[float, ...] = v.per_joint_field(0.0)
    gravity: float | tuple[float, float, float] = 9.81
    mount: tuple[float, float, float] = (0.0, 0.0, 0.0)
    model: str = "physical"
    robot: str | None = None
    urdf: str | None = None
    base: str | None = None
    tip: str | None = None
    xacro_args: dict[str, str] | None = None
    armature: float | tuple[float, ...] = v.per_joint_field(0.0)
    # the chain of a URDF or shipped arm after any payload or scaling (not a field a
    # user sets: `with_payload` and `scaled` make it)
    chain: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        sources = [name for name in ("robot", "urdf") if getattr(self, name) is not None]
        planar = self.masses is not None or self.lengths is not None
        if len(sources) > 1 or (sources and planar):
            raise ValueError("arm: give planar masses and lengths, a urdf file, or a shipped "
                             f"robot, not several (got {', '.join(sources + ['masses'] * planar)})")
        if self.chain is None and not sources:
            if self.masses is None or self.lengths is None:
                raise ValueError("arm needs masses and lengths (a planar arm), urdf = FILE, "
                                 "or robot = NAME")
            masses = v.per_joint("masses", self.masses, v.positive)
            lengths = v.per_joint("lengths", self.lengths, v.positive)
            masses = masses if isinstance(masses, tuple) else (masses,)
            lengths = lengths if isinstance(lengths, tuple) else (lengths,)
            n = len(masses)
            lengths = v.broadcast("lengths", lengths, n)
            inertias = v.broadcast("inertias", v.per_joint("inertias", self.inertias,
                                                           v.nonnegative), n)
            object.__setattr__(self, "masses", masses)
            object.__setattr__(self, "lengths", lengths)
            object.__setattr__(self, "inertias", inertias)
        if isinstance(self.gravity, (list, tuple, np.ndarray)):
            object.__setattr__(self, "gravity", tuple(map(float, v.vector("gravity", self.gravity, 3))))
        else:
            object.__setattr__(self, "gravity", v.nonnegative("gravity", self.gravity))
        object.__setattr__(self, "mount", tuple(map(float, v.vector("mount", self.mount, 3))))
        if not sources and self.chain is None and self._oriented:
            raise ValueError("arm: gravity as a vector and mount apply to a URDF or shipped "
                             "arm; a planar arm's gravity is a magnitude along its −y")
        v.choice("model", self.model, tuple(dyn.MODELS))
        if self.xacro_args is not None:
            from smcarm.model.xacro_expand import check_args, is_xacro

            object.__setattr__(self, "xacro_args", check_args("xacro_args", self.xacro_args))
            if self.urdf is None or not is_xacro(self.urdf):
                raise ValueError(f"xacro_args apply to a xacro file (urdf = \"NAME.xacro\"); "
                                 f"this arm's urdf is {self.urdf!r}")
        armature = v.per_joint("armature", self.armature, v.nonnegative)
        object.__setattr__(self, "armature", armature)
        if self.chain is None and sources:
            object.__setattr__(self, "chain", self._load_chain())
        if sources:
            given = self.inertias if isinstance(self.inertias, (list, tuple)) else (self.inertias,)
            if len(given) not in (1, self.n_joints) or any(x != 0 for x in given):
                raise ValueError(f"inertias apply to a planar arm (masses, lengths); the links "
                                 f"of a {sources[0]} arm carry their own: leave inertias out, "
                                 f"got {self.inertias!r}")
        if self.model != "physical" and not self.is_two_link_planar:
            raise ValueError(f"model {self.model!r} is the thesis's two-link equations; this "
                             f"arm has {self.n_joints} joints: use model 'physical'")
        per_joint = v.broadcast("armature", armature, self.n_joints)
        if self.model != "physical" and any(per_joint):
            raise ValueError(f"armature applies to the physical model only (model "
                             f"{self.model!r} has no rotor inertia), got {list(per_joint)!r}: "
                             f"set armature = 0 or model = 'physical'")
        if self.chain is not None and tuple(self._joints().armature) != per_joint:
            chain = self.chain
            object.__setattr__(self, "chain", chain._replace(armature=per_joint)
                               if chain.coupling is None else chain._replace(
                                   coupling=chain.coupling.replace(armature=np.array(per_joint))))
        object.__setattr__(self, "_packed", self._pack())
        # what this class's own kernel calls get: a writable copy, since the compiled
        # loops see writable packs and numba compiles a read-only one apart (~1.5 s)
        object.__setattr__(self, "_kernel_pack", self._packed.copy())

    # -- constructors -------------------------------------------------------------------

    @classmethod
    def planar(cls, *, masses, lengths, inertias=0.0, gravity: float = 9.81,
               armature=0.0) -> "Arm":
        """The n-link planar arm in a vertical plane: point masses at the link ends."""
        return cls(masses=masses, lengths=lengths, inertias=inertias, gravity=gravity,
                   armature=armature)

    @classmethod
    def from_urdf(cls, path, *, base: str | None = None, tip: str | None = None,
                  gravity: float = 9.81, armature=0.0, xacro_args=None) -> "Arm":
        """The chain from link ``base`` to link ``tip`` of a URDF file (MoveIt/KDL
        convention): joints off the chain locked at 0, fixed joints merged, every body
        that hangs from the chain kept where it hangs, geometry ignored; mimic joints
        follow their leaders (`smcarm.model.coupled`). A URDF has no rotor inertia:
        ``armature`` gives it (class docstring), one per independent joint. A
        ``.xacro`` file is expanded first, with ``xacro_args``."""
        return cls(urdf=str(path), base=base, tip=tip, gravity=gravity, armature=armature,
                   xacro_args=xacro_args)

    @classmethod
    def shipped(cls, name: str) -> "Arm":
        """A shipped model: "thesis", "planar3", "ur5" or "panda", or an arm of the
        example-robot-data catalogue ("ur10", "kinova", ...: `smcarm.model.catalogue`,
        the ``smcarm[robots]`` extra)."""
        if name == "thesis":  # the closed form, as its planar parameters give it
            from smcarm.model.robots import THESIS
            return cls.planar(**THESIS)
        return cls(robot=name)

    @property
    def _oriented(self) -> bool:
        """Gravity given as a vector, or the base mounted other than upright."""
        return isinstance(self.gravity, tuple) or any(self.mount)

    def gravity_in_base(self) -> np.ndarray:
        """The gravity vector in the base frame, m/s²: Rᵀ g_world (`mount`)."""
        g = (np.asarray(self.gravity, dtype=float) if isinstance(self.gravity, tuple)
             else np.array([0.0, 0.0, -self.gravity]))
        return rpy_matrix(self.mount).T @ g

    def _load_chain(self):
        from smcarm.model import catalogue, robots
        from smcarm.model.urdf import chain_from_urdf

        if self.robot is not None:
            v.choice("robot", self.robot, tuple(robots.NAMES))
            try:
                chain = robots.shipped(self.robot)
            except catalogue.MissingExtra as exc:
                raise catalogue.MissingExtra(f"arm: {exc}") from None
            if self._oriented:
                return chain._replace(gravity=self.gravity_in_base())
            if self.gravity != 9.81:  # the shipped model's own gravity otherwise
                chain = chain._replace(gravity=chain.gravity / np.linalg.norm(chain.gravity)
                                       * self.gravity)
            return chain
        path = Path(self.urdf)
        try:
            return chain_from_urdf(path, base=self.base, tip=self.tip,
                                   gravity=self.gravity_in_base() if self._oriented
                                   else self.gravity, xacro_args=self.xacro_args)
        except ValueError as exc:  # "PATH: why" -> "urdf (PATH): why", the field first
            message = str(exc)
            if message.startswith(f"{path}:"):
                message = message[len(f"{path}:"):].lstrip()
            raise ValueError(f"urdf ({path}): {message}") from None

    # -- what it is ---------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        """The arm's joints: its independent coordinates (a chain's mimic joints follow
        them, `smcarm.model.coupled`)."""
        return self.chain.n_coordinates if self.chain is not None else len(self.masses)

    @property
    def joint_names(self) -> tuple[str, ...]:
        if self.chain is not None:
            return tuple(self._joints().names if self.chain.coupling is not None
                         else self.chain.joint_names)
        return tuple(f"joint{j + 1}" for j in range(self.n_joints))

    @property
    def joint_types(self) -> tuple[str, ...]:
        """"revolute" or "prismatic", one per joint (planar arms: all revolute)."""
        if self.chain is not None:
            return tuple(self._joints().types if self.chain.coupling is not None
                         else self.chain.joint_types)
        return ("revolute",) * self.n_joints

    @property
    def is_coupled(self) -> bool:
        """True for a chain with mimic joints (coupled to the arm's joints)."""
        return self.chain is not None and self.chain.coupling is not None

    def _joints(self):
        """What holds the limits and armature of the arm's joints: the chain's coupling
        (its coordinates), else the chain."""
        chain = self.as_chain()
        return chain if chain.coupling is None else chain.coupling

    @property
    def is_planar(self) -> bool:
        """True for an arm moving in the vertical x-y plane (planar parameters, or the
        shipped planar models)."""
        return self.chain is None or self.robot in ("planar3", "thesis")

    @property
    def is_two_link_planar(self) -> bool:
        """True for the planar two-link arm of the closed-form equations."""
        return self.chain is None and len(self.masses) == 2

    @property
    def joint_armature(self) -> tuple[float, ...]:
        """The armature as n numbers, one per joint."""
        return v.broadcast("armature", self.armature, self.n_joints)

    @property
    def position_limits(self) -> np.ndarray:
        """Lower and upper position limit of each joint, shape (n, 2) (rad or m; a
        URDF's ``<limit lower upper>``, ±inf where none: planar arms have none)."""
        return self._joints().limits

    @property
    def velocity_limits(self) -> np.ndarray:
        """Each joint's speed limit, shape (n,) (rad/s or m/s; a URDF's ``<limit
        velocity>``, inf where none)."""
        return self._joints().velocity_limits

    def limits_on_every_joint(self, kind: str) -> tuple[float, ...] | None:
        """The URDF's ``kind`` limits ("velocity" or "effort") where it gives one on every
        joint, else None -- and for a planar arm, which has none: what a scenario's
        default torque limit and a run's velocity check use."""
        if self.chain is None:
            return None
        joints = self._joints()
        limits = {"velocity": joints.velocity_limits, "effort": joints.effort_limits}[kind]
        return tuple(float(x) for x in limits) if np.all(np.isfinite(limits)) else None

    @property
    def effort_limits(self) -> np.ndarray:
        """Each joint's torque or force limit, shape (n,) (N m or N; a URDF's ``<limit
        effort>``, inf where none)."""
        return self._joints().effort_limits

    def _planar_chain(self):
        from smcarm.model.chain import Chain
        return Chain.planar(masses=self.masses, lengths=self.lengths, inertias=self.inertias,
                            gravity=self.gravity, armature=self.joint_armature)

    def as_chain(self):
        """The arm as a `smcarm.model.chain.Chain` (planar arms built on demand)."""
        if self.chain is not None:
            return self.chain
        if self.model != "physical":
            raise ValueError(f"model {self.model!r} is not a rigid-body chain: only the "
                             f"physical model has one")
        return self._planar_chain()

    def _pack(self) -> np.ndarray:
        if self.is_two_link_planar:
            p = np.empty(ad.HEAD + len(dyn.ARM_FIELDS))
            p[:] = (ad.TWO_LINK, 2, *self.masses, *self.lengths, *self.inertias, self.gravity,
                    dyn.MODELS[self.model], *self.joint_armature)
        elif self.is_coupled:
            from smcarm.model import coupled
            p = np.array(coupled.pack(self.chain), dtype=float)
        else:
            p = np.array(self.as_chain().pack(), dtype=float)
        p.setflags(write=False)
        return p

    def pack(self) -> np.ndarray:
        """The packed parameter vector used by the compiled kernels (read-only)."""
        return self._packed

    # -- variants (model mismatch) --------------------------------------------------------

    def with_payload(self, mass: float, com=(0.0, 0.0, 0.0), inertia=None) -> "Arm":
        """The arm carrying a payload at its tip: ``mass`` (kg) with its centre of mass
        at ``com`` in the tip frame (m) and rotational inertia ``inertia`` about it
        (3 x 3, kg m², tip-frame axes; default zero: a point mass). A planar arm's
        closed form carries point masses at the tip only."""
        mass = v.nonnegative("payload", mass)
        com = v.vector("payload com", com, 3)
        if mass == 0.0 and inertia is None:
            return self
        if self.chain is None:
            if com.any() or (inertia is not None and np.any(inertia)):
                raise ValueError("payload com and inertia need a URDF or shipped arm: a "
                                 "planar arm carries a point mass at its tip")
            masses = (*self.masses[:-1], self.masses[-1] + mass)
            return dataclasses.replace(self, masses=masses)
        return dataclasses.replace(self, chain=self.chain.with_payload(mass, com, inertia))

    def scaled(self, *, mass=1.0, length=1.0, inertia=1.0) -> "Arm":
        """The arm with per-joint factors on masses, lengths and inertias (planar arms;
        on a chain, ``mass`` scales each body's mass and rotational inertia together):
        a controller's wrong belief about the plant. The armature is the motors', not
        the links': it is not scaled."""
        n = self.n_joints
        mass = v.broadcast("mass_scale", v.per_joint("mass_scale", mass, v.positive), n)
        length = v.broadcast("length_scale", v.per_joint("length_scale", length, v.positive), n)
        inertia = v.broadcast("inertia_scale",
                              v.per_joint("inertia_scale", inertia, v.positive), n)
        if self.chain is None:
            return dataclasses.replace(
                self, masses=tuple(m * k for m, k in zip(self.masses, mass)),
                lengths=tuple(x * k for x, k in zip(self.lengths, length)),
                inertias=tuple(x * k for x, k in zip(self.inertias, inertia)))
        if any(k != 1.0 for k in length):
            raise ValueError("mismatch.length_scale applies to planar arms; a URDF arm's "
                             "geometry is taken as known (scale masses and inertias)")
        if any(k != 1.0 for k in inertia):
            raise ValueError("mismatch.inertia_scale applies to planar arms; on a URDF arm "
                             "mass_scale scales each body's mass and rotational inertia together")
        if all(k == 1.0 for k in mass):
            return self
        return dataclasses.replace(self, chain=self.chain.scaled(masses=mass))

    # -- kinematics ---------------------------------------------------------------------

    @property
    def reach(self) -> tuple[float, float]:
        """Two-link planar arm: inner and outer radius of the reachable annulus."""
        self._need_two_link("reach")
        l1, l2 = self.lengths
        return abs(l1 - l2), l1 + l2

    def forward_kinematics(self, q) -> np.ndarray:
        """Pose of the tip frame in the base frame, shape (4, 4) (thesis 3.11 for two links)."""
        q = self._q(q)
        if self.is_two_link_planar:
            return kin.forward_kinematics(self.lengths, q)
        T = np.empty((4, 4))
        from smcarm.model import rbda
        chain = self.as_chain()
        rbda.tip_pose(self._chain_pack(), chain.positions(q), T,
                      np.empty(rbda.work_size(chain.n_joints)))
        return T

    def geometric_jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian at the tip, shape (6, n): rows 0-2 the linear velocity of
        the tip origin, rows 3-5 the angular velocity, both in the base frame."""
        q = self._q(q)
        from smcarm.model import rbda
        chain = self.as_chain()
        J = np.empty((6, chain.n_joints))
        rbda.jacobian(self._chain_pack(), chain.positions(q), J,
                      np.empty(rbda.work_size(chain.n_joints)))
        return J if chain.coupling is None else J @ chain.coupling.main.matrix(self.n_joints)

    def jacobian(self, q) -> np.ndarray:
        """Planar arms: the position Jacobian d[x, y]/dt = J dq, shape (2, n) (thesis
        3.19); other arms: the geometric Jacobian (6, n)."""
        if self.is_two_link_planar:
            return kin.jacobian(self.lengths, self._q(q))
        J = self.geometric_jacobian(q)
        return J[:2] if self.is_planar else J

    def jacobian_dot(self, q, dq) -> np.ndarray:
        self._need_two_link("jacobian_dot")
        return kin.jacobian_dot(self.lengths, q, dq)

    def inverse_kinematics(self, target, elbow: str = "down", *, q0=None, tol: float = 1e-10,
                           max_iterations: int = 200, damping: float = 1e-3) -> np.ndarray:
        """Joint angles that put the tip at ``target``.

        Two-link planar arm: ``target`` = (x, y), closed form with both elbow branches
        (``elbow="down"``: q2 in [0, π], ``"up"``: q2 in [−π, 0]). Other arms: a
        position (3,), or a 4 x 4 pose for position and orientation, solved by damped
        least squares from ``q0`` (default zeros). An unreachable target raises
        ValueError naming it (and, for two links, the reachable annulus)."""
        if self.is_two_link_planar:
            return kin.inverse_kinematics(self.lengths, target, elbow)
        from smcarm.model.ik import damped_least_squares
        return damped_least_squares(self, target, q0=q0, tol=tol, max_iterations=max_iterations,
                                    damping=damping)

    # -- dynamics ---------------------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), shape (n, n), symmetric positive definite."""
        q = self._q(q)
        M = np.empty((self.n_joints, self.n_joints))
        ad.mass_matrix_kernel(self._kernel_pack[0])(self._kernel_pack, q, M, self._work())
        return M

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """C(q, dq), shape (n, n), with dM/dt − 2C skew-symmetric."""
        q, dq = self._q(q), self._q(dq, "dq")
        C = np.empty((self.n_joints, self.n_joints))
        ad.coriolis_matrix(self._kernel_pack, q, dq, C, self._work())
        return C

    def gravity_vector(self, q) -> np.ndarray:
        """G(q), shape (n,)."""
        q = self._q(q)
        g = np.empty(self.n_joints)
        ad.gravity(self._kernel_pack, q, g, self._work())
        return g

    def bias_forces(self, q, dq) -> np.ndarray:
        """C(q, dq) dq + G(q), shape (n,)."""
        return self.inverse_dynamics(q, dq, np.zeros(self.n_joints))

    def slotine_li(self, q, dq, v_r, a_r) -> np.ndarray:
        """M(q) a_r + C(q, dq) v_r + G(q), shape (n,): the sliding-mode controllers'
        equivalent-control term, computed without forming C."""
        q, dq = self._q(q), self._q(dq, "dq")
        v_r, a_r = self._q(v_r, "v_r"), self._q(a_r, "a_r")
        tau = np.empty(self.n_joints)
        ad.slotine_li(self._kernel_pack, q, dq, v_r, a_r, tau, self._work())
        return tau

    def forward_dynamics(self, q, dq, tau, *, friction: Friction | None = None,
                         disturbance: Disturbance | None = None, t: float = 0.0) -> np.ndarray:
        """ddq from M ddq + C dq + G + F(dq) = tau + tau_d(t) (thesis 3.63)."""
        q, dq, tau = self._q(q), self._q(dq, "dq"), self._q(tau, "tau")
        net = tau.copy()
        if friction is not None:
            net -= friction.torque(dq)
        if disturbance is not None:
            net += disturbance.torque(v.finite("t", t), self.n_joints)
        ddq = np.empty(self.n_joints)
        ad.forward_dynamics(self._kernel_pack, q, dq, net, ddq, self._work())
        return ddq

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """tau = M(q) ddq + C(q, dq) dq + G(q), shape (n,)."""
        q, dq, ddq = self._q(q), self._q(dq, "dq"), self._q(ddq, "ddq")
        tau = np.empty(self.n_joints)
        ad.inverse_dynamics(self._kernel_pack, q, dq, ddq, tau, self._work())
        return tau

    def kinetic_energy(self, q, dq) -> float:
        """½ dqᵀ M(q) dq, J (the rotors' ½ Σ armature_i dq_i² included, as M is)."""
        q, dq = self._q(q), self._q(dq, "dq")
        return float(ad.kinetic_energy(self._kernel_pack, q, dq, self._work()))

    def potential_energy(self, q) -> float:
        """Gravitational potential, J (planar arms: zero at shoulder height).

        The thesis-code gravity (no g, cos q2 in G1) is not the gradient of any
        potential, so it has no potential energy.
        """
        if self.model == "thesis-code":
            raise ValueError("model 'thesis-code' has no potential energy: its gravity vector "
                             "is not conservative; use model 'physical' or 'thesis-printed'")
        return float(ad.potential_energy(self._kernel_pack, self._q(q), self._work()))

    def total_energy(self, q, dq) -> float:
        return self.kinetic_energy(q, dq) + self.potential_energy(q)

    # -- helpers ------------------------------------------------------------------------

    def _q(self, x, name: str = "q") -> np.ndarray:
        return v.vector(name, x, self.n_joints)

    def _work(self) -> np.ndarray:
        return np.empty(ad.work_size(self.n_joints))

    def _chain_pack(self) -> np.ndarray:
        """The serial chain's pack (`rbda`'s kinematics; with mimic joints, of every joint
        on the chain: give it ``as_chain().positions(q)``)."""
        return np.array(self.as_chain().pack(), dtype=float)

    def _need_two_link(self, what: str) -> None:
        if not self.is_two_link_planar:
            raise ValueError(f"{what} is defined for the planar two-link arm; this arm has "
                             f"{self.n_joints} joints")



def rpy_matrix(rpy) -> np.ndarray:
    """The rotation of URDF roll, pitch, yaw (rad): Rz(yaw) Ry(pitch) Rx(roll), i.e.
    extrinsic x-y-z angles (scipy's ``Rotation.from_euler("xyz", ...)``)."""
    from scipy.spatial.transform import Rotation
    return Rotation.from_euler("xyz", [float(x) for x in rpy]).as_matrix()
