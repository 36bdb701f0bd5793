"""The filter-error method: the translational residuals seen through a Kalman filter whose states are the gusts.

Output error assumes the only randomness is sensor noise. In turbulence that is wrong: a canopy drifts with the
air, so a gust moves the container by its integral, and the position residual of a replay is mostly gust drift,
coloured over tens of seconds, that no parameter should be bent to explain (Maine & Iliff, NASA RP-1168, ch. 7;
Jategaonkar, Flight Vehicle System Identification, ch. 5). The filter-error method models that process noise
and scores the parameters by the likelihood of the filter's innovations (here the vertical axis':
``LIKELIHOOD_AXES``).

Error model. The replay (turbulence-free, sonde wind) is the nominal trajectory; the measured-minus-replay error of
the container's position and velocity along each ENU axis is the state of a linear filter, five states per axis:

    d(dp)/dt = dv                                  position error (m)
    d(dv)/dt = (g + b - dv) / tau                  velocity error: the system follows the air in tau (s)
    dg/dt    = -g / T + sigma_g sqrt(2 / T) w(t)   gust (m/s)
    db/dt    = 0                                   the dropsonde's mean-wind error (m/s), horizontal axes only
    dc/dt    = -c / T_c + sigma_c sqrt(2 / T_c) w  the GPS fixes' coloured error (m)

measured: the position error dp + c and the velocity error dv of the **raw GPS fixes** interpolated to the grid
(:meth:`~chute_env.sysid.flight.Flight.gps_fixes_on_grid`), with white noise (sigma_p, sigma_v). Not the smoothing
splines: a spline's error is correlated from one grid sample to the next, and a filter fed with it finds the
measurement noise at zero and tau at its bound. The vertical axis has no b: a constant vertical velocity error is
what the descent-rate factor k_CD0 explains, and a filter state would take it.

The gust is the scenario's turbulence model (:mod:`chute_env.turbulence`): at each grid sample, sigma_g and T are
the MIL-F-8785C light turbulence's sigma and length scale at the measured height (:func:`gust_scales`), sigma
times an estimated ``intensity``, crossed along the canopy's nearly vertical air-relative path at the crossing
rate (V + sigma) / L: along the path (the vertical axis) the longitudinal, first-order form with sigma_w and L_w;
across it (the horizontal axes) sigma_u and L_u, and a first-order form of the same variance and correlation time
stands in for the transverse second-order one (a documented approximation: the horizontal gusts enter the position
by their integral, which the two forms give alike at periods much longer than T). One Gauss-Markov process with a
constant T fitted instead finds T = 29 s where the path model has 14-76 s along the descent, and its k_CD0
intervals are 10 times narrower than the drop-to-drop spread (a test campaign): the low-frequency gust power sets
what one drop says about the descent rate.

The response times tau come from the compiled model (:func:`response_times`: its step response to a uniform
gust). The noise parameters (intensity, sigma_p, sigma_v, sigma_c, T_c, and sigma_b horizontally) are estimated by
maximizing the innovation likelihood on the residuals of the current model (:func:`fit_noise`), pooled over the
drops and per axis group (horizontal x and y together; vertical), and then held while the model parameters are
fitted: the relaxation of the filter-error method. With the noise held, the filter's gains do not depend on the
model parameters, so the negative log likelihood is half the sum of squared *whitened* innovations plus a
constant, and the innovations are a fixed linear map of the residuals: the model parameters are fitted by the
same bounded least squares as output error (:mod:`chute_env.sysid.fit`), on the whitened innovations instead of
the translational residuals.

The filter runs in :mod:`numba` (scalar sequential updates: the two measurement noises are independent): a drop of
330 grid samples costs about 0.4 ms, against tens of milliseconds for its replay; :mod:`filterpy` would cost a
Python call per sample, and the likelihood search calls the filter thousands of times. The transition matrices
are tabulated over the correlation time once per response time (Van Loan's exact discretization). The
Rauch-Tung-Striebel smoother (:func:`smoothed_wind`) gives the gusts the drop met: a measured wind profile, with
its uncertainty.

The linearization is about the replay, not the filtered state: an error model that is linear in the gust is exact
for the translation (the uniform-wind property of the model: a wind only carries the system) and first order for
the rest (descent rate's dependence on the vertical gust through the drag).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
from scipy import linalg, optimize, signal

from chute_env.sysid.flight import GRID_DT, Flight, payload_arm_u
from chute_env.turbulence import dryden_scales
from chute_env.wind import WindProfile

if TYPE_CHECKING:  # annotations only: replay imports residuals, which imports this module
    from chute_env.sysid.replay import ReplayOutput

AXES = ("x", "y", "z")
NS = 5
# (name, start, lower, upper) of each noise parameter of an axis group; log-space search inside the bounds
VERTICAL = (("intensity", 0.3, 0.005, 5.0), ("sigma_p", 1.0, 0.01, 20.0), ("sigma_v", 0.1, 0.001, 2.0),
            ("sigma_c", 1.0, 0.01, 20.0), ("time_c_s", 2.0, 0.5, 100.0))
HORIZONTAL = VERTICAL + (("sigma_b", 1.0, 0.01, 10.0),)
# The output-error channels the filter-error cost leaves out: the translational ones, which the innovations
# replace, and the tilt envelope, which gust-excited swings dominate and the filter does not model (a channel
# enters the likelihood only with a noise model: per-drop k_CD0 fits on a test campaign spread by 0.02 where the
# tilt channel alone claimed 0.0005). The yaw rate and the riser lengths, which turbulence hardly drives, stay
# with their output-error scales.
LEFT_OUT_CHANNELS = ("x", "y", "z", "vz", "vz_hp", "tilt")
# The axes whose innovations enter the parameters' likelihood: the vertical only. The horizontal filter runs (its
# noise is estimated, its smoothed gusts are the wind product), but its innovations stay out: on controlled drops
# they carry glide errors it does not model, and single excite drops of a development campaign fitted k_CD0 at
# 1.41 and 1.51 (truth 1.2) from them, with standard errors of 0.01; the vertical innovations alone scatter
# within their errors.
LIKELIHOOD_AXES = (2,)
T_GRID = np.geomspace(0.5, 5000.0, 801)  # gust correlation times (s) of the transition tables, 1.2 % apart


@dataclass(frozen=True)
class AxisNoise:
    """The noise of one axis group's error model (module docstring): the gust intensity as a fraction of the
    MIL-F-8785C light turbulence (its sigma and length scale at each altitude from
    :func:`chute_env.turbulence.dryden_scales`), the response time tau (s), the fixes' noise sigma_p (m) and
    sigma_v (m/s), the track's coloured error sigma_c (m) and its time T_c (s), the sonde error sigma_b (m/s)."""

    intensity: float
    tau_s: float
    sigma_p: float
    sigma_v: float
    sigma_c: float
    time_c_s: float
    sigma_b: float = 0.0


