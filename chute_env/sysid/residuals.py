"""Output and equation-error residuals of a replay against the measured drop, the metrics, and the residual tests.

Output residuals (measured - model, on the flight grid). In the cost each channel is divided by its scale: the RMS
of the baseline residual in that channel on the fitting drops, floored at the measurement scale ``SIGMA`` below
(the output-error method's estimate of the residual covariance, diagonal), so every channel weighs alike whether
turbulence or sensor noise dominates it:

=========  =====================================================================  =======
channel    quantity                                                               scale
=========  =====================================================================  =======
``x, y``   horizontal container position after the wind reconstruction below      5 m
``z``      altitude less a constant offset per drop (below)                       5 m
``vz``     vertical velocity, the GPS's as logged, interpolated to the grid, not  0.3 m/s
           its smoothing spline (which attenuates the pulls' response)
``vz_hp``  vertical velocity residual less its 20-s moving average (periodic and  0.1 m/s
           fast vertical effects, free of the slow gust drift)
``r``      yaw rate as logged, interpolated to the grid, not its smoothing        0.01 rad/s
           spline (the heading itself, which wraps, is reported, not fitted)
``tilt``   10-s RMS envelope of the tilt angle (phase-free: gust-excited swings    0.01 rad
           cannot be replayed, their size can: in the uncontrolled drops the
           replay's envelope is added in quadrature to the gust swing of
           :mod:`chute_env.sysid.gust_swing`), the measured attitude less a
           constant roll and pitch offset per drop (below)
``l1..4``  riser lengths against the telemetry (when logged)                      0.03
=========  =====================================================================  =======

Horizontal wind reconstruction. A dropsonde misses the gusts and has its own bias, and a round canopy drifts with
the air, so the horizontal track is dominated by wind error. The replay's horizontal position is corrected by a
piecewise-linear wind correction dw(z) (nodes every ``WIND_NODE_M`` m of altitude) integrated along the measured
descent, dp(t) = int_0^t dw(z(s)) ds, fitted by ridge regression (prior sigma ``WIND_PRIOR_MPS``) inside every
evaluation (variable projection). Horizontal model errors that vary more slowly than the node spacing are
absorbed by it; they remain visible in the heading, riser and vertical channels.

Altitude offset. The replay starts at the measured altitude spline's value at the log's first sample, where a
spline's error is largest (up to 1.8 m against 0.3-0.5 m RMS along a flight with the GPS's 3 m vertical noise), and
that start error then stands in the whole ``z`` channel, which the fit explained through the drag (a calm campaign
with the GPS's vertical noise only, fitted from the truth: k_CDalpha 1.14, 1.26 from the true start; truth 1.25).
A constant offset per drop is profiled out of ``z`` by ridge regression (prior sigma ``ALTITUDE_PRIOR_M``), as the
wind correction is out of ``x, y``.

Attitude offset. An attitude sensor's roll and pitch carry a bias constant along a drop (the AHRS's own and the
IMU's mounting error), which adds to the measured tilt envelope as a constant tilt would; matched by the replay's
swing, it moved the pitch stiffness (calm campaigns fitted from the truth, 0.005 rad per axis: k_Cm 0.59-0.63 for
0.6). The mean roll and pitch difference from the replay over the flying samples (ridge, prior sigma
``ATTITUDE_PRIOR_RAD``) is taken off the measured attitude before its envelope. The replay's initial attitude keeps
the measured one: from the true initial attitude such a fit moved by 0.001 (seed 9233, k_CDalpha 1.215 for 1.214).

Equation-error residuals (:func:`equation_errors`) use the smoothed measured states and the spline derivatives:
the yaw channel N_missing = (I_zz + alpha66) (dr/dt - f_r(x)) and the vertical channel, the air's vertical
velocity the model needs to explain the measured descent rate, w_missing = v_z - v_z,model-steady.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import signal
from scipy.ndimage import uniform_filter1d
from statsmodels.stats.diagnostic import acorr_ljungbox

from chute_env import dynamics as dyn
from chute_env.actuators import ACTION_PRESSURE
from chute_env.aerodynamics import yaw_asymmetry_coefficient
from chute_env.atmosphere import ATMOSPHERE_MODELS, air_density
from chute_env.kernel import SystemVector
from chute_env.sysid.filter_error import LEFT_OUT_CHANNELS
from chute_env.sysid.flight import GRID_DT, Flight, highpass

if TYPE_CHECKING:  # annotations only: replay imports this module's helpers, not the other way round
    from chute_env.sysid.replay import ReplayOutput

SIGMA = {"x": 5.0, "y": 5.0, "z": 5.0, "vz": 0.3, "vz_hp": 0.1, "r": 0.01, "tilt": 0.01, "riser": 0.03}
WIND_NODE_M = 150.0
WIND_PRIOR_MPS = 1.5
ALTITUDE_PRIOR_M = 2.0
ATTITUDE_PRIOR_RAD = 0.01  # an AHRS's roll and pitch bias with the IMU's mounting error: about half a degree
TILT_WINDOW_S = 10.0
WHITTLE_Q = 1.4  # the local spectrum's window: a factor in frequency either side


def tilt_envelope(euler: np.ndarray) -> np.ndarray:
    """10-s RMS of the tilt angle of z_b from the vertical (rad)."""
    tilt = np.arccos(np.clip(np.cos(euler[:, 0]) * np.cos(euler[:, 1]), -1.0, 1.0))
    k = max(1, int(round(TILT_WINDOW_S / GRID_DT)))
    return np.sqrt(uniform_filter1d(tilt**2, k, mode="nearest"))


def tilt_floor(flight: Flight) -> np.ndarray | float:
    """The gust-driven tilt envelope (rad) at the flight's measured heights, added to a replay's in quadrature
    (:mod:`chute_env.sysid.gust_swing`); 0 where the flight has none."""
    if flight.tilt_floor is None:
        return 0.0
    h, g = flight.tilt_floor
    return np.interp(flight.pos_u[:, 2] - flight.z_ground_msl, h, g)


def wind_basis(flight: Flight) -> np.ndarray:
    """A (n, m): the horizontal displacement at each grid time per unit wind correction at each altitude node."""
    z = flight.pos_u[:, 2]
    nodes = np.arange(z.min() - 1.0, z.max() + WIND_NODE_M, WIND_NODE_M)
    hat = np.clip(1.0 - np.abs(z[:, None] - nodes[None, :]) / WIND_NODE_M, 0.0, None)
    a = np.zeros_like(hat)
    a[1:] = np.cumsum(0.5 * (hat[1:] + hat[:-1]) * np.diff(flight.t)[:, None], axis=0)
    return a


def wind_correction(a: np.ndarray, e_h: np.ndarray) -> np.ndarray:
    """Ridge estimate of the wind-correction node values (m, 2) from horizontal residuals e_h (n, 2)."""
    lhs = a.T @ a / SIGMA["x"] ** 2 + np.eye(a.shape[1]) / WIND_PRIOR_MPS**2
    return np.linalg.solve(lhs, a.T @ e_h / SIGMA["x"] ** 2)


def altitude_offset(e_z: np.ndarray) -> float:
    """Ridge estimate (prior sigma ``ALTITUDE_PRIOR_M``) of a constant offset (m) in the altitude residuals
    e_z (n,), NaN samples left out: the replay's initial-altitude error."""
    ok = np.isfinite(e_z)
    return float(np.sum(e_z[ok]) / (ok.sum() + (SIGMA["z"] / ALTITUDE_PRIOR_M) ** 2))


