"""A generic sparse regression of the remaining vertical-velocity residual (SINDy-style, :class:`pysindy.STLSQ`).

The library of the regression is deliberately not the effect library: polynomial and trigonometric terms of the
measured inputs and slow states (altitude, time, heading, tilt, riser lengths, harmonics of time). Sequentially
thresholded least squares keeps the few terms that explain the residual on the fitting drops; the held-out R^2
says whether that structure is real. A high held-out R^2 after attribution means the model still lacks something
the candidate library does not hold, and the kept terms are its signature.
"""

from __future__ import annotations

import numpy as np
from pysindy.optimizers import STLSQ

from chute_env.sysid.residuals import tilt_envelope

THRESHOLD = 0.05  # on standardized features and target


def features(flight) -> tuple[np.ndarray, list[str]]:
    t, z = flight.t, flight.pos_u[:, 2] - flight.z_ground_msl
    lb = flight.lbar if flight.lbar is not None else np.zeros((len(t), 4))
    yaw = flight.euler[:, 2]
    # inputs and slow states only: a measured output (vz, r) would "explain" its own residual
    cols = {"1": np.ones_like(t), "t": t, "h": z, "h^2": z**2,
            "tilt": tilt_envelope(flight.euler), "sin(yaw)": np.sin(yaw), "cos(yaw)": np.cos(yaw),
            "vented": lb.sum(axis=1), "vented^2": lb.sum(axis=1) ** 2}
    for k in range(4):
        cols[f"l{k + 1}"] = lb[:, k]
    for f_hz in (0.05, 0.1, 0.2):
        cols[f"sin(2pi {f_hz} t)"] = np.sin(2 * np.pi * f_hz * t)
        cols[f"cos(2pi {f_hz} t)"] = np.cos(2 * np.pi * f_hz * t)
    return np.stack(list(cols.values()), axis=1), list(cols)


def _stack(data, structure):
    rows = data.residual_sets([structure])[0]
    xs, ys = [], []
    for f, r in zip(data.flights, rows, strict=True):
        x, names = features(f)
        ok = np.isfinite(r["vz"])
        xs.append(x[ok])
        ys.append(r["vz"][ok])
    return np.concatenate(xs), np.concatenate(ys), names


def sparse_residual_model(fit_data, heldout_data, structure) -> dict:
    """Terms and held-out R^2 of the sparse model of the vz residual (m/s)."""
    x, y, names = _stack(fit_data, structure)
    xh, yh, _ = _stack(heldout_data, structure)
    if len(y) < 50 or len(yh) < 20:
        return {"terms": {}, "fit_r2": None, "heldout_r2": None}
    mu, sd = x[:, 1:].mean(0), x[:, 1:].std(0) + 1e-12
    z = np.column_stack([np.ones(len(x)), (x[:, 1:] - mu) / sd])
    zh = np.column_stack([np.ones(len(xh)), (xh[:, 1:] - mu) / sd])
    ysd = y.std() + 1e-12
    opt = STLSQ(threshold=THRESHOLD, alpha=1e-3).fit(z, (y / ysd)[:, None])
    coef = opt.coef_[0] * ysd

    def r2(zz, yy):
        return float(1.0 - np.sum((yy - zz @ coef) ** 2) / max(np.sum((yy - yy.mean()) ** 2), 1e-30))

    terms = {n: float(c) for n, c in zip(names, coef, strict=True) if c != 0.0 and n != "1"}
    return {"target": "vz residual (m/s)", "terms_per_std": terms, "terms": sorted(terms, key=lambda k: -abs(terms[k])),
            "fit_r2": r2(z, y), "heldout_r2": r2(zh, yh)}
