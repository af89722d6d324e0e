"""Overlapping Allan deviation (OADEV).

Method: ``allan-method.md`` §1.1 (MathWorks "Inertial Sensor Noise Analysis Using Allan Variance";
allantools ``oadev``), with the conventions of Stable32 for the number of terms and the octave grid.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np

__all__ = ["AllanResult", "log_grid", "max_m", "n_points", "oadev", "octave_grid", "taus_to_m"]

InputType = Literal["rate", "phase"]


class AllanResult(NamedTuple):
    """Result of :func:`oadev`.

    Attributes
    ----------
    tau_s : ndarray, shape (K,)
        Averaging times τ = m·τ0, s.
    adev : ndarray, shape (K,) + trailing shape of the input
        Overlapping Allan deviation, in the unit of the rate input (for phase input: phase unit
        per second, i.e. the fractional frequency for phase in seconds).
    n_terms : ndarray of int64, shape (K,)
        Number of second differences summed, N − 2m with N phase points (N = L + 1 for L rate
        samples); this is Stable32's ``#`` column.
    m : ndarray of int64, shape (K,)
        Averaging factors.
    """

    tau_s: np.ndarray
    adev: np.ndarray
    n_terms: np.ndarray
    m: np.ndarray


def _check_input_type(input_type: str) -> None:
    if input_type not in ("rate", "phase"):
        raise ValueError(f"input_type must be 'rate' or 'phase', not {input_type!r}")


def n_points(n: int, input_type: InputType = "rate") -> int:
    """Number of phase points N for ``n`` input samples (``n + 1`` for rate, ``n`` for phase)."""
    _check_input_type(input_type)
    return n + 1 if input_type == "rate" else n


def max_m(n: int, input_type: InputType = "rate", limit: Literal["quarter", "half"] = "quarter"
          ) -> int:
    """Largest averaging factor for ``n`` samples.

    Parameters
    ----------
    n : int
        Number of input samples.
    input_type : {'rate', 'phase'}
        Kind of samples.
    limit : {'quarter', 'half'}
        ``'quarter'``: m ≤ (N − 1)/4, i.e. τ ≤ T/4 with T the record length — the default grids'
        limit (Stable32's octave tables stop there; beyond it the estimate has very few degrees of
        freedom). ``'half'``: m ≤ (N − 1)/2, the largest m with at least one term.

    Returns
    -------
    int
        The largest m (0 if even m = 1 is impossible).
    """
    N = n_points(n, input_type)
    if limit not in ("quarter", "half"):
        raise ValueError(f"limit must be 'quarter' or 'half', not {limit!r}")
    return max(0, (N - 1) // (4 if limit == "quarter" else 2))


def octave_grid(n: int, input_type: InputType = "rate") -> np.ndarray:
    """Octave averaging factors 1, 2, 4, …, up to :func:`max_m` (``'quarter'``) of ``n`` samples.

    Returns
    -------
    ndarray of int64
    """
    mm = max_m(n, input_type)
    if mm < 1:
        return np.empty(0, dtype=np.int64)
    return 2 ** np.arange(int(np.log2(mm)) + 1, dtype=np.int64)


def log_grid(n: int, per_decade: int = 10, input_type: InputType = "rate") -> np.ndarray:
    """Log-spaced unique integer averaging factors, ``per_decade`` per decade, from 1 to
    :func:`max_m` (``'quarter'``) of ``n`` samples.

    m_k = round(10^(k / per_decade)), k = 0, 1, …, duplicates removed (at small m several k round to
    the same integer, so the first decade has fewer than ``per_decade`` points).

    Returns
    -------
    ndarray of int64
    """
    if int(per_decade) != per_decade or per_decade < 1:
        raise ValueError(f"per_decade must be a positive integer, not {per_decade!r}")
    mm = max_m(n, input_type)
    if mm < 1:
        return np.empty(0, dtype=np.int64)
    k = np.arange(int(np.floor(np.log10(mm) * per_decade)) + 2)
    m = np.unique(np.rint(10.0 ** (k / per_decade)).astype(np.int64))
    return m[m <= mm]


def taus_to_m(taus_s: np.ndarray | list[float], rate_hz: float) -> np.ndarray:
    """Averaging factors for requested τ values: m = round(τ · rate), unique, sorted.

    Raises
    ------
    ValueError
        A τ that rounds to m < 1 (shorter than half a sample period).
    """
    t = np.asarray(taus_s, dtype=np.float64)
    m = np.rint(t * rate_hz).astype(np.int64)
    bad = t[m < 1]
    if bad.size:
        raise ValueError(
            f"tau {bad[0]:g} s is shorter than the sample period {1 / rate_hz:g} s"
        )
    return np.unique(m)


def oadev(x: np.ndarray, rate_hz: float, m: np.ndarray | list[int] | None = None,
          input_type: InputType = "rate") -> AllanResult:
    """Overlapping Allan deviation of rate (frequency) or phase (angle) samples.

    For rate input Ω (L samples, period τ0 = 1/rate_hz) the phase is the running integral with a
    leading zero, computed after removing the mean (second differences cancel the removed linear
    term exactly; the removal keeps float64 precision when the bias is large)::

        θ_0 = 0,  θ_k = τ0 · Σ_{i<k} (Ω_i − mean Ω),   k = 1 … L      (N = L + 1 points)

    For phase input θ is the data minus its mean (N = L points). Then, with τ = m·τ0::

        σ²(τ) = Σ_{k=0}^{N−2m−1} (θ_{k+2m} − 2 θ_{k+m} + θ_k)² / (2 τ² (N − 2m))

    Parameters
    ----------
    x : array_like, shape (L,) or (L, ...)
        Samples, time on axis 0; trailing axes (e.g. three sensor axes) are analysed independently.
        Rate input in any unit U (e.g. deg/s); phase input in U·s (e.g. deg, or s for clock phase).
    rate_hz : float
        Sample rate 1/τ0, Hz.
    m : array_like of int, optional
        Averaging factors, each 1 ≤ m ≤ (N − 1)/2. Default :func:`octave_grid`.
    input_type : {'rate', 'phase'}
        Kind of samples.

    Returns
    -------
    AllanResult
        ``tau_s`` (s), ``adev`` (unit U of the rate), ``n_terms`` (= N − 2m), ``m``.

    Raises
    ------
    ValueError
        Bad ``input_type``, non-positive or non-finite ``rate_hz``, non-finite samples, or an m
        outside 1 … (N − 1)/2.

    References
    ----------
    allan-method.md §1.1; NIST SP1065 eq. (14); allantools ``oadev``; Stable32 1.60.
    """
    _check_input_type(input_type)
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise ValueError(f"rate_hz must be positive and finite, not {rate_hz!r}")
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 0 or x.shape[0] < 2:
        raise ValueError("need at least 2 samples along axis 0")
    if not np.all(np.isfinite(x)):
        raise ValueError("samples contain NaN or infinity")
    tau0 = 1.0 / rate_hz
    trailing = x.shape[1:]
    # One contiguous row per axis (time last): each second difference then streams through
    # memory once per operation, into one reused buffer, and the sum of squares is a BLAS dot.
    # (always a copy: the mean is removed in place and the caller's array must not change).
    rows = x.reshape(x.shape[0], -1).T.copy(order="C")
    rows -= rows.mean(axis=1, keepdims=True)
    if input_type == "rate":
        theta = np.empty((rows.shape[0], rows.shape[1] + 1), dtype=np.float64)
        theta[:, 0] = 0.0
        np.cumsum(rows, axis=1, out=theta[:, 1:])
        theta *= tau0
    else:
        theta = rows
    N = theta.shape[1]
    ms = octave_grid(N, "phase") if m is None else np.asarray(m)
    if ms.size and not np.all(ms == np.rint(ms)):
        raise ValueError("averaging factors m must be integers")
    ms = np.asarray(ms, dtype=np.int64).reshape(-1)
    if ms.size and (ms.min() < 1 or 2 * ms.max() > N - 1):
        raise ValueError(
            f"averaging factors must be in 1..{(N - 1) // 2} for {N} phase points"
        )
    adev = np.empty((ms.size, theta.shape[0]), dtype=np.float64)
    buf = np.empty(max(N - 2 * int(ms.min()), 0) if ms.size else 0, dtype=np.float64)
    for i, mi in enumerate(ms.tolist()):
        n = N - 2 * mi
        d = buf[:n]
        tau = mi * tau0
        for a, th in enumerate(theta):
            # d = θ[k+2m] − 2 θ[k+m] + θ[k], without temporaries
            np.subtract(th[2 * mi :], th[mi : N - mi], out=d)
            np.subtract(d, th[mi : N - mi], out=d)
            np.add(d, th[:n], out=d)
            adev[i, a] = np.sqrt(np.dot(d, d) / (2.0 * tau * tau * n))
    adev = adev.reshape((ms.size, *trailing))
    return AllanResult(tau_s=ms * tau0, adev=adev, n_terms=N - 2 * ms, m=ms)
