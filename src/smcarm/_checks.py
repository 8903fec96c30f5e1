"""Input checks shared by every parameter object: one message style everywhere.

Each check raises ``ValueError`` with a one-line message that names the field and
the allowed range, e.g. ``"masses[1] must be a finite number > 0, got -1.0"``.
"""

from __future__ import annotations

import math

import numpy as np


def finite(name: str, value, *, low: float | None = None, high: float | None = None,
           low_open: bool = False, high_open: bool = False) -> float:
    """Return ``value`` as float after checking it is finite and inside the range."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number{_range(low, high, low_open, high_open)}, "
                         f"got {value!r}") from None
    ok = math.isfinite(x)
    if ok and low is not None:
        ok = x > low if low_open else x >= low
    if ok and high is not None:
        ok = x < high if high_open else x <= high
    if not ok:
        raise ValueError(f"{name} must be a finite number{_range(low, high, low_open, high_open)}, "
                         f"got {value!r}")
    return x


def positive(name: str, value) -> float:
    return finite(name, value, low=0.0, low_open=True)


def nonnegative(name: str, value) -> float:
    return finite(name, value, low=0.0)


def pair(name: str, value, check=finite, **kw) -> tuple[float, float]:
    """A per-joint pair ``(v1, v2)``; each entry checked with ``check``."""
    try:
        flat = not isinstance(value, str) and np.ndim(value) == 1 and len(value) == 2
    except (TypeError, ValueError):  # ragged nesting such as ((1, 2), 3)
        flat = False
    if not flat:
        raise ValueError(f"{name} must be a pair of numbers (one per joint), got {value!r}")
    return tuple(check(f"{name}[{i}]", v, **kw) for i, v in enumerate(value))


def per_joint(name: str, value, check=finite, **kw):
    """A per-joint parameter: one number for every joint (kept as a float, broadcast
    when packed) or a sequence of numbers, one per joint (kept as a tuple); each
    entry checked with ``check``. The joint count is checked when the arm is known
    (`broadcast`)."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a number or a list of numbers (one per joint), "
                         f"got {value!r}")
    try:
        scalar = np.ndim(value) == 0 and not isinstance(value, str)
    except (TypeError, ValueError):  # ragged nesting such as ((1, 2), 3)
        scalar = False
    if scalar:
        return check(name, value, **kw)
    try:
        flat = not isinstance(value, str) and np.ndim(value) == 1 and len(value) >= 1
    except (TypeError, ValueError):  # ragged nesting such as ((1, 2), 3)
        flat = False
    if not flat:
        raise ValueError(f"{name} must be a number or a list of numbers (one per joint), "
                         f"got {value!r}")
    return tuple(check(f"{name}[{i}]", x, **kw) for i, x in enumerate(value))


def per_joint_field(default):
    """A dataclass field holding a `per_joint` value (the scenario schema finds the
    per-joint fields by this mark and checks their length against the arm)."""
    from dataclasses import field
    return field(default=default, metadata={"per_joint": True})


def broadcast(name: str, value, n: int) -> tuple[float, ...]:
    """A `per_joint` value as n numbers: a number repeated, or a sequence of length n."""
    if np.ndim(value) == 0:
        return (float(value),) * n
    if len(value) != n:
        raise ValueError(f"{name} must hold one number per joint ({n} for this arm), "
                         f"got {len(value)}: {list(value)!r}")
    return tuple(float(x) for x in value)


def choice(name: str, value, allowed) -> str:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}")
    return value


def vector(name: str, value, size: int) -> np.ndarray:
    """A finite float vector of shape ``(size,)`` (a joint vector: size = n joints)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of {size} numbers, got {value!r}") from None
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr.tolist()}")
    return arr


def number(x) -> str:
    """``x`` as a message shows it: the shortest text that reads back as the same float
    (``repr``), without a trailing ``.0`` -- never rounded, so 10.00005 is not shown as
    ``10`` (what ``:g`` prints)."""
    try:
        f = float(x)
    except (TypeError, ValueError):
        return repr(x)
    if f.is_integer() and abs(f) < 1e16:
        return str(int(f))
    return repr(f)


def _range(low, high, low_open, high_open) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {number(low)}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {number(high)}")
    return (" " + " and ".join(parts)) if parts else ""


def integer(name: str, value, *, low: int = 0) -> int:
    """An integer (not a bool) >= ``low``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)