@dataclass(frozen=True)
class NoiseModel:
    """The error model's noise: one :class:`AxisNoise` for the horizontal axes, one for the vertical."""

    horizontal: AxisNoise
    vertical: AxisNoise

    def axis(self, k: int) -> AxisNoise:
        return self.vertical if k == 2 else self.horizontal

    def to_json(self) -> dict:
        return {"horizontal": asdict(self.horizontal), "vertical": asdict(self.vertical)}


@functools.lru_cache(maxsize=32)
def _gust_tables(tau_s: float, dt: float = GRID_DT) -> tuple[np.ndarray, np.ndarray]:
    """Transition F (m, 4, 4) and unit-intensity process noise Q (m, 4, 4) of the states (dp, dv, g, b) over dt
    for every correlation time of ``T_GRID``: Van Loan's exact discretization, once per response time."""
    f_tab, q_tab = np.empty((len(T_GRID), 4, 4)), np.empty((len(T_GRID), 4, 4))
    for i, t_g in enumerate(T_GRID):
        cont = np.zeros((4, 4))
        cont[0, 1] = 1.0
        cont[1, 1], cont[1, 2], cont[1, 3] = -1.0 / tau_s, 1.0 / tau_s, 1.0 / tau_s
        cont[2, 2] = -1.0 / t_g
        qc = np.zeros((4, 4))
        qc[2, 2] = 2.0 / t_g
        m = np.zeros((8, 8))
        m[:4, :4], m[:4, 4:], m[4:, 4:] = -cont, qc, cont.T
        e = linalg.expm(m * dt)
        f_tab[i] = e[4:, 4:].T
        q = f_tab[i] @ e[:4, 4:]
        q_tab[i] = 0.5 * (q + q.T)
    return f_tab, q_tab


