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


def state_layout(n: int, nc: int, motors: bool = False) -> dict[str, slice]:
    """Where each part of the state vector lives, for n joints and nc controller states."""
    out = {"q": slice(0, n), "dq": slice(n, 2 * n), "controller": slice(2 * n, 2 * n + nc),
           "integrals": slice(2 * n + nc, 2 * n + nc + NQ * n)}
    if motors:
        out["drive"] = slice(2 * n + nc + NQ * n, state_size(n, nc, True))
    return out


def state_size(n: int, nc: int, motors: bool = False) -> int:
    return 2 * n + nc + NQ * n + (len(DRIVE_STATE) * n if motors else 0)


def row_layout(n: int, nc: int) -> dict[str, slice]:
    """Where each signal lives in an output row."""
    out = {"t": slice(0, 1)}
    for k, name in enumerate(SIGNALS):
        out[name] = slice(1 + k * n, 1 + (k + 1) * n)
    i0 = 1 + NS * n
    out["integrals"] = slice(i0, i0 + NQ * n)
    out["controller"] = slice(i0 + NQ * n, i0 + NQ * n + nc)
    return out


def row_size(n: int, nc: int) -> int:
    return 1 + NS * n + NQ * n + nc


def extra_layout(n: int, nc: int, sensing: bool = False, motors: bool = False) -> dict[str, slice]:
    """Where the measurement chain's and the motors' signals live, after the row of
    `row_layout` (the compiled loop writes them there)."""
    names = (SENSOR_SIGNALS if sensing else ()) + (MOTOR_SIGNALS if motors else ())
    at = row_size(n, nc)
    return {name: slice(at + k * n, at + (k + 1) * n) for k, name in enumerate(names)}


def starts(blocks) -> tuple[int, ...]:
    """The start of each block of ``blocks`` ((name, size) pairs, in order), then the
    total size: the offsets of a packed array from its one declaration."""
    out, at = [], 0
    for _, size in blocks:
        out.append(at)
        at += size
    return (*out, at)
