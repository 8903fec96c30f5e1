"""A controller's gains, declared once on its class (`gain`).

Each gain is one line of the class body::

    K = gain(20.0, "N·m", "switching gain", check="nonnegative", inertia=1,
             acceleration_unit="rad/s²")

and from that line come the dataclass field, its check when the controller is made
(a one-line ``ValueError`` naming the field), its place in the packed gains ``cp``
(declaration order: a per-joint gain takes n entries, a scalar one), the offsets the
compiled step reads it at (`Controller.offsets` and `offset`), its mapping between
torque and acceleration units (``inertia``), tune's default search space, and the
gains table of the docs (`smcarm.control.gains_table`).

The packed offset of a gain is ``a n + b`` for an n-joint arm: ``a`` the per-joint
gains packed before it, ``b`` the scalar ones. `Controller.offsets` gives the pairs
``(a, b)`` as module-level constants, and the compiled `offset` turns a pair into the
index (numba folds the constants: no arithmetic is counted by hand in a kernel).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from smcarm import _checks as v
from smcarm._packing import joint_at, starts

#: The checks a gain may name, and how the docs state them.
CHECKS = {"finite": (v.finite, "finite"), "positive": (v.positive, "> 0"),
          "nonnegative": (v.nonnegative, "≥ 0"), "boolean": (None, "true or false")}
_BY_FUNCTION = {v.finite: "finite", v.positive: "positive", v.nonnegative: "nonnegative"}


@dataclass(frozen=True)
class Gain:
    """One declared gain (made by `gain`; its ``name`` is filled in by the class)."""

    default: object
    unit: str = ""
    doc: str = ""
    check: object = "finite"
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    constraint: str = ""
    per_joint: bool = True
    inertia: int = 0
    acceleration_unit: str = ""
    packed: bool = True
    optional: bool = False
    tune: bool | None = None
    exceeds: str | None = None
    name: str = ""

    @property
    def tunable(self) -> bool:
        """Whether tune's default space searches it: per-joint numbers unless declared."""
        return self.per_joint and self.check != "boolean" if self.tune is None else self.tune

    @property
    def annotation(self) -> str:
        """The field's type, as the scenario schema reads it."""
        kind = ("bool" if self.check == "boolean" else
                "float | tuple[float, ...]" if self.per_joint else "float")
        return kind + (" | None" if self.optional else "")

    def validate(self, value):
        """``value`` checked (and normalised: a float, or a tuple of n floats)."""
        if self.optional and value is None:
            return None
        if self.check == "boolean":
            if not isinstance(value, bool):
                raise ValueError(f"{self.name} must be true or false, got {value!r}")
            return value
        check = self._check_function()
        if self.per_joint:
            return v.per_joint(self.name, value, check)
        return check(self.name, value)

    def _check_function(self):
        if callable(self.check):
            return self.check
        if self.low is not None or self.high is not None:
            def ranged(name, x):
                return v.finite(name, x, low=self.low, high=self.high, low_open=self.low_open,
                                high_open=self.high_open)
            return ranged
        return CHECKS[self.check][0]

    def describe_constraint(self) -> str:
        """The allowed values, as the docs table states them."""
        if self.constraint:
            return self.constraint
        if self.low is not None or self.high is not None:
            parts = []
            if self.low is not None:
                parts.append(f"{'>' if self.low_open else '≥'} {v.number(self.low)}")
            if self.high is not None:
                parts.append(f"{'<' if self.high_open else '≤'} {v.number(self.high)}")
            text = " and ".join(parts)
        elif callable(self.check):
            text = "see the class"
        else:
            text = CHECKS[self.check][1]
        if self.exceeds:
            text += f", > `{self.exceeds}`"
        return text + (", or absent" if self.optional else "")

    def field(self) -> dataclasses.Field:
        return dataclasses.field(default=self.default,
                                 metadata={"per_joint": self.per_joint, "gain": self})


