"""Noise-term identification from an Allan-variance curve, with calibrated intervals.

Model (IEEE Std 952-1997 Annex C), τ in s, rate in any unit U::

    σ²(τ) = 3Q²/τ² + N²/τ + (2 ln 2/π)·B² + K²τ/3 + R²τ²/2   [+ Gauss–Markov(σ_GM, T_c)]

Q in U·s, N in U·√s, B in U, K in U/√s, R in U/s (σ_GM in U, T_c in s).

Method (:func:`fit_noise`):

1. **Likelihood.** Each AVAR estimate is modelled as a_i·χ²_{ν_i}/ν_i (a Gamma variable with
   the point's EDF ν_i; NIST SP1065 §5.3): −2 ln L = Σ w_i ν_i (r_i − ln r_i − 1) + const,
   r_i = â_i/a_i (the Gamma deviance).
2. **Correlation of neighbouring τ.** Overlapping AVAR estimates at nearby τ are strongly
   correlated; only octave-spaced points are close to independent (Schlossberger & Howe, NIST,
   "Analysis of powers-of-two calculations of the Allan variance"). Each point therefore carries
   the weight w_i = min(1, width of its cell in log₂ τ / INDEPENDENT_OCTAVES) — a composite
   likelihood that counts about one independent point per INDEPENDENT_OCTAVES octaves whatever
   the grid density. The factor was set by coverage over independent seeds
   (``test_noise.py``: the 68 % intervals cover the truth ≈ 68 % of the time).
3. **Fit.** For a given set of terms the AVAR is linear in the coefficients c_j = term² ≥ 0;
   the maximum likelihood is found by Fisher scoring (iteratively reweighted least squares with
   weights w ν / a², non-negative by dropping a coefficient that turns negative). All subsets
   of the candidate terms are fitted at once (batched).
4. **Selection.** The subset with the lowest information criterion deviance + p·κ is kept,
   κ = max(ln n_eff, PENALTY_MIN) (BIC, with n_eff = Σ w_i, floored at the χ²₁ 99 % point so
   that a term needs a likelihood-ratio test at 1 % to enter; p counts T_c for a Gauss–Markov
   term); never all five by blind least squares.
5. **Intervals.** Profile likelihood: the 68.27 % (95 %) interval is where the profile
   deviance rises by 1 (3.84) above its minimum — χ²₁ quantiles (Wilks); the other
   coefficients are re-fitted (≥ 0) at each trial value.
6. **Absent terms** get ``identified=False``, no value and a reason: "the record is too
   short for K: needs ≈ X h" for a rising term (K, R) whose best value, added to the selected
   model, is more than 1σ from 0 (deviance gain ≥ 1) but short of the threshold; X is the
   record length at which a term of that size would pass it: the model with the term, noise-
   free, on the τ grid of a longer record (extended to T/4, every EDF scaled ∝ T), fitted
   without it. Otherwise "not supported by the data"
   with the deviance gain. A one-sided 95 % upper limit (Wald, at the c ≥ 0 boundary) is
   given as ``upper95``.
7. **A hump is not flicker.** Without the Gauss–Markov candidates (``gauss_markov=False``) the
   top of a first-order Markov hump reads as a flicker floor, and B would come out with a tight
   interval although the record holds no flicker at all. So when B is selected, the selected
   model with a Gauss–Markov term in B's place (T_c on the same 24-point grid; one parameter
   more) is fitted too; if its criterion is lower — if ``gauss_markov=True`` would prefer the
   hump — B is "not identified" with that reason (its ``upper95`` is B's 95 % profile bound).

References
----------
IEEE Std 952-1997, Annex C. NIST SP1065 (W. J. Riley, 2008), §5.3 (χ² statistics of AVAR).
Lv et al., "Allan variance method for gyro noise analysis using weighted least square algorithm",
Optik 126 (2015) 2529–2534 (weighting by point accuracy). G. Schwarz, "Estimating the dimension
of a model", Ann. Statist. 6 (1978) (BIC).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .ci import _check_runs as _runs
from .ci import chi2_ppf
from .safe import finite_or_none as _jnum
from .simnoise import FLICKER_LEVEL, gm_avar
from .units import TERM_POWER, TERMS

__all__ = [
    "GOF_LEVEL",
    "INDEPENDENT_OCTAVES",
    "PENALTY_MIN",
    "TERMS",
    "UNIT_POWER",
    "BiasStability",
    "NoiseFit",
    "Reading",
    "Term",
    "WelchARW",
    "basis",
    "bias_stability",
    "fit_noise",
    "readings",
    "slope_readings",
    "welch_arw",
]

#: Unit of each coefficient is U·s^p with p = UNIT_POWER[name] (U: unit of the rate samples):
#: the five terms' powers of :mod:`imulog.units`, and σ_GM in U.
UNIT_POWER: dict[str, float] = {**TERM_POWER, "GM": 0.0}

#: Width in octaves of τ that counts as one independent AVAR point (see the module docstring).
INDEPENDENT_OCTAVES = 2.5

#: Smallest deviance drop that admits one more parameter: the per-parameter penalty of the
#: selection criterion is max(ln n_eff, PENALTY_MIN). ln n_eff (BIC) alone is only ≈ 1.6 for
#: the ≈ 5 independent points of a typical curve, which admits a spurious term in ≈ 1 record of
#: 8; 6.63 is the χ²₁ 99 % point (a likelihood-ratio test at 1 % per term).
PENALTY_MIN = 6.634896601021214

#: Quantile of χ²(n_eff − p) above which the deviance means "the model does not describe the
#: curve" (a false alarm in 1 of 1000 curves the model does describe, if the EDFs are right).
GOF_LEVEL = 0.999

#: Terms whose region is the long-τ end of the curve, limited directly by the record length:
#: only these get a "record too short" reason.
_RISING = ("K", "R")

_Q68 = 1.0  # χ²₁ quantile at 68.27 %
_Q95 = 3.841458820694124  # χ²₁ quantile at 95 %


def basis(name: str, tau: np.ndarray) -> np.ndarray:
    """AVAR of one term per unit coefficient², at τ (s): 3/τ² (Q), 1/τ (N), 2 ln2/π (B), τ/3 (K),
    τ²/2 (R); so a term of value c has AVAR c²·basis and ADEV c·√basis (U² per U²·s^{2p})."""
    if name == "Q":
        return 3.0 / (tau * tau)
    if name == "N":
        return 1.0 / tau
    if name == "B":
        return np.full_like(tau, FLICKER_LEVEL)
    if name == "K":
        return tau / 3.0
    if name == "R":
        return tau * tau / 2.0
    raise ValueError(f"unknown term {name!r}; terms are {', '.join(TERMS)}")


@dataclass(frozen=True)
class Term:
    """One identified (or not identified) noise term.

    Attributes
    ----------
    name : str
        'Q', 'N', 'B', 'K', 'R', 'GM' (Gauss–Markov σ) or 'Tc' (its correlation time).
    value : float or None
        Maximum-likelihood value in U·s^unit_power (Tc: s); None when not identified.
    ci68, ci95 : (float, float) or None
        Profile-likelihood intervals, same unit; the upper end may be ``inf`` (unbounded by the
        data). None when not identified.
    identified : bool
        True when the term is in the selected model and its 68 % interval excludes 0 and is
        bounded (B: and a Gauss–Markov hump in its place does not fit better; module
        docstring, step 7).
    reason : str
        Why the term is (not) identified, in words.
    unit_power : float or None
        The unit is U·s^unit_power (None for Tc, which is in s).
    upper95 : float or None
        For a term not selected: one-sided 95 % upper limit when it is added to the selected
        model, √(ĉ + 1.645 σ_Wald(c)) with c = value² (U·s^unit_power); for a B set aside for a
        Gauss–Markov hump (module docstring, step 7): its 95 % profile bound; None otherwise.
    needed_s : float or None
        For a rising term (K, R) whose reason is "the record is too short": the record length
        at which a term of its best-fit size would be selected, s; None otherwise.
    """

    name: str
    value: float | None
    ci68: tuple[float, float] | None
    ci95: tuple[float, float] | None
    identified: bool
    reason: str
    unit_power: float | None
    upper95: float | None = None
    needed_s: float | None = None


@dataclass(frozen=True)
class NoiseFit:
    """Result of :func:`fit_noise`.

    Attributes
    ----------
    terms : dict of str to Term
        Always the five keys 'Q', 'N', 'B', 'K', 'R'.
    gm : tuple of (Term, Term) or None
        (σ_GM in U, T_c in s) when ``gauss_markov=True`` was asked for, else None.
    coef : dict of str to float
        AVAR coefficients c = value² of the selected model (U²·s^{2p}); absent terms 0. Key
        'GM' holds σ_GM², 'Tc' holds T_c (s).
    selected : tuple of str
        Terms of the selected model.
    deviance : float
        Weighted Gamma deviance of the selected model (≈ χ² with n_eff − p dof if it fits).
    n_eff : float
        Effective number of independent points Σ w_i.
    bic : dict of str to float
        Selection criterion (deviance + p·κ, see the module docstring) of every model without a
        Gauss–Markov term, keyed by the '+'-joined term names (inf: its fit put a coefficient at
        0, i.e. it is a smaller model).
    warnings : tuple of str
        E.g. a model that does not describe the curve.
    """

    terms: dict[str, Term]
    gm: tuple[Term, Term] | None
    coef: dict[str, float]
    selected: tuple[str, ...]
    deviance: float
    n_eff: float
    bic: dict[str, float] = field(repr=False)
    warnings: tuple[str, ...] = ()

    def term_avar(self, name: str, tau_s: np.ndarray | float) -> np.ndarray:
        """AVAR of one term of the selected model at ``tau_s`` (s), U² (zeros if absent)."""
        t = np.asarray(tau_s, dtype=np.float64)
        if name == "GM":
            if "GM" not in self.selected:
                return np.zeros_like(t)
            return gm_avar(t, math.sqrt(self.coef["GM"]), self.coef["Tc"])
        return self.coef.get(name, 0.0) * basis(name, t)

    def model_avar(self, tau_s: np.ndarray | float) -> np.ndarray:
        """AVAR of the selected model at ``tau_s`` (s), U²."""
        t = np.asarray(tau_s, dtype=np.float64)
        a = np.zeros_like(t)
        for name in self.selected:
            a = a + self.term_avar(name, t)
        return a


# ---------------------------------------------------------------------------------------------
# Batched Gamma-deviance fits


def _deviance(ahat: np.ndarray, wnu: np.ndarray, a: np.ndarray) -> np.ndarray:
    r = ahat / a
    return np.sum(wnu * (r - np.log(r) - 1.0), axis=-1)


def _model(F: np.ndarray, off: np.ndarray, c: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """off + F·c per problem, kept ≥ ``floor`` (a problem with every column dropped and no
    offset would be 0; its deviance is then huge and it is never selected)."""
    return np.maximum(off + np.matmul(F, c[:, :, None])[:, :, 0], floor)


def _fit_batch(F: np.ndarray, ahat: np.ndarray, wnu: np.ndarray, mask: np.ndarray,
               offset: np.ndarray | None = None, c0: np.ndarray | None = None,
               iters: int = 30) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximum-likelihood non-negative coefficients for many term sets at once.

    Parameters
    ----------
    F : ndarray, shape (S, K, p) or (K, p)
        Basis (AVAR per unit coefficient) of each of p columns at K points.
    ahat, wnu : ndarray, shape (K,)
        Measured AVAR and weight·EDF of each point.
    mask : ndarray of bool, shape (S, p)
        Active columns of each of S problems.
    offset : ndarray, shape (S, K), optional
        Fixed AVAR added to each problem's model (profile fits).
    c0 : ndarray, shape (S, p), optional
        Starting coefficients (warm start).

    Returns
    -------
    c : ndarray, shape (S, p)
        Coefficients (0 for inactive or dropped columns).
    dev : ndarray, shape (S,)
        Deviance at c.
    mask : ndarray of bool, shape (S, p)
        Columns still active (a coefficient that turned negative is dropped).
    """
    S, p = mask.shape
    if F.ndim == 2:
        F = np.broadcast_to(F, (S, *F.shape))
    mask = mask.copy()
    off = np.zeros((S, ahat.size)) if offset is None else offset
    resid0 = ahat - off  # (S, K)
    floor = 1e-12 * ahat
    eye = np.eye(p, dtype=bool)
    if c0 is None:
        W = np.broadcast_to(wnu / (ahat * ahat), (S, ahat.size))
    else:
        W = wnu / _model(F, off, np.where(mask, c0, 0.0), floor) ** 2
    c = np.zeros((S, p))
    dev_prev = np.full(S, np.inf)
    for it in range(iters):
        Fm = F * mask[:, None, :]
        WF = Fm * W[:, :, None]
        A = np.matmul(WF.transpose(0, 2, 1), Fm)
        b = np.matmul(resid0[:, None, :], WF)[:, 0, :]
        d = np.sqrt(np.diagonal(A, axis1=1, axis2=2))
        d = np.where(mask & (d > 0), d, 1.0)
        As = A / (d[:, :, None] * d[:, None, :])
        inact = ~(mask[:, :, None] & mask[:, None, :])
        As[inact] = 0.0
        As[inact & eye] = 1.0
        # a ridge of 1e-10 on the unit (Jacobi-scaled) diagonal: nearly collinear columns (few
        # points, overlapping slopes) stay solvable; such a model never wins the selection
        As[:, np.arange(p), np.arange(p)] += 1e-10
        cn = np.linalg.solve(As, (b / d)[..., None])[..., 0] / d
        cn = np.where(mask, cn, 0.0)
        neg = cn < 0
        if neg.any():
            mask &= ~neg
            cn = np.where(mask, cn, 0.0)
        a = _model(F, off, cn, floor)
        W = wnu / (a * a)
        dev = _deviance(ahat, wnu, a)
        # converged when no deviance moves by more than 1e-6 + 1e-4·dev (the decisions use
        # differences of order 1 near the best models; a model far worse only needs to stay
        # far worse) and no coefficient was dropped in this step
        done = it > 1 and not neg.any() and bool(
            np.all(np.abs(dev - dev_prev) <= 1e-6 + 1e-4 * dev))
        c = cn
        dev_prev = dev
        if done:
            break
    a = _model(F, off, c, floor)
    return c, _deviance(ahat, wnu, a), mask


