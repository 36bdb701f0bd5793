"""Frames, attitude and the conversions between them. The one place that fixes the conventions.

Frames
    {u}  local tangent plane, ENU: x east, y north, z up (m). Positions are of the body origin O; z_u is
         altitude above mean sea level.
    {n}  NED, the same point: x north, y east, z down. Used only to define attitude the aerospace way.
    {b}  body: origin O at the centre of the canopy skirt plane, z_b along the symmetry axis towards the
         payload, x_b, y_b in the skirt plane (right-handed). Hanging level with zero Euler angles, x_b points
         north, y_b east and z_b down, so {b} coincides with {n}.

Attitude
    The state holds the unit quaternion q_nb = [w, x, y, z] (scalar first) rotating {b} vectors into {n}.
    R_ub = T_un R_nb, with T_un the fixed ENU<-NED permutation. Euler angles (Eq. 8 of Dobrokhodov et al.
    2003) are the aerospace z-y-x sequence of R_nb: yaw psi (heading of x_b, from north towards east), pitch
    theta, roll phi; outputs only. A positive body yaw rate r turns x_b from north towards east (clockwise
    seen from above), i.e. psi increases.
"""

from __future__ import annotations

import numpy as np

# ENU <- NED: (x_u, y_u, z_u) = (y_n, x_n, -z_n)
T_UN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def euler_to_quat(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """q_nb for aerospace z-y-x Euler angles (rad)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def euler_rate_matrix(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(n, 3, 3) W with d/dt (roll, pitch, yaw) = W (p, q, r): the z-y-x Euler kinematics of {b} in NED (singular
    at pitch +-90 deg)."""
    sr, cr, tp, cp = np.sin(roll), np.cos(roll), np.tan(pitch), np.cos(pitch)
    w = np.zeros((len(roll), 3, 3))
    w[:, 0, 0], w[:, 0, 1], w[:, 0, 2] = 1.0, sr * tp, cr * tp
    w[:, 1, 1], w[:, 1, 2] = cr, -sr
    w[:, 2, 1], w[:, 2, 2] = sr / cp, cr / cp
    return w


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """Aerospace z-y-x Euler angles [roll, pitch, yaw] (rad) of q_nb; q has shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def r_ub_batch(q: np.ndarray) -> np.ndarray:
    """R_ub for quaternions of shape (N, 4) -> (N, 3, 3), vectorised NumPy (for outputs, not the hot loop)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    r_nb = np.empty((len(q), 3, 3))
    r_nb[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r_nb[:, 0, 1] = 2 * (x * y - w * z)
    r_nb[:, 0, 2] = 2 * (x * z + w * y)
    r_nb[:, 1, 0] = 2 * (x * y + w * z)
    r_nb[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r_nb[:, 1, 2] = 2 * (y * z - w * x)
    r_nb[:, 2, 0] = 2 * (x * z - w * y)
    r_nb[:, 2, 1] = 2 * (y * z + w * x)
    r_nb[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return T_UN @ r_nb
