"""What every controller shares: its own arm model, torque limits, packing,
and the contract its compiled kernel keeps.

A controller is a frozen dataclass of gains; every per-joint gain is one number
for every joint or a sequence of n. For the compiled simulator it packs into one
float vector ``cp``, laid out by `layout`::

    cp[N_AT]              n, the number of joints
    cp[MODEL_AT], cp[LIMITS_AT], cp[GAINS_AT]
                          where the model, the torque limits and the gains start
    cp[LAW_AT]            a plugin law's machine-code address (`smcarm.control.law`;
                          0 for a built-in controller)
    cp[SCHEDULE_AT], cp[SEGMENT_AT]
                          where the model's schedule starts (0: none) and which of
                          its packs the model holds (`refresh_model`)
    cp[model:limits]      the controller's model of the arm (`smcarm.Arm.pack`), which
                          may differ from the plant's -- that is how parameter
                          mismatch is studied
    cp[limits:limits+n]   per-joint torque limits (inf: none)
    cp[schedule:gains]    with payloads the controller is told of, its model with each
                          payload and without (a schedule of packs,
                          `smcarm.model.arm_dynamics`); the dispatch copies the one in
                          force into cp[model:limits] before each step
    cp[gains:]            the controller's own gains, in the order its class declares
                          them (`smcarm.control.gains.gain`; `Controller._gains`)

Kernel contract (one module per built-in controller, dispatched in
`smcarm.control.dispatch`; a controller written outside the package sets ``law`` to
its step, compiled by `smcarm.control.law`)::

    step(cp, t, q, dq, ref, z, dz, u, w)

reads the measured joint vectors ``q``, ``dq`` (n), the reference ``ref`` (q_d, dq_d,
ddq_d: 3n) and the controller state ``z`` (`state_size(n)` entries); writes the
torque before saturation to ``u[0:n]``, the friction estimate F̂ to ``u[n:2n]`` and
the sliding variable s to ``u[2n:3n]`` (zeros where a controller has none), and
the derivative of ``z`` to ``dz``; ``w`` is scratch of `work_size(n)` entries.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from smcarm import _checks as v
from smcarm._jit import kernel
from smcarm._packing import index, starts
from smcarm.control import gains as declared
from smcarm.control.gains import Gain
from smcarm.model import arm_dynamics
from smcarm.model.arm import Arm

#: The head of a controller's pack, in order: joint count, where the model, the torque
#: limits and the gains start, a plugin law's address, where the model's schedule
#: starts (0: none; a payload the controller is told of) and which of its packs the
#: model holds now. `Controller.pack` writes it by these names.
HEAD_FIELDS = ("n", "model", "limits", "gains", "law", "schedule", "segment")
HEAD = len(HEAD_FIELDS)
N_AT, MODEL_AT, LIMITS_AT, GAINS_AT, LAW_AT, SCHEDULE_AT, SEGMENT_AT = range(HEAD)
UNITS = ("torque", "acceleration")
#: The controller code of every plugin law: the dispatch calls ``cp[LAW_AT]``.
PLUGIN_CODE = 1000


def work_size(n: int) -> int:
    """Scratch entries a controller kernel needs: four joint vectors, an (n, n)
    matrix's worth, and the arm's own scratch."""
    return 4 * n + n * n + arm_dynamics.work_size(n)


@kernel(inline="always")
def model_of(cp):
    """The controller's packed arm model, a view of ``cp``."""
    return cp[int(cp[MODEL_AT]):int(cp[LIMITS_AT])]


@kernel(inline="always")
def refresh_model(cp, t):
    """With a scheduled model (`Controller.pack` with ``schedule``), put the model in
    force at time t in the model's place (`model_of`), where every law and the EKF
    read it: a copy when its segment changes, one comparison otherwise."""
    at = int(cp[SCHEDULE_AT])
    if at == 0:
        return
    schedule = cp[at:int(cp[GAINS_AT])]
    i = arm_dynamics.segment_at(schedule, t)
    if i == cp[SEGMENT_AT]:
        return
    start = at + arm_dynamics.segment_start(schedule, i)
    m0 = int(cp[MODEL_AT])
    for x in range(int(cp[LIMITS_AT]) - m0):
        cp[m0 + x] = cp[start + x]
    cp[SEGMENT_AT] = i


