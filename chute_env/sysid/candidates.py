"""Candidate effects for attribution and where their fits start, read off the baseline residuals.

Each candidate is an effect of the library (or a user module) with the parameters to fit and a few starting
points. Library effects get starts from their signatures in the baseline residual (a Welch peak for breathing,
the extremum of the vertical-air equation error for a column, the riser whose telemetry disagrees for a PMA,
the mean yaw-moment equation error for a rigging bias, the measured tilt for a trim angle); an effect the
pipeline does not know starts from its defaults and from two seeded points inside its bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy.ndimage import uniform_filter1d

from chute_env.effects import EFFECTS, Effect
from chute_env.sysid.flight import GRID_DT, Flight
from chute_env.sysid.residuals import spectral_peak, tilt_envelope


@dataclass
class Candidate:
    effect: Effect
    free: tuple[str, ...]
    starts: list[dict[str, float]]  # full value dicts


def _clip(effect: Effect, values: dict) -> dict:
    """Defaults completed by ``values``, each clipped into its bounds."""
    full = {**effect.values({}), **values}
    return {k: float(np.clip(v, *effect.params[k].bounds)) for k, v in full.items()}


# Effects of the library that attribution never fits, and why. A temperature offset scales the density by
# T_ISA / (T_ISA + dT) at every altitude, and so the descent rate as a drag factor k_CD0 does: over a 1.5 km
# descent the two differ by 0.1 % of the descent rate, far below what turbulence leaves in it. A sonde that
# measures temperature gives it directly (the loader applies it); without one it is not identifiable.
NOT_FITTED = {"temperature_offset": "not identifiable from the flight: it changes the descent rate as k_CD0 does "
                                    "(0.1 % apart over the descent); measured instead where wind.csv has temperature_k",
              "payload_swing": "not fitted yet: its residual signature (the container's attitude and rates "
                               "against the canopy's) and its false-claim rate are unmeasured; synth-drop flies it"}


def library_candidates(flights: list[Flight], base_res: list[dict], eq_err: list[dict], seed: int = 0,
                       names=None) -> list[Candidate]:
    """Candidates for every registered effect (or those in ``names``), with starts from the baseline; never those
    in :data:`NOT_FITTED`, nor effects that act on the sensors only (the replay models no sensor, so their fit would
    be flat)."""
    out = []
    for name, eff in EFFECTS.items():
        if (names is not None and name not in names) or name in NOT_FITTED or not _acts_on_the_flight(eff):
            continue
        maker = _STARTS.get(name)
        cands = maker(eff, flights, base_res, eq_err) if maker else [_generic(eff, seed)]
        out.extend(cands)
    return out


def _acts_on_the_flight(eff: Effect) -> bool:
    cls = type(eff)
    return cls.modify_setup is not Effect.modify_setup or cls.modify_params is not Effect.modify_params


def _generic(eff: Effect, seed: int) -> Candidate:
    rng = np.random.default_rng(seed)
    starts = [eff.values({})]
    for _ in range(2):
        starts.append({k: float(rng.uniform(*p.bounds)) for k, p in eff.params.items()})
    return Candidate(eff, tuple(eff.params), starts)


def _breathing(eff, flights, base_res, eq_err):
    # The frequency must start within a fraction of 1/T of the truth or the fit locks onto a neighbouring
    # alias: scan it finely by linear regression of the high-passed vz residual on sin/cos (no replays needed).
    peaks = [spectral_peak(r["vz_hp"]) for r in base_res]
    f0 = float(np.median([p["peak_hz"] for p in peaks if p["peak_hz"]] or [0.15]))
    t = np.concatenate([f.t for f in flights])
    e = np.concatenate([np.nan_to_num(r["vz_hp"]) for r in base_res])
    vz = float(np.mean(np.abs(np.concatenate([f.vel_u[:, 2] for f in flights]))))
    best = (0.0, f0, 0.0, 0.0)
    for ff in np.arange(max(0.02, f0 - 0.03), f0 + 0.03, 0.0005):
        x = np.column_stack([np.sin(2 * np.pi * ff * t), np.cos(2 * np.pi * ff * t)])
        c, *_ = np.linalg.lstsq(x, e, rcond=None)
        gain = float(np.sum((x @ c) ** 2))
        if gain > best[0]:
            best = (gain, ff, float(np.hypot(*c)), float(math.atan2(c[1], c[0])))
    _, ff, amp_vz, phase = best
    # quasi-steady: vz ~ -sqrt(W / C_D) so a relative drag change a moves vz by +a |vz| / 2, in phase
    amp = 2.0 * amp_vz / max(vz, 1.0)
    starts = [_clip(eff, {"amplitude": a, "frequency_hz": ff, "phase_rad": phase}) for a in (amp, 1.5 * amp)]
    return [Candidate(eff, ("amplitude", "frequency_hz", "phase_rad"), starts)]


def _vertical_air(eff, flights, base_res, eq_err):
    # Start at the strongest up- and downdraft of every drop's smoothed vertical-air equation error, and at the
    # column fitted to the equation error at the prior's drag (a broad column the baseline took into k_CD0).
    starts = []
    for f, e in zip(flights, eq_err, strict=True):
        w = uniform_filter1d(e["w_missing"] - np.median(e["w_missing"]), int(20 / GRID_DT), mode="nearest")
        for k in (int(np.argmax(w)), int(np.argmin(w))):
            for radius in (400.0, 1000.0, 2500.0):
                starts.append(_clip(eff, {"w_peak_mps": w[k] if abs(w[k]) > 0.3 else math.copysign(1.0, w[k]),
                                          "radius_m": radius, "x_m": f.pos_u[k, 0], "y_m": f.pos_u[k, 1]}))
    if all("w_missing_at_prior" in e for e in eq_err):
        starts.append(_clip(eff, column_from_equation_error(flights, [e["w_missing_at_prior"] for e in eq_err],
                                                            eff)))
    return [Candidate(eff, ("w_peak_mps", "radius_m", "x_m", "y_m"), starts)]


def column_from_equation_error(flights: list[Flight], w_missing: list[np.ndarray], eff: Effect) -> dict:
    """The Gaussian column w_peak exp(-(r/R)^2) (``chute_env.wind``) that best fits the vertical air the measured
    descent needs (``w_missing`` per drop, on the flight's grid), by least squares over the drops' positions: the
    equation-error estimate (no replay). The samples are 20-s means every 2 s above 150 m over the ground, where
    the column is not tapered and the gusts are partly averaged. Used at the prior's k_CD0, it finds a column
    broad enough to cover every drop, which the output-error baseline reads as a drag factor (fresh study seed
    7200: a -4.2 m/s downdraft of radius 1,460 m, baseline k_CD0 0.67 for the paper's 1.2)."""
    xs, ws = [], []
    for f, w in zip(flights, w_missing, strict=True):
        wm = uniform_filter1d(w, int(20 / GRID_DT), mode="nearest")
        keep = np.flatnonzero(f.pos_u[:, 2] - f.z_ground_msl > 150.0)[:: int(2 / GRID_DT)]
        xs.append(f.pos_u[keep, :2])
        ws.append(wm[keep])
    xy, w = np.concatenate(xs), np.concatenate(ws)
    if len(w) < 8:
        return {}
    lo = [eff.params[k].bounds[0] for k in ("w_peak_mps", "radius_m", "x_m", "y_m")]
    hi = [eff.params[k].bounds[1] for k in ("w_peak_mps", "radius_m", "x_m", "y_m")]

    def resid(p):
        return p[0] * np.exp(-np.sum((xy - p[2:]) ** 2, axis=1) / p[1] ** 2) - w

    centre = xy.mean(axis=0)
    best = None
    for radius in (400.0, 1000.0, 2500.0):
        for c in (centre, xy[int(np.argmax(np.abs(w)))]):
            p0 = np.clip([float(np.mean(w)) or 0.1, radius, *c], lo, hi)
            sol = optimize.least_squares(resid, p0, bounds=(lo, hi), x_scale=[1.0, radius, radius, radius])
            if best is None or sol.cost < best.cost:
                best = sol
    return dict(zip(("w_peak_mps", "radius_m", "x_m", "y_m"), map(float, best.x), strict=True))


def _pma(eff, flights, base_res, eq_err):
    err = np.zeros(4)
    for r in base_res:
        for k in range(4):
            if f"l{k + 1}" in r:
                err[k] += np.nansum(r[f"l{k + 1}"] ** 2)
    risers = [int(np.argmax(err)) + 1] if err.any() else [1, 2, 3, 4]
    out = []
    for riser in risers:
        starts = [_clip(eff, {"riser": riser, "tau_factor": tf, "drive_factor": 1.0}) for tf in (0.6, 1.8, 3.0)]
        out.append(Candidate(eff, ("tau_factor", "drive_factor"), starts))
    return out


def _yaw_bias(eff, flights, base_res, eq_err):
    cn = [float(np.nanmedian(e["cn_missing"])) for e in eq_err if "cn_missing" in e]
    cn0 = float(np.clip(np.median(cn), -2.5e-3, 2.5e-3)) if cn else 0.0
    return [Candidate(eff, ("cn0",), [{"cn0": cn0}, {"cn0": 0.0}])]


def _control_drag(eff, flights, base_res, eq_err):
    return [Candidate(eff, ("d1", "d2"), [{"d1": -0.05, "d2": -0.1}, {"d1": 0.05, "d2": 0.1}])]


def _pendulum(eff, flights, base_res, eq_err):
    tilt = float(np.median(np.concatenate([tilt_envelope(f.euler) for f in flights])))
    trim = float(np.clip(math.degrees(tilt), 2.0, 30.0))
    starts = [{"cn_alpha_per_rad": c, "trim_deg": trim} for c in (0.3, 1.0)]
    return [Candidate(eff, ("cn_alpha_per_rad", "trim_deg"), starts)]


_STARTS = {"breathing": _breathing, "vertical_air": _vertical_air, "pma_asymmetry": _pma,
           "rigging_yaw_bias": _yaw_bias, "control_drag": _control_drag,
           "pendulum_instability": _pendulum}
