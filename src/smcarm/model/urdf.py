"""A `Chain` from a URDF file: the movable joints from one link to another.

The file is parsed by yourdfpy, chosen because it is a maintained, pure-Python
URDF reader that gives joints, links and inertials as plain objects and loads a
file whose meshes are not on disk (``load_meshes=False``), whereas MuJoCo's
compiler fuses and reorders bodies on import and Pinocchio is a large compiled
dependency we only need for testing. The standard library's XML parser runs
first, only to say "not XML" or "not a URDF" in one line where yourdfpy would
log and fall back.

Semantics (those of MoveIt's and KDL's kinematic chains)
--------------------------------------------------------
* The chain is the path of revolute, continuous (= revolute) and prismatic
  joints from link ``base`` to link ``tip``; fixed joints on it are merged.
* Every link below ``base`` belongs to the body of the deepest chain joint above
  it: links behind fixed joints, links on branches off the chain (their joints
  locked at q = 0) and links beyond ``tip`` (a hand and its fingers) are lumped
  into that body where they hang, by the parallel-axis theorem. Links not below
  the first chain joint are part of the fixed base and ignored.
* Default ``base``: the URDF's root link. Default ``tip``: the end of the
  movable joints below ``base`` where they form a single unbranched path --
  extended through fixed joints to a single leaf link if there is one --
  otherwise ``tip`` must be given.
* Gravity: 9.81 m/s^2 along -z of the base link's frame unless given.
* Each joint frame is re-oriented so that the joint axis is its +z axis (the
  joint-axis specialisation of `smcarm.model.chain`); the tip frame keeps the
  orientation of the tip link.
* Visual and collision geometry, transmissions and the like are ignored.
* Mimic joints (``<mimic joint multiplier offset>``, q = multiplier q_leader + offset,
  composed along a mimic of a mimic) are coupled joints (`smcarm.model.coupled`): the
  chain keeps every moving joint on it, and carries a `Coupling` whose coordinates are
  the roots of their laws, in the order the chain first meets them. A joint off the
  chain whose law's root is one of them (the Panda's other finger) moves its body on a
  branch path, its links not lumped. Without mimic joints on the chain or following it
  the chain has no coupling and is built as before. A mimic joint off the chain that
  follows a joint off it is locked at 0 like any other.
* A link whose principal moments of inertia break the triangle inequality
  (I1 + I2 < I3, beyond `smcarm.model.chain.TRIANGLE_TOL`) is read, with an
  `smcarm.model.chain.InertiaWarning` naming it: no rigid body has such moments, and
  MuJoCo refuses them.

A file whose name ends in ``.xacro`` is expanded first, with ``xacro_args``
(`smcarm.model.xacro_expand`: what it allows, and why it runs nothing the file says).
"""

from __future__ import annotations

import dataclasses
import difflib
import io
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from smcarm.model.chain import Chain, check_inertia, check_triangle, lump
from smcarm.model.xacro_expand import is_xacro

MOVING = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}
KNOWN = (*MOVING, "fixed")


def chain_from_urdf(path, base: str | None = None, tip: str | None = None,
                    gravity=9.81, *, xacro_args=None) -> Chain:
    """The `Chain` of movable joints from link ``base`` to link ``tip`` of a URDF.

    Parameters
    ----------
    path : str or Path
        The URDF file; meshes it names need not exist. A name ending in ``.xacro``:
        a xacro file, expanded first (`smcarm.model.xacro_expand`).
    base, tip : str, optional
        Link names (module docstring for the defaults).
    gravity : float or (3,) array
        A magnitude (m/s^2, along -z of the base frame) or a vector in the base frame.
    xacro_args : dict of str to str, optional
        A xacro file's arguments (``$(arg NAME)``); only for a xacro file.

    Warns
    -----
    InertiaWarning
        A link whose principal moments break the triangle inequality, named.

    Raises
    ------
    ValueError
        One line naming the file and the problem: missing or unreadable file,
        not XML, not a URDF, an unknown link (with the closest names), a tip not
        below the base, a floating, planar or unknown joint on the chain, a mimic
        joint whose leader is missing or not movable, a loop of mimic joints, a mimic
        joint's limits that leave its leader no position, no mass on the chain; for a
        xacro file, what its expansion refuses or fails on.
    """
    path = Path(path)
    robot = _load(path, xacro_args)
    try:
        return _build(path, robot, base, tip, gravity)
    except ValueError as e:
        message = str(e)
        raise ValueError(message if message.startswith(f"{path}:") else f"{path}: {message}") from None


