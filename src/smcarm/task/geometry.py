"""Collision geometry: primitive shapes, the arm's shapes on its bodies, every frame's pose.

Shapes
------
`Box`, `Sphere`, `Cylinder` and `Capsule` are frozen dataclasses: a size and a pose
(``position``, ``rpy`` as URDF roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)) in
some frame, SI units. Each is centred on its frame's origin; a cylinder's and a
capsule's axis is the local z axis and ``length`` the length of that axis (a
capsule's segment, without the two caps) -- coal's convention. Obstacles are these
shapes in the arm's base frame (`smcarm.task.obstacles`); the arm's are these shapes
in a joint frame (`LinkShape`).

The arm's geometry (`arm_geometry`)
-----------------------------------
Body k is what joint k moves, up to joint k+1 (the chain's joint frame F_k,
`smcarm.model.chain`). Every link the URDF hangs below joint k belongs to body k,
placed where it hangs at q = 0 (joints off the chain locked at 0), as the chain's
inertias are (`smcarm.model.urdf`). A URDF link frame relates to F_k by the axis
rotation A_k of the URDF loader (A_k e_z = joint k's axis in the link frame of
joint k's child): x_F = A_k^T x_link.

1. Every ``<collision>`` primitive (``box``, ``sphere``, ``cylinder``; URDF has no
   capsule, and the URDF reader refuses one) of a link below the first chain joint
   is a shape of the link's body, with its ``<origin>``. Links of the fixed base (not moved by any
   joint) are left out: an obstacle there would be a wrong scenario, not a path
   to plan.
2. Body k whose links carry a ``mesh`` collision (mesh files are not shipped) or no
   primitive at all gets a capsule of radius ``radius`` (default `DEFAULT_RADIUS`)
   along the segment from F_k's origin to joint k+1's origin (the tip's for the
   last body); a segment shorter than `ZERO_LENGTH` gives a sphere of that radius.
3. The links below the tip (a hand, its fingers, joints locked at 0) form one more
   group, treated as in 2: their primitives, or else a capsule from the tip's
   origin to each leaf link's origin, a segment lying on another one dropped.
   Such shapes belong to the last body and are named after the first link below
   the tip on the way to the leaf.

A planar arm (no URDF) gets the capsules of rule 2 along its links, named
``link1`` ... ``linkn``. The shipped UR5 and Panda URDFs carry no collision
elements, so both get capsules by rules 2 and 3 (the Panda's hand one capsule
along its axis to the tool centre point; bodies 0 and 4 of the Panda, whose next
joint sits at their own origin, a sphere each).

Frame poses
-----------
`frame_poses` composes the chain's placements in numpy, for many configurations
at once: the pose of F_i in the base frame is

    T_i = T_{i-1} (R_i Rz(q_i), p_i)         revolute
    T_i = T_{i-1} (R_i, p_i + q_i R_i e_z)   prismatic,

T_{-1} = identity, and the tip T_n = T_{n-1} (tip_rotation, tip_translation).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from smcarm import _checks as v
from smcarm.model.arm import rpy_matrix
from smcarm.task import distance

#: Capsule radius of a body without collision primitives, m.
DEFAULT_RADIUS = 0.05
#: A fallback segment shorter than this (m) is a sphere.
ZERO_LENGTH = 1e-9


def _triple(name: str, value, check=v.finite) -> tuple[float, float, float]:
    try:
        ok = not isinstance(value, str) and np.ndim(value) == 1 and len(value) == 3
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be 3 numbers, got {value!r}")
    return tuple(check(f"{name}[{i}]", x) for i, x in enumerate(value))


# -- shapes -------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class _Shape:
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str | None = None
    rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        self._check_size()
        object.__setattr__(self, "position", _triple("position", self.position))
        object.__setattr__(self, "rpy", _triple("rpy", self.rpy))
        if self.name is not None and (not isinstance(self.name, str) or not self.name):
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        rotation = rpy_matrix(self.rpy)
        rotation.setflags(write=False)
        object.__setattr__(self, "rotation", rotation)

    def _check_size(self):
        raise NotImplementedError

    @property
    def kind(self) -> str:
        """"box", "sphere", "cylinder" or "capsule"."""
        return type(self).__name__.lower()

    @property
    def pose(self) -> np.ndarray:
        """The shape's frame in the frame it is given in, shape (4, 4)."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.rotation, self.position
        return T

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest ball about the origin holding the shape, m."""
        raise NotImplementedError

    @property
    def inner_radius(self) -> float:
        """Radius of the largest ball about the origin inside the shape, m."""
        raise NotImplementedError

    def coal(self):
        """The shape as a coal collision geometry (centred, in its own frame)."""
        raise NotImplementedError

    @property
    def packed(self) -> tuple[int, np.ndarray]:
        """The shape as `smcarm.task.distance` takes it: (kind code, its 3 sizes)."""
        return self._code, np.array(self._sizes(), dtype=float)

    def _sizes(self) -> tuple[float, float, float]:
        raise NotImplementedError

    def gap(self, points) -> np.ndarray:
        """Distance from each of ``points`` (..., 3), given in the frame the shape is
        posed in, to the shape; 0 inside. Shape (...)."""
        return distance.point_gaps(*self.packed, self.rotation, self.position, points)


def _positive(owner, name: str):
    object.__setattr__(owner, name, v.positive(name, getattr(owner, name)))


@dataclass(frozen=True, kw_only=True)
class Box(_Shape):
    """A box of side lengths ``size`` (x, y, z), m, centred on its frame."""

    size: tuple[float, float, float]

    def _check_size(self):
        object.__setattr__(self, "size", _triple("size", self.size, v.positive))

    @property
    def bounding_radius(self) -> float:
        return 0.5 * math.hypot(*self.size)

    @property
    def inner_radius(self) -> float:
        return 0.5 * min(self.size)

    def coal(self):
        import coal
        return coal.Box(*self.size)

    _code = distance.BOX

    def _sizes(self):
        return tuple(0.5 * x for x in self.size)


@dataclass(frozen=True, kw_only=True)
class Sphere(_Shape):
    """A ball of radius ``radius``, m, centred on ``position``."""

    radius: float

    def _check_size(self):
        _positive(self, "radius")

    @property
    def bounding_radius(self) -> float:
        return self.radius

    inner_radius = bounding_radius

    def coal(self):
        import coal
        return coal.Sphere(self.radius)

    _code = distance.SPHERE

    def _sizes(self):
        return self.radius, 0.0, 0.0


@dataclass(frozen=True, kw_only=True)
class Cylinder(_Shape):
    """A solid cylinder of radius ``radius`` and length ``length`` (m) along its
    local z axis, centred on its frame."""

    radius: float
    length: float

    def _check_size(self):
        _positive(self, "radius")
        _positive(self, "length")

    @property
    def bounding_radius(self) -> float:
        return math.hypot(self.radius, 0.5 * self.length)

    @property
    def inner_radius(self) -> float:
        return min(self.radius, 0.5 * self.length)

    def coal(self):
        import coal
        return coal.Cylinder(self.radius, self.length)

    _code = distance.CYLINDER

    def _sizes(self):
        return self.radius, 0.5 * self.length, 0.0


@dataclass(frozen=True, kw_only=True)
class Capsule(_Shape):
    """The points within ``radius`` of a segment of length ``length`` (m) along the
    local z axis, centred on its frame (length 0: a ball)."""

    radius: float
    length: float

    def _check_size(self):
        _positive(self, "radius")
        object.__setattr__(self, "length", v.nonnegative("length", self.length))

    @property
    def bounding_radius(self) -> float:
        return self.radius + 0.5 * self.length

    @property
    def inner_radius(self) -> float:
        return self.radius

    def coal(self):
        import coal
        return coal.Capsule(self.radius, self.length)

    _code = distance.CAPSULE

    def _sizes(self):
        return self.radius, 0.5 * self.length, 0.0


SHAPES = {"box": Box, "sphere": Sphere, "cylinder": Cylinder, "capsule": Capsule}


# -- the arm's shapes -----------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class LinkShape:
    """One shape of the arm: ``shape`` (posed in the link frame) on link ``link``,
    whose frame sits at (``rotation``, ``translation``) in joint frame ``body``."""

    body: int
    link: str
    shape: _Shape
    rotation: np.ndarray
    translation: np.ndarray
    fallback: bool = False  # a capsule or sphere of rule 2 or 3, not a URDF primitive

    @property
    def placement(self) -> np.ndarray:
        """The shape's own frame in joint frame ``body``, shape (4, 4)."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.rotation, self.translation
        return T @ self.shape.pose


