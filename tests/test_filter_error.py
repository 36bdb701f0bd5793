"""The filter-error method's Kalman filter: against the dense Gaussian likelihood, on its own model's data, and the
smoothed wind of a drop against the true wind."""

import json

import numpy as np
import pytest

from chute_env.agents import make_controller
from chute_env.effects import parse_effect
from chute_env.scenario import load_scenario
from chute_env.synth import SensorConfig, write_synthetic_drop
from chute_env.sysid import filter_error as fe
from chute_env.sysid.fit import Dataset, Structure
from chute_env.sysid.flight import load_flight

AXIS = fe.AxisNoise(intensity=0.4, tau_s=0.8, sigma_p=1.5, sigma_v=0.1, sigma_c=0.5, time_c_s=3.0, sigma_b=0.7)


def _row(n: int) -> dict:
    """A descent from 1,100 m AGL at 6.5 m/s on the grid (to 27 m in 330 samples): where the gust scales are
    taken."""
    h = 1100.0 - 6.5 * 0.5 * np.arange(n)
    return {"_h_agl": h, "_speed": np.full(n, 6.5)}


def _full(model, k: int) -> tuple[np.ndarray, np.ndarray]:
    """5 x 5 transition and process noise of step k -> k + 1 of an axis model."""
    f, q, phi_c, q_c, *_ = model
    ff, qq = np.zeros((5, 5)), np.zeros((5, 5))
    ff[:4, :4], ff[4, 4], qq[:4, :4], qq[4, 4] = f[k], phi_c, q[k], q_c
    return ff, qq