def axis_model(a: AxisNoise, sigma_g: np.ndarray, time_g: np.ndarray, dt: float = GRID_DT) -> tuple:
    """The filter's per-step model of one axis from the gust's sigma (m/s) and correlation time (s) at every grid
    sample: (F (n, 4, 4), Q (n, 4, 4) of step k -> k + 1, phi_c, q_c of the track error, R (2,), P0 (5, 5))."""
    f_tab, q_tab = _gust_tables(float(a.tau_s), dt)
    dl = math.log(T_GRID[1] / T_GRID[0])
    idx = np.clip(np.rint(np.log(np.asarray(time_g) / T_GRID[0]) / dl).astype(int), 0, len(T_GRID) - 1)
    f = f_tab[idx]
    q = q_tab[idx] * (np.asarray(sigma_g) ** 2)[:, None, None]
    phi_c = math.exp(-dt / a.time_c_s)
    q_c = a.sigma_c**2 * (1.0 - phi_c**2)
    r = np.array([a.sigma_p**2, a.sigma_v**2])
    p0 = np.diag([a.sigma_p**2, a.sigma_v**2, float(np.asarray(sigma_g)[0]) ** 2, a.sigma_b**2, a.sigma_c**2])
    return f, q, phi_c, q_c, r, p0


@njit(cache=True)
def _dryden_table(h_agl: np.ndarray) -> np.ndarray:
    out = np.empty((len(h_agl), 6))
    for k in range(len(h_agl)):
        out[k] = dryden_scales(h_agl[k], 0)
    return out


def gust_scales(row: dict, k: int, intensity: float) -> tuple[np.ndarray, np.ndarray]:
    """(sigma (m/s), correlation time (s)) of the gust along axis k at every grid sample of a residual row: the
    MIL-F-8785C light turbulence at the measured height (``dryden_scales``) times ``intensity``, crossed along the
    canopy's nearly vertical air-relative path as in :mod:`chute_env.turbulence` (the vertical axis is along the
    path: sigma_w and L_w; the horizontal ones across it: sigma_u and L_u), decorrelating at the crossing rate
    (V + sigma) / L with V the measured descent rate."""
    if "_dryden" not in row:
        row["_dryden"] = _dryden_table(np.asarray(row["_h_agl"], dtype=float))
    spec = row["_dryden"]
    sig = intensity * (spec[:, 2] if k == 2 else spec[:, 0])
    length = spec[:, 5] if k == 2 else spec[:, 3]
    return sig, length / (np.maximum(np.asarray(row["_speed"]), 0.5) + sig)


def row_model(row: dict, k: int, a: AxisNoise) -> tuple:
    """:func:`axis_model` of axis k for a residual row."""
    return axis_model(a, *gust_scales(row, k, a.intensity))


@njit(cache=True, inline="always")
def _predict(s, p, ff, qq, tmp, s2):
    """s = F s, P = F P F' + Q in place (NS x NS loops, no temporaries)."""
    for i in range(NS):
        acc = 0.0
        for j in range(NS):
            acc += ff[i, j] * s[j]
        s2[i] = acc
    s[:] = s2
    for i in range(NS):
        for j in range(NS):
            acc = 0.0
            for a in range(NS):
                acc += ff[i, a] * p[a, j]
            tmp[i, j] = acc
    for i in range(NS):
        for j in range(NS):
            acc = qq[i, j]
            for a in range(NS):
                acc += tmp[i, a] * ff[j, a]
            p[i, j] = acc


