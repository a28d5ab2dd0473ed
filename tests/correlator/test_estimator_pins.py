"""Each estimator pinned to its theory at the 1 % level, deterministically (issue 18 sec. 4).

The Monte Carlo tests (``test_montecarlo.py``, ``test_payload.py``) compare scatters with
99 % chi-square intervals over tens to hundreds of sessions: several per cent wide, wider
than a dropped 3 % correction.  Here one session each, with fixed seeds, and checks whose
spread is known in closed form:

* the per-sample SNR the tone estimator measures, against the truth's link budget times the
  ADC's correlation efficiency (and the receiver's ``noise_variance_ratio``), over
  ``4 x 80 000`` samples: its statistical spread is ``~0.2 %``;
* the formal phase sigma against the CRLB at the *true* SNR: the formal sigma is computed
  from the measured SNR, so its spread is half the SNR's;
* the phase noise itself against the white-equivalent noise level the kappa correction
  assumes (segment phases of 4 samples, 80 000 of them: a Monte Carlo within one session),
  and the SNR estimator's derived bias at such short segments;
* the reported group-delay sigma, clock term, ladder margins, stage sigmas, residual rate
  and angle sigma against their formulas applied to the other reported numbers (float64
  rounding only), and the ladder's threshold and cycle choice on synthetic phases.

The firmware session runs the bit-exact chain at its default 128 kHz ADC rate with an
8 kHz channel (CIC ratio 8 instead of 64): the same ADC, NCO, CIC order and FIR, eight
times the channel samples per ADC sample, so 10 s give 80 000 samples per channel in a
few seconds.  The default receiver as configured (1 kHz channel, 120 s, ~2 s) is pinned
too.  Every ``pytest.approx`` here has ``abs=0``: its default ``abs=1e-12`` would
swallow any relative error of a quantity in seconds (1e-12 s is 60 % of the wide plan's
delay sigma).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import short

from rings_payload.budget.recompute import plan_delay_sigma_s, wide_tones
from rings_payload.constants import C_M_PER_S
from rings_payload.correlator.ambiguity import solve_group_delay
from rings_payload.correlator.clockfit import predicted_clock_sigma_s
from rings_payload.correlator.pipeline import correlate, setup
from rings_payload.correlator.tonephase import estimate_tone_phase
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth
from rings_payload.geometry.angle import solve_theta

SNR_DB = 20.0  # per channel sample: high, so the SNR estimator's spread is the noise's alone
K_SD = 4.0  # tolerances are K_SD standard deviations of the statistic (derived below)
FLOAT_REL = 1e-9  # formulas re-evaluated on reported numbers: float64 rounding only


def _quiet_stations():
    """The default stations with no clock offset or rate and exact orbits."""
    return [dict(vars(s), clock_offset_s=0.0, clock_rate=0.0, od_error_m=0.0)
            for s in short().stations]


def _correlated(run):
    """``(run, CorrelationResult, summary with truth, Truth)`` of one generated session."""
    truth = Truth.load(run["truth"])
    res = correlate([run["collection"]])
    return run, res, res.summary(truth), truth


def _firmware_scenario(duration_s: float, **receiver):
    """The default firmware receiver (bit-exact chain, ci16 output) with ``receiver``'s
    changes, 20 dB per sample, ideal clocks, exact orbits: thermal noise and the chain's
    quantisation are the only error sources."""
    return short(session={"duration_s": duration_s, "seed": 2030},
                 link={"snr_override_db": SNR_DB}, clock={"preset": "ideal"},
                 stations=_quiet_stations(), receiver={"model": "firmware", **receiver})


@pytest.fixture(scope="module")
def fw_session(tmp_path_factory):
    """Firmware receiver, 8 kHz channel (ADC 128 kHz, CIC 8, FIR 2), 10 s."""
    sc = _firmware_scenario(10.0, channel_rate_hz=8000.0, cic_ratio=8)
    return _correlated(generate(sc, tmp_path_factory.mktemp("fw_pins")))


@pytest.fixture(scope="module")
def fw_default_session(tmp_path_factory):
    """The default firmware receiver as configured (1 kHz channel, CIC 64), the default
    scenario's 120 s: 15 M ADC samples per station, ~2 s."""
    sc = _firmware_scenario(120.0)
    return _correlated(generate(sc, tmp_path_factory.mktemp("fw_default_pins")))


