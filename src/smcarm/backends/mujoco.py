"""Any `smcarm.Arm` in MuJoCo: an independent rigid-body engine as a reference plant.

`arm_mjcf` writes the physically correct arm as MJCF, and `MujocoArm` compiles it and
answers the same questions as `smcarm.Arm` -- ``M(q)``, ``C(q, dq) dq + G(q)`` and
``ddq`` -- from MuJoCo's own algorithms (composite rigid body for ``M``, recursive
Newton–Euler for the bias forces). It shares no dynamics code with
`smcarm.model.two_link` or `smcarm.model.rbda`, which is the point: the tests compare
them, and `smcarm.backends.mujoco_plant` closes the control loop around it.

The MJCF model
--------------
Planar arms (`Arm(masses=..., lengths=...)`, any number of links) are written from
their parameters (docs/thesis.md#physical-model):

* n bodies in a chain, each with a hinge about +z at its proximal end; gravity
  ``0 -g 0``, so the arm moves in the vertical x–y plane and ``q1 = 0`` points
  link 1 along +x (the horizontal).
* Body i carries its point mass ``m_i`` at its far end: the inertial frame sits
  at ``(l_i, 0, 0)`` in the body frame. The rotational inertia ``I_i`` of link i
  about its mass point is ``diaginertia="I_i I_i I_i"``; only the z component
  acts in planar motion.

URDF and shipped arms are written from their `smcarm.model.chain.Chain` -- the
bodies the URDF reader kept on the chain (fixed links lumped, off-chain joints
locked), each joint frame's placement as ``pos``/``quat``, a hinge (revolute) or
slide (prismatic) joint along the frame's +z, each body's mass, centre of mass and
full inertia tensor, and the chain's gravity vector. Why from the Chain and not
MuJoCo's own URDF loader: the plant must be the arm the scenario describes,
payload and scaled masses included (`Arm.with_payload`, `Arm.scaled` change the
Chain, not the file), with the off-chain joints (the Panda's fingers) locked as
smcarm locks them, and without the joint damping and limits that MuJoCo's loader
would read from the file and smcarm's model does not have (and with the Arm's
armature, not one from the file). What is independent is what the comparison
tests: MuJoCo's dynamics and integrator.
The Chain itself is checked against MuJoCo's own URDF loader elsewhere
(tests/model/test_rbda_against_mujoco.py, and `tests/backends` for this MJCF).

Both: each joint's ``armature`` is the Arm's (`smcarm.Arm.armature`, the rotor
inertia MuJoCo adds to ``qM``'s diagonal), written only where it is nonzero; no
geoms (hence no contacts), no damping, friction loss, springs, limits or
actuators: the joint torque enters as ``qfrc_applied``.

Point masses and massless bodies
--------------------------------
MuJoCo's compiler refuses a moving body whose own mass or principal inertia is
below ``mjMINVAL``, although its runtime handles it exactly as long as the
composite inertia about each joint stays positive. No compiler setting lifts the
check (``boundinertia`` would *raise* the inertia, i.e. change the model), so
`MujocoArm` compiles with a placeholder for such a body and then writes the exact
values into the compiled ``mjModel`` (``body_mass``, ``body_inertia``,
``body_iquat``), followed by ``mj_setConst`` to refresh the derived constants.
`arm_mjcf` always writes the exact values, so its text for such an arm is the true
model but does not compile on its own.

An arm whose chain has mimic joints (`smcarm.model.coupled`) is refused: the plant
drives each MuJoCo joint on its own, and MuJoCo's joint equality constraint is soft
(a stiff spring, solref) where smcarm's coupling is exact.

Only the "physical" model is representable in a rigid-body engine. Given an
`Arm` with another ``model``, both functions build the *physical* arm with the
same masses, lengths, inertias and gravity -- the thesis models are compared
against it, not reproduced by it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from smcarm import _checks as v
from smcarm.backends.engine import INTEGRATORS
from smcarm.model.arm import Arm

_PLACEHOLDER = 1.0


def _fmt(x: float) -> str:
    """Shortest repr that round-trips the float exactly ("1.5", "0", "-3.7")."""
    text = repr(float(x) + 0.0)  # -0.0 + 0.0 is 0.0
    return text[:-2] if text.endswith(".0") else text


def _option(gravity, timestep, integrator) -> str:
    g = " ".join(_fmt(x) for x in gravity)
    extra = ""
    if timestep is not None:
        extra += f' timestep="{_fmt(timestep)}"'
    if integrator is not None:
        extra += f' integrator="{integrator}"'
    return f'<option gravity="{g}"{extra}/>'


def _planar_bodies(masses, lengths, inertias, armature):
    """(name, pos, quat, joint name, joint type, mass, com, fullinertia, armature) per
    body."""
    out = []
    for i, (m, l, j, a) in enumerate(zip(masses, lengths, inertias, armature)):
        pos = (0.0, 0.0, 0.0) if i == 0 else (lengths[i - 1], 0.0, 0.0)
        out.append((f"link{i + 1}", pos, None, f"q{i + 1}", "hinge", m, (l, 0.0, 0.0),
                    (j, j, j, 0.0, 0.0, 0.0), a))
    return out


def _chain_bodies(chain):
    out = []
    for i in range(chain.n_joints):
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(chain.rotations[i]).ravel())
        inertia = chain.inertias[i]
        full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
                inertia[1, 2])
        kind = "hinge" if chain.joint_types[i] == "revolute" else "slide"
        out.append((f"body{i + 1}", tuple(chain.translations[i]), tuple(quat),
                    chain.joint_names[i], kind, chain.masses[i], tuple(chain.coms[i]), full,
                    chain.armature[i]))
    return out


def _bodies_and_gravity(arm: Arm):
    if arm.is_coupled:
        coupled = [name for name, c in zip(arm.chain.joint_names, arm.chain.coupling.main.coordinate)
                   if name != arm.joint_names[c]]
        coupled += [p.chain.joint_names[-1] for p in arm.chain.coupling.branches]
        raise ValueError(f"arm: joints {', '.join(map(repr, coupled))} are coupled (URDF mimic "
                         f"joints), which smcarm's MuJoCo model does not write: its plant drives "
                         f"each MuJoCo joint on its own, and MuJoCo couples joints by soft "
                         f"equality constraints; choose a tip above the mimic joints to compare "
                         f"with MuJoCo")
    if arm.chain is None:
        return (_planar_bodies(arm.masses, arm.lengths, arm.inertias, arm.joint_armature),
                (0.0, -arm.gravity, 0.0), "smcarm-planar")
    return _chain_bodies(arm.chain), tuple(arm.chain.gravity), "smcarm-chain"


def _write(bodies, gravity, name, timestep=None, integrator=None) -> str:
    f = _fmt
    text = ""
    for bname, pos, quat, jname, jtype, m, com, full, armature in reversed(bodies):
        q = "" if quat is None else f' quat="{" ".join(f(x) for x in quat)}"'
        a = f' armature="{f(armature)}"' if armature != 0.0 else ""
        if full[3:] == (0.0, 0.0, 0.0):
            inertia = f'diaginertia="{f(full[0])} {f(full[1])} {f(full[2])}"'
        else:
            inertia = f'fullinertia="{" ".join(f(x) for x in full)}"'
        text = (f'<body name="{bname}" pos="{" ".join(f(x) for x in pos)}"{q}>\n'
                f'  <joint name="{jname}" type="{jtype}" axis="0 0 1" pos="0 0 0"{a}/>\n'
                f'  <inertial pos="{" ".join(f(x) for x in com)}" mass="{f(m)}" {inertia}/>\n'
                + "".join(f"  {line}\n" for line in text.splitlines()) + "</body>")
    world = "".join(f"    {line}\n" for line in text.splitlines())
    return (f'<mujoco model="{name}">\n'
            f'  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>\n'
            f'  {_option(gravity, timestep, integrator)}\n'
            f'  <worldbody>\n{world}  </worldbody>\n</mujoco>\n')


def arm_mjcf(arm: Arm, *, timestep: float | None = None, integrator: str | None = None) -> str:
    """MJCF text of the physically correct arm with ``arm``'s parameters.

    ``arm.model`` is ignored: the result is always the "physical" model
    (docs/thesis.md#physical-model). ``timestep`` (s) and ``integrator`` (one of
    `INTEGRATORS`) go to ``<option>``; None leaves MuJoCo's defaults. With a mass or
    principal inertia below ``mujoco.mjMINVAL`` the text is exact but MuJoCo's
    compiler rejects it; use `MujocoArm`, which handles that case exactly.
    """
    if not isinstance(arm, Arm):
        raise ValueError(f"arm must be an smcarm.Arm, got {type(arm).__name__}")
    if timestep is not None:
        v.positive("timestep", timestep)
    if integrator is not None:
        v.choice("integrator", integrator, INTEGRATORS)
    return _write(*_bodies_and_gravity(arm), timestep, integrator)


def _tiny(m, full) -> bool:
    tensor = np.array([[full[0], full[3], full[4]], [full[3], full[1], full[5]],
                       [full[4], full[5], full[2]]])
    return m < mujoco.mjMINVAL or np.linalg.eigvalsh(tensor).min() < mujoco.mjMINVAL


class MujocoArm:
    """The physical arm simulated by MuJoCo, with `smcarm.Arm`'s dynamics API.

    Parameters
    ----------
    arm : smcarm.Arm
        Source of the bodies and gravity (planar parameters or the arm's Chain).
        Whatever ``arm.model`` is, the MuJoCo arm is the "physical" one
        (docs/thesis.md#physical-model) with those parameters.
    timestep, integrator : optional
        MuJoCo's ``<option>`` (`arm_mjcf`); they matter only for stepping.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The compiled model and its (reused) data. Methods overwrite ``data``.
    qadr, dofadr : arrays of n ints
        Where joint j of the arm sits in ``qpos`` and in ``qvel``/``qfrc_applied``.
    tool_body : int
        The last link's body id: the body a payload is lumped into
        (`smcarm.Arm.with_payload`; `inertial`, `set_inertial`).

    All array arguments are joint vectors of shape (n,), n = ``arm.n_joints``.
    """

    def __init__(self, arm: Arm, *, timestep: float | None = None, integrator: str | None = None):
        if not isinstance(arm, Arm):
            raise ValueError(f"arm must be an smcarm.Arm, got {type(arm).__name__}")
        arm_mjcf(arm, timestep=timestep, integrator=integrator)  # checks the options
        self.arm = arm
        self.n_joints = n = arm.n_joints
        bodies, gravity, name = _bodies_and_gravity(arm)
        exact = {b[0]: b for b in bodies if _tiny(b[5], b[7])}
        compiled = [b if b[0] not in exact else
                    (*b[:5], max(b[5], _PLACEHOLDER), b[6], (_PLACEHOLDER,) * 3 + (0.0,) * 3,
                     *b[8:])
                    for b in bodies]
        self.model = mujoco.MjModel.from_xml_string(_write(compiled, gravity, name, timestep,
                                                           integrator))
        self.data = mujoco.MjData(self.model)
        for bname, b in exact.items():
            body = self.model.body(bname)
            full = b[7]
            tensor = np.array([[full[0], full[3], full[4]], [full[3], full[1], full[5]],
                               [full[4], full[5], full[2]]])
            values, vectors = np.linalg.eigh(tensor)
            if np.linalg.det(vectors) < 0:
                vectors[:, 0] = -vectors[:, 0]
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(vectors).ravel())
            body.mass[:] = b[5]
            body.inertia[:] = np.maximum(values, 0.0)
            body.iquat[:] = quat
        if exact:
            mujoco.mj_setConst(self.model, self.data)
        joints = [b[3] for b in bodies]
        self.qadr = np.array([self.model.joint(j).qposadr[0] for j in joints])
        self.dofadr = np.array([self.model.joint(j).dofadr[0] for j in joints])
        assert self.model.nq == self.model.nv == n
        self._qadr, self._dadr = self.qadr, self.dofadr
        self.tool_body = self.model.body(bodies[-1][0]).id
        self._scratch = None

    def inertial(self, body: int | None = None) -> tuple[np.ndarray, ...]:
        """Copies of ``body``'s (default `tool_body`, the last link's) compiled
        ``body_mass``, ``body_ipos``, ``body_inertia`` (principal moments) and
        ``body_iquat`` (principal axes), as `set_inertial` takes them."""
        b = self.tool_body if body is None else body
        m = self.model
        return (m.body_mass[b].copy(), m.body_ipos[b].copy(), m.body_inertia[b].copy(),
                m.body_iquat[b].copy())

    def set_inertial(self, values, body: int | None = None) -> None:
        """Write ``values`` (mass, ipos, inertia, iquat: as `inertial` returns them)
        into ``body``'s (default `tool_body`) fields of the compiled model, then
        ``mj_setConst`` for the constants the compiler derived from them. MuJoCo
        computes ``M(q)`` and the bias forces from these fields at every evaluation,
        but through derived flags too: ``body_sameframe`` says whether the inertial
        frame is the body frame, and a body whose centre of mass was at its origin
        (the UR5's last link) keeps skipping the ``body_ipos`` offset until
        ``mj_setConst`` recomputes it (without it the UR5's M(q) with a 2 kg payload
        is off by 0.26 kg m²; with it, every field equals a model compiled with the
        payload, bit for bit). ``body_subtreemass`` and the statistics follow too.
        ``mj_setConst`` runs on a scratch ``MjData`` of its own: ``data`` (the
        state) is left alone."""
        b = self.tool_body if body is None else body
        m = self.model
        mass, ipos, inertia, iquat = values
        m.body_mass[b], m.body_ipos[b], m.body_inertia[b], m.body_iquat[b] = (
            mass, ipos, inertia, iquat)
        if self._scratch is None:
            self._scratch = mujoco.MjData(m)
        mujoco.mj_setConst(m, self._scratch)

    def _load(self, q, dq=None, tau=None) -> None:
        d = self.data
        d.qpos[self._qadr] = q
        d.qvel[self._dadr] = 0.0 if dq is None else dq
        d.qfrc_applied[:] = 0.0
        if tau is not None:
            d.qfrc_applied[self._dadr] = tau
        mujoco.mj_forward(self.model, d)

    def _vec(self, name, x):
        return v.vector(name, x, self.n_joints)

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), shape (n, n), from MuJoCo's composite-rigid-body ``qM`` (``mj_fullM``)."""
        self._load(self._vec("q", q))
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        return full[np.ix_(self._dadr, self._dadr)]

    def bias_forces(self, q, dq) -> np.ndarray:
        """C(q, dq) dq + G(q), shape (n,): MuJoCo's ``qfrc_bias``."""
        self._load(self._vec("q", q), self._vec("dq", dq))
        return self.data.qfrc_bias[self._dadr].copy()

    def gravity_vector(self, q) -> np.ndarray:
        """G(q), shape (n,): ``qfrc_bias`` at rest."""
        return self.bias_forces(q, np.zeros(self.n_joints))

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """ddq, shape (n,), for joint torque ``tau`` applied as ``qfrc_applied``."""
        self._load(self._vec("q", q), self._vec("dq", dq), self._vec("tau", tau))
        return self.data.qacc[self._dadr].copy()
