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

Two systematic terms of a station's absolute phase
--------------------------------------------------
* **The NCO's table.**  The firmware's LO is its table entry at the accumulator's top
  ``P = lut_addr_bits`` bits (truncation), on average half a table step, ``pi / 2^P`` rad,
  below the accumulator phase ``psi`` that ``rings:nco`` logs and the rotation removes; the
  residual phase is that much high.  :func:`nco_mean_phase_rad` is the LO's mean phase less
  ``psi`` (``-pi / 2^P`` for the integer NCO, 0 for the fast receiver's float NCO) and
  ``phase_rad`` has it added, so it is the phase at the LO the receiver applied (default
  scenario, firmware, noise off: +7.7e-4 rad before, ~1e-5 rad after against the truth).
  It is the same for every channel of one configuration, so it cancels in a differential
  phase to float64 rounding, and in the relative phases (which use the segment sums, left
  as they are).
* **Curvature.**  An a-priori model that is off (the prior's direction error ``delta``,
  the orbits' OD error) leaves a residual phase with curvature: the residual delay of a
  station is ``-X_j(t) . delta / c`` (plus the OD term), whose second derivative is the
  station's acceleration projected on ``delta``.  A line fitted over a span ``T`` centred
  on ``t_ev`` returns the span's mean of the quadratic term, ``a2 T^2 / 12``, not its value
  at ``t_ev`` (0): with the default's ``5e-8`` rad prior, 2.2e-3 rad at each station over
  120 s (opposite signs: 4.4e-3 rad, 7 CRLB, in the differential phase), growing as
  ``T^2`` and with the prior's error.  ``fit_degree=2`` fits ``a0 + a1 tt + a2 tt^2``
  instead: its intercept is free of any curvature, at the price of the quadratic's design
  (9/4 of the line's variance at the centre of a uniform span: the phase sigma is 1.5 times
  the CRLB of a phase with a known zero curvature).  :func:`apriori_curvature_rad_per_s2`
  is the scale of ``a2`` that the recording's declared errors allow, and
  :attr:`TonePhase.curvature_bias_scale_rad` the line's bias it gives, from which a caller
  can choose the fit.  The relative phases keep the line: the curvature is common to the
  tones (``f_k / f_r - 1`` of it remains, 3e-6 at 100 kHz spacing).

Size: over 400 lines with its numpydoc (under 200 of code): the estimator, its fits and
the two systematic terms of its absolute phase belong together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rings_payload.clocks.gnss import ClockEstimate
from rings_payload.constants import C_M_PER_S, GM_EARTH_M3_PER_S2
from rings_payload.correlator.rotation import rotate_runs
from rings_payload.errors import RecordingError
from rings_payload.geometry.delaypoly import DelayPolynomial
from rings_payload.numerics.jit import cached_njit
from rings_payload.recording.indexmap import global_index
from rings_payload.recording.nco import IntegerNcoModel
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
        Residual phase at ``t_ev_s``, wrapped to [-pi, pi]: the intercept of the line (or
        quadratic, ``fit_degree``) fitted to the segment phases, plus
        ``nco_mean_phase_rad`` (module docstring).
    rate_rad_per_s : float
        Residual fringe rate ``w0 + a1`` at ``t_ev_s``, rad per s of true time (positive:
        the residual phase grows with time).
    sigma_rad : float
        Formal 1-sigma of ``phase_rad``, ``sqrt(design / (2 SNR kappa))`` of the fit used
        (:func:`line_fit`, :func:`quadratic_fit`).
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
        Per segment: unwrapped segment phase minus the fitted line (or quadratic).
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
    fit_degree : int
        1: the line ``a0 + a1 tt``; 2: with the curvature ``a2 tt^2`` (module docstring).
    curvature_rad_per_s2 : float
        The fitted ``a2`` (0 for a line): the residual phase is ``a0 + a1 tt + a2 tt^2``,
        ``tt = t - t_ev_s``.
    line_sigma_rad : float
        The line's formal 1-sigma, ``sqrt(design / (2 SNR kappa))`` of :func:`line_fit`
        (``sigma_rad`` for ``fit_degree = 1``): the white-noise share of this channel in a
        relative phase (:func:`relative_phase` fits lines).
    nco_mean_phase_rad : float
        The LO's mean phase less the logged ``psi`` (:func:`nco_mean_phase_rad`), added to
        the fit's intercept in ``phase_rad``.
    curvature_bias_scale_rad : float
        ``|q| apriori_curvature_rad_per_s2``, ``q`` the intercept of the weighted line
        through ``tt^2``: the line fit's bias for the curvature the recording's declared
        a-priori errors allow (:func:`apriori_curvature_rad_per_s2`; 0 where the recording
        declares none).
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
    fit_degree: int = 1
    curvature_rad_per_s2: float = 0.0
    line_sigma_rad: float = 0.0
    nco_mean_phase_rad: float = 0.0
    curvature_bias_scale_rad: float = 0.0

    def __post_init__(self):
        """A line fit's ``line_sigma_rad`` is its ``sigma_rad`` where not given."""
        if self.line_sigma_rad == 0.0 and self.fit_degree == 1:
            self.line_sigma_rad = self.sigma_rad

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
                        span: tuple[int, int] | None = None, progress=None,
                        fit_degree: int | str = 1) -> TonePhase:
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
    fit_degree : int or str
        1: fit a line to the segment phases (the CRLB of a phase with no curvature); 2:
        a quadratic, whose intercept is free of the curvature a wrong a-priori model
        leaves (module docstring); ``"auto"``: the one of smaller expected squared error
        (:func:`choose_fit_degree`).

    Returns
    -------
    TonePhase

    Raises
    ------
    RecordingError
        ``rings:nco`` is unusable, the span holds no samples or a non-finite one, or fewer
        than :data:`MIN_SEGMENTS` segments (or fewer than 2 samples per segment on
        average) hold data.
    ValueError
        ``fit_degree`` is not 1 or 2.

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
    fitted by :func:`line_fit` (or :func:`quadratic_fit`) against ``seg_t_s - t_ev_s``
    weighted by the counts, giving ``phase_rad`` (intercept, plus the NCO table's mean
    phase :func:`nco_mean_phase_rad`) and ``rate_rad_per_s = w0 + slope``.  ``sigma_rad =
    sqrt(design / (2 SNR kappa))``: noise coloured by the receiver's filters
    (``rings:receiver.noise_variance_ratio = kappa``) is seen by the phase at its DC level
    ``sigma^2 / kappa``.  At the centre of the span this is the CRLB of a tone's phase,
    ``1 / (2 N SNR)``; the differential phase of two stations has twice that variance,
    the paper's ``Var(dphi) >= 1 / (N SNR)`` (Sec. 4.1.5, CRLB).
    """
    if fit_degree not in (1, 2, "auto"):
        raise ValueError(f"fit_degree = {fit_degree!r}; accepted: 1 (line), 2 (quadratic) or "
                         "'auto'")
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
    tt, ph = t_seg - t_ev_s, np.unwrap(np.angle(sums))
    a0, a1, resid, design = line_fit(tt, ph, counts)
    line_design, a2 = design, 0.0
    q = line_fit(tt, tt * tt, counts)[0]  # a line's intercept through a unit curvature
    bias = abs(float(q)) * apriori_curvature_rad_per_s2(rec)
    if fit_degree != 1:
        qa0, qa1, qa2, qresid, qdesign = quadratic_fit(tt, ph, counts)
        if fit_degree == "auto":
            fit_degree = choose_fit_degree(bias, line_design, qdesign, 2 * snr * kappa)
        if fit_degree == 2:
            a0, a1, a2, resid, design = qa0, qa1, qa2, qresid, qdesign
    nco_mean = nco_mean_phase_rad(nco)
    n = int(counts.sum())
    return TonePhase(
        phase_rad=float(np.angle(np.exp(1j * (a0 + nco_mean)))), rate_rad_per_s=float(w0 + a1),
        sigma_rad=math.sqrt(design / (2 * snr * kappa)), snr_per_sample=snr, n_samples=n,
        t_ev_s=t_ev_s, seg_t_s=t_seg, seg_resid_rad=resid, seg_amp=np.abs(sums) / counts,
        sums=sums, counts=counts, w0_rad_per_s=float(w0), kappa=kappa, seg_index=index,
        span_samples=int(span_samples), fit_degree=fit_degree,
        curvature_rad_per_s2=float(a2),
        line_sigma_rad=math.sqrt(line_design / (2 * snr * kappa)),
        nco_mean_phase_rad=nco_mean,
        curvature_bias_scale_rad=bias,
    )


def choose_fit_degree(bias_rad: float, line_design: float, quad_design: float,
                      weight: float) -> int:
    """The fit of smaller expected squared error of the phase at the epoch.

    Parameters
    ----------
    bias_rad : float
        The line's bias scale for the curvature the declared a-priori errors allow
        (:attr:`TonePhase.curvature_bias_scale_rad`).
    line_design, quad_design : float
        The two fits' variance factors of the intercept (:func:`line_fit`,
        :func:`quadratic_fit`).
    weight : float
        ``2 SNR kappa``: the variance of the intercept is ``design / weight``.

    Returns
    -------
    int
        2 where ``bias^2 > (quad_design - line_design) / weight`` (the line's squared bias
        exceeds the quadratic's extra variance), else 1.

    Notes
    -----
    For a uniform span centred on the epoch the quadratic's variance is 9/4 of the line's,
    so the quadratic is chosen where the bias scale exceeds ``sqrt(5) / 2 = 1.12`` of the
    line's sigma.  An exact prior (declared sigmas 0) always gets the line.

    Examples
    --------
    >>> choose_fit_degree(0.0, 1.0, 2.25, 1.0), choose_fit_degree(1.2, 1.0, 2.25, 1.0)
    (1, 2)
    """
    return 2 if bias_rad * bias_rad > (quad_design - line_design) / weight else 1


def nco_mean_phase_rad(nco) -> float:
    """Mean phase of the LO a receiver applied, less the NCO phase ``psi`` it logged.

    Parameters
    ----------
    nco : IntegerNcoModel or NcoModel
        The recording's NCO model (:attr:`~rings_payload.recording.reader.Recording.nco`).

    Returns
    -------
    float
        rad: ``-pi / 2^P`` for the firmware's integer NCO (``P`` = ``lut_addr_bits``); 0
        for a float NCO (the fast receiver, a foreign recording), which applies ``psi``
        itself.

    Notes
    -----
    The table is addressed by ``acc >> (W - P)`` (:mod:`firmware_model.nco`): the LO's
    phase is ``floor(acc / 2^(W - P)) / 2^P`` cycles, below ``acc / 2^W`` by the discarded
    bits, ``e = (acc mod 2^(W - P)) / 2^W`` in ``[0, 2^-P)``.  The FTW follows the
    Doppler, so those bits sweep their range evenly: ``e`` is uniform, the channel's
    output carries ``mean exp(2 pi j e) = sinc(2^-P) exp(j pi / 2^P)`` (the filters
    average it), a phase of exactly ``+pi / 2^P`` over ``psi``.  (A schedule whose every
    FTW were a multiple of ``2^(W - P)`` would hold ``e`` at ``acc0``'s discarded bits
    instead; a Doppler-tracking one never is.)

    Examples
    --------
    >>> from rings_payload.recording.nco import NcoModel
    >>> nco_mean_phase_rad(NcoModel(0.0, 1.0, np.zeros(1), np.zeros(1), np.zeros(1)))
    0.0
    """
    if isinstance(nco, IntegerNcoModel):
        return -math.pi / 2.0 ** nco.schedule.config.lut_addr_bits
    return 0.0


def apriori_curvature_rad_per_s2(rec: Recording) -> float:
    """The residual phase's curvature the recording's declared a-priori errors allow.

    Parameters
    ----------
    rec : Recording
        One station's recording of one tone (``rings:ephemeris`` and
        ``rings:target_apriori`` with their sigmas).

    Returns
    -------
    float
        rad/s^2, the scale of ``a2`` in ``a0 + a1 tt + a2 tt^2``: ``pi f (|A| sigma_dir + 2
        omega^2 sigma_od) / c`` with ``|A| = GM / r^2`` and ``omega^2 = GM / r^3`` at the
        station's mean geocentric radius ``r`` in its table, ``sigma_dir`` the target's
        ``direction_sigma_rad`` and ``sigma_od`` the orbit's ``sigma_m``; 0 when either
        table is absent.

    Notes
    -----
    A residual delay ``e(t)`` gives the phase ``-2 pi f e(t)``, so ``a2 = -pi f e''``.
    A prior whose direction is off by ``delta`` (``|delta| = sigma_dir``: the emulator
    draws an exact angle) moves the light time by ``-X(t) . delta / c``, whose second
    derivative is ``-A . delta / c``, at most ``|A| sigma_dir / c`` (the velocity's share,
    ``|V|^2 delta / (c rho)``, is 1e-6 of it at 1e11 m).  An orbit error ``dX`` moves it by
    ``n . dX / c``; ``dX'' = G dX`` with the gravity gradient ``G`` of eigenvalues ``2
    omega^2`` (radial) and ``-omega^2``, so ``|dX''| <= 2 omega^2 |dX|``, ``|dX| ~
    sigma_od`` (a 1-sigma scale, not a bound).  The default scenario: 3.8e-6 rad/s^2 of
    the direction (measured a2: 1.8e-6 at each station), 1.8e-6 of the 0.5 m orbits.
    """
    g = rec.glob
    eph, ta = g.get("rings:ephemeris"), g.get("rings:target_apriori")
    if not eph or not ta:
        return 0.0
    r = float(np.mean(np.linalg.norm(np.asarray(eph["pos_m"], dtype=float), axis=1)))
    acc = GM_EARTH_M3_PER_S2 / r**2
    e2 = (acc * float(ta.get("direction_sigma_rad", 0.0))
          + 2.0 * acc / r * float(eph.get("sigma_m", 0.0))) / C_M_PER_S
    return math.pi * rec.sky_freq_hz * e2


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


def quadratic_fit(tt, ph, w):
    """Weighted least-squares quadratic ``ph ~ a0 + a1 tt + a2 tt^2``.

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
    a0, a1, a2 : float
        Intercept (the phase at ``tt = 0``), slope there (rad/s) and curvature (rad/s^2).
    residuals : ndarray
        ``ph - (a0 + a1 tt + a2 tt^2)``.
    design : float
        ``[(X' W X)^-1]_00`` (``X = [1, tt, tt^2]``): the variance of ``a0`` in units of the
        per-sample phase variance, as :func:`line_fit`'s.  For a uniform span centred on
        ``tt = 0`` it is ``9 / (4 W)``, 9/4 of the line's ``1 / W``.

    Notes
    -----
    Solved in ``u = tt / s``, ``s = max |tt|`` (the normal matrix of ``1, u, u^2`` is well
    conditioned), then scaled back.

    Examples
    --------
    >>> tt = np.linspace(-1.0, 1.0, 101)
    >>> a0, a1, a2, _, d = quadratic_fit(tt, 0.5 + 0.1 * tt - 0.3 * tt**2, np.ones(101))
    >>> [round(float(v), 12) for v in (a0, a1, a2)]
    [0.5, 0.1, -0.3]
    """
    s = float(np.max(np.abs(tt))) or 1.0
    u = tt / s
    X = np.column_stack([np.ones_like(u), u, u * u])
    M = X.T @ (w[:, None] * X)
    b = np.linalg.solve(M, X.T @ (w * ph))
    a0, a1, a2 = float(b[0]), float(b[1]) / s, float(b[2]) / s**2
    design = float(np.linalg.solve(M, np.array([1.0, 0.0, 0.0]))[0])
    return a0, a1, a2, ph - X @ b, design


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
    tt, ph, w = relative_segments(tk, tr)
    if tt.size < MIN_SEGMENTS:
        raise RecordingError(f"tone channels share only {tt.size} segments of valid data; "
                             f"accepted: at least {MIN_SEGMENTS}")
    a0, _, _, design = line_fit(tt, ph, w)
    var = design * (1 / (2 * tk.snr_per_sample * tk.kappa)
                    + 1 / (2 * tr.snr_per_sample * tr.kappa))
    return float(np.angle(np.exp(1j * a0))), math.sqrt(var)


def relative_segments(tk: TonePhase, tr: TonePhase):
    """The segments :func:`relative_phase` fits: tone ``k`` relative to tone ``r``.

    Parameters
    ----------
    tk, tr : TonePhase
        The two tones' estimates at the same station and epoch.

    Returns
    -------
    tt : ndarray
        Over the segments both channels hold (their ``seg_index``), the mean of the two
        segment times less the epoch, s.
    ph : ndarray
        The unwrapped phase of ``S_k conj(S_r)`` plus ``(w0_k - w0_r) tt`` (the two
        first-pass rates undone), rad.
    w : ndarray
        The weights, the smaller of the two counts.
    """
    # segments both channels hold (each channel may have lost different frames)
    _, ik, ir = np.intersect1d(tk.seg_index, tr.seg_index, return_indices=True)
    tt = 0.5 * (tk.seg_t_s[ik] + tr.seg_t_s[ir]) - tk.t_ev_s
    ph = np.unwrap(np.angle(tk.sums[ik] * np.conj(tr.sums[ir]))) + (
        tk.w0_rad_per_s - tr.w0_rad_per_s) * tt
    return tt, ph, np.minimum(tk.counts[ik], tr.counts[ir])