@pytest.fixture(scope="module")
def fast_wide_session(tmp_path_factory):
    """Fast receiver, the wide Delta-DOR plan (0, 100 kHz, 2 MHz, 40 MHz: a three-stage
    ladder and a GLS over four tones), 8 kHz channel, 10 s, 20 dB; the default stations'
    clock offsets and rates measured by plain-GNSS comparisons (a non-zero clock term,
    3 ns / sqrt(W)), on an ideal oscillator: a real one's phase wander within the 0.1 s
    segments lowers the measured SNR (paper-rb: 0.2 % and 0.9 % at the two stations,
    OCXO: 10 % at one), which is not the estimator's error."""
    sc = short(session={"duration_s": 10.0, "seed": 2031}, link={"snr_override_db": SNR_DB},
               tones=wide_tones(short()), clock={"preset": "ideal"},
               receiver={"model": "fast", "channel_rate_hz": 8000.0})
    return _correlated(generate(sc, tmp_path_factory.mktemp("fast_pins")))


def _impulse_response(fw: dict) -> tuple[np.ndarray, int]:
    """The chain's response at the ADC rate from ``rings:receiver.firmware`` (CIC of order
    N, ratio R, delay M: a boxcar of R M convolved N times; then the FIR's integer taps R
    apart), unit DC gain, and the total decimation ``R D_fir``."""
    cic, fir = fw["cic"], fw["fir"]
    h = np.ones(1)
    for _ in range(cic["order"]):
        h = np.convolve(h, np.ones(cic["ratio"] * cic["delay"]))
    taps = np.asarray(fir["coefficients"], dtype=float)
    up = np.zeros((taps.size - 1) * cic["ratio"] + 1)
    up[:: cic["ratio"]] = taps
    h = np.convolve(h, up)
    return h / h.sum(), cic["ratio"] * fir["decimation"]


