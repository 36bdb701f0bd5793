"""Output-error fitting: model structures, batched residuals with a batched finite-difference Jacobian, bounded
least squares (:func:`scipy.optimize.least_squares`) and standard errors corrected for coloured residuals.

A :class:`Structure` is the model being fitted: the base factors of Eqs. 25-26 (:class:`AeroFactors`) plus zero or
more effects, each with some parameters free and the others fixed. Parameters are scaled by their bound width so
one finite-difference step (``FD_STEP`` of the width) suits them all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from chute_env.effects import Effect
from chute_env.sysid.filter_error import NoiseModel, innovations, translational_errors
from chute_env.sysid.flight import Flight
from chute_env.sysid.replay import AERO, replay
from chute_env.sysid.residuals import channels, normalized_parts, wind_basis

FD_STEP = 1e-3
MAX_NFEV = 25


@dataclass
class Term:
    """One effect of a structure: its values, and which of them are free."""

    effect: Effect
    values: dict[str, float]
    free: tuple[str, ...] = ()


@dataclass
class Structure:
    terms: list[Term]

    @classmethod
    def base(cls, values: dict | None = None, free=("k_cd0", "k_cda", "k_cm")) -> Structure:
        return cls([Term(AERO, AERO.values(values), tuple(free))])

    def with_term(self, term: Term) -> Structure:
        return Structure([Term(t.effect, dict(t.values), t.free) for t in self.terms] + [term])

    def freeze(self) -> Structure:
        """A copy with every parameter fixed."""
        return Structure([Term(t.effect, dict(t.values)) for t in self.terms])

    @property
    def free(self) -> list[tuple[int, str]]:
        return [(i, k) for i, t in enumerate(self.terms) for k in t.free]

    def theta(self) -> np.ndarray:
        return np.array([self.terms[i].values[k] for i, k in self.free])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        b = np.array([self.terms[i].effect.params[k].bounds for i, k in self.free], dtype=float).reshape(-1, 2)
        return b[:, 0], b[:, 1]

    def free_params(self) -> list:
        """The :class:`~chute_env.effects.Param` of each free parameter, in :attr:`free` order."""
        return [self.terms[i].effect.params[k] for i, k in self.free]

    def periods(self) -> np.ndarray:
        """Each free parameter's period (NaN where it has none; a phase: 2 pi)."""
        return np.array([math.nan if p.period is None else p.period for p in self.free_params()], dtype=float)

    def search_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The bounds the least squares searches: a periodic parameter's widened by half a period on each side, so an
        optimum at the seam (a phase near +-pi) is an interior point and not a bound the search is pinned at."""
        lo, hi = self.bounds()
        half = np.nan_to_num(self.periods() / 2.0)
        return lo - half, hi + half

    def wrapped(self) -> Structure:
        """A copy with every periodic parameter moved by whole periods into its bounds."""
        out = Structure([Term(t.effect, dict(t.values), t.free) for t in self.terms])
        for t in out.terms:
            for k in t.free:
                t.values[k] = t.effect.params[k].wrap(t.values[k])
        return out

    def with_theta(self, theta) -> Structure:
        out = Structure([Term(t.effect, dict(t.values), t.free) for t in self.terms])
        for (i, k), v in zip(self.free, theta, strict=True):
            out.terms[i].values[k] = float(v)
        return out

    def effects(self) -> tuple:
        return tuple((t.effect, dict(t.values)) for t in self.terms)

    def names(self) -> list[str]:
        return [t.effect.name for t in self.terms[1:]]


@dataclass
class Dataset:
    """Flights with their wind bases, the channel scales of the cost, and, for the filter-error method, the noise
    of the translational error model (:mod:`chute_env.sysid.filter_error`): with it, every residual row also
    carries the filter's whitened innovations, and the cost sums them in place of the translational channels."""

    flights: list[Flight]
    scales: dict | None = None
    noise: NoiseModel | None = None
    channels: tuple[str, ...] | None = None  # the cost channels summed; None: all of them
    until: tuple[int, ...] | None = None  # per flight, the leading samples the cost sums; None: all of them

    def __post_init__(self):
        self.bases = [wind_basis(f) for f in self.flights]

    def residual_sets(self, structures: list[Structure], *, errors: bool = False) -> list[list[dict]]:
        """Residual channels of every flight for every structure, from one batched replay; with the filter's noise
        (or ``errors``) also the filter's inputs (:func:`~chute_env.sysid.filter_error.translational_errors`), and
        with the noise its innovations. Output error computes neither."""
        jobs = [(i, s.effects()) for s in structures for i in range(len(self.flights))]
        outs = replay(self.flights, jobs)
        res, k = [], 0
        for _ in structures:
            row = []
            for i, f in enumerate(self.flights):
                r = channels(f, outs[k], self.bases[i])
                if self.noise is not None or errors:
                    r |= translational_errors(f, outs[k])
                if self.noise is not None:
                    r |= innovations(r, self.noise)
                row.append(r)
                k += 1
            res.append(row)
        return res

    def vectors(self, structures: list[Structure]) -> list[np.ndarray]:
        out = []
        for row in self.residual_sets(structures):
            parts = [p[:None if self.until is None else self.until[i]]
                     for i, r in enumerate(row) for p in normalized_parts(r, self.scales, self.channels)]
            self.block_sizes = [len(p) for p in parts]
            out.append(np.concatenate(parts))
        return out

    def n_eff(self, v: np.ndarray) -> float:
        """Effective number of independent samples of a residual vector of this dataset (per channel block)."""
        blocks = np.split(v, np.cumsum(self.block_sizes)[:-1])
        return float(sum(effective_samples(b) for b in blocks))

    def cost(self, structure: Structure) -> float:
        v = self.vectors([structure])[0]
        return float(v @ v)


