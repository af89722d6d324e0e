"""Reference estimators and fits the speed–accuracy benchmark compares with the project's own.

Estimators (rate samples in U, τ0 = 1/rate_hz; the returned ADEV is in U):

- :func:`allan_m_loop`: the double loop of the MATLAB ``allan.m`` published with the NXP
  gyroscope application note and the MathWorks example (θ = cumsum(Ω)/fs without removing the
  mean; for each m, a loop over every start k of the overlapping sum), written here from the
  algorithm. Vectorised only across the axes, as the algorithm is (one row of θ per step).
  :func:`allan_m_grid` is its τ grid.
- :func:`nonoverlapping_adev`: the classic Allan variance, clusters of m samples back to back
  (stride m), as allan_variance_ros computes it.
- :func:`pyramid_adev`: an approximation: for m ≥ 2J the overlapping sum is taken only at starts
  k that are multiples of s = 2^⌊log₂(m/J)⌋ (so ≥ J starts per m-window remain), which is the
  overlapping estimator of the decimated phase θ[::s] at m/s; one decimated copy per octave level.
  Cost ≈ 2J·N per octave of τ instead of N per τ. m is rounded to a multiple of s.
- :func:`fft_oadev`: the overlapping estimator with its lag products Σθ_iθ_{i+k} taken from one
  FFT autocorrelation of θ (every lag at once) and its squares from prefix sums; the window
  edges are corrected with O(m) dot products, so it is exact in exact arithmetic. In floating
  point the sum of squared second differences comes out as a difference of sums of θ², and θ
  (a random walk) is far larger than its second differences: its rounding error is the point.

Fits of an ADEV curve to (N, B, K):

- :func:`lsq5`: the full five-term unweighted linear least squares on the AVAR (no constraint,
  no weights), the fit the method notes warn against.

The slope-line readings are the project's :func:`imulog.noise.slope_readings`; the project's
parsimonious fit is :func:`imulog.noise.fit_noise` (with the EDF of :func:`edf_for`).

References
----------
NXP (Freescale) application note AN5087, "Allan Variance: Noise Analysis for Gyroscopes" (2015);
MathWorks, "Inertial Sensor Noise Analysis Using Allan Variance"; IEEE Std 952-1997 Annex C;
NIST SP1065 (W. J. Riley, 2008) eq. (14) (overlapping) and (6) (non-overlapping).
"""

from __future__ import annotations

import math

import numpy as np
from imulog import allan, analysis, ci
from imulog.noise import basis
from imulog.simnoise import fft_len

__all__ = [
    "LSQ_TERMS",
    "allan_m_grid",
    "allan_m_loop",
    "allan_m_terms",
    "edf_for",
    "fft_oadev",
    "lsq5",
    "nonoverlapping_adev",
    "pyramid_adev",
    "pyramid_levels",
]

#: The noise identification settings of the project's analysis (imulog.analysis).
_ID = {"min_points": analysis.MIN_ID_POINTS, "max_points": analysis.MAX_ID_POINTS}

#: Term order of :func:`lsq5`'s design matrix.
LSQ_TERMS = ("Q", "N", "B", "K", "R")


def allan_m_grid(n: int, pts: int = 100) -> np.ndarray:
    """``allan.m``'s averaging factors for ``n`` samples: unique ceil of ``pts`` log-spaced
    values from 1 to 2^⌊log₂(n/2)⌋ (τ up to about half the record). The values are lowered by
    1e-9 before the ceil, so that one that is an integer up to rounding stays that integer.

    Returns
    -------
    ndarray of int64
    """
    if n < 4:
        raise ValueError(f"need at least 4 samples for allan.m's grid, not {n}")
    top = 2 ** math.floor(math.log2(n / 2))
    m = np.unique(np.ceil(np.logspace(0.0, math.log10(top), pts) - 1e-9).astype(np.int64))
    return m[m >= 1]


def allan_m_terms(n: int, m: np.ndarray) -> int:
    """Inner-loop iterations of :func:`allan_m_loop` for ``n`` samples at factors ``m``:
    Σ (n − 2m)."""
    ms = np.asarray(m, dtype=np.int64)
    return int(np.sum(np.maximum(n - 2 * ms, 0)))