def _output_noise_correlation(rec) -> np.ndarray:
    """``rho[l] = r[l] / r[0]``, l >= 0, of the channel's output noise for white input:
    ``r[l] = sum_i h[i] h[i + l D]`` (1 at l = 0 alone for the fast receiver's white noise)."""
    rx = rec.glob["rings:receiver"]
    if rx["model"] != "firmware":
        return np.ones(1)
    h, d = _impulse_response(rx["firmware"])
    r = np.array([np.sum(h[: h.size - lag * d] * h[lag * d:]) for lag in range(h.size // d + 1)])
    return r / r[0]


def _snr_spread(rho: np.ndarray, n: int, snr_we: float) -> float:
    """Relative sd of :func:`segment_snr` over ``n`` samples of one channel.

    ``SNR = A^2 / sigma^2``: ``sigma^2`` is the mean of ``|n - nbar|^2`` within segments,
    whose relative variance for circular Gaussian noise of correlation ``rho`` is
    ``sum_l rho[l]^2 / n`` (all lags, both signs); ``A^2`` is ``|S|^2 / (L n)`` summed over
    segments, whose cross term ``2 Re(A* sum n) / n`` has relative variance ``2 / (n
    SNR_we)`` (``SNR_we`` the white-equivalent SNR, ``sum n`` sees the noise at DC); the two
    are uncorrelated (within-segment scatter and segment means)."""
    s2 = float(rho[0] ** 2 + 2 * np.sum(rho[1:] ** 2))
    return math.sqrt((s2 + 2.0 / snr_we) / n)


def _design(p, degree: int = 1) -> float:
    """The intercept's variance per unit sample variance of the weighted least-squares
    polynomial of ``degree`` through the segment phases (weights: the counts), at the
    evaluation epoch: ``[(X' W X)^-1]_00`` with ``X = [1, tt, ..]``, ``tt`` the segment times
    less the epoch; for a line ``1/W + tbar^2 / S_tt`` (``1/N`` at the span's centre), for a
    quadratic ``9 / (4 N)`` on a uniform span centred on the epoch."""
    tt, w = p.seg_t_s - p.t_ev_s, p.counts
    if degree == 1:
        W = w.sum()
        tbar = float(np.sum(w * tt) / W)
        return 1.0 / W + tbar**2 / float(np.sum(w * (tt - tbar) ** 2))
    u = tt / np.max(np.abs(tt))  # the intercept does not depend on the abscissa's scale
    X = np.vander(u, degree + 1, increasing=True)
    return float(np.linalg.inv(X.T @ (w[:, None] * X))[0, 0])


def _true_var(res, truth, j: int, k: int, degree: int) -> float:
    """The CRLB ``design / (2 SNR eta)`` of station ``j``'s tone ``k`` phase at the truth's
    SNR for a fit of ``degree`` (:func:`_design`)."""
    eta = res.rs.recs[(j, k)].glob["rings:receiver"]["adc_efficiency"]
    snr = truth.snr_linear(res.rs.station_ids[j], res.rs.tone_names[k])
    return _design(res.phases[(j, k)], degree) / (2 * snr * eta)


def _line_sigmas(res) -> np.ndarray:
    """Per tone, the differential phase's sigma from the two stations' line fits
    (``TonePhase.line_sigma_rad``): the noise of the relative phases the ladder and the
    GLS use (they always fit lines)."""
    nt = len(res.rs.freqs_hz)
    return np.array([math.hypot(res.phases[(0, k)].line_sigma_rad,
                                res.phases[(1, k)].line_sigma_rad) for k in range(nt)])


def _snr_ratios(res, truth):
    """Per channel: measured white-equivalent SNR ``snr_per_sample kappa`` over the truth's
    ``SNR eta`` (``eta`` the ADC's ``adc_efficiency``), and that channel's spread."""
    out = []
    for (j, k), p in sorted(res.phases.items()):
        rec = res.rs.recs[(j, k)]
        eta = rec.glob["rings:receiver"]["adc_efficiency"]
        true = truth.snr_linear(res.rs.station_ids[j], res.rs.tone_names[k]) * eta
        out.append((p.snr_per_sample * p.kappa / true,
                    _snr_spread(_output_noise_correlation(rec), p.n_samples, true)))
    return np.array(out)


def test_noise_variance_ratio_is_the_documented_chains(fw_session):
    """``rings:receiver.noise_variance_ratio`` is ``kappa = r[0] / sum_l r[l]`` of the
    chain the same metadata documents (CIC order/ratio/delay, the FIR's integer taps and
    decimation): the output noise's lag-0 variance over its white-equivalent (DC) level.
    Recomputed here from the documented filters, it agrees to float64 rounding, and differs
    from 1 by several per cent (so the correlator's correction is not a no-op)."""
    _, res, _, _ = fw_session
    for rec in res.rs.recs.values():
        rho = _output_noise_correlation(rec)
        kappa = 1.0 / float(rho[0] + 2 * np.sum(rho[1:]))
        assert rec.glob["rings:receiver"]["noise_variance_ratio"] == pytest.approx(
            kappa, rel=FLOAT_REL, abs=0.0)
        assert abs(kappa - 1.0) > 0.03


@pytest.mark.parametrize("which", ["fw_session", "fast_wide_session", "fw_default_session"])
def test_measured_snr_is_the_truths_times_adc_efficiency_over_kappa(which, request):
    """The tone estimator's per-sample SNR (``A^2 / r[0]``, r[0] the per-sample noise
    variance) times the recording's ``noise_variance_ratio`` kappa is the white-equivalent
    SNR, which must be the truth's link-budget SNR per channel sample times the ADC's
    correlation efficiency eta (Bussgang: the quantiser keeps ``eta`` of the tone-to-noise
    ratio of a noise-dominated input).  The truth defines the SNR against the noise at the
    channel's DC level (the analog noise's density times the channel rate), which is what
    the phase sees.

    Tolerance: the measured ratio's relative sd is :func:`_snr_spread` (0.36 % per channel
    at 80 000 samples, 20 dB; the filtered noise's ``sum rho^2`` is 1.03); the mean over the
    channels (independent: different stations, or tones 100 kHz apart in 8 kHz channels)
    must lie within ``K_SD`` sd of 1 (0.7 % for the firmware's four channels, 0.5 % for the
    fast receiver's eight; 0.6 % for the default receiver's 120 s at 1 kHz), each channel
    within 5 sd.  The estimator's own biases
    (``1/(N - n_seg)`` and ``(1/kappa - 1)/(L - 1)``, L = 800 samples per segment) are
    below 1e-4."""
    _, res, _, truth = request.getfixturevalue(which)
    r = _snr_ratios(res, truth)
    tol = K_SD * math.sqrt(np.sum(r[:, 1] ** 2)) / len(r)
    assert tol < 0.01  # the check can see a 1 % error
    assert abs(np.mean(r[:, 0]) - 1.0) < tol, (np.mean(r[:, 0]) - 1.0, tol)
    assert np.all(np.abs(r[:, 0] - 1.0) < 5 * r[:, 1]), r


@pytest.mark.parametrize("which", ["fw_session", "fw_default_session"])
def test_formal_phase_sigma_is_the_crlb_at_the_true_snr(which, request):
    """The formal 1-sigma of each station's tone phase is the CRLB ``sqrt(design / (2 SNR
    eta))`` at the TRUE SNR (``design`` the fit's intercept variance per unit sample
    variance, :func:`_design`: ``1/N`` for a line at the span's centre, ``9/(4N)`` for a
    quadratic; eta the ADC's efficiency): the estimator's ``sqrt(design / (2 SNR_hat
    kappa))`` from its measured SNR and the receiver's kappa must reproduce it, for the fit
    it chose (``sigma_rad``) and for the line (``line_sigma_rad``); a dropped kappa is 2.8 %
    low.  The per-tone differential sigmas likewise, and the summary's CRLB is the truth's
    (the paper's ``(N SNR)^-1/2``, Sec. 4.1.5) times the fit's factor.  The 10 s session
    fits lines, the default receiver's 120 s quadratics (its prior's curvature, 9 CRLB of
    bias for a line, exceeds the quadratic's extra noise).

    Tolerance: sigma goes as ``SNR_hat^-1/2``, so its relative sd is half the SNR's
    (:func:`_snr_spread`): the mean over the four channels within ``K_SD`` sd (0.36 % at
    10 s, 0.30 % at 120 s)."""
    _, res, s, truth = request.getfixturevalue(which)
    names = res.rs.tone_names
    spread = _snr_ratios(res, truth)[:, 1]
    tol = K_SD * 0.5 * math.sqrt(np.sum(spread**2)) / len(spread)
    assert tol < 0.005
    fit, line, var = [], [], {}
    for (j, k), p in sorted(res.phases.items()):
        var[(j, k)] = _true_var(res, truth, j, k, p.fit_degree)
        fit.append(p.sigma_rad / math.sqrt(var[(j, k)]))
        line.append(p.line_sigma_rad / math.sqrt(_true_var(res, truth, j, k, 1)))
    assert abs(np.mean(fit) - 1.0) < tol, (fit, tol)
    assert abs(np.mean(line) - 1.0) < tol, (line, tol)
    diff = [s["tones"][k]["diff_phase_sigma_rad"] / math.sqrt(var[(0, k)] + var[(1, k)])
            for k in range(len(names))]
    assert abs(np.mean(diff) - 1.0) < tol, (diff, tol)
    # the summary's CRLB: the truth's (N SNR)^-1/2 at the smaller N, times the fit's factor
    # (the differential sigma over the lines'), no eta, no design
    ids = res.rs.station_ids
    n = min(p.n_samples for p in res.phases.values())
    factor = s["tones"][0]["diff_phase_sigma_rad"] / _line_sigmas(res)[0]
    crlb = math.sqrt(sum(1 / (2 * n * truth.snr_linear(i, names[0])) for i in ids))
    assert s["tone_phase_crlb_rad"] == pytest.approx(crlb * factor, rel=FLOAT_REL, abs=0.0)
    assert s["tone_phase_sigma_rad"] == s["tones"][0]["diff_phase_sigma_rad"]


SHORT_SEG = 4  # samples per segment of the short-segment estimates


@pytest.fixture(scope="module")
def fw_short_segments(fw_session):
    """Per channel of the firmware session: the tone estimate with segments of
    :data:`SHORT_SEG` samples (20 000 per channel), ``c_L`` (the share of the DC noise
    level a sum of L correlated samples sees, :func:`_c_l`), ``1 / kappa`` and the truth's
    ``SNR eta``."""
    run, res, _, truth = fw_session
    su = setup([run["collection"]], None, 1, carriers_only=True)
    out = []
    for (j, k), rec in sorted(res.rs.recs.items()):
        p = estimate_tone_phase(rec, su.gm.delay[j], res.phases[(j, k)].t_ev_s,
                                SHORT_SEG / rec.sample_rate_hz, su.clocks[j])
        assert np.all(p.counts == SHORT_SEG)
        rho = _output_noise_correlation(rec)
        eta = rec.glob["rings:receiver"]["adc_efficiency"]
        out.append((p, _c_l(rho, SHORT_SEG), float(rho[0] + 2 * np.sum(rho[1:])),
                    truth.snr_linear(res.rs.station_ids[j], res.rs.tone_names[k]) * eta, rho))
    return out


def _c_l(rho: np.ndarray, seg_len: int) -> float:
    """``Var(sum of L samples) / (L sum_l r[l])`` = ``sum_|l|<L rho[l] (1 - |l|/L) / sum_l
    rho[l]``: 1 for white noise, -> 1 as ``L`` grows past the correlation length."""
    lag = np.arange(1, min(seg_len, rho.size))
    return float((rho[0] + 2 * np.sum(rho[lag] * (1 - lag / seg_len)))
                 / (rho[0] + 2 * np.sum(rho[1:])))


def test_segment_phase_scatter_is_the_white_equivalent_noises(fw_short_segments):
    """The noise a tone's phase sees is the white-equivalent (DC) level ``r[0] / kappa``,
    not the per-sample variance ``r[0]``: the claim behind the kappa correction, tested on
    the phase noise itself (a Monte Carlo within one session).  The segment phases over
    ``L = 4`` samples (20 000 segments per channel) scatter about their line with variance
    ``c_L / (2 L SNR eta)`` at the TRUE SNR (``c_L`` = 0.998 here, :func:`_c_l`; ``r[0]``
    would give ``kappa`` = 0.944 of it).  At 26 dB per segment the phase is linear in the
    noise to 1e-3.

    Tolerance: ``sum (n_seg - 2)`` = 80 000 squared Gaussian residuals have a relative sd
    of ``sqrt(2 / 80 000)`` = 0.5 % (segments are nearly independent: the noise is
    correlated over a few samples); ``K_SD`` sd is 2 % of variance, 1 % of sigma."""
    stat, dof = 0.0, 0
    for p, c_l, _, snr, _ in fw_short_segments:
        stat += float(np.sum(p.seg_resid_rad**2)) * 2 * SHORT_SEG * snr / c_l
        dof += p.counts.size - 2
    tol = K_SD * math.sqrt(2.0 / dof)
    assert tol < 0.025
    assert abs(stat / dof - 1.0) < tol, (stat / dof - 1.0, tol)


def test_short_segment_snr_has_its_derived_coloured_noise_bias(fw_short_segments):
    """:func:`segment_snr` with short segments of coloured noise: per segment ``E[P -
    |S|^2 / L] = L r[0] - c_L r[0] / kappa``, so the noise estimate ``/(N - n_seg)`` is
    ``(L - c_L / kappa) / (L - 1)`` of ``r[0]`` (0.981 at L = 4: the white-noise
    ``N - n_seg`` is unbiased only for white noise), and the amplitude's ``- n_seg
    sigma^2`` leaves ``(c_L / kappa - 1) / ((L - 1) SNR)`` (2e-4, neglected): the measured
    ``SNR kappa`` is the truth's ``SNR eta`` times ``(L - 1) / (L - c_L / kappa)`` = 1.019.
    (At the correlator's 0.1 s segments, L = 800, the factor is 1 + 7e-5.)  A wrong
    count of the noise's degrees of freedom (``N`` for ``N - n_seg``) is 36 % off here.

    Tolerance: :func:`_snr_spread` with the ``N - n_seg`` within-segment samples (0.4 %
    per channel); the mean of the four channels within ``K_SD`` sd (0.8 %)."""
    ratios, sd = [], []
    for p, c_l, inv_kappa, snr, rho in fw_short_segments:
        bias = (SHORT_SEG - 1) / (SHORT_SEG - c_l * inv_kappa)
        ratios.append(p.snr_per_sample * p.kappa / (snr * bias))
        sd.append(_snr_spread(rho, p.n_samples - p.counts.size, snr))
    tol = K_SD * math.sqrt(np.sum(np.square(sd))) / len(sd)
    assert tol < 0.01
    assert abs(np.mean(ratios) - 1.0) < tol, (np.mean(ratios) - 1.0, tol)


def test_residual_rate_is_the_phases_time_derivative(fw_session):
    """``rate_rad_per_s`` is documented as the residual phase's rate at the epoch
    (positive: the phase grows): estimated on the same samples at ``t_ev + 2 s``, the
    phase must have moved by ``2 rate`` (the line through the same segment phases, its
    intercept at another abscissa; the coarse rate ``w0`` does not depend on the epoch),
    to float64 rounding of the unwrapped phases (1e-9 rad).  The residual rate here (the
    prior's 5e-8 rad direction error) is ~0.1 rad/s, and its fine part ``a1``, which a sign
    error would flip, is checked to be well above that tolerance."""
    run, res, _, _ = fw_session
    su = setup([run["collection"]], None, 1, carriers_only=True)
    dt = 2.0
    for (j, k), rec in sorted(res.rs.recs.items()):
        p0 = res.phases[(j, k)]
        p1 = estimate_tone_phase(rec, su.gm.delay[j], p0.t_ev_s + dt, 0.1, su.clocks[j])
        assert p1.w0_rad_per_s == p0.w0_rad_per_s
        moved = float(np.angle(np.exp(1j * (p1.phase_rad - p0.phase_rad - p0.rate_rad_per_s
                                             * dt))))
        assert abs(moved) < 1e-9, moved
        assert abs(p0.rate_rad_per_s - p0.w0_rad_per_s) * dt > 1e-6


@pytest.mark.parametrize("which", ["fw_session", "fast_wide_session"])
def test_group_delay_sigma_is_the_gls_of_the_reported_phase_sigmas(which, request):
    """The group delay's formal sigma is the weighted least-squares slope's,
    ``(4 pi^2 g^2 sum_k w_k (f_k - fbar)^2)^-1/2`` with ``w_k = sigma_k^-2``, ``sigma_k``
    the tone's differential sigma from the stations' line fits (the relative phases fit
    lines; :func:`plan_delay_sigma_s`: the correlator's GLS over relative phases with the
    reference tone's covariance is algebraically this); ``g = 1 - d tau_2/dt`` converts
    station 2's phase into delay.  The total is the RSS with the
    clock term, and the clock term the RSS of the two stations' predicted residuals
    (independent clocks).  Each to float64 rounding (1e-9)."""
    run, res, s, _ = request.getfixturevalue(which)
    freqs = np.asarray(s["tones_hz"])
    assert s["delay_sigma_s"] == pytest.approx(plan_delay_sigma_s(freqs, _line_sigmas(res)) / res.g,
                                               rel=FLOAT_REL, abs=0.0)
    assert s["delay_sigma_total_s"] == pytest.approx(
        math.hypot(s["delay_sigma_s"], s["clock_sigma_s"]), rel=FLOAT_REL, abs=0.0)
    su = setup([run["collection"]], None, 1, carriers_only=True)
    session = min(e for _, e in su.spans_s) - max(b for b, _ in su.spans_s)
    clock = math.hypot(*(predicted_clock_sigma_s(su.rs.recs[(j, 0)], w, session)
                         for j, w in enumerate(s_w["window_s"] for s_w in s["clock_estimate"])))
    assert s["clock_sigma_s"] == pytest.approx(clock, rel=FLOAT_REL, abs=0.0)
    if which == "fast_wide_session":
        assert s["clock_sigma_s"] > 0.1 * s["delay_sigma_s"]  # the clock term is exercised


def test_group_delay_sigma_is_the_theory_at_the_true_snr(fw_session):
    """End to end: the group delay's sigma equals the two-station, two-tone theory at the
    truth's SNR, ``plan_delay_sigma_s`` of the per-tone CRLBs ``sqrt(sum_j design_j / (2
    SNR_j eta))`` (line designs, :func:`_design`) over ``g``.  Its relative spread is that
    of the mean of the four channels' sigmas (equal weights at equal SNR), as in
    :func:`test_formal_phase_sigma_is_the_crlb_at_the_true_snr`: ``K_SD`` sd, 0.36 %."""
    _, res, s, truth = fw_session
    spread = _snr_ratios(res, truth)[:, 1]
    tol = K_SD * 0.5 * math.sqrt(np.sum(spread**2)) / len(spread)
    sig = [math.sqrt(sum(_true_var(res, truth, j, k, 1) for j in range(2)))
           for k in range(len(res.rs.tone_names))]
    want = plan_delay_sigma_s(s["tones_hz"], sig) / res.g
    assert abs(s["delay_sigma_s"] / want - 1.0) < tol, (s["delay_sigma_s"] / want - 1, tol)


@pytest.mark.parametrize("which", ["fw_session", "fast_wide_session"])
def test_ladder_margins_and_stage_sigmas_follow_from_the_reported_numbers(which, request):
    """The ambiguity ladder (CCSDS 500.1-G-2 sec. 2): stages in increasing spacing
    ``|f_k - f_ref|``; each stage's margin is half its ambiguity ``0.5 / spacing`` over the
    sigma of the estimate it starts from (the a-priori sigma, then the previous stage's);
    its own sigma is its relative phase's, ``sqrt(var_k + var_ref) / (2 pi spacing g)``
    from the line fits' differential variances; safe means margin >= 5.  The phase delay's
    sigma is the reference tone's differential sigma (of the fit used) over ``2 pi f_ref
    g``.  Each to float64 rounding."""
    _, res, s, _ = request.getfixturevalue(which)
    f = np.asarray(s["tones_hz"])
    sig = _line_sigmas(res)
    order = sorted(range(1, f.size), key=lambda k: abs(f[k] - f[0]))
    ladder = s["ambiguity_ladder"]
    assert len(ladder) == f.size - 1
    prev = res.apriori_sigma_s
    for k, st in zip(order, ladder, strict=True):
        df = abs(f[k] - f[0])
        assert st["spacing_hz"] == pytest.approx(df, rel=FLOAT_REL, abs=0.0)
        assert st["ambiguity_s"] == pytest.approx(1 / df, rel=FLOAT_REL, abs=0.0)
        assert st["margin_sigmas"] == pytest.approx(0.5 / df / prev, rel=FLOAT_REL, abs=0.0)
        assert bool(st["safe"]) == (st["margin_sigmas"] >= 5.0)
        want = math.hypot(sig[k], sig[0]) / (2 * math.pi * df * res.g)
        assert st["sigma_s"] == pytest.approx(want, rel=FLOAT_REL, abs=0.0)
        prev = st["sigma_s"]
    if s["phase_delay_sigma_s"] is not None:
        assert s["phase_delay_sigma_s"] == pytest.approx(
            s["tones"][0]["diff_phase_sigma_rad"] / (2 * math.pi * f[0] * res.g),
            rel=FLOAT_REL, abs=0.0)


def _wrapped(x):
    """``x`` wrapped to [-pi, pi)."""
    return (x + np.pi) % (2 * np.pi) - np.pi


def test_ladder_safety_threshold_and_cycle_choice():
    """:func:`solve_group_delay` on noise-free synthetic phases ``dd_k = wrap(2 pi (f_k -
    f_ref) g (tau_apriori - tau))`` of a known delay (its module's model):

    * one stage: an a-priori error of 0.49 ambiguity is resolved, one of 0.51 is off by
      exactly one cycle, for either sign of the spacing;
    * three stages (100 kHz, 2 MHz, 40 MHz): each stage's integer is the one nearest the
      previous stage's estimate (here 6 and 120 cycles away from the a-priori's), so the
      final delay is the true one to float64 rounding;
    * a stage is safe iff half its ambiguity is at least 5 sigma of the estimate it starts
      from (margins 4.99 and 5.01 straddle it);
    * the carrier's phase delay is resolved only where ``0.5 / f_ref`` is at least 5 group
      delay sigmas (0.99 and 1.01 of that sigma straddle it)."""
    f_ref, tau, g = 32e9, 1.234567e-3, 1.0 + 3e-6
    for df in (1e5, -1e5):
        f = np.array([f_ref, f_ref + df])
        amb = 1 / abs(df)
        for offset, cycles in ((0.49, 0), (-0.49, 0), (0.51, 1), (-0.51, -1)):
            apriori = tau + offset * amb
            dd = [0.0, _wrapped(2 * np.pi * df * g * (apriori - tau))]
            sol = solve_group_delay(f, dd, [[1e-6]], apriori, 1e-9, g)
            # one cycle of the stage's phase is 1 / (|df| g) of delay
            assert (sol.delay_s - tau) * abs(df) * g == pytest.approx(cycles, abs=1e-9)
        for margin in (4.99, 5.01):
            sol = solve_group_delay(f, [0.0, 0.0], [[1e-6]], tau, 0.5 * amb / margin, g)
            assert sol.stages[0].margin_sigmas == pytest.approx(margin, rel=1e-12, abs=0.0)
            assert sol.stages[0].safe == (margin >= 5.0)
    f = f_ref + np.array([0.0, 1e5, 2e6, 4e7])
    apriori = tau + 3.0e-6  # 0.3 of the first ambiguity; 6 and 120 of the later ones
    dd = _wrapped(2 * np.pi * (f - f_ref) * g * (apriori - tau))
    cov = 1e-8 * (np.eye(3) + 1.0)
    sol = solve_group_delay(f, dd, cov, apriori, 1e-7, g)
    assert abs(sol.delay_s - tau) < 1e-15
    assert sol.all_safe and [round(s.spacing_hz) for s in sol.stages] == [100_000, 2_000_000,
                                                                         40_000_000]
    # the phase delay: group-delay sigma sqrt(c) / (2 pi df g) for two tones, cov [[c]]
    f = np.array([f_ref, f_ref + 1e5])
    for scale, resolved in ((0.99, True), (1.01, False)):
        sigma = scale * 0.5 / f_ref / 5.0
        c = (sigma * 2 * np.pi * 1e5 * g) ** 2
        sol = solve_group_delay(f, [0.0, 0.0], [[c]], tau, 1e-9, g, 0, 0.0, 1e-6)
        assert sol.sigma_s == pytest.approx(sigma, rel=1e-12, abs=0.0)
        assert (sol.phase_delay_s is not None) == resolved


def test_theta_sigma_is_the_angle_solutions_slope_times_the_delay_sigma(fw_session):
    """The angle's sigma is ``|d theta / d delay| sigma_tau``: the slope of the near-field
    angle solution (:func:`solve_theta` on the ground's orbits and prior) by a central
    difference of +-10 ns of delay (solve_theta converges to 2e-17 s: 2e-9 relative; the
    difference's truncation error is (1e-8 s)^2 times the relative curvature, far below),
    and also the plane-wave ``c / (B sin theta)`` to 1e-6 (the near-field correction
    here is 2e-8).  Tolerance 1e-6."""
    run, res, s, _ = fw_session
    su = setup([run["collection"]], None, 1, carriers_only=True)
    gm, tau, d = su.gm, s["delay_s"], 1e-8
    th = [solve_theta(gm.eph[0], gm.eph[1], gm.prior, res.t1_s, tau + e).theta_rad
          for e in (d, -d)]
    slope = (th[0] - th[1]) / (2 * d)
    assert s["theta_sigma_rad"] == pytest.approx(abs(slope) * s["delay_sigma_s"], rel=1e-6,
                                                 abs=0.0)
    plane = C_M_PER_S * s["delay_sigma_s"] / (s["baseline_m"] * math.sin(s["theta_rad"]))
    assert s["theta_sigma_rad"] == pytest.approx(plane, rel=1e-6, abs=0.0)