# ---------------------------------------------------------------------------------------------


def _weights(tau: np.ndarray) -> np.ndarray:
    """Octave share of each point: min(1, cell width in log₂ τ / INDEPENDENT_OCTAVES)."""
    lt = np.log2(tau)
    if lt.size == 1:
        return np.ones(1)
    mid = 0.5 * (lt[1:] + lt[:-1])
    lo = np.concatenate(([lt[0] - (mid[0] - lt[0])], mid))
    hi = np.concatenate((mid, [lt[-1] + (lt[-1] - mid[-1])]))
    return np.minimum(1.0, (hi - lo) / INDEPENDENT_OCTAVES)


def _fmt_len(seconds: float) -> str:
    if seconds >= 3600.0:
        return f"{seconds / 3600.0:.3g} h"
    if seconds >= 60.0:
        return f"{seconds / 60.0:.3g} min"
    return f"{seconds:.3g} s"


def _check_inputs(tau_s, avar, edf, n_samples, rate_hz):
    tau = np.asarray(tau_s, dtype=np.float64).reshape(-1)
    av = np.asarray(avar, dtype=np.float64).reshape(-1)
    nu = np.asarray(edf, dtype=np.float64).reshape(-1)
    if not (tau.size == av.size == nu.size):
        raise ValueError(
            f"tau_s, avar and edf must have the same length, not {tau.size}, {av.size}, {nu.size}")
    if tau.size < 2:
        raise ValueError(f"need at least 2 tau points to fit noise terms, not {tau.size}")
    for name, v in (("tau_s", tau), ("avar", av), ("edf", nu)):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} contains NaN or infinity")
        if not np.all(v > 0):
            raise ValueError(f"{name} must be > 0 everywhere (min {v.min():g})")
    if not np.all(np.diff(tau) > 0):
        raise ValueError("tau_s must be strictly increasing")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be positive and finite, not {rate_hz!r}")
    if int(n_samples) != n_samples or n_samples < 2:
        raise ValueError(f"n_samples must be an integer >= 2, not {n_samples!r}")
    return tau, av, nu


