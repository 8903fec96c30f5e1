"""The Cholesky factorisation of a small symmetric positive definite matrix, in place:
one kernel for the coupled arm's reduced mass matrix (`smcarm.model.coupled`) and the
EKF's innovation covariance (`smcarm.simulation.estimators`)."""

from __future__ import annotations

import math

from smcarm._jit import kernel


@kernel
def cholesky(S, n):
    """In place: the lower Cholesky factor L (S = L Lᵀ) of the symmetric positive
    definite S (n×n, row-major, flat), in its lower triangle; False (S partly
    overwritten) if S is not positive definite."""
    for j in range(n):
        d = S[j * n + j]
        for k in range(j):
            d -= S[j * n + k] * S[j * n + k]
        if not (d > 0.0):
            return False
        d = math.sqrt(d)
        S[j * n + j] = d
        for i in range(j + 1, n):
            a = S[i * n + j]
            for k in range(j):
                a -= S[i * n + k] * S[j * n + k]
            S[i * n + j] = a / d
    return True