@njit(cache=True, inline="always")
def _update(s, p, ph, yj, j, rj):
    """Scalar measurement update in place; measurement j = 0: position error dp + c (states 0 and 4), j = 1:
    velocity error dv (state 1). Returns (innovation, its variance)."""
    if j == 0:
        for i in range(NS):
            ph[i] = p[i, 0] + p[i, 4]
        sv = ph[0] + ph[4] + rj
        nu = yj - s[0] - s[4]
    else:
        for i in range(NS):
            ph[i] = p[i, 1]
        sv = ph[1] + rj
        nu = yj - s[1]
    for i in range(NS):
        s[i] += ph[i] / sv * nu
    for i in range(NS):
        for a in range(NS):
            p[i, a] -= ph[i] * ph[a] / sv
    return nu, sv


@njit(cache=True)
def _filter(y, f, q, phi_c, q_c, r, p0, keep: bool):
    """Kalman filter of one axis on measurements y (n, 2) (position, velocity error; NaN where missing) with the
    per-step model of :func:`axis_model`: whitened innovations (n, 2) (0 where missing), the negative log
    likelihood, and (with ``keep``) the filtered and predicted means and covariances for the smoother. Written out
    in loops over preallocated arrays: the likelihood search calls it thousands of times, and small-matrix
    temporaries cost more than the arithmetic."""
    n = y.shape[0]
    w = np.zeros((n, 2))
    s, s2, ph = np.zeros(NS), np.zeros(NS), np.zeros(NS)
    p = p0.copy()
    ff, qq, tmp = np.zeros((NS, NS)), np.zeros((NS, NS)), np.zeros((NS, NS))
    nll = 0.0
    m = n if keep else 1
    s_f, p_f = np.zeros((m, NS)), np.zeros((m, NS, NS))
    s_p, p_p = np.zeros((m, NS)), np.zeros((m, NS, NS))
    ff[4, 4], qq[4, 4] = phi_c, q_c
    for k in range(n):
        if k > 0:
            ff[:4, :4] = f[k - 1]
            qq[:4, :4] = q[k - 1]
            _predict(s, p, ff, qq, tmp, s2)
        if keep:
            s_p[k], p_p[k] = s, p
        for j in range(2):
            if np.isfinite(y[k, j]):
                nu, sv = _update(s, p, ph, y[k, j], j, r[j])
                w[k, j] = nu / math.sqrt(sv)
                nll += 0.5 * (nu * nu / sv + math.log(2.0 * math.pi * sv))
        if keep:
            s_f[k], p_f[k] = s, p
    return w, nll, s_f, p_f, s_p, p_p