@dataclass(frozen=True, kw_only=True, eq=False)
class ArmGeometry:
    """An arm's collision shapes and link frames (module docstring for the method).

    Parameters
    ----------
    chain : smcarm.model.chain.Chain
        The kinematics the shapes move with.
    shapes : tuple of LinkShape
    links : dict str -> (int, (4, 4) array)
        Every link frame: its body and its placement in that body's joint frame.
    radius : float
        The capsule radius of rules 2 and 3, m.
    """

    chain: object
    shapes: tuple[LinkShape, ...]
    links: dict
    radius: float

    def __post_init__(self):
        if not self.shapes:
            raise ValueError("arm geometry has no shapes")
        placements = np.array([s.placement for s in self.shapes])
        object.__setattr__(self, "_bodies", np.array([s.body for s in self.shapes]))
        object.__setattr__(self, "_rotations", placements[:, :3, :3])
        object.__setattr__(self, "_translations", placements[:, :3, 3])

    @property
    def offsets(self) -> np.ndarray:
        """The shapes' centres in their bodies' joint frames, shape (m, 3), m."""
        return self._translations

    @property
    def names(self) -> tuple[str, ...]:
        """The link name of each shape (a link with several shapes repeats)."""
        return tuple(s.link for s in self.shapes)

    def shape_poses(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (S, m, 3, 3) and positions (S, m, 3) of the m shapes' frames in the
        base frame at the S configurations ``q`` (S, n)."""
        R, p = _frames(self.chain, _positions(self.chain, q))
        Rb, pb = R[:, self._bodies], p[:, self._bodies]
        return Rb @ self._rotations, pb + np.einsum("smij,mj->smi", Rb, self._translations)

    def link_poses(self, q) -> dict[str, np.ndarray]:
        """Every link frame in the base frame: name -> (S, 4, 4) for q (S, n), or
        name -> (4, 4) for one configuration q (n,)."""
        T = frame_poses(self.chain, q)
        return {name: T[..., body, :, :] @ placement
                for name, (body, placement) in self.links.items()}


def as_samples(q, n: int) -> np.ndarray:
    """``q`` as an (S, n) float array of joint configurations (one row for a vector);
    ValueError naming ``q`` otherwise."""
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"q must be an array of joint vectors (samples, {n}), got {q!r}") from None
    if q.ndim == 1:
        q = q[None, :]
    if q.ndim != 2 or q.shape[1] != n or q.shape[0] == 0:
        raise ValueError(f"q must have shape (samples, {n}) with samples >= 1, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("q must be finite (no NaN or inf)")
    return q


def _positions(chain, q) -> np.ndarray:
    """Every chain joint's position (S, n_joints) for the arm's joints q (S, n) or (n,)
    (with mimic joints, n coordinates: `smcarm.model.chain.Chain.positions`)."""
    return chain.positions(as_samples(q, chain.n_coordinates))


def _frames(chain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (S, n+1, 3, 3) and origins (S, n+1, 3) of F_0 ... F_{n-1} and the
    tip in the base frame, for q (S, n)."""
    S, n = q.shape
    R, p = np.empty((S, n + 1, 3, 3)), np.empty((S, n + 1, 3))
    R_prev, p_prev = np.broadcast_to(np.eye(3), (S, 3, 3)), np.zeros((S, 3))
    for i in range(n):
        Ri, pi = chain.rotations[i], chain.translations[i]
        if chain.joint_types[i] == "revolute":
            c, s = np.cos(q[:, i])[:, None], np.sin(q[:, i])[:, None]
            local = np.empty((S, 3, 3))
            local[:, :, 0] = c * Ri[:, 0] + s * Ri[:, 1]
            local[:, :, 1] = c * Ri[:, 1] - s * Ri[:, 0]
            local[:, :, 2] = Ri[:, 2]
            p[:, i] = p_prev + R_prev @ pi
        else:
            local = Ri
            p[:, i] = p_prev + np.einsum("sij,sj->si", R_prev, pi + q[:, i, None] * Ri[:, 2])
        R[:, i] = R_prev @ local
        R_prev, p_prev = R[:, i], p[:, i]
    R[:, n] = R_prev @ chain.tip_rotation
    p[:, n] = p_prev + R_prev @ chain.tip_translation
    return R, p


def frame_poses(chain, q) -> np.ndarray:
    """Poses of the joint frames F_0 ... F_{n-1} and the tip in the base frame.

    Parameters
    ----------
    chain : smcarm.model.chain.Chain
    q : (n,) or (S, n) array
        One or S joint configurations (n: the arm's joints, ``chain.n_coordinates``; a
        chain's mimic joints follow them, `smcarm.model.chain.Chain.positions`).

    Returns
    -------
    (n+1, 4, 4) or (S, n+1, 4, 4) array
        Index i < n is F_i; index n is the tip (module docstring).
    """
    single = np.ndim(q) == 1
    R, p = _frames(chain, _positions(chain, q))
    T = np.zeros((*R.shape[:2], 4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, p, 1.0
    return T[0] if single else T


# -- building the geometry --------------------------------------------------------------


def arm_geometry(arm, *, radius: float = DEFAULT_RADIUS) -> ArmGeometry:
    """The collision geometry of ``arm`` (a `smcarm.Arm`), by the module docstring's
    rules: URDF collision primitives, else capsules of ``radius`` (m) along the links."""
    radius = v.positive("radius", radius)
    path = _urdf_path(arm)
    if path is None:
        chain = _kinematic_chain(arm)
        return _planar_geometry(chain, radius)
    # the URDF read once per file version and kinematic chain (a run's checks and its
    # report ask for it again; a payload changes the chain's inertia, not its shapes)
    from smcarm.model.urdf import urdf_version

    args = getattr(arm, "xacro_args", None)
    c = arm.chain
    key = (str(path.resolve()), urdf_version(path, args), tuple(sorted((args or {}).items())),
           radius, c.base, c.tip, c.joint_names, c.joint_types, *(np.asarray(a).tobytes() for a in (
               c.rotations, c.translations, c.tip_rotation, c.tip_translation)))
    geometry = _URDF_GEOMETRY.get(key)
    if geometry is None:
        if len(_URDF_GEOMETRY) >= 32:
            _URDF_GEOMETRY.pop(next(iter(_URDF_GEOMETRY)))
        geometry = _URDF_GEOMETRY[key] = _urdf_geometry(path, c, radius, args)
    return geometry if geometry.chain is c else dataclasses.replace(geometry, chain=c)


_URDF_GEOMETRY: dict[tuple, "ArmGeometry"] = {}


def _urdf_path(arm) -> Path | None:
    if arm.urdf is not None:
        return Path(arm.urdf)
    if arm.robot is not None:
        from smcarm.model.robots import urdf_path
        return urdf_path(arm.robot)
    return None


def _kinematic_chain(arm):
    """The chain of a planar arm, whatever its dynamics model (kinematics only)."""
    if arm.chain is not None:
        return arm.chain
    return dataclasses.replace(arm, model="physical", armature=0.0).as_chain()


def _segment_shape(body: int, link: str, start, end, radius: float) -> LinkShape:
    """A capsule of ``radius`` from ``start`` to ``end`` (in F_body); a sphere at
    ``start`` if they meet."""
    from smcarm.model.urdf import _z_to

    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d = end - start
    length = float(np.linalg.norm(d))
    if length < ZERO_LENGTH:
        return LinkShape(body=body, link=link, shape=Sphere(radius=radius), rotation=np.eye(3),
                         translation=start, fallback=True)
    return LinkShape(body=body, link=link, shape=Capsule(radius=radius, length=length),
                     rotation=_z_to(d / length), translation=0.5 * (start + end), fallback=True)


def _next_origin(chain, k: int) -> np.ndarray:
    return chain.translations[k + 1] if k + 1 < chain.n_joints else chain.tip_translation


def _planar_geometry(chain, radius: float) -> ArmGeometry:
    n = chain.n_joints
    shapes = tuple(_segment_shape(k, f"link{k + 1}", np.zeros(3), _next_origin(chain, k), radius)
                   for k in range(n))
    links = {f"link{k + 1}": (k, np.eye(4)) for k in range(n)}
    links["tip"] = (n, np.eye(4))
    return ArmGeometry(chain=chain, shapes=shapes, links=links, radius=radius)


def _urdf_geometry(path: Path, chain, radius: float, xacro_args=None) -> ArmGeometry:
    from smcarm.model.urdf import _axis, _load, _origin, _z_to, urdf_tree

    robot = _load(path, xacro_args)
    below = {link.name: [] for link in robot.links}
    for joint in robot.joints:
        below[joint.parent].append(joint)
    index = {name: k for k, name in enumerate(chain.joint_names)}
    collisions = _collisions(path, urdf_tree(path, xacro_args)[0])
    n = chain.n_joints

    # depth-first from the base: each link's owner body, its pose in F_owner, whether it
    # hangs below the tip, and the first link below the tip on its way there
    links, groups, hand = {}, {}, {}
    stack = [(chain.base, -1, np.eye(4), False, None)]
    while stack:
        name, owner, pose, beyond, first = stack.pop()
        beyond = beyond or name == chain.tip
        if owner >= 0:
            links[name] = (owner, pose)
            groups.setdefault("tip" if beyond else owner, []).append(name)
            hand[name] = first
        for joint in below[name]:
            if joint.name in index:
                # F_k is the child link's frame turned by A_k: the link sits at A_k^T in F_k
                child = np.eye(4)
                child[:3, :3] = _z_to(_axis(joint)).T
                stack.append((joint.child, index[joint.name], child, False, None))
            else:
                nxt = first if first is not None or not beyond else joint.child
                stack.append((joint.child, owner, pose @ _origin(joint), beyond, nxt))

    shapes = []
    for k in range(n):
        names = groups.get(k, [])
        shapes += _group_shapes(names, links, collisions)
        if _needs_fallback(names, collisions):
            main = next((j.child for j in robot.joints if j.name == chain.joint_names[k]))
            shapes.append(_segment_shape(k, main, np.zeros(3), _next_origin(chain, k), radius))
    tip_group = groups.get("tip", [])
    shapes += _group_shapes(tip_group, links, collisions)
    if _needs_fallback(tip_group, collisions):
        shapes += _hand_capsules(tip_group, links, below, hand, chain, radius)
    return ArmGeometry(chain=chain, shapes=tuple(shapes), links=links, radius=radius)


def _group_shapes(names, links, collisions) -> list[LinkShape]:
    out = []
    for name in names:
        body, pose = links[name]
        for shape in collisions.get(name, []):
            if shape is not None:
                out.append(LinkShape(body=body, link=name, shape=shape, rotation=pose[:3, :3],
                                     translation=pose[:3, 3]))
    return out


def _needs_fallback(names, collisions) -> bool:
    found = [s for name in names for s in collisions.get(name, [])]
    return not found or any(s is None for s in found)


def _hand_capsules(names, links, below, hand, chain, radius) -> list[LinkShape]:
    """Rule 3: capsules from the tip's origin to the leaf links below it, one per
    direction (a segment on a longer one is dropped)."""
    start = chain.tip_translation
    leaves = [name for name in names if not below[name] and hand[name] is not None]
    ends = []
    for name in sorted(leaves, key=lambda x: -np.linalg.norm(links[x][1][:3, 3] - start)):
        d = links[name][1][:3, 3] - start
        length = np.linalg.norm(d)
        if length < ZERO_LENGTH:
            continue
        covered = False
        for _, e in ends:
            dd = e - start
            if (np.linalg.norm(np.cross(d, dd)) <= 1e-9 * np.dot(dd, dd)
                    and -1e-12 <= np.dot(d, dd) <= np.dot(dd, dd) * (1 + 1e-12)):
                covered = True
        if not covered:
            ends.append((name, d + start))
    return [_segment_shape(chain.n_joints - 1, hand[name], start, end, radius) for name, end in ends]


_SIZES = {"sphere": ("radius",), "cylinder": ("radius", "length")}


def _collisions(path: Path, root) -> dict[str, list]:
    """link name -> its ``<collision>`` shapes in the link frame (None for a mesh), read
    from the URDF's root element ``root`` (`smcarm.model.urdf.urdf_tree`)."""
    out = {}
    for link in root.findall("link"):
        name = link.get("name")
        shapes = []
        for k, element in enumerate(link.findall("collision")):
            where = f"{path}: link {name!r} collision {k}"
            geometry = element.find("geometry")
            if geometry is None or len(geometry) == 0:
                raise ValueError(f"{where} has no <geometry>")
            shape = geometry[0]
            if shape.tag == "mesh":
                shapes.append(None)
                continue
            if shape.tag not in ("box", *_SIZES):
                raise ValueError(f"{where}: unknown geometry <{shape.tag}>; known: "
                                 f"box, sphere, cylinder, mesh")
            origin = element.find("origin")
            pose = {} if origin is None else {
                "position": _numbers(where, "origin xyz", origin.get("xyz", "0 0 0"), 3),
                "rpy": _numbers(where, "origin rpy", origin.get("rpy", "0 0 0"), 3)}
            if shape.tag == "box":
                size = {"size": _numbers(where, "box size", shape.get("size"), 3)}
            else:
                size = {key: _numbers(where, f"{shape.tag} {key}", shape.get(key), 1)[0]
                        for key in _SIZES[shape.tag]}
            try:
                shapes.append(SHAPES[shape.tag](name=name, **size, **pose))
            except ValueError as e:
                raise ValueError(f"{where}: {shape.tag} {e}") from None
        if shapes:
            out[name] = shapes
    return out


def _numbers(where: str, what: str, text, size: int) -> list[float]:
    try:
        values = [float(x) for x in (text or "").split()]
    except ValueError:
        values = []
    if len(values) != size:
        raise ValueError(f"{where}: {what} must be {size} numbers, got {text!r}")
    return values
