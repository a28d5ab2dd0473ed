"""Phase of one tone at one station, after removing the logged NCO model and the a-priori
delay model.

Residual samples (``x`` as recorded, ``T`` station time, ``psi`` the logged NCO phase,
``dtau`` the ground's a-priori delay model, ``x_hat`` the ground's estimate of the station
clock's time error from the 1PPS comparisons)::

    z(T) = x(T) exp(+2j pi [psi(T) + f (dtau(t_hat) + x_hat(T))]),   t_hat = T - x_hat(T)

carry only the residual fringe: ``-2 pi f (dtau_true - dtau) + transmitter terms`` plus noise.
The estimator (the maximum-likelihood estimator of a tone's phase and frequency):

1. segment sums of ``z`` (segments of ``seg_s``), a zero-padded FFT over them and a parabolic
   peak refinement give a coarse residual frequency ``w0``;
2. a second pass forms the segment sums of ``z exp(-j w0 (t_hat - t_ev))``; their phases
   are unwrapped and fitted by least squares with a line about the evaluation epoch
   ``t_ev`` (true time);
3. amplitude ``A`` and noise variance ``sigma^2`` come from the same pass (within-segment
   statistics, :func:`segment_snr`), and the formal variance of the phase at ``t_ev`` is
   ``sigma^2/(2 A^2) [1/N + (t_ev - mean t)^2 / S_tt]``, which at the centre of the span is
   the CRLB ``1/(2 N SNR)`` of a tone's phase.

The phase of one tone relative to another at the same station (:func:`relative_phase`) is
what the group delay uses: it is free of the station's clock and LO phase wander.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rings_payload.clocks.gnss import ClockEstimate
from rings_payload.correlator.rotation import rotate_runs
from rings_payload.errors import RecordingError
from rings_payload.geometry.delaypoly import DelayPolynomial
from rings_payload.numerics.jit import cached_njit
from rings_payload.recording.indexmap import global_index
from rings_payload.recording.reader import Recording

BLOCK = 1 << 18
MIN_SEGMENTS = 8  # fewer valid segments than this: no estimate (refused)


@cached_njit
def _accumulate(z, seg, t, sums, power, counts, tsum):
    """Segment sums of the rotated samples ``z``: sum, power, count and time sum."""
    for n in range(z.size):
        s = seg[n]
        sums[s] += z[n]
        power[s] += z[n].real * z[n].real + z[n].imag * z[n].imag
        counts[s] += 1.0
        tsum[s] += t[n]


@dataclass
class TonePhase:
    """The residual phase of one tone at one station (:func:`estimate_tone_phase`).

    Attributes
    ----------
    phase_rad : float
        Residual phase at ``t_ev_s``, wrapped to [-pi, pi]: the intercept of the line
        fitted to the segment phases (module docstring).
    rate_rad_per_s : float
        Residual fringe rate ``w0 + a1``, rad per s of true time (positive: the residual
        phase grows with time).
    sigma_rad : float
        Formal 1-sigma of ``phase_rad``, ``sqrt(design / (2 SNR kappa))``
        (:func:`line_fit`).
    snr_per_sample : float
        Estimated ``A^2 / sigma^2`` per sample, ``sigma^2 = E|n|^2`` the complex noise
        variance (:func:`segment_snr`), before the ``kappa`` correction.
    n_samples : int
        Samples present in the span (lost ones not counted).
    t_ev_s : float
        The evaluation epoch, true time, s.
    seg_t_s : ndarray
        Per segment: the mean true time of its samples present (station times converted
        with the clock estimate, ``T - x_hat(T)``).
    seg_resid_rad : ndarray
        Per segment: unwrapped segment phase minus the fitted line.
    seg_amp : ndarray
        Per segment: ``|S| / L``, the amplitude of its mean rotated sample (recorded
        units).
    sums : ndarray
        Final-pass segment sums ``S`` (counter-rotated by ``w0``).
    counts : ndarray
        Samples in each segment.
    w0_rad_per_s : float
        The coarse residual rate of the first pass, rad/s.
    kappa : float
        The recording's ``noise_variance_ratio`` (white-equivalent factor; 1: white).
    seg_index : ndarray or None
        Global segment number of each segment, ``floor(g / seg_len)``: the same numbers in
        every channel of a station.
    span_samples : int
        Samples the span would hold without losses (first to last global index).
    """

    phase_rad: float  # residual phase at t_ev, wrapped to (-pi, pi]
    rate_rad_per_s: float  # residual fringe rate
    sigma_rad: float  # formal 1-sigma of phase_rad
    snr_per_sample: float  # estimated A^2 / sigma^2
    n_samples: int
    t_ev_s: float
    seg_t_s: np.ndarray
    seg_resid_rad: np.ndarray  # segment phases minus the fitted line
    seg_amp: np.ndarray
    sums: np.ndarray  # final-pass segment sums (counter-rotated by w0)
    counts: np.ndarray
    w0_rad_per_s: float
    kappa: float = 1.0  # noise_variance_ratio of the recording (white-equivalent factor)
    seg_index: np.ndarray | None = None  # global segment number of each segment
    span_samples: int = 0  # samples the span would hold without losses

    @property
    def valid_fraction(self) -> float:
        """Fraction of the span's samples present (1: no data loss)."""
        return self.n_samples / self.span_samples if self.span_samples else 1.0


