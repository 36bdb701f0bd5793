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
from chute_env.observation import N_ESTIMATE, N_OBS, OBS_INDEX, observation_bounds
from chute_env.turbulence import SEVERITY, dryden_scales

MEASUREMENT_STD_MPS = 8.0  # sqrt R, chosen on development seeds (module docstring)
_RISER_E = riser_directions_b(45.0)  # the risers' body directions, once: this runs at every decision


def measured_wind_error(o: np.ndarray, drive_ratio_single: float = 0.26) -> np.ndarray:
    """(wind met - forecast) at the present altitude (m/s, ENU, shape (N, 2)) from observations.

    The wind met is the ground velocity minus the canopy's own drive, estimated as drive_ratio_single times the
    descent rate along -sum_k l_k e_k (riser k at body azimuth 45 + 90 (k - 1) deg), turned to ENU by the heading.
    """
    vd = np.maximum(-o[:, OBS_INDEX["vz"]], 1.0)
    c, s = o[:, OBS_INDEX["cos_yaw"]], o[:, OBS_INDEX["sin_yaw"]]
    lb = o[:, OBS_INDEX["l1"]:OBS_INDEX["l4"] + 1]
    bx, by = -(lb @ _RISER_E[:, 0]), -(lb @ _RISER_E[:, 1])
    drive = drive_ratio_single * vd[:, None] * np.stack([bx * s + by * c, bx * c - by * s], axis=1)
    v_h = o[:, [OBS_INDEX["vx"], OBS_INDEX["vy"]]]
    return v_h - drive - o[:, [OBS_INDEX["forecast_wx"], OBS_INDEX["forecast_wy"]]]


def integrated_gauss_markov_variance(sigma: float, length_m: float, h_m: np.ndarray) -> np.ndarray:
    """Var of the integral over h of a Gauss-Markov process in altitude that starts known (m/s)^2 m^2."""
    t = np.maximum(np.asarray(h_m, dtype=float), 0.0) / length_m
    return sigma**2 * length_m**2 * (2.0 * t - 3.0 + 4.0 * np.exp(-t) - np.exp(-2.0 * t))


def gust_arguments(turbulence_forecast: dict) -> dict:
    """:class:`WindEstimator`'s gust arguments from a reset info's ``turbulence_forecast`` (``severity``,
    ``intensity_scale``: the scenario's turbulence block, ``chute_env.envs.core``)."""
    return {"gust_severity": turbulence_forecast["severity"],
            "gust_intensity_scale": turbulence_forecast["intensity_scale"]}


