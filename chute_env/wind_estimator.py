"""In-flight wind estimation: the forecast's error from the GPS drift against the air-relative model, and its
extrapolation to the ground, with uncertainty, for any controller (issue 18).

What a guided airdrop system measures: its ground velocity (GPS) minus its own drive through the air (from the riser
lengths, the heading and the descent rate, :func:`measured_wind_error`) is the wind it is in; minus the forecast at
that altitude, the forecast's error there. Gusts ride on that measurement; the forecast's error is what persists.

The estimator is the Kalman filter that matches how the forecast error is drawn (``chute_env.episodes.
forecast_profile``): per axis a constant bias b ~ N(0, bias_std^2) plus a first-order Gauss-Markov error r(h) in
altitude, r ~ N(0, random_std^2), correlation length L. Descending by dh, b stays and r -> a r + w with a =
exp(-dh / L), Var w = random_std^2 (1 - a^2); each decision measures z = b + r + v, Var v = R (gusts and the drive
model). Below the present altitude h the error is predicted as b + r exp(-(h - h') / L), and the drift it adds to
the ground as the integral of that over the remaining descent divided by the descent rate, with the variance of
the estimate and of the part of r not yet met (the integrated Gauss-Markov process:
random_std^2 L^2 (2 T - 3 + 4 e^-T - e^-2T), T = h / L). The two axes share the filter's gain and covariance.

One measurement of the wind met is noisy (about 1.9 m/s RMS per axis on Landing-v0: gusts, and the payload's
pendulum swing in its GPS velocity) and correlated over several seconds, so R is set well above that per-sample
noise: sqrt R = 8 m/s was chosen on development seeds 50000-50039 of Landing-v0 with the heuristic flying (of 1.5,
4, 8, 12, 20: the first that beats the forecast in every altitude band; 1.5 trusted the gusts and was worse than
the forecast between 500 and 1,500 m). The bias and random parts come from the scenario's ``forecast`` block, which
a real system has from its sonde's error model. Measured on fresh seeds: docs/guidance.md.
"""

from __future__ import annotations

import math

import numpy as np

from chute_env.actuators import riser_directions_b
from chute_env.observation import OBS_INDEX

MEASUREMENT_STD_MPS = 8.0  # sqrt R, chosen on development seeds (module docstring)


def measured_wind_error(o: np.ndarray, drive_ratio_single: float = 0.26) -> np.ndarray:
    """(wind met - forecast) at the present altitude (m/s, ENU, shape (N, 2)) from observations.

    The wind met is the ground velocity minus the canopy's own drive, estimated as drive_ratio_single times the
    descent rate along -sum_k l_k e_k (riser k at body azimuth 45 + 90 (k - 1) deg), turned to ENU by the heading.
    """
    vd = np.maximum(-o[:, OBS_INDEX["vz"]], 1.0)
    c, s = o[:, OBS_INDEX["cos_yaw"]], o[:, OBS_INDEX["sin_yaw"]]
    e = riser_directions_b(45.0)
    lb = o[:, OBS_INDEX["l1"]:OBS_INDEX["l4"] + 1]
    bx, by = -(lb @ e[:, 0]), -(lb @ e[:, 1])
    drive = drive_ratio_single * vd[:, None] * np.stack([bx * s + by * c, bx * c - by * s], axis=1)
    v_h = o[:, [OBS_INDEX["vx"], OBS_INDEX["vy"]]]
    return v_h - drive - o[:, [OBS_INDEX["forecast_wx"], OBS_INDEX["forecast_wy"]]]


def integrated_gauss_markov_variance(sigma: float, length_m: float, h_m: np.ndarray) -> np.ndarray:
    """Var of the integral over h of a Gauss-Markov process in altitude that starts known (m/s)^2 m^2."""
    t = np.maximum(np.asarray(h_m, dtype=float), 0.0) / length_m
    return sigma**2 * length_m**2 * (2.0 * t - 3.0 + 4.0 * np.exp(-t) - np.exp(-2.0 * t))