def _pass(rec: Recording, nco, delay: DelayPolynomial, clock: ClockEstimate,
          f: float, w0: float, t_ev: float, seg_len: int, span: tuple[int, int],
          progress=None):
    """Segment sums over file samples ``span``.  Segments are cut on the *global* index
    (``floor((g - g0) / seg_len)``, ``g0`` the span's first), so segments of different
    channels cover the same times, and samples the payload lost simply do not contribute:
    a segment's weight is the number of samples it holds.  Empty segments are dropped."""
    start, stop = span
    n = stop - start
    if n <= 0:
        raise RecordingError(f"{rec.meta_path}: no samples in the span to correlate")
    # segments on the absolute global index: the same segment numbers in every channel
    g_first = int(global_index(rec, start, 1)[0])
    g_last = int(global_index(rec, stop - 1, 1)[0])
    g0 = (g_first // seg_len) * seg_len
    n_seg = (g_last - g0) // seg_len + 1
    sums = np.zeros(n_seg, dtype=np.complex128)
    power = np.zeros(n_seg)
    counts = np.zeros(n_seg)
    tsum = np.zeros(n_seg)

    for m0 in range(0, n, BLOCK):
        cnt = min(BLOCK, n - m0)
        z = rotate_runs(rec, delay, clock, [start + m0], cnt, w0, t_ev, nco)[0]
        bad = ~np.isfinite(z)
        if bad.any():
            raise RecordingError(f"{rec.data_path}: non-finite sample (NaN or Inf) at index "
                                 f"{start + m0 + int(np.argmax(bad))}; accepted: finite values")
        g = global_index(rec, start + m0, cnt)
        t = rec.start_s + g / rec.sample_rate_hz
        _accumulate(z, (g - g0) // seg_len, t, sums, power, counts, tsum)
        if progress:
            progress(cnt)
    keep = counts > 0
    index = np.nonzero(keep)[0]
    counts = counts[keep]
    t_seg = tsum[keep] / counts  # mean station time of the samples present
    return (sums[keep], power[keep], counts, t_seg - clock(t_seg), index + g0 // seg_len,
            g_last - g_first + 1)


def estimate_tone_phase(rec: Recording, delay: DelayPolynomial, t_ev_s: float,
                        seg_s: float = 0.1, clock: ClockEstimate | None = None,
                        span: tuple[int, int] | None = None, progress=None) -> TonePhase:
    """Residual phase of a recording's tone at true time ``t_ev_s``.

    Parameters
    ----------
    rec : Recording
        One station's recording of one carrier tone.
    delay : DelayPolynomial
        The ground's a-priori delay model of the station (true time).
    t_ev_s : float
        The evaluation epoch, true time, s from the epoch.
    seg_s : float
        Segment length, s (``round(seg_s f_s)`` samples, at least 1).
    clock : ClockEstimate, optional
        The station's clock estimate (None: a perfect clock).
    span : tuple of int, optional
        ``(first, stop)`` file sample indices to use (default: the whole file).
    progress : callable, optional
        Told ``progress(n)`` of every ``n`` samples read (two passes over the span).

    Returns
    -------
    TonePhase

    Raises
    ------
    RecordingError
        ``rings:nco`` is unusable, the span holds no samples or a non-finite one, or fewer
        than :data:`MIN_SEGMENTS` segments (or fewer than 2 samples per segment on
        average) hold data.

    Notes
    -----
    The samples are rotated (:func:`~rings_payload.correlator.rotation.rotate_runs`) to
    ``z(T) = x(T) exp(+2j pi [psi(T) + f (dtau(t_hat) + x_hat(T))])`` and summed per
    segment; segments are cut on the global index, so lost samples only lower a segment's
    count.  The first pass estimates the coarse rate ``w0``: the peak of ``|FFT|`` of the
    segment sums (lost segments as zeros, zero-padded to a power of two at least 8 times
    their number), refined by a parabola through the peak and its neighbours, ``w0 = 2 pi
    nu / (seg_len / f_s)`` with ``nu`` in cycles per segment in [-1/2, 1/2).  The second
    pass sums ``z exp(-j w0 (t_hat - t_ev_s))``; the unwrapped phases of its sums are
    fitted by :func:`line_fit` against ``seg_t_s - t_ev_s`` weighted by the counts, giving
    ``phase_rad`` (intercept) and ``rate_rad_per_s = w0 + slope``.  ``sigma_rad =
    sqrt(design / (2 SNR kappa))``: noise coloured by the receiver's filters
    (``rings:receiver.noise_variance_ratio = kappa``) is seen by the phase at its DC level
    ``sigma^2 / kappa``.  At the centre of the span this is the CRLB of a tone's phase,
    ``1 / (2 N SNR)``; the differential phase of two stations has twice that variance,
    the paper's ``Var(dphi) >= 1 / (N SNR)`` (Sec. 4.1.5, CRLB).
    """
    clock = clock or ClockEstimate.zero()
    span = span or (0, rec.n_samples)
    f = rec.sky_freq_hz
    try:
        nco = rec.nco
    except (KeyError, TypeError, ValueError) as e:
        raise RecordingError(f"{rec.meta_path}: rings:nco unusable ({e!r}); see "
                             "rings.sigmf-ext.md for its fields") from e
    fs = rec.sample_rate_hz
    seg_len = max(1, int(round(seg_s * fs)))
    sums, _, counts, t_seg, index, _ = _pass(rec, nco, delay, clock, f, 0.0, t_ev_s, seg_len,
                                             span, progress)
    if counts.size < MIN_SEGMENTS or counts.sum() < 2 * counts.size:
        raise RecordingError(f"{rec.meta_path}: too little valid data to estimate a tone "
                             f"phase: {int(counts.sum())} samples in {counts.size} segments; "
                             f"accepted: at least {MIN_SEGMENTS} segments of {seg_s:g} s")
    # coarse frequency over segment sums (lost segments as zeros): zero-padded FFT + parabola
    grid = np.zeros(int(index[-1] - index[0]) + 1, dtype=np.complex128)
    grid[index - index[0]] = sums
    nfft = 1 << int(math.ceil(math.log2(8 * grid.size)))
    spec = np.abs(np.fft.fft(grid, nfft))
    kk = int(np.argmax(spec))
    a, b, c = spec[kk - 1], spec[kk], spec[(kk + 1) % nfft]
    den = a - 2 * b + c
    delta = 0.5 * (a - c) / den if den != 0 else 0.0
    f_seg = seg_len / fs
    w0 = 2 * np.pi * (((kk + delta) / nfft + 0.5) % 1.0 - 0.5) / f_seg
    sums, power, counts, t_seg, index, span_samples = _pass(rec, nco, delay, clock, f, w0,
                                                            t_ev_s, seg_len, span, progress)
    snr = segment_snr(sums, power, counts)
    # coloured output noise: the phase sees the white-equivalent (DC) noise level, r[0]/kappa
    kappa = float(rec.glob["rings:receiver"].get("noise_variance_ratio", 1.0))
    a0, a1, resid, design = line_fit(t_seg - t_ev_s, np.unwrap(np.angle(sums)), counts)
    n = int(counts.sum())
    return TonePhase(
        phase_rad=float(np.angle(np.exp(1j * a0))), rate_rad_per_s=float(w0 + a1),
        sigma_rad=math.sqrt(design / (2 * snr * kappa)), snr_per_sample=snr, n_samples=n,
        t_ev_s=t_ev_s, seg_t_s=t_seg, seg_resid_rad=resid, seg_amp=np.abs(sums) / counts,
        sums=sums, counts=counts, w0_rad_per_s=float(w0), kappa=kappa, seg_index=index,
        span_samples=int(span_samples),
    )


def segment_snr(sums, power, counts) -> float:
    """Per-sample SNR ``A^2 / sigma^2`` from segment sums and powers.

    Parameters
    ----------
    sums : ndarray of complex
        Segment sums ``S`` of the rotated samples.
    power : ndarray
        Segment sums ``P`` of ``|z|^2``.
    counts : ndarray
        Samples ``L`` in each segment.

    Returns
    -------
    float
        ``A^2 / sigma^2``, ``A`` the tone's amplitude and ``sigma^2 = E|n|^2`` the complex
        noise variance per sample (both components).

    Notes
    -----
    Per segment of ``L`` samples ``E[P] = L (A^2 + sigma^2)`` and ``E|S|^2 = L^2 A^2 + L
    sigma^2``, so ``sigma^2 = (sum P - sum |S|^2 / L) / (N - n_seg)`` (unbiased, and blind
    to phase wander slower than a segment: clock noise, residual fringe curvature) and
    ``A^2 = (sum |S|^2 / L - n_seg sigma^2) / N``.  Both are floored at 1e-300, so the
    result is finite and positive.
    """
    n, nseg = float(counts.sum()), counts.size
    coh = float(np.sum(np.abs(sums) ** 2 / counts))
    noise = max((float(power.sum()) - coh) / max(n - nseg, 1.0), 1e-300)
    amp2 = max((coh - nseg * noise) / n, 1e-300)
    return amp2 / noise


def line_fit(tt, ph, w):
    """Weighted least-squares line ``ph ~ a0 + a1 tt``.

    Parameters
    ----------
    tt : ndarray
        Abscissae (segment times less the evaluation epoch), s.
    ph : ndarray
        Phases, rad (unwrapped).
    w : ndarray
        Weights: samples per segment.

    Returns
    -------
    a0, a1 : float
        Intercept (the phase at ``tt = 0``) and slope (rad/s).
    residuals : ndarray
        ``ph - (a0 + a1 tt)``.
    design : float
        ``1 / W + tbar^2 / S_tt`` (``W = sum w``, ``tbar`` the weighted mean of ``tt``,
        ``S_tt = sum w (tt - tbar)^2``): the variance of ``a0`` is ``design`` times the
        per-sample phase variance, when each segment's phase has variance ``1 / w``
        times it.
    """
    W, Wt, Wtt = w.sum(), (w * tt).sum(), (w * tt * tt).sum()
    Wp, Wtp = (w * ph).sum(), (w * tt * ph).sum()
    det = W * Wtt - Wt * Wt
    a0 = (Wtt * Wp - Wt * Wtp) / det
    a1 = (W * Wtp - Wt * Wp) / det
    tbar = Wt / W
    return a0, a1, ph - (a0 + a1 * tt), 1.0 / W + tbar**2 / (Wtt - W * tbar * tbar)


def relative_phase(tk: TonePhase, tr: TonePhase) -> tuple[float, float]:
    """Phase of tone ``k`` relative to tone ``r`` at one station, at their common epoch.

    ``S_k conj(S_r)`` per segment cancels everything common to the tones -- the clock's
    and LO's phase wander, any non-dispersive delay error -- so the group delay does not
    see them.

    Parameters
    ----------
    tk, tr : TonePhase
        The two tones' estimates at the same station and epoch.

    Returns
    -------
    phase_rad : float
        ``phase_k - phase_r`` at ``t_ev_s``, wrapped to [-pi, pi].
    sigma_rad : float
        Its formal 1-sigma, ``sqrt(design (1 / (2 SNR_k kappa_k) + 1 / (2 SNR_r
        kappa_r)))`` (:func:`line_fit`'s ``design`` over the common segments).

    Raises
    ------
    ValueError
        The two estimates have different epochs.
    RecordingError
        The channels share fewer than :data:`MIN_SEGMENTS` segments of valid data.

    Notes
    -----
    Over the segments both channels hold (their ``seg_index``): the unwrapped phase of
    ``S_k conj(S_r)``, plus ``(w0_k - w0_r) tt`` to undo the two first-pass rates, fitted
    by :func:`line_fit` against the mean of the two segment times less the epoch, weighted
    by the smaller of the two counts.
    """
    if tk.t_ev_s != tr.t_ev_s:
        raise ValueError("tones of one station must share their epoch")
    # segments both channels hold (each channel may have lost different frames)
    common, ik, ir = np.intersect1d(tk.seg_index, tr.seg_index, return_indices=True)
    if common.size < MIN_SEGMENTS:
        raise RecordingError(f"tone channels share only {common.size} segments of valid data; "
                             f"accepted: at least {MIN_SEGMENTS}")
    tt = 0.5 * (tk.seg_t_s[ik] + tr.seg_t_s[ir]) - tk.t_ev_s
    ph = np.unwrap(np.angle(tk.sums[ik] * np.conj(tr.sums[ir]))) + (
        tk.w0_rad_per_s - tr.w0_rad_per_s) * tt
    a0, _, _, design = line_fit(tt, ph, np.minimum(tk.counts[ik], tr.counts[ir]))
    var = design * (1 / (2 * tk.snr_per_sample * tk.kappa)
                    + 1 / (2 * tr.snr_per_sample * tr.kappa))
    return float(np.angle(np.exp(1j * a0))), math.sqrt(var)