def translational_errors(flight: Flight, out: ReplayOutput) -> dict[str, np.ndarray]:
    """The filter's inputs for one replay of ``flight``, as private residual-row entries: the raw fixes' position
    and velocity errors (``_e_pos``, ``_e_vel``, (n, 3) each) at the confluence point, not the container: the
    container's pendulum swing about it, which gusts re-excite and the replay cannot follow, is removed by
    kinematics (the IMU's attitude and rates for the fixes, the replay's own for the replay); ``_dw``, what the
    replay's velocity would gain at the measured altitude and heading (removed in :func:`axis_errors`, lagged by
    the response time); ``_live`` (the replay still flying), and where the gusts' scales are taken, ``_h_agl``
    and ``_speed``. Positions stay after the replay lands (landing early is an error the cost must see); the
    likelihood's :func:`horizon` ends before the replay lands almost always, so its jump at the touchdown, which
    the output-error channels avoid by carrying the replay on (:func:`~chute_env.sysid.residuals.channels`), is
    out of the cost."""
    n = len(flight.t)
    live = np.arange(n) < out.n_flying
    pos_fix, vel_fix = flight.gps_fixes_on_grid()
    if np.isfinite(flight.rates_b).all():
        arm_p, arm_v = payload_arm_u(flight.euler, flight.rates_b, flight.z_payload_m)
        pos_fix, vel_fix = pos_fix - arm_p, vel_fix - arm_v
        arm_p, arm_v = payload_arm_u(out.euler, out.rates_b, flight.z_payload_m)
        rep_p, rep_v = out.pos_u - arm_p, out.vel_u - arm_v
    else:
        rep_p, rep_v = out.pos_u, out.vel_u
    # The shear seen through the altitude error: the sonde wind at the measured altitude minus that at the
    # replay's. And the replay's horizontal velocity through the air, turned from its heading to the measured one:
    # a canopy glides along its heading, and after a few turns in turbulence the replay's heading is off by tens
    # of degrees, so its glide points elsewhere; kinematics, not a gust.
    w_rep = flight.sonde(rep_p[:, 2])[:, :2]
    air = rep_v[:, :2] - w_rep
    dpsi = out.euler[:, 2] - flight.euler[:, 2]  # yaw is clockwise (NED), the turn in ENU counter-clockwise
    c, s = np.cos(dpsi), np.sin(dpsi)
    turned = np.stack([c * air[:, 0] - s * air[:, 1], s * air[:, 0] + c * air[:, 1]], axis=1)
    dw = np.zeros((n, 3))
    dw[:, :2] = flight.sonde(pos_fix[:, 2])[:, :2] - w_rep + np.where(live[:, None], turned - air, 0.0)
    return {"_e_pos": pos_fix - rep_p if out.valid else np.full((n, 3), 5e3),
            "_e_vel": np.where(live[:, None], vel_fix - rep_v, np.nan) if out.valid else np.full((n, 3), 1e2),
            "_dw": dw, "_live": live, "_h_agl": flight.pos_u[:, 2] - flight.z_ground_msl,
            "_speed": np.abs(flight.vel_u[:, 2])}


def axis_errors(row: dict, k: int, tau_s: float) -> np.ndarray:
    """(n, 2) measured-minus-replay position and velocity error along axis k of a residual row (at the
    confluence point: :func:`translational_errors`), less the shear seen through the altitude
    error: the replay meets the sonde wind at its own altitude, and the wind difference ``_dw`` to the measured
    altitude reaches the velocity through the response time ``tau_s`` (first order, exact for the step) and the
    position as its integral. What remains is gust and sonde error, the filter's states; without the lag, the
    replay's own lag behind each kink of the sonde profile stays in, and the horizontal errors claim k_CD0 (which
    moves the replay's altitude) far beyond what the drops show."""
    dw = row["_dw"][:, k] if "_dw" in row else None
    if dw is None or not dw.any():
        return np.stack([row["_e_pos"][:, k], row["_e_vel"][:, k]], axis=1)
    a = math.exp(-GRID_DT / tau_s)
    lag = signal.lfilter([1.0 - a], [1.0, -a], dw)
    dp = np.concatenate([[0.0], np.cumsum(0.5 * (lag[1:] + lag[:-1]) * GRID_DT)])
    return np.stack([row["_e_pos"][:, k] - dp, row["_e_vel"][:, k] - lag], axis=1)


HORIZON_AGL_M = 150.0


def horizon(row: dict) -> int:
    """Grid samples the likelihood uses: those before the measured track first comes below ``HORIZON_AGL_M``
    above ground (its last 20-25 s). A sample that appears or vanishes as the replay's touchdown moves past it
    makes the cost jump with every parameter that moves the touchdown (a finite-difference Jacobian then reads a
    0.001 change of k_CD0 as decisive), and in turbulence a replay with the true parameters lands up to 13 s
    before the drop did (a test campaign at 0.3 of the MIL-spec intensity); a horizon fixed by the measurement,
    which the replay almost always outlives, keeps the cost smooth, and a replay that lands earlier still pays."""
    low = np.flatnonzero(np.asarray(row["_h_agl"]) < HORIZON_AGL_M)
    return max(1, int(low[0]) if low.size else len(row["_h_agl"]))