def _wald_sd(F, wnu, mask, c, j):
    """Wald standard error of c_j: Var c = 2 H⁻¹, H = Fᵀ diag(w ν / a²) F over the active
    columns (−2 ln L = deviance), a = F·c (c_j may be 0). Returns inf if H is singular."""
    act = np.nonzero(mask)[0]
    Fa = F[:, act]
    a = np.maximum(Fa @ c[act], 1e-300)
    H = (Fa * (wnu / (a * a))[:, None]).T @ Fa
    d = np.sqrt(np.diag(H))
    if not np.all(d > 0):
        return math.inf
    try:
        Hi = np.linalg.inv(H / np.outer(d, d)) / np.outer(d, d)
    except np.linalg.LinAlgError:
        return math.inf
    v = 2.0 * Hi[int(np.searchsorted(act, j)), int(np.searchsorted(act, j))]
    return math.sqrt(v) if v > 0 and math.isfinite(v) else math.inf


_G = np.array([0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.5, 7.5, 10.0])  # profile grid, Wald σ of ln c


def _profile_many(jobs, ahat, wnu):
    """Profile-likelihood bounds for many (model, term) jobs in one batch.

    Each job is (F (K, p), mask (p,), j, c_hat (p,), dmin, levels). The profile deviance rise
    Δ(c_j) = min over the other active coefficients (≥ 0) of dev − dmin is evaluated on a grid
    c_j = ĉ_j·exp(±g·s) (g in _G, s ≈ the relative Wald error of c_j) plus c_j = 0; each level
    crossing is bracketed, interpolated linearly in (ln c, √Δ) and refined by two more
    evaluations. Returns a list of arrays (len(levels), 2) of (lo, hi): lo = 0 when Δ(0) stays
    below the level, hi = inf when the grid end (ĉ·e^{10 s}) does not reach it.
    """
    rowsF, rowsM, rowsOff, rowsC0 = [], [], [], []

    def add(F, mask, j, chat, xs):
        other = mask.copy()
        other[j] = False
        for x in xs:
            rowsF.append(F)
            rowsM.append(other)
            rowsOff.append(x * F[:, j])
            rowsC0.append(np.where(other, chat, 0.0))

    def run():
        if not rowsF:
            return np.empty(0)
        _, dev, _ = _fit_batch(np.stack(rowsF), ahat, wnu, np.array(rowsM),
                               offset=np.array(rowsOff), c0=np.array(rowsC0), iters=40)
        return dev

    grids = []
    for F, mask, j, chat, _dmin, _lev in jobs:
        sd = _wald_sd(F, wnu, mask, chat, j)
        srel = min(max(sd / chat[j], 1e-9), 1e3) if math.isfinite(sd) else 1.0
        s = math.log1p(srel) if srel < 1.0 else srel
        up = chat[j] * np.exp(_G * s)
        lo = chat[j] * np.exp(-_G * s)
        xs = np.concatenate(([0.0], lo[::-1], [chat[j]], up))
        grids.append(xs)
        add(F, mask, j, chat, xs)
    dev = run()
    out = []
    pos = 0
    brackets = []  # (job, level index, side, x0, x1, d0, d1)
    for ji, (_F, _mask, _j, _chat, dmin, levels) in enumerate(jobs):
        xs = grids[ji]
        dd = np.maximum(dev[pos:pos + xs.size] - dmin, 0.0)
        pos += xs.size
        k0 = xs.size // 2
        res = np.empty((len(levels), 2))
        for li, q in enumerate(levels):
            res[li] = (0.0, math.inf)
            for side in ("lo", "hi"):
                sx = xs[:k0 + 1][::-1] if side == "lo" else xs[k0:]
                sd = dd[:k0 + 1][::-1] if side == "lo" else dd[k0:]
                idx = np.nonzero(sd >= q)[0]
                if idx.size == 0:
                    continue
                i = int(idx[0])
                brackets.append((ji, li, side, sx[i - 1], sx[i], sd[i - 1], sd[i], q))
        out.append(res)
    # two refinement steps: evaluate at each interpolated crossing and re-interpolate
    for _ in range(2):
        guesses = [_cross(x0, x1, d0, d1, q) for (_, _, _, x0, x1, d0, d1, q) in brackets]
        rowsF.clear(); rowsM.clear(); rowsOff.clear(); rowsC0.clear()  # noqa: E702
        for (ji, *_), g in zip(brackets, guesses, strict=True):
            F, mask, j, chat, *_ = jobs[ji]
            add(F, mask, j, chat, [g])
        dev2 = run()
        for bi, (ji, li, side, x0, x1, d0, d1, q) in enumerate(brackets):
            g = guesses[bi]
            dg = max(float(dev2[bi]) - jobs[ji][4], 0.0)
            if dg >= q:
                x1, d1 = g, dg
            else:
                x0, d0 = g, dg
            brackets[bi] = (ji, li, side, x0, x1, d0, d1, q)
    for ji, li, side, x0, x1, d0, d1, q in brackets:
        out[ji][li, 0 if side == "lo" else 1] = _cross(x0, x1, d0, d1, q)
    return out


def _cross(x0, x1, d0, d1, q):
    """Where the deviance rise reaches q between (x0, d0) and (x1, d1): linear in (ln x, √Δ),
    or in (x, √Δ) when x0 = 0."""
    s0, s1, sq = math.sqrt(d0), math.sqrt(d1), math.sqrt(q)
    if s1 == s0:
        return x1
    t = (sq - s0) / (s1 - s0)
    if x0 <= 0.0 or x1 <= 0.0:
        return x0 + t * (x1 - x0)
    return math.exp(math.log(x0) + t * (math.log(x1) - math.log(x0)))


