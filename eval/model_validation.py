"""The model against the paper's and the field's numbers: a report that measures, for ``chute validate``.

Each function flies the simulator and returns what it measured; the acceptance tests assert on the same
measurements with the tolerances the issue states.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import welch

from chute_env.agents import make_controller
from chute_env.atmosphere import density
from chute_env.mass_properties import compute_mass_properties
from chute_env.params import SystemParams
from chute_env.rollout import run_scenario
from chute_env.scenario import load_scenario
from chute_env.simulator import DropSetup, Simulator
from chute_env.wind import WindProfile


def _fly(system, actions, until, *, z_ground=150.0, release_agl=1500.0) -> dict:
    setup = DropSetup(system=system, wind=WindProfile.uniform(0.0, 0.0), z_ground_msl=z_ground,
                      release_u=np.array([0.0, 0.0, z_ground + release_agl]))
    sim = Simulator()
    sim.reset([setup])
    while not sim.done[0] and (until is None or sim.t[0] < until - 1e-9):
        sim.step([actions(sim.t[0])])
    return sim.trajectory(0)


def descent_rates(system: SystemParams) -> dict:
    """Calm-air descent rate near sea level and at 2,600 m, with the rho^-1/2 prediction of their ratio."""
    tr = _fly(system, lambda t: 0, None, z_ground=0.0, release_agl=3000.0)
    low = (tr["z"] < 150.0) & (tr["z"] > 50.0)
    high = (tr["z"] < 2700.0) & (tr["z"] > 2500.0)
    v_sl, v_hi = -tr["vz"][low].mean(), -tr["vz"][high].mean()
    return {"sea_level_mps": float(v_sl), "at_2600m_mps": float(v_hi), "ratio": float(v_hi / v_sl),
            "ratio_rho_pred": math.sqrt(density(100.0) / density(2600.0))}


def _uncontrolled(n_drops: int, disturbance_deg: float, model: str, severity: str) -> list[dict]:
    """Trajectories of ``n_drops`` uncontrolled default drops (seeds 0..n-1) released at ``disturbance_deg`` of roll
    and pitch in turbulence of ``severity`` with the turbulence ``model`` (chute_env.turbulence)."""
    scen = load_scenario("default", {"release": {"roll_deg": disturbance_deg, "pitch_deg": disturbance_deg},
                                     "turbulence": {"model": model, "severity": severity}})
    sim = run_scenario(scen, make_controller("none"), list(range(n_drops)))
    return [sim.trajectory(i) for i in range(n_drops)]


def attitude_psd_peaks(n_drops: int = 16, disturbance_deg: float = 3.0, *, model: str = "path",
                       severity: str = "light") -> dict:
    """Peak frequency (Hz) of the Monte Carlo mean Welch spectrum of roll and pitch, uncontrolled default drops
    released at ``disturbance_deg`` of roll and pitch (0: exactly in trim, so the motion is turbulence-driven),
    in turbulence of ``severity`` with the turbulence ``model`` (chute_env.turbulence)."""
    trajectories = _uncontrolled(n_drops, disturbance_deg, model, severity)
    out = {}
    for channel in ("roll", "pitch"):
        spectra = []
        for tr in trajectories:
            fs = 1.0 / (tr["t"][2] - tr["t"][1])
            f, p = welch(tr[channel], fs=fs, nperseg=1024, nfft=8192, detrend="linear")
            spectra.append(p)
        out[f"{channel}_hz"] = float(f[np.argmax(np.mean(spectra, axis=0))])
    return out


def yaw_psd_peaks(n_drops: int = 16, *, model: str = "path", severity: str = "light", count: int = 3) -> list[float]:
    """The ``count`` strongest local maxima (Hz, 0.05-1 Hz) of the Monte Carlo mean Welch spectrum of the
    (unwrapped, linearly detrended) heading of uncontrolled drops released in trim; Table 3 lists 0.12, 0.22 and
    0.406 Hz for the real drop."""
    spectra = []
    for tr in _uncontrolled(n_drops, 0.0, model, severity):
        fs = 1.0 / (tr["t"][2] - tr["t"][1])
        f, p = welch(np.unwrap(tr["yaw"]), fs=fs, nperseg=1024, nfft=8192, detrend="linear")
        spectra.append(p)
    mean = np.mean(spectra, axis=0)
    band = (f >= 0.05) & (f <= 1.0)
    peaks = [i for i in np.flatnonzero(band)[1:-1] if mean[i] > mean[i - 1] and mean[i] >= mean[i + 1]]
    return sorted(float(f[i]) for i in sorted(peaks, key=lambda i: -mean[i])[:count])


def attitude_rms(n_drops: int = 16, *, model: str = "path", severity: str = "light") -> dict:
    """Median over uncontrolled drops released in trim of the RMS roll and pitch (deg) and of the RMS deviation of
    the descent rate from its linear trend (m/s), over the part of the drop more than 30 s after release."""
    roll, pitch, vz = [], [], []
    for tr in _uncontrolled(n_drops, 0.0, model, severity):
        m = tr["t"] > tr["t"][0] + 30.0
        roll.append(math.degrees(np.sqrt(np.mean(tr["roll"][m] ** 2))))
        pitch.append(math.degrees(np.sqrt(np.mean(tr["pitch"][m] ** 2))))
        v = tr["vz"][m]
        vz.append(float(np.std(v - np.polyval(np.polyfit(tr["t"][m], v, 1), tr["t"][m]))))
    return {"roll_deg": float(np.median(roll)), "pitch_deg": float(np.median(pitch)),
            "descent_rate_mps": float(np.median(vz))}


def yaw_in_transition(system: SystemParams) -> float:
    """Yaw (deg) accrued while riser 2 vents with riser 1 already vented, over the transition time: the paper's
    "while riser transition (4...5 s) yaw angle of 15...20 deg was accrued", the figure C_n^l is calibrated to."""
    return yaw_over_transition(system)["window_deg"]


def yaw_over_transition(system: SystemParams, after_s: float = 30.0) -> dict:
    """Yaw (deg) of one riser transition (riser 2 vents, riser 1 already vented): inside the transition window,
    and over the whole event, until ``after_s`` later (the yaw rate at the window's end decays over T_r)."""
    tau = system.control.transition_time_s
    tr = _fly(system, lambda t: 1 if t < 30 else 5, 30.0 + after_s + 1.0, release_agl=3000)
    t, yaw = tr["t"], np.unwrap(tr["yaw"])
    i0, i1, i2 = np.searchsorted(t, [30.0, 30.0 + tau, 30.0 + after_s])
    return {"window_deg": float(math.degrees(yaw[i1] - yaw[i0])),
            "whole_event_deg": float(math.degrees(yaw[i2] - yaw[i0]))}


def yaw_of_cycles(system: SystemParams, cycles: int = 3, hold_s: float = 15.0) -> list[float]:
    """Heading change (deg) of each transition while riser 2 is vented and refilled ``cycles`` times with riser 1
    vented throughout: Eq. 23's sign depends on the neighbours (l_1 - l_3), not on the direction of the transition,
    and C_n^l(l) is even about mid-transition, so every transition turns the same way by the same amount."""
    def action(t):
        k = int((t - 30.0) // hold_s)
        return 1 if t < 30.0 or k >= 2 * cycles or k % 2 else 5

    tr = _fly(system, action, 30.0 + 2 * cycles * hold_s + 0.5, release_agl=3000)
    t, yaw = tr["t"], np.unwrap(tr["yaw"])
    edges = np.searchsorted(t, 30.0 + hold_s * np.arange(2 * cycles + 1))
    return [float(math.degrees(yaw[b] - yaw[a])) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def drive(system: SystemParams, action: int) -> dict:
    """Steady horizontal air-relative speed over descent rate, and its direction (deg from north), in calm air."""
    tr = _fly(system, lambda t: action, 70.0, release_agl=3000.0)
    m = tr["t"] > 45.0
    vx, vy, vd = tr["vx"][m].mean(), tr["vy"][m].mean(), -tr["vz"][m].mean()
    return {"ratio": float(math.hypot(vx, vy) / vd), "direction_deg": float(math.degrees(math.atan2(vx, vy)) % 360)}


def validation_report(n_drops: int = 16) -> dict:
    system = SystemParams.default()
    mp = compute_mass_properties(system)
    return {
        "mass_properties": {"z_G_m": mp.z_g_m, "I_xx": mp.i_xx, "I_zz": mp.i_zz,
                            "paper": {"z_G_m": 20.19, "I_xx": 453156.13, "I_zz": 1677.30}},
        "descent": descent_rates(system) | {"expected_sea_level_mps": [8.0, 9.0]},
        "attitude_psd_peak": attitude_psd_peaks(n_drops) | {"paper_roll_hz": 0.109, "paper_pitch_hz": 0.112},
        "attitude_psd_peak_trim_start_path_turbulence": attitude_psd_peaks(n_drops, 0.0, model="path"),
        "attitude_psd_peak_aircraft_turbulence": attitude_psd_peaks(n_drops, model="aircraft"),
        "yaw_psd_local_peaks_hz": yaw_psd_peaks(n_drops),
        "attitude_rms_trim_start": {level: attitude_rms(n_drops, severity=level)
                                    for level in ("light", "moderate", "severe")},
        "yaw_in_transition_deg": yaw_in_transition(system),
        "yaw_whole_transition_event_deg": yaw_over_transition(system)["whole_event_deg"],
        "yaw_per_transition_of_vent_refill_cycles_deg": yaw_of_cycles(system),
        "yaw_expected_deg": [15.0, 20.0],
        "drive_one_riser": drive(system, 1),
        "drive_two_risers": drive(system, 5),
        "drive_ratio_parameter": system.control.drive_ratio,
    }
