"""Where each part of a run lives: the state vector and the output rows, for n joints
and nc controller states. Plain Python, shared by the compiled loop
(`smcarm.simulation.kernel`) and `smcarm.Result`, which reads saved runs without
importing the kernels."""

from __future__ import annotations

from smcarm._packing import index, starts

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


_STATE = starts(STATE, width=3)
_ROW = starts(ROW, width=3)
#: Where each block starts, as (a, c, b): entry a n + c nc + b for n joints and nc
#: controller states (`smcarm._packing.at`); the compiled loop reads these constants,
#: so a new block changes its declaration only.
STATE_AT = {name: _STATE[name] for name, *_ in STATE}
ROW_AT = {name: _ROW[name] for name, *_ in ROW}
ROW_END = _ROW["end"]


def at(where, n: int, nc: int) -> int:
    """The index a n + c nc + b of a start (a, c, b) of `STATE_AT` or `ROW_AT` (the
    kernels' copy is `smcarm._packing.at`)."""
    return index(where, n, nc)


def _layout(blocks, table, n, nc, names):
    ends = {name: table[following] for (name, *_), following in
            zip(blocks, [name for name, *_ in blocks[1:]] + ["end"])}
    return {name: slice(at(table[name], n, nc), at(ends[name], n, nc)) for name in names}


def state_layout(n: int, nc: int, motors: bool = False) -> dict[str, slice]:
    """Where each part of the state vector lives, for n joints and nc controller states."""
    return _layout(STATE, _STATE, n, nc, [name for name, *_ in STATE if motors or name != "drive"])


def state_size(n: int, nc: int, motors: bool = False) -> int:
    return at(_STATE["end" if motors else "drive"], n, nc)


def row_layout(n: int, nc: int) -> dict[str, slice]:
    """Where each signal lives in an output row."""
    return _layout(ROW, _ROW, n, nc, [name for name, *_ in ROW])


def row_size(n: int, nc: int) -> int:
    return at(ROW_END, n, nc)


def extra_layout(n: int, nc: int, sensing: bool = False, motors: bool = False) -> dict[str, slice]:
    """Where the measurement chain's and the motors' signals live, after the row of
    `row_layout` (the compiled loop writes them there)."""
    names = (SENSOR_SIGNALS if sensing else ()) + (MOTOR_SIGNALS if motors else ())
    where = starts([(name, 1) for name in names], head=row_size(n, nc))
    return {name: slice(index(where[name], n), index(where[name], n) + n) for name in names}