def fit_noise(tau_s: np.ndarray, avar: np.ndarray, edf: np.ndarray, *, n_samples: int,
              rate_hz: float, terms: tuple[str, ...] = TERMS,
              gauss_markov: bool = False) -> NoiseFit:
    """Identify the IEEE 952 noise terms an Allan-variance curve supports, with intervals.

    Parameters
    ----------
    tau_s : array_like, shape (K,)
        Averaging times τ, s, strictly increasing.
    avar : array_like, shape (K,)
        Allan variance at each τ, U² (U: unit of the rate samples, e.g. rad/s).
    edf : array_like, shape (K,)
        Equivalent degrees of freedom of each point (e.g. Greenhall–Riley or NIST SP1065
        Table 5 for the point's noise type).
    n_samples : int
        Number of rate samples of the record (record length T = n_samples / rate_hz).
    rate_hz : float
        Sample rate, Hz.
    terms : tuple of str
        Candidate terms, a subset of ('Q', 'N', 'B', 'K', 'R'). The others are reported as
        "not fitted".
    gauss_markov : bool
        Also consider a first-order Gauss–Markov term (σ_GM, T_c), T_c searched over
        [τ_min/2, 2 τ_max].

    Returns
    -------
    NoiseFit
        Terms with values and 68 %/95 % intervals (unit U·s^unit_power: Q U·s, N U·√s, B U,
        K U/√s, R U/s), the model coefficients and curve, the selection table and warnings.

    Raises
    ------
    ValueError
        Arrays of different lengths, fewer than 2 points, non-positive or non-finite values,
        τ not increasing, an unknown term, a bad rate or sample count.
    """
    tau, ahat, nu = _check_inputs(tau_s, avar, edf, n_samples, rate_hz)
    terms = tuple(terms)
    for t in terms:
        if t not in TERMS:
            raise ValueError(f"unknown term {t!r}; terms are {', '.join(TERMS)}")
    if not terms and not gauss_markov:
        raise ValueError("no candidate terms to fit")
    T = n_samples / rate_hz
    w = _weights(tau)
    wnu = w * nu
    n_eff = float(w.sum())
    pen = max(math.log(max(n_eff, 2.0)), PENALTY_MIN)

    cols = list(terms)
    Fb = np.stack([basis(t, tau) for t in cols], axis=1) if cols else np.zeros((tau.size, 0))
    p5 = len(cols)
    # at most as many coefficients as points (a GM term adds two)
    subsets = [s for r in range(1, min(p5, tau.size) + 1)
               for s in itertools.combinations(range(p5), r)]

    # Gauss–Markov candidates: T_c grid; GM is one extra column (σ² coefficient) per T_c.
    if gauss_markov:
        tcs = np.exp(np.linspace(math.log(tau[0] / 2.0), math.log(2.0 * tau[-1]), 24))
    else:
        tcs = np.empty(0)
    rows_mask, rows_F, rows_tc, rows_key = [], [], [], []
    Fz = np.concatenate((Fb, np.zeros((tau.size, 1))), axis=1)
    for s in subsets:
        mk = np.zeros(p5 + 1, dtype=bool)
        mk[list(s)] = True
        rows_mask.append(mk)
        rows_F.append(Fz)
        rows_tc.append(math.nan)
        rows_key.append(tuple(cols[i] for i in s))
    for tc in tcs:
        gcol = gm_avar(tau, 1.0, tc)[:, None]
        Fg = np.concatenate((Fb, gcol), axis=1)
        for s in [(), *subsets]:
            mk = np.zeros(p5 + 1, dtype=bool)
            mk[list(s)] = True
            mk[p5] = True
            rows_mask.append(mk)
            rows_F.append(Fg)
            rows_tc.append(tc)
            rows_key.append((*(cols[i] for i in s), "GM"))
    M = np.array(rows_mask)
    Fall = np.array(rows_F)
    c, dev, mfin = _fit_batch(Fall, ahat, wnu, M)
    valid = np.all(mfin == M, axis=1)
    npar = M.sum(axis=1) + np.where(np.isnan(rows_tc), 0, 1)
    bic = dev + npar * pen
    bic_v = np.where(valid, bic, np.inf)
    best = int(np.argmin(bic_v))

    best_tc = rows_tc[best]
    Fbest = Fall[best]
    if gauss_markov:
        # Refine T_c of every Gauss–Markov model around its best grid value: five rounds of
        # 9-point local grids, each 4× narrower (final step ≈ 0.1 % of T_c), all models batched.
        ratio = float(tcs[1] / tcs[0])
        gm_best: dict[tuple[str, ...], int] = {}
        for i, k in enumerate(rows_key):
            if "GM" in k and valid[i] and (k not in gm_best or dev[i] < dev[gm_best[k]]):
                gm_best[k] = i
        idx = list(gm_best.values())
        span = ratio
        for _ in range(5):
            g = np.exp(np.linspace(-math.log(span), math.log(span), 9))
            tgrid = np.array([rows_tc[i] for i in idx])[:, None] * g[None, :]
            Fg = np.empty((len(idx) * g.size, tau.size, p5 + 1))
            Fg[:, :, :p5] = Fb
            Fg[:, :, p5] = gm_avar(tau[None, :], 1.0, tgrid.reshape(-1, 1))
            mg0 = np.repeat(M[idx], g.size, axis=0)
            cg, dg, mg = _fit_batch(Fg, ahat, wnu, mg0)
            dg = np.where(np.all(mg == mg0, axis=1), dg, np.inf).reshape(len(idx), g.size)
            for r, i in enumerate(idx):
                k = int(np.argmin(dg[r]))
                if dg[r, k] < dev[i]:
                    rows_tc[i] = float(tgrid[r, k])
                    dev[i] = dg[r, k]
                    c[i] = cg[r * g.size + k]
                    Fall[i] = Fg[r * g.size + k]
            span = span ** 0.25
        bic = dev + npar * pen
        bic_v = np.where(valid, bic, np.inf)
        best = int(np.argmin(bic_v))
        best_tc = rows_tc[best]
        Fbest = Fall[best]

    sel_key = rows_key[best]
    mbest = M[best]
    cbest = c[best]
    dmin = float(dev[best])
    key_index = {k: i for i, k in enumerate(rows_key) if math.isnan(rows_tc[i])}
    bic_table = {"+".join(k): float(bic_v[i]) for k, i in key_index.items()}

    names = [*cols, "GM"]
    result_terms: dict[str, Term] = {}
    coef: dict[str, float] = {t: 0.0 for t in TERMS}
    warnings: list[str] = []

    # Intervals of the selected terms (one batch).
    sel_j = [j for j in range(len(names)) if mbest[j]]
    bounds = _profile_many([(Fbest, mbest, j, cbest, dmin, (_Q68, _Q95))
                            for j in sel_j], ahat, wnu)
    for j, b in zip(sel_j, bounds, strict=True):
        name = names[j]
        coef[name] = float(cbest[j])
        val = math.sqrt(cbest[j])
        ci68 = (math.sqrt(b[0, 0]), math.sqrt(b[0, 1]))
        ci95 = (math.sqrt(b[1, 0]), math.sqrt(b[1, 1]))
        ident = ci68[0] > 0 and math.isfinite(ci68[1])
        if ident:
            reason = ("selected (information criterion); profile-likelihood intervals "
                      "(deviance rise 1 and 3.84)")
        elif not math.isfinite(ci68[1]):
            reason = "unconstrained: the data set no upper bound on it"
        else:
            reason = "unconstrained: its 68 % interval reaches 0"
        result_terms[name] = Term(name, val if ident else None, ci68 if ident else None,
                                  ci95 if ident else None, ident, reason, UNIT_POWER[name])
    if "GM" in sel_key:
        coef["GM"] = float(cbest[p5])
        coef["Tc"] = best_tc

    # B against a Gauss–Markov hump: without the Gauss–Markov candidates a hump's top reads as
    # a flicker floor with a tight interval; B is reported only when the fit with them
    # (gauss_markov=True) would also keep B rather than a hump in its place.
    hump = _hump_instead_of_b(sel_key, cols, Fb, ahat, wnu, tau, pen) if not gauss_markov \
        else None
    if hump is not None and hump[0] < float(bic_v[best]) and result_terms["B"].identified:
        t = result_terms["B"]
        result_terms["B"] = Term(
            "B", None, None, None, False,
            f"a Gauss–Markov bias (correlation time ≈ {_fmt_len(hump[1])}) fits the curve better "
            f"than flicker (selection criterion {hump[0] - float(bic_v[best]):+.3g} with it "
            "instead of B): the floor is a hump, not bias instability; analyse with "
            "--gauss-markov", UNIT_POWER["B"], upper95=t.ci95[1] if t.ci95 else None)

    # Reasons for the terms not selected: fit each with the selected model, then the one-sided
    # 95 % upper limits in one batch.
    absent = [j for j in range(p5) if not mbest[j]]
    if absent:
        mks = np.array([mbest | (np.arange(mbest.size) == j) for j in absent])
        ca, da, ma = _fit_batch(Fbest, ahat, wnu, mks)
        ca = np.where(ma, ca, 0.0)
        da = np.where(ma[np.arange(len(absent)), absent], da, dmin)
    for i, j in enumerate(absent):
        name = cols[j]
        gain = max(dmin - float(da[i]), 0.0)
        # one-sided 95 % upper limit at the boundary c_j ≥ 0: ĉ_j + 1.645 σ_Wald(c_j)
        sd = _wald_sd(Fbest, wnu, mks[i], ca[i], j)
        upper = math.sqrt(ca[i][j] + 1.6448536269514722 * sd) if math.isfinite(sd) else math.inf
        z = math.sqrt(gain)
        need = None
        if z >= 1.0 and name in _RISING:
            need = _needed_length(tau, nu, T, cols, best_tc, ca[i], mbest, pen)
        gains = f"adding it lowers the deviance by {gain:.2g}, a term must gain {pen:.3g}"
        if z < 1.0:
            reason = f"not supported by the data ({gains}; best value within 1σ of 0)"
        elif need is None:
            reason = f"not supported by the data ({gains})"
        else:
            reason = (f"the record is too short for {name}: needs ≈ {_fmt_len(need)} "
                      f"(a term of its best-fit size, {math.sqrt(ca[i][j]):.3g}, would then be "
                      f"selected; now {gains})")
        result_terms[name] = Term(name, None, None, None, False, reason, UNIT_POWER[name],
                                  upper95=upper, needed_s=None if z < 1.0 else need)
    for name in TERMS:
        if name not in cols:
            result_terms[name] = Term(name, None, None, None, False,
                                      "not fitted (not among the candidate terms)",
                                      UNIT_POWER[name])

    gm_terms = None
    if gauss_markov:
        if "GM" in sel_key:
            g = result_terms.pop("GM")
            if g.identified:
                c68, c95 = _tc_profile(Fb, ahat, wnu, mbest, best_tc, dmin, tau)
                tc_term = Term("Tc", best_tc, c68, c95, True,
                               "correlation time of the selected Gauss–Markov term; profile-"
                               "likelihood intervals (σ_GM's interval is at this T_c)", None)
            else:
                tc_term = Term("Tc", None, None, None, False, g.reason, None)
            gm_terms = (g, tc_term)
        else:
            gm_terms = (Term("GM", None, None, None, False,
                             "not supported by the data (the selection criterion prefers a "
                             "model without it)", 0.0),
                        Term("Tc", None, None, None, False, "no Gauss–Markov term", None))

    # Goodness of fit: the deviance is ≈ χ² with n_eff − p dof if the model fits; warn above
    # its 99.9 % point.
    dof = max(n_eff - npar[best], 1.0)
    if dmin > float(chi2_ppf(GOF_LEVEL, dof)):
        a_mod = Fbest @ cbest
        nsig = (ahat / a_mod - 1.0) / np.sqrt(2.0 / nu)
        worst = int(np.argmax(np.abs(nsig)))
        warnings.append(
            f"the model does not describe the curve (deviance {dmin:.3g}, above the 99.9 % point "
            f"{float(chi2_ppf(GOF_LEVEL, dof)):.3g} for {dof:.2g} dof); worst at τ = "
            f"{tau[worst]:.3g} s "
            f"({nsig[worst]:+.1f} σ): "
            "structure outside the five-term model (filtering, a sinusoid, temperature) or "
            "EDFs that are too large")
    result_terms = {k: result_terms[k] for k in TERMS}
    coef_out = {k: coef[k] for k in TERMS}
    if "GM" in sel_key:
        coef_out["GM"] = coef["GM"]
        coef_out["Tc"] = coef["Tc"]
    return NoiseFit(terms=result_terms, gm=gm_terms, coef=coef_out,
                    selected=tuple(k for k in sel_key), deviance=dmin, n_eff=n_eff,
                    bic=bic_table, warnings=tuple(warnings))