class WindEstimator:
    """The forecast error of N drops at once (state: bias and altitude-correlated part per axis, shared covariance).

    Args:
        bias_std_mps: std of the forecast's constant bias per axis (m/s), a scenario's ``forecast`` block.
        random_std_mps: std of its altitude-correlated error (m/s).
        correlation_m: that error's correlation length in altitude (m).
        measurement_std_mps: the noise of one measurement of the wind met (gusts, the drive model), sqrt R.
    """

    def __init__(self, *, bias_std_mps: float, random_std_mps: float, correlation_m: float,
                 measurement_std_mps: float = MEASUREMENT_STD_MPS) -> None:
        for name, v, lo in (("bias_std_mps", bias_std_mps, 0.0), ("random_std_mps", random_std_mps, 0.0),
                            ("correlation_m", correlation_m, 1e-6), ("measurement_std_mps", measurement_std_mps, 1e-6)):
            if not (math.isfinite(v) and v >= lo):
                raise ValueError(f"WindEstimator {name} = {v!r}: must be finite and >= {lo:g}")
        self.sb, self.sr, self.length, self.r = bias_std_mps, random_std_mps, correlation_m, measurement_std_mps**2
        self.n = 0

    @classmethod
    def for_forecast(cls, forecast, **kw) -> WindEstimator:
        """The estimator matched to a scenario's ``forecast`` block (ForecastConfig)."""
        return cls(bias_std_mps=forecast.bias_std_mps, random_std_mps=forecast.random_std_mps,
                   correlation_m=forecast.correlation_m, **kw)

    def reset(self, n: int) -> None:
        """Start n drops with nothing measured: the forecast's own error statistics."""
        self.n = n
        self.x = np.zeros((n, 2, 2))  # [drop, (b, r), axis]
        self.p = np.tile(np.diag([self.sb**2, self.sr**2]), (n, 1, 1))
        self.h = None

    def update(self, obs: np.ndarray, z: np.ndarray | None = None) -> None:
        """One decision's observations (N, N_OBS): descend to their altitude, then fuse the wind error met there
        (``z``, default :func:`measured_wind_error` of the observations)."""
        o = np.asarray(obs, dtype=float)
        if o.shape[0] != self.n:
            raise ValueError(f"WindEstimator.update: {o.shape[0]} observations for {self.n} drops (reset(n) first)")
        h = o[:, OBS_INDEX["h_agl"]]
        if self.h is not None:
            a = np.exp(-np.maximum(self.h - h, 0.0) / self.length)
            self.x[:, 1, :] *= a[:, None]
            self.p[:, 0, 1] *= a
            self.p[:, 1, 0] *= a
            self.p[:, 1, 1] = a * a * self.p[:, 1, 1] + self.sr**2 * (1.0 - a * a)
        self.h = h.copy()
        z = measured_wind_error(o) if z is None else np.asarray(z, dtype=float)
        hp = self.p.sum(axis=2)  # P H^T with H = [1, 1]: (N, 2)
        s = hp.sum(axis=1) + self.r
        k = hp / s[:, None]
        innov = z - self.x.sum(axis=1)
        self.x += k[:, :, None] * innov[:, None, :]
        self.p -= k[:, :, None] * hp[:, None, :]

    def error_now(self) -> tuple[np.ndarray, np.ndarray]:
        """The forecast's estimated error at the present altitude (N, 2) (m/s) and its standard deviation (N,)."""
        return self.x.sum(axis=1), np.sqrt(np.maximum(self.p.sum(axis=(1, 2)), 0.0))

    def error_below(self, h_agl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The estimated error at heights h_agl (N, M) at or below each drop (N, M, 2) and its std (N, M)."""
        a = np.exp(-np.maximum(self.h[:, None] - np.asarray(h_agl, dtype=float), 0.0) / self.length)
        mean = self.x[:, None, 0, :] + a[..., None] * self.x[:, None, 1, :]
        var = (self.p[:, None, 0, 0] + 2.0 * a * self.p[:, None, 0, 1] + a * a * self.p[:, None, 1, 1]
               + self.sr**2 * (1.0 - a * a))
        return mean, np.sqrt(np.maximum(var, 0.0))

    def drift_correction(self, descent_rate_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the forecast error adds to the drift from here to the ground (N, 2) (m), at a constant descent rate
        (N,) (m/s), and its standard deviation per axis (N,) (m)."""
        v = np.maximum(np.asarray(descent_rate_mps, dtype=float), 0.1)
        h = np.maximum(self.h, 0.0)
        g = np.stack([h, self.length * (1.0 - np.exp(-h / self.length))], axis=1) / v[:, None]  # (N, 2)
        mean = np.einsum("ns,nsa->na", g, self.x)
        var = np.einsum("ns,nst,nt->n", g, self.p, g) + integrated_gauss_markov_variance(self.sr, self.length, h) / v**2
        return mean, np.sqrt(np.maximum(var, 0.0))