def allan_m_loop(x: np.ndarray, rate_hz: float, m: np.ndarray) -> np.ndarray:
    """Overlapping ADEV by ``allan.m``'s double loop (pure Python over τ and over k).

    θ_k = Σ_{i≤k} Ω_i / fs (k = 1 … n, no leading 0, mean not removed); for each m,
    σ²(τ) = Σ_{k=1}^{n−2m} (θ_{k+2m} − 2θ_{k+m} + θ_k)² / (2 τ² (n − 2m)).

    Parameters
    ----------
    x : ndarray, shape (n,) or (n, k)
        Rate samples, U.
    rate_hz : float
        Sample rate fs, Hz.
    m : array_like of int
        Averaging factors, 1 ≤ m < n/2.

    Returns
    -------
    ndarray, shape (K, k)
        ADEV, U (one column per axis).
    """
    a = np.asarray(x, dtype=np.float64)
    a = a[:, None] if a.ndim == 1 else a
    n = a.shape[0]
    ms = [int(v) for v in np.asarray(m, dtype=np.int64)]
    if not ms or min(ms) < 1 or 2 * max(ms) >= n:
        raise ValueError(f"averaging factors must be in 1..{(n - 1) // 2} for {n} samples")
    theta = np.cumsum(a, axis=0) / rate_hz
    out = np.empty((len(ms), a.shape[1]))
    for i, mi in enumerate(ms):
        acc = np.zeros(a.shape[1])
        for k in range(n - 2 * mi):
            d = theta[k + 2 * mi] - 2.0 * theta[k + mi] + theta[k]
            acc += d * d
        tau = mi / rate_hz
        out[i] = np.sqrt(acc / (2.0 * tau * tau * (n - 2 * mi)))
    return out