def _hump_instead_of_b(sel_key, cols, Fb, ahat, wnu, tau, pen):
    """(criterion, T_c) of the selected model with a Gauss–Markov term (σ_GM and T_c: one more
    parameter) in place of B, T_c the best of the 24-point grid :func:`fit_noise` searches
    ([τ_min/2, 2 τ_max]); None when B is not selected."""
    if "B" not in sel_key:
        return None
    keep = np.array([c in sel_key and c != "B" for c in cols] + [True], dtype=bool)
    tcs = np.exp(np.linspace(math.log(tau[0] / 2.0), math.log(2.0 * tau[-1]), 24))
    F = np.empty((tcs.size, tau.size, len(cols) + 1))
    F[:, :, :-1] = Fb
    F[:, :, -1] = gm_avar(tau[None, :], 1.0, tcs[:, None])
    mask = np.broadcast_to(keep, (tcs.size, keep.size))
    _, dev, mfin = _fit_batch(F, ahat, wnu, mask)
    dev = np.where(np.all(mfin == mask, axis=1), dev, np.inf)
    i = int(np.argmin(dev))
    return float(dev[i]) + (len(sel_key) + 1) * pen, float(tcs[i])


def _tc_profile(Fb, ahat, wnu, mask, tc, dmin, tau):
    """68 % and 95 % profile intervals of T_c: the deviance, re-fitted over the other
    coefficients, on T_c·e^g, g ∈ [−4, 4] (97 points), crossings interpolated in (ln T_c, √Δ);
    a bound beyond the grid is 0 or inf."""
    g = np.linspace(-4.0, 4.0, 97)
    tg = tc * np.exp(g)
    p5 = Fb.shape[1]
    F = np.empty((tg.size, tau.size, p5 + 1))
    F[:, :, :p5] = Fb
    F[:, :, p5] = gm_avar(tau[None, :], 1.0, tg[:, None])
    _, dev, _ = _fit_batch(F, ahat, wnu, np.broadcast_to(mask, (tg.size, mask.size)))
    dd = np.maximum(dev - dmin, 0.0)
    k0 = int(np.argmin(dd))
    out = []
    for q in (_Q68, _Q95):
        lo, hi = 0.0, math.inf
        for side in (-1, 1):
            idx = np.arange(k0, -1, -1) if side < 0 else np.arange(k0, tg.size)
            hit = np.nonzero(dd[idx] >= q)[0]
            if hit.size:
                i1, i0 = idx[hit[0]], idx[hit[0] - 1]
                x = _cross(tg[i0], tg[i1], dd[i0], dd[i1], q)
                lo, hi = (x, hi) if side < 0 else (lo, x)
        out.append((lo, hi))
    return out[0], out[1]


def _design(tau: np.ndarray, cols: list[str], tc: float) -> np.ndarray:
    """Basis columns (the power-law terms ``cols``, then the Gauss–Markov column, zero when
    ``tc`` is NaN) at ``tau``, shape (K, len(cols) + 1)."""
    F = np.zeros((tau.size, len(cols) + 1))
    for k, name in enumerate(cols):
        F[:, k] = basis(name, tau)
    if not math.isnan(tc):
        F[:, -1] = gm_avar(tau, 1.0, tc)
    return F