def _errors_to_horizon(row: dict, k: int, n_h: int, tau_s: float) -> np.ndarray:
    y = axis_errors(row, k, tau_s)
    y[n_h:] = np.nan
    return y


def innovations(row: dict, noise: NoiseModel) -> dict[str, np.ndarray]:
    """The likelihood's channels of a residual row: the whitened innovations of each axis of ``LIKELIHOOD_AXES``
    (``nu_z``; position and velocity interleaved, 0 where a measurement is missing), and the output-error
    channels it keeps, cut at the same :func:`horizon`."""
    n_h = horizon(row)
    out = {}
    for k in LIKELIHOOD_AXES:
        ax = AXES[k]
        a = noise.axis(k)
        w, *_ = _filter(_errors_to_horizon(row, k, n_h, a.tau_s), *row_model(row, k, a), False)
        out[f"nu_{ax}"] = w.ravel()
    for c, v in row.items():
        if not c.startswith("_") and c not in LEFT_OUT_CHANNELS:
            cut = v.copy()
            cut[n_h:] = np.nan
            out[c] = cut
    return out


def _group_nll(inputs: list[tuple], spec, logv: np.ndarray, tau_s: float) -> float:
    """Negative log likelihood of an axis group's (row, axis, measurements) ``inputs`` at the log noise ``logv``."""
    a = AxisNoise(tau_s=tau_s, **{name: math.exp(v) for (name, *_), v in zip(spec, logv, strict=True)})
    return sum(_filter(y, *row_model(r, k, a), False)[1] for r, k, y in inputs)


def fit_noise(rows: list[dict], tau_s: tuple[float, float], start: NoiseModel | None = None) -> NoiseModel:
    """The noise parameters of maximum innovation likelihood on the residual rows (module docstring): a bounded
    search in log space per axis group (L-BFGS-B, numerical gradient), from ``start`` or the spec's starts. The
    response times ``tau_s`` (horizontal, vertical; s) are the model's (:func:`response_times`), not searched:
    with tau free, a large slow gust and a small fast one explain a smooth velocity error alike, and the
    likelihood of one drop picks either."""
    groups = []
    for axes, spec, a0, tau in (((0, 1), HORIZONTAL, start and start.horizontal, tau_s[0]),
                                ((2,), VERTICAL, start and start.vertical, tau_s[1])):
        x0 = np.log([getattr(a0, name) if a0 else s0 for name, s0, *_ in spec])
        bounds = [(math.log(lo), math.log(hi)) for _, _, lo, hi in spec]
        # the measurements do not depend on the noise: taken once, not at every step of the search
        inputs = [(r, k, _errors_to_horizon(r, k, horizon(r), tau)) for r in rows for k in axes]
        sol = optimize.minimize(lambda v, inputs=inputs, spec=spec, tau=tau: _group_nll(inputs, spec, v, tau), x0,
                                method="L-BFGS-B", bounds=bounds)
        groups.append(AxisNoise(tau_s=tau, **{name: float(math.exp(v))
                                              for (name, *_), v in zip(spec, sol.x, strict=True)}))
    return NoiseModel(*groups)


STEP_WINDOW_S = 20.0


