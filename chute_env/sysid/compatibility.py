"""Data compatibility: the sensors' clocks against each other, estimated with their uncertainty before any fit.

Flight-test practice checks the kinematic consistency of the sensors before it identifies anything (Jategaonkar,
Flight Vehicle System Identification, ch. 10): a time shift between two sensors that is not removed is fitted as
dynamics. Two shifts matter for a parachute log, both found by aligning a signal with a reference that comes from
another sensor (the telemetry clock is the reference of the commands and of the riser lengths):

* **IMU clock against telemetry** (IMU stamp = true time + offset): the measured yaw rate against the yaw rate the
  riser telemetry implies through Eq. 23 (:func:`estimate_imu_offset`); only drops with riser activity have one.
* **GPS latency against the IMU** (GPS stamp = true time + latency): where the log has accelerometers, the GPS
  velocity against the velocity their specific force integrates to (the flight-test kinematic consistency check);
  otherwise from the swing: the container's horizontal velocity swings
  with the pendulum (Table 3: about 0.11 Hz), and its swing part is the IMU's ``R_ub (omega_b x r_pl)``, the
  velocity of the container about the confluence point from the IMU attitude and rates alone. The canopy's own
  velocity varies slowly (it moves with the air and a large apparent mass), so both high-passed signals carry the
  swing, and the lag that aligns them is the GPS latency against the IMU clock. Model-free: no aerodynamic
  coefficient enters.

The rate gyros' biases are checked the same way, against the IMU's own attitude (:func:`estimate_gyro_bias`):
reported with their uncertainty and significance, not removed (docs/sysid.md, section 1).

Each estimate carries a delete-one-segment jackknife standard error (the flight cut into ``SEGMENTS`` pieces; the
lag re-estimated with each piece left out), and the significance rule is one sentence: **a time shift is applied
only when its alignment correlation is at least ``MIN_CORR`` and it differs from zero by more than ``Z_APPLY``
standard errors**; otherwise it is reported and left alone.

One IMU rides every drop of a campaign, so its clock is judged over the campaign as well
(:func:`campaign_imu_offset`): where the drops' estimates agree (a chi-squared homogeneity test), their weighted
mean is the campaign's offset, and a drop whose own estimate is not significant (or that has none) and does not
contradict a significant campaign offset is aligned by it. A drop left on an IMU clock that is off by its offset
would also have the offset read as GPS latency against that clock, and applied (seed 7942, 0.3 of the MIL-spec
level: +0.108 +- 0.102 s left alone, then a -0.118 +- 0.038 s GPS "latency" removed from a GPS that had none); the
GPS latency is therefore judged against the telemetry clock, the IMU clock's error added
(:func:`gps_against_telemetry`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy import stats

from chute_env.sysid.flight import GRID_DT, HIGHPASS_S, Flight, highpass, payload_arm_u

if TYPE_CHECKING:  # annotations only
    from chute_env.sysid.replay import ReplayOutput

SEGMENTS = 8
Z_APPLY = 3.0  # 2 applied a -0.10 +- 0.045 s GPS latency to a drop that had none (development seed 8)
MIN_CORR = 0.85  # chosen on development seeds 100-105 (uncontrolled drops' swing lags reach 0.75, biased)
MAX_LAG_S = 2.0
LAG_STEP_S = 0.01
SWING_HIGHPASS_S = 20.0  # s: keeps the 9-s pendulum, drops the drift with the wind
HOMOGENEITY_P = 0.01  # the drops' IMU clock estimates are pooled unless their chi-squared spread is this unlikely
# The reference yaw rate's own error does not average out over a campaign's drops: with no offset, the campaign
# means of development seeds 7960-7979 (0.3 of the MIL-spec level) scattered 0.018 s RMS about -0.010 s against a
# median stated error of 0.011 s; the floor is the quadrature difference.
SYSTEMATIC_S = 0.015
# Nor does the jackknife see how far one drop's reference departs from its yaw rate: with the spline weights chosen
# over the whole log (sessions 36-37), the estimates of development seeds 20-39 (excited drops, offsets +0.12 and
# -0.4 s) erred by 0.030 s RMS, 1.69 times their jackknife errors, the same on both offsets (a drop's own error,
# not noise); the floor added in quadrature to each drop's brings that ratio to 1 (0.0188 s measured).
DROP_SYSTEMATIC_S = 0.019


@dataclass(frozen=True)
class TimeShift:
    """One sensor clock estimate: ``value_s`` (s), its jackknife ``se_s``, the alignment correlation, and whether
    it was applied (the module's significance rule); ``reason`` says why not when it was not. ``pooled_from``: 0
    for the drop's own estimate, else the number of drops whose estimates gave the campaign's value applied here
    (:func:`campaign_imu_offset`; ``reason`` then holds the drop's own). ``reference``: what the sensor was
    aligned against (a GPS latency: "accelerometers", "swing", "swing and replay glide"; an IMU clock: "");
    ``alignment_se_s``: a GPS latency's alignment error alone, where ``se_s`` adds the IMU clock's
    (:func:`gps_against_telemetry`)."""

    value_s: float
    se_s: float
    corr: float
    applied: bool
    reason: str = ""
    pooled_from: int = 0
    reference: str = ""
    alignment_se_s: float | None = None

    def to_json(self) -> dict:
        """The fields, with ``se_s`` null when nothing was estimated (JSON has no infinity)."""
        return asdict(self) | {"se_s": self.se_s if math.isfinite(self.se_s) else None}



def _peak(lags: np.ndarray, corr: np.ndarray) -> float:
    """Lag of the correlation maximum, refined by a parabola through its neighbours."""
    k = int(np.argmax(corr))
    d = float(lags[k])
    if 0 < k < len(lags) - 1:
        c0, c1, c2 = corr[k - 1], corr[k], corr[k + 1]
        den = c0 - 2 * c1 + c2
        if den < 0:
            d += 0.5 * (c0 - c2) / den * (lags[1] - lags[0])
    return d


def lag_estimate(measured_at, reference: np.ndarray, t: np.ndarray, *, max_lag_s: float = MAX_LAG_S,
                 highpass_s: float = HIGHPASS_S) -> tuple[float, float, float]:
    """(lag (s), jackknife standard error (s), correlation at the lag) that best aligns ``measured_at(t + lag)``
    with ``reference`` on the grid ``t``. ``measured_at`` evaluates the measured signal (1-D or (n, k)) at any
    times; ``reference`` is already high-passed. Both are high-passed over ``highpass_s`` and compared on the
    core that every lag reaches."""
    ref = reference if reference.ndim == 2 else reference[:, None]
    n = len(t)
    edge = int(max_lag_s / GRID_DT) + 1
    core = slice(edge, n - edge)
    if n - 2 * edge < 4 * SEGMENTS:
        return 0.0, math.inf, 0.0
    r = ref[core]
    seg = np.array_split(np.arange(r.shape[0]), SEGMENTS)
    lags = np.arange(-max_lag_s, max_lag_s + 1e-9, LAG_STEP_S)
    # per lag and segment: the sums the correlation needs, so every leave-one-out estimate is a subtraction
    mr = np.empty((len(lags), SEGMENTS))
    mm = np.empty((len(lags), SEGMENTS))
    rr = np.array([np.sum(r[s] ** 2) for s in seg])
    for k, d in enumerate(lags):
        m = np.asarray(measured_at(t + d), dtype=float)
        m = m if m.ndim == 2 else m[:, None]
        m = np.stack([highpass(m[:, j], highpass_s) for j in range(m.shape[1])], axis=1)[core]
        mr[k] = [np.sum(m[s] * r[s]) for s in seg]
        mm[k] = [np.sum(m[s] ** 2) for s in seg]

    def corr_of(keep):
        return mr[:, keep].sum(axis=1) / np.sqrt(mm[:, keep].sum(axis=1) * rr[keep].sum() + 1e-30)

    full = corr_of(np.ones(SEGMENTS, dtype=bool))
    d = _peak(lags, full)
    loo = []
    for j in range(SEGMENTS):
        keep = np.ones(SEGMENTS, dtype=bool)
        keep[j] = False
        loo.append(_peak(lags, corr_of(keep)))
    loo = np.array(loo)
    se = math.sqrt((SEGMENTS - 1) / SEGMENTS * float(np.sum((loo - loo.mean()) ** 2)))
    return d, max(se, LAG_STEP_S / math.sqrt(12.0)), float(np.interp(d, lags, full))


def judge(value: float, se: float, corr: float) -> TimeShift:
    """The module's significance rule applied to one estimate."""
    if corr < MIN_CORR:
        return TimeShift(value, se, corr, False, f"alignment correlation {corr:.2f} < {MIN_CORR}")
    if abs(value) <= Z_APPLY * se:
        return TimeShift(value, se, corr, False, f"|{value:+.3f}| s within {Z_APPLY:g} standard errors "
                                                  f"({se:.3f} s) of zero: not significant")
    return TimeShift(value, se, corr, True)


def estimate_gps_latency(flight: Flight, out: ReplayOutput | None = None) -> TimeShift:
    """GPS latency against the IMU clock, judged by the rule. With accelerometers, by kinematic consistency: the
    GPS velocity against the velocity the IMU's specific force integrates to (:meth:`Flight.inertial_velocity`),
    all three axes, both high-passed over ``SWING_HIGHPASS_S`` (which takes out the integration constant and the
    biases' ramp). Model-free and whole: the swing, the gusts' push and the glide the commands cause are all in
    both. Without them, or where their alignment (the three axes together or any one alone) is weaker than
    ``MIN_CORR``, an axis or frame error the reason names, from the pendulum swing (module docstring); with a
    replay ``out`` on the telemetry clock, the confluence point's velocity (the glide the commands cause, which
    the IMU's rates cannot see) is taken from it and added to the reference."""
    kinematic = None
    if flight.has_accelerometers:
        vel = flight.inertial_velocity()
        kinematic = replace(_latency(flight, vel, 3), reference="accelerometers")
        # every axis on its own as well: two swapped axes still align on the third
        axes = [_latency(flight, vel, 1, axis=k).corr for k in range(3)]
        if kinematic.corr >= MIN_CORR and min(axes) >= MIN_CORR:
            return kinematic
        # judged again at its worst correlation: without rates to fall back on, it is what is reported
        kinematic = replace(judge(kinematic.value_s, kinematic.se_s, min([kinematic.corr, *axes])),
                            reference="accelerometers")
    if not np.isfinite(flight.rates_b).all():
        if kinematic is not None:
            return kinematic
        return TimeShift(0.0, math.inf, 0.0, False, "no body rates: the swing velocity needs them", reference="swing")
    z_pl = flight.z_payload_m
    ref = payload_arm_u(flight.euler, flight.rates_b, z_pl)[1][:, :2]
    if out is not None:
        n = min(out.n_flying, len(flight.t))
        glide = out.vel_u - payload_arm_u(out.euler, out.rates_b, z_pl)[1]
        ref[:n] += glide[:n, :2]
        ref = ref[:n]
    swing = replace(_latency(flight, ref, 2), reference="swing" if out is None else "swing and replay glide")
    if kinematic is not None:  # accelerometers that do not match the GPS: a frame or axis error, said so
        return replace(swing, reason=swing.reason + ("; " if swing.reason else "") + "the accelerometers align with "
                       f"the GPS velocity at correlation {kinematic.corr:.2f} only on their worst axis (their axes?): "
                       "the swing used")
    return swing


def imu_clock_error_s(imu: TimeShift) -> float:
    """How far the IMU clock may be off the telemetry's once ``imu`` is applied or not (s, one standard error):
    applied, its standard error; left alone, its own estimate's distance from zero and error together
    (hypot(value, se)); infinite where it has none."""
    return imu.se_s if imu.applied else math.hypot(imu.value_s, imu.se_s)


def gps_against_telemetry(gps: TimeShift, imu: TimeShift) -> TimeShift:
    """The GPS latency judged against the telemetry clock, the clock of the commands a replay flies: the alignment
    measures the GPS behind the IMU as it stands, so the IMU clock's own error (:func:`imu_clock_error_s`) is
    added in quadrature to the alignment's before the rule. Where the IMU clock has no estimate at all (no riser
    activity, no campaign offset), neither has the GPS against the telemetry: reported, not applied. ``se_s`` is
    the combined error (the alignment's where not judged); ``alignment_se_s`` the alignment's alone."""
    if not math.isfinite(gps.se_s):
        return gps
    se = math.hypot(gps.se_s, imu_clock_error_s(imu))
    if not math.isfinite(se):
        return replace(gps, applied=False, alignment_se_s=gps.se_s,
                       reason=f"{gps.value_s:+.3f} +- {gps.se_s:.3f} s behind the IMU, whose clock has no estimate "
                              f"against the telemetry: not judged")
    return replace(judge(gps.value_s, se, gps.corr), reference=gps.reference, alignment_se_s=gps.se_s)


def _latency(flight: Flight, ref: np.ndarray, axes: int, *, axis: int = 0) -> TimeShift:
    """The lag that aligns the GPS velocity's components ``axis`` .. ``axis + axes - 1`` with the same columns of
    the velocity ``ref`` on the grid, both high-passed over ``SWING_HIGHPASS_S``, judged by the rule."""
    cols = slice(axis, axis + axes)
    ref = np.stack([highpass(c, SWING_HIGHPASS_S) for c in ref[:, cols].T], axis=1)
    d, se, c = lag_estimate(lambda tt: flight.gps_velocity_at(tt)[:, cols], ref, flight.t[:len(ref)],
                            highpass_s=SWING_HIGHPASS_S)
    return judge(d, se, c)


def estimate_imu_offset(flight: Flight, out: ReplayOutput) -> TimeShift:
    """The IMU clock against GPS/telemetry time (IMU stamp = true time + offset), judged by the module's rule.

    The yaw rate answers the riser transitions within a second (Eq. 23: the dynamic-asymmetry moment, damped in
    T_r) and turbulence hardly drives it, so a yaw rate computed on the telemetry clock is a clean reference: from
    the riser telemetry through Eq. 23 (dr/dt = c C_n(l) - r / T_r; the scale c does not matter) when the log has
    it, else the replay ``out``'s. Only drops with riser activity have one. Its error is the jackknife's with
    ``DROP_SYSTEMATIC_S`` in quadrature."""
    from chute_env.aerodynamics import yaw_asymmetry_coefficient

    rate_spl = flight.rate_splines
    if rate_spl is None:
        return TimeShift(0.0, math.inf, 0.0, False, "no body rates")
    if not flight.controlled:
        return TimeShift(0.0, math.inf, 0.0, False, "no riser activity to align the yaw rate with")
    n = min(out.n_flying, len(flight.t))
    if flight.lbar is not None:
        c = flight.system.control
        cn = np.array([yaw_asymmetry_coefficient(lb, c.yaw_moment_peak) for lb in flight.lbar[:n]])
        decay = math.exp(-GRID_DT / c.yaw_damping_time_s)
        r_ref = np.zeros(n)
        for k in range(1, n):
            r_ref[k] = decay * r_ref[k - 1] + 0.5 * GRID_DT * (cn[k] + cn[k - 1])
    else:
        r_ref = out.rates_b[:n, 2]
    d, se, corr = lag_estimate(rate_spl[2], highpass(r_ref), flight.t[:n])
    return judge(d, math.hypot(se, DROP_SYSTEMATIC_S), corr)


GYRO_AXES = ("p", "q", "r")
MAX_PITCH_RAD = math.radians(60.0)  # the Euler kinematics' 1 / cos(pitch) grows without bound towards 90 deg
# The attitude spline's rate against the rate spline leaves an error the jackknife does not see: with no bias, the
# estimates of development seeds 8200-8204 (30 drops, 90 axes, 0.3 of the MIL-spec level) scattered 1.9e-4 rad/s
# RMS, 1.23 times their stated errors (1.33 at 1.0), and 2 and 4 of 90 passed the rule; added in quadrature.
GYRO_SYSTEMATIC_RADPS = 2e-4


@dataclass(frozen=True)
class GyroBias:
    """One rate gyro's bias (rad/s, measured = true + bias) with its jackknife ``se_radps``, whether it is
    significant (the module's rule: more than ``Z_APPLY`` standard errors from zero), and why not. Reported, not
    removed from the rates (docs/sysid.md, section 1: removing them was tried in session 26)."""

    axis: str
    value_radps: float
    se_radps: float
    significant: bool
    reason: str = ""

    def to_json(self) -> dict:
        return asdict(self) | {"se_radps": self.se_radps if math.isfinite(self.se_radps) else None}


def estimate_gyro_bias(flight: Flight) -> list[GyroBias]:
    """The rate gyros' biases by kinematic consistency with the IMU's own attitude: d/dt (roll, pitch, yaw) =
    W (omega_measured - b) (Eq. 8's angles, :func:`chute_env.frames.euler_rate_matrix`), so b is the least-squares
    solution of W b = W omega_measured - d/dt(angles) over the drop (samples with |pitch| under 60 deg), with a
    delete-one-segment jackknife error (``GYRO_SYSTEMATIC_RADPS`` in quadrature), each axis judged by the rule. A
    constant attitude bias drops out of the angles' rate; the attitude's noise and the rates' average out over a
    descent. Model-free: no coefficient enters."""
    if not np.isfinite(flight.rates_b).all():
        return [GyroBias(a, 0.0, math.inf, False, "no body rates") for a in GYRO_AXES]
    w, mismatch = flight.attitude_rate_consistency()
    keep = np.flatnonzero(np.abs(flight.euler[:, 1]) < MAX_PITCH_RAD)
    if len(keep) < 4 * SEGMENTS:
        return [GyroBias(a, 0.0, math.inf, False, f"{len(keep)} samples with |pitch| < 60 deg") for a in GYRO_AXES]

    def solve(idx):
        return np.linalg.lstsq(w[idx].reshape(-1, 3), mismatch[idx].ravel(), rcond=None)[0]

    b = solve(keep)
    parts = np.array_split(keep, SEGMENTS)
    loo = np.array([solve(np.concatenate(parts[:j] + parts[j + 1:])) for j in range(SEGMENTS)])
    se = np.hypot(np.sqrt((SEGMENTS - 1) / SEGMENTS * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0)),
                  GYRO_SYSTEMATIC_RADPS)
    out = []
    for a, v, e in zip(GYRO_AXES, b, se, strict=True):
        ok = abs(v) > Z_APPLY * e
        out.append(GyroBias(a, float(v), float(e), bool(ok), "" if ok else
                            f"|{v:+.2e}| rad/s within {Z_APPLY:g} standard errors ({e:.1e}) of zero: not significant"))
    return out


def campaign_imu_offset(estimates: list[TimeShift]) -> tuple[list[TimeShift], dict | None]:
    """The IMU clock over a campaign's drops (one IMU, one clock offset): the drops' own estimates
    (:func:`estimate_imu_offset`), with the campaign's applied where a drop's own is not significant, and the
    campaign estimate (None when fewer than two drops have one).

    Pooled are the estimates that pass the correlation half of the rule (their alignment is a yaw-rate match);
    their inverse-variance weighted mean is the campaign's offset, its standard error scaled up by the Birge ratio
    sqrt(chi^2 / dof) when the spread exceeds the stated errors (each drop's includes ``DROP_SYSTEMATIC_S``) and
    combined with the reference's systematic error ``SYSTEMATIC_S``,
    which more drops do not reduce. The campaign's offset applies when the estimates are homogeneous
    (chi-squared p at least ``HOMOGENEITY_P``: one clock, not several) and the mean passes the module's rule, to
    every drop whose own estimate is not significant and does not contradict it by more than ``Z_APPLY`` combined
    errors: those whose alignment was too weak to pool, and those without one (no riser activity), take the
    campaign's clock too."""
    pool = [i for i, e in enumerate(estimates) if math.isfinite(e.se_s) and e.corr >= MIN_CORR]
    if len(pool) < 2:
        return list(estimates), None
    x = np.array([estimates[i].value_s for i in pool])
    w = 1.0 / np.array([estimates[i].se_s for i in pool]) ** 2
    mean = float(np.sum(w * x) / np.sum(w))
    chi2 = float(np.sum(w * (x - mean) ** 2))
    dof = len(pool) - 1
    p = float(stats.chi2.sf(chi2, dof))
    se = math.sqrt(max(1.0, chi2 / dof) / float(np.sum(w)) + SYSTEMATIC_S**2)
    applies = p >= HOMOGENEITY_P and abs(mean) > Z_APPLY * se
    campaign = {"value_s": mean, "se_s": se, "drops": len(pool), "chi2_p": p, "applied": applies}
    out = list(estimates)
    if applies:
        for i, e in enumerate(estimates):
            finite = math.isfinite(e.se_s)
            if e.applied or (finite and abs(e.value_s - mean) > Z_APPLY * math.hypot(e.se_s, se)):
                continue  # its own significant estimate, or one that contradicts the campaign's, stands
            own = f"its own {e.value_s:+.3f} +- {e.se_s:.3f} s not applied" if finite else "none of its own"
            out[i] = replace(e, value_s=mean, se_s=se, applied=True, pooled_from=len(pool),
                             reason=f"{own} ({e.reason}); the campaign's from {len(pool)} drops (chi-squared p "
                                    f"{p:.2f})")
    return out, campaign