class WindEstimator:
    """The forecast error of N drops at once (state: bias and altitude-correlated part per axis, and with
    ``gust_severity`` the gust; the axes share the gain and covariance).

    Each state is a Gauss-Markov process in altitude with its own length: the bias an infinite one, the forecast's
    correlated error ``correlation_m``, the gust l_g = V tau_g (below). Descending by dh, state s -> a_s s + w_s,
    a_s = exp(-dh / l_s), Var w_s = sigma_s^2 (1 - a_s^2); below the present altitude it is predicted as
    s exp(-(h - h') / l_s).

    The gust state (optional, off by default: the v1 environments' observations are made without it) is what the
    wind met holds beyond the forecast's error for the next seconds: the turbulence's horizontal component along
    the canopy's nearly vertical air-relative path (:mod:`chute_env.turbulence`, ``path`` model), a transverse Dryden
    form of scale L_u(h) crossed at (V + sigma_u) / L_u. It is carried as the first-order process with the same
    integral time, tau_g = L_u / (2 (V + sigma_u)) (the transverse correlation exp(-x) (1 - x / 2) integrates to
    1 / 2), sigma_u(h) and L_u(h) of the scenario's severity at the present altitude, V the measured descent rate.
    That is 8-26 s at the moderate level between 30 and 1,500 m AGL; the gusts a drop meets in LandingGusty-v0
    decorrelate over about 12-15 s (``python -m chute_env.eval.wind_measurement --level landing_gusty``).

    Args:
        bias_std_mps: std of the forecast's constant bias per axis (m/s), a scenario's ``forecast`` block.
        random_std_mps: std of its altitude-correlated error (m/s).
        correlation_m: that error's correlation length in altitude (m).
        measurement_std_mps: the noise of one measurement of the wind met, sqrt R: without a gust state the gusts
            are part of it (the default, chosen for that), with one only the measurement's own error.
        gust_severity: a ``TurbulenceConfig.severity`` ("light", "moderate", "severe") to carry the gust as a
            state; None or "none": no gust state.
        gust_intensity_scale: the factor on its MIL-spec sigmas (``TurbulenceConfig.intensity_scale``).
    """

    def __init__(self, *, bias_std_mps: float, random_std_mps: float, correlation_m: float,
                 measurement_std_mps: float = MEASUREMENT_STD_MPS, gust_severity: str | None = None,
                 gust_intensity_scale: float = 1.0) -> None:
        for name, v, lo in (("bias_std_mps", bias_std_mps, 0.0), ("random_std_mps", random_std_mps, 0.0),
                            ("correlation_m", correlation_m, 1e-6), ("measurement_std_mps", measurement_std_mps, 1e-6),
                            ("gust_intensity_scale", gust_intensity_scale, 0.0)):
            if not (math.isfinite(v) and v >= lo):
                raise ValueError(f"WindEstimator {name} = {v!r}: must be finite and >= {lo:g}")
        if gust_severity is not None and gust_severity not in SEVERITY:
            raise ValueError(f"WindEstimator gust_severity = {gust_severity!r}: allowed {', '.join(SEVERITY)} or None")
        self.sb, self.sr = float(bias_std_mps), float(random_std_mps)
        self.length, self.r = float(correlation_m), float(measurement_std_mps)**2
        self.severity = -1 if gust_severity is None else SEVERITY[gust_severity]
        self.gust_scale = float(gust_intensity_scale)
        self.states = 3 if self.severity >= 0 and self.gust_scale > 0.0 else 2
        self.n = 0

    @classmethod
    def for_forecast(cls, forecast, **kw) -> WindEstimator:
        """The estimator matched to a scenario's ``forecast`` block (ForecastConfig)."""
        return cls(bias_std_mps=forecast.bias_std_mps, random_std_mps=forecast.random_std_mps,
                   correlation_m=forecast.correlation_m, **kw)

    def _gust_scales(self, h_agl: np.ndarray, descent_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The gust state's sigma (m/s) and altitude length l_g = V tau_g (m) at heights h_agl, descent rates V."""
        scales = np.array([dryden_scales(max(float(h), 0.0), self.severity) for h in h_agl]).reshape(-1, 6)
        sigma, l_u = self.gust_scale * scales[:, 0], scales[:, 3]
        v = np.maximum(descent_mps, 1.0)
        return sigma, v * l_u / (2.0 * (v + sigma))

    def _prior(self) -> np.ndarray:
        return np.array([self.sb**2, self.sr**2, 0.0][:self.states])

    def reset(self, n: int) -> None:
        """Start n drops with nothing measured: the forecast's own error statistics."""
        self.n = n
        self.x = np.zeros((n, self.states, 2))  # [drop, (b, r[, g]), axis]
        self.p = np.tile(np.diag(self._prior()), (n, 1, 1))
        self.h = np.full(n, np.nan)  # altitude of each drop's last update; NaN: none yet
        # each state's length (m) and process sigma (m/s) at the drop's last update (the gust's change with height)
        self.lengths = np.tile(np.array([np.inf, self.length, 1.0][:self.states]), (n, 1))
        self.sigmas = np.tile(np.array([0.0, self.sr, 0.0][:self.states]), (n, 1))

    def restart(self, rows) -> None:
        """Start the drops ``rows`` afresh (new episodes in a batch whose other drops fly on)."""
        self.x[rows] = 0.0
        self.p[rows] = np.diag(self._prior())
        self.h[rows] = np.nan

    def update(self, obs: np.ndarray, z: np.ndarray | None = None, rows=None) -> None:
        """One decision's observations (N, N_OBS) of every drop, or of the drops ``rows`` only: descend to their
        altitude, then fuse the wind error met there (``z``, default :func:`measured_wind_error` of the
        observations)."""
        o = np.asarray(obs, dtype=float)
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=int)
        if o.shape[0] != len(rows):
            raise ValueError(f"WindEstimator.update: {o.shape[0]} observations for {len(rows)} drops (reset(n) first)")
        x, p = self.x[rows], self.p[rows]
        h = o[:, OBS_INDEX["h_agl"]]
        if self.states == 3:
            sigma, length = self._gust_scales(h, -o[:, OBS_INDEX["vz"]])
            first = np.isnan(self.h[rows])
            p[first, 2, 2] = sigma[first] ** 2  # a drop's first gust prior: the turbulence where it starts
            self.sigmas[rows, 2], self.lengths[rows, 2] = sigma, length
        prev = self.h[rows]
        dh = np.where(np.isnan(prev), 0.0, np.maximum(np.nan_to_num(prev) - h, 0.0))
        a = np.exp(-dh[:, None] / self.lengths[rows])  # (N, states); the bias's length is infinite: a = 1
        x *= a[:, :, None]
        p *= a[:, :, None] * a[:, None, :]
        p += np.einsum("ns,st->nst", self.sigmas[rows] ** 2 * (1.0 - a * a), np.eye(self.states))
        self.h[rows] = h
        z = measured_wind_error(o) if z is None else np.asarray(z, dtype=float)
        hp = p.sum(axis=2)  # P H^T with H = [1, ..., 1]: (N, states)
        s = hp.sum(axis=1) + self.r
        k = hp / s[:, None]
        innov = z - x.sum(axis=1)
        x += k[:, :, None] * innov[:, None, :]
        p -= k[:, :, None] * hp[:, None, :]
        self.x[rows], self.p[rows] = x, p

    def error_now(self, rows=None) -> tuple[np.ndarray, np.ndarray]:
        """The forecast's estimated error at the present altitude (N, 2) (m/s) and its standard deviation (N,), of
        every drop or of the drops ``rows``: the bias and the correlated part, not the gust (which is no error of
        the forecast)."""
        x, p = (self.x, self.p) if rows is None else (self.x[rows], self.p[rows])
        return x[:, :2].sum(axis=1), np.sqrt(np.maximum(p[:, :2, :2].sum(axis=(1, 2)), 0.0))

    def error_below(self, h_agl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The estimated wind error at heights h_agl (N, M) at or below each drop (N, M, 2) and its std (N, M): the
        forecast's error and, with a gust state, the gust met now as it fades below (its length at the present
        altitude)."""
        w = np.exp(-np.maximum(self.h[:, None] - np.asarray(h_agl, dtype=float), 0.0)[..., None]
                   / self.lengths[:, None, :])  # (N, M, states)
        mean = np.einsum("nms,nsa->nma", w, self.x)
        var = np.einsum("nms,nst,nmt->nm", w, self.p, w) + (self.sigmas[:, None, :] ** 2 * (1.0 - w * w)).sum(axis=2)
        return mean, np.sqrt(np.maximum(var, 0.0))

    def drift_correction(self, descent_rate_mps: np.ndarray, rows=None) -> tuple[np.ndarray, np.ndarray]:
        """What the wind error adds to the drift from here to the ground (N, 2) (m), at a constant descent rate
        (N,) (m/s), and its standard deviation per axis (N,) (m); of every drop or of the drops ``rows``."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows)
        x, p, h = self.x[rows], self.p[rows], np.maximum(self.h[rows], 0.0)
        lengths, sigmas = self.lengths[rows], self.sigmas[rows]
        v = np.maximum(np.asarray(descent_rate_mps, dtype=float), 0.1)
        finite = np.isfinite(lengths)
        ell = np.where(finite, lengths, 1.0)
        g = np.where(finite, ell * (1.0 - np.exp(-h[:, None] / ell)), h[:, None]) / v[:, None]  # (N, states)
        mean = np.einsum("ns,nsa->na", g, x)
        unmet = sum(integrated_gauss_markov_variance(sigmas[:, s], ell[:, s], h) for s in range(self.states)
                    if finite[:, s].all())
        var = np.einsum("ns,nst,nt->n", g, p, g) + unmet / v**2
        return mean, np.sqrt(np.maximum(var, 0.0))


