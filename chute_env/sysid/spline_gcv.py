"""The smoothing weight of a cubic smoothing spline by generalized cross validation over a whole log.

A log's columns are smoothed by scipy's ``make_smoothing_spline`` (the natural cubic spline with a knot at every
sample minimizing ``sum (y_i - f(t_i))^2 + lam int f''^2``). Its weight ``lam`` is the minimum of the generalized
cross validation score (Craven & Wahba 1979)

    V(lam) = n |(I - A) y|^2 / tr(I - A)^2,

``A`` the smoother's hat matrix, the criterion scipy itself minimizes when ``lam`` is not given. scipy's search runs
Python loops over the samples at every trial weight (seconds a column on a descent's IMU log); here the same score
is computed exactly in O(n) per weight in compiled loops, from the Reinsch form of the spline (Green & Silverman
1994, Nonparametric Regression and Generalized Linear Models, Secs. 2.3 and 3.2): with the spacings ``h``, the
second-difference matrix ``Q`` (n x n-2) and the tridiagonal ``R`` (n-2 x n-2, diagonal (h_{j-1} + h_j) / 3, off
diagonal h_j / 6),

    B = R + lam Q^T Q,   (I - A) y = lam Q B^-1 Q^T y,   tr(I - A) = lam tr(B^-1 Q^T Q).

``B`` is pentadiagonal: its LDL^T factors give the residual, and the five central bands of its inverse, which are
all the trace needs, come from the factors by the backward recursion of Hutchinson & de Hoog (1985, Numer. Math.
47, 99). The times need not be equally spaced (a log's jitter and bridged gaps enter exactly). The columns of one
sensor share their times, and so the factorization and the trace, at each weight.

Tested against the score from the hat matrix built column by column with scipy, and against scipy's own choice
(``tests/test_spline_gcv.py``). The discrete cosine approximation tried first (session 36: equal spacing, an even
extension at the ends) let a trend's end slopes read as signal and under-smoothed such columns (docs/sysid.md,
section 2).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# The weights searched, in units of the median sample interval cubed (the scale of the penalty on a uniform grid),
# eight per decade: from nearly interpolating to nearly a straight line over a descent.
GRID = np.logspace(-2.0, 8.0, 81)


def gcv_weights(t, y) -> np.ndarray:
    """The weight ``lam`` (m,) of each column of ``y`` (n, m), sampled at the increasing times ``t`` (n,), that
    minimizes its generalized cross validation score over :data:`GRID`."""
    t = np.ascontiguousarray(t, dtype=float)
    y = np.ascontiguousarray(np.reshape(y, (len(t), -1)), dtype=float)
    lams = np.median(np.diff(t)) ** 3 * GRID
    return lams[np.argmin(gcv_scores(t, y, lams), axis=0)]


@njit(cache=True)
def gcv_scores(t, y, lams):
    """The score V(lam) (len(lams), m) of each column of ``y`` (n, m) at each weight; ``t`` (n,) increasing, n >= 4."""
    n, m = y.shape
    qa, qb, qc, m0, m1, m2, r0, r1 = _bands(t)
    k = n - 2
    qty = np.empty((k, m))
    for j in range(k):
        qty[j] = qa[j] * y[j] + qb[j] * y[j + 1] + qc[j] * y[j + 2]
    out = np.empty((len(lams), m))
    d, l1, l2, g = np.empty(k), np.zeros(k), np.zeros(k), np.empty(k)
    for il in range(len(lams)):
        lam = lams[il]
        _ldl(r0 + lam * m0, r1 + lam * m1, lam * m2, d, l1, l2)
        trace = lam * _trace_of_inverse_times(d, l1, l2, m0, m1, m2)  # tr(I - A)
        for c in range(m):
            _solve(d, l1, l2, qty[:, c], g)
            out[il, c] = n * _residual_squared(qa, qb, qc, lam, g) / (trace * trace)
    return out


@njit(cache=True)
def _bands(t):
    """Q's three values per column (column j, the interior sample j + 1: qa at row j, qb at j + 1, qc at j + 2), the
    bands of Q^T Q (main, first, second) and of R (main, first)."""
    h = t[1:] - t[:-1]
    k = len(t) - 2
    qa, qc = 1.0 / h[:-1], 1.0 / h[1:]
    qb = -qa - qc
    m0 = qa * qa + qb * qb + qc * qc
    m1, m2, r1 = np.zeros(k), np.zeros(k), np.zeros(k)
    for j in range(k - 1):
        m1[j] = qb[j + 1] * qc[j] + qa[j + 1] * qb[j]
        r1[j] = h[j + 1] / 6.0
    for j in range(k - 2):
        m2[j] = qc[j] * qa[j + 2]
    return qa, qb, qc, m0, m1, m2, (h[:-1] + h[1:]) / 3.0, r1


@njit(cache=True)
def _ldl(b0, b1, b2, d, l1, l2):
    """B = L D L^T of the symmetric pentadiagonal B (bands b0, b1, b2), in place: d, L[i, i-1] = l1[i],
    L[i, i-2] = l2[i]."""
    for i in range(len(b0)):
        piv = b0[i]
        if i >= 2:
            l2[i] = b2[i - 2] / d[i - 2]
            piv -= l2[i] * l2[i] * d[i - 2]
        if i >= 1:
            off = b1[i - 1] - (l2[i] * l1[i - 1] * d[i - 2] if i >= 2 else 0.0)
            l1[i] = off / d[i - 1]
            piv -= l1[i] * l1[i] * d[i - 1]
        d[i] = piv


@njit(cache=True)
def _trace_of_inverse_times(d, l1, l2, m0, m1, m2):
    """tr(B^-1 M) for the pentadiagonal M (bands m0, m1, m2), from B's factors: B^-1 = D^-1 L^-1 + (I - L^T) B^-1
    gives its central bands row by row from the last (Hutchinson & de Hoog 1985)."""
    k = len(d)
    s0, s1, s2 = np.zeros(k + 2), np.zeros(k + 2), np.zeros(k + 2)  # (B^-1)[i, i], [i, i+1], [i, i+2]; zero beyond
    trace = 0.0
    for i in range(k - 1, -1, -1):
        a1 = l1[i + 1] if i + 1 < k else 0.0
        a2 = l2[i + 2] if i + 2 < k else 0.0
        s2[i] = -a1 * s1[i + 1] - a2 * s0[i + 2]
        s1[i] = -a1 * s0[i + 1] - a2 * s1[i + 1]
        s0[i] = 1.0 / d[i] - a1 * s1[i] - a2 * s2[i]
        trace += s0[i] * m0[i] + 2.0 * s1[i] * m1[i] + 2.0 * s2[i] * m2[i]
    return trace


@njit(cache=True)
def _solve(d, l1, l2, b, x):
    """x = B^-1 b from B's factors."""
    k = len(d)
    for i in range(k):
        v = b[i]
        if i >= 1:
            v -= l1[i] * x[i - 1]
        if i >= 2:
            v -= l2[i] * x[i - 2]
        x[i] = v
    for i in range(k):
        x[i] /= d[i]
    for i in range(k - 1, -1, -1):
        if i + 1 < k:
            x[i] -= l1[i + 1] * x[i + 1]
        if i + 2 < k:
            x[i] -= l2[i + 2] * x[i + 2]


@njit(cache=True)
def _residual_squared(qa, qb, qc, lam, g):
    """|(I - A) y|^2 = |lam Q g|^2."""
    k = len(g)
    total = 0.0
    for r in range(k + 2):
        v = 0.0
        if r < k:
            v += qa[r] * g[r]
        if 1 <= r <= k:
            v += qb[r - 1] * g[r - 1]
        if 2 <= r:
            v += qc[r - 2] * g[r - 2]
        total += (lam * v) ** 2
    return total