def nonoverlapping_adev(theta: np.ndarray, rate_hz: float, m: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Non-overlapping ADEV from a phase θ (N points, :func:`imulog.allan.phase`).

    σ²(τ) = Σ_j (θ_{(j+2)m} − 2θ_{(j+1)m} + θ_{jm})² / (2 τ² M), j = 0 … M − 1,
    M = ⌊(N − 1)/m⌋ − 1 (clusters of m samples back to back).

    Returns
    -------
    (adev, n_terms) : (ndarray (K,), ndarray of int64 (K,))
        ADEV in U and the number M of second differences of each m.
    """
    out = np.empty(len(m))
    cnt = np.empty(len(m), dtype=np.int64)
    for i, mi in enumerate(np.asarray(m, dtype=np.int64).tolist()):
        th = theta[::mi]
        d = th[2:] - 2.0 * th[1:-1] + th[:-2]
        tau = mi / rate_hz
        out[i] = math.sqrt(float(np.dot(d, d)) / (2.0 * tau * tau * d.size))
        cnt[i] = d.size
    return out, cnt


def pyramid_levels(m: np.ndarray, j: int) -> tuple[np.ndarray, np.ndarray]:
    """Decimation s = 2^⌊log₂(m/J)⌋ (1 for m < 2J) of each factor and the factor actually used,
    m' = round(m/s)·s.

    Returns
    -------
    (s, m_used) : (ndarray of int64, ndarray of int64)
    """
    ms = np.asarray(m, dtype=np.int64)
    lev = np.floor(np.log2(np.maximum(ms / j, 1.0))).astype(np.int64)
    s = np.int64(1) << lev
    return s, np.maximum(np.rint(ms / s).astype(np.int64), 1) * s


def pyramid_adev(theta: np.ndarray, rate_hz: float, m: np.ndarray, j: int = 8
                 ) -> tuple[np.ndarray, np.ndarray, list[tuple[int, np.ndarray, int]]]:
    """Partially overlapping ADEV: the overlapping estimator of θ[::s] at m/s (see the module
    docstring), the compiled kernel on each decimated copy.

    Parameters
    ----------
    theta : ndarray of float64, shape (N,)
        Phase, U·s (:func:`imulog.allan.phase`).
    rate_hz : float
        Sample rate, Hz.
    m : array_like of int
        Requested averaging factors (increasing).
    j : int
        Starts kept per m-window: the stride is at most m/J.

    Returns
    -------
    (m_used, adev, levels)
        Factors used (unique, increasing; requested factors that round together give one),
        ADEV in U, and per level (s, m/s, N_s) for the EDF of :func:`edf_for`.
    """
    s, mu = pyramid_levels(m, j)
    mu, first = np.unique(mu, return_index=True)
    s = s[first]
    adev = np.empty(mu.size)
    levels = []
    for sv in np.unique(s).tolist():
        sel = s == sv
        th = theta if sv == 1 else np.ascontiguousarray(theta[::sv])
        mm = mu[sel] // sv
        ok = 2 * mm <= th.size - 1
        res = allan.oadev_phase(th, rate_hz / sv, mm[ok])
        vals = np.full(mm.size, np.nan)
        vals[ok] = res.adev
        adev[sel] = vals
        levels.append((int(sv), mm[ok], int(th.size)))
    keep = np.isfinite(adev)
    return mu[keep], adev[keep], levels


def edf_for(theta: np.ndarray, m: np.ndarray, kind: str,
            levels: list[tuple[int, np.ndarray, int]] | None = None) -> np.ndarray:
    """EDF of each point of an estimator's curve, by Greenhall & Riley with α identified by the
    lag-1 autocorrelation (:func:`imulog.ci.noise_id`, with the analysis' point limits) —
    what the project's analysis does for its own curve (less its re-fit with the model's α at
    τ too long for a direct identification).

    Parameters
    ----------
    theta : ndarray, shape (N,)
        Phase, U·s.
    m : ndarray of int64
        Factors of the curve.
    kind : {'overlapping', 'nonoverlapping', 'pyramid'}
        Estimator (``pyramid``: the overlapping EDF of each decimated phase, ``levels`` from
        :func:`pyramid_adev`).
    """
    if kind == "pyramid":
        if levels is None:
            raise ValueError("kind 'pyramid' needs the levels of pyramid_adev")
        out = []
        for sv, mm, n_s in levels:
            th = theta if sv == 1 else np.ascontiguousarray(theta[::sv])
            alpha = np.asarray(ci.noise_id(th, mm, **_ID).alpha)
            out.append(np.asarray(ci.edf_greenhall(alpha, mm, n_s), dtype=np.float64))
        return np.concatenate(out)
    if kind not in ("overlapping", "nonoverlapping"):
        raise ValueError(f"kind must be overlapping, nonoverlapping or pyramid, not {kind!r}")
    alpha = np.asarray(ci.noise_id(theta, m, **_ID).alpha)
    return np.asarray(ci.edf_greenhall(alpha, m, theta.size,
                                       overlapping=kind == "overlapping"), dtype=np.float64)


def lsq5(tau_s: np.ndarray, adev: np.ndarray) -> dict[str, float]:
    """Unweighted, unconstrained least squares of the five-term AVAR model on the AVAR.

    Solves min_c Σ_i (σ̂²_i − Σ_j c_j b_j(τ_i))² with b_j the IEEE 952 basis (3/τ², 1/τ,
    2 ln 2/π, τ/3, τ²/2) and c_j = term². Columns are scaled to unit norm before the solve (the
    solution is the same; only rounding changes).

    Returns
    -------
    dict of str to float
        c_j for 'Q', 'N', 'B', 'K', 'R' in U²·s^{2p}; a negative c_j (the fit trades one term
        against another) is returned as it is: the caller decides what a tool would print.
    """
    tau = np.asarray(tau_s, dtype=np.float64)
    av = np.asarray(adev, dtype=np.float64) ** 2
    A = np.column_stack([basis(t, tau) for t in LSQ_TERMS])
    norm = np.linalg.norm(A, axis=0)
    c, *_ = np.linalg.lstsq(A / norm, av, rcond=None)
    return dict(zip(LSQ_TERMS, (c / norm).tolist(), strict=True))


def fft_oadev(theta: np.ndarray, rate_hz: float, m: np.ndarray) -> np.ndarray:
    """Overlapping ADEV from the FFT autocorrelation of the phase θ (N points, mean of the rate
    removed: :func:`imulog.allan.phase`).

    With L = N − 2m and A(k) = Σ_{i<N−k} θ_iθ_{i+k} (one rfft/irfft pair of length ≥ 2N),

    Σ_{i<L} (θ_{i+2m} − 2θ_{i+m} + θ_i)² = Σθ²_{2m…N−1} + 4Σθ²_{m…N−m−1} + Σθ²_{0…L−1}
    − 4[A(m) − Σ_{i=L}^{N−m−1} θ_iθ_{i+m}] − 4[A(m) − Σ_{i<m} θ_iθ_{i+m}] + 2A(2m),

    the squares from prefix sums, the two edge sums by dot products (m terms each).

    Returns
    -------
    ndarray (K,)
        ADEV in U at each m.
    """
    th = np.asarray(theta, dtype=np.float64)
    n = th.size
    nfft = fft_len(2 * n)
    f = np.fft.rfft(th, nfft)
    acf = np.fft.irfft(f * np.conj(f), nfft)[:n]
    del f
    c2 = np.concatenate(([0.0], np.cumsum(th * th)))
    out = np.empty(len(m))
    for i, mi in enumerate(np.asarray(m, dtype=np.int64).tolist()):
        ln = n - 2 * mi
        sq = (c2[n] - c2[2 * mi]) + 4.0 * (c2[n - mi] - c2[mi]) + c2[ln]
        tail = float(np.dot(th[ln:n - mi], th[ln + mi:n]))
        head = float(np.dot(th[:mi], th[mi:2 * mi]))
        s2 = sq - 4.0 * (acf[mi] - tail) - 4.0 * (acf[mi] - head) + 2.0 * acf[2 * mi]
        tau = mi / rate_hz
        out[i] = math.sqrt(max(s2, 0.0) / (2.0 * tau * tau * ln))
    return out