# -- parsing ----------------------------------------------------------------------------


def urdf_tree(path: Path, xacro_args=None) -> tuple[ET.Element, bytes | None]:
    """The URDF's root element, and its text when it is a xacro file's expansion (None:
    the file itself); ValueError of one line naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    if is_xacro(path):
        from smcarm.model.xacro_expand import expand

        text = expand(path, xacro_args).text.encode()
        try:
            root = ET.fromstring(text)
        except ET.ParseError as e:
            raise ValueError(f"{path}: its xacro expansion is not XML ({e})") from None
        if root.tag != "robot":
            raise ValueError(f"{path}: its xacro expansion is not a URDF (root element "
                             f"<{root.tag}>, expected <robot>)")
        return root, text
    if xacro_args:
        raise ValueError(f"{path}: xacro_args apply to a xacro file (a name ending in .xacro), "
                         f"not to {path.name!r}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        hint = ("; a xacro file? its name must end in .xacro to be expanded"
                if "unbound prefix" in str(e) else "")
        raise ValueError(f"{path}: not an XML file ({e}{hint})") from None
    except OSError as e:
        raise ValueError(f"{path}: cannot be read ({e.strerror or e})") from None
    if root.tag != "robot":
        raise ValueError(f"{path}: not a URDF (root element <{root.tag}>, expected <robot>)")
    used = _xacro_used(root)
    if used:
        raise ValueError(f"{path}: a xacro file ({used}) with a name that does not end in "
                         f".xacro: name it {path.stem}.urdf.xacro to have it expanded, or "
                         f"expand it first (xacro {path.name} > {path.stem}-expanded.urdf)")
    return root, None


def _xacro_used(root: ET.Element) -> str | None:
    """The first xacro element in a URDF's tree (<xacro:macro>...), if any."""
    for element in root.iter():
        if isinstance(element.tag, str) and element.tag.startswith("{") \
                and element.tag[1:].split("}")[0].rstrip("/").endswith("ros.org/wiki/xacro"):
            return f"<xacro:{element.tag.split('}')[1]}>"
    return None


def _load(path: Path, xacro_args=None):
    _, text = urdf_tree(path, xacro_args)
    import yourdfpy  # imports trimesh: ~1 s, paid only by URDF users

    try:
        return yourdfpy.URDF.load(str(path) if text is None else io.BytesIO(text),
                                  load_meshes=False, build_scene_graph=False,
                                  build_collision_scene_graph=False,
                                  load_collision_meshes=False).robot
    except Exception as e:  # yourdfpy raises what its element parsers raise
        hint = ("; ${...} is xacro: name the file .xacro to have it expanded"
                if "${" in str(e) or "$(" in str(e) else "")
        raise ValueError(f"{path}: not a valid URDF ({type(e).__name__}: {e}{hint})") from None


def urdf_version(path: Path, xacro_args=None) -> tuple:
    """What changes when the URDF read from ``path`` may have: a plain file's
    modification time and size, a xacro expansion's digest."""
    if is_xacro(path):
        from smcarm.model.xacro_expand import expand

        return ("xacro", expand(path, xacro_args).digest)
    st = Path(path).stat()
    return (st.st_mtime_ns, st.st_size)


