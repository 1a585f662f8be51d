"""Parallel-leg kinematics, eqs. (19)-(25): foot position in the leg frame <-> (p_i, p_j, p_k)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from locomotion.errors import UnreachableError

if TYPE_CHECKING:
    from locomotion.model import RobotModel

Array = NDArray[np.float64]


def leg_rotation(alpha: Array, beta: Array) -> Array:
    """Rotation part of eq. (19), R = R_y(alpha) R_z(beta); shape (..., 3, 3)."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    zero = np.zeros_like(ca)
    rows = [
        [ca * cb, -ca * sb, sa],
        [sb, cb, zero],
        [-sa * cb, sa * sb, ca],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def _rotation_derivatives(alpha: Array, beta: Array) -> tuple[Array, Array]:
    """dR/dalpha and dR/dbeta of eq. (19)'s rotation; shape (..., 3, 3) each."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    zero = np.zeros_like(ca)
    d_alpha = [[-sa * cb, sa * sb, ca], [zero, zero, zero], [-ca * cb, ca * sb, -sa]]
    d_beta = [[-ca * sb, -ca * cb, zero], [cb, -sb, zero], [sa * sb, sa * cb, zero]]
    stack = lambda m: np.stack([np.stack(r, axis=-1) for r in m], axis=-2)  # noqa: E731
    return stack(d_alpha), stack(d_beta)


def leg_angles(feet_l: Array) -> tuple[Array, Array, Array]:
    """Eqs. (20)-(22): p_i, alpha, beta of U1 for feet (..., 3) in their leg frames."""
    x, y, z = feet_l[..., 0], feet_l[..., 1], feet_l[..., 2]
    p_i = np.sqrt(x * x + y * y + z * z)  # eq. (20), m
    # Eqs. (21)-(22) with the signs that make eq. (19) reproduce the foot: L = p_i R e_x.
    alpha = np.arctan2(-z, x)  # eq. (21), rad
    beta = np.arcsin(np.clip(y / np.maximum(p_i, 1e-12), -1.0, 1.0))  # eq. (22), rad
    return p_i, alpha, beta


def inverse_kinematics(model: RobotModel, feet_l: Array) -> Array:
    """Feet (..., 6, 3) in their leg frames -> prismatic lengths (..., 6, 3): p_i, p_j, p_k.

    The S-joints sit on the leg link: L_S = L_F T . F_S (eq. 19, read into eq. 25 for S2 and S3).
    R(alpha, beta)'s columns follow from the foot itself, with no trigonometry:
    e1 = foot / p_i, e2 = (-cos a sin b, cos b, sin a sin b), e3 = (sin a, 0, cos a), where
    cos a = x / rho, sin a = -z / rho, sin b = y / p_i, cos b = rho / p_i, rho = sqrt(x^2 + z^2).
    """
    x, y, z = (np.ascontiguousarray(feet_l[..., i]) for i in range(3))
    rho = np.sqrt(x * x + z * z)
    p_i = np.sqrt(rho * rho + y * y)  # eq. (20), m
    e1 = (x / p_i, y / p_i, z / p_i)
    ca, sa = x / rho, -z / rho
    sb, cb = e1[1], rho / p_i
    e2 = (-ca * sb, cb, sa * sb)
    e3 = (sa, 0.0, ca)
    out = np.empty(feet_l.shape)
    out[..., 0] = p_i
    for col, s_f, u_l in ((1, model.s2_f, model.u2_l), (2, model.s3_f, model.u3_l)):
        a, b, c = s_f
        sq = 0.0
        for k, foot_k in enumerate((x, y, z)):
            arm = foot_k + a * e1[k] + b * e2[k] + c * e3[k] - u_l[k]
            sq = sq + arm * arm
        out[..., col] = np.sqrt(sq)  # eqs. (23), (24), m
    return out


def forward_kinematics(
    model: RobotModel, lengths: Array, *, iterations: int = 30, tol: float = 1e-13
) -> Array:
    """Lengths (..., 6, 3) -> feet (..., 6, 3) in their leg frames (Newton on alpha, beta)."""
    p_i, p_j, p_k = lengths[..., 0], lengths[..., 1], lengths[..., 2]
    alpha = np.zeros_like(p_i)
    beta = np.zeros_like(p_i)
    axis = np.zeros(lengths.shape[:-1] + (3,))
    axis[..., 0] = p_i
    arm2 = axis + model.s2_f  # S2 in the U1 frame before rotation: p_i e_x + F_S2
    arm3 = axis + model.s3_f
    for _ in range(iterations):
        rot = leg_rotation(alpha, beta)
        d_a, d_b = _rotation_derivatives(alpha, beta)
        v2 = np.einsum("...ij,...j->...i", rot, arm2) - model.u2_l
        v3 = np.einsum("...ij,...j->...i", rot, arm3) - model.u3_l
        n2 = np.linalg.norm(v2, axis=-1)
        n3 = np.linalg.norm(v3, axis=-1)
        residual = np.stack([n2 - p_j, n3 - p_k], axis=-1)
        jac = np.empty(residual.shape + (2,))
        jac[..., 0, 0] = np.einsum("...i,...i", v2, np.einsum("...ij,...j->...i", d_a, arm2)) / n2
        jac[..., 0, 1] = np.einsum("...i,...i", v2, np.einsum("...ij,...j->...i", d_b, arm2)) / n2
        jac[..., 1, 0] = np.einsum("...i,...i", v3, np.einsum("...ij,...j->...i", d_a, arm3)) / n3
        jac[..., 1, 1] = np.einsum("...i,...i", v3, np.einsum("...ij,...j->...i", d_b, arm3)) / n3
        step = np.linalg.solve(jac, residual[..., None])[..., 0]
        alpha = alpha - step[..., 0]
        beta = beta - step[..., 1]
        if np.max(np.abs(step), initial=0.0) < tol:
            break
    rot = leg_rotation(alpha, beta)
    return p_i[..., None] * rot[..., :, 0]  # eq. (19): foot = p_i R e_x


def check_strokes(model: RobotModel, lengths: Array, times: Array) -> None:
    """Raise UnreachableError naming leg, joint and time if a length (T, 6, 3) leaves its stroke."""
    lo, hi = model.strokes[:, 0], model.strokes[:, 1]
    bad = ~np.isfinite(lengths) | (lengths < lo - 1e-12) | (lengths > hi + 1e-12)
    if not bad.any():
        return
    t_idx, leg_idx, joint_idx = (int(i[0]) for i in np.nonzero(bad))
    value = lengths[t_idx, leg_idx, joint_idx]
    raise UnreachableError(
        f"leg {model.leg_names[leg_idx]} at t={times[t_idx]:.3f} s: p{joint_idx + 1} = "
        f"{value:.4f} m outside its stroke [{lo[joint_idx]:.3f}, {hi[joint_idx]:.3f}] m"
    )


def check_speeds(model: RobotModel, lengths: Array, times: Array) -> float:
    """Largest joint speed (m/s) between samples; UnreachableError above the actuator limit."""
    if len(times) < 2:
        return 0.0
    speed = np.abs(np.diff(lengths, axis=0)) / np.diff(times)[:, None, None]
    peak = float(speed.max())
    if peak > model.max_speed_m_s * (1 + 1e-9):
        t_idx, leg_idx, joint_idx = (int(i[0]) for i in np.nonzero(speed == peak))
        raise UnreachableError(
            f"leg {model.leg_names[leg_idx]} at t={times[t_idx]:.3f} s: p{joint_idx + 1} moves at "
            f"{peak:.3f} m/s, above the actuator limit {model.max_speed_m_s:.3f} m/s"
        )
    return peak