def _needed_length(tau, nu, T, cols, tc, c_with, mask_without, pen):
    """Record length (s) at which the term dropped from ``mask_without`` would pass the
    selection threshold, if the model with it (coefficients ``c_with``) were the truth.

    For each candidate length T' = T·2^{k/4} (k = 1 … 80) the noise-free curve of that model is
    built on the given τ grid continued at its last log spacing (at most 10 per decade) up to
    T'/4, with every EDF scaled
    by T'/T (EDF ∝ T/τ) and the new points continuing the last point's EDF as ν_last·(T'/T)·
    (τ_last/τ); the model without the term is fitted to it (weights as in the fit) and its
    deviance is the expected gain of the term (the "median experiment"). Returns the first T'
    whose gain reaches ``pen``, or None within 10⁶·T.
    """
    fac = 2.0 ** (np.arange(1, 81) / 4.0)
    step = max(math.log(tau[-1] / tau[-2]), math.log(10.0) / 10.0)  # ≤ 10 points per decade
    n_ext = math.ceil(math.log(fac[-1]) / step)
    tx = np.concatenate((tau, tau[-1] * np.exp(step * np.arange(1, n_ext + 1))))
    nux = np.concatenate((nu, nu[-1] * tau[-1] / tx[tau.size:]))
    Fx = _design(tx, cols, tc)
    ax = np.maximum(Fx @ c_with, 1e-300)
    wx = _weights(tx)
    keep = tx[None, :] <= np.maximum(T * fac[:, None] / 4.0, tau[-1])
    wnu = np.where(keep, wx[None, :] * nux[None, :] * fac[:, None], 0.0)
    _, dev, _ = _fit_batch(Fx, ax, wnu, np.broadcast_to(mask_without, (fac.size,
                                                                       mask_without.size)))
    hit = np.nonzero(dev >= pen)[0]
    return float(T * fac[hit[0]]) if hit.size else None


# ---------------------------------------------------------------------------------------------
# Classic readings (IEEE Std 952-1997 Annex C), for comparison with the fit

#: Target ADEV log-log slope and read-off τ (s) of each term's line (IEEE Std 952-1997 Annex C):
#: σ_line(τ_read) equals the coefficient (Q at √3 s, N at 1 s, K at 3 s, R at √2 s).
_READ = {"Q": (-1.0, math.sqrt(3.0)), "N": (-0.5, 1.0), "K": (0.5, 3.0), "R": (1.0, math.sqrt(2.0))}
_SLOPE_NAMES = {-1.0: "−1", -0.5: "−½", 0.5: "+½", 1.0: "+1"}

#: Largest |local slope − target| accepted for a line read-off.
SLOPE_TOLERANCE = 0.1

#: ADEV of the flicker floor per unit B: √(2 ln 2 / π).
FLICKER_ADEV = math.sqrt(FLICKER_LEVEL)


@dataclass(frozen=True)
class Reading:
    """One classic read-off.

    Attributes
    ----------
    name : str
        'Q', 'N', 'B', 'K' or 'R'.
    value : float or None
        The coefficient in U·s^unit_power, None when the curve has no region of that slope.
    tau_s : float or None
        For B: τ of the ADEV minimum, s. For the line terms: the geometric centre of the points
        the line was fitted through, s.
    n_points : int
        Number of points used.
    reason : str
        How it was read, or why not.
    """

    name: str
    value: float | None
    tau_s: float | None
    n_points: int
    reason: str


def slope_readings(tau_s: np.ndarray, adev: np.ndarray, *,
                   terms: tuple[str, ...] = ("N", "B", "K"),
                   tolerance: float = SLOPE_TOLERANCE) -> dict[str, Reading]:
    """IEEE 952 slope-method read-offs of an ADEV curve.

    - Line terms (N: slope −½ read at τ = 1 s; K: +½ at 3 s; Q: −1 at √3 s; R: +1 at √2 s): the
      local log-log slope s_i is the central difference of ln σ in ln τ. The point whose slope
      is closest to the target, and its contiguous neighbours within ``tolerance`` of it, carry
      a line of the fixed target slope: ln σ = ln c + t·ln τ with ln c the mean of
      ln σ_i − t·ln τ_i; the value is the line at the read-off τ. No slope within
      ``tolerance``: value None, reason "no −½ region" (etc.).
    - B: σ_min / 0.664 (0.6642824703 = √(2 ln 2/π)) with the τ of the minimum. A minimum at the
      first or last point is not a floor: value None with the reason.

    Parameters
    ----------
    tau_s : array_like, shape (K,)
        τ, s, strictly increasing.
    adev : array_like, shape (K,)
        Allan deviation, U.
    terms : tuple of str
        Which of 'Q', 'N', 'B', 'K', 'R' to read.
    tolerance : float
        Largest accepted |local slope − target slope|.

    Returns
    -------
    dict of str to Reading
        Values in U·s^p (Q U·s, N U·√s, B U, K U/√s, R U/s).

    Raises
    ------
    ValueError
        Mismatched or short arrays, non-positive or non-finite values, τ not increasing, an
        unknown term.
    """
    tau = np.asarray(tau_s, dtype=np.float64).reshape(-1)
    sd = np.asarray(adev, dtype=np.float64).reshape(-1)
    _check_inputs(tau, sd * sd, np.ones_like(sd), 2, 1.0)
    if tau.size < 3:
        raise ValueError(f"need at least 3 tau points for slope read-offs, not {tau.size}")
    lt, ls = np.log(tau), np.log(sd)
    slope = np.gradient(ls, lt)
    out: dict[str, Reading] = {}
    for name in terms:
        if name == "B":
            i = int(np.argmin(sd))
            if i == sd.size - 1:
                out[name] = Reading(name, None, None, 0, "no flat minimum: ADEV still falls at "
                                    "the longest τ")
            elif i == 0:
                out[name] = Reading(name, None, None, 0, "no flat minimum: ADEV rises from the "
                                    "shortest τ")
            else:
                out[name] = Reading(name, float(sd[i] / FLICKER_ADEV), float(tau[i]), 1,
                                    "σ_min / 0.664 (IEEE 952 flat minimum)")
            continue
        if name not in _READ:
            raise ValueError(f"unknown term {name!r}; terms are {', '.join(TERMS)}")
        t, tread = _READ[name]
        dev = np.abs(slope - t)
        i = int(np.argmin(dev))
        if dev[i] > tolerance:
            out[name] = Reading(name, None, None, 0,
                                f"no {_SLOPE_NAMES[t]} region (closest local slope "
                                f"{slope[i]:+.2f} at τ = {tau[i]:.3g} s)")
            continue
        ok = dev <= tolerance
        lo = i
        while lo > 0 and ok[lo - 1]:
            lo -= 1
        hi = i
        while hi < ok.size - 1 and ok[hi + 1]:
            hi += 1
        sl = slice(lo, hi + 1)
        lnc = float(np.mean(ls[sl] - t * lt[sl]))
        val = math.exp(lnc + t * math.log(tread))
        out[name] = Reading(name, val, float(math.exp(np.mean(lt[sl]))), hi - lo + 1,
                            f"line of slope {_SLOPE_NAMES[t]} through {hi - lo + 1} point(s) "
                            f"(τ {tau[lo]:.3g}–{tau[hi]:.3g} s), read at τ = {tread:.4g} s")
    return out


# ---------------------------------------------------------------------------------------------
# Bias and bias stability from the samples


@dataclass(frozen=True)
class BiasStability:
    """Constant bias and 1σ bias stability of each axis.

    Attributes
    ----------
    bias : ndarray, shape (A,)
        Mean of each axis, U.
    tau_s : ndarray, shape (T,)
        Averaging times, s.
    sigma : ndarray, shape (T, A)
        Standard deviation (ddof = 1) of consecutive non-overlapping τ-second means, U; NaN
        where fewer than 2 means fit in the record (see ``n_means``).
    n_means : ndarray of int64, shape (T,)
        Number of τ-second means.
    """

    bias: np.ndarray
    tau_s: np.ndarray
    sigma: np.ndarray
    n_means: np.ndarray