def gain(default, unit: str = "", doc: str = "", *, check="finite", low=None, high=None,
         low_open: bool = False, high_open: bool = False, constraint: str = "",
         per_joint: bool = True, inertia: int = 0, acceleration_unit: str = "",
         packed: bool = True, optional: bool = False, tune: bool | None = None,
         exceeds: str | None = None) -> Gain:
    """Declare a gain in a controller's class body: ``NAME = gain(...)``.

    Parameters
    ----------
    default : float, sequence of float, bool, or None
        Its default (a per-joint gain: one number for every joint, or one per joint).
    unit : str
        Its unit in torque units (``units = "torque"``), e.g. ``"N·m"``; "" if none.
    doc : str
        One line saying what it is (the docs table's "meaning").
    check : "finite", "positive", "nonnegative", "boolean", or a function
        How it is checked: ``check(name, value) -> value`` raising a one-line
        ``ValueError`` (`smcarm.control.api.positive`, ...; a function of your own
        with ``constraint`` saying what it allows). ``low``/``high`` (with
        ``low_open``/``high_open``) give a finite range instead.
    per_joint : bool
        One number per joint (default) or a single number.
    inertia : int
        +1 if, in ``units = "acceleration"``, it is multiplied by the joint's model
        inertia to give its torque-unit value; −1 if divided by it; 0 if neither.
    acceleration_unit : str
        Its unit in acceleration units (with ``inertia``).
    packed : bool
        Whether the step reads it from ``cp`` (False: read by Python only, e.g. an
        initial state or a bound the checks use).
    optional : bool
        Whether None (not given) is allowed.
    tune : bool or None
        Whether tune's default space searches it (None: per-joint numbers do).
    exceeds : str or None
        The gain it must exceed where that one is given (tune's search starts above it).
    """
    if isinstance(default, list):
        default = tuple(default)
    if check not in CHECKS and not callable(check):
        raise ValueError(f"check must be one of {', '.join(map(repr, CHECKS))} or a function, "
                         f"got {check!r}")
    check = _BY_FUNCTION.get(check, check)
    if inertia not in (-1, 0, 1):
        raise ValueError(f"inertia must be -1, 0 or 1, got {inertia!r}")
    return Gain(default=default, unit=unit, doc=doc, check=check, low=low, high=high,
                low_open=low_open, high_open=high_open, constraint=constraint,
                per_joint=per_joint, inertia=inertia, acceleration_unit=acceleration_unit,
                packed=packed, optional=optional, tune=tune, exceeds=exceeds)


def declare(cls, inherited: tuple[Gain, ...]) -> tuple[Gain, ...]:
    """The gains of class ``cls`` (called before ``@dataclass`` sees it): each `Gain` of
    its body becomes a dataclass field with its annotation, after the gains it inherits
    (a gain declared again keeps its place)."""
    own = {}
    for name, value in list(cls.__dict__.items()):
        if isinstance(value, Gain):
            own[name] = dataclasses.replace(value, name=name)
    if not own:
        return inherited
    given = dict(cls.__dict__.get("__annotations__", {}))
    body = list(cls.__dict__)
    annotations = {}
    for name in given:  # the fields in the order the body writes them, gains included
        if name in body:
            for other in body[:body.index(name)]:
                if other in own and other not in annotations:
                    annotations[other] = given.get(other, own[other].annotation)
        annotations.setdefault(name, given[name])
    for name, spec in own.items():
        setattr(cls, name, spec.field())
        annotations.setdefault(name, spec.annotation)
    cls.__annotations__ = annotations
    out = [own.pop(g.name, g) for g in inherited]
    return (*out, *own.values())


def layout(gains: tuple[Gain, ...]) -> dict[str, tuple[int, int]]:
    """Where each packed gain starts, as ``(a, b)``: at ``a n + b`` after the gains'
    start; ``"end"`` where a block the class packs after them starts. The gains are a
    (per joint, scalar) declaration of `smcarm._packing`, in declaration order."""
    return starts([(g.name, 1, 0) if g.per_joint else (g.name, 0, 1)
                   for g in gains if g.packed])


#: The index ``a n + b`` of an ``(a, b)`` from `Controller.offsets`, after the gains'
#: start (`smcarm.control.base.gains_at`): `smcarm._packing.joint_at`.
offset = joint_at