class WindObservation:
    """The estimator's outputs appended to observation rows: :data:`chute_env.observation.ESTIMATE_FIELDS`.

    One filter per drop, fed the observation rows themselves (noise and latency included), so the same rows give
    the same estimate wherever it runs: inside the v1 environments (``observation.wind_estimate``) or inside a
    controller that receives the v0 rows and its reset infos (:meth:`from_infos`). The drift uses the measured
    descent rate (at least 1 m/s).
    """

    def __init__(self, n: int, *, bias_std_mps: float, random_std_mps: float, correlation_m: float) -> None:
        self.estimator = WindEstimator(bias_std_mps=bias_std_mps, random_std_mps=random_std_mps,
                                       correlation_m=correlation_m)
        self.estimator.reset(n)
        self.low, self.high = (b[N_OBS:] for b in observation_bounds(True))

    @classmethod
    def from_infos(cls, infos: list[dict]) -> WindObservation:
        """The estimator of a batch from its reset infos (``forecast_error``: one error model for the batch)."""
        models = [info.get("forecast_error") for info in infos]
        if not models or any(m is None for m in models):
            raise ValueError("WindObservation: the reset infos carry no 'forecast_error' (the sonde's error model)")
        if any(m != models[0] for m in models[1:]):
            raise ValueError("WindObservation: the drops of one batch must share the forecast error model")
        return cls(len(infos), **models[0])

    def start(self, rows, obs: np.ndarray) -> np.ndarray:
        """New episodes for the drops ``rows``, whose first observations are ``obs`` (k, N_OBS): augmented rows."""
        self.estimator.restart(rows)
        return self._augment(obs, rows)

    def advance(self, obs: np.ndarray) -> np.ndarray:
        """The next observations of every drop (N, N_OBS): augmented rows (N, N_OBS + N_ESTIMATE) float32."""
        return self._augment(obs, None)

    def _augment(self, obs: np.ndarray, rows) -> np.ndarray:
        o = np.asarray(obs, dtype=float)
        self.estimator.update(o, rows=rows)
        out = np.empty((len(o), N_OBS + N_ESTIMATE))
        out[:, :N_OBS] = o
        out[:, N_OBS:N_OBS + 2], out[:, N_OBS + 2] = self.estimator.error_now(rows)
        drift, drift_std = self.estimator.drift_correction(np.maximum(-o[:, OBS_INDEX["vz"]], 1.0), rows)
        out[:, N_OBS + 3:N_OBS + 5] = o[:, [OBS_INDEX["forecast_drift_x"], OBS_INDEX["forecast_drift_y"]]] + drift
        out[:, N_OBS + 5] = drift_std
        out[:, N_OBS:] = np.clip(out[:, N_OBS:], self.low, self.high)
        return out.astype(np.float32)