def bias_stability(x: np.ndarray, rate_hz: float, taus_s: tuple[float, ...] = (10.0, 100.0),
                   *, runs: np.ndarray | None = None, theta: np.ndarray | None = None,
                   mean: float | None = None) -> BiasStability:
    """Constant bias and bias stability by the 1σ method of gyro test specifications.

    Each stretch of consecutive samples (``runs``; default the whole record) is cut into
    consecutive τ-second blocks of m = round(τ·rate) samples (a block never spans a gap; a
    stretch's incomplete tail block is dropped); the bias stability at τ is the standard
    deviation (ddof = 1) of the block means. The means come from the phase
    θ_k = Σ_{i<k} x_i sampled at the block edges (mean = (θ_{s+m} − θ_s)/m − x̄ with x̄ removed
    afterwards), so after one cumulative sum per axis each τ costs O(N/m).

    Parameters
    ----------
    x : array_like, shape (L,) or (L, A)
        Rate samples, U, time on axis 0 (any real dtype; a memory map is read once per axis).
    rate_hz : float
        Sample rate, Hz.
    taus_s : tuple of float
        Averaging times τ, s (default 10 s and 100 s).
    runs : ndarray of int64, shape (R, 2), optional
        [start, stop) index ranges of ``x`` with no missing sample inside.
    theta : ndarray of float64, shape (L + 1,), optional
        For one axis whose runs cover every sample: its phase as :func:`imulog.allan.phase`
        returns it (τ0 · Σ (x − x̄), leading 0), reused instead of a second cumulative sum.
    mean : float, optional
        With ``theta``: the axis' mean x̄ if already known (saves a pass over ``x``).

    Returns
    -------
    BiasStability
        ``bias`` (U), ``sigma`` (U) per τ and axis, ``n_means``.

    Raises
    ------
    ValueError
        Fewer than 2 samples, non-finite samples, a bad rate, τ shorter than one sample, bad
        runs.

    References
    ----------
    IEEE Std 952-1997 (bias stability: the 1σ of τ-averaged outputs); IEEE Std 1554-2005.
    """
    a = np.asarray(x)
    if a.ndim == 0 or a.shape[0] < 2:
        raise ValueError("need at least 2 samples along axis 0")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be positive and finite, not {rate_hz!r}")
    a2 = a.reshape(a.shape[0], -1)
    L, A = a2.shape
    r = _runs(runs, L)
    taus = np.asarray(taus_s, dtype=np.float64).reshape(-1)
    if np.any(~np.isfinite(taus)):
        raise ValueError("taus_s must be finite")
    ms = np.rint(taus * rate_hz).astype(np.int64)
    if np.any(ms < 1):
        raise ValueError(f"every tau must be at least one sample period ({1 / rate_hz:g} s)")
    used = np.zeros(L, dtype=bool)
    for s0, s1 in r.tolist():
        used[s0:s1] = True
    n_used = int(used.sum())
    if n_used < 2:
        raise ValueError("need at least 2 samples inside the runs")
    # block starts inside every run, per τ: s = start_r + j·m, j < len_r // m
    starts = []
    for m in ms.tolist():
        nb = (r[:, 1] - r[:, 0]) // m
        st = np.repeat(r[:, 0], nb) + m * (np.arange(int(nb.sum())) - np.repeat(
            np.cumsum(nb) - nb, nb))
        starts.append(st)
    nmeans = np.array([st.size for st in starts], dtype=np.int64)
    bias = np.empty(A)
    sig = np.full((taus.size, A), np.nan)
    if theta is not None:
        if A != 1 or n_used != L or np.shape(theta) != (L + 1,):
            raise ValueError("theta is for one axis whose runs cover every sample: shape (L + 1,)")
        bias[0] = float(np.mean(a2[:, 0], dtype=np.float64)) if mean is None else mean
        th = np.asarray(theta, dtype=np.float64)  # τ0 · Σ (x − x̄): scaled at the block edges
        for t, (m, st) in enumerate(zip(ms.tolist(), starts, strict=True)):
            if st.size >= 2:
                sig[t, 0] = float(np.std((th[st + m] - th[st]) * (rate_hz / m), ddof=1))
        return BiasStability(bias=bias, tau_s=ms / rate_hz, sigma=sig, n_means=nmeans)
    th = np.empty(L + 1)
    for k in range(A):
        col = np.asarray(a2[:, k], dtype=np.float64)
        if not np.all(np.isfinite(col)):
            raise ValueError("samples contain NaN or infinity")
        mu = float(col[used].mean()) if n_used < L else float(col.mean())
        bias[k] = mu
        th[0] = 0.0
        np.cumsum(col, out=th[1:])
        th[1:] -= mu * np.arange(1, L + 1)  # θ of x − x̄, keeps the sums small
        for t, (m, st) in enumerate(zip(ms.tolist(), starts, strict=True)):
            if st.size >= 2:
                sig[t, k] = float(np.std((th[st + m] - th[st]) / m, ddof=1))
    return BiasStability(bias=bias, tau_s=ms / rate_hz, sigma=sig, n_means=nmeans)


# ---------------------------------------------------------------------------------------------
# Welch PSD cross-check of N


@dataclass(frozen=True)
class WelchARW:
    """Angle/velocity random walk from a Welch PSD.

    Attributes
    ----------
    N : float
        √(S₁/2), U·√s, with S₁ the mean one-sided PSD over the band.
    psd_level : float
        S₁, U²/Hz (one-sided: the variance is ∫₀^{fs/2} S₁ df; for white rate noise with
        AVAR N²/τ, S₁ = 2N² and the two-sided level is N²).
    band_hz : (float, float)
        Frequency band averaged, Hz.
    f_hz : ndarray, shape (F,)
        Frequencies of the PSD, Hz.
    psd : ndarray, shape (F,)
        One-sided PSD, U²/Hz.
    seg_len : int
        Samples per segment (Hann window, 50 % overlap, mean removed per segment).
    n_segments : int
        Segments averaged.
    """

    N: float
    psd_level: float
    band_hz: tuple[float, float]
    f_hz: np.ndarray
    psd: np.ndarray
    seg_len: int
    n_segments: int


