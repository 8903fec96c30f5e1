"""Obstacles in the arm's base frame, the arm's clearance from them, and paths around them.

Obstacles are the shapes of `smcarm.task.geometry` -- `Box`, `Sphere`, `Cylinder` --
posed in the base frame (SI units); `obstacle_from_table` reads one from a scenario
table. The arm's shapes are `smcarm.task.geometry.arm_geometry`'s.

Clearance (`clearance`)
-----------------------
The clearance at a configuration is the least signed distance between any arm shape
and any obstacle, by `smcarm.task.distance` (distance <= 0 is a collision; negative:
the depth of the arm's deepest ball in the obstacle): a function of the poses alone,
the same to the bit whatever else the process computed -- coal's distances are not.
A pair with no sphere or capsule on either side (a URDF box or cylinder against a
box or cylinder) is coal's (`coal.ComputeDistance`, EPA depth inside), and not
history-independent. The shapes are packed once; per sample only their poses change.
A pair is computed only if it can give the minimum: with g the distance from the arm
shape's centre to the obstacle (all samples at once), its clearance lies in
[g - bounding radius, max(g - inscribed radius, 0)], and a pair whose lower end is
above another pair's upper end is skipped.

Coarse grid and refinement. Along the samples q_0 ... q_{S-1}, no point of arm
shape s moves farther from one sample to the next than

    u_is = sum_j  r_js |q_{i+1,j} - q_{i,j}|

(the joints' straight line between the samples), where r_js bounds the distance of
the shape's points from joint j's origin, hence from its axis: the lengths |p_l| of
the placements from joint j to the shape's body, plus the shape's offset and
bounding radius in that body (for a prismatic joint l in between, its largest |q_l|
of the run is added; for prismatic j, r_js = 1). A shape's clearance d_s changes no
faster than its points move, so with c_is = u_0s + ... + u_(i-1)s, a sample m between
grid samples a < m < b has

    d_m >= L_m = min_s max(d_as - (c_ms - c_as), d_bs - (c_bs - c_ms))
               >= min(d_a, d_b) - max_s (c_bs - c_as) / 2,

with d_as exact where computed and the culling's lower end where it was not.
What the grid can miss is thus at most half of any shape point's travel over one
grid interval -- the largest point speed times half the interval
(`Clearance.grid_bound`). The grid is every ``stride``-th sample and the last; every
other sample with L_m <= max(margin, least grid clearance - tolerance) is then
evaluated too. So every sample closer than ``margin`` is evaluated -- with margin 0
every collision, and so the first, is found exactly -- and the reported minimum is
within ``tolerance`` of the least clearance over all samples (tolerance 0: exact,
as if every sample were evaluated; the default, inf, leaves it within the grid
bound). `Clearance.lower` holds L_m at every sample (the exact clearance where
evaluated): the clearance is at least ``lower.min()`` everywhere.

Paths (`check_path`, `clear_via_points`)
----------------------------------------
`check_path` evaluates sampled joint segments and names the first one that comes
within ``margin`` of an obstacle. `clear_via_points` replaces each such segment
A -> B by A -> V -> B: V is the inverse kinematics of the tool pose whose position is
the midpoint of A's and B's tool positions raised along the base +z (+y for a
planar arm, whose plane is x-y) by h = step, 2 step, ... up to ``max_height``, and whose orientation is halfway (slerp) between
A's and B's, seeded at the joint midpoint and then at the previous height's V; the
first h whose two segments clear by ``margin`` wins. A segment no height clears is
an error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from smcarm import _checks as v
from smcarm.task import distance
from smcarm.task.geometry import Box, Capsule, Cylinder, Sphere, arm_geometry, as_samples

__all__ = ["Box", "Sphere", "Cylinder", "OBSTACLES", "obstacle_from_table", "Clearance",
           "clearance", "PathCheck", "check_path", "ViaPoints", "clear_via_points",
           "linear_joint_path"]

#: Obstacle shapes by the name a scenario table gives in ``shape``.
OBSTACLES = {"box": Box, "sphere": Sphere, "cylinder": Cylinder}
_KEYS = {"box": ("size", "position", "rpy", "name"),
         "sphere": ("radius", "position", "name"),
         "cylinder": ("radius", "length", "position", "rpy", "name")}
_REQUIRED = {"box": ("size",), "sphere": ("radius",), "cylinder": ("radius", "length")}
#: Default accuracy asked of the reported minimum clearance, m: none beyond the grid's.
TOLERANCE = np.inf


def obstacle_from_table(index: int, table) -> Box | Sphere | Cylinder:
    """Obstacle ``obstacles[index]`` of a scenario from its table: ``shape`` = "box",
    "sphere" or "cylinder" and that shape's fields (position defaults to the origin,
    rpy to zero, name to ``obstacles[index]``). Errors name the field."""
    where = f"obstacles[{index}]"
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table with shape = 'box', 'sphere' or 'cylinder', "
                         f"got {table!r}")
    shape = table.get("shape")
    if shape not in OBSTACLES:
        raise ValueError(f"{where}.shape must be one of {', '.join(map(repr, OBSTACLES))}, "
                         f"got {shape!r}")
    allowed = ("shape", *_KEYS[shape])
    for key in table:
        if key not in allowed:
            raise ValueError(f"{where}: unknown key {key!r} for a {shape}; allowed: "
                             f"{', '.join(allowed)}")
    for key in _REQUIRED[shape]:
        if key not in table:
            raise ValueError(f"{where}.{key} is missing (a {shape} needs "
                             f"{' and '.join(_REQUIRED[shape])})")
    fields = {key: value for key, value in table.items() if key != "shape"}
    fields.setdefault("name", where)
    try:
        return OBSTACLES[shape](**fields)
    except ValueError as e:
        raise ValueError(f"{where}.{e}") from None


def _obstacles(obstacles) -> tuple:
    if isinstance(obstacles, (Box, Sphere, Cylinder, Capsule)):
        obstacles = (obstacles,)
    obstacles = tuple(obstacles)
    for i, o in enumerate(obstacles):
        if not isinstance(o, (Box, Sphere, Cylinder, Capsule)):
            raise ValueError(f"obstacles[{i}] must be a Box, Sphere or Cylinder, got {o!r}")
    return obstacles


# -- clearance ----------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class Clearance:
    """The arm's clearance from the obstacles along S samples (module docstring).

    Attributes
    ----------
    samples : (E,) int array
        The evaluated sample indices, increasing (the grid and its refinement).
    distance : (E,) array, m
        Least signed distance arm - obstacles at those samples (<= 0: collision).
    link, obstacle : (E,) int arrays
        The arm shape (index into `link_names`) and obstacle (into
        `obstacle_names`) giving it.
    lower : (S,) array, m
        A lower bound on the clearance at every sample, exact where evaluated.
    link_names, obstacle_names : tuple of str
    grid_bound : float, m
        The most the grid can miss between two grid samples: min over the interval
        >= min of its two ends - grid_bound.
    stride, margin, tolerance : int, float, float
        As given to `clearance`.
    t : (S,) array or None
        The samples' times, where given.
    """

    samples: np.ndarray
    distance: np.ndarray
    link: np.ndarray
    obstacle: np.ndarray
    lower: np.ndarray
    link_names: tuple[str, ...]
    obstacle_names: tuple[str, ...]
    grid_bound: float
    stride: int
    margin: float
    tolerance: float
    t: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        return self.lower.size

    @property
    def _at_min(self) -> int:
        return int(np.argmin(self.distance))

    @property
    def minimum(self) -> float:
        """The least clearance over all samples, m."""
        return float(self.distance[self._at_min])

    @property
    def index(self) -> int:
        """The sample index of the minimum (the first, on a tie)."""
        return int(self.samples[self._at_min])

    @property
    def time(self) -> float | None:
        """The time of the minimum, s (None without ``t``)."""
        return None if self.t is None else float(self.t[self.index])

    @property
    def closest(self) -> tuple[str, str] | None:
        """(link name, obstacle name) at the minimum; None without obstacles."""
        if not self.obstacle_names:
            return None
        k = self._at_min
        return self.link_names[self.link[k]], self.obstacle_names[self.obstacle[k]]

    @property
    def collision(self) -> bool:
        """True when some sample penetrates or touches an obstacle (distance <= 0)."""
        return self.minimum <= 0.0

    @property
    def first_collision(self) -> int | None:
        """The first sample index with distance <= 0, or None."""
        hit = np.flatnonzero(self.distance <= 0.0)
        return int(self.samples[hit[0]]) if hit.size else None

    def describe(self) -> str:
        """One line: the minimum, where and between what, or the first collision."""
        def when(i):
            return f"sample {i}" + ("" if self.t is None else f" (t = {self.t[i]:.4g} s)")
        first = self.first_collision
        if first is not None:
            k = int(np.searchsorted(self.samples, first))
            return (f"collision at {when(first)}: {self.link_names[self.link[k]]!r} hits "
                    f"{self.obstacle_names[self.obstacle[k]]!r} (depth {-self.distance[k]:.4g} m)")
        if self.closest is None:
            return "no obstacles"
        link, obstacle = self.closest
        return f"clearance {self.minimum:.4g} m at {when(self.index)}: {link!r} to {obstacle!r}"


class _Scene:
    """One arm geometry and one obstacle set, packed once for `smcarm.task.distance`."""

    def __init__(self, geometry, obstacles):
        self.geometry, self.obstacles = geometry, obstacles
        shapes = geometry.shapes
        self.arm = _pack([s.shape for s in shapes])
        self.solids = (*_pack(obstacles), np.array([o.rotation for o in obstacles]).reshape(-1, 3, 3),
                       np.array([o.position for o in obstacles]).reshape(-1, 3))
        # pairs with no sphere or capsule on either side (URDF boxes and cylinders): coal's
        self.by_coal = ((self.arm[0] > distance.CAPSULE)[:, None]
                        & (self.solids[0] > distance.CAPSULE)[None, :])
        self.rho_s = np.array([s.shape.bounding_radius for s in shapes])
        self.in_s = np.array([s.shape.inner_radius for s in shapes])
        self._coal = None

    def evaluate(self, q: np.ndarray):
        """Least distance, its shape and obstacle at each configuration of q (E, n)."""
        R, p = self.geometry.shape_poses(q)
        gap = np.stack([o.gap(p) for o in self.obstacles], axis=-1)
        lower = gap - self.rho_s[:, None]
        upper = np.maximum(gap - self.in_s[:, None], 0.0)
        best = upper.min(axis=(1, 2))
        e, s, o = np.nonzero(lower <= best[:, None, None])
        d = distance.pair_distances(e, s, o, R, p, self.arm, self.solids)
        rest = np.flatnonzero(self.by_coal[s, o])
        if rest.size:
            d[rest] = self._by_coal(R, p, e[rest], s[rest], o[rest])
        order = np.lexsort((d, e))
        first = order[np.r_[True, e[order][1:] != e[order][:-1]]]
        lower[e, s, o] = d  # exact where evaluated: a lower bound per shape and obstacle
        return d[first], s[first], o[first], lower.min(axis=2)

    def _by_coal(self, R, p, e, s, o) -> np.ndarray:
        """coal's signed distance of each pair (arm shape s[k] at sample e[k], obstacle
        o[k]); not independent of what the process computed before (`distance`)."""
        import coal

        if self._coal is None:
            # the functors keep raw pointers to the geometries: hold those here
            shapes = [s.shape.coal() for s in self.geometry.shapes]
            solids = [o.coal() for o in self.obstacles]
            self._coal = (shapes, solids, [[coal.ComputeDistance(a, b) for b in solids] for a in shapes],
                          [coal.Transform3s(o.rotation, np.array(o.position)) for o in self.obstacles])
        calls, tfo = self._coal[2:]
        req, res, tf = coal.DistanceRequest(), coal.DistanceResult(), coal.Transform3s()
        d = np.empty(e.size)
        for k, (ek, sk, ok) in enumerate(zip(e.tolist(), s.tolist(), o.tolist())):
            tf.setRotation(R[ek, sk])
            tf.setTranslation(p[ek, sk])
            res.clear()  # a result keeps the least distance it has seen
            d[k] = calls[sk][ok](tf, tfo[ok], req, res)
        return d


def _pack(shapes) -> tuple[np.ndarray, np.ndarray]:
    """Kind codes (m,) and sizes (m, 3) of shapes, as `smcarm.task.distance` takes them."""
    packed = [shape.packed for shape in shapes]
    return (np.array([k for k, _ in packed], dtype=np.int64),
            np.array([size for _, size in packed], dtype=float).reshape(-1, 3))


def _levers(geometry, q: np.ndarray) -> np.ndarray:
    """r_js of the module docstring, shape (n, m)."""
    chain = geometry.chain
    n, shapes = chain.n_joints, geometry.shapes
    prismatic = np.array([t == "prismatic" for t in chain.joint_types])
    step = np.linalg.norm(chain.translations, axis=1) + np.where(prismatic, np.abs(q).max(axis=0), 0.0)
    r = np.zeros((n, len(shapes)))
    for s, shape in enumerate(shapes):
        k = shape.body
        own = np.linalg.norm(geometry.offsets[s]) + shape.shape.bounding_radius
        for j in range(k + 1):
            r[j, s] = 1.0 if prismatic[j] else own + step[j + 1:k + 1].sum()
    return r


def clearance(arm, obstacles, q, geometry=None, *, stride: int = 10, margin: float = 0.0,
              tolerance: float = TOLERANCE, t=None) -> Clearance:
    """The arm's clearance from ``obstacles`` at every sample of ``q``.

    Parameters
    ----------
    arm : smcarm.Arm
    obstacles : sequence of Box, Sphere, Cylinder
        In the arm's base frame.
    q : (S, n) array
        Joint configurations, in sample order (a trajectory).
    geometry : smcarm.task.geometry.ArmGeometry, optional
        The arm's shapes (default `arm_geometry(arm)`; pass it to reuse it).
    stride : int >= 1
        Grid spacing in samples; 1 evaluates every sample.
    margin : float >= 0, m
        Every sample closer than this is evaluated exactly (with 0: every collision).
    tolerance : float >= 0 or inf, m
        The reported minimum is within this of the least clearance over all samples
        (0: exact, as if every sample were evaluated; inf, the default: within
        `Clearance.grid_bound`, refining for ``margin`` only).
    t : (S,) array, optional
        The samples' times, for `Clearance.time` and `Clearance.describe`.

    Returns
    -------
    Clearance
        Exact at every sample closer than ``margin`` (so every collision is found),
        its minimum within ``tolerance`` or the grid bound (module docstring).
    """
    geometry = arm_geometry(arm) if geometry is None else geometry
    return _clearance(_Scene(geometry, _obstacles(obstacles)), q, stride=stride, margin=margin,
                      tolerance=tolerance, t=t)


def _clearance(scene, q, *, stride: int, margin: float, tolerance: float = TOLERANCE,
               t=None) -> Clearance:
    geometry = scene.geometry
    q = as_samples(q, geometry.chain.n_coordinates)
    stride = v.integer("stride", stride, low=1)
    margin = v.nonnegative("margin", margin)
    if not tolerance >= 0.0:
        raise ValueError(f"tolerance must be a number >= 0 (inf: the grid bound), got {tolerance!r}")
    S = q.shape[0]
    if t is not None:
        t = np.asarray(t, dtype=float)
        if t.shape != (S,):
            raise ValueError(f"t must have shape ({S},) (one time per sample), got {t.shape}")
    names = dict(link_names=geometry.names, t=t, stride=stride, margin=margin,
                 obstacle_names=tuple(o.name or f"obstacles[{i}]"
                                      for i, o in enumerate(scene.obstacles)))
    if not scene.obstacles:
        none = np.full(S, -1)
        return Clearance(samples=np.arange(S), distance=np.full(S, np.inf), link=none,
                         obstacle=none, lower=np.full(S, np.inf), grid_bound=0.0,
                         tolerance=tolerance, **names)

    grid = np.unique(np.r_[np.arange(0, S, stride), S - 1])
    d, s, o, bound = scene.evaluate(q[grid])
    # travel[i, s]: how far shape s's points can have moved from sample 0 to sample i
    # (per joint of the chain: with mimic joints, each moves on a line as the arm's do)
    joints = geometry.chain.positions(q)
    travel = np.zeros((S, len(geometry.shapes)))
    travel[1:] = np.cumsum(np.abs(np.diff(joints, axis=0)) @ _levers(geometry, joints), axis=0)
    a = np.searchsorted(grid, np.arange(S), side="right") - 1
    b = np.minimum(a + 1, grid.size - 1)
    lower = np.maximum(bound[a] - (travel - travel[grid[a]]),
                       bound[b] - (travel[grid[b]] - travel)).min(axis=1)
    lower[grid] = d
    refine = np.flatnonzero(lower <= max(margin, d.min() - tolerance))
    refine = np.setdiff1d(refine, grid, assume_unique=True)
    samples, dist, link, obstacle = grid, d, s, o
    if refine.size:
        dr, sr, orr, _ = scene.evaluate(q[refine])
        lower[refine] = dr
        samples = np.r_[grid, refine]
        order = np.argsort(samples, kind="stable")
        samples, dist = samples[order], np.r_[d, dr][order]
        link, obstacle = np.r_[s, sr][order], np.r_[o, orr][order]
    half = 0.5 * (travel[grid[1:]] - travel[grid[:-1]]).max() if grid.size > 1 else 0.0
    return Clearance(samples=samples, distance=dist, link=link, obstacle=obstacle, lower=lower,
                     grid_bound=float(half), tolerance=tolerance, **names)


# -- paths ------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class PathCheck:
    """The clearance of each segment of a path, and the first one that is blocked.

    Attributes
    ----------
    names : tuple of str
        The segments, in path order.
    clearances : tuple of Clearance
        One per segment.
    margin : float, m
        A segment is blocked when its clearance is <= margin.
    """

    names: tuple[str, ...]
    clearances: tuple[Clearance, ...]
    margin: float

    @property
    def blocked(self) -> int | None:
        """Index of the first blocked segment, or None when the path is clear."""
        return next((i for i, c in enumerate(self.clearances) if c.minimum <= self.margin), None)

    @property
    def ok(self) -> bool:
        return self.blocked is None

    def describe(self) -> str:
        i = self.blocked
        if i is None:
            low = min(c.minimum for c in self.clearances)
            return f"path clear: least clearance {low:.4g} m (margin {self.margin:g} m)"
        return f"segment {self.names[i]!r} blocked: {self.clearances[i].describe()}"


def check_path(arm, obstacles, segments, *, margin: float = 0.0, geometry=None,
               stride: int = 10) -> PathCheck:
    """The clearance of a planned joint path, segment by segment.

    Parameters
    ----------
    segments : sequence of (str, (S_k, n) array)
        Each segment's name and joint samples (a trajectory maker's output, e.g.
        `linear_joint_path`).
    margin : float >= 0, m
        Clearance at or below which a segment counts as blocked.

    `PathCheck.blocked` names the first blocked segment.
    """
    geometry = arm_geometry(arm) if geometry is None else geometry
    return _check(_Scene(geometry, _obstacles(obstacles)), segments, margin, stride)


def _check(scene, segments, margin, stride) -> PathCheck:
    names, out = [], []
    for k, item in enumerate(segments):
        try:
            name, q = item
        except (TypeError, ValueError):
            raise ValueError(f"segments[{k}] must be a (name, q_samples) pair, got {item!r}") from None
        names.append(str(name))
        out.append(_clearance(scene, q, stride=stride, margin=margin))
    if not out:
        raise ValueError("segments must hold at least one (name, q_samples) pair")
    return PathCheck(names=tuple(names), clearances=tuple(out), margin=margin)


def linear_joint_path(qa, qb, *, max_step: float = 0.01) -> np.ndarray:
    """Joint samples from ``qa`` to ``qb`` on a straight line in joint space, no joint
    moving more than ``max_step`` (rad or m) between samples; shape (S, n), S >= 2."""
    qa, qb = np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)
    v.positive("max_step", max_step)
    count = max(int(np.ceil(np.abs(qb - qa).max() / max_step)), 1) + 1
    return qa + np.linspace(0.0, 1.0, count)[:, None] * (qb - qa)


@dataclass(frozen=True, kw_only=True, eq=False)
class ViaPoints:
    """Joint waypoints with via points inserted (`clear_via_points`).

    Attributes
    ----------
    waypoints : (W, n) array
        The given waypoints with each inserted via point between its two ends.
    inserted : tuple of int
        Row indices of the via points in ``waypoints``.
    heights : tuple of float, m
        The rise above the tool midpoint of each via point.
    check : PathCheck
        The clearance of the new path's segments.
    """

    waypoints: np.ndarray
    inserted: tuple[int, ...]
    heights: tuple[float, ...]
    check: PathCheck


def clear_via_points(arm, obstacles, waypoints, *, trajectory=linear_joint_path,
                     margin: float = 0.02, step: float = 0.05, max_height: float = 0.5,
                     geometry=None, stride: int = 10) -> ViaPoints:
    """Insert a via point into each segment of a joint path that an obstacle blocks.

    Parameters
    ----------
    arm : smcarm.Arm
    obstacles : sequence of Box, Sphere, Cylinder
    waypoints : (W, n) array
        Joint waypoints, W >= 2; segment i runs from row i to row i+1.
    trajectory : callable (qa, qb) -> (S, n) array
        The trajectory maker checked between waypoints (default: a straight line in
        joint space).
    margin : float >= 0, m
        Clearance a segment must exceed.
    step, max_height : float > 0, m
        Rise of the via point per try, and the most it rises.

    Raises
    ------
    ValueError
        A segment that no via point up to ``max_height`` clears (the module docstring
        gives the method), or a blocked first or last waypoint.
    """
    geometry = arm_geometry(arm) if geometry is None else geometry
    scene = _Scene(geometry, _obstacles(obstacles))
    margin = v.nonnegative("margin", margin)
    step, max_height = v.positive("step", step), v.positive("max_height", max_height)
    W = np.asarray(waypoints, dtype=float)
    if W.ndim != 2 or W.shape[0] < 2 or W.shape[1] != arm.n_joints:
        raise ValueError(f"waypoints must have shape (W, {arm.n_joints}) with W >= 2, "
                         f"got shape {W.shape}")
    rows, inserted, heights = [W[0]], [], []
    for i in range(W.shape[0] - 1):
        qa, qb = W[i], W[i + 1]
        if _check(scene, [("", trajectory(qa, qb))], margin, stride).ok:
            rows.append(qb)
            continue
        via, h = _raise_via(arm, scene, trajectory, qa, qb, margin, step, max_height, stride, i)
        inserted.append(len(rows))
        heights.append(h)
        rows += [via, qb]
    path = np.array(rows)
    segments = [(f"{k}->{k + 1}", trajectory(path[k], path[k + 1])) for k in range(len(rows) - 1)]
    return ViaPoints(waypoints=path, inserted=tuple(inserted), heights=tuple(heights),
                     check=_check(scene, segments, margin, stride))


def _raise_via(arm, scene, trajectory, qa, qb, margin, step, max_height, stride, i):
    from scipy.spatial.transform import Rotation, Slerp

    Ta, Tb = arm.forward_kinematics(qa), arm.forward_kinematics(qb)
    mid = 0.5 * (Ta[:3, 3] + Tb[:3, 3])
    turn = Slerp([0.0, 1.0], Rotation.from_matrix([Ta[:3, :3], Tb[:3, :3]]))([0.5])
    target = np.eye(4)
    target[:3, :3] = turn.as_matrix()[0]
    seed = 0.5 * (qa + qb)
    up = np.array([0.0, 1.0, 0.0] if arm.is_planar else [0.0, 0.0, 1.0])
    heights, unreachable = int(np.floor(max_height / step + 1e-9)), 0
    for k in range(1, heights + 1):
        h = k * step
        target[:3, 3] = mid + h * up
        try:
            via = (arm.inverse_kinematics(target[:2, 3]) if arm.is_two_link_planar
                   else arm.inverse_kinematics(target, q0=seed))
        except ValueError:
            unreachable += 1
            continue
        seed = via
        check = _check(scene, [("", trajectory(qa, via)), ("", trajectory(via, qb))], margin, stride)
        if check.ok:
            return via, h
    low = _check(scene, [("", trajectory(qa, qb))], margin, stride).clearances[0]
    raise ValueError(f"segment {i} -> {i + 1}: no via point up to max_height {max_height:g} m "
                     f"above the tool midpoint clears it by margin {margin:g} m "
                     f"({low.describe()}; {unreachable} of {heights} via poses out of reach "
                     f"of the inverse kinematics); raise max_height or move the waypoints")