@dataclass
class FitResult:
    """A fit: the structure at the optimum, its cost, the free parameters' standard errors ``se`` and the degrees
    of freedom ``dof`` of each (infinite for the asymptotic errors; n - 1 where a delete-one-drop jackknife of n
    drops sets it)."""

    structure: Structure
    cost: float
    se: np.ndarray
    n_eff: float
    dof: np.ndarray | None = None

    def ci95(self) -> list[tuple[float, float]]:
        """95 % intervals, clipped to the bounds: Student's t quantile at ``dof`` (Miller 1974: a jackknife's
        error of n pseudo-values has n - 1 degrees of freedom; with four fitting drops the quantile is 3.18, not
        1.96). A periodic parameter's interval is an arc about its value, not clipped: (3.0, 3.3) for a phase holds
        -3.1 as well."""
        lo, hi = self.structure.bounds()
        periodic = np.isfinite(self.structure.periods())
        lo, hi = np.where(periodic, -np.inf, lo), np.where(periodic, np.inf, hi)
        th = self.structure.theta()
        dof = np.full(len(th), math.inf) if self.dof is None else np.asarray(self.dof, dtype=float)
        q = np.where(np.isfinite(dof), stats.t.ppf(0.975, np.where(np.isfinite(dof), dof, 1.0)), stats.norm.ppf(0.975))
        return [(float(max(lo[j], th[j] - q[j] * self.se[j])), float(min(hi[j], th[j] + q[j] * self.se[j])))
                for j in range(len(th))]


def effective_samples(v: np.ndarray) -> float:
    """n (1 - rho1) / (1 + rho1) from the lag-1 autocorrelation of the stacked residual: the number of independent
    samples that coloured residuals are worth (Morelli & Klein's correction, first order)."""
    v = v[v != 0.0]
    if len(v) < 3:
        return float(len(v))
    v = v - v.mean()
    rho = float(np.dot(v[1:], v[:-1]) / max(np.dot(v, v), 1e-30))
    rho = min(max(rho, 0.0), 0.995)
    return len(v) * (1.0 - rho) / (1.0 + rho)