def _closest(name: str, links) -> str:
    near = difflib.get_close_matches(name, links, n=3)
    if near:
        return "did you mean " + " or ".join(map(repr, near)) + "?"
    return f"the links are {', '.join(map(repr, links))}"


def _link(name: str, links, role: str) -> str:
    if not isinstance(name, str) or name not in links:
        raise ValueError(f"unknown {role} link {name!r}; {_closest(str(name), list(links))}")
    return name


def _origin(element) -> np.ndarray:
    return np.eye(4) if element.origin is None else np.array(element.origin, dtype=float)


def _axis(joint) -> np.ndarray:
    axis = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, dtype=float)
    if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.any(axis):
        raise ValueError(f"joint {joint.name!r} axis must be 3 finite numbers, not all zero, "
                         f"got {np.ravel(axis).tolist()}")
    return axis / np.linalg.norm(axis)


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation Q with Q e_z = axis: the shortest turn (Rodrigues), through a
    half-turn about x when the axis points down, so that axis-aligned axes give
    exact 0 and +-1 entries."""
    if axis[2] < 0.0:
        return _z_to(-axis) @ np.diag([1.0, -1.0, -1.0])
    k = np.array([-axis[1], axis[0], 0.0])  # e_z x axis
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + kx + kx @ kx / (1.0 + axis[2])


# -- the chain ----------------------------------------------------------------------------


def _build(path: Path, robot, base, tip, gravity) -> Chain:
    links = {link.name: link for link in robot.links}
    parent_joint, below = {}, {name: [] for name in links}
    for joint in robot.joints:
        for role, name in (("parent", joint.parent), ("child", joint.child)):
            if name not in links:
                raise ValueError(f"joint {joint.name!r} names unknown {role} link {name!r}")
        if joint.child in parent_joint:
            raise ValueError(f"link {joint.child!r} is the child of two joints "
                             f"({parent_joint[joint.child].name!r}, {joint.name!r}); a URDF is a tree")
        parent_joint[joint.child] = joint
        below[joint.parent].append(joint)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise ValueError(f"a URDF tree has one root link, this has {len(roots)} ({', '.join(roots[:5])})")

    base = roots[0] if base is None else _link(base, links, "base")
    subtree = _subtree(base, below)
    tip = _default_tip(base, below, subtree) if tip is None else _link(tip, links, "tip")
    if tip not in subtree or tip == base:
        raise ValueError(f"tip link {tip!r} is not below base link {base!r}")
    path_joints = []
    link = tip
    while link != base:
        path_joints.append(parent_joint[link])
        link = path_joints[-1].parent
    path_joints.reverse()
    for joint in path_joints:
        if joint.type not in KNOWN:
            raise ValueError(f"joint {joint.name!r} on the chain from {base!r} to {tip!r} is "
                             f"{joint.type!r}; only revolute, continuous, prismatic and fixed "
                             f"joints are supported")
    chain_joints = [j for j in path_joints if j.type in MOVING]
    if not chain_joints:
        raise ValueError(f"no revolute or prismatic joint between links {base!r} and {tip!r}")
    laws = _mimic_laws(robot)
    coordinates = list(dict.fromkeys(laws[j.name][0] for j in chain_joints))
    followers = [j for j in robot.joints if j.type in MOVING and j not in chain_joints
                 and laws[j.name][0] in coordinates]
    if len(coordinates) == len(chain_joints) and not followers:
        return _assemble(path, robot, links, below, base, tip, chain_joints, gravity)
    return _assemble_coupled(path, robot, links, below, base, tip, chain_joints, gravity,
                             laws, coordinates, followers, _subtree(base, below))


def _mimic_laws(robot) -> dict:
    """Each moving joint's law q = multiplier q[root] + offset, ``name -> (root,
    multiplier, offset)``: a joint that mimics none is its own root (1, 0); a mimic of a
    mimic composes the two laws."""
    joints = {j.name: j for j in robot.joints}
    laws = {}

    def law(joint, seen):
        if joint.name in laws:
            return laws[joint.name]
        mimic = getattr(joint, "mimic", None)
        if mimic is None:
            laws[joint.name] = (joint.name, 1.0, 0.0)
            return laws[joint.name]
        leader = joints.get(mimic.joint)
        if leader is None or leader.type not in MOVING:
            what = "no joint" if leader is None else f"a {leader.type} joint"
            raise ValueError(f"joint {joint.name!r} mimics {mimic.joint!r}, which is {what}; "
                             f"a mimic joint follows a revolute, continuous or prismatic one")
        if leader.name in seen:
            raise ValueError(f"joint {joint.name!r}'s mimic joints form a loop "
                             f"({' -> '.join([*seen, leader.name])})")
        root, a, b = law(leader, [*seen, leader.name])
        k = float(mimic.multiplier if mimic.multiplier is not None else 1.0)
        c = float(mimic.offset or 0.0)
        if not (np.isfinite(k) and np.isfinite(c)):
            raise ValueError(f"joint {joint.name!r} mimic multiplier and offset must be finite, "
                             f"got {mimic.multiplier!r}, {mimic.offset!r}")
        laws[joint.name] = (root, k * a, k * b + c)
        return laws[joint.name]

    for joint in robot.joints:
        if joint.type in MOVING:
            law(joint, [joint.name])
    return laws


def _subtree(base: str, below) -> set[str]:
    found, stack = set(), [base]
    while stack:
        link = stack.pop()
        found.add(link)
        stack.extend(j.child for j in below[link])
    return found


def _default_tip(base: str, below, subtree) -> str:
    def moves_below(link):
        return any(j.type in MOVING or moves_below(j.child) for j in below[link])

    ends = sorted(j.child for link in subtree for j in below[link]
                  if j.type in MOVING and not moves_below(j.child))
    if not ends:
        raise ValueError(f"no revolute or prismatic joint below link {base!r}")
    if len(ends) > 1:
        raise ValueError(f"the movable joints below link {base!r} end in {len(ends)} links "
                         f"({', '.join(map(repr, ends))}); pass tip= to choose one")
    leaves = [link for link in _subtree(ends[0], below) if not below[link]]
    return leaves[0] if len(leaves) == 1 else ends[0]


def _walk(path, links, below, base, tip, movers):
    """Depth-first from the base: each link's pose in the frame of the moving joint
    that carries it (owner -1: the base), every other joint at q = 0. Returns each
    mover's placement in its owner's frame, the bodies' parts (mass, com, inertia about
    the com, in the URDF joint frame), each mover's owner, and the tip's pose."""
    index = {j.name: k for k, j in enumerate(movers)}
    placements, owners = [None] * len(movers), [None] * len(movers)
    parts = [[] for _ in movers]
    tip_pose = None
    stack = [(base, -1, np.eye(4))]
    while stack:
        name, owner, pose = stack.pop()
        if name == tip:
            tip_pose = pose
        inertial = links[name].inertial
        if owner >= 0 and inertial is not None:
            parts[owner].append(_inertial(path, name, inertial, pose))
        for joint in below[name]:
            child_pose = pose @ _origin(joint)
            if joint.name in index:
                k = index[joint.name]
                placements[k], owners[k] = child_pose, owner
                stack.append((joint.child, k, np.eye(4)))
            else:
                stack.append((joint.child, owner, child_pose))
    return placements, parts, owners, tip_pose


def _assemble(path, robot, links, below, base, tip, chain_joints, gravity) -> Chain:
    placements, parts, _, tip_pose = _walk(path, links, below, base, tip, chain_joints)
    return _serial(chain_joints, placements, parts, tip_pose, gravity, base, tip)


def _serial(joints, placements, parts, tip_pose, gravity, base, tip, **extra) -> Chain:
    """The `Chain` of ``joints`` (each placed in the previous one's URDF frame) carrying
    the bodies ``parts``, its tip at ``tip_pose`` in the last joint's URDF frame."""
    axes = [_z_to(_axis(j)) for j in joints]
    masses, coms, inertias = _bodies(parts, axes)
    if not np.any(masses > 0.0):
        raise ValueError(f"no mass on the chain from {base!r} to {tip!r}: every link it moves "
                         f"has zero mass")
    rotations, translations = _placements(placements, axes)
    limits, speed, effort = _limits(joints)
    return Chain(joint_names=tuple(j.name for j in joints),
                 joint_types=tuple(MOVING[j.type] for j in joints),
                 rotations=rotations, translations=translations,
                 masses=masses, coms=coms, inertias=inertias,
                 tip_rotation=axes[-1].T @ tip_pose[:3, :3],
                 tip_translation=axes[-1].T @ tip_pose[:3, 3],
                 gravity=_gravity(gravity), base=base, tip=tip, limits=limits,
                 velocity_limits=speed, effort_limits=effort, **extra)


def _assemble_coupled(path, robot, links, below, base, tip, chain_joints, gravity, laws,
                      coordinates, followers, subtree) -> Chain:
    """The chain with mimic joints: its joints follow ``coordinates`` (the roots of
    their mimic laws), and each joint off it that follows one moves its own body on a
    branch path (`smcarm.model.coupled`)."""
    from smcarm.model.coupled import Coupling, Path

    joints = {j.name: j for j in robot.joints}
    for joint in followers:
        if joint.parent not in subtree:
            root = laws[joint.name][0]
            mimic = next(j.name for j in chain_joints if laws[j.name][0] == root)
            raise ValueError(f"joint {mimic!r} on the chain from {base!r} to {tip!r} moves "
                             f"with {root!r}, and joint {joint.name!r} with it is not below "
                             f"{base!r}: choose a base above {joint.name!r}")
    movers = [*chain_joints, *followers]
    placements, parts, owners, tip_pose = _walk(path, links, below, base, tip, movers)

    def law(indices):
        rows = [laws[movers[k].name] for k in indices]
        return Path(chain=None, coordinate=np.array([coordinates.index(r) for r, _, _ in rows]),
                    multiplier=np.array([a for _, a, _ in rows]),
                    offset=np.array([b for _, _, b in rows]))

    branches = []
    for k in range(len(chain_joints), len(movers)):
        if not sum(m for m, _, _ in parts[k]) > 0.0:
            continue  # a massless body adds nothing to the dynamics
        line = [k]
        while owners[line[-1]] >= 0:
            line.append(owners[line[-1]])
        line.reverse()
        branch = _serial([movers[i] for i in line], [placements[i] for i in line],
                         [parts[i] if i == k else [] for i in line], np.eye(4), gravity,
                         base, movers[k].child)
        branches.append(dataclasses.replace(law(line), chain=branch))
    limits, speed, effort = _coordinate_limits(joints, movers, laws, coordinates)
    n_chain = len(chain_joints)
    coupling = Coupling(names=tuple(coordinates),
                        types=tuple(MOVING[joints[c].type] for c in coordinates),
                        limits=limits, velocity_limits=speed, effort_limits=effort,
                        armature=np.zeros(len(coordinates)), main=law(range(n_chain)),
                        branches=tuple(branches))
    return _serial(chain_joints, placements[:n_chain], parts[:n_chain], tip_pose, gravity,
                   base, tip, coupling=coupling)


def _coordinate_limits(joints, movers, laws, coordinates):
    """Each coordinate's limits: its own joint's, narrowed by every moving joint that
    follows it (the follower's position limits mapped back through q = a q_c + b, its
    speed limit divided by |a|); the effort limit is the coordinate's own joint's."""
    limits, speed, effort = _limits([joints[c] for c in coordinates])
    for joint in movers:
        root, a, b = laws[joint.name]
        if root == joint.name or a == 0.0:
            continue
        c = coordinates.index(root)
        own, v, _ = _limits([joint])
        lo, hi = sorted(((own[0, 0] - b) / a, (own[0, 1] - b) / a))
        limits[c] = max(limits[c, 0], lo), min(limits[c, 1], hi)
        if limits[c, 0] > limits[c, 1]:
            raise ValueError(f"joint {joint.name!r} (q = {a:g} q[{root}] + {b:g}) and its "
                             f"leader's position limits leave {root!r} no position")
        speed[c] = min(speed[c], v[0] / abs(a))
    return limits, speed, effort

def _bodies(parts, axes):
    """Each body's (mass, com, inertia) lumped and turned into its joint frame."""
    n = len(parts)
    masses, coms, inertias = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
    for k in range(n):
        masses[k], com, inertia = lump(parts[k])
        coms[k] = axes[k].T @ com
        inertias[k] = axes[k].T @ inertia @ axes[k]
    return masses, coms, inertias


def _placements(placements, axes):
    """Each joint frame's placement in the previous one's (`smcarm.model.chain`)."""
    n = len(placements)
    rotations, translations = np.zeros((n, 3, 3)), np.zeros((n, 3))
    for k in range(n):
        before = np.eye(3) if k == 0 else axes[k - 1]
        rotations[k] = before.T @ placements[k][:3, :3] @ axes[k]
        translations[k] = before.T @ placements[k][:3, 3]
    return rotations, translations


def _limits(joints):
    """Position (n, 2), velocity and effort (n,) limits of the joints, +-inf where none."""
    n = len(joints)
    limits = np.tile([-np.inf, np.inf], (n, 1))
    for k, joint in enumerate(joints):
        if joint.type != "continuous" and joint.limit is not None:
            for side, value in enumerate((joint.limit.lower, joint.limit.upper)):
                if value is not None:
                    limits[k, side] = float(value)
    # <limit velocity effort>: required by the URDF format on revolute and prismatic
    # joints, optional on continuous ones; 0 or absent means none given
    speed, effort = np.full(n, np.inf), np.full(n, np.inf)
    for k, joint in enumerate(joints):
        if joint.limit is not None:
            for out, value in ((speed, joint.limit.velocity), (effort, joint.limit.effort)):
                if value is not None and float(value) > 0.0:
                    out[k] = float(value)
    return limits, speed, effort


def _inertial(path, link: str, inertial, pose: np.ndarray):
    """(mass, com, inertia about the com) of one link's <inertial> in the owner's frame;
    an InertiaWarning for moments no rigid body has."""
    mass = float(inertial.mass or 0.0)
    if not np.isfinite(mass) or mass < 0.0:
        raise ValueError(f"link {link!r} mass must be a finite number >= 0, got {inertial.mass!r}")
    inertia = np.zeros((3, 3)) if inertial.inertia is None else np.array(inertial.inertia, dtype=float)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise ValueError(f"link {link!r} inertia must be 6 finite numbers, got {inertia.tolist()}")
    check_inertia(f"link {link!r} inertia", inertia)
    check_triangle(f"{path}: link {link!r}", inertia)
    frame = pose @ _origin(inertial)
    rotation = frame[:3, :3]
    return mass, frame[:3, 3], rotation @ inertia @ rotation.T


def _gravity(gravity) -> np.ndarray:
    if np.ndim(gravity) == 0:
        try:
            g = float(gravity)
        except (TypeError, ValueError):
            g = float("nan")
        if not np.isfinite(g) or g < 0.0:
            raise ValueError(f"gravity must be a finite number >= 0 (along -z) or a 3-vector, "
                             f"got {gravity!r}")
        return np.array([0.0, 0.0, -g])
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gravity must be a finite number >= 0 (along -z) or a 3-vector, got {gravity!r}")
    return g