def _simulate(model, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """States and measurements of an axis model itself (n steps)."""
    *_, r, p0 = model
    x = rng.multivariate_normal(np.zeros(fe.NS), p0)
    xs, ys = [], []
    for k in range(n):
        if k:
            ff, qq = _full(model, k - 1)
            x = ff @ x + rng.multivariate_normal(np.zeros(fe.NS), qq)
        xs.append(x)
        ys.append([x[0] + x[4] + rng.normal(0, np.sqrt(r[0])), x[1] + rng.normal(0, np.sqrt(r[1]))])
    return np.array(xs), np.array(ys)


def test_gust_scales_follow_the_mil_spec_along_the_descent():
    """Along the path: sigma_w and L_w; the length scale grows with height to 1,750 ft and the correlation time is
    L / (V + sigma)."""
    from chute_env.turbulence import dryden_scales

    row = _row(330)
    sig, t_g = fe.gust_scales(row, 2, 0.3)
    k = 100
    su, _, sw, lu, _, lw = dryden_scales(row["_h_agl"][k], 0)
    assert sig[k] == pytest.approx(0.3 * sw) and t_g[k] == pytest.approx(lw / (6.5 + 0.3 * sw))
    sig_h, t_h = fe.gust_scales(row, 0, 0.3)
    assert sig_h[k] == pytest.approx(0.3 * su) and t_h[k] == pytest.approx(lu / (6.5 + 0.3 * su))
    assert t_g[0] > 2 * t_g[-1]  # near the ground the eddies are small


def test_filter_likelihood_equals_the_dense_gaussian_likelihood():
    """The sequential filter's negative log likelihood, on a time-varying model, is that of the stacked
    measurements under the covariance the state-space model implies, computed without a filter."""
    rng = np.random.default_rng(1)
    n = 25
    model = fe.axis_model(AXIS, np.linspace(0.3, 0.8, n), np.linspace(60.0, 5.0, n))
    _, y = _simulate(model, n, rng)
    y[7, 1] = np.nan  # a missing velocity
    *_, r, p0 = model
    cov_x = [p0]
    for k in range(n - 1):
        ff, qq = _full(model, k)
        cov_x.append(ff @ cov_x[-1] @ ff.T + qq)
    h = np.array([[1.0, 0, 0, 0, 1.0], [0, 1.0, 0, 0, 0]])
    big = np.zeros((2 * n, 2 * n))
    for i in range(n):
        phi = np.eye(5)
        for j in range(i, n):
            if j > i:
                phi = _full(model, j - 1)[0] @ phi
            c = h @ phi @ cov_x[i] @ h.T  # cov(y_j, y_i), j >= i
            big[2 * j:2 * j + 2, 2 * i:2 * i + 2] = c
            big[2 * i:2 * i + 2, 2 * j:2 * j + 2] = c.T
        big[2 * i:2 * i + 2, 2 * i:2 * i + 2] += np.diag(r)
    v = y.ravel()
    ok = np.isfinite(v)
    c = big[np.ix_(ok, ok)]
    dense = 0.5 * (v[ok] @ np.linalg.solve(c, v[ok]) + np.linalg.slogdet(2 * np.pi * c)[1])
    w, nll, *_ = fe._filter(y, *model, False)
    assert nll == pytest.approx(dense, rel=1e-9)
    assert w[7, 1] == 0.0
    assert np.sum(w**2) == pytest.approx(v[ok] @ np.linalg.solve(c, v[ok]), rel=1e-9)


def _simulated_rows(count: int, seed: int) -> tuple[list[dict], list[np.ndarray]]:
    """Residual rows drawn from the error model itself (the same draw on all three axes' columns)."""
    rng = np.random.default_rng(seed)
    rows, states = [], []
    for _ in range(count):
        row = _row(330)
        x, y = _simulate(fe.row_model(row, 0, AXIS), 330, rng)
        row |= {"_e_pos": np.stack([y[:, 0]] * 3, axis=1), "_e_vel": np.stack([y[:, 1]] * 3, axis=1)}
        rows.append(row)
        states.append(x)
    return rows, states


def test_whitened_innovations_are_white_and_the_noise_is_recovered():
    rows, _ = _simulated_rows(6, 2)
    model = fe.NoiseModel(AXIS, AXIS)
    w = fe.innovations(rows[0], model)["nu_z"].reshape(-1, 2)[:fe.horizon(rows[0])]
    for j in range(2):
        assert np.std(w[:, j]) == pytest.approx(1.0, abs=0.12)
        assert abs(np.corrcoef(w[1:, j], w[:-1, j])[0, 1]) < 0.15
    ml = fe.fit_noise(rows, (AXIS.tau_s, AXIS.tau_s)).horizontal
    assert ml.intensity == pytest.approx(AXIS.intensity, rel=0.3)
    assert ml.sigma_p == pytest.approx(AXIS.sigma_p, rel=0.15)
    assert ml.sigma_v == pytest.approx(AXIS.sigma_v, rel=0.15)


def test_smoother_tracks_the_gust_within_its_stated_uncertainty():
    rows, states = _simulated_rows(1, 3)
    x = states[0]
    mean, cov = fe.smoothed_errors(rows[0], fe.NoiseModel(AXIS, AXIS))
    air = mean[:, 0, 2] + mean[:, 0, 3]
    sd = np.sqrt(cov[:, 0, 2, 2] + cov[:, 0, 3, 3] + 2 * cov[:, 0, 2, 3])
    err = air - (x[:, 2] + x[:, 3])
    assert np.sqrt(np.mean(err**2)) < 0.5 * np.std(x[:, 2] + x[:, 3])
    assert 0.85 < np.mean(np.abs(err) < 2 * sd) <= 1.0


def test_smoothed_wind_of_a_drop_corrects_the_sonde(tmp_path):
    """A drop in light turbulence, its sonde 1.5 m/s off east: the smoothed wind lies nearer the true mean wind
    than half the sonde's error (the rest is the gusts, which are wind too but not in the mean)."""
    sc = load_scenario("sysid")
    write_synthetic_drop(tmp_path / "d", sc, make_controller("none"), "none", 31,
                         sensors=SensorConfig(sonde_bias_std_mps=0.0, sonde_std_mps=0.0))
    log = tmp_path / "d"
    wind = (log / "wind.csv").read_text().splitlines()
    (log / "wind.csv").write_text("\n".join([wind[0]] + [
        ",".join([c[0], f"{float(c[1]) + 1.5:.3f}", *c[2:]]) for c in (w.split(",") for w in wind[1:])]) + "\n")
    truth = json.loads((log / "truth.json").read_text())["true_mean_wind"]
    f = load_flight(log)
    data = Dataset([f])
    row = data.residual_sets([Structure.base({})], errors=True)[0][0]
    tau = fe.response_times(f, Structure.base({}).effects())
    assert 0.2 < tau[1] < 2.0 and 0.2 < tau[0] < 10.0
    est = fe.smoothed_wind(f, row, fe.fit_noise([row], tau))
    true_wx = np.interp(est["z"], truth["z"], truth["wx"])
    sonde_err = np.sqrt(np.mean((f.sonde(est["z"])[:, 0] - true_wx) ** 2))
    assert sonde_err == pytest.approx(1.5, abs=0.1)
    assert np.sqrt(np.mean((est["wx"] - true_wx) ** 2)) < 0.5 * sonde_err


def test_smoothed_vertical_air_follows_a_thermal(tmp_path):
    """No turbulence, a 2 m/s thermal of radius 600 m over the target: the smoothed vertical air velocity follows
    the column the measured track crossed, within its stated uncertainty."""
    sc = load_scenario("sysid", {"turbulence": {"severity": "none"}})
    thermal = parse_effect("vertical_air:w_peak_mps=2.0,radius_m=600")
    write_synthetic_drop(tmp_path / "d", sc, make_controller("none"), "none", 33, effects=[thermal])
    f = load_flight(tmp_path / "d")
    row = Dataset([f]).residual_sets([Structure.base({})], errors=True)[0][0]
    est = fe.smoothed_wind(f, row, fe.fit_noise([row], fe.response_times(f, Structure.base({}).effects())))
    n = len(est["t"])
    r2 = np.sum(f.pos_u[:n, :2] ** 2, axis=1)
    h = f.pos_u[:n, 2] - f.z_ground_msl
    true_w = 2.0 * np.exp(-r2 / 600.0**2) * np.clip(h / 100.0, 0.0, 1.0)
    assert true_w.max() > 1.0  # the drop does cross the column
    err = est["w_up"] - true_w
    assert np.sqrt(np.mean(err**2)) < 0.3
    assert np.corrcoef(est["w_up"], true_w)[0, 1] > 0.8


def test_innovation_metric_is_not_swamped_by_the_gusts_and_sees_a_missing_thermal(tmp_path):
    """The held-out metric of both methods (pipeline._metrics): two drops in the `sysid` scenario's turbulence
    through a 3 m/s thermal, the noise fitted to the true structure's residuals. The true structure's vertical
    innovations have about unit RMS; without the thermal their mean square's excess over 1 is large, and the
    study counts it halved by the thermal (eval.sysid_study.innovation_halved)."""
    from chute_env.effects import EFFECTS
    from chute_env.eval.sysid_study import innovation_halved
    from chute_env.sysid.fit import Term
    from chute_env.sysid.pipeline import _metrics

    sc = load_scenario("sysid")
    thermal = parse_effect("vertical_air:w_peak_mps=3.0,radius_m=700")
    for k in range(2):
        write_synthetic_drop(tmp_path / f"d{k}", sc, make_controller("none"), "none", 41 + k, effects=[thermal])
    data = Dataset([load_flight(tmp_path / f"d{k}") for k in range(2)])
    eff = EFFECTS["vertical_air"]
    true = Structure.base({}).with_term(Term(eff, eff.values({"w_peak_mps": 3.0, "radius_m": 700.0}), ()))
    noise = fe.fit_noise(data.residual_sets([true], errors=True)[0], fe.response_times(data.flights[0], true.effects()))
    with_it, without = _metrics(data, [true, Structure.base({})], noise)
    assert 0.8 < with_it["innovation_rms"] < 1.2
    assert without["innovation_rms"] ** 2 - 1.0 > 2.0 * abs(with_it["innovation_rms"] ** 2 - 1.0) + 0.15
    assert innovation_halved(without, with_it) is True and innovation_halved(with_it, without) is None
