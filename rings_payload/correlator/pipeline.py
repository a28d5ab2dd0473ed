"""``rings correlate``: a recording set in, a differential delay and the angle out.

Steps: open and check the recordings (two stations, the same tones) -> the ground's a-priori
model -> evaluation epochs ``t1`` (station 1) and ``t2'`` (station 2, the same a-priori
wavefront; the differential delay is up to ~0.28 s) chosen symmetric about the recordings'
centre -> per station and tone the residual phase at its epoch -> differential phases
``D_k`` -> ambiguity ladder -> group delay (and the two-term fit with a differential TEC,
reported where ``dispersive`` asks: :mod:`.dispersive`) -> near-field angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rings_payload.clocks.gnss import (
    ClockEstimate,
)
from rings_payload.correlator.ambiguity import solve_group_delay
from rings_payload.correlator.apriori import GroundModel
from rings_payload.correlator.clockfit import (
    capped_window,
    clock_window_for,
    predicted_clock_sigma_s,
    station_clock,
)
from rings_payload.correlator.dispersive import DISPERSIVE_MODES
from rings_payload.correlator.inputs import RecordingSet, gather
from rings_payload.correlator.result import CorrelationResult, wrap
from rings_payload.correlator.tonephase import estimate_tone_phase, relative_phase
from rings_payload.errors import RecordingError
from rings_payload.geometry.angle import solve_theta, theta_plane_wave
from rings_payload.recording.indexmap import sample_times


@dataclass
class Setup:
    """What both correlators start from (:func:`setup`).

    Attributes
    ----------
    rs : RecordingSet
        The recording set.
    gm : GroundModel
        The ground's a-priori model, built from the metadata over the recordings' span
        with 2 s to spare either side.
    spans_s : list of tuple of float
        Per station: station time of its reference-tone recording's first sample, and of
        its last sample plus one sample period.
    clocks : list of ClockEstimate
        Per station, the clock fitted to its 1PPS comparisons.
    windows_s : list of float
        The windows they were fitted over.
    clock_sigma_s : float
        Predicted differential residual clock error, ``hypot`` of the stations'
        (:func:`~rings_payload.correlator.clockfit.predicted_clock_sigma_s`).
    """

    rs: RecordingSet
    gm: GroundModel
    spans_s: list[tuple[float, float]]
    clocks: list[ClockEstimate]
    windows_s: list[float]
    clock_sigma_s: float


def setup(inputs, clock_window_s, clock_order, carriers_only: bool = False,
          verify_hash: bool = True, ground_model: str = "consensus") -> Setup:
    """Open and check the recordings, build the a-priori model and fit the clocks.

    Parameters
    ----------
    inputs : list of str or Path
        As for :func:`gather`.
    clock_window_s : float or None
        GNSS correction interval, s (None or 0: the declared clock's best window,
        :func:`~rings_payload.correlator.clockfit.clock_window_for`, capped at the
        comparisons recorded, :func:`~rings_payload.correlator.clockfit.capped_window`).
    clock_order : int
        Degree of each clock polynomial.
    carriers_only : bool
        Leave out noise-source channels (:func:`gather`).
    verify_hash : bool
        Check the data files' SHA-512.
    ground_model : str
        The a-priori delay model (:data:`~rings_payload.correlator.apriori.GROUND_MODELS`).

    Returns
    -------
    Setup

    Raises
    ------
    RecordingError
        As :func:`gather`; a reference-tone recording holds no samples; a clock fit fails
        (:func:`~rings_payload.correlator.clockfit.station_clock`).

    Notes
    -----
    The session is the overlap of the two stations' spans, its centre the midpoint of the
    overlap.  Each window is ``max(W, session)``: a window shorter than the overlap, even
    one given as ``clock_window_s``, is widened to it.  The clocks are fitted about the
    centre, from the reference tone's recording of each station.
    """
    rs = gather(inputs, carriers_only, verify_hash)
    r0, r1 = rs.recs[(0, 0)], rs.recs[(1, 0)]
    fs = r0.sample_rate_hz
    spans = []
    for r in (r0, r1):
        if r.n_samples == 0:
            raise RecordingError(f"{r.data_path}: no samples; accepted: a recording with data")
        t = sample_times(r, 0, 1)[0], sample_times(r, r.n_samples - 1, 1)[0]
        spans.append((float(t[0]), float(t[1]) + 1.0 / fs))
    for r in (r0, r1):
        for key in ("rings:ephemeris", "rings:target_apriori"):
            if key not in r.glob:
                raise RecordingError(
                    f"{r.meta_path}: {key} missing: the correlator needs the ground's orbit "
                    "and target knowledge (a rings receive --config recording has none; "
                    "rings import fills them from a stimulus)")
    gm = GroundModel([r0.glob, r1.glob], min(s[0] for s in spans) - 2.0,
                     max(s[1] for s in spans) + 2.0, ground_model)
    centre = 0.5 * (max(s[0] for s in spans) + min(s[1] for s in spans))
    session = min(s[1] for s in spans) - max(s[0] for s in spans)
    windows = [max(clock_window_s or capped_window(clock_window_for(rs.recs[(j, 0)], session),
                                             rs.recs[(j, 0)], centre), session)
               for j in range(2)]
    clocks = [station_clock(rs.recs[(j, 0)], centre, windows[j], clock_order) for j in range(2)]
    clock_sigma = math.hypot(*(predicted_clock_sigma_s(rs.recs[(j, 0)], windows[j], session)
                               for j in range(2)))
    return Setup(rs, gm, spans, clocks, windows, clock_sigma)


def _epochs(gm: GroundModel, centre: float) -> tuple[float, float]:
    """Symmetric epochs about ``centre``: t1 - t2' = a-priori delay, t1 + t2' = 2 centre."""
    t1 = centre
    for _ in range(3):
        t2 = gm.t2_of(t1)
        t1 = centre + 0.5 * (t1 - t2)
    return t1, gm.t2_of(t1)


def _estimate(su: Setup, centre: float, seg_s: float,
              sample_spans: list[tuple[int, int]] | None = None,
              progress=None, phase_fit: int | str = "auto",
              dispersive: str = "none") -> CorrelationResult:
    """Tone phases at the epochs about ``centre``, the ladder, the group delay, the angle
    (``sample_spans``: per station, the file samples to use; ``phase_fit``: the tone
    estimator's ``fit_degree``; ``dispersive``: as for :func:`correlate`)."""
    rs, gm = su.rs, su.gm
    t1, t2 = _epochs(gm, centre)
    for (t0, t_end), t in zip(su.spans_s, (t1, t2), strict=True):
        if not t0 <= t <= t_end:
            raise RecordingError(f"the recordings do not overlap in wavefront time "
                                 f"(epoch {t:.6f} s outside [{t0:.3f}, {t_end:.3f}] s)")
    apriori = gm.apriori_delay_s(t1, t2)  # t1 - t2 carries t2's rounding
    g = 1.0 - gm.delay_rate(1, t2)
    phases = {}
    for (j, k), rec in rs.recs.items():
        phases[(j, k)] = estimate_tone_phase(rec, gm.delay[j], t1 if j == 0 else t2, seg_s,
                                             su.clocks[j],
                                             sample_spans[j] if sample_spans else None,
                                             progress, phase_fit)
    nt = len(rs.freqs_hz)
    dphi = np.array([float(wrap(phases[(0, k)].phase_rad - phases[(1, k)].phase_rad))
                     for k in range(nt)])
    dvar = np.array([phases[(0, k)].sigma_rad ** 2 + phases[(1, k)].sigma_rad ** 2
                     for k in range(nt)])
    sig_ap = max(gm.apriori_delay_sigma_s(t1), 1e-15)
    # tone phases relative to the reference tone, per station, then differenced
    others = [k for k in range(nt) if k != 0]
    dd = np.zeros(nt)
    for k in others:
        r1, _ = relative_phase(phases[(0, k)], phases[(0, 0)])
        r2, _ = relative_phase(phases[(1, k)], phases[(1, 0)])
        dd[k] = float(wrap(r1 - r2))
    # the relative phases fit lines (the curvature is common to the tones): their noise
    ref_var = sum(phases[(j, 0)].line_sigma_rad ** 2 for j in range(2))
    tone_var = {k: sum(phases[(j, k)].line_sigma_rad ** 2 for j in range(2)) for k in others}
    cov = np.array([[tone_var[k] * (k == m) + ref_var for m in others] for k in others])
    sol = solve_group_delay(rs.freqs_hz, dd, cov, apriori, sig_ap, g, 0, dphi[0], dvar[0],
                            dispersive)
    # the angle is inverted on the Newtonian model: the relativistic part comes off first
    ang = solve_theta(gm.eph[0], gm.eph[1], gm.prior, t1,
                      sol.delay_s - gm.relativistic_correction_s(t1))
    return CorrelationResult(
        rs=rs, t1_s=t1, t2_s=t2, apriori_delay_s=apriori, apriori_sigma_s=sig_ap, g=g,
        phases=phases, diff_phase_rad=dphi, diff_sigma_rad=np.sqrt(dvar), solution=sol,
        theta_rad=ang.theta_rad, theta_sigma_rad=abs(ang.dtheta_ddelay_rad_per_s) * sol.sigma_s,
        theta_plane_wave_rad=theta_plane_wave(sol.delay_s, ang.baseline_m),
        baseline_m=ang.baseline_m, clocks=su.clocks, clock_windows_s=su.windows_s,
        clock_sigma_s=su.clock_sigma_s,
    )


#: ``phase_fit`` values: the tone estimator's fit of the segment phases
PHASE_FITS = {"auto": "auto", "line": 1, "quadratic": 2}


def correlate(inputs: list[str | Path], seg_s: float = 0.1,
              clock_window_s: float | None = None, clock_order: int = 1,
              progress=None, phase_fit: str = "auto",
              ground_model: str = "consensus", dispersive: str = "none") -> CorrelationResult:
    """Correlate one session in tone mode: differential delay and angle.

    Parameters
    ----------
    inputs : list of str or Path
        A ``.sigmf-collection``, ``.sigmf`` archives or ``.sigmf-meta`` files of one
        session (noise-source channels are left out).
    seg_s : float
        Segment length of the tone estimator, s
        (:func:`~rings_payload.correlator.tonephase.estimate_tone_phase`).
    clock_window_s : float, optional
        The GNSS correction interval (None: the one that minimises the predicted residual
        for the declared clock, :func:`~rings_payload.clocks.gnss.best_window_s`; see
        :func:`setup`).
    clock_order : int
        Degree of the clock polynomials.
    progress : callable, optional
        Told of the samples read (:func:`work_samples` of them in all).
    phase_fit : str
        ``"auto"`` (per channel the fit of smaller expected error for the curvature its
        declared a-priori errors allow), ``"line"`` or ``"quadratic"``
        (:func:`~rings_payload.correlator.tonephase.estimate_tone_phase`'s
        ``fit_degree``; the relative phases of the ladder always fit lines).
    ground_model : str
        The a-priori delay model (:data:`~rings_payload.correlator.apriori.GROUND_MODELS`).
    dispersive : str
        The dispersive term (:data:`~rings_payload.correlator.dispersive.DISPERSIVE_MODES`):
        ``none`` reports the group delay (the TEC term is unmodelled; the two-term fit is
        still computed and reported beside it), ``fit`` the non-dispersive delay of the fit
        with a differential-TEC term (three or more tones), ``auto`` that fit where the
        plan's TEC sigma is below 1 TECU
        (:data:`~rings_payload.correlator.dispersive.AUTO_MAX_TEC_SIGMA_TECU`).

    Returns
    -------
    CorrelationResult

    Raises
    ------
    RecordingError
        The recordings do not form a baseline (:func:`gather`), do not overlap in
        wavefront time, or hold too little valid data; ``dispersive = "fit"`` with
        fewer than three tones.
    ValueError
        ``phase_fit`` is not one of :data:`PHASE_FITS`, ``dispersive`` not one of
        :data:`~rings_payload.correlator.dispersive.DISPERSIVE_MODES`.

    Notes
    -----
    The epochs ``t1`` (station 1) and ``t2'`` (station 2, the same a-priori wavefront)
    satisfy ``t1 - t2' = tau_apriori`` and ``t1 + t2' = 2 centre``, the centre of the
    recordings' overlap; ``tau_apriori`` is
    :meth:`~rings_payload.correlator.apriori.GroundModel.apriori_delay_s`, exact for the
    float64 ``t2'``.  Per station and tone the residual phase is estimated at its
    epoch; per tone ``D_k = wrap(phase_1,k - phase_2,k)``, and the ladder uses the phases
    relative to tone 0 formed at each station before differencing,
    ``dd_k = wrap(rel_1,k - rel_2,k)``, with covariance ``var_k delta_km + var_0``
    (``var_k`` the sum of the two stations' ``line_sigma_rad^2`` of tone ``k``: the
    relative phases fit lines whatever ``phase_fit`` is; their own sigmas are not used).
    The group delay (:func:`~rings_payload.correlator.ambiguity.solve_group_delay`) is
    ``t1 - t2`` at the epoch ``t1``: positive when station 1 receives the wavefront after station 2.
    """
    if phase_fit not in PHASE_FITS:
        raise ValueError(f"phase_fit = {phase_fit!r}; accepted: {', '.join(PHASE_FITS)}")
    if dispersive not in DISPERSIVE_MODES:
        raise ValueError(f"dispersive = {dispersive!r}; accepted: {', '.join(DISPERSIVE_MODES)}")
    su = setup(inputs, clock_window_s, clock_order, carriers_only=True,
               ground_model=ground_model)
    if dispersive == "fit" and len(su.rs.freqs_hz) < 3:
        raise RecordingError(f"dispersive = 'fit': the recordings carry "
                             f"{len(su.rs.freqs_hz)} tones, which leave no freedom for the TEC "
                             "term; accepted: a plan of 3 or more tones, or none / auto")
    centre = 0.5 * (max(s[0] for s in su.spans_s) + min(s[1] for s in su.spans_s))
    return _estimate(su, centre, seg_s, progress=progress, phase_fit=PHASE_FITS[phase_fit],
                     dispersive=dispersive)


def work_samples(inputs: list[str | Path]) -> int:
    """The samples :func:`correlate` reads: two passes over every carrier channel.

    Parameters
    ----------
    inputs : list of str or Path
        As for :func:`correlate`.

    Returns
    -------
    int
        ``2 sum n_samples`` over the channels of :func:`gather` (carriers only).
    """
    rs = gather(inputs, carriers_only=True)
    return 2 * sum(r.n_samples for r in rs.recs.values())


def correlate_series(inputs: list[str | Path], slice_s: float, seg_s: float | None = None,
                     clock_window_s: float | None = None) -> list[CorrelationResult]:
    """Raw, unfiltered estimates on consecutive slices (the paper's theta-over-time figures).

    Parameters
    ----------
    inputs : list of str or Path
        As for :func:`correlate`.
    slice_s : float
        Slice length, s (at least 20 samples).
    seg_s : float, optional
        Segment length (default: ``min(0.1, slice_s / 10)``).
    clock_window_s : float, optional
        As for :func:`correlate` (the clock order is 1).

    Returns
    -------
    list of CorrelationResult
        One per slice of station 1 whose partner slice lies inside station 2's file.

    Raises
    ------
    RecordingError
        A slice holds fewer than 20 samples, or as :func:`correlate`.

    Notes
    -----
    Station 1's slices are file samples ``a .. a + n_slice - 1``, ``a = 0, n_slice, ...``,
    centred at ``t0_1 + (a + n_slice / 2) / f_s``; station 2's partner starts at file
    sample ``a + round((t2' - t1) f_s)`` for the epochs about that centre.  Both are
    reckoned from file indices, i.e. as if each file had no gap and the two recordings
    started at the same station time (as the emulator writes them without loss at the
    start); the epochs of each estimate are symmetric about the mean of the two slices'
    centres.
    """
    su = setup(inputs, clock_window_s, 1, carriers_only=True)
    fs = su.rs.recs[(0, 0)].sample_rate_hz
    n_slice = int(round(slice_s * fs))
    seg_s = seg_s or min(0.1, slice_s / 10)
    if n_slice < 20:
        raise RecordingError(f"slice of {slice_s:g} s holds {n_slice} samples; accepted: >= 20")
    t0 = [s[0] for s in su.spans_s]
    n = [su.rs.recs[(j, 0)].n_samples for j in range(2)]
    out = []
    for a in range(0, n[0] - n_slice + 1, n_slice):
        centre = t0[0] + (a + 0.5 * n_slice) / fs
        t1, t2 = _epochs(su.gm, centre)
        shift = int(round((t2 - t1) * fs))
        b = a + shift
        if b < 0 or b + n_slice > n[1]:
            continue
        mid = 0.5 * ((t0[0] + (a + 0.5 * n_slice) / fs) + (t0[1] + (b + 0.5 * n_slice) / fs))
        out.append(_estimate(su, mid, seg_s, [(a, a + n_slice), (b, b + n_slice)]))
    return out