def fit(data: Dataset, structure: Structure, *, max_nfev: int = MAX_NFEV) -> FitResult:
    """Bounded least squares over the structure's free parameters from its current values; periodic parameters are
    searched across their seam (:meth:`Structure.search_bounds`) and returned wrapped into their bounds."""
    b_lo, b_hi = structure.bounds()
    width = np.where(np.isfinite(b_hi - b_lo), b_hi - b_lo, 1.0)
    lo, hi = structure.search_bounds()
    theta0 = structure.theta()
    if not np.all(np.isfinite(theta0)):
        raise ValueError(f"fit: non-finite starting values {dict(zip(structure.free, theta0, strict=True))}")
    theta0 = np.clip(theta0, lo, hi)
    if len(theta0) == 0:
        v = data.vectors([structure])[0]
        return FitResult(structure, float(v @ v), np.zeros(0), data.n_eff(v))
    cache: dict[bytes, np.ndarray] = {}

    def fun(theta):
        key = np.asarray(theta).tobytes()
        if key not in cache:
            cache[key] = data.vectors([structure.with_theta(theta)])[0]
        return cache[key]

    def jac(theta):
        f0 = fun(theta)
        steps = FD_STEP * width
        pts = []
        for j in range(len(theta)):
            th = np.array(theta, dtype=float)
            th[j] = th[j] + steps[j] if th[j] + steps[j] <= hi[j] else th[j] - steps[j]
            pts.append(th)
        vs = data.vectors([structure.with_theta(p) for p in pts])
        return np.stack([(v - f0) / (p[j] - theta[j]) for j, (v, p) in enumerate(zip(vs, pts, strict=True))],
                        axis=1)

    sol = optimize.least_squares(fun, theta0, jac=jac, bounds=(lo, hi), x_scale=width, max_nfev=max_nfev,
                                 xtol=1e-6, ftol=1e-6)
    best = structure.with_theta(sol.x).wrapped()
    v = fun(sol.x)
    n = int(np.count_nonzero(v))
    n_eff = data.n_eff(v)
    cost = float(v @ v)
    dof = max(n - len(theta0), 1)
    try:
        cov = np.linalg.pinv(sol.jac.T @ sol.jac) * cost / dof * (n / max(n_eff, 1.0))
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        se = np.full(len(theta0), math.inf)
    return FitResult(best, cost, se, n_eff)


def _refit_theta(data: Dataset, structure: Structure) -> np.ndarray:
    return fit(data, structure, max_nfev=10).structure.theta()


def jackknife_se(data: Dataset, structure: Structure, run_many=None) -> np.ndarray | None:
    """Delete-one-drop jackknife standard errors of the free parameters (None with fewer than 3 drops).
    ``run_many(fn, arglists)`` runs the refits (default: one after another here; the pipeline passes its executor's).

    Residuals of one drop share one turbulence realization, so the drop-to-drop spread is the honest measure of
    what another campaign would give; the asymptotic errors of :func:`fit` see only the within-drop noise."""
    n = len(data.flights)
    if n < 3 or not structure.free:
        return None
    subs = [Dataset([f for i, f in enumerate(data.flights) if i != k], data.scales, data.noise, data.channels,
                    None if data.until is None else data.until[:k] + data.until[k + 1:]) for k in range(n)]
    refits = [(sub, structure) for sub in subs]
    est = np.array(run_many(_refit_theta, refits) if run_many else [_refit_theta(*a) for a in refits])
    # a periodic parameter's refits, wrapped into its bounds, taken at the turn nearest the full fit's value
    ref = structure.theta()
    est = np.column_stack([p.nearest_turn(est[:, j], ref[j]) for j, p in enumerate(structure.free_params())])
    return np.sqrt((n - 1) / n * np.sum((est - est.mean(axis=0)) ** 2, axis=0))


def best_start(data: Dataset, structures: list[Structure]) -> Structure:
    """The structure of lowest cost among starting points (one batched replay)."""
    vs = data.vectors(structures)
    return structures[int(np.argmin([v @ v for v in vs]))]
