"""``chute sysid``: baseline identification, residual analysis, attribution, refit, and the report's content.

0. The day's turbulence: the filter's noise fit on the prior's residuals gives its intensity, and with it the gust
   swing of the declared system (:mod:`chute_env.sysid.gust_swing`) floors the tilt channel of the uncontrolled
   drops, so no effect is credited with what the gusts swing.
1. Baseline (the paper's two-step identification, Eqs. 25-27): k_CD0 and k_CDalpha on the uncontrolled drops
   (k_Cm held: the angle of attack stays near zero), then all three factors on all fitting drops from there. The
   cost is Eq. 27's position error in the least-squares sense, extended with the other measured channels
   (:mod:`chute_env.sysid.residuals`).
2. Residual tests on the baseline: whiteness, Welch peaks, cross-correlation with the riser commands, correlation
   with candidate regressors, equation errors.
3. Attribution by forward selection: every candidate effect is fitted (with k_CD0) on the fitting drops; its
   error-reduction ratio ERR = 1 - J_heldout(with) / J_heldout(without) is measured on the held-out drops (or the
   held-out last ``HOLDOUT_TIME_FRACTION`` of a single drop), over all channels and per channel. The best
   candidate is kept when ERR >= ``ERR_TOTAL_CLAIM`` overall or >= ``ERR_MIN`` in one channel (an effect may
   touch two channels of a dozen), the overall ERR is at least ``ERR_TOTAL_MIN`` (or, in place of those size
   rules, in one channel it takes ``WHITENED_ERR_MIN`` of the held-out residual's power whitened by its own
   spectrum, with a Whittle likelihood gain significant at ``GAIN_P``: :func:`gain_p`), every held-out drop's cost
   falls (an effect of the system or the day shows in every drop that meets it; a fit to one drop's gusts that
   happens to suit another does not) because of the effect itself (switched off on the held-out drops, with the
   other fitted values kept, the cost must rise: a candidate that only absorbs one fitting drop's oddity helps
   k_CD0, not the held-out drops), and the F-test on the fitting
   drops (effective sample size of coloured residuals) gives p < ``F_P``; base factors and kept effects are
   refitted together and the search repeats on top of them, up to ``MAX_EFFECTS``.
4. Refit of the base factors and the kept effects together, with standard errors and 95 % intervals.
5. What remains: the same tests on the final residual and a sparse regression (:mod:`chute_env.sysid.sparse`);
   ``unexplained`` is true when a significant structure remains that no candidate explained.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from chute_env.effects import EFFECTS, load_effect_module
from chute_env.sysid import filter_error as fe
from chute_env.sysid import fit as fitmod
from chute_env.sysid.candidates import NOT_FITTED, library_candidates
from chute_env.sysid.compatibility import (
    campaign_imu_offset,
    estimate_gps_latency,
    estimate_gyro_bias,
    estimate_imu_offset,
    gps_against_telemetry,
)
from chute_env.sysid.fit import Dataset, Structure, Term
from chute_env.sysid.flight import GRID_DT, HIGHPASS_S, Flight, FlightDataError, load_flight
from chute_env.sysid.gust_swing import gust_swing
from chute_env.sysid.replay import AERO, replay
from chute_env.sysid.residuals import (
    SIGMA,
    channel_costs,
    command_inputs,
    command_xcorr,
    equation_errors,
    mean_metrics,
    metrics,
    pooled_xcorr,
    residual_scales,
    scale_of,
    spectral_peak,
    tilt_envelope,
    tilt_floor,
    vertical_air_needed,
    whiteness,
    whittle_gain,
)
from chute_env.sysid.sparse import sparse_residual_model

ERR_MIN = 0.3  # held-out cost reduction in the channel the candidate helps most
ERR_TOTAL_CLAIM = 0.05  # ... or over all channels together
ERR_TOTAL_MIN = 0.01  # and the held-out cost over all channels must fall at least this much
F_P = 1e-3
WORSE_P = 0.01  # a held-out channel or drop whose cost rises with a variance-ratio p below this vetoes the claim
DIRECT_SHARE = 0.5  # the share of the held-out gain that must be the effect's own, not the other parameters' refit
GAIN_P = 1e-3  # ... or, in one channel holding WHITENED_ERR_MIN of the whitened power, the Whittle gain's p below this
WHITENED_ERR_MIN = 0.2
ACTS = 1e-6  # relative change of a held-out drop's cost when the effect is switched off: below it, it does not act
MAX_EFFECTS = 3
HOLDOUT_TIME_FRACTION = 0.4
XCORR_FACTOR = 1.5  # an input cross-correlation counts when it exceeds this many 99 % bands
PEAK_PROMINENCE = 20.0
SPARSE_R2 = 0.25
K_CD0_FAR = 0.25  # a fitted k_CD0 further than this (relative) from the declared one is reported as remaining


def _load_named(path: Path) -> Flight:
    return load_flight(path, name=path.name)


def find_logs(paths) -> list[Path]:
    """Drop-log folders: each path is one, or a folder whose sub-folders are (sorted)."""
    out = []
    for p in map(Path, paths):
        if (p / "trajectory.csv").is_file():
            out.append(p)
        elif p.is_dir() and any((c / "trajectory.csv").is_file() for c in p.iterdir()):
            out.extend(sorted(c for c in p.iterdir() if (c / "trajectory.csv").is_file()))
        else:
            raise FlightDataError(f"{p}: not a drop-log folder (no trajectory.csv) nor a folder of them")
    return out


@dataclass
class Split:
    fit: Dataset
    heldout: Dataset
    fit_names: list[str]
    heldout_names: list[str]
    by_time: bool


def gyro_biases(flights: list[Flight]) -> dict[str, list]:
    """Each drop's rate-gyro biases against its own attitude (:func:`chute_env.sysid.compatibility.estimate_gyro_bias`),
    reported with their significance and noted; not removed from the rates (docs/sysid.md, section 1). Returns
    {drop: [GyroBias p, q, r]}."""
    found = {}
    for f in flights:
        found[f.name] = estimate_gyro_bias(f)
        for b in found[f.name]:
            if math.isfinite(b.se_radps):
                f.notes.append(f"gyro bias {b.axis}: {b.value_radps:+.2e} +- {b.se_radps:.1e} rad/s, "
                               + ("significant; reported, not removed" if b.significant else b.reason))
    return found


def align_clocks(flights: list[Flight]) -> tuple[dict[str, dict], dict | None]:
    """Estimate each drop's sensor clocks (:mod:`chute_env.sysid.compatibility`) and apply the significant ones:
    first the IMU clock against telemetry (against a nominal replay, on the drops with riser activity; the
    campaign's offset where a drop's own is not significant or there is none, :func:`campaign_imu_offset`), then
    the GPS latency against the IMU clock so aligned. Returns ({drop: {"imu_clock": TimeShift, "gps_latency":
    TimeShift}}, the campaign's IMU clock estimate or None)."""
    outs = replay(flights, [(i, ((AERO, AERO.values({k: getattr(f.system.aero, k) for k in AERO.params})),))
                            for i, f in enumerate(flights)])
    imus, campaign = campaign_imu_offset([estimate_imu_offset(f, o) for f, o in zip(flights, outs, strict=True)])
    found = {}
    for f, o, imu in zip(flights, outs, imus, strict=True):
        if imu.applied:
            f.shift_imu(imu.value_s)
        gps = gps_against_telemetry(estimate_gps_latency(f, o), imu)
        if gps.applied:
            f.shift_gps(gps.value_s)
        gps_what = "GPS latency behind the IMU" + (f" (aligned against its {gps.reference})" if gps.reference else "")
        for what, est in (("IMU clock ahead of telemetry", imu), (gps_what, gps)):
            if est.applied:
                f.notes.append(f"{what}: {est.value_s:+.3f} +- {est.se_s:.3f} s (correlation {est.corr:.2f}"
                               + (f"; {est.reason}" if est.reason else "") + "); removed")
            elif math.isfinite(est.se_s):
                f.notes.append(f"{what}: {est.value_s:+.3f} +- {est.se_s:.3f} s not applied ({est.reason})")
            else:
                f.notes.append(f"{what}: not estimated ({est.reason})")
        found[f.name] = {"imu_clock": imu, "gps_latency": gps}
    return found, campaign


def split(flights: list[Flight]) -> Split:
    """Every third drop (sorted by name) of each input kind, uncontrolled and controlled, is held out, and the last
    of a kind with two or more drops when that picks none of it; so both kinds are judged where both were flown.
    An effect may show under one input only: an unstable canopy's swing to its trim angle shows in the tilt of
    uncontrolled drops and hides under the riser pulls' own tilt, and a campaign judged on controlled drops alone
    could not see it. A single drop is split in time instead: its last ``HOLDOUT_TIME_FRACTION`` is replayed on
    its own from the measured state at the cut, so no error of the fitted part carries over into the held-out
    part."""
    if len(flights) == 1:
        f = flights[0]
        cut = int(np.searchsorted(f.t, f.t[0] + (1.0 - HOLDOUT_TIME_FRACTION) * (f.t[-1] - f.t[0])))
        first = f.segment(0, cut, f"{f.name}_t0-{f.t[cut]:.0f}s")
        last = f.segment(cut, len(f.t), f"{f.name}_t{f.t[cut]:.0f}-{f.t[-1]:.0f}s")
        return Split(Dataset([first]), Dataset([last]), [first.name], [last.name], True)
    held = []
    for controlled in (False, True):
        kind = [i for i, f in enumerate(flights) if f.controlled == controlled]
        if len(kind) >= 2:
            held += [i for j, i in enumerate(kind) if j % 3 == 2] or [kind[-1]]
    held = sorted(held) or [len(flights) - 1]
    fit = [i for i in range(len(flights)) if i not in held]
    return Split(Dataset([flights[i] for i in fit]), Dataset([flights[i] for i in held]),
                 [flights[i].name for i in fit], [flights[i].name for i in held], False)


def two_step_baseline(data: Dataset, prior: dict) -> tuple[Structure, list[dict], dict]:
    """Eqs. 25-27 two-step identification; returns the structure, a log of both steps and the channel scales.

    The channel scales come from the residuals of a first pass of step 1 at the measurement scales (one
    relaxation iteration of the output-error method); both steps then run with them."""
    unc = [i for i, f in enumerate(data.flights) if not f.controlled]
    steps = []
    s = Structure.base(prior, free=("k_cd0", "k_cda"))
    step1 = Dataset([data.flights[i] for i in unc], scales=data.scales, noise=data.noise) if unc else data
    r0 = fitmod.fit(step1, s)
    scales = residual_scales(data.residual_sets([r0.structure])[0])
    data.scales = step1.scales = scales
    r1 = fitmod.fit(step1, r0.structure)
    steps.append({"step": 1, "drops": [f.name for f in step1.flights], "free": ["k_cd0", "k_cda"],
                  "values": dict(r1.structure.terms[0].values), "cost": r1.cost})
    s2 = Structure([Term(AERO, dict(r1.structure.terms[0].values), ("k_cd0", "k_cda", "k_cm"))])
    r2 = fitmod.fit(data, s2)
    steps.append({"step": 2, "drops": [f.name for f in data.flights], "free": ["k_cd0", "k_cda", "k_cm"],
                  "values": dict(r2.structure.terms[0].values), "cost": r2.cost})
    return r2.structure, steps, scales


def f_test(j0: float, j1: float, p_extra: int, n_eff: float, p_total: int) -> float:
    """p-value of the cost drop j0 -> j1 for p_extra parameters, with n_eff effective samples."""
    if j1 <= 0 or j0 <= j1 or p_extra <= 0:
        return 1.0
    dof = max(n_eff - p_total, 1.0)
    f = ((j0 - j1) / p_extra) / (j1 / dof)
    return float(stats.f.sf(f, p_extra, dof))


def claimable(r: dict) -> bool:
    """The held-out evidence suffices: the cost falls by ``ERR_MIN`` in the candidate's best channel or by
    ``ERR_TOTAL_CLAIM`` over all channels, and by at least ``ERR_TOTAL_MIN`` overall, or else the whitened gain of
    :func:`gain_p` is significant at ``GAIN_P`` (a line a few percent of a gust-filled cost); in every held-out drop the
    effect acts on (switching it off there changes the cost by more than ``ACTS``), and in one at least, the effect
    itself lowers the cost; at least ``DIRECT_SHARE`` of the held-out gain is the effect's own (switching it off
    on the held-out drops gives back that much of it), not the refit of the other parameters; and no held-out
    channel or drop gets significantly worse (:func:`worse_p` at least ``WORSE_P``). A control effect does not act
    on an uncontrolled drop, and the refitted k_CD0 may cost such a drop a little: that is no evidence against the
    effect, a significant rise is."""
    acting = [d for d in r["err_direct_by_drop"] if abs(d) > ACTS]
    sized = ((r["err_channel_max"] >= ERR_MIN or r["err_heldout"] >= ERR_TOTAL_CLAIM)
             and r["err_heldout"] >= ERR_TOTAL_MIN)
    return ((sized or r.get("gain_p", 1.0) <= GAIN_P) and bool(acting) and min(acting) > 0.0
            and r["direct_share"] >= DIRECT_SHARE and r["f_p"] <= F_P and r["worse_p"] >= WORSE_P)


def score(r: dict) -> float:
    """Ranking of candidates: the held-out evidence in the best channel and overall, each over its threshold
    (summed, so a candidate that explains its own channel well wins a tie on the overall reduction)."""
    if r["err_heldout"] <= 0.0:
        return r["err_heldout"] / ERR_TOTAL_CLAIM
    return r["err_channel_max"] / ERR_MIN + r["err_heldout"] / ERR_TOTAL_CLAIM


def with_free(structure: Structure, free_of: dict) -> Structure:
    """A copy with all base factors and the effects' fitted parameters (``free_of``) free."""
    out = structure.freeze()
    out.terms[0].free = ("k_cd0", "k_cda", "k_cm")
    for t in out.terms[1:]:
        t.free = free_of.get(t.effect.name, ())
    return out


def refit_all(data: Dataset, structure: Structure, free_of: dict) -> Structure:
    """Refit base factors and kept effects together before the next round searches on top of them."""
    return fitmod.fit(data, with_free(structure, free_of)).structure


def _k_cd0_starts(current: Structure, k_cd0_prior: float) -> list[Structure]:
    """``current`` with only k_CD0 free, from its own value and from the prior (the baseline may have absorbed
    the effect into k_CD0)."""
    out = []
    for k_cd0 in (current.terms[0].values["k_cd0"], k_cd0_prior):
        base = current.freeze()
        base.terms[0].free = ("k_cd0",)
        base.terms[0].values["k_cd0"] = k_cd0
        out.append(base)
    return out


def null_reference(sp: Split, current: Structure, k_cd0_prior: float) -> tuple[float, dict]:
    """Fit and held-out channel costs of ``current`` refitted with the freedom every candidate gets (k_CD0 from
    both starts) but no new effect: what a candidate must beat."""
    res = fitmod.fit(sp.fit, fitmod.best_start(sp.fit, _k_cd0_starts(current, k_cd0_prior)))
    return res.cost, _heldout_costs(sp, res.structure)


def _totals(per: list[dict]) -> dict:
    """Channel costs summed over the drops, each drop's total ("_per_drop") and the drops' channel costs
    ("_per_drop_channels"), from the per-drop channel costs ``per``."""
    out = {c: sum(cc.get(c, 0.0) for cc in per) for c in dict.fromkeys(c for cc in per for c in cc)}
    out["_per_drop"] = [sum(cc.values()) for cc in per]
    out["_per_drop_channels"] = per
    return out


def _heldout_costs(sp: Split, structure: Structure) -> dict:
    """Held-out channel costs, plus each held-out drop's total under "_per_drop" (its channels' costs under
    "_per_drop_channels", their live sample counts under "_n_live") and each channel's effective sample count
    (:func:`chute_env.sysid.fit.effective_samples`, summed over the drops) under "_n_eff"."""
    rows = sp.heldout.residual_sets([structure])[0]
    per = [channel_costs([r], sp.heldout.scales) for r in rows]
    out = _totals(per)
    out["_scaled"] = [{c: r[c] / scale_of(c, sp.heldout.scales) for c in cc} for r, cc in zip(rows, per, strict=True)]
    n_eff = [{c: fitmod.effective_samples(r[c][np.isfinite(r[c])]) for c in cc}
             for r, cc in zip(rows, per, strict=True)]
    out["_n_live"] = [{c: int(np.isfinite(r[c]).sum()) for c in cc} for r, cc in zip(rows, per, strict=True)]
    out["_n_eff"] = {c: sum(ne.get(c, 0.0) for ne in n_eff) for c in out if not c.startswith("_")}
    # A drop's cost sums channels of different colour: Welch-Satterthwaite's degrees of freedom of the sum.
    out["_per_drop_n_eff"] = [sum(cc.values()) ** 2 / max(sum(j * j / max(ne[c], 1.0) for c, j in cc.items()), 1e-300)
                              for cc, ne in zip(per, n_eff, strict=True)]
    out["_names"] = list(sp.heldout_names)
    return out


def on_reference_samples(ho: dict, ho0: dict) -> dict:
    """The held-out costs ``ho`` of a candidate as if over the samples of the reference ``ho0``: each drop's channel
    cost times n0 / n, its live samples in the reference over its own (the mean square is kept). The replay's
    velocity, rate, tilt and riser channels end where the model lands, so a candidate whose replay flies longer
    sums more samples: a thermal that holds the replay up for the 20 % of the descent the baseline's replay had
    already landed in (its k_CD0 at 2.0 absorbing the column) raised the riser channels' sums by 17-30 % while
    their mean squares moved by 5-6 % (fresh seed 7000), and the veto took it for a worse fit. Costs without
    sample counts (constructed ones) are returned as they are."""
    if "_n_live" not in ho or "_n_live" not in ho0:
        return ho
    per = [{c: j * (n0.get(c, n.get(c, 0)) / n[c]) if n.get(c, 0) > 0 else j for c, j in cc.items()}
           for cc, n, n0 in zip(ho["_per_drop_channels"], ho["_n_live"], ho0["_n_live"], strict=True)]
    return dict(ho) | _totals(per)


def _rise_p(j: float, j0: float, n: float) -> float:
    return float(stats.f.sf(j / j0, max(n, 1.0), max(n, 1.0))) if j0 > 0.0 and j > j0 else 1.0


def worse_p(ho: dict, ho0: dict) -> tuple[float, str | None]:
    """(p, where): the smallest one-sided variance-ratio F-test p-value among the held-out channels and drops whose
    cost rises from ``ho0`` (the reference) to ``ho`` (the candidate), both degrees of freedom the reference's
    effective sample count (a channel's, or a drop's by Welch-Satterthwaite over its channels); (1.0, None) when
    nothing rises. A fitted effect that explains its own channel but makes another significantly worse is a wrong
    structure, not a find (the issue's rule: a claim that makes any channel significantly worse is no claim).
    Approximate: the two residuals are of the same drops, and the effective count is the first-order correction
    for their colour."""
    tests = [(_rise_p(ho.get(c, 0.0), j0, ho0["_n_eff"].get(c, 1.0)), c) for c, j0 in ho0.items()
             if not c.startswith("_")]
    tests += [(_rise_p(j, j0, n), name) for j, j0, n, name in
              zip(ho["_per_drop"], ho0["_per_drop"], ho0["_per_drop_n_eff"], ho0["_names"], strict=True)]
    rising = [t for t in tests if t[0] < 1.0]
    return min(rising, key=lambda t: t[0]) if rising else (1.0, None)


def whittle_channels(ho: dict, ho0: dict) -> dict[str, list[float]]:
    """{channel: [gain, null variance, reference power]}: the Whittle comparison of a candidate's held-out residuals
    (``ho``) with the reference's (``ho0``) in each channel (:func:`chute_env.sysid.residuals.whittle_gain`), summed
    over the held-out drops."""
    out = {}
    for c in (c for c in ho0 if not c.startswith("_")):
        parts = [whittle_gain(r0[c], r1[c]) for r1, r0 in zip(ho["_scaled"], ho0["_scaled"], strict=True)
                 if c in r0 and c in r1]
        out[c] = [sum(p[i] for p in parts) for i in range(3)]
    return out


def gain_p(whittle: dict[str, list[float]]) -> tuple[float, str | None]:
    """(p, channel): among the held-out channels where the candidate explains at least ``WHITENED_ERR_MIN`` of the
    reference's whitened power (:func:`whittle_channels`: gain over reference power), the smallest one-sided
    p-value of its Whittle gain over the gain's null deviation, read as a standard normal; (1.0, None) where no
    channel qualifies. The size floor is there because a fitted candidate's change is not independent of the
    residual it was fitted against: on development campaigns (seeds 8500-8502 at 0.3 of the MIL-spec level, 8600-8602
    at 1.0) wrong candidates reached p < 1e-30 on a few percent of a channel's whitened power, and those that met
    every other rule p < 1e-5 on up to 14 % (a position channel's), while the breathing that the fixed thresholds
    missed held 26-43 % (docs/sysid.md, section 4)."""
    best: tuple[float, str | None] = (1.0, None)
    for c, (gain, var, ref) in whittle.items():
        if gain > 0.0 and var > 0.0 and ref > 0.0 and gain / ref >= WHITENED_ERR_MIN:
            p = float(stats.norm.sf(gain / math.sqrt(var)))
            if p < best[0]:
                best = (p, c)
    return best


def direct_channels(effect, ho: dict) -> list[str]:
    """The held-out cost channels in which a candidate's own gain is measured: the effect's ``signature``
    (:class:`chute_env.effects.Effect`) where the costs ``ho`` have any of it, else all of them. A vented riser's drag
    is vented most of the time under the excitation input, so on the drops it acts on it is nearly a k_CD0 change,
    and the summed cost of switching it off there reads the altitude and descent rate, the excited drop's gust drift
    on one to three effective samples: switched off on seed 7906's excited held-out drop (0.3 of the MIL-spec
    level) the fitted drag (d1 -0.057, d2 -0.128, truth -0.059, -0.185) lowered its summed cost by 9 % (its
    altitude cost, on 1.3 effective samples, fell ninefold) while it raised the cost of the high-passed descent
    rate, where the vented count's changes step the descent, by 34 %."""
    present = [c for c in effect.signature if c in ho]  # signatures name OUTPUT_CHANNELS only (register_effect)
    return present or [c for c in ho if not c.startswith("_")]


def _drop_sums(ho: dict, chans: list[str]) -> list[float]:
    """Each held-out drop's cost summed over the channels ``chans``."""
    return [sum(cc.get(c, 0.0) for c in chans) for cc in ho["_per_drop_channels"]]


def evaluate_candidate(sp: Split, current: Structure, cand, j_fit0: float, ho0: dict, k_cd0_prior: float) -> dict:
    """Fit one candidate on top of ``current`` (effect parameters and k_CD0 free) and score it on the held-out
    drops against :func:`null_reference`: overall, per channel and per drop."""
    starts = [b.with_term(Term(cand.effect, dict(v), cand.free))
              for b in _k_cd0_starts(current, k_cd0_prior) for v in cand.starts]
    res = fitmod.fit(sp.fit, fitmod.best_start(sp.fit, starts))
    # Every comparison below is on the samples of the structure compared against (on_reference_samples).
    ho_own = _heldout_costs(sp, res.structure)
    ho = on_reference_samples(ho_own, ho0)
    j_ho, j_ho0 = sum(ho["_per_drop"]), sum(ho0["_per_drop"])
    err_ch = {c: 1.0 - ho[c] / ho0[c] for c in ho if not c.startswith("_") and ho0.get(c, 0.0) > 0}
    err_drop = [1.0 - a / b for a, b in zip(ho["_per_drop"], ho0["_per_drop"], strict=True)]
    # The same fit with the effect switched off on the held-out drops: a candidate that only absorbs one fitting
    # drop's oddity (and so improves k_CD0) helps the held-out drops without acting on them. Measured in the
    # effect's signature channels where it declares them (direct_channels).
    off = _heldout_costs(sp, Structure(res.structure.terms[:-1]))
    own = direct_channels(cand.effect, ho0)
    on_off, off_0 = (_drop_sums(h, own) for h in (on_reference_samples(ho_own, off), on_reference_samples(off, ho0)))
    off_s, on_0, ref_0 = _drop_sums(off, own), _drop_sums(ho, own), _drop_sums(ho0, own)
    direct = [1.0 - a / b if b > 0 else 0.0 for a, b in zip(on_off, off_s, strict=True)]
    gain = sum(ref_0) - sum(on_0)
    share = (sum(off_0) - sum(on_0)) / gain if gain > 0 else 0.0
    p = f_test(j_fit0, res.cost, len(cand.free), res.n_eff, len(res.structure.free))
    p_worse, worse_where = worse_p(ho, ho0)
    whittle = whittle_channels(ho_own, ho0)
    p_gain, gain_where = gain_p(whittle)
    return {"gain_p": p_gain, "gain_channel": gain_where, "whittle": whittle,
            "name": cand.effect.name, "structure": res.structure, "fit_cost": res.cost, "heldout_cost": j_ho,
            "heldout_channels": {k: v for k, v in ho.items() if k != "_scaled"},
            "err_heldout": 1.0 - j_ho / j_ho0 if j_ho0 > 0 else 0.0,
            "worse_p": p_worse, "worse_channel": worse_where,
            "err_heldout_by_channel": err_ch, "err_channel_max": max(err_ch.values(), default=0.0),
            "err_heldout_by_drop": err_drop, "err_direct_by_drop": direct, "direct_share": share,
            "direct_channels": own,
            "err_fit": 1.0 - res.cost / j_fit0 if j_fit0 > 0 else 0.0, "f_p": p,
            "params": dict(res.structure.terms[-1].values)}


def _metrics(data: Dataset, structures: list[Structure], noise: fe.NoiseModel) -> list[dict]:
    """The drops' metrics under each of ``structures`` (one batched replay), the vertical innovations' RMS among
    them, whitened by ``noise`` (the same noise for every structure compared, so the metric measures the model, not
    the noise estimate)."""
    sets = dataclasses.replace(data, noise=noise).residual_sets(structures)
    return [mean_metrics([metrics(r) for r in rows]) for rows in sets]


def residual_tests(data: Dataset, structure: Structure, rows: list[dict] | None = None) -> dict:
    """Whiteness, spectral peak and command cross-correlation of the vz and heading residuals, and regressor
    correlations of the vz residual, pooled over the drops of ``data`` (``rows``: its residuals under
    ``structure`` where already replayed)."""
    rows = data.residual_sets([structure])[0] if rows is None else rows
    out = {}
    for ch in ("vz", "r", "tilt"):
        per = []
        for f, r in zip(data.flights, rows, strict=True):
            if ch not in r:
                continue
            e = r[ch]
            per.append({"drop": f.name, "whiteness": whiteness(e), "spectral_peak": spectral_peak(e),
                        "command_xcorr": command_xcorr(f, e)})
        out[ch] = per
    reg = {}
    for f, r in zip(data.flights, rows, strict=True):
        e = r["vz"]
        ok = np.isfinite(e)
        cmd = (f.lbar if f.lbar is not None else np.zeros((len(f.t), 4))).sum(axis=1)
        cands = {"altitude": f.pos_u[:, 2], "time": f.t, "tilt": tilt_envelope(f.euler), "riser_state": cmd,
                 "dynamic_pressure": f.vel_u[:, 2] ** 2}
        for k, v in cands.items():
            if np.std(v[ok]) > 0 and np.std(e[ok]) > 0:
                reg.setdefault(k, []).append(float(np.corrcoef(v[ok], e[ok])[0, 1]))
    out["vz_regressor_correlation"] = {k: float(np.mean(v)) for k, v in reg.items()}
    return out


XCORR_CHANNELS = (("vz", SIGMA["vz_hp"]), ("r", SIGMA["r"]))  # residual channels tested against the inputs, and
# the measurement scale an input-driven part must reach to count


def pooled_input_xcorr(sets: list[tuple[Dataset, list[dict]]], max_lag_s: float = 20.0) -> dict:
    """Per channel of :data:`XCORR_CHANNELS` and input of :func:`command_inputs`, the cross-correlation of the
    residual with the input pooled over every controlled drop of ``sets`` ((dataset, its residual rows) pairs) at
    a common lag (:func:`pooled_xcorr`), the lag in seconds. A property of the system acts alike in every drop,
    so it correlates at one lag with one sign; pooling four drops halves the band that one drop's test has."""
    out: dict = {}
    for ch, _ in XCORR_CHANNELS:
        pairs: dict[str, list] = {}
        for data, rows in sets:
            for f, r in zip(data.flights, rows, strict=True):
                if f.controlled and ch in r:
                    for name, u in command_inputs(f).items():
                        pairs.setdefault(name, []).append((r[ch], u))
        out[ch] = {}
        for name, items in pairs.items():
            x = pooled_xcorr(items, int(max_lag_s / GRID_DT))
            out[ch][name] = x | {"lag_s": x.pop("lag") * GRID_DT}
    return out


def remaining_structure(tests: list[dict], pooled: dict) -> list[str]:
    """Signatures of what the model still misses (empty when the residual shows none of them). An input-driven
    structure counts when the residual's cross-correlation with an input, pooled over the controlled drops
    (``pooled``, from :func:`pooled_input_xcorr`), exceeds ``XCORR_FACTOR`` times its 99 % band, its
    input-driven part is at least the channel's measurement scale, and it has the pooled sign in at least half of
    those drops: a fitted effect a few per cent off leaves significant but negligible traces, and one drop's
    oddity is not a property of the system. A spectral peak counts when, in at least half the drops, it is
    prominent and at least the measurement scale (``tests``: :func:`residual_tests` of each set of drops)."""
    found = []
    for ch, size in XCORR_CHANNELS:
        for name, x in pooled.get(ch, {}).items():
            if (x["drops"] and abs(x["rho"]) > XCORR_FACTOR * x["band99"] and x["explained"] >= size
                    and x["same_sign"] >= math.ceil(0.5 * x["drops"])):
                found.append(f"{ch} residual follows {name} over the {x['drops']} controlled drops (pooled "
                             f"cross-correlation {x['rho']:+.2f} at {x['lag_s']:.1f} s, "
                             f"{abs(x['rho']) / x['band99']:.1f} times its 99 % band, input-driven part "
                             f"{x['explained']:.3g} {'m/s' if ch == 'vz' else 'rad/s'}; the "
                             f"same sign in {x['same_sign']} of {x['drops']})")
    hits: dict[str, list[str]] = {}
    tested: dict[str, int] = {}
    for per_set in tests:
        for ch, size in XCORR_CHANNELS:
            for t in per_set[ch]:
                pk = t["spectral_peak"]
                key = f"{ch} residual has a spectral peak"
                tested[key] = tested.get(key, 0) + 1
                if pk["prominence"] and pk["prominence"] > PEAK_PROMINENCE and pk["amplitude"] >= size:
                    hits.setdefault(key, []).append(f"{t['drop']}: {pk['peak_hz']:.3f} Hz, {pk['prominence']:.0f}x "
                                                    f"the local trend, amplitude {pk['amplitude']:.3g}")
    return found + [f"{key} in {len(v)} of {tested[key]} drops ({'; '.join(v)})" for key, v in hits.items()
                    if len(v) >= max(1, math.ceil(0.5 * tested[key]))]


def drag_far_from_declared(k_cd0: float, declared: float) -> str | None:
    """What remains when the fitted k_CD0 is more than ``K_CD0_FAR`` (relative) from the declared system's, else
    None. The steady descent rate goes as 1 / sqrt(k_CD0), so whatever else changes the descent over the whole
    drop is read as drag: a broad vertical-air column that every drop crosses (absorbed at 0.66-2.0 for the
    paper's 1.2 in the thermal campaigns missed by the study), a payload mass or a canopy other than declared.
    Without such a cause the study's 83 campaigns of earlier sessions (every other case, 0.3 of the MIL-spec
    turbulence) fitted 1.05-1.31, at most 12.5 % off. At the full MIL-spec level it also fires without one: 12 of
    the 20 campaigns of session 13 were flagged, most of it a spurious mean updraft of the turbulence model then
    (docs/model.md), and on the fixed model 8 of 20 (session 14): one thermal, and 7 of the 10 of one seed whose
    drops meet mean vertical gusts of up to 1.8 m/s over a whole descent."""
    off = k_cd0 / declared - 1.0
    if abs(off) <= K_CD0_FAR:
        return None
    return (f"k_CD0 {k_cd0:.2f} is {abs(off):.0%} {'above' if off > 0 else 'below'} the declared {declared:.2f}: more "
            f"than a drag factor plausibly differs; vertical air over the drops' paths (a column broader than their "
            f"spread), a payload mass or a canopy other than declared would read so")


def _sp_vector(flight: Flight, structure: Structure) -> np.ndarray:
    from chute_env import dynamics as dyn
    from chute_env.kernel import SystemVector

    sp = dyn.pack_system(flight.system)
    for eff, vals in structure.effects():
        eff.modify_params(SystemVector(sp), vals)
    return sp


_WORKER_MODULES: set[str] = set()  # the effect modules this worker process has imported


def _worker_call(job: tuple):
    """One call of a sysid on an executor's worker: the user's effect modules imported first (a spawned worker has
    only the library), then the call, unpickled only now so that its effects from those modules resolve. The
    payload comes from this run's own process (:func:`parallel_map`), not from a file."""
    modules, payload = job
    for m in modules:
        if m not in _WORKER_MODULES:
            load_effect_module(m)
            _WORKER_MODULES.add(m)
    fn, args = pickle.loads(payload)
    return fn(*args)


def parallel_map(executor, fn, arglists: list[tuple], modules=()) -> list:
    """``[fn(*args) for args in arglists]``, on ``executor`` (``chute_env.executor``; in this process when None or
    serial), in order. Each call is independent and deterministic, so the result does not depend on the executor."""
    if executor is None or executor.kind == "serial":
        return [fn(*args) for args in arglists]
    return executor.map(_worker_call, [(tuple(modules), pickle.dumps((fn, args))) for args in arglists])


def _forward_selection(sp, baseline: Structure, cands, prior: dict, say, run_many):
    """Add the best claimable candidate, refit, repeat (up to MAX_EFFECTS): the structure, the scored rounds and
    the free parameters of every kept effect. ``run_many(fn, arglists)`` evaluates the candidates of a round (in
    parallel where the run has an executor)."""
    current = baseline
    rounds = []
    free_of: dict[str, tuple[str, ...]] = {}
    for _ in range(MAX_EFFECTS):
        used = set(current.names())
        j_fit, ho = null_reference(sp, current, prior["k_cd0"])
        scored = run_many(evaluate_candidate, [(sp, current, c, j_fit, ho, prior["k_cd0"]) for c in cands
                                               if c.effect.name not in used])
        if not scored:
            break
        scored.sort(key=lambda r: -score(r))
        rounds.append([{k: v for k, v in r.items() if k != "structure"} | {"score": score(r), "claimable": claimable(r)}
                       for r in scored])
        ok = [r for r in scored if claimable(r)]
        top = ok[0] if ok else scored[0]
        say(f"best candidate {top['name']}: held-out ERR {top['err_heldout']:.3f} (best channel "
            f"{top['err_channel_max']:.3f}), F-test p {top['f_p']:.2g}" + ("" if ok else "; not supported"))
        if not ok:
            break
        free_of[top["name"]] = top["structure"].terms[-1].free
        current = refit_all(sp.fit, top["structure"], free_of)
    return current, rounds, free_of


def _with_intervals(result) -> tuple[list[dict], dict]:
    """The kept effects and the Table-4 factors with their values, standard errors and 95 % intervals."""
    final = result.structure
    ci = result.ci95()
    free = final.free
    effects = []
    for i, t in enumerate(final.terms[1:], start=1):
        params = {}
        for k, v in t.values.items():
            j = free.index((i, k)) if (i, k) in free else None
            params[k] = {"value": v, "ci95": list(ci[j]) if j is not None else [v, v],
                         "se": float(result.se[j]) if j is not None else 0.0, "fitted": j is not None}
        effects.append({"name": t.effect.name, "params": params})
    base_ci = {k: {"value": final.terms[0].values[k], "ci95": list(ci[free.index((0, k))]),
                   "se": float(result.se[free.index((0, k))])} for k in ("k_cd0", "k_cda", "k_cm")}
    return effects, base_ci


def _final_fit(sp: Split, structure: Structure, free_of: dict, run_many):
    """The base factors and the kept effects refitted together on the fitting drops, standard errors the larger of
    the asymptotic and the delete-one-drop jackknife's (section 5 of docs/sysid.md): the fit, the effects and the
    base factors with their intervals; an effect with signature channels also carries its
    :func:`signature_test`."""
    result = fitmod.fit(sp.fit, with_free(structure, free_of))
    se_jack = fitmod.jackknife_se(sp.fit, result.structure, run_many)
    if se_jack is not None:
        result.dof = np.where(se_jack > result.se, len(sp.fit.flights) - 1.0, math.inf)
        result.se = np.maximum(result.se, se_jack)
    effects, base_ci = _with_intervals(result)
    if any(t.effect.signature for t in result.structure.terms):
        every = Dataset(sp.fit.flights + sp.heldout.flights, sp.fit.scales)
        for e in effects:
            test = signature_test(every, result.structure, e["name"])
            if test is not None:
                e["signature_test"] = test
    return result, effects, base_ci


def signature_test(data: Dataset, structure: Structure, name: str) -> dict | None:
    """The no-effect test of an effect that declares ``signature`` channels, made in them: its fitted ``null``
    parameters refitted in those output-error channels alone on ``data`` (every drop), all else held at
    ``structure`` (the final fit), with asymptotic 95 % intervals (the effective sample size of the channel's
    coloured residual). None for an effect without a signature or a fitted null parameter, or where no drop's
    replay flies a high-pass window.

    Why: a vented riser's drag is nearly a k_CD0 change on the excited drops, told from it only by comparing them
    with the uncontrolled ones, whose gust drift differs drop by drop; a campaign's fitting drops hold one
    uncontrolled drop, and the delete-one-drop jackknife that deletes it leaves d1, d2 unidentified, so the
    interval of the final fit held 0 for three of the five true drags the session-22 study missed (seeds 7918,
    7921, 7923 at 0.3 of the MIL-spec level). Within a drop the vented count changes every 8-20 s, stepping the
    high-passed descent rate, while the gusts' slow drift is filtered out. On pairs of excited drops with the
    declared system otherwise (0.3 of the MIL-spec level), a drag of -0.1, -0.2 gave d2 t = -3.7 and -4.2, and ten
    effect-free pairs |t| <= 0.85 (docs/sysid.md, section 5)."""
    names = [t.effect.name for t in structure.terms]
    i = names.index(name)
    term = structure.terms[i]
    tested = tuple(k for k in term.effect.null if k in term.free)
    if not term.effect.signature or not tested:
        return None
    held = structure.freeze()
    held.terms[i].free = tested
    # Summed up to one high-pass window before the final fit's replay lands: the channels end there, and a replay
    # landing a sample earlier would refill the high-pass tail (the finite differences read that step, not the
    # effect, and the fit stalls at its start).
    window = round(HIGHPASS_S / GRID_DT)
    live = [np.flatnonzero(np.isfinite(r["vz"])) for r in data.residual_sets([structure])[0]]
    until = tuple(max(0, int(k[-1]) + 1 - window) if len(k) else 0 for k in live)
    if not any(until):
        return None
    res = fitmod.fit(Dataset(data.flights, data.scales, channels=term.effect.signature, until=until), held)
    values = res.structure.terms[i].values
    return {"channels": list(term.effect.signature),
            "params": {k: {"value": values[k], "se": float(se), "ci95": list(ci)}
                       for k, se, ci in zip(tested, res.se, res.ci95(), strict=True)}}


def not_distinguished(effects: list[dict]) -> list[str]:
    """The kept effects (as :func:`_with_intervals` lists them) that the campaign cannot tell from no effect: every
    parameter of the effect's ``null`` (its no-effect values) that was fitted has the null value inside its 95 %
    interval, that of its ``signature_test`` where it has one (:func:`signature_test`), else the final fit's. An
    effect without a fitted null parameter has no such test and stays. The rule in one sentence: an effect is
    claimed only when the drop-to-drop spread of the fit, or for an effect with a signature its fit in those
    channels, excludes that it does nothing. A claim can pass
    the held-out tests on one drop's air (seed 7901 at 0.3: a vented-riser drag of d1 -0.04 [-0.11, 0.03], d2 -0.03
    [-0.07, 0.005], claimed where it was not injected in five of the study's ten cases, whose drops they share) while
    the jackknife over the fitting drops sees no effect."""
    out = []
    for e in effects:
        null = EFFECTS[e["name"]].null
        judged = e["signature_test"]["params"] if "signature_test" in e else \
            {k: p for k, p in e["params"].items() if p.get("fitted")}
        tested = [(k, v) for k, v in null.items() if k in judged]
        if tested and all(judged[k]["ci95"][0] <= v <= judged[k]["ci95"][1] for k, v in tested):
            out.append(e["name"])
    return out


@dataclass(frozen=True)
class SysidResult:
    """What :func:`run_sysid` found: ``report``, the content of report.json (keys in :mod:`chute_env.sysid.report`;
    ``result["effects"]`` reads it), and the fitted structures before and after, with the drop split, to replay."""

    report: dict
    before: Structure
    after: Structure
    split: Split
    wind: dict = dataclasses.field(default_factory=dict)  # filter-error: {drop: smoothed wind columns}

    def __getitem__(self, key: str):
        return self.report[key]


METHODS = ("output-error", "filter-error")


def _fit_noise(sp: Split, structure: Structure, start=None) -> fe.NoiseModel:
    """The filter's noise of maximum innovation likelihood on the fitting drops' residuals of ``structure``."""
    rows = sp.fit.residual_sets([structure], errors=True)[0]
    return fe.fit_noise(rows, fe.response_times(sp.fit.flights[0], structure.effects()), start)


def _estimate_noise(sp: Split, structure: Structure, start=None) -> fe.NoiseModel:
    """:func:`_fit_noise`, set on both halves of the split (one campaign, one day's air)."""
    sp.fit.noise = sp.heldout.noise = _fit_noise(sp, structure, start)
    return sp.fit.noise


def set_tilt_floor(sp: Split, intensity: float) -> dict:
    """Give every uncontrolled drop of the split the gust swing of the declared system at the campaign's turbulence
    ``intensity`` (:mod:`chute_env.sysid.gust_swing`) as its tilt channel's floor; the report's account of it.
    Not the excited drops: there the replay's own swing under the riser pulls is the signal k_Cm is identified
    from, and a floor uncertain by tens of per cent from drop to drop would bias it (with the floor on every drop
    of the effect-free campaign of seed 7413 at the full MIL-spec level, the baseline's k_Cm went from 1.03 to
    0.04, the truth 0.6, its excited replays swinging less to leave room for a floor 25 % above its uncontrolled
    drops' measured envelope)."""
    per = {}
    for f in sp.fit.flights + sp.heldout.flights:
        if f.controlled:
            continue
        f.tilt_floor = gust_swing(f, intensity)
        per[f.name] = float(np.degrees(np.sqrt(np.mean(tilt_floor(f) ** 2))))
    return {"intensity": float(intensity), "source": "the filter's noise fit, vertical axis, on the prior's "
            "residuals of the fitting drops", "tilt_floor_rms_deg": per}


def _smoothed_winds(sp: Split, structure: Structure) -> dict:
    """The filter-error method's product: the smoothed wind of every drop under ``structure``."""
    out = {}
    for data in (sp.fit, sp.heldout):
        for f, row in zip(data.flights, data.residual_sets([structure])[0], strict=True):
            out[f.name] = fe.smoothed_wind(f, row, data.noise)
    return out


def _temperature_report(flights: list[Flight]) -> dict:
    """Where each drop's temperature offset comes from: measured by its sonde (with a standard error and a 95 %
    interval) or declared in meta.json, which identification cannot check (:data:`NOT_FITTED`). The interval is
    Student's t at n - 1 degrees of freedom for the mean of n sonde levels: a sounding has tens of levels, and its
    standard deviation is estimated from them (at 16 levels 1.96 would hold the truth 93 % of the time)."""
    measured = all(f.temperature_source == "sonde" for f in flights)
    return {"identifiable": measured,
            "note": "measured by the sondes" if measured else NOT_FITTED["temperature_offset"],
            "per_drop": {f.name: {"offset_k": f.temperature_offset_k, "source": f.temperature_source,
                                  "se_k": f.temperature_offset_se_k, "levels": f.temperature_levels,
                                  "ci95_k": mean_interval(f.temperature_offset_k, f.temperature_offset_se_k,
                                                           f.temperature_levels)} for f in flights}}


def mean_interval(mean: float, se: float | None, n: int | None) -> list[float] | None:
    """95 % interval of a mean of n samples with standard error se (Student's t at n - 1); None when not measured."""
    if se is None or n is None or n < 2 or not math.isfinite(se):
        return None
    half = float(stats.t.ppf(0.975, n - 1)) * se
    return [mean - half, mean + half]


def run_sysid(paths, *, effect_modules=(), candidates=None, seed: int = 0, progress=None,
              method: str = "output-error", executor=None) -> SysidResult:
    """The whole pipeline on drop-log folders (see the module docstring). ``method``: ``output-error`` or
    ``filter-error`` (:mod:`chute_env.sysid.filter_error`: the translational channels through the gust filter;
    its noise estimated on the prior's residuals, again on the baseline's, and once more before the final fit).
    ``executor`` (``chute_env.executor``, default this process): where the drops are read, the candidates of each
    round fitted and the jackknife's refits run, one task each; the report is the same on any executor.
    Long because it is the pipeline's one sequence, read top to bottom (load, clocks, split, noise, baseline,
    attribution, refit, report), each step a call, ending in the report's keys (a public contract) in one place."""
    if method not in METHODS:
        raise ValueError(f"sysid: method {method!r}; allowed {', '.join(METHODS)}")
    say = progress or (lambda msg: None)
    for m in effect_modules:
        load_effect_module(m)
    unknown = sorted(set(candidates or ()) - set(EFFECTS))
    if unknown:
        raise ValueError(f"sysid: unknown candidate effect(s) {unknown}; library {sorted(EFFECTS)}")
    logs = find_logs(paths)
    if not logs:
        raise FlightDataError("no drop logs given")

    def run_many(fn, arglists):
        return parallel_map(executor, fn, arglists, effect_modules)

    flights = run_many(_load_named, [(p,) for p in logs])
    biases = gyro_biases(flights)
    clocks, imu_campaign = align_clocks(flights)
    sp = split(flights)
    say(f"{len(flights)} drops: fitting on {sp.fit_names}, held out {sp.heldout_names}"
        + (" (held-out time)" if sp.by_time else ""))
    prior = {k: getattr(flights[0].system.aero, k) for k in ("k_cd0", "k_cda", "k_cm")}
    # The day's turbulence from the prior's residuals: the filter-error method's noise, and for both methods the
    # gust swing the tilt channel must not credit to an effect.
    noise = _fit_noise(sp, Structure.base(prior))
    if method == "filter-error":
        sp.fit.noise = sp.heldout.noise = noise
        say(f"filter noise on the prior's residuals {noise.to_json()}")
    swing = set_tilt_floor(sp, noise.vertical.intensity)
    floors = swing["tilt_floor_rms_deg"].values()
    say(f"gust swing at {swing['intensity']:.2f} of the MIL-spec light turbulence: "
        + (f"tilt {min(floors):.2f}-{max(floors):.2f} deg RMS in the uncontrolled drops" if floors
           else "no uncontrolled drop to floor"))
    baseline, steps, scales = two_step_baseline(sp.fit, prior)
    sp.heldout.scales = scales
    say(f"baseline {baseline.terms[0].values}")
    if method == "filter-error":
        noise = _estimate_noise(sp, baseline, sp.fit.noise)
        say(f"filter noise on the baseline's residuals {noise.to_json()}")
    base_rows = sp.fit.residual_sets([baseline])[0]
    # The vertical air the descent needs at the prior's drag too: a broad column the baseline took into k_CD0.
    eq = [equation_errors(f, _sp_vector(f, baseline))
          | {"w_missing_at_prior": vertical_air_needed(f, _sp_vector(f, Structure.base(prior)))}
          for f in sp.fit.flights]
    for name in sorted(set(candidates or ()) & set(NOT_FITTED)):
        say(f"candidate {name}: not fitted, {NOT_FITTED[name]}")
    cands = library_candidates(sp.fit.flights, base_rows, eq, seed=seed, names=candidates)
    current, rounds, free_of = _forward_selection(sp, baseline, cands, prior, say, run_many)
    if method == "filter-error" and current is not baseline:
        _estimate_noise(sp, current, sp.fit.noise)
    result, effects, base_ci = _final_fit(sp, current, free_of, run_many)
    not_significant = []
    while weak := not_distinguished(effects):
        not_significant += [e for e in effects if e["name"] in weak]
        say(f"not significant, dropped: {', '.join(weak)} (every no-effect value inside its 95 % interval)")
        current = Structure([t for t in current.terms if t.effect.name not in weak])
        result, effects, base_ci = _final_fit(sp, current, free_of, run_many)
    final = result.structure
    rows_after = [(data, data.residual_sets([final])[0]) for data in (sp.fit, sp.heldout)]
    tests_after = {k: residual_tests(data, final, rows) for k, (data, rows) in zip(("fit", "heldout"), rows_after,
                                                                                     strict=True)}
    pooled = pooled_input_xcorr(rows_after)
    remaining = remaining_structure([tests_after["fit"], tests_after["heldout"]], pooled)
    sparse = sparse_residual_model(sp.fit, sp.heldout, final)
    if sparse["heldout_r2"] is not None and sparse["heldout_r2"] > SPARSE_R2:
        remaining.append(f"sparse regression explains {sparse['heldout_r2']:.0%} of the held-out vz residual: "
                         f"{sparse['terms']}")
    far = drag_far_from_declared(final.terms[0].values["k_cd0"], prior["k_cd0"])
    if far:
        remaining.append(far)
    wind = _smoothed_winds(sp, final) if sp.fit.noise is not None else {}
    # The held-out metric turbulence does not swamp, for both methods: the vertical innovations of the gust filter,
    # its noise that of the final structure (output error fits it here; the filter-error method already has).
    metric_noise = sp.fit.noise if sp.fit.noise is not None else _fit_noise(sp, final, noise)
    before_after = {k: _metrics(data, [baseline, final], metric_noise) for k, data in (("fit", sp.fit),
                                                                                         ("heldout", sp.heldout))}
    return SysidResult({
        "method": method,
        "noise_model": None if sp.fit.noise is None else sp.fit.noise.to_json(),
        "drops": {"fit": sp.fit_names, "heldout": sp.heldout_names, "heldout_by_time": sp.by_time},
        "loader_notes": {f.name: f.notes for f in flights},
        "imu_time_offset_s": {f.name: f.imu_offset_s for f in flights},
        "gps_latency_s": {f.name: f.gps_latency_s for f in flights},
        "time_shifts": {name: {k: v.to_json() for k, v in c.items()} for name, c in clocks.items()},
        "gyro_bias": {name: [b.to_json() for b in bs] for name, bs in biases.items()},
        "imu_clock_campaign": imu_campaign,
        "temperature": _temperature_report(flights),
        "gust_swing": swing,
        "baseline": {"steps": steps, "factors": baseline.terms[0].values},
        "factors": base_ci,
        "effects": effects,
        "not_significant": not_significant,
        "unexplained": bool(remaining),
        "remaining": remaining,
        "attribution": rounds,
        "sparse_regression": sparse,
        "metric_noise_model": metric_noise.to_json(),
        "metrics": {when: {k: m[j] for k, m in before_after.items()} for j, when in enumerate(("before", "after"))},
        "residual_tests": {"before": residual_tests(sp.heldout, baseline), "after": tests_after["heldout"],
                           "pooled_input_xcorr_after": pooled},
        "channel_scales": scales,
        "thresholds": {"err_min": ERR_MIN, "err_total_claim": ERR_TOTAL_CLAIM, "err_total_min": ERR_TOTAL_MIN,
                       "f_p": F_P, "worse_p": WORSE_P, "gain_p": GAIN_P,
                       "whitened_err_min": WHITENED_ERR_MIN, "acts": ACTS, "direct_share": DIRECT_SHARE,
                       "k_cd0_far": K_CD0_FAR, "max_effects": MAX_EFFECTS,
                       "xcorr_bands": XCORR_FACTOR, "peak_prominence": PEAK_PROMINENCE, "sparse_r2": SPARSE_R2},
    }, before=baseline, after=final, split=sp, wind=wind)