def attitude_offset(d: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Ridge estimate (prior sigma ``ATTITUDE_PRIOR_RAD``) of a constant roll and pitch offset (rad, (2,)) in the
    attitude differences d (n, 2), measured - replay, each sample weighted by ``weights`` (n,; NaN as 0, so that a
    sample enters at the replay's touchdown continuously): the attitude sensor's bias."""
    wt = np.nan_to_num(weights, nan=0.0)
    return wt @ np.nan_to_num(d) / (wt.sum() + (SIGMA["tilt"] / ATTITUDE_PRIOR_RAD) ** 2)


def channels(flight: Flight, out: ReplayOutput, basis: np.ndarray) -> dict[str, np.ndarray]:
    """Raw residual channels (measured - model) on the grid; NaN where a channel has no data. Each sample's
    residual is a continuous function of the parameters, so that the cost is too (and its finite-difference
    Jacobian finite): a sample that appears or vanishes as a parameter moves the replay's touchdown across a grid
    time would make the cost jump, and a least-squares search stop in the jag (k_CD0's interval then 0.1 % wide).
    A replay that lands before the drop did is carried on at its touchdown velocity in the translational channels
    (:meth:`~chute_env.sysid.replay.ReplayOutput.position_carried_on`): landing early pays in altitude as landing
    late does. The attitude, rate and riser channels end at the touchdown (their held values would be compared
    with a drop still turning), the touchdown sample's residual tapered by the share of its grid step the
    replay flew (:meth:`~chute_env.sysid.replay.ReplayOutput.flying_weights`; linearly: the residual, not only its
    square, stays Lipschitz in the parameters)."""
    n = len(flight.t)
    pos = out.position_carried_on(flight.t)
    e_h = flight.pos_u[:, :2] - pos[:, :2]
    c = wind_correction(basis, e_h)
    e_h = e_h - basis @ c
    e_z = flight.pos_u[:, 2] - pos[:, 2]
    dz = altitude_offset(e_z)
    res = {"x": e_h[:, 0], "y": e_h[:, 1], "z": e_z - dz}
    res["vz"] = flight.vz_logged - out.vel_u[:, 2]
    res["vz_hp"] = highpass(res["vz"])
    w = out.flying_weights(flight.t)
    res["_yaw"] = w * np.angle(np.exp(1j * (flight.euler[:, 2] - out.euler[:, 2])))
    if np.isfinite(flight.rates_logged_b[:, 2]).all():
        res["r"] = w * (flight.rates_logged_b[:, 2] - out.rates_b[:, 2])
    b = attitude_offset(flight.euler[:, :2] - out.euler[:, :2], w)
    measured = flight.euler.copy()
    measured[:, :2] -= b
    res["tilt"] = w * (tilt_envelope(measured) - np.hypot(tilt_envelope(out.euler), tilt_floor(flight)))
    if flight.lbar is not None:
        for k in range(4):
            res[f"l{k + 1}"] = w * (flight.lbar[:, k] - out.lbar[:, k])
    if not out.valid:
        res = {k: np.full(n, 1e3 * scale_of(k)) for k in res}
    res["_wind_correction"] = c
    res["_altitude_offset"] = dz
    res["_attitude_offset"] = b
    return res


def scale_of(channel: str, scales: dict | None = None) -> float:
    if channel.startswith("nu_"):  # the filter's whitened innovations: unit variance by construction
        return 1.0
    if scales and channel in scales:
        return scales[channel]
    return SIGMA.get(channel, SIGMA["riser"])


def cost_channels(res: dict) -> list[str]:
    """The channels a cost sums: the filter's innovations in place of the translational output errors when the
    row has them (:mod:`chute_env.sysid.filter_error`), else every output-error channel."""
    names = [k for k in res if not k.startswith("_")]
    if any(k.startswith("nu_") for k in names):
        return [k for k in names if k not in LEFT_OUT_CHANNELS]
    return names


def normalized_parts(res: dict[str, np.ndarray], scales: dict | None = None,
                     only: tuple[str, ...] | None = None) -> list[np.ndarray]:
    """The cost's residual blocks: every cost channel (of ``only``, where given) over its scale, masked samples as
    0 (fixed length)."""
    return [np.nan_to_num(res[k] / scale_of(k, scales), nan=0.0) for k in cost_channels(res)
            if only is None or k in only]


def channel_costs(rows: list[dict], scales: dict | None = None) -> dict[str, float]:
    """Sum of squared scaled residuals per cost channel over drops."""
    out: dict[str, float] = {}
    for r in rows:
        for k in cost_channels(r):
            out[k] = out.get(k, 0.0) + float(np.nansum((r[k] / scale_of(k, scales)) ** 2))
    return out


def residual_scales(rows: list[dict]) -> dict[str, float]:
    """Per-channel RMS of residuals pooled over drops, floored at the measurement scales ``SIGMA``: the weights of
    the output-error cost re-estimated from the residuals (the relaxation step of the output-error method)."""
    out = {}
    for ch in [k for k in rows[0] if not k.startswith("_")]:
        v = np.concatenate([r[ch] for r in rows if ch in r])
        rms = float(np.sqrt(np.nanmean(v**2))) if np.isfinite(v).any() else 0.0
        out[ch] = max(rms, scale_of(ch))
    return out


def metrics(res: dict[str, np.ndarray]) -> dict[str, float]:
    """From one drop's residual channels: position RMS (3-D, m), descent-rate RMS (m/s), heading RMS (deg),
    touchdown miss (m, horizontal), and with the filter's innovations their RMS (1 when the model and its noise
    explain the drop; turbulence does not swamp it, because the filter carries the gusts)."""
    pos = np.sqrt(np.mean(res["x"] ** 2 + res["y"] ** 2 + res["z"] ** 2))
    out = {"position_rms_m": float(pos), "descent_rate_rms_mps": float(np.sqrt(np.nanmean(res["vz"] ** 2))),
           "heading_rms_deg": float(np.degrees(np.sqrt(np.nanmean(res["_yaw"] ** 2)))),
           "touchdown_miss_m": float(math.hypot(res["x"][-1], res["y"][-1]))}
    nu = [v[v != 0.0] for k, v in res.items() if k.startswith("nu_")]
    if nu:
        out["innovation_rms"] = float(np.sqrt(np.mean(np.concatenate(nu) ** 2)))
    return out


def mean_metrics(items: list[dict]) -> dict[str, float]:
    """RMS over drops of each metric (touchdown miss: mean)."""
    if not items:
        return {}
    out = {}
    for k in items[0]:
        v = np.array([m[k] for m in items])
        out[k] = float(np.mean(v) if k == "touchdown_miss_m" else np.sqrt(np.mean(v**2)))
    return out


# -- tests of the residual ---------------------------------------------------------------------------------------
def local_spectrum(p: np.ndarray, q: float = WHITTLE_Q) -> np.ndarray:
    """The expected periodogram at each bin of ``p``: the median over the bins within a factor ``q`` in frequency
    (bin k: [k / q, k q]), over ln 2 (the median of the exponential distribution of a periodogram ordinate), so a
    line does not raise its own level. The window is constant-Q and shrinks to the bin itself near zero frequency,
    so a steep (drifting) spectrum is not under-read there: a fixed window of +-2 bins took the altitude's random
    walk for a significant gain in 5 % of simulated null pairs at p < 0.001 (docs/sysid.md, section 4)."""
    k = np.arange(len(p))
    lo = np.floor(k / q).astype(int)
    hi = np.minimum(np.ceil(k * q).astype(int), len(p) - 1)
    return np.array([np.median(p[a:b + 1]) for a, b in zip(lo, hi, strict=True)]) / math.log(2.0)


def whittle_gain(r0: np.ndarray, r1: np.ndarray) -> tuple[float, float, float]:
    """(gain, variance, power): how much more likely the residual ``r1`` (a candidate's) is than ``r0`` (the
    reference's) under the Whittle (frequency-domain Gaussian) likelihood with the reference's
    :func:`local_spectrum` S, sum_k (|R0_k|^2 - |R1_k|^2) / S_k over the Hann-tapered transforms' bins above zero
    frequency; its variance under the null that the candidate's change D = R0 - R1 explains nothing (R0 complex
    normal of variance S), sum_k 2 |D_k|^2 / S_k; and the reference's own whitened power sum_k |R0_k|^2 / S_k (about
    the bin count). The bins of a coloured residual are nearly independent where its samples are not, so a
    narrow-band gain (a breathing line) counts in full and a gust drift's few low bins count as few. Over the span
    both replays fly (samples missing in one are zero in both); zeros when under 16 samples."""
    both = np.isfinite(r0) & np.isfinite(r1)
    idx = np.flatnonzero(both)
    if len(idx) < 16:
        return 0.0, 0.0, 0.0
    span = slice(idx[0], idx[-1] + 1)
    a, b = (np.where(both[span], r[span], 0.0) for r in (r0, r1))
    w = signal.windows.hann(len(a))
    f0, f1 = np.fft.rfft(w * a)[1:], np.fft.rfft(w * b)[1:]
    p0 = np.abs(f0) ** 2
    s = local_spectrum(p0)
    s = np.where(s > 0.0, s, np.inf)
    return (float(np.sum((p0 - np.abs(f1) ** 2) / s)), float(np.sum(2.0 * np.abs(f0 - f1) ** 2 / s)),
            float(np.sum(p0 / s)))


def whiteness(e: np.ndarray, lags: int = 20) -> dict:
    """Ljung-Box test and the share of autocorrelations outside the +-1.96/sqrt(n) band (first ``lags``)."""
    e = e[np.isfinite(e)]
    if len(e) < 3 * lags:
        return {"ljung_box_p": None, "acf_outside_band": None}
    acf = _acf(e, lags)
    lb = acorr_ljungbox(e - e.mean(), lags=[lags])
    return {"ljung_box_p": float(lb["lb_pvalue"].iloc[0]),
            "acf_outside_band": float(np.mean(np.abs(acf[1:]) > 1.96 / math.sqrt(len(e))))}


def spectral_peak(e: np.ndarray, fmin: float = 0.04) -> dict:
    """Welch spectrum of a residual: the frequency (Hz) of its most prominent peak above ``fmin``, the
    prominence, the peak's power over the geometric mean of the median powers 2-6 bins to its left and to its
    right (the local trend of a power-law spectrum), and the amplitude of the sinusoid at that frequency. A red
    residual (turbulence, slow drifts) has prominences of a few; a periodic one, tens or more."""
    e = e[np.isfinite(e)]
    if len(e) < 64:
        return {"peak_hz": None, "prominence": None, "amplitude": None}
    f, p = signal.welch(e - e.mean(), fs=1.0 / GRID_DT, nperseg=min(128, len(e)))
    best_k, best = None, 0.0
    for k in np.flatnonzero(f >= fmin):
        if k < 6 or k + 6 >= len(f):
            continue
        trend = math.sqrt(np.median(p[k - 6:k - 1]) * np.median(p[k + 2:k + 7]))
        prom = p[k] / max(trend, 1e-30)
        if prom > best:
            best_k, best = k, prom
    if best_k is None:
        return {"peak_hz": None, "prominence": None, "amplitude": None}
    tt = np.arange(len(e)) * GRID_DT
    x = np.column_stack([np.sin(2 * np.pi * f[best_k] * tt), np.cos(2 * np.pi * f[best_k] * tt)])
    c, *_ = np.linalg.lstsq(x, e - e.mean(), rcond=None)
    return {"peak_hz": float(f[best_k]), "prominence": float(best), "amplitude": float(np.hypot(*c))}


def command_inputs(flight: Flight) -> dict[str, np.ndarray]:
    """The inputs a residual is tested against, on the flight grid: each riser's commanded venting (1 where riser
    k is commanded vented) and, with riser telemetry, the yaw input of Eq. 23, the dynamic-asymmetry coefficient
    C_n(l)."""
    cmd = 1.0 - ACTION_PRESSURE[flight.action_at(flight.t + 0.25)]
    inputs = {f"riser{k + 1}": cmd[:, k] for k in range(4)}
    if flight.lbar is not None:
        peak = flight.system.control.yaw_moment_peak
        inputs["yaw_input"] = np.array([yaw_asymmetry_coefficient(lb, peak) for lb in flight.lbar])
    return inputs


def pooled_xcorr(pairs: list[tuple[np.ndarray, np.ndarray]], max_lag: int) -> dict:
    """Cross-correlation of residuals ``e`` with an input ``u`` (one pair per drop, NaN where a residual has no
    sample) pooled over the drops at a common lag 0..``max_lag`` samples (residual after the input), and its 99 %
    band under independence. Pooled: rho(L) = sum_i sum_t e_i(t+L) u_i(t) / sqrt(sum_i |e_i|^2 sum_i |u_i|^2),
    each drop demeaned on its own. Both series are coloured (held commands, slow residuals), so each drop's
    variance is Bartlett's sum_k rho_e(k) rho_u(k) / n_i (floored at 1 / n_i), and the pooled one their mean
    weighted by each drop's share |e_i|^2 |u_i|^2 of the product. One drop gives the per-drop test.

    Returns ``rho`` (at the lag of largest magnitude), ``lag`` (samples), ``band99``, ``explained`` (|rho| times
    the residual RMS: the size of the input-driven part), ``drops`` (those whose input varies, the only ones
    counted) and ``same_sign`` (of those, how many correlate with the pooled sign at that lag)."""
    num = np.zeros(max_lag + 1)
    ee = np.zeros(max_lag + 1)
    var_w, uu, e_all, n_ok, own = 0.0, 0.0, 0.0, 0, []
    for e, u in pairs:
        ok = np.isfinite(e)
        if not ok.any():
            continue
        e = np.where(ok, e - np.nanmean(e), 0.0)
        u = u - u.mean()
        su2, se2 = float(np.dot(u, u)), float(np.dot(e, e))
        if su2 == 0.0:  # the input is held all drop: it says nothing
            continue
        n_ok += int(ok.sum())
        e_all += se2
        n = len(e)
        lags = np.arange(min(max_lag, n - 1) + 1)
        s = np.array([np.dot(e[lag:], u[:n - lag]) for lag in lags])
        num[lags] += s
        ee[lags] += [np.dot(e[lag:], e[lag:]) for lag in lags]
        uu += su2
        kmax = min(n - 1, int(60.0 / GRID_DT))
        var = (1.0 + 2.0 * np.sum(_acf(e, kmax)[1:] * _acf(u, kmax)[1:])) / ok.sum()
        var_w += se2 * su2 * max(var, 1.0 / ok.sum())
        own.append(s)
    if not own or e_all == 0.0:
        return {"rho": 0.0, "lag": 0, "band99": 1.0, "explained": 0.0, "drops": len(own), "same_sign": 0}
    rho = num / (np.sqrt(ee * uu) + 1e-30)
    best = int(np.argmax(np.abs(rho)))
    sign = math.copysign(1.0, rho[best])
    return {"rho": float(rho[best]), "lag": best, "band99": float(2.58 * math.sqrt(var_w / (e_all * uu))),
            "explained": float(abs(rho[best]) * math.sqrt(e_all / n_ok)), "drops": len(own),
            "same_sign": sum(int(len(s) > best and s[best] * sign > 0) for s in own)}


def command_xcorr(flight: Flight, e: np.ndarray, max_lag_s: float = 20.0) -> dict:
    """Per input of :func:`command_inputs`, the largest cross-correlation of one drop's residual with it at lags
    0..``max_lag_s`` and its 99 % band (:func:`pooled_xcorr` of the one drop)."""
    out = {name: pooled_xcorr([(e, u)], int(max_lag_s / GRID_DT)) for name, u in command_inputs(flight).items()}
    return {"max_by_input": {k: v["rho"] for k, v in out.items()},
            "band99_by_input": {k: v["band99"] for k, v in out.items()},
            "explained_by_input": {k: v["explained"] for k, v in out.items()}}


def _acf(x: np.ndarray, kmax: int) -> np.ndarray:
    x = x - x.mean()
    d = float(np.dot(x, x))
    if d == 0.0:
        return np.zeros(kmax + 1)
    return np.array([np.dot(x[k:], x[:len(x) - k]) / d for k in range(kmax + 1)])


def _density(flight: Flight) -> np.ndarray:
    return np.array([air_density(z, flight.temperature_offset_k, ATMOSPHERE_MODELS[flight.atmosphere])
                     for z in flight.pos_u[:, 2]])


def vertical_air_needed(flight: Flight, sp: np.ndarray, rho: np.ndarray | None = None) -> np.ndarray:
    """w_missing (m/s, up > 0): the vertical air that the model's steady descent (``sp``) needs to match the
    measured descent rate, on the flight's grid; ``rho`` the density there (kg/m^3), computed when not given."""
    v = SystemVector(sp)
    rho = _density(flight) if rho is None else rho
    v_steady = np.array([dyn.steady_descent_speed(v.mass_kg, v.gravity_mps2, r, v.k_cd0 * v.cd0_bar, v.s0_m2)
                         for r in rho])
    return flight.vel_u[:, 2] + v_steady


