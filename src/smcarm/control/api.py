"""The public interface for controllers written outside the package (plugins).

A controller is a frozen, keyword-only dataclass subclassing `Controller`, with

* ``name`` (its registry name, what a scenario's ``type = "..."`` says), ``label`` and
  ``colour`` (tables and figures), ``presets`` (named gain sets);
* its gains, one line each: ``K = gain(20.0, "N·m", "switching gain",
  check="nonnegative")`` (`smcarm.control.gains.gain`: unit, per joint or one number,
  check, default, one line of meaning). From it come the dataclass field, its check
  (a one-line ``ValueError`` naming the field), its place in the packed gains, tune's
  default search space and the docs table (`smcarm.control.gains_table`); the step
  reads gain ``K`` at ``cp[gains_at(cp) + offset(K_AT, n) + j]`` with ``C_AT, K_AT =
  MyLaw.offsets("c", "K")`` at module level. Checks across gains go in ``__post_init__`` (after
  ``super().__post_init__()``), with `positive`, `nonnegative`, `finite`;
* (the older way, still accepted: plain dataclass fields, `per_joint_field` for a
  per-joint one, checked in ``__post_init__``, and ``_gains(n)`` listing the numbers
  the step reads from ``cp[gains_at(cp):]``; tune then needs its ranges given);
* ``states`` for a law with internal dynamics (integrated with the plant): its
  blocks as (name, entries per joint), e.g. ``states = (("z", 1),)``, from which
  ``state_size(n)`` and the names ``state_labels(n)`` (z1 … zn) come;
  ``initial_state(n)`` where it does not start at 0, ``initial_state_at(n, q0, dq0)``
  where it depends on where the arm starts (integral sliding mode);
* ``law``: its step ``step(cp, t, q, dq, ref, z, dz, u, w)``, plain Python in numba's
  subset, compiled when the class is made (see `smcarm.control.base` for the
  contract: torque into ``u[0:n]``, F̂ into ``u[n:2n]``, s into ``u[2n:3n]``, the state
  derivative into ``dz``, ``w`` scratch of ``work_size(n)``).

The compiled building blocks below are the ones the built-in laws use, so a plugin
law computes what a built-in computes, to the bit.
"""

from smcarm._checks import finite, nonnegative, per_joint, per_joint_field, positive
from smcarm.control.base import Controller, gains_at, model_of, work_size
from smcarm.control.gains import gain, offset
from smcarm.control.surface import equivalent_control, sat, sliding_variable, sqrt_sgn, surface
from smcarm.model.arm_dynamics import (forward_dynamics, gravity, inverse_dynamics, mass_matrix,
                                       slotine_li)
from smcarm.model.friction import sgn

__all__ = ["Controller", "equivalent_control", "finite", "forward_dynamics", "gain", "gains_at",
           "gravity", "inverse_dynamics", "mass_matrix", "model_of", "nonnegative", "offset",
           "per_joint", "per_joint_field", "positive", "sat", "sgn", "sliding_variable",
           "slotine_li", "sqrt_sgn", "surface", "work_size"]
