"""The public interface for controllers written outside the package (plugins).

A controller is a frozen, keyword-only dataclass subclassing `Controller`, with

* ``name`` (its registry name, what a scenario's ``type = "..."`` says), ``label`` and
  ``colour`` (tables and figures), ``presets`` (named gain sets);
* its gains as fields (`per_joint_field` for one number per joint or a list of n),
  checked in ``__post_init__`` with `per_joint`, `positive`, `nonnegative`, `finite`
  (each raises a one-line ``ValueError`` naming the field);
* ``_gains(n)``: the gains as a flat list of numbers, which the step reads from
  ``cp[gains_at(cp):]`` in the same order;
* ``state_size(n)``, ``state_labels(n)``, ``initial_state(n)`` for a law with
  internal dynamics (integrated with the plant); ``initial_state_at(n, q0, dq0)``
  where that state depends on where the arm starts (integral sliding mode);
* ``law``: its step ``step(cp, t, q, dq, ref, z, dz, u, w)``, plain Python in numba's
  subset, compiled when the class is made (see `smcarm.control.base` for the
  contract: torque into ``u[0:n]``, F̂ into ``u[n:2n]``, s into ``u[2n:3n]``, the state
  derivative into ``dz``, ``w`` scratch of ``work_size(n)``).

The compiled building blocks below are the ones the built-in laws use, so a plugin
law computes what a built-in computes, to the bit.
"""

from smcarm._validate import finite, nonnegative, per_joint, per_joint_field, positive
from smcarm.control.base import Controller, gains_at, model_of, work_size
from smcarm.control.surface import equivalent_control, sat, sliding_variable, sqrt_sgn, surface
from smcarm.model.arm_dynamics import (forward_dynamics, gravity, inverse_dynamics, mass_matrix,
                                       slotine_li)
from smcarm.model.friction import sgn




__all__ = ["Controller", "equivalent_control", "finite", "forward_dynamics", "gains_at", "gravity",
           "inverse_dynamics", "mass_matrix", "model_of", "nonnegative", "per_joint",
           "per_joint_field", "positive", "sat", "sgn", "sliding_variable",
           "slotine_li", "sqrt_sgn", "surface", "work_size"]
