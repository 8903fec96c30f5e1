"""The arm as data: a serial chain of revolute and prismatic joints.

`Chain` is Pinocchio's ``Model`` idea for a serial arm: built once in Python
(from planar parameters, a URDF or a shipped model), validated where it is made,
and handed to the compiled algorithms of `smcarm.model.rbda` as one packed float
vector (`Chain.pack`).

Frames and the joint-axis specialisation
-----------------------------------------
Joint i (0-based) has a frame F_i fixed to the body it moves. At q = 0 its pose
in the previous joint's frame F_{i-1} (in the base frame for i = 0) is the
placement ``(rotations[i], translations[i])``: a point with coordinates x in F_i
is at ``rotations[i] @ x + translations[i]`` in F_{i-1}. Every joint moves along
the +z axis of its own frame -- a revolute joint turns F_i about it by q_i, a
prismatic joint slides F_i along it by q_i -- so the pose of F_i in F_{i-1} is

    revolute:   (R_i Rz(q_i), p_i)        prismatic:   (R_i, p_i + q_i R_i e_z).

Sources with another axis (a URDF's ``<axis>``) are re-oriented when the chain
is built (`smcarm.model.urdf`), so the kernels never multiply by an axis: the
motion subspace is a unit vector, and every product with it is a read of one
component (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 4).

Body i -- everything rigidly attached to F_i up to the next joint -- has mass
``masses[i]``, centre of mass ``coms[i]`` in F_i and rotational inertia
``inertias[i]`` about that centre, in F_i's axes. The tip frame sits at
``(tip_rotation, tip_translation)`` in the last joint frame. Gravity is a
vector in the base frame. Joint i's ``armature[i]`` is the rotor inertia reflected
through its gear (N^2 J_rotor; kg m^2, or kg for a prismatic joint): it adds to
M_ii alone, M(q) + diag(armature), as MuJoCo's joint ``armature`` and Pinocchio's
``model.armature``.

Packed layout
-------------
`Chain.pack` writes the header fields `HEADER_FIELDS`, then one block of
`JOINT_FIELDS` per joint; the offsets below are generated from those two
declarations. Joint i's block starts at ``HEADER_SIZE + i * JOINT_SIZE``. A
joint block carries the rigid-body inertia about the joint origin, which is
what the recursions use: m, the first moment ``h = m c`` and
``Ibar = I_c + m (|c|^2 1 - c c^T)`` as (xx, yy, zz, xy, xz, yz), then the
joint's armature.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

import numpy as np

from smcarm._packing import starts
from smcarm import _checks as v

#: Joint types and their codes in a packed joint block.
JOINT_TYPES = ("revolute", "prismatic")
REVOLUTE, PRISMATIC = 0, 1

#: ``mp[KIND]`` of a packed chain; 0.0 is reserved for the two-link closed form.
KIND_CHAIN = 1.0

HEADER_FIELDS = (("kind", 1), ("n", 1), ("gravity", 3), ("tip_rotation", 9),
                 ("tip_translation", 3))
JOINT_FIELDS = (("type", 1), ("rotation", 9), ("translation", 3), ("mass", 1),
                ("first_moment", 3), ("inertia", 6), ("armature", 1))


def _offsets(fields) -> tuple[dict[str, int], int]:
    """Plain indices of a fixed-size declaration (`smcarm._packing.starts`), and its size."""
    where = {name: at for name, (at,) in starts(fields, width=1).items()}
    return where, where.pop("end")


_HEADER, HEADER_SIZE = _offsets(HEADER_FIELDS)
_JOINT, JOINT_SIZE = _offsets(JOINT_FIELDS)
KIND, N, GRAVITY, TIP_ROTATION, TIP_TRANSLATION = (_HEADER[k] for k, _ in HEADER_FIELDS)
J_TYPE, J_ROTATION, J_TRANSLATION, J_MASS, J_FIRST_MOMENT, J_INERTIA, J_ARMATURE = (
    _JOINT[k] for k, _ in JOINT_FIELDS)

#: Tolerances of the construction checks, relative to the entries' scale:
#: rotations come from rpy angles printed to ~1e-11, inertias from six numbers.
ROTATION_TOL = 1e-9
INERTIA_TOL = 1e-12
#: How far a body's principal moments may break the triangle inequality, relative to
#: the largest, before `check_triangle` warns: I1 + I2 >= I3 (1 - TRIANGLE_TOL) passes,
#: so that a body on the boundary (a thin plate, I1 + I2 = I3) written to five
#: significant digits does.
TRIANGLE_TOL = 1e-4


class InertiaWarning(UserWarning):
    """A body's inertia that no rigid body has: its principal moments break the
    triangle inequality (`check_triangle`). The chain is built as given; MuJoCo refuses
    such a body."""


def packed_size(n: int) -> int:
    """Length of the packed vector of an n-joint chain."""
    return HEADER_SIZE + n * JOINT_SIZE


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers of shape {shape}, got {value!r}") from None
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {a.tolist()}")
    return a


def _check_rotation(name: str, r: np.ndarray):
    if (np.abs(r @ r.T - np.eye(3)).max() > ROTATION_TOL or np.linalg.det(r) <= 0.0):
        raise ValueError(f"{name} must be a rotation matrix (orthonormal, det +1), got {r.tolist()}")


def check_inertia(name: str, inertia: np.ndarray):
    scale = max(np.abs(inertia).max(), np.finfo(float).tiny)
    if np.abs(inertia - inertia.T).max() > INERTIA_TOL * scale:
        raise ValueError(f"{name} must be symmetric, got {inertia.tolist()}")
    if np.linalg.eigvalsh(inertia).min() < -INERTIA_TOL * scale:
        raise ValueError(f"{name} must be positive semi-definite, got eigenvalues "
                         f"{np.linalg.eigvalsh(inertia).tolist()}")


def check_triangle(name: str, inertia: np.ndarray) -> bool:
    """Warn (`InertiaWarning`) when the principal moments I1 <= I2 <= I3 of
    ``inertia`` (symmetric, positive semi-definite: `check_inertia`) break the
    triangle inequality I1 + I2 >= I3 by more than ``TRIANGLE_TOL`` I3: every rigid
    body's moments satisfy it (in principal axes I1 + I2 - I3 = 2 sum m z^2 >= 0),
    and MuJoCo refuses a body whose moments do not. ``name`` begins the message (the
    link). Returns whether the moments pass."""
    moments = np.sort(np.linalg.eigvalsh(np.asarray(inertia, dtype=float)))
    if moments[0] + moments[1] >= moments[2] * (1.0 - TRIANGLE_TOL):
        return True
    a, b, c = (f"{x:.6g}" for x in moments)
    warnings.warn(f"{name}: principal moments of inertia {a}, {b}, {c} kg m^2 break the "
                  f"triangle inequality ({a} + {b} < {c}): no rigid body has them, and MuJoCo "
                  f"refuses such a body; check its <inertia> (a mistyped digit or decimal "
                  f"point?)", InertiaWarning, stacklevel=2)
    return False


def _skew_square(c: np.ndarray) -> np.ndarray:
    """|c|^2 1 - c c^T: the parallel-axis term per unit mass."""
    return np.dot(c, c) * np.eye(3) - np.outer(c, c)


def lump(parts) -> tuple[float, np.ndarray, np.ndarray]:
    """Bodies fixed to one another as one body.

    ``parts`` is a sequence of (mass, com, inertia about the com), all in one
    frame; returns the total mass, the mass-weighted centre c (the origin if the
    mass is zero) and the parallel-axis sum
    I = sum_k [I_k + m_k (|d_k|^2 1 - d_k d_k^T)] with d_k = c_k - c.
    """
    total = float(sum(m for m, _, _ in parts))
    com = np.zeros(3)
    if total > 0.0:
        com = sum((m * np.asarray(c, dtype=float) for m, c, _ in parts), np.zeros(3)) / total
    inertia = np.zeros((3, 3))
    for m, c, i in parts:
        inertia += i + m * _skew_square(np.asarray(c, dtype=float) - com)
    return total, com, inertia


@dataclass(frozen=True, kw_only=True, eq=False, repr=False)
class Chain:
    """A serial chain of n revolute or prismatic joints and the bodies they move.

    Parameters
    ----------
    joint_names : tuple of n str, unique
    joint_types : tuple of n {"revolute", "prismatic"}
    rotations : (n, 3, 3) array
        Joint frame i in frame i-1 (the base frame for i = 0) at q = 0.
    translations : (n, 3) array, m
        Origin of joint frame i in frame i-1 at q = 0.
    masses : (n,) array, kg, >= 0, not all zero
    coms : (n, 3) array, m
        Centre of mass of body i in joint frame i.
    inertias : (n, 3, 3) array, kg m^2
        Rotational inertia of body i about its centre of mass, in frame i's axes;
        symmetric positive semi-definite.
    tip_rotation, tip_translation : (3, 3) and (3,) arrays
        Tip frame in the last joint frame (default: the last joint frame).
    gravity : (3,) array, m/s^2
        Gravitational acceleration in the base frame (default 9.81 along -z).
    base, tip : str
        Names of the base and tip frames (URDF link names where built from one).
    limits : (n, 2) array
        Lower and upper position limit per joint (rad or m): the dynamics do not
        enforce them; inverse kinematics and task planning honour them. -inf and
        +inf where none is given.
    velocity_limits, effort_limits : (n,) arrays, > 0
        Each joint's largest speed (rad/s or m/s) and force or torque (N m or N), a
        URDF's ``<limit velocity effort>``: what task planning's time-optimal timing
        respects unless a scenario overrides them. inf where none is given.
    armature : (n,) array, kg m^2 (kg for a prismatic joint), >= 0
        Rotor inertia reflected through each joint's gear, N^2 J_rotor, added to
        M_ii (default zeros: no motor modelled).
    coupling : smcarm.model.coupled.Coupling, optional
        Joints that follow fewer independent coordinates (a URDF's mimic joints):
        the chain's joints move as ``positions(q)`` of the coupling's coordinates, and
        an arm on it has those coordinates as its joints (`smcarm.model.coupled`).
        None (default): every joint is its own coordinate.

    Every joint moves along the +z axis of its frame (module docstring).
    """

    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    rotations: np.ndarray
    translations: np.ndarray
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    tip_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    tip_translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    base: str = "base"
    tip: str = "tip"
    limits: np.ndarray | None = None
    armature: np.ndarray | None = None
    velocity_limits: np.ndarray | None = None
    effort_limits: np.ndarray | None = None
    coupling: object = None

    def __post_init__(self):
        names = self.joint_names
        if isinstance(names, str) or not all(isinstance(s, str) and s for s in names):
            raise ValueError(f"joint_names must be a sequence of non-empty strings, got {names!r}")
        names = tuple(names)
        n = len(names)
        if n == 0:
            raise ValueError("joint_names must name at least one joint, got ()")
        if len(set(names)) != n:
            raise ValueError(f"joint_names must be unique, got {names!r}")
        if isinstance(self.joint_types, str) or len(self.joint_types) != n:
            raise ValueError(f"joint_types must give one type per joint ({n}), got {self.joint_types!r}")
        types = tuple(v.choice(f"joint_types[{i}]", t, JOINT_TYPES)
                      for i, t in enumerate(self.joint_types))
        rotations = _array("rotations", self.rotations, (n, 3, 3))
        for i, r in enumerate(rotations):
            _check_rotation(f"rotations[{i}]", r)
        translations = _array("translations", self.translations, (n, 3))
        masses = _array("masses", self.masses, (n,))
        for i, m in enumerate(masses):
            v.nonnegative(f"masses[{i}]", m)
        if not np.any(masses > 0.0):
            raise ValueError(f"masses must not all be zero (a chain with no mass has no dynamics), "
                             f"got {masses.tolist()}")
        coms = _array("coms", self.coms, (n, 3))
        inertias = _array("inertias", self.inertias, (n, 3, 3))
        for i, inertia in enumerate(inertias):
            check_inertia(f"inertias[{i}]", inertia)
        inertias = 0.5 * (inertias + inertias.transpose(0, 2, 1))
        tip_rotation = _array("tip_rotation", self.tip_rotation, (3, 3))
        _check_rotation("tip_rotation", tip_rotation)
        tip_translation = _array("tip_translation", self.tip_translation, (3,))
        gravity = _array("gravity", self.gravity, (3,))
        for label in ("base", "tip"):
            if not isinstance(getattr(self, label), str):
                raise ValueError(f"{label} must be a string, got {getattr(self, label)!r}")
        if self.limits is None:
            limits = np.tile([-np.inf, np.inf], (n, 1))
        else:
            try:
                limits = np.array(self.limits, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"limits must be an (n, 2) array of numbers, got {self.limits!r}") from None
            if limits.shape != (n, 2) or np.any(np.isnan(limits)) or np.any(limits[:, 0] > limits[:, 1]):
                raise ValueError(f"limits must have shape ({n}, 2) with lower <= upper and no NaN, "
                                 f"got {limits.tolist()}")
        bounds = {}
        for key in ("velocity_limits", "effort_limits"):
            value = getattr(self, key)
            try:
                bounds[key] = np.full(n, np.inf) if value is None else np.array(value, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{key} must be {n} numbers, got {value!r}") from None
            if bounds[key].shape != (n,):
                raise ValueError(f"{key} must have shape ({n},), got shape {bounds[key].shape}")
            for i, x in enumerate(bounds[key]):
                if not x > 0.0:
                    raise ValueError(f"{key}[{i}] must be > 0 (inf for none), got {x!r}")
        if self.armature is None:
            armature = np.zeros(n)
        else:
            armature = _array("armature", self.armature, (n,))
            for i, a in enumerate(armature):
                v.nonnegative(f"armature[{i}]", a)
        fields = dict(joint_names=names, joint_types=types, rotations=rotations,
                      translations=translations, masses=masses, coms=coms, inertias=inertias,
                      tip_rotation=tip_rotation, tip_translation=tip_translation,
                      gravity=gravity, limits=limits, armature=armature, **bounds)
        for key, value in fields.items():
            object.__setattr__(self, key, _readonly(value) if isinstance(value, np.ndarray) else value)
        object.__setattr__(self, "_packed", self._pack())

    # -- derived ------------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_coordinates(self) -> int:
        """The independent coordinates the joints follow (n_joints without a coupling)."""
        return self.n_joints if self.coupling is None else self.coupling.n

    def positions(self, q):
        """The joints' positions (..., n_joints) for coordinates q (..., n_coordinates):
        q itself without a coupling, else multiplier * q[coordinate] + offset."""
        return q if self.coupling is None else self.coupling.main.positions(q)

    def _pack(self) -> np.ndarray:
        n = self.n_joints
        mp = np.zeros(packed_size(n))
        mp[KIND], mp[N] = KIND_CHAIN, n
        mp[GRAVITY:GRAVITY + 3] = self.gravity
        mp[TIP_ROTATION:TIP_ROTATION + 9] = self.tip_rotation.ravel()
        mp[TIP_TRANSLATION:TIP_TRANSLATION + 3] = self.tip_translation
        for i in range(n):
            b = HEADER_SIZE + i * JOINT_SIZE
            m, c = self.masses[i], self.coms[i]
            about_origin = self.inertias[i] + m * _skew_square(c)
            mp[b + J_TYPE] = JOINT_TYPES.index(self.joint_types[i])
            mp[b + J_ROTATION:b + J_ROTATION + 9] = self.rotations[i].ravel()
            mp[b + J_TRANSLATION:b + J_TRANSLATION + 3] = self.translations[i]
            mp[b + J_MASS] = m
            mp[b + J_FIRST_MOMENT:b + J_FIRST_MOMENT + 3] = m * c
            mp[b + J_INERTIA:b + J_INERTIA + 6] = about_origin[(0, 1, 2, 0, 0, 1), (0, 1, 2, 1, 2, 2)]
            mp[b + J_ARMATURE] = self.armature[i]
        mp.setflags(write=False)
        return mp

    def pack(self) -> np.ndarray:
        """The packed parameter vector of the kernels (read-only; layout in the module
        docstring). Kernels take it as is; ``mp[0] = 1.0``, ``mp[1] = n``."""
        return self._packed

    def __eq__(self, other):
        if not isinstance(other, Chain):
            return NotImplemented
        return (self.joint_names == other.joint_names and self.base == other.base
                and self.tip == other.tip and np.array_equal(self.limits, other.limits)
                and np.array_equal(self.velocity_limits, other.velocity_limits)
                and np.array_equal(self.effort_limits, other.effort_limits)
                and np.array_equal(self._packed, other._packed)
                and (self.coupling is None) == (other.coupling is None)
                and (self.coupling is None or self.coupling.key() == other.coupling.key()))

    __hash__ = None

    def __repr__(self) -> str:
        coupled = ("" if self.coupling is None else
                   f", following {self.coupling.n} coordinates {list(self.coupling.names)}")
        return (f"Chain({self.base!r} -> {self.tip!r}, {self.n_joints} joints "
                f"{list(self.joint_names)}{coupled}, total mass {self.masses.sum():.6g} kg)")

    def _replace(self, **changes) -> "Chain":
        fields = dict(joint_names=self.joint_names, joint_types=self.joint_types,
                      rotations=self.rotations, translations=self.translations,
                      masses=self.masses, coms=self.coms, inertias=self.inertias,
                      tip_rotation=self.tip_rotation, tip_translation=self.tip_translation,
                      gravity=self.gravity, base=self.base, tip=self.tip, limits=self.limits,
                      armature=self.armature, velocity_limits=self.velocity_limits,
                      effort_limits=self.effort_limits, coupling=self.coupling)
        fields.update(changes)
        return Chain(**fields)

    # -- builders -----------------------------------------------------------------------

    @classmethod
    def planar(cls, masses, lengths, inertias=None, gravity: float = 9.81,
               armature=None) -> "Chain":
        """n-link planar arm in the vertical x-y plane (the two-link `smcarm.Arm`, any n).

        Every joint turns about z; link i lies along the x axis of its joint frame,
        so joint i+1 sits at ``(l_i, 0, 0)`` in frame i and q_1 is measured from the
        horizontal. Body i is a point mass m_i at the far end of link i with
        rotational inertia I_i about z at the mass point, as the tensor
        diag(I_i/2, I_i/2, I_i): it obeys the triangle inequality and its x and y
        moments do not act in planar motion. Gravity is ``(0, -g, 0)``; the tip is
        at the far end of the last link.

        For n = 2 this is `smcarm.model.two_link`'s "physical" model (thesis 3.63).

        Parameters
        ----------
        masses : sequence of n floats, kg, >= 0 (not all zero)
        lengths : sequence of n floats, m, > 0
        inertias : sequence of n floats, kg m^2, >= 0, or None (zeros)
        gravity : float, m/s^2, >= 0
        armature : sequence of n floats, kg m^2, >= 0, or None (zeros)
            Each joint's reflected rotor inertia (the class's ``armature``).
        """
        try:
            n = len(masses)
        except TypeError:
            raise ValueError(f"masses must be a sequence of numbers (one per link), got {masses!r}") from None
        if n == 0:
            raise ValueError("masses must give at least one link, got ()")
        ms = [v.nonnegative(f"masses[{i}]", m) for i, m in enumerate(masses)]
        ls = [v.positive(f"lengths[{i}]", x) for i, x in enumerate(v.vector("lengths", lengths, n))]
        if inertias is None:
            inertias = np.zeros(n)
        js = [v.nonnegative(f"inertias[{i}]", x) for i, x in enumerate(v.vector("inertias", inertias, n))]
        g = v.nonnegative("gravity", gravity)
        translations = np.zeros((n, 3))
        translations[1:, 0] = ls[:-1]
        coms = np.zeros((n, 3))
        coms[:, 0] = ls
        return cls(joint_names=tuple(f"joint{i + 1}" for i in range(n)),
                   joint_types=("revolute",) * n,
                   rotations=np.tile(np.eye(3), (n, 1, 1)), translations=translations,
                   masses=np.array(ms), coms=coms,
                   inertias=np.array([np.diag([j / 2, j / 2, j]) for j in js]),
                   tip_translation=np.array([ls[-1], 0.0, 0.0]),
                   gravity=np.array([0.0, -g, 0.0]), base="base", tip="tip",
                   armature=None if armature is None else v.vector("armature", armature, n))

    # -- model mismatch -----------------------------------------------------------------

    def with_payload(self, mass: float, offset=(0.0, 0.0, 0.0), inertia=None) -> "Chain":
        """This chain carrying a payload of ``mass`` whose centre of mass is at
        ``offset`` in the tip frame, with rotational inertia ``inertia`` (3 x 3, about
        that centre, in the tip frame's axes; default zero: a point mass).

        The payload is lumped into the last body: masses add, the centre of mass is
        the mass-weighted mean, and both parts' inertias move to it by the
        parallel-axis theorem, I = sum_k [I_k + m_k (|d_k|^2 1 - d_k d_k^T)].
        """
        mass = v.nonnegative("mass", mass)
        offset = v.vector("offset", offset, 3)
        spin = np.zeros((3, 3)) if inertia is None else _array("inertia", inertia, (3, 3))
        check_inertia("inertia", spin)
        if mass == 0.0 and not spin.any():
            return self
        point = self.tip_translation + self.tip_rotation @ offset
        spin = self.tip_rotation @ spin @ self.tip_rotation.T
        total, com, inertia = lump([(self.masses[-1], self.coms[-1], self.inertias[-1]),
                                    (mass, point, spin)])
        masses, coms, inertias = self.masses.copy(), self.coms.copy(), self.inertias.copy()
        masses[-1], coms[-1], inertias[-1] = total, com, inertia
        return self._replace(masses=masses, coms=coms, inertias=inertias)

    def scaled(self, masses=1.0) -> "Chain":
        """This chain with body i's mass and rotational inertia times ``masses[i]``.

        ``masses`` is a factor per body, shape (n,), or one factor for all; each
        finite and >= 0. Centres of mass stay where they are, so the scaled body is
        the same shape with another density. The armature is the motors' and stays.
        With a coupling, the factors are per coordinate: a body takes its joint's
        coordinate's factor, on every path.
        """
        if self.coupling is not None:
            return self._scaled_coupled(masses)
        n = self.n_joints
        if np.ndim(masses) == 0:
            masses = np.full(n, v.nonnegative("masses", masses))
        factors = v.vector("masses", masses, n)
        for i, k in enumerate(factors):
            v.nonnegative(f"masses[{i}]", k)
        return self._replace(masses=self.masses * factors,
                             inertias=self.inertias * factors[:, None, None])

    def _scaled_coupled(self, masses) -> "Chain":
        n = self.coupling.n
        if np.ndim(masses) == 0:
            masses = np.full(n, v.nonnegative("masses", masses))
        factors = v.vector("masses", masses, n)
        for i, k in enumerate(factors):
            v.nonnegative(f"masses[{i}]", k)
        coupling = self.coupling
        branches = tuple(dataclasses.replace(p, chain=p.chain._replace(
            masses=p.chain.masses * factors[p.coordinate],
            inertias=p.chain.inertias * factors[p.coordinate][:, None, None]))
            for p in coupling.branches)
        main = factors[coupling.main.coordinate]
        return self._replace(masses=self.masses * main,
                             inertias=self.inertias * main[:, None, None],
                             coupling=coupling.replace(branches=branches))
