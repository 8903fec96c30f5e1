"""Where each part of a run lives: the state vector and the output rows, for n joints
and nc controller states. Plain Python, shared by the compiled loop
(`smcarm.simulation.kernel`) and `smcarm.Result`, which reads saved runs without
importing the kernels."""

from __future__ import annotations

#: Index integrals carried in the state, per joint.
QUAD = ("IAE", "ITAE", "ISE", "ITSE", "work", "effort")
NQ = len(QUAD)
#: Per-joint signal columns of an output row, after t.
SIGNALS = ("q", "dq", "qd", "dqd", "tau", "fhat", "friction", "s")
NS = len(SIGNALS)
#: With motors (`smcarm.simulation.drive`): the drive's entries of the state, n each,
#: after the integrals -- integrated along the solution (current, supply, copper),
#: then held by the drive between its updates.
DRIVE_STATE = ("current", "supply_energy", "copper_loss", "voltage", "current_integral",
               "current_demand", "feedforward")
#: What a run with a measurement chain records after the row, n columns each: the
#: q, dq the controller used.
SENSOR_SIGNALS = ("q_measured", "dq_measured")
#: What a run with motors records, n columns each, after the row (and after the
#: measurement chain's).
MOTOR_SIGNALS = ("voltage", "current", "supply_energy", "copper_loss")


#: The state vector's blocks, in order, as (name, entries per joint, entries per
#: controller state); the drive's block only with motors.
STATE = (("q", 1, 0), ("dq", 1, 0), ("controller", 0, 1), ("integrals", NQ, 0),
         ("drive", len(DRIVE_STATE), 0))
#: The output row's blocks, in order, as (name, entries per joint, entries per
#: controller state, scalar entries): t, the signals of `SIGNALS`, the integrals
#: (kind-major, as in the state), the controller state.
ROW = (("t", 0, 0, 1), *((name, 1, 0, 0) for name in SIGNALS), ("integrals", NQ, 0, 0),
       ("controller", 0, 1, 0))


def _coefficients(blocks):
    """Each block's start and size as (per joint, per controller state, scalar) triples
    (a block with two coefficients has no scalar part)."""
    out, at = {}, (0, 0, 0)
    for name, *size in blocks:
        size = (*size, 0)[:3]
        out[name] = (at, size)
        at = tuple(a + b for a, b in zip(at, size))
    return out, at


_STATE_AT, _STATE_END = _coefficients(STATE[:-1])
_STATE_AT["drive"] = (_STATE_END, (len(DRIVE_STATE), 0, 0))
_ROW_AT, ROW_END = _coefficients(ROW)
#: Where each block starts, as (a, c, b): entry a n + c nc + b for n joints and nc
#: controller states (`at`); the compiled loop reads these constants, so a new block
#: changes its declaration only.
STATE_AT = {name: start for name, (start, _) in _STATE_AT.items()}
ROW_AT = {name: start for name, (start, _) in _ROW_AT.items()}


def at(where, n: int, nc: int) -> int:
    """The index a n + c nc + b of a start (a, c, b) of `STATE_AT` or `ROW_AT` (the
    kernels' copy is `smcarm.simulation.kernel.at`)."""
    return where[0] * n + where[1] * nc + where[2]


def _layout(table, n, nc, names):
    return {name: slice(at(table[name][0], n, nc), at(table[name][0], n, nc)
                        + at(table[name][1], n, nc)) for name in names}


def state_layout(n: int, nc: int, motors: bool = False) -> dict[str, slice]:
    """Where each part of the state vector lives, for n joints and nc controller states."""
    return _layout(_STATE_AT, n, nc, [name for name, *_ in STATE if motors or name != "drive"])


def state_size(n: int, nc: int, motors: bool = False) -> int:
    return at(_STATE_END, n, nc) + (len(DRIVE_STATE) * n if motors else 0)


def row_layout(n: int, nc: int) -> dict[str, slice]:
    """Where each signal lives in an output row."""
    return _layout(_ROW_AT, n, nc, [name for name, *_ in ROW])


def row_size(n: int, nc: int) -> int:
    return at(ROW_END, n, nc)


def extra_layout(n: int, nc: int, sensing: bool = False, motors: bool = False) -> dict[str, slice]:
    """Where the measurement chain's and the motors' signals live, after the row of
    `row_layout` (the compiled loop writes them there)."""
    names = (SENSOR_SIGNALS if sensing else ()) + (MOTOR_SIGNALS if motors else ())
    at = row_size(n, nc)
    return {name: slice(at + k * n, at + (k + 1) * n) for k, name in enumerate(names)}


def joint_starts(blocks, head: int = 0) -> dict[str, tuple[int, int]]:
    """Where each block of ``blocks`` ((name, entries per joint, scalar entries), in
    order, after ``head`` scalars) starts, as (a, b): entry a n + b for n joints."""
    out, a, b = {}, 0, head
    for name, per_joint, scalar in blocks:
        out[name] = (a, b)
        a, b = a + per_joint, b + scalar
    return out


def starts(blocks) -> tuple[int, ...]:
    """The start of each block of ``blocks`` ((name, size) pairs, in order), then the
    total size: the offsets of a packed array from its one declaration."""
    out, at = [], 0
    for _, size in blocks:
        out.append(at)
        at += size
    return (*out, at)