@kernel(inline="always")
def gains_at(cp):
    return int(cp[GAINS_AT])


#: One compile of a plugin law at a time (`Controller.compiled_law`).
_LAW_LOCK = threading.Lock()

@dataclass(frozen=True, kw_only=True)
class Controller:
    """Base of all controllers; subclasses add their gains as fields.

    Parameters
    ----------
    model : Arm or None
        The controller's model of the arm; None uses the plant's own parameters.
        It must have as many joints as the plant.
    torque_limit : float, sequence of float, or None
        Symmetric per-joint saturation of the applied torque, N·m, > 0.
    """

    #: the registry name, as a scenario's ``type = "..."`` writes it
    name: ClassVar[str]
    #: the display name in tables, legends and reports (default: ``name`` upper-cased)
    label: ClassVar[str] = ""
    #: a matplotlib colour for its lines (default: one not taken by another controller)
    colour: ClassVar[str | None] = None
    #: the compiled dispatch's branch (built-ins); plugins get `PLUGIN_CODE`
    code: ClassVar[int]
    #: a step written outside the package (`step(cp, t, q, dq, ref, z, dz, u, w)`, plain
    #: Python in numba's subset); compiled by `smcarm.control.law` when the class is
    #: made, then called by the compiled loop through its address
    law: ClassVar[object] = None
    presets: ClassVar[dict[str, dict]] = {}
    #: a sliding-mode law: its ``s`` is a sliding variable, and reports show its reaching
    #: and phase portrait (`smcarm.lyapunov`)
    sliding: ClassVar[bool] = False
    #: the internal state's blocks, in order, as (name, entries per joint): ("z", 1)
    #: is z1 … zn, ("theta", 5) is theta1_1 … theta1_5, theta2_1 …; `state_size` and
    #: `state_labels` come from it (a class whose blocks depend on its fields
    #: overrides `state_blocks`)
    states: ClassVar[tuple[tuple[str, int], ...]] = ()
    #: the declared gains, in packing order (`gains`)
    _declared: ClassVar[tuple[Gain, ...]] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls._declared = declared.declare(cls, cls._declared)
        if cls._declared and "inertia_gains" not in cls.__dict__:
            cls.inertia_gains = {g.name: g.inertia for g in cls._declared if g.inertia}
        if not cls.__dict__.get("label") and "name" in cls.__dict__:
            cls.label = cls.name.upper()
        law = cls.__dict__.get("law")
        if law is not None:  # compiled on first use (`compiled_law`): importing costs nothing
            cls.law = staticmethod(getattr(law, "__func__", law))
            cls.code = PLUGIN_CODE
            cls._compiled = None

    @classmethod
    def gains(cls) -> tuple[Gain, ...]:
        """The class's declared gains (`smcarm.control.gains.gain`), in packing order;
        empty for a class that packs its own fields (`_gains`)."""
        return cls._declared

    @classmethod
    def offsets(cls, *names: str) -> tuple[tuple[int, int], ...]:
        """Where gains ``names`` start in the packed gains, each ``(a, b)``: the index
        ``a n + b`` after `gains_at` (`smcarm.control.gains.offset` in a step);
        ``"end"``: where a block packed after the declared gains starts."""
        where = declared.layout(cls._declared)
        for name in names:
            if name not in where:
                raise ValueError(f"{cls.__qualname__} packs no gain {name!r}; it packs "
                                 f"{', '.join(where)}")
        return tuple(where[name] for name in names)

    @classmethod
    def compiled_law(cls):
        """``law`` compiled to the kernel contract (`smcarm.control.law.compile_law`),
        once per class; `smcarm.control.law.LawError` if it does not compile."""
        if cls.law is None:
            raise TypeError(f"{cls.__qualname__} has no law: it is a built-in branch of the dispatch")
        compiled = cls.__dict__.get("_compiled")
        if compiled is None:
            # under a lock: runs share a process's threads, and a pack holds only the
            # machine-code address, so a second compile replacing the first would free
            # code that another thread's loop is calling
            with _LAW_LOCK:
                compiled = cls.__dict__.get("_compiled")
                if compiled is None:
                    from smcarm.control.law import compile_law
                    compiled = compile_law(cls.law, f"{cls.__qualname__}.law")
                    cls._compiled = compiled
        return compiled

    #: gains whose unit is a torque in ``units = "torque"``: field → +1 (multiplied by
    #: the joint's model inertia in ``units = "acceleration"``) or −1 (divided by it);
    #: made from the declared gains' ``inertia``
    inertia_gains: ClassVar[dict[str, int]] = {}

    model: Arm | None = None
    torque_limit: float | tuple[float, ...] | None = v.per_joint_field(None)
    #: "torque": the gains as the thesis gives them (N·m, ...); "acceleration": the
    #: gains of `inertia_gains` per unit of the joint's inertia (rad/s², ...), mapped to
    #: torque by the diagonal of the controller's model inertia M̂(pose) -- the same
    #: numbers then mean the same on any arm (`in_torque_units`)
    units: str = "torque"
    #: the pose (rad or m, n) whose M̂ maps acceleration-unit gains; None: q = 0 (a
    #: scenario gives its [initial] pose)
    pose: float | tuple[float, ...] | None = v.per_joint_field(None)

    def __post_init__(self):
        if self.model is not None and not isinstance(self.model, Arm):
            raise ValueError(f"model must be an smcarm.Arm or None, got {type(self.model).__name__}")
        v.choice("units", self.units, UNITS)
        if self.units == "acceleration" and not self.inertia_gains:
            raise ValueError(f"units: the {self.name} controller has no torque-unit gains to map; "
                             f"leave units = \"torque\"")
        if self.pose is not None:
            object.__setattr__(self, "pose", v.per_joint("pose", self.pose))
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit",
                               v.per_joint("torque_limit", self.torque_limit, v.positive))
        for g in self._declared:
            object.__setattr__(self, g.name, g.validate(getattr(self, g.name)))

    @classmethod
    def preset(cls, name: str, **overrides) -> "Controller":
        """Named gain set (see `presets`); keyword arguments override fields."""
        v.choice(f"{cls.name} preset", name, tuple(cls.presets))
        return cls(**{**cls.presets[name], **overrides})

    def with_model(self, model: Arm) -> "Controller":
        return replace(self, model=model)

    @classmethod
    def suggested_gains(cls, *, bandwidth: float = 10.0, disturbance: float | None = None) -> dict:
        """Gains in acceleration units for a closed-loop ``bandwidth`` ω (rad/s) against a
        disturbance bound L (rad/s², default 0.1 ω²): the class's rule (`gains = "auto"`,
        `smcarm.suggest_gains`). A class without a rule raises ValueError."""
        raise ValueError(f"the {cls.name} controller has no rule for gains = \"auto\"; give its "
                         f"gains")

    @staticmethod
    def _rule_inputs(bandwidth, disturbance) -> tuple[float, float]:
        omega = v.positive("bandwidth", bandwidth)
        bound = 0.1 * omega ** 2 if disturbance is None else v.positive("disturbance",
                                                                          disturbance)
        return omega, bound

    def inertia_scale(self, plant: Arm) -> np.ndarray:
        """m_j = M̂_jj(pose), the diagonal of the controller's model inertia (its own model,
        else ``plant``) at `pose`: what maps an acceleration-unit gain to torque."""
        model = self.model if self.model is not None else plant
        n = model.n_joints
        q = np.zeros(n) if self.pose is None else np.asarray(v.broadcast("pose", self.pose, n))
        return np.diag(model.mass_matrix(q)).copy()

    def in_torque_units(self, plant: Arm) -> "Controller":
        """This controller with its gains in torque units (itself if they are): each gain
        of `inertia_gains` multiplied (or, for an adaptation rate's inverse, divided) by
        `inertia_scale`, per joint. What the simulator, `DiscreteController` and the
        MuJoCo plant run."""
        if self.units == "torque":
            return self
        m = self.inertia_scale(plant)
        n = m.size
        scaled = {}
        for name, power in self.inertia_gains.items():
            if getattr(self, name) is None:  # an optional gain not given
                continue
            value = np.asarray(v.broadcast(name, getattr(self, name), n), dtype=float)
            scaled[name] = tuple((value * m if power > 0 else value / m).tolist())
        return replace(self, units="torque", pose=None, **scaled)

    def state_blocks(self) -> tuple[tuple[str, int], ...]:
        """The internal state's blocks (`states`)."""
        return self.states

    def state_size(self, n: int) -> int:
        """Entries of the internal state for an n-joint arm (`state_blocks`)."""
        return sum(per_joint * n for _, per_joint in self.state_blocks())

    def state_slices(self, n: int) -> dict[str, slice]:
        """Where each block of the internal state lives, for an n-joint arm: a block
        of k entries per joint holds joint j's at k j … k j + k − 1 of its slice."""
        where = starts(self.state_blocks())
        return {name: slice(index(where[name], n), index(where[name], n) + k * n)
                for name, k in self.state_blocks()}

    def state_labels(self, n: int) -> list[str]:
        """One name per entry of the internal state (`state_blocks`): the block's name
        and the joint (1-based), then the entry within the joint where it has several."""
        return [f"{name}{j + 1}" if per_joint == 1 else f"{name}{j + 1}_{k + 1}"
                for name, per_joint in self.state_blocks()
                for j in range(n) for k in range(per_joint)]

    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros(self.state_size(n))

    def initial_state_at(self, n: int, q0: np.ndarray, dq0: np.ndarray) -> np.ndarray:
        """The state at the start of a run whose arm starts at ``q0``, ``dq0`` (shape
        (n,) each): what the simulator and `smcarm.DiscreteController` use. A law whose
        state depends on where the arm starts overrides it (integral sliding mode: its
        integral starts at −σ0(x(0)), so that s(0) = 0); default `initial_state`."""
        return self.initial_state(n)

    def _gains(self, n: int) -> list[float]:
        """The packed gains: the declared ones in order (a per-joint gain as n numbers);
        a class that packs a block after them extends this list."""
        out = []
        for g in self._declared:
            if g.packed:
                value = getattr(self, g.name)
                out.extend(self._joint(g.name, n) if g.per_joint else (float(value),))
        return out

    def _joint(self, name: str, n: int) -> tuple[float, ...]:
        """Per-joint gain ``name`` as n numbers (its length checked against the arm)."""
        return v.broadcast(name, getattr(self, name), n)

    def pack(self, plant: Arm, *, law: bool = True, schedule=None) -> np.ndarray:
        """Packed parameters ``cp`` for the compiled kernels; ``plant`` if no own model.
        ``law=False`` leaves a plugin law's address 0 (a check of the gains' packing that
        compiles nothing, as the scenario schema makes). ``schedule``: payload events
        the controller is told of (a `smcarm.task.payload.PayloadSchedule`): its model
        carries each payload from its pick to its place (`refresh_model`)."""
        model = self.model if self.model is not None else plant
        n = plant.n_joints
        if model.n_joints != n:
            raise ValueError(f"the {self.name} controller's model has {model.n_joints} joints, "
                             f"the plant {n}: a controller's model must be an arm of the same "
                             f"joint count")
        mp = model.pack()
        limits = (self._joint("torque_limit", n) if self.torque_limit is not None
                  else (math.inf,) * n)
        gains = self._gains(n)
        timed = () if schedule is None or not schedule.events else schedule.pack(model)
        m0 = HEAD
        l0 = m0 + mp.size
        s0 = l0 + n if len(timed) else 0
        g0 = l0 + n + len(timed)
        address = 0.0
        if self.code == PLUGIN_CODE and law:
            from smcarm.control.law import law_address
            address = float(law_address(type(self).compiled_law()))  # < 2**47: exact
        # the model before the first event is schedule segment 0, model.pack() itself
        head = dict(n=n, model=m0, limits=l0, gains=g0, law=address, schedule=s0, segment=0)
        return np.array([*(head[f] for f in HEAD_FIELDS), *mp, *limits, *timed, *gains],
                        dtype=float)
