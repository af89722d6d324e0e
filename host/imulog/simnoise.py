"""Seeded IMU noise generator with exact Allan-variance theory, for tests and benchmarks.

Every term is generated as the *average over each sample interval* of a continuous-time process
(the way an integrating sensor or an ideal anti-alias filter followed by decimation reports
rate), so that the m-sample averages the Allan estimator forms are exact continuous averages and
the continuous-time formulas of IEEE Std 952-1997 Annex C hold at every τ = m·τ0, m ≥ 1 — except
for flicker noise, whose discrete generator is only approximately flat (see :func:`simulate`).

Units: rate samples in any unit U (rad/s, deg/h, m/s², …), τ in s. Then Q is in U·s, N in U·√s,
B in U, K in U/√s, R in U/s, the Gauss–Markov σ in U and T_c in s (the way the allan-variance
package documents units in terms of the input unit).

References
----------
IEEE Std 952-1997, Annex C (the five-term model).
N. J. Kasdin and T. Walter, "Discrete simulation of power law noise", Proc. 1992 IEEE Frequency
Control Symposium, pp. 274–283 (the flicker filter).
N. J. Kasdin, "Discrete simulation of colored noise and stochastic processes and 1/f^α power law
noise generation", Proc. IEEE 83(5), 1995.
NIST SP1065, "Handbook of Frequency Stability Analysis" (W. J. Riley, 2008).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "FLICKER_FLAT_RANGE",
    "FLICKER_LEVEL",
    "fft_len",
    "gm_avar",
    "simulate",
    "theory_avar",
]

#: AVAR of flicker rate noise per B²: 2 ln 2 / π (so ADEV = 0.6642824703·B on the floor).
FLICKER_LEVEL = 2.0 * math.log(2.0) / math.pi

#: τ range, as (m_min, fraction of the record), over which the expected AVAR of this module's
#: flicker generator is within ±2 % of FLICKER_LEVEL·B²: m ≥ 8 samples and τ ≤ T/4 (T: record
#: length, the longest τ of the default grids). Exact expectation of the overlapping estimator
#: for this filter (``test_simnoise.py`` computes it): m = 1: ×1.443, m = 2: ×1.154, m = 4:
#: ×1.050, m = 8: ×1.015, m ≥ 16: within 0.5 %; τ = T/8: ×0.992, τ = T/4: ×0.982. Short τ is
#: lifted by the filter's discrete high-frequency response, long τ lowered because the process
#: starts at rest (zero initial state).
FLICKER_FLAT_RANGE = (8, 0.25)


def _rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def fft_len(n: int) -> int:
    """Smallest 5-smooth integer 2^a·3^b·5^c ≥ n (a length numpy's pocketfft handles at full
    speed)."""
    best = 1 << max(0, (n - 1).bit_length())
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            p = p35
            while p < n:
                p *= 2
            best = min(best, p)
            p35 *= 3
        p5 *= 5
    return best


def _flicker(n: int, b: float, rng: np.random.Generator) -> np.ndarray:
    """Kasdin–Walter 1/f filter (α = 1 in their f^−α notation) applied to white noise of std b.

    h_0 = 1, h_k = h_{k−1}·(k − 1/2)/k; x = h * w (linear convolution by zero-padded FFT). The
    one-sided PSD of x at low frequency is 2 b² τ0 / (2π f τ0) = b²/(π f), whose AVAR is
    2 ln 2 · b²/π, so b is the IEEE 952 coefficient B.
    """
    k = np.arange(1, n, dtype=np.float64)
    h = np.empty(n, dtype=np.float64)
    h[0] = 1.0
    h[1:] = np.cumprod((k - 0.5) / k)
    nfft = fft_len(2 * n)
    hf = np.fft.rfft(h, nfft)
    del h
    w = rng.standard_normal(n)
    w *= b
    wf = np.fft.rfft(w, nfft)
    del w
    wf *= hf
    del hf
    return np.fft.irfft(wf, nfft)[:n]


def _ar1(e: np.ndarray, a: float) -> np.ndarray:
    """x_k = a·x_{k−1} + e_k (x_{−1} = 0), vectorised.

    Blocks of L samples with a^L ≤ e^−40: inside a block x = a^j · cumsum(a^−j e) (a^−j stays
    below e^40, no overflow, relative rounding ~1e-16); the state carried into a block is the
    previous block's end value plus a^L times the one before (the rest is below 1e-34).
    """
    n = e.size
    if a == 0.0:
        return e.copy()
    lam = -math.log(a)  # > 0
    L = n if lam * n <= 40.0 else max(1, math.ceil(40.0 / lam))
    nb = -(-n // L)
    buf = np.zeros(nb * L, dtype=np.float64)
    buf[:n] = e
    blk = buf.reshape(nb, L)
    j = np.arange(L, dtype=np.float64)
    up = np.exp(lam * j)  # a^−j
    down = np.exp(-lam * j)  # a^j
    blk *= up
    np.cumsum(blk, axis=1, out=blk)
    blk *= down
    if nb > 1:
        ends = blk[:, -1].copy()
        aL = math.exp(-lam * L)
        carry = np.zeros(nb, dtype=np.float64)
        carry[1:] = ends[:-1]
        carry[2:] += aL * ends[:-2]
        blk += carry[:, None] * (a * down)[None, :]
    return buf[:n]


def _gauss_markov(n: int, sigma: float, tc: float, tau0: float,
                  rng: np.random.Generator) -> np.ndarray:
    """Interval averages of a stationary first-order Gauss–Markov (Ornstein–Uhlenbeck) process.

    dX = −X/T_c dt + q_c dW, σ² = q_c² T_c / 2. Exact discretisation over one interval Δ = τ0
    with a = e^{−Δ/T_c}: X_{k+1} = a X_k + ε1, I_k = ∫ X dt = T_c (1 − a) X_k + ε2, with
    (ε1, ε2) jointly Gaussian:
    var ε1 = q² T/2 (1 − a²); var ε2 = q² T² [Δ − 2T(1 − a) + T/2 (1 − a²)];
    cov = q² T² [(1 − a) − (1 − a²)/2]. The sample is I_k / Δ. X_0 is drawn from N(0, σ²).
    """
    T = tc
    d = tau0
    a = math.exp(-d / T)
    q2 = 2.0 * sigma * sigma / T
    om = -math.expm1(-d / T)  # 1 − a, accurate for d ≪ T
    om2 = -math.expm1(-2.0 * d / T)  # 1 − a²
    v1 = q2 * T / 2.0 * om2
    # Δ − 2T(1−a) + T/2(1−a²) suffers cancellation when Δ ≪ T: use its series in x = Δ/T.
    x = d / T
    if x < 1e-3:
        bracket = T * (x**3 / 3.0 - x**4 / 4.0 + 7.0 * x**5 / 60.0)
    else:
        bracket = d - 2.0 * T * om + T / 2.0 * om2
    v2 = q2 * T * T * bracket
    c12 = q2 * T * T * (om - om2 / 2.0)
    z1 = rng.standard_normal(n)
    z2 = rng.standard_normal(n)
    s1 = math.sqrt(v1)
    rho = c12 / (s1 * math.sqrt(v2)) if v2 > 0 else 0.0
    rho = min(1.0, max(-1.0, rho))
    e1 = s1 * z1
    e2 = math.sqrt(max(v2, 0.0)) * (rho * z1 + math.sqrt(max(0.0, 1.0 - rho * rho)) * z2)
    del z1, z2
    # X_k for k = 0 … n−1: X_0 ~ N(0, σ²) folded into the first innovation.
    e1 = np.roll(e1, 1)
    e1[0] = sigma * rng.standard_normal()
    xk = _ar1(e1, a)
    del e1
    xk *= T * om
    xk += e2
    xk /= d
    return xk


def simulate(n: int, rate_hz: float, *, Q: float = 0.0, N: float = 0.0, B: float = 0.0,
             K: float = 0.0, R: float = 0.0, gm: tuple[float, float] | None = None,
             bias: float = 0.0, seed: int | np.random.Generator | None = None) -> np.ndarray:
    """Simulate ``n`` rate samples with the IEEE 952 noise terms (plus a Gauss–Markov bias).

    Each sample is the average of the continuous process over its interval τ0 = 1/rate_hz:

    - **Q** (quantisation, U·s): white *phase* noise: θ_k ~ N(0, Q²) at the interval edges,
      Ω_k = (θ_{k+1} − θ_k)/τ0. AVAR 3Q²/τ² exactly (a Gaussian stand-in for rounding, whose
      error is uniform with Q = step/√12).
    - **N** (angle/velocity random walk, U·√s): white rate noise of per-sample std N·√rate_hz.
      AVAR N²/τ exactly.
    - **B** (bias instability, U): flicker rate noise by the Kasdin & Walter (1992) filter,
      h_0 = 1, h_k = h_{k−1}(k − ½)/k, driven by white noise of std B; one-sided PSD B²/(π f)
      at low f, AVAR (2 ln 2/π)B² within ±2 % for m ≥ 8 and τ ≤ T/4 (FLICKER_FLAT_RANGE).
    - **K** (rate random walk, U/√s): Brownian rate b(t) with E[db²] = K² dt; the interval mean
      is (b_k + b_{k+1})/2 plus an independent N(0, K²τ0/12) (Brownian-bridge integral). AVAR
      K²τ/3 exactly.
    - **R** (rate ramp, U/s): R·t at the interval centre. AVAR R²τ²/2 exactly.
    - **gm** = (σ, T_c) (U, s): stationary first-order Gauss–Markov bias, exact interval
      averages (see :func:`gm_avar`).
    - **bias** (U): a constant added to every sample.

    Parameters
    ----------
    n : int
        Number of samples (≥ 2).
    rate_hz : float
        Sample rate, Hz.
    Q, N, B, K, R : float
        Term coefficients, ≥ 0, units above.
    gm : (float, float), optional
        Gauss–Markov (σ in U, T_c in s, both > 0).
    bias : float
        Constant offset, U.
    seed : int or numpy.random.Generator, optional
        Randomness (``numpy.random.default_rng(seed)``).

    Returns
    -------
    ndarray of float64, shape (n,)
        Rate samples, U.

    Raises
    ------
    ValueError
        n < 2, a non-positive or non-finite rate, a negative or non-finite coefficient.

    Notes
    -----
    Cost O(n log n) for flicker (two FFTs of ≈ 2n points; ≈ 0.6 GB transient at n = 8.64e6),
    O(n) otherwise.
    """
    n = int(n)
    if n < 2:
        raise ValueError(f"need n >= 2 samples, not {n}")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be positive and finite, not {rate_hz!r}")
    for name, v in (("Q", Q), ("N", N), ("B", B), ("K", K), ("R", R)):
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a finite value >= 0, not {v!r}")
    if not math.isfinite(bias):
        raise ValueError(f"bias must be finite, not {bias!r}")
    if gm is not None:
        if len(gm) != 2 or not all(math.isfinite(v) and v > 0 for v in gm):
            raise ValueError(f"gm must be (sigma, tc) with both > 0, not {gm!r}")
    rng = _rng(seed)
    tau0 = 1.0 / rate_hz
    y = np.full(n, float(bias))
    if Q > 0:
        th = rng.standard_normal(n + 1)
        th *= Q * rate_hz
        y += np.diff(th)
        del th
    if N > 0:
        w = rng.standard_normal(n)
        w *= N * math.sqrt(rate_hz)
        y += w
        del w
    if B > 0:
        y += _flicker(n, B, rng)
    if K > 0:
        b = np.empty(n + 1)
        b[0] = 0.0
        rng.standard_normal(n, out=b[1:])
        b[1:] *= K * math.sqrt(tau0)
        np.cumsum(b, out=b)
        y += 0.5 * (b[:-1] + b[1:])
        del b
        e = rng.standard_normal(n)
        e *= K * math.sqrt(tau0 / 12.0)
        y += e
        del e
    if R > 0:
        y += R * tau0 * (np.arange(n, dtype=np.float64) + 0.5)
    if gm is not None:
        y += _gauss_markov(n, float(gm[0]), float(gm[1]), tau0, rng)
    return y


def gm_avar(tau: np.ndarray, sigma: float, tc: float) -> np.ndarray:
    """AVAR of a first-order Gauss–Markov process (continuous interval averages).

    σ²(τ) = (q_c T_c)²/τ · [1 − (T_c/2τ)(3 − 4 e^{−τ/T_c} + e^{−2τ/T_c})], q_c² = 2σ²/T_c
    (IEEE Std 952-1997 Annex C; peak ADEV 0.4365·q_c·√T_c = 0.6174·σ at τ = 1.8926·T_c).

    Parameters
    ----------
    tau : array_like
        τ, s.
    sigma : float
        Stationary standard deviation σ, U.
    tc : float
        Correlation time T_c, s.

    Returns
    -------
    ndarray
        AVAR, U².
    """
    t = np.asarray(tau, dtype=np.float64)
    x = t / tc
    # 1 − (1/2x)(3 − 4e^{−x} + e^{−2x}), with its series x²/3 − x³/4 + 7x⁴/60 − x⁵/24 for small x
    # (the closed form cancels catastrophically there)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        big = 1.0 - (3.0 - 4.0 * np.exp(-x) + np.exp(-2.0 * x)) / (2.0 * x)
    small = x * x * (1.0 / 3.0 - x / 4.0 + 7.0 * x * x / 60.0 - x**3 / 24.0)
    br = np.where(x < 1e-2, small, big)
    q2 = 2.0 * sigma * sigma / tc
    return q2 * tc * tc / t * br


def theory_avar(tau: np.ndarray | float, Q: float = 0.0, N: float = 0.0, B: float = 0.0,
                K: float = 0.0, R: float = 0.0, *,
                gm: tuple[float, float] | None = None) -> np.ndarray:
    """Exact AVAR of :func:`simulate`'s terms (flicker: the ideal level, see FLICKER_FLAT_RANGE).

    σ²(τ) = 3Q²/τ² + N²/τ + (2 ln 2/π)B² + K²τ/3 + R²τ²/2 [+ :func:`gm_avar`]

    Parameters
    ----------
    tau : array_like
        τ, s (> 0).
    Q, N, B, K, R : float
        Coefficients in U·s, U·√s, U, U/√s, U/s.
    gm : (float, float), optional
        Gauss–Markov (σ in U, T_c in s).

    Returns
    -------
    ndarray of float64, shape of ``tau``
        AVAR, U².
    """
    t = np.asarray(tau, dtype=np.float64)
    a = 3.0 * Q * Q / (t * t) + N * N / t + FLICKER_LEVEL * B * B + K * K * t / 3.0 \
        + R * R * t * t / 2.0
    if gm is not None:
        a = a + gm_avar(t, float(gm[0]), float(gm[1]))
    return a