def equation_errors(flight: Flight, sp: np.ndarray) -> dict[str, np.ndarray]:
    """Equation-error residuals from the smoothed measured states for the model parameter vector ``sp`` (see the
    module docstring), with the model's own steady descent and Eq. 23 (:mod:`chute_env.dynamics`)."""
    v = SystemVector(sp)
    rho = _density(flight)
    out = {"w_missing": vertical_air_needed(flight, sp, rho)}
    if np.all(np.isfinite(flight.rates_b[:, 2])):
        izt = v.i_zz + rho * v.alpha66
        # Eq. 23 with the measured riser state; dynamic pressure from the descent rate (still-air assumption).
        lb = flight.lbar if flight.lbar is not None else np.zeros((len(flight.t), 4))
        q = 0.5 * rho * (flight.vel_u[:, 2] ** 2)
        arm = 2 * q * v.s0_m2 * v.r0_m
        r = flight.rates_b[:, 2]
        n_model = np.array([dyn.yaw_asymmetry_moment(arm[k], lb[k], v.yaw_moment_peak, v.cn0)
                            - dyn.yaw_damping_moment(izt[k], r[k], v.yaw_damping_time_s) for k in range(len(lb))])
        out["yaw_moment_missing_nm"] = izt * flight.yaw_rate_dot - n_model
        out["cn_missing"] = out["yaw_moment_missing_nm"] / arm
    return out