def response_times(flight: Flight, effects: tuple) -> tuple[float, float]:
    """(horizontal, vertical) time constants (s) of the container's velocity answering a uniform 1 m/s step of the
    air, from the compiled model: replays of ``flight`` with ``effects``, plus a wind offset east or an updraft
    column wide enough to be uniform over the first ``STEP_WINDOW_S``, differenced from the plain replay (so the
    start-up transient cancels) and fitted by 1 - exp(-t / tau). In a uniform wind the model is carried along
    exactly, so both responses tend to 1; the horizontal one carries the pendulum too, which the fit averages."""
    from chute_env.effects import EFFECTS
    from chute_env.sysid.replay import replay

    east = dataclasses.replace(flight, sonde=WindProfile(flight.sonde.z_msl, flight.sonde.w_xy + [1.0, 0.0]))
    updraft = (EFFECTS["vertical_air"], {"w_peak_mps": 1.0, "radius_m": 50_000.0, "x_m": float(flight.pos_u[0, 0]),
                                         "y_m": float(flight.pos_u[0, 1])})
    base, h, v = replay([flight, east], [(0, effects), (1, effects), (0, effects + (updraft,))])
    k = int(STEP_WINDOW_S / GRID_DT) + 1
    t = flight.t[:k] - flight.t[0]
    taus = np.geomspace(0.05, 60.0, 400)
    model = 1.0 - np.exp(-t[None, :] / taus[:, None])
    out = []
    for resp in (h.vel_u[:k, 0] - base.vel_u[:k, 0], v.vel_u[:k, 2] - base.vel_u[:k, 2]):
        out.append(float(taus[int(np.argmin(np.sum((model - resp[None, :]) ** 2, axis=1)))]))
    return out[0], out[1]


def smoothed_errors(row: dict, noise: NoiseModel) -> tuple[np.ndarray, np.ndarray]:
    """Rauch-Tung-Striebel smoothed error states of every axis: means (n, 3, 5) and covariances (n, 3, 5, 5),
    states (position error, velocity error, gust, sonde error, track error)."""
    n = len(row["_e_pos"])
    mean, cov = np.zeros((n, 3, NS)), np.zeros((n, 3, NS, NS))
    for k in range(3):
        model = row_model(row, k, noise.axis(k))
        _, _, s_f, p_f, s_p, p_p = _filter(axis_errors(row, k, noise.axis(k).tau_s), *model, True)
        s_s, p_s = s_f.copy(), p_f.copy()
        ff = np.zeros((NS, NS))
        for i in range(n - 2, -1, -1):
            ff[:4, :4], ff[4, 4] = model[0][i], model[2]
            c = p_f[i] @ ff.T @ np.linalg.pinv(p_p[i + 1])
            s_s[i] = s_f[i] + c @ (s_s[i + 1] - s_p[i + 1])
            p_s[i] = p_f[i] + c @ (p_s[i + 1] - p_p[i + 1]) @ c.T
        mean[:, k], cov[:, k] = s_s, p_s
    return mean, cov


def smoothed_wind(flight, row: dict, noise: NoiseModel) -> dict[str, np.ndarray]:
    """The wind the drop met, from the smoothed gusts: the sonde's mean wind plus the smoothed horizontal air error
    (gust + sonde error), and the vertical air velocity, each with its standard deviation; on the flight's grid
    (time, altitude of the measured track) up to the replay's touchdown. Columns: t, z, wx, wy, w_up (m/s, ENU)
    and sd_wx, sd_wy, sd_w_up."""
    n = int(np.count_nonzero(row["_live"]))
    keys = ("_e_pos", "_e_vel", "_dw", "_h_agl", "_speed")
    mean, cov = smoothed_errors({k: row[k][:n] for k in keys}, noise)
    z = flight.pos_u[:n, 2]
    sonde = flight.sonde(z)
    air = mean[:, :, 2] + mean[:, :, 3]
    sd_air = np.sqrt(np.clip(cov[:, :, 2, 2] + cov[:, :, 3, 3] + 2.0 * cov[:, :, 2, 3], 0.0, None))
    return {"t": flight.t[:n].copy(), "z": z.copy(), "wx": sonde[:, 0] + air[:, 0], "wy": sonde[:, 1] + air[:, 1],
            "w_up": air[:, 2], "sd_wx": sd_air[:, 0], "sd_wy": sd_air[:, 1], "sd_w_up": sd_air[:, 2]}
