"""``rings correlate``: a recording set in, a differential delay and the angle out.

Steps: open and check the recordings (two stations, the same tones) -> the ground's a-priori
model -> evaluation epochs ``t1`` (station 1) and ``t2'`` (station 2, the same a-priori
wavefront; the differential delay is up to ~0.28 s) chosen symmetric about the recordings'
centre -> per station and tone the residual phase at its epoch -> differential phases
``D_k`` -> ambiguity ladder -> group delay -> near-field angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rings_payload.clocks.gnss import (
    ClockEstimate,
)
from rings_payload.correlator.ambiguity import DelaySolution, solve_group_delay
from rings_payload.correlator.apriori import GroundModel
from rings_payload.correlator.clockfit import (
    capped_window,
    clock_window_for,
    predicted_clock_sigma_s,
    station_clock,
)
from rings_payload.correlator.tonephase import estimate_tone_phase, relative_phase
from rings_payload.errors import RecordingError
from rings_payload.geometry.angle import solve_theta, theta_plane_wave
from rings_payload.recording.archive import extract_archive
from rings_payload.recording.collection import read_collection
from rings_payload.recording.indexmap import sample_times
from rings_payload.recording.reader import Recording, open_recording


def wrap(x):
    """Phases wrapped to [-pi, pi): ``(x + pi) mod 2 pi - pi``.

    Parameters
    ----------
    x : float or array_like
        Phases, rad.

    Returns
    -------
    ndarray
        Same shape (a 0-d array for a scalar).

    Examples
    --------
    >>> float(wrap(3 * np.pi / 2))
    -1.5707963267948966
    """
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


@dataclass
class RecordingSet:
    """The recordings of one session that form a baseline (:func:`gather`).

    Attributes
    ----------
    station_ids : list of str
        The two stations, ordered by ``rings:station_index`` (station 1, the reference,
        first).
    tone_names : list of str
        The tones both stations recorded, in ``rings:tone_index`` order of station 1
        (index 0: the ladder's reference tone).
    freqs_hz : list of float
        Their sky frequencies (``rings:sky_freq_hz``), in the same order.
    recs : dict
        ``(station_index, tone_index) -> Recording``, indices into the lists above.
    unpaired : list of dict
        Channels only one station recorded, left out: ``station``, ``sky_freq_hz``,
        ``recording``.
    """

    station_ids: list[str]
    tone_names: list[str]
    freqs_hz: list[float]
    recs: dict  # (station_index, tone_index) -> Recording
    unpaired: list = field(default_factory=list)  # channels only one station recorded


def masked_spans(rec: Recording) -> list[list[float]]:
    """Station-time spans the payload lost, which the correlator masks.

    Parameters
    ----------
    rec : Recording
        The recording.

    Returns
    -------
    list of list of float
        ``[t_first_missing, t_next_present)`` per gap in ``core:global_index`` between
        consecutive runs, s of station time; a leading span ``[start_s, start_s + g0 /
        f_s)`` where the first run starts at ``g0 > 0``.  Losses after the last sample
        are not listed (the file does not say how many samples there would have been).
    """
    fs = rec.sample_rate_hz
    segs = rec.segments()
    if not segs:
        return []
    t0 = rec.start_s
    out = [[t0, t0 + segs[0][1] / fs]] if segs[0][1] > 0 else []
    for (_, g0, n0), (_, g1, _) in zip(segs, segs[1:], strict=False):
        if g1 > g0 + n0:
            out.append([t0 + (g0 + n0) / fs, t0 + g1 / fs])
    return out


def gather(inputs: list[str | Path], carriers_only: bool = False,
           verify_hash: bool = True) -> RecordingSet:
    """Open recordings and check they form one baseline of one session.

    Parameters
    ----------
    inputs : list of str or Path
        ``.sigmf-collection`` files, ``.sigmf`` archives (extracted to a temporary folder)
        and/or ``.sigmf-meta`` files.
    carriers_only : bool
        Leave out noise-source channels (``rings:signal.kind = "noise"``), which have no
        tone phase (the tone correlator's choice; FX takes every channel).
    verify_hash : bool
        Check each data file's SHA-512 (False: left to the caller).

    Returns
    -------
    RecordingSet

    Raises
    ------
    RecordingError
        No recordings; a recording does not open; only noise channels remain with
        ``carriers_only``; the recordings come from different sessions
        (``rings:session``) or from other than exactly 2 stations; a station has two
        recordings of one sky frequency; fewer than 2 tones are recorded by both stations;
        the sample rates differ.

    Notes
    -----
    Recordings are matched across stations by ``rings:sky_freq_hz`` (exact equality).  A
    tone only one station recorded is left out and reported (``unpaired``).  Station order
    follows ``rings:station_index``, tone order station 1's ``rings:tone_index``.
    """
    metas: list[Path] = []
    for p in inputs:
        p = Path(p)
        if p.name.endswith(".sigmf-collection"):
            metas.extend(read_collection(p))
        elif p.name.endswith(".sigmf"):  # a SigMF archive
            metas.extend(extract_archive(p))
        else:
            metas.append(p)
    if not metas:
        raise RecordingError("no recordings given; pass a .sigmf-collection or .sigmf-meta files")
    recs = [open_recording(m, verify_hash) for m in metas]
    if carriers_only:
        noise = [r for r in recs if (r.glob.get("rings:signal") or {}).get("kind") == "noise"]
        recs = [r for r in recs if r not in noise]
        if noise and not recs:
            raise RecordingError(f"{noise[0].meta_path}: only noise-source channels; "
                                 "accepted for tone correlation: carrier tones (correlate "
                                 "a noise source with --mode fx)")
    sessions = {r.glob["rings:session"] for r in recs}
    if len(sessions) != 1:
        raise RecordingError(f"recordings from different sessions: {sorted(sessions)}; "
                             "give the recordings of one session")
    by_station: dict[str, dict[float, Recording]] = {}
    for r in recs:
        sid = r.station_id
        f = r.sky_freq_hz
        if f in by_station.setdefault(sid, {}):
            raise RecordingError(f"{r.meta_path}: station {sid} has two recordings of "
                                 f"{f:.3f} Hz ({by_station[sid][f].meta_path.name})")
        by_station[sid][f] = r
    if len(by_station) != 2:
        raise RecordingError(f"stations {sorted(by_station)}: a baseline needs exactly 2 "
                             "stations with recordings")
    ids = sorted(by_station, key=lambda s: next(iter(by_station[s].values()))
                 .glob["rings:station_index"])
    f0, f1 = set(by_station[ids[0]]), set(by_station[ids[1]])
    only = {ids[0]: sorted(f0 - f1), ids[1]: sorted(f1 - f0)}
    common = f0 & f1
    if f0 != f1 and len(common) < 2:
        raise RecordingError(
            f"tones do not match: {ids[0]} alone has {[f'{x:.3f}' for x in only[ids[0]]]} Hz, "
            f"{ids[1]} alone has {[f'{x:.3f}' for x in only[ids[1]]]} Hz, leaving "
            f"{len(common)} tone(s) both recorded; accepted: at least 2 tones recorded by both "
            "stations")
    if len(common) < 2:
        raise RecordingError(f"only {len(f0)} tone per station; a group delay needs >= 2 tones")
    # a channel one station lacks (not delivered, lost) is left out, and reported
    unpaired = [{"station": sid, "sky_freq_hz": f,
                 "recording": str(by_station[sid][f].meta_path.name)}
                for sid, fs_ in only.items() for f in fs_]
    freqs = sorted(common, key=lambda f: by_station[ids[0]][f].glob["rings:tone_index"])
    rates = {r.sample_rate_hz for r in recs}
    if len(rates) != 1:
        raise RecordingError(f"sample rates differ between recordings: {sorted(rates)} Hz")
    out = {}
    for j, sid in enumerate(ids):
        for k, f in enumerate(freqs):
            out[(j, k)] = by_station[sid][f]
    names = [out[(0, k)].glob["rings:tone_name"] for k in range(len(freqs))]
    return RecordingSet(ids, names, freqs, out, unpaired)


@dataclass
class CorrelationResult:
    """The tone correlation of one session (:func:`correlate`).

    Attributes
    ----------
    rs : RecordingSet
        The recordings used.
    t1_s, t2_s : float
        The epochs: station 1's and station 2's (true) reception times of one a-priori
        wavefront, symmetric about the centre of the recordings' overlap.
    apriori_delay_s : float
        ``t1_s - t2_s``, the a-priori differential delay.
    apriori_sigma_s : float
        Its 1-sigma (:meth:`.apriori.GroundModel.apriori_delay_sigma_s`, at least 1e-15).
    g : float
        ``1 - d dtau_2 / dt`` at ``t2_s`` (:mod:`.ambiguity`).
    phases : dict
        ``(station_index, tone_index) -> TonePhase``, station 1's at ``t1_s``, station 2's
        at ``t2_s``.
    diff_phase_rad : ndarray
        Per tone, ``D_k = wrap(phase_1 - phase_2)`` (station 1 minus station 2).
    diff_sigma_rad : ndarray
        Their formal 1-sigma, ``sqrt(sigma_1^2 + sigma_2^2)``.
    solution : DelaySolution
        The group delay ``t1 - t2`` (and the phase delay where resolved).
    theta_rad, theta_sigma_rad : float
        The near-field angle between the baseline and the target
        (:func:`~rings_payload.geometry.angle.solve_theta` at ``t1_s``) and its sigma from
        the group delay's sigma alone (``|d theta / d delay| sigma_s``; the clock term is
        not in it).
    theta_plane_wave_rad : float
        The paper's plane-wave inversion ``arccos(c delay / B)``, for comparison.
    baseline_m : float
        ``B = |X_2(t2) - X_1(t1)|`` of the angle solution's wavefront (the ground's
        ephemerides), m.
    clocks : list of ClockEstimate
        The ground's clock estimates, per station.
    clock_windows_s : list of float
        The windows they were fitted over.
    clock_sigma_s : float
        Predicted differential residual clock error, s (not in ``solution.sigma_s``).
    """

    rs: RecordingSet
    t1_s: float
    t2_s: float
    apriori_delay_s: float
    apriori_sigma_s: float
    g: float
    phases: dict  # (j, k) -> TonePhase
    diff_phase_rad: np.ndarray
    diff_sigma_rad: np.ndarray
    solution: DelaySolution
    theta_rad: float
    theta_sigma_rad: float
    theta_plane_wave_rad: float
    baseline_m: float
    clocks: list[ClockEstimate]
    clock_windows_s: list[float]
    clock_sigma_s: float  # predicted differential residual clock error (not in delay_sigma_s)

    def summary(self, truth=None) -> dict:
        """The result as the JSON summary (and ``result.h5``) carries it.

        Parameters
        ----------
        truth : Truth, optional
            The emulator's ``truth.h5`` (:class:`rings_payload.emulator.truth.Truth`), read
            only to report errors: adds ``delay_true_s``, ``delay_error_s``,
            ``theta_true_rad``, ``theta_error_rad`` (and ``phase_delay_error_s``),
            ``clock_residual_s`` per station with ``clock_differential_residual_s``, and
            per tone ``diff_phase_error_rad`` and ``crlb_rad``.

        Returns
        -------
        dict
            The delay and angle with their sigmas, the ladder, the clock estimates, per
            tone the differential phases, SNRs (dB, ``snr_per_sample``) and residual rates
            (Hz), and the data loss per channel.

        Notes
        -----
        ``delay_sigma_total_s = hypot(delay_sigma_s, clock_sigma_s)``.
        ``tone_phase_sigma_rad`` is the reference tone's ``diff_sigma_rad``.
        ``tone_phase_crlb_rad`` is ``sqrt(sum_j 1 / (2 N_j SNR_j kappa_j))`` over the two
        stations' reference-tone estimates; with ``truth`` it is replaced by the CRLB from
        the true link budget (:meth:`~rings_payload.emulator.truth.Truth.crlb_phase_rad`).
        ``clock_residual_s`` is the intercept at ``t_ev`` of the least-squares line through
        ``x - x_hat`` over the reference tone's segment times (what the phase fit sees).
        ``diff_phase_error_rad`` is ``wrap(D_k - 2 pi f_k g (apriori_delay_s - delay_true))``.
        """
        s = self.solution
        d = {
            "session": self.rs.recs[(0, 0)].glob["rings:session"],
            "stations": self.rs.station_ids,
            "tones_hz": self.rs.freqs_hz,
            "t1_s": self.t1_s, "t2_s": self.t2_s,
            "apriori_delay_s": self.apriori_delay_s,
            "delay_s": s.delay_s, "delay_sigma_s": s.sigma_s,
            "phase_delay_s": s.phase_delay_s, "phase_delay_sigma_s": s.phase_delay_sigma_s,
            "theta_rad": self.theta_rad, "theta_sigma_rad": self.theta_sigma_rad,
            "theta_deg": math.degrees(self.theta_rad),
            "theta_plane_wave_rad": self.theta_plane_wave_rad,
            "baseline_m": self.baseline_m,
            "ambiguity_ladder": [vars(st) for st in s.stages],
            "ambiguity_safe": s.all_safe,
            "tone_phase_sigma_rad": float(self.diff_sigma_rad[0]),
            "tone_phase_crlb_rad": None,
            "clock_sigma_s": self.clock_sigma_s,
            "delay_sigma_total_s": math.hypot(s.sigma_s, self.clock_sigma_s),
            "clock_estimate": [
                {"station": sid, "x_hat_s": float(c(t)), "rate": float(c.coef[1])
                 if c.coef.size > 1 else 0.0, "comparisons": c.n_used, "window_s": w,
                 "sigma_offset_s": c.sigma_offset_s,
                 "jump": ({"kind": c.jump_kind, "t_s": c.jump_t_s, "size": c.jump_size}
                          if c.jump_kind else None)}
                for sid, c, t, w in zip(self.rs.station_ids, self.clocks, (self.t1_s, self.t2_s),
                                        self.clock_windows_s, strict=True)],
            "tones": [],
            "unpaired_channels": self.rs.unpaired,
            "data_loss": [
                {"station": self.rs.station_ids[j], "tone": self.rs.tone_names[k],
                 "valid_fraction": p.valid_fraction,
                 "masked_s": masked_spans(self.rs.recs[(j, k)]),
                 "adc_clipped_components": self.rs.recs[(j, k)].glob["rings:receiver"].get(
                     "counters", {}).get("adc_clipped_components")}
                for (j, k), p in sorted(self.phases.items())],
        }
        n_ref = [self.phases[(j, 0)].n_samples for j in range(2)]
        snr_ref = [self.phases[(j, 0)].snr_per_sample * self.phases[(j, 0)].kappa
                   for j in range(2)]  # the white-equivalent SNR that sets the phase noise
        d["tone_phase_crlb_rad"] = math.sqrt(sum(1 / (2 * n * q) for n, q in zip(n_ref, snr_ref,
                                                                                 strict=True)))
        for k, name in enumerate(self.rs.tone_names):
            p1, p2 = self.phases[(0, k)], self.phases[(1, k)]
            d["tones"].append({
                "name": name, "freq_hz": self.rs.freqs_hz[k],
                "diff_phase_rad": float(self.diff_phase_rad[k]),
                "diff_phase_sigma_rad": float(self.diff_sigma_rad[k]),
                "snr_per_sample_db": [10 * math.log10(p.snr_per_sample) for p in (p1, p2)],
                "residual_rate_hz": [p.rate_rad_per_s / (2 * np.pi) for p in (p1, p2)],
                "n_samples": [p1.n_samples, p2.n_samples],
            })
        if truth is not None:
            dt = truth.delay_at(self.t1_s)
            th = truth.theta_at(self.t1_s)
            d.update({
                "delay_true_s": dt, "delay_error_s": s.delay_s - dt,
                "theta_true_rad": th, "theta_error_rad": self.theta_rad - th,
            })
            if s.phase_delay_s is not None:
                d["phase_delay_error_s"] = s.phase_delay_s - dt
            # the clock residual x - x_hat as the phase fit sees it: its least-squares line
            # over the session's segments, at the evaluation epoch
            res = []
            for j, (sid, c) in enumerate(zip(self.rs.station_ids, self.clocks, strict=True)):
                p = self.phases[(j, 0)]
                eps = truth.clock_x_s(sid, p.seg_t_s) - c(p.seg_t_s)
                a1, a0 = np.polyfit(p.seg_t_s - p.t_ev_s, eps, 1)
                res.append(float(a0))
            d["clock_residual_s"] = res
            d["clock_differential_residual_s"] = res[0] - res[1]
            ids = self.rs.station_ids
            d["tone_phase_crlb_rad"] = truth.crlb_phase_rad(
                ids, self.rs.tone_names[0], min(n_ref))
            for k, t in enumerate(d["tones"]):
                true_d = 2 * np.pi * self.rs.freqs_hz[k] * self.g * (self.apriori_delay_s - dt)
                t["diff_phase_error_rad"] = float(wrap(self.diff_phase_rad[k] - true_d))
                t["crlb_rad"] = truth.crlb_phase_rad(ids, t["name"], min(t["n_samples"]))
        return d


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
          verify_hash: bool = True) -> Setup:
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
    gm = GroundModel([r0.glob, r1.glob], min(s[0] for s in spans) - 2.0,
                     max(s[1] for s in spans) + 2.0)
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
              progress=None) -> CorrelationResult:
    """Tone phases at the epochs about ``centre``, the ladder, the group delay, the angle
    (``sample_spans``: per station, the file samples to use)."""
    rs, gm = su.rs, su.gm
    t1, t2 = _epochs(gm, centre)
    for (t0, t_end), t in zip(su.spans_s, (t1, t2), strict=True):
        if not t0 <= t <= t_end:
            raise RecordingError(f"the recordings do not overlap in wavefront time "
                                 f"(epoch {t:.6f} s outside [{t0:.3f}, {t_end:.3f}] s)")
    apriori = t1 - t2
    g = 1.0 - gm.delay_rate(1, t2)
    phases = {}
    for (j, k), rec in rs.recs.items():
        phases[(j, k)] = estimate_tone_phase(rec, gm.delay[j], t1 if j == 0 else t2, seg_s,
                                             su.clocks[j],
                                             sample_spans[j] if sample_spans else None,
                                             progress)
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
    ref_var = sum(phases[(j, 0)].sigma_rad ** 2 for j in range(2))
    tone_var = {k: sum(phases[(j, k)].sigma_rad ** 2 for j in range(2)) for k in others}
    cov = np.array([[tone_var[k] * (k == m) + ref_var for m in others] for k in others])
    sol = solve_group_delay(rs.freqs_hz, dd, cov, apriori, sig_ap, g, 0, dphi[0], dvar[0])
    ang = solve_theta(gm.eph[0], gm.eph[1], gm.prior, t1, sol.delay_s)
    return CorrelationResult(
        rs=rs, t1_s=t1, t2_s=t2, apriori_delay_s=apriori, apriori_sigma_s=sig_ap, g=g,
        phases=phases, diff_phase_rad=dphi, diff_sigma_rad=np.sqrt(dvar), solution=sol,
        theta_rad=ang.theta_rad, theta_sigma_rad=abs(ang.dtheta_ddelay_rad_per_s) * sol.sigma_s,
        theta_plane_wave_rad=theta_plane_wave(sol.delay_s, ang.baseline_m),
        baseline_m=ang.baseline_m, clocks=su.clocks, clock_windows_s=su.windows_s,
        clock_sigma_s=su.clock_sigma_s,
    )


def correlate(inputs: list[str | Path], seg_s: float = 0.1,
              clock_window_s: float | None = None, clock_order: int = 1,
              progress=None) -> CorrelationResult:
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

    Returns
    -------
    CorrelationResult

    Raises
    ------
    RecordingError
        The recordings do not form a baseline (:func:`gather`), do not overlap in
        wavefront time, or hold too little valid data.

    Notes
    -----
    The epochs ``t1`` (station 1) and ``t2'`` (station 2, the same a-priori wavefront)
    satisfy ``t1 - t2' = tau_apriori`` and ``t1 + t2' = 2 centre``, the centre of the
    recordings' overlap.  Per station and tone the residual phase is estimated at its
    epoch; per tone ``D_k = wrap(phase_1,k - phase_2,k)``, and the ladder uses the phases
    relative to tone 0 formed at each station before differencing,
    ``dd_k = wrap(rel_1,k - rel_2,k)``, with covariance ``var_k delta_km + var_0``
    (``var_k`` the sum of the two stations' ``sigma_rad^2`` of tone ``k``; the relative
    phases' own sigmas are not used).  The group delay
    (:func:`~rings_payload.correlator.ambiguity.solve_group_delay`) is ``t1 - t2`` at the
    epoch ``t1``: positive when station 1 receives the wavefront after station 2.
    """
    su = setup(inputs, clock_window_s, clock_order, carriers_only=True)
    centre = 0.5 * (max(s[0] for s in su.spans_s) + min(s[1] for s in su.spans_s))
    return _estimate(su, centre, seg_s, progress=progress)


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