def welch_arw(x: np.ndarray, rate_hz: float, *, seg_len: int = 4096,
              band_hz: tuple[float, float] | None = None, runs: np.ndarray | None = None,
              chunk: int = 64) -> WelchARW:
    """White rate noise density N from a Welch PSD, an independent cross-check of the fit.

    One-sided PSD by Welch's method: segments of ``seg_len`` samples with 50 % overlap, each
    with its mean removed and a Hann window w, S₁(f_k) = 2 |X_k|² / (fs Σ w²) (DC and Nyquist
    bins not doubled), averaged over segments (processed ``chunk`` segments at a time, so the
    memory is O(chunk·seg_len) whatever the record length). N = √(S̄₁/2) with S̄₁ the mean of S₁
    over ``band_hz``.

    Parameters
    ----------
    x : array_like, shape (L,)
        Rate samples, U.
    rate_hz : float
        Sample rate fs, Hz.
    seg_len : int
        Segment length (default 4096; at most L).
    band_hz : (float, float), optional
        Band where white noise dominates. Default (fs/100, fs/5): above the flicker/random
        walk corner of typical MEMS and below the anti-alias roll-off near fs/2.
    runs : ndarray of int64, shape (R, 2), optional
        [start, stop) index ranges of ``x`` with no missing sample inside: segments lie
        wholly inside one run (runs shorter than a segment are skipped).
    chunk : int
        Segments per FFT batch.

    Returns
    -------
    WelchARW
        N in U·√s (= U/√Hz two-sided), the one-sided level and the spectrum.

    Raises
    ------
    ValueError
        Too few samples (fewer than one segment of 16), non-finite samples, a bad rate or band.

    References
    ----------
    P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra",
    IEEE Trans. Audio Electroacoust. 15 (1967). IEEE Std 952-1997 Annex C (PSD of the terms).
    """
    a = np.asarray(x)
    if a.ndim != 1:
        raise ValueError(f"welch_arw takes one axis (shape (L,)), not shape {a.shape}")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be positive and finite, not {rate_hz!r}")
    L = a.shape[0]
    r = _runs(runs, L)
    longest = int((r[:, 1] - r[:, 0]).max()) if r.size else 0
    seg = int(min(seg_len, longest))
    if seg < 16:
        raise ValueError(f"need at least 16 consecutive samples for a PSD, not {longest}")
    fs = float(rate_hz)
    lo, hi = band_hz if band_hz is not None else (fs / 100.0, fs / 5.0)
    if not (0 <= lo < hi <= fs / 2):
        raise ValueError(f"band_hz must satisfy 0 <= lo < hi <= fs/2 = {fs / 2:g}, not "
                         f"{(lo, hi)!r}")
    step = seg // 2
    win = np.hanning(seg + 2)[1:-1]  # Hann without its two zero end points
    acc = np.zeros(seg // 2 + 1)
    nseg = 0
    for r0, r1 in r.tolist():
        ns = 0 if r1 - r0 < seg else 1 + (r1 - r0 - seg) // step
        for s0 in range(0, ns, chunk):
            s1 = min(ns, s0 + chunk)
            b0 = r0 + s0 * step
            blk = np.asarray(a[b0:b0 + (s1 - s0 - 1) * step + seg], dtype=np.float64)
            if not np.all(np.isfinite(blk)):
                raise ValueError("samples contain NaN or infinity")
            view = np.lib.stride_tricks.sliding_window_view(blk, seg)[::step]
            view = view - view.mean(axis=1, keepdims=True)
            view *= win
            X = np.fft.rfft(view, axis=1)
            acc += np.sum(X.real ** 2 + X.imag ** 2, axis=0)
        nseg += ns
    psd = acc / nseg * 2.0 / (fs * float(np.sum(win * win)))
    psd[0] /= 2.0
    if seg % 2 == 0:
        psd[-1] /= 2.0
    f = np.fft.rfftfreq(seg, 1.0 / fs)
    sel = (f >= lo) & (f <= hi)
    if not sel.any():
        raise ValueError(f"band {lo:g}–{hi:g} Hz contains no PSD bin (resolution "
                         f"{fs / seg:g} Hz)")
    level = float(np.mean(psd[sel]))
    return WelchARW(N=math.sqrt(level / 2.0), psd_level=level, band_hz=(float(lo), float(hi)),
                    f_hz=f, psd=psd, seg_len=seg, n_segments=nseg)


# ---------------------------------------------------------------------------------------------
# Everything for comparison, as plain numbers


def readings(tau_s: np.ndarray, adev: np.ndarray, x: np.ndarray | None = None,
             rate_hz: float | None = None, *, scale: float = 1.0,
             runs: np.ndarray | None = None, psd: bool = False,
             bias_taus_s: tuple[float, ...] = (10.0, 100.0),
             theta: np.ndarray | None = None, mean: float | None = None) -> dict:
    """The classic figures beside the fit, as a JSON-ready dict (numbers in U·s^p, None for
    "not available").

    Keys:

    - ``N_slope``, ``B_floor``, ``K_slope``: :func:`slope_readings` (IEEE 952: −½ line at
      τ = 1 s, σ_min/0.664 with its τ, +½ line at τ = 3 s), each ``{"value", "tau_s",
      "n_points", "reason"}``;
    - with samples ``x``: ``bias`` (the mean, U) and ``bias_stability``: a list of
      ``{"tau_s", "sigma", "n_means"}`` (:func:`bias_stability`, 1σ of τ-second means);
    - with ``psd=True``: ``welch_N``: ``{"value", "psd_level", "band_hz", "seg_len",
      "n_segments", "convention"}`` (:func:`welch_arw`).

    A curve with fewer than 3 points or a zero ADEV (a constant axis), or a record with no 16
    consecutive samples, gives ``value`` None with a ``reason`` instead of an exception.

    Parameters
    ----------
    tau_s, adev : array_like, shape (K,)
        The ADEV curve: τ in s, ADEV in U.
    x : array_like, shape (L,), optional
        The samples of the axis, in stored units: ``x · scale`` is in U.
    rate_hz : float, optional
        Sample rate, Hz (needed with ``x``).
    scale : float
        Factor from stored values to U (its sign is kept for the bias).
    runs : ndarray of int64, shape (R, 2), optional
        [start, stop) ranges of ``x`` without missing samples.
    psd : bool
        Also compute the Welch ARW cross-check (O(L log seg) more work).
    bias_taus_s : tuple of float
        τ values of the bias stability, s.
    theta : ndarray, optional
        The axis' phase in stored units (see :func:`bias_stability`), reused if given.
    mean : float, optional
        With ``theta``: the mean of ``x`` in stored units, if already known.

    Returns
    -------
    dict
    """
    out: dict = {}
    t = np.asarray(tau_s, dtype=np.float64).reshape(-1)
    sd = np.asarray(adev, dtype=np.float64).reshape(-1)
    why = None
    if t.size != sd.size:
        raise ValueError(f"tau_s and adev must have the same length, not {t.size} and {sd.size}")
    if t.size < 3:
        why = f"too few τ points ({t.size}) for slope read-offs"
    elif not (np.all(np.isfinite(sd)) and np.all(sd > 0)):
        why = "ADEV is 0 or not finite at some τ"
    sr = slope_readings(t, sd) if why is None else {}
    for key, name in (("N_slope", "N"), ("B_floor", "B"), ("K_slope", "K")):
        if why is not None:
            out[key] = {"value": None, "tau_s": None, "n_points": 0, "reason": why}
            continue
        r = sr[name]
        out[key] = {"value": _jnum(r.value), "tau_s": _jnum(r.tau_s), "n_points": r.n_points,
                    "reason": r.reason}
    if x is None:
        return out
    if rate_hz is None:
        raise ValueError("rate_hz is needed with samples")
    bs = bias_stability(x, rate_hz, bias_taus_s, runs=runs, theta=theta, mean=mean)
    out["bias"] = _jnum(float(bs.bias[0]) * scale)
    out["bias_stability"] = [
        {"tau_s": float(t), "sigma": _jnum(float(sg) * abs(scale)), "n_means": int(nm)}
        for t, sg, nm in zip(bs.tau_s, bs.sigma[:, 0], bs.n_means, strict=True)]
    if psd:
        r = _runs(runs, np.asarray(x).shape[0])
        longest = int((r[:, 1] - r[:, 0]).max()) if r.size else 0
        if longest < 16:
            out["welch_N"] = {"value": None, "reason": f"no stretch of 16 consecutive samples "
                                                       f"for a PSD (longest {longest})"}
            return out
        w = welch_arw(x, rate_hz, runs=runs)
        out["welch_N"] = {"value": _jnum(w.N * abs(scale)),
                          "psd_level": _jnum(w.psd_level * scale * scale),
                          "band_hz": list(w.band_hz), "seg_len": w.seg_len,
                          "n_segments": w.n_segments,
                          "convention": "N = sqrt(S1/2), S1 the one-sided PSD (U^2/Hz); white "
                                        "rate noise with AVAR N^2/tau has S1 = 2 N^2"}
    return out
