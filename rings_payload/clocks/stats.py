"""Allan statistics: the project's one door to allantools (Riley's NIST SP 1065 methods).

The NBS14 test (tests/clocks/test_clocks.py) checks these against NIST SP 1065 Table 31.
"""

from __future__ import annotations

import math

import allantools
import numpy as np


def oadev(x_s: np.ndarray, tau0_s: float, taus_s) -> tuple[np.ndarray, np.ndarray]:
    """Overlapping Allan deviation of phase data ``x_s``; returns (taus, deviations).

    Parameters
    ----------
    x_s : array_like
        Time-error (phase) samples (s), spaced ``tau0_s``.
    tau0_s : float
        Sample spacing (s).
    taus_s : array_like
        Requested averaging times (s).

    Returns
    -------
    taus : numpy.ndarray
        The averaging times allantools used: the requested ones rounded down to whole
        multiples of ``tau0_s``, duplicates and those too long for the series dropped (so
        it may be shorter than ``taus_s``).
    devs : numpy.ndarray
        The overlapping Allan deviation at each (NIST SP 1065).
    """
    t, d, _, _ = allantools.oadev(np.asarray(x_s, float), rate=1.0 / tau0_s, data_type="phase",
                                  taus=np.asarray(taus_s, float))
    return t, d


def deviation(kind: str, data, rate_hz: float, data_type: str, taus):
    """One of allantools' deviations by name (the NBS14 test checks all four).

    Parameters
    ----------
    kind : str
        ``'adev'``, ``'oadev'``, ``'mdev'`` or ``'tdev'``.
    data : array_like
        The series.
    rate_hz : float
        Its sample rate (Hz).
    data_type : str
        ``'phase'`` (time error, s) or ``'freq'`` (fractional frequency), as allantools.
    taus : array_like
        Requested averaging times (s).

    Returns
    -------
    taus : numpy.ndarray
        The averaging times used (as :func:`oadev`).
    devs : numpy.ndarray
        The deviations.

    Raises
    ------
    KeyError
        ``kind`` is not one of the four names.
    """
    fn = {"adev": allantools.adev, "oadev": allantools.oadev, "mdev": allantools.mdev,
          "tdev": allantools.tdev}[kind]
    t, d, _, _ = fn(np.asarray(data, float), rate=rate_hz, data_type=data_type,
                    taus=np.asarray(taus, float))
    return t, d


def oadev_interval(dev: float, alpha: int, m: int, n_phase: int, confidence: float):
    """Chi-square interval of an OADEV estimate (Greenhall & Riley EDF).

    Parameters
    ----------
    dev : float
        The estimated overlapping Allan deviation.
    alpha : int
        The dominant power-law exponent at this tau (``S_y ~ f^alpha``,
        :func:`~rings_payload.clocks.powerlaw.dominant_alpha`).
    m : int
        Averaging factor ``tau / tau0``.
    n_phase : int
        Number of phase samples.
    confidence : float
        Two-sided confidence, e.g. 0.95.

    Returns
    -------
    lo, hi : float
        The interval's bounds on the deviation.
    edf : float
        The equivalent degrees of freedom (``allantools.edf_greenhall``, ``d = 2``,
        overlapping, not modified).
    """
    edf = allantools.edf_greenhall(alpha=alpha, d=2, m=int(m), N=int(n_phase),
                                   overlapping=True, modified=False)
    lo, hi = allantools.confidence_interval(dev, edf, ci=confidence)
    return float(lo), float(hi), float(edf)


def rms_drift_s(x_s: np.ndarray, tau0_s: float, horizon_s: float) -> float:
    """rms of x(t + T) - x(t) over the series (the paper's 'drift over one hour').

    Parameters
    ----------
    x_s : numpy.ndarray
        Time-error samples (s), spaced ``tau0_s``.
    tau0_s : float
        Sample spacing (s).
    horizon_s : float
        The horizon ``T`` (s), rounded to ``k = round(T / tau0)`` samples.

    Returns
    -------
    float
        ``sqrt(mean((x[k:] - x[:-k])^2))`` (s): about zero, not about the mean difference,
        so a deterministic rate counts as drift.

    Notes
    -----
    ``k`` must satisfy ``1 <= k < len(x_s)``: ``k = 0`` fails with a shape mismatch and a
    ``k`` beyond the series averages nothing (NaN).
    """
    k = int(round(horizon_s / tau0_s))
    d = x_s[k:] - x_s[:-k]
    return float(math.sqrt(np.mean(d * d)))
