"""The FX correlator's fringe fit: residual delay and fringe rate from the accumulated
visibilities ``V[ap, f]`` (step 4 of :mod:`rings_payload.correlator.fx`).

A visibility with a residual delay ``tau_r`` and fringe rate ``r`` has phase
``phi0 + 2 pi (f tau_r + r t)``: the delay is a slope across frequency, the rate a slope
across APs.  The search is the peak of the 2-D FFT (lags x rates) of the lag spectra;
the refinement is the matched-filter delay estimator on the rate-stopped mean (16x
interpolated lag function, parabolic peak); the formal sigma is the scatter of that
estimate over :data:`GROUPS` groups of APs divided by ``sqrt(GROUPS)``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import fft as sfft

from rings_payload.numerics.jit import cached_njit


@cached_njit
def _abs2(G, out):
    """``out = |G|^2`` (complex64 in, float32 out; a loop LLVM vectorises)."""
    g = G.reshape(-1).view(np.float32)
    o = out.reshape(-1)
    for i in range(o.size):
        o[i] = g[2 * i] * g[2 * i] + g[2 * i + 1] * g[2 * i + 1]


GRID_BYTES = 1 << 20  # the fringe search's lag x rate grid, a block of lags at a time
GROUPS = 8  # AP groups whose estimates' scatter gives the formal sigma
UPSAMPLE = 16  # lag-function interpolation factor of the fringe search


def lag_peak(vm: np.ndarray, fs: float):
    """Residual delay ``tau_r`` maximising ``|sum_f V(f) e^{-2 pi j f tau}|`` of a spectrum.

    The matched-filter delay estimator for ``V(f) ~ e^{+2 pi j f tau_r}``.

    Parameters
    ----------
    vm : ndarray of complex
        A cross spectrum of ``N`` bins in FFT order (bin ``k`` at ``k f_s / N``, negative
        frequencies in the upper half), or one per row of a 2-D array.
    fs : float
        The sample rate the spectrum spans, Hz.

    Returns
    -------
    float or ndarray
        ``tau_r`` in s (one per row for a 2-D ``vm``), within ``+/- N / (2 f_s)``.

    Notes
    -----
    The spectrum is zero-padded in its middle (between the positive and the negative
    frequencies) to ``16 N`` bins and inverse transformed: the lag function, sampled every
    ``1 / (16 f_s)``, whose modulus peaks at lag ``-tau_r``.  The peak sample ``q`` is
    refined by the parabola through it and its two neighbours, ``delta = (a - c) / (2 (a -
    2 b + c))`` (0 where the denominator is 0), and ``tau_r = -(q' + delta) / (16 f_s)``
    with ``q'`` the signed lag index.
    """
    v = np.atleast_2d(vm)
    n = v.shape[1]
    P = np.zeros((v.shape[0], UPSAMPLE * n), dtype=np.complex128)
    P[:, : n // 2] = v[:, : n // 2]
    P[:, -(n - n // 2):] = v[:, n // 2:]
    lag = np.abs(sfft.ifft(P, axis=1, overwrite_x=True))
    m = lag.shape[1]
    r = np.arange(lag.shape[0])
    q = np.argmax(lag, axis=1)
    a, b, c = lag[r, q - 1], lag[r, q], lag[r, (q + 1) % m]
    den = a - 2 * b + c
    frac = np.where(den != 0, 0.5 * (a - c) / np.where(den != 0, den, 1.0), 0.0)
    tau = -(np.where(q < m // 2, q, q - m) + frac) / (UPSAMPLE * fs)
    return tau if np.ndim(vm) == 2 else float(tau[0])


def fringe_fit(V: np.ndarray, lags: np.ndarray, times: np.ndarray, fs: float, dt_ap: float):
    """Residual delay and fringe rate of accumulated visibilities (DiFX-style fringe fit).

    Parameters
    ----------
    V : ndarray of complex64
        ``(n_ap, N)`` mean cross spectra per AP, FFT order.
    lags : ndarray of complex64
        ``(n_lag, n_ap)`` coarse lag spectra of the APs (inverse FFT of ``V`` with adjacent
        bins summed, :mod:`rings_payload.correlator.fx`).
    times : ndarray
        ``(n_ap,)`` AP centres, s (station 1's true time).
    fs : float
        Sample rate, Hz.
    dt_ap : float
        AP length, s: the spacing the coarse rate search assumes between consecutive APs.

    Returns
    -------
    tau_r : float
        Residual delay, s: station 2's signal late by ``tau_r`` relative to the model
        (``V(f) ~ e^{+2 pi j f tau_r}``).
    rate_hz : float
        Fringe rate, Hz (``V_a ~ e^{+2 pi j rate t_a}``).
    sigma_s : float
        Formal 1-sigma of ``tau_r``.
    Vm : ndarray of complex128
        ``(N,)`` the mean over APs of ``V`` stopped at ``rate_hz`` about ``mean(times)``.

    Notes
    -----
    Steps:

    1. Coarse delay and rate together (DiFX-style fringe search): the lag spectra of the
       coarse spectra (one per AP, single precision: only the peak is used), Fourier
       transformed over APs on a grid zero-padded to twice the APs (the rate found is
       within ``1/(4 T)`` of the peak, ``T`` the span), :data:`GRID_BYTES` at a time.
       ``sum_k V e^{+2 pi j f tau}`` peaks at ``tau = -tau_r``, and the transform over APs
       of ``V_a ~ e^{+2 pi j nu t_a}`` at ``+nu``.
    2. The fine rate: a line through the phases of the peak lag's AP series (stopped at the
       coarse rate) summed in :data:`GROUPS` consecutive groups of APs (within ``1/(4 T)``
       the phase moves less than a quarter turn over the span, so no phase is ambiguous).
    3. The APs stopped at the fine rate and averaged in those groups (``Vg``, the only full
       pass over ``V``); ``tau_r``: the lag peak (:func:`lag_peak`) of their mean weighted
       by their sizes (= the mean over APs); the formal sigma: the scatter of the groups'
       own lag peaks divided by ``sqrt(G)``.

    ``G = min(GROUPS, n_ap // 2)`` groups of consecutive APs (``numpy.array_split``), so at
    least 4 APs are needed for 2 groups and a finite sigma (:func:`.fx.fx_correlate`
    refuses fewer).  The coarse search treats the columns of ``lags`` as evenly spaced by
    ``dt_ap`` (true only where no AP between the first and the last was dropped); the
    fine rate and the stopping use ``times``.
    """
    n_ap, n = V.shape
    m = sfft.next_fast_len(2 * n_ap)  # rate grid 2x oversampled (a length pocketfft does fast)
    nb = max(1, min(lags.shape[0], GRID_BYTES // (8 * m)))  # lags per block of the grid
    grid = np.zeros((nb, m), dtype=np.complex64)  # (lag, AP) -> (lag, rate), reused
    p = np.empty((nb, m), dtype=np.float32)
    best, il, ir = -1.0, 0, 0
    for l0 in range(0, lags.shape[0], nb):
        g = grid[: min(nb, lags.shape[0] - l0)]
        g[:, :n_ap] = lags[l0: l0 + g.shape[0]]
        g[:, n_ap:] = 0
        G = sfft.fft(g, axis=1, overwrite_x=True)  # g is refilled for the next block
        _abs2(G, p[: g.shape[0]])
        q = int(np.argmax(p[: g.shape[0]]))
        if p.flat[q] > best:
            best, il, ir = float(p.flat[q]), l0 + q // m, q % m
    nu0 = float(sfft.fftfreq(m, dt_ap)[ir])
    tc = float(times.mean())
    groups = np.array_split(np.arange(n_ap), min(GROUPS, n_ap // 2))
    size = np.array([grp.size for grp in groups], dtype=float)
    tg = np.array([times[grp].mean() for grp in groups]) - tc
    # the fine rate from the peak lag's AP series, stopped at the coarse rate, in groups
    z = lags[il].astype(np.complex128) * np.exp(-2j * np.pi * nu0 * (times - tc))
    ph = np.unwrap(np.angle([z[grp].sum() for grp in groups]))
    rate = nu0 + float(np.polyfit(tg, ph, 1, w=np.sqrt(size))[0] / (2 * np.pi))
    w = np.exp(-2j * np.pi * rate * (times - tc))
    Wg = np.zeros((n_ap, len(groups)), dtype=V.dtype)
    for j, grp in enumerate(groups):
        Wg[grp, j] = w[grp] / grp.size
    Vg = (Wg.T @ V).astype(np.complex128)  # (G, n): each group stopped at the fine rate and
    Vm = (size @ Vg) / n_ap  # averaged (in V's precision); their mean, the mean over APs
    tau_r = lag_peak(Vm, fs)
    taus = lag_peak(Vg, fs)
    sigma = float(np.std(taus, ddof=1) / math.sqrt(len(groups)))
    return tau_r, rate, sigma, Vm
