"""The explicit Runge–Kutta step, written once for every right-hand side.

A step of length h from (t, x) with the tableau (C, A, B) computes its stages

    x_s = x + h Σ_{j<s} A[s, j] K_j      (x_0 = x)
    K_s = f(t + C[s] h, x_s)

and ends at x + h Σ_s B[s] K_s. `stages` computes the stages for any right-hand side
``f``, a compiled function handed in as an argument (numba compiles `stages` once for
each f, with f's body in place: a direct call, no indirection), called as

    t_ref = f(ctx, t_s, t_ref, x_s, K_s, B[s])

``ctx`` being f's own arrays and numbers (a tuple), ``t_ref`` the time of the
reference f keeps in its scratch (`smcarm.simulation.sample.reference_at`) and B[s]
the stage's weight (for integrands summed along the stages). `combine` and
`advance` form the weighted sums. The right-hand sides: the sampled plant under a
held torque, with or without motors (`smcarm.simulation.kernel`), the whole closed
loop for the adaptive solver (`kernel.rhs`), and the EKF's model
(`smcarm.simulation.estimators`).

The sums are added in the order of j for each entry, the order every earlier copy of
this loop used, so the numbers are the same bit for bit.
"""

from __future__ import annotations

from smcarm._jit import kernel


@kernel(inline="always")
def stage_time(c, t, t_end, h):
    """t + c h, and exactly t_end for c = 1: a step's last stage then falls on the
    next step's first time, and the reference computed there is reused."""
    return t_end if c == 1.0 else t + c * h


@kernel(inline="always")
def combine(w, count, K, size, lo, hi, out):
    """out[i] = sum_{j < count} w[j] K[j*size + i] for lo <= i < hi: a stage sum, added
    in the order of j for each i; looped j-outer over contiguous views, which the
    compiler vectorises."""
    dst = out[lo:hi]
    for i in range(dst.shape[0]):
        dst[i] = 0.0
    for j in range(count):
        wj = w[j]
        src = K[j * size + lo:j * size + hi]
        for i in range(dst.shape[0]):
            dst[i] += wj * src[i]


@kernel(inline="always")
def stages(f, ctx, first, tableau, span, x, m, size, K, xs, t_ref):
    """Stages ``first`` .. len(C)-1 of the step ``span`` = (t, t_end, h) of length h from
    (t, x) ending at t_end (`stage_time`), ``tableau`` = (C, A, B, ...): stage s at
    ``K[s*size:(s+1)*size]``, its state x_s (the first m entries of x advanced; they
    feed f) in ``xs``. Returns f's t_ref."""
    C, A, B = tableau[0], tableau[1], tableau[2]
    t, t_end, h = span
    for s in range(first, C.shape[0]):
        ts = stage_time(C[s], t, t_end, h)
        if s == 0:
            for i in range(m):
                xs[i] = x[i]
        else:
            combine(A[s], s, K, size, 0, m, xs)
            for i in range(m):
                xs[i] = x[i] + h * xs[i]
        t_ref = f(ctx, ts, t_ref, xs, K[s * size:(s + 1) * size], B[s])
    return t_ref


@kernel(inline="always")
def advance(B, K, size, m, h, x, out, tmp):
    """out[i] = x[i] + h Σ_s B[s] K_s[i] for i < m, the step's end (``out`` may be
    ``x``; ``tmp``: scratch of m)."""
    combine(B, B.shape[0], K, size, 0, m, tmp)
    for i in range(m):
        out[i] = x[i] + h * tmp[i]


@kernel(inline="always")
def step(f, ctx, tableau, span, x, m, K, xs, t_ref):
    """One whole step ``span`` = (t, t_end, h) of the m entries of x, in place (stages
    from 0, then `advance`); the stages packed with stride m in ``K``. Returns f's
    t_ref."""
    t_ref = stages(f, ctx, 0, tableau, span, x, m, m, K, xs, t_ref)
    advance(tableau[2], K, m, m, span[2], x, x, xs)
    return t_ref
