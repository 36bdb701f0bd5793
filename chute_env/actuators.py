"""Pneumatic-muscle (PMA) risers and the action set, after Dobrokhodov et al. 2003 (Figs. 11-12).

Each of the four risers k has a normalised pressure P_k in [0, 1] (1 = pressurized, short, l = 5.80 m;
0 = vented, long, l = 7.62 m). Venting or filling runs at a constant rate, a full change taking the
transition time tau (default 4.5 s, the paper's 4-5 s); a new command continues from the present pressure.
The relative length follows Fig. 11's shape, chosen as l-bar = (1 - P)^2: the muscle lengthens little at
first while venting and most at low pressure, as braided muscles do.

Risers sit at the container corners, riser k at body azimuth psi_k = psi_1 + (k - 1) 90 deg (from x_b towards
y_b; psi_1 = 45 deg by default). Venting riser k drives the system towards the opposite side, -e_k.

Actions, Discrete(9) (risers numbered 1-4):
  0      all pressurized (neutral)
  1-4    riser k vented
  5-8    the adjacent pair (k, k+1 mod 4) vented, k = action - 4: 5 = (1,2), 6 = (2,3), 7 = (3,4), 8 = (4,1)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, vectorize

N_ACTIONS = 9
ACTION_VENTED = (
    (),
    (1,), (2,), (3,), (4,),
    (1, 2), (2, 3), (3, 4), (4, 1),
)
# Pressure targets per action, shape (9, 4): 1 pressurized, 0 vented.
ACTION_PRESSURE = np.ones((N_ACTIONS, 4))
for _a, _vented in enumerate(ACTION_VENTED):
    for _k in _vented:
        ACTION_PRESSURE[_a, _k - 1] = 0.0


def check_action(action) -> int:
    """Validate one action; raise ValueError naming the value and the allowed range."""
    try:
        a = int(action)
    except (TypeError, ValueError):
        raise ValueError(f"action {action!r}: must be an integer in 0..8") from None
    if a != action or not 0 <= a < N_ACTIONS:
        raise ValueError(f"action {action!r}: must be an integer in 0..8")
    return a


def check_actions(actions, n: int) -> np.ndarray:
    """Validate a batch of n actions -> int64 array."""
    arr = np.asarray(actions)
    if arr.shape == ():
        arr = np.full(n, arr)
    if arr.shape != (n,):
        raise ValueError(f"actions: shape {arr.shape}, expected ({n},)")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise ValueError(f"actions {arr.tolist()}: must be integers in 0..8")
    arr = arr.astype(np.int64)
    bad = (arr < 0) | (arr >= N_ACTIONS)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"action {int(arr[i])} (drop {i}): must be an integer in 0..8")
    return arr


def riser_directions_b(riser_azimuth_deg: float) -> np.ndarray:
    """Horizontal unit vectors e_k towards riser k in {b}, shape (4, 3)."""
    psi = math.radians(riser_azimuth_deg) + np.arange(4) * math.pi / 2
    return np.stack([np.cos(psi), np.sin(psi), np.zeros(4)], axis=1)


def action_drive_direction_b(action: int, riser_azimuth_deg: float = 45.0) -> np.ndarray:
    """Unit horizontal drive direction in {b} of a steady action (zero vector for neutral)."""
    e = riser_directions_b(riser_azimuth_deg)
    d = -sum((e[k - 1] for k in ACTION_VENTED[check_action(action)]), np.zeros(3))
    n = np.linalg.norm(d)
    return d / n if n > 0 else d


@njit(cache=True, inline="always")
def pressure_after(p: float, target: float, dt: float, tau: float) -> float:
    """Pressure after dt (s) moving towards target at the constant rate 1/tau (exact)."""
    step = dt / tau
    if target > p:
        return min(target, p + step)
    return max(target, p - step)


@vectorize(["float64(float64)"], cache=True)
def relative_length(p: float) -> float:
    """Fig. 11: relative riser length l-bar in [0, 1] from normalised pressure P in [0, 1] (a ufunc: scalars in
    the compiled kernel, arrays from NumPy)."""
    x = 1.0 - min(1.0, max(0.0, p))
    return x * x


def pressure_from_relative_length(lbar):
    """Inverse of :func:`relative_length` (Fig. 11 map): P = 1 - sqrt(l-bar), for arrays."""
    return 1.0 - np.sqrt(np.clip(np.asarray(lbar, dtype=float), 0.0, 1.0))


def riser_length_m(lbar, l_min: float = 5.80, l_max: float = 7.62):
    """Absolute PMA length (m) from relative length: l = l_min + l-bar (l_max - l_min)."""
    return l_min + np.asarray(lbar) * (l_max - l_min)


# Relative steady drive of each action, a pair = 1 (it drives sqrt 2 harder than one riser).
ACTION_STRENGTH = np.array([0.0] + [1.0 / math.sqrt(2.0)] * 4 + [1.0] * 4)


def drive_vectors_u(cos_yaw, sin_yaw, riser_azimuth_deg: float = 45.0) -> np.ndarray:
    """Strength-scaled steady drive vectors (east, north) of all 9 actions at headings psi, shape (N, 9, 2).

    A body horizontal vector (b_x, b_y) at heading psi points (east, north) = (b_x sin + b_y cos, b_x cos - b_y sin).
    """
    d = np.array([action_drive_direction_b(a, riser_azimuth_deg) for a in range(N_ACTIONS)])[:, :2]
    d = d * ACTION_STRENGTH[:, None]
    c = np.atleast_1d(np.asarray(cos_yaw, dtype=float))[:, None]
    s = np.atleast_1d(np.asarray(sin_yaw, dtype=float))[:, None]
    bx, by = d[None, :, 0], d[None, :, 1]
    return np.stack([bx * s + by * c, bx * c - by * s], axis=-1)
