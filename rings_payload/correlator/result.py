"""The tone correlator's result: the delay solution, per-tone phases and the angle, with the
summary ``rings correlate`` prints and writes (and, given the truth, its errors).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rings_payload.clocks.gnss import (
    ClockEstimate,
)
from rings_payload.correlator.ambiguity import DelaySolution
from rings_payload.correlator.dispersive import truth_dtec_tecu
from rings_payload.correlator.inputs import RecordingSet, masked_spans


def wrap(x):
    """Phases wrapped to [-pi, pi): ``(x + pi) mod 2 pi - pi``.

    Parameters
    ----------
    x : float or array_like
        Phases, rad.

    Returns
    -------
    ndarray
        Same shape (a 0-d array for a scalar).  A phase already in [-pi, pi) is returned as
        it is; within one turn of it (a difference of two wrapped phases) ``x -/+ 2 pi``,
        one rounding, moved by one more turn where that left it just outside; beyond, the
        formula above (``%`` is exact there, the product ``2 pi n`` would not be).

    Examples
    --------
    >>> float(wrap(3 * np.pi / 2))
    -1.5707963267948966
    >>> float(wrap(0.1)) == 0.1
    True
    """
    x = np.asarray(x, dtype=float)
    y = np.where(x >= np.pi, x - 2 * np.pi, x + 2 * np.pi)
    y = np.where(y >= np.pi, y - 2 * np.pi, np.where(y < -np.pi, y + 2 * np.pi, y))
    far = (x + np.pi) % (2 * np.pi) - np.pi
    return np.where((x >= -np.pi) & (x < np.pi), x, np.where(np.abs(x) < 3 * np.pi, y, far))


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
            per tone ``diff_phase_error_rad`` and ``crlb_rad``, and the dispersive term's
            ``dtec_true_tecu`` (its ``/media``), ``dtec_error_tecu``,
            ``dispersive_bias_true_s``, ``delay_group_error_s`` and
            ``delay_nondispersive_error_s``.  It must be the truth of
            these recordings (``truth.check_recordings``: a ``RecordingError`` otherwise).

        Returns
        -------
        dict
            The delay and angle with their sigmas, the ladder, the clock estimates, per
            tone the differential phases, each station's absolute residual phase
            (``phase_rad``, at its epoch, the NCO table's mean phase removed:
            :attr:`~rings_payload.correlator.tonephase.TonePhase.phase_rad`) and its sigma,
            the fit each used (``phase_fit``, ``line`` or ``quadratic``), the line's
            curvature-bias scale and the NCO table's mean phase removed,
            SNRs (dB, ``snr_per_sample``) and residual rates (Hz), and the data loss per
            channel; ``epoch_utc`` (``rings:time``) is the UTC instant that ``t1_s``,
            ``t2_s`` and every other time counts from; the dispersive term
            (:meth:`_dispersive_fields`).

        Notes
        -----
        ``delay_sigma_total_s = hypot(delay_sigma_s, clock_sigma_s)``.
        ``tone_phase_sigma_rad`` is the reference tone's ``diff_sigma_rad``.
        ``tone_phase_crlb_rad`` is ``sqrt(sum_j 1 / (2 N_j SNR_j kappa_j))`` over the two
        stations' reference-tone estimates; with ``truth`` it is replaced by the CRLB from
        the true link budget (:meth:`~rings_payload.emulator.truth.Truth.crlb_phase_rad`).
        Both, and each tone's ``crlb_rad``, are for the fit used: times the ratio of its
        sigma to the line's (1 for lines; 1.5 for a quadratic on a uniform span, the bound
        of a phase whose curvature is unknown).
        ``clock_residual_s`` is the intercept at ``t_ev`` of the least-squares line through
        ``x - x_hat`` over the reference tone's segment times (what the phase fit sees).
        ``diff_phase_error_rad`` is ``wrap(D_k - 2 pi f_k g (apriori_delay_s - delay_true))``.
        """
        s = self.solution
        if truth is not None:  # another session's truth would report nonsense errors
            truth.check_recordings(self.rs.recs.values())
        d = {
            "session": self.rs.recs[(0, 0)].glob["rings:session"],
            "epoch_utc": self.rs.recs[(0, 0)].epoch_utc,  # what every *_s counts from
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
            **self._dispersive_fields(truth),
        }
        n_ref = [self.phases[(j, 0)].n_samples for j in range(2)]
        snr_ref = [self.phases[(j, 0)].snr_per_sample * self.phases[(j, 0)].kappa
                   for j in range(2)]  # the white-equivalent SNR that sets the phase noise
        d["tone_phase_crlb_rad"] = math.sqrt(sum(1 / (2 * n * q) for n, q in zip(
            n_ref, snr_ref, strict=True))) * self._fit_factor(0)
        for k, name in enumerate(self.rs.tone_names):
            p1, p2 = self.phases[(0, k)], self.phases[(1, k)]
            d["tones"].append({
                "name": name, "freq_hz": self.rs.freqs_hz[k],
                "diff_phase_rad": float(self.diff_phase_rad[k]),
                "diff_phase_sigma_rad": float(self.diff_sigma_rad[k]),
                "phase_rad": [p.phase_rad for p in (p1, p2)],
                "phase_sigma_rad": [p.sigma_rad for p in (p1, p2)],
                "phase_fit": [("line", "quadratic")[p.fit_degree - 1] for p in (p1, p2)],
                "curvature_bias_scale_rad": [p.curvature_bias_scale_rad for p in (p1, p2)],
                "nco_table_phase_rad": [p.nco_mean_phase_rad for p in (p1, p2)],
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
                ids, self.rs.tone_names[0], min(n_ref)) * self._fit_factor(0)
            for k, t in enumerate(d["tones"]):
                true_d = 2 * np.pi * self.rs.freqs_hz[k] * self.g * (self.apriori_delay_s - dt)
                t["diff_phase_error_rad"] = float(wrap(self.diff_phase_rad[k] - true_d))
                t["crlb_rad"] = truth.crlb_phase_rad(ids, t["name"],
                                                     min(t["n_samples"])) * self._fit_factor(k)
        return d

    def _dispersive_fields(self, truth=None) -> dict:
        """The summary's dispersive term (:mod:`.dispersive`).

        ``dispersive_mode`` (asked), ``dispersive_term`` (``fitted``: ``delay_s`` is the
        two-term fit's; ``unmodelled``: the group delay, which carries
        ``dispersive_bias_per_tecu_s`` per TECU of differential TEC), ``dispersive_estimable``
        (three or more tones), ``delay_group_s`` / ``delay_group_sigma_s`` (the fit without
        the TEC term), ``delay_nondispersive_s`` / ``delay_nondispersive_sigma_s``,
        ``dtec_tecu`` / ``dtec_sigma_tecu`` (station 1 minus station 2; the sigma is the
        plan's, reported whatever the mode) and ``dtec_delay_correlation`` of the two-term
        fit (None where not estimable); with ``truth`` the errors against its delay and its
        differential TEC, and ``dispersive_bias_true_s``, the group delay's share of it.
        """
        s = self.solution
        fit = s.dispersive
        est = fit is not None and fit.estimable
        d = {
            "dispersive_mode": s.dispersive_mode,
            "dispersive_term": "fitted" if s.dispersive_fitted else "unmodelled",
            "dispersive_estimable": est,
            "dispersive_bias_per_tecu_s": fit.bias_per_tecu_s if fit is not None else None,
            "delay_group_s": s.group_delay_s, "delay_group_sigma_s": s.group_sigma_s,
            "delay_nondispersive_s": fit.delay_s if est else None,
            "delay_nondispersive_sigma_s": fit.delay_sigma_s if est else None,
            "dtec_tecu": fit.dtec_tecu if est else None,
            "dtec_sigma_tecu": fit.dtec_sigma_tecu if est else None,
            "dtec_delay_correlation": fit.correlation if est else None,
        }
        if truth is not None and fit is not None:
            dt = truth.delay_at(self.t1_s)
            tec = truth_dtec_tecu(truth.path, self.rs.station_ids, self.t1_s, self.t2_s)
            d.update({
                "dtec_true_tecu": tec, "dtec_error_tecu": fit.dtec_tecu - tec if est else None,
                "dispersive_bias_true_s": fit.bias_per_tecu_s * tec,
                "delay_group_error_s": (s.group_delay_s - dt
                                        if s.group_delay_s is not None else None),
                "delay_nondispersive_error_s": fit.delay_s - dt if est else None,
            })
        return d

    def _fit_factor(self, k: int) -> float:
        """Tone ``k``'s differential-phase sigma over what line fits would give: the
        CRLB's factor for the fit used (1 for lines; ~1.5 for quadratics, the bound of a
        phase whose curvature is unknown)."""
        p = [self.phases[(j, k)] for j in range(2)]
        line = sum(x.line_sigma_rad ** 2 for x in p)
        return math.sqrt(sum(x.sigma_rad ** 2 for x in p) / line) if line > 0 else 1.0
