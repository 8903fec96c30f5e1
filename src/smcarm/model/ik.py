"""Inverse kinematics of any serial arm by damped least squares (Levenberg–Marquardt).

    dq = Jᵀ (J Jᵀ + λ² I)⁻¹ err

with err the tip's position error (target of 3 numbers) or position and orientation
error (a 4 x 4 target pose; orientation by the rotation vector of R_target R(q)ᵀ),
J the geometric Jacobian's matching rows, and λ adapted as in Levenberg–Marquardt
(halved after a step that reduced the error, doubled after one that did not, which
is then undone). Converged when |err| < tol; a target the arm cannot reach leaves
a residual that stops decreasing, which is reported as unreachable.
"""

from __future__ import annotations

import numpy as np

from smcarm import _checks as v


def _rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector of R_target Rᵀ (the angular error in the base frame). The angle
    is atan2(sin, cos) of the skew and symmetric parts, exact down to the smallest
    angles (arccos of the trace loses everything below ~1e-8 rad)."""
    E = R_target @ R.T
    axis = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    s = np.linalg.norm(axis)  # 2 sin(angle)
    angle = float(np.arctan2(0.5 * s, 0.5 * (np.trace(E) - 1.0)))
    if s < 1e-12:
        if angle < 1e-6:
            return 0.5 * axis
        # near π: the axis from the symmetric part
        w, vecs = np.linalg.eigh((E + E.T) / 2.0)
        return angle * vecs[:, np.argmax(w)]
    return angle * axis / s


def damped_least_squares(arm, target, *, q0=None, tol: float = 1e-10, max_iterations: int = 200,
                         damping: float = 1e-3) -> np.ndarray:
    """Joint vector putting the tip of ``arm`` at ``target`` (a position (3,), or a
    pose (4, 4)); raises ValueError when the iteration cannot reach it."""
    n = arm.n_joints
    target = np.asarray(target, dtype=float)
    if target.shape == (4, 4):
        pose = True
    elif target.shape == (3,):
        pose = False
    else:
        raise ValueError(f"target must be a position (3,) or a pose (4, 4) for a {n}-joint "
                         f"arm, got shape {target.shape}")
    if not np.all(np.isfinite(target)):
        raise ValueError("target must be finite")
    q = np.zeros(n) if q0 is None else v.vector("q0", q0, n).copy()
    v.positive("tol", tol)
    lam = v.positive("damping", damping)

    def error(q):
        T = arm.forward_kinematics(q)
        if pose:
            return np.concatenate([target[:3, 3] - T[:3, 3], _rotation_error(target[:3, :3],
                                                                             T[:3, :3])])
        return target - T[:3, 3]

    err = error(q)
    norm = float(np.linalg.norm(err))
    for _ in range(int(max_iterations)):
        if norm < tol:
            return q
        J = arm.geometric_jacobian(q)
        J = J if pose else J[:3]
        step = J.T @ np.linalg.solve(J @ J.T + lam * lam * np.eye(J.shape[0]), err)
        trial = q + step
        e_trial = error(trial)
        n_trial = float(np.linalg.norm(e_trial))
        if n_trial < norm:
            q, err, norm = trial, e_trial, n_trial
            lam = max(lam / 2.0, 1e-9)
        else:
            lam *= 2.0
            if lam > 1e6:
                break
    if norm < tol:
        return q
    what = "pose" if pose else f"position ({', '.join(f'{x:g}' for x in target)})"
    raise ValueError(f"target {what} is out of reach of this {n}-joint arm: damped least "
                     f"squares stopped {norm:.3g} away (tolerance {tol:g}); move the target "
                     f"inside the workspace or give a q0 near a solution")
