"""The paper's figures recomputed from a scenario (its default holds the paper's inputs) and
the inputs the paper states (:data:`.figures.STATED`), by the project's own code.

Each function returns ``{key: (value, note)}``; ``note`` says, where the paper's figure
differs, what it would need instead.  Nothing here is copied from the paper's results.

Formulae (paper section in brackets):

* link [4.1]: Friis ``S = P G_t G_r (lambda / 4 pi R)^2``, ``N_T = k T BW``
  (:mod:`rings_payload.signal.linkbudget`), at the first tone's frequency and the geometry's
  range ``R`` (:func:`rings_payload.emulator.model.link_ranges_m`: station 1's for the link
  rows, both stations' SNR combined for the CRLB).
* CRLB [4.1.5]: ``sigma = (N SNR)^(-1/2)`` with ``N`` samples (duration x channel rate).
* SNR term as a delay: the two-tone group delay of the widest spacing ``df`` of the tone
  plan, ``sigma_tau = sqrt(2) sigma_phi / (2 pi df)`` (two tones, each with differential
  phase sigma ``sigma_phi``).
* clocks [4.3]: the paper's reading ``sigma_y x T``, ``sigma_y`` from the preset's
  h-coefficients at 1000 s (:func:`rings_payload.clocks.powerlaw.sigma_y`); the residual
  after GNSS: ``sqrt(2)`` x the predicted one-station residual for the scenario's clock and
  GNSS class at the best correction interval (:mod:`rings_payload.clocks.gnss`).
* orbit [4.4]: the paper's ``dtheta = (dB/B) theta``; its time equivalent ``dB / c``; the
  linearisation of ``c dtau = B cos theta`` at a fixed measured delay instead gives
  ``dtheta = cot(theta) dB / B``; for two satellites with independent isotropic errors of
  3-D rms ``s``, the along-baseline component has rms ``s sqrt(2/3)``.
* RSS and angle [4.6]: root sum square of the terms; ``dtheta = c dtau / (B sin theta)``.

Size: over 400 lines with its numpydoc, under 300 of code; every recomputed row of the paper's
budget in one table, each beside its derivation.
"""

from __future__ import annotations

import math

import numpy as np

from rings_payload.budget import propagation
from rings_payload.budget.figures import (
    DOPPLER,
    STATED,
    TABLE2_ANGLE_NRAD,
    TABLE2_NS,
    TABLE2_RSS_NS,
    by_key,
)
from rings_payload.clocks import presets as clock_presets
from rings_payload.clocks.gnss import GNSS_CLASSES, best_window_s, predicted_residual_s
from rings_payload.clocks.powerlaw import sigma_y
from rings_payload.constants import C_M_PER_S
from rings_payload.scenario import Scenario
from rings_payload.signal.linkbudget import link_budget, undb

#: A wider Delta-DOR style tone plan (offsets from the carrier, Hz): ratios of 20 keep
#: every ladder step > 100 sigma from its ambiguity at the paper's SNR (documented in README)
WIDE_PLAN_OFFSETS_HZ = (0.0, 1e5, 2e6, 4e7)


def wide_tones(scn: Scenario) -> list[dict]:
    """The wide Delta-DOR tone plan as ``[[tones]]`` tables for ``scn.replace(tones=...)``.

    Parameters
    ----------
    scn : Scenario
        Supplies the first tone's frequency ``f0`` and power fraction.

    Returns
    -------
    list of dict
        Tones ``w0 .. w3`` at ``f0 +`` :data:`WIDE_PLAN_OFFSETS_HZ`, each with the first
        tone's ``power_fraction``.
    """
    f0 = scn.tones[0].freq_hz
    return [{"name": f"w{i}", "freq_hz": f0 + d, "power_fraction": scn.tones[0].power_fraction}
            for i, d in enumerate(WIDE_PLAN_OFFSETS_HZ)]


def geometry(scn: Scenario) -> tuple[float, float]:
    """Baseline length and theta at the session centre (true geometry of the scenario).

    Parameters
    ----------
    scn : Scenario
        The scenario (its session model is built: true orbits and target).

    Returns
    -------
    tuple of float
        ``(baseline_m, theta_rad)`` of the wavefront station 1 receives at
        ``t = duration_s / 2`` (:func:`~rings_payload.geometry.angle.theta_of`).
    """
    from rings_payload.emulator.model import build
    from rings_payload.geometry.angle import theta_of
    from rings_payload.geometry.lighttime import wavefront_at_station1

    m = build(scn)
    wf = wavefront_at_station1(m.eph_true[0], m.eph_true[1], m.target_true,
                               np.array([0.5 * scn.duration_s]))
    b = float(np.linalg.norm(wf.x2_m - wf.x1_m))
    return b, float(theta_of(wf)[0])


def snr_per_sample(scn: Scenario, ranges_m: list[float] | None = None) -> float:
    """Linear SNR per complex sample of the first tone at the channel rate, the two
    stations combined as the phase-difference CRLB combines them.

    Parameters
    ----------
    scn : Scenario
        Its ``[link]``, first tone and ``channel_rate_hz``.
    ranges_m : list of float, optional
        Each station's link range; None:
        :func:`rings_payload.emulator.model.link_ranges_m` (the geometry's range, the one
        the emulator uses, for every target kind).

    Returns
    -------
    float
        The harmonic mean ``2 / (1 / SNR_1 + 1 / SNR_2)`` of the stations'
        ``10^(snr_per_sample_db / 10)`` (:func:`rings_payload.signal.linkbudget.link_budget`;
        the override if the scenario sets one), so that ``(N SNR)^(-1/2)`` equals the
        correlator's ``sqrt(sum_j 1 / (2 N SNR_j))``.
    """
    from rings_payload.emulator.model import link_ranges_m

    ranges_m = link_ranges_m(scn) if ranges_m is None else ranges_m
    inv = [1.0 / undb(link_budget(scn.link, scn.tones[0].freq_hz, r,
                                  scn.receiver.channel_rate_hz,
                                  scn.tones[0].power_fraction).snr_per_sample_db)
           for r in ranges_m]
    return len(inv) / sum(inv)


def crlb_rad(n: float, snr: float) -> float:
    """Phase-difference CRLB ``(N SNR)^(-1/2)`` (paper eqs. 43-44).

    Parameters
    ----------
    n : float
        Number of samples ``N``.
    snr : float
        Linear SNR per sample.

    Returns
    -------
    float
        ``sqrt(1 / (N SNR))`` (rad).

    Examples
    --------
    The paper's 2-minute case, N = 120 000 at its printed 4.5 dB (2.82):

    >>> round(crlb_rad(120_000, 2.82), 5)
    0.00172
    """
    return math.sqrt(1.0 / (n * snr))


def group_delay_sigma_s(phase_sigma_rad: float, spacing_hz: float) -> float:
    """Two-tone group-delay sigma ``sqrt(2) sigma_phi / (2 pi df)``.

    Parameters
    ----------
    phase_sigma_rad : float
        Differential phase sigma of each tone (rad).
    spacing_hz : float
        Tone spacing ``df`` (Hz).

    Returns
    -------
    float
        The group delay's sigma (s): the phase difference of two independent tones has
        ``sqrt(2) sigma_phi``, and ``tau = dphi / (2 pi df)``.
    """
    return math.sqrt(2.0) * phase_sigma_rad / (2 * math.pi * spacing_hz)


def comparison_sigma_s(scn: Scenario, gnss: str | None = None) -> float:
    """1-sigma of one 1PPS comparison: the GNSS class's noise and the latch's quantisation.

    Parameters
    ----------
    scn : Scenario
        Its ``[clock]`` GNSS class (or ``gnss_sigma_s``), ``[receiver]`` rates and
        ``timestamp_frac_bits``.
    gnss : str, optional
        A GNSS class of :data:`~rings_payload.clocks.gnss.GNSS_CLASSES` instead of the
        scenario's (its ``gnss_sigma_s`` is then not used).

    Returns
    -------
    float
        ``hypot(sigma_gnss, q)`` (s), ``q = 2^-frac_bits / f_adc / sqrt(12)`` (``f_adc`` =
        channel rate x CIC ratio x FIR decimation: the uniform quantisation of the latch);
        class ``none`` counts as noiseless comparisons (sigma 0), as do ``ideal``.
    """
    sigma = math.nan if gnss is not None else scn.clock.gnss_sigma_s
    if math.isnan(sigma):
        sigma = GNSS_CLASSES[gnss or scn.clock.gnss] or 0.0
    rx = scn.receiver
    fs = rx.channel_rate_hz * rx.cic_ratio * rx.fir_decimation
    q = 2.0 ** -rx.timestamp_frac_bits / fs / math.sqrt(12.0)
    return math.hypot(sigma, q)


def differential_clock_residual_s(h: dict, sigma_s: float, duration_s: float,
                                  comparison_span_s: float) -> float:
    """Predicted differential clock residual of two like stations after the GNSS fit.

    Parameters
    ----------
    h : dict
        ``{alpha: h_alpha}`` of each station's clock (:mod:`rings_payload.clocks.presets`).
    sigma_s : float
        1-sigma of one comparison (:func:`comparison_sigma_s`).
    duration_s : float
        Session length.
    comparison_span_s : float
        The span of the recorded comparisons, which caps the correction interval.

    Returns
    -------
    float
        ``sqrt(2) x`` :func:`~rings_payload.clocks.gnss.predicted_residual_s` (s) at the
        best correction interval (:func:`~rings_payload.clocks.gnss.best_window_s`), capped
        at ``comparison_span_s``.
    """
    w = min(best_window_s(h, sigma_s, duration_s), comparison_span_s)
    return math.sqrt(2.0) * predicted_residual_s(h, sigma_s, w, duration_s)


def clock_residual_s(scn: Scenario) -> float:
    """Predicted differential clock residual after the GNSS fit (both stations alike).

    Parameters
    ----------
    scn : Scenario
        Its ``[clock]`` preset and GNSS class (or ``gnss_sigma_s``), the latch's
        quantisation, and the duration.

    Returns
    -------
    float
        :func:`differential_clock_residual_s` of the preset with
        :func:`comparison_sigma_s`, the correction interval capped at the span of the
        recorded comparisons (``duration_s + 2 pps_margin_s``).
    """
    h = clock_presets.get(scn.clock.preset, "[clock].preset").h
    return differential_clock_residual_s(h, comparison_sigma_s(scn), scn.duration_s,
                                         _comparison_span_s(scn))


def _comparison_span_s(scn: Scenario) -> float:
    """The correction interval cannot exceed the span of recorded 1PPS comparisons."""
    return scn.duration_s + 2.0 * scn.clock.pps_margin_s


def gnss_timestamp_s(scn: Scenario) -> float:
    """Predicted differential residual from GNSS noise and timestamp quantisation alone
    (a noiseless clock): white comparison noise plus the latch's uniform quantisation.

    Parameters
    ----------
    scn : Scenario
        Its GNSS class (or ``gnss_sigma_s``), ``[receiver]`` rates and
        ``timestamp_frac_bits``, and the duration.

    Returns
    -------
    float
        :func:`differential_clock_residual_s` of a noiseless clock with
        :func:`comparison_sigma_s`, the window capped as in :func:`clock_residual_s`.
    """
    return differential_clock_residual_s({}, comparison_sigma_s(scn), scn.duration_s,
                                         _comparison_span_s(scn))


def plan_delay_sigma_s(freqs_hz, phase_sigmas_rad) -> float:
    """Group-delay sigma of a tone plan: the weighted least-squares slope of phase against
    frequency, as the correlator's GLS forms it (:mod:`rings_payload.correlator.ambiguity`).

    Parameters
    ----------
    freqs_hz : sequence of float
        The tones' sky frequencies (at least two distinct).
    phase_sigmas_rad : sequence of float
        Each tone's differential phase sigma (independent between tones).

    Returns
    -------
    float
        ``(4 pi^2 sum_k w_k (f_k - fbar)^2)^(-1/2)`` (s) with ``w_k = sigma_k^-2`` and
        ``fbar`` the ``w``-weighted mean frequency.  For two tones of equal sigma this is
        :func:`group_delay_sigma_s` of their spacing.

    Notes
    -----
    The correlator fits the phases relative to a reference tone, ``dd_k = D_k - D_ref``,
    with their covariance (``var_k + var_ref`` on the diagonal, ``var_ref`` off it); that
    GLS slope is the weighted slope over all tones' ``D_k`` with a free offset, whose
    variance is the expression above.

    Examples
    --------
    >>> s2 = plan_delay_sigma_s([0.0, 1e5], [1e-3, 1e-3])
    >>> bool(abs(s2 / group_delay_sigma_s(1e-3, 1e5) - 1) < 1e-12)
    True
    """
    f = np.asarray(freqs_hz, dtype=float)
    w = 1.0 / np.square(np.asarray(phase_sigmas_rad, dtype=float))
    fbar = float(np.sum(w * f) / np.sum(w))
    return 1.0 / (2 * math.pi * math.sqrt(float(np.sum(w * (f - fbar) ** 2))))


def od_equivalent_delay_s(od_m: float, theta_rad: float) -> float:
    """Delay equivalent ``B sin(theta) dtheta / c`` of the angle error that independent
    isotropic orbit errors of 3-D rms ``od_m`` cause: ``|cos theta| od sqrt(2/3) / c``.

    Parameters
    ----------
    od_m : float
        3-D rms of each satellite's position error (m).
    theta_rad : float
        The angle theta (rad).

    Returns
    -------
    float
        Seconds.

    Notes
    -----
    The along-baseline component of the difference of two independent isotropic errors
    of 3-D rms ``s`` has rms ``s sqrt(2/3)`` (``sqrt(2)`` for the difference, ``1/sqrt(3)``
    per axis).  At a fixed measured delay, ``c dtau = B cos theta`` gives
    ``dtheta = cot(theta) dB / B``, i.e. ``B sin(theta) dtheta = cos(theta) dB``.
    """
    return abs(math.cos(theta_rad)) * od_m * math.sqrt(2.0 / 3.0) / C_M_PER_S


def od_angle_rad(od_m: float, baseline_m: float, theta_rad: float) -> float:
    """Angle error from independent isotropic orbit errors: ``|cot theta| od sqrt(2/3) / B``.

    Parameters
    ----------
    od_m : float
        3-D rms of each satellite's position error (m).
    baseline_m : float
        Baseline length ``B`` (m).
    theta_rad : float
        The angle theta (rad).

    Returns
    -------
    float
        rad (:func:`od_equivalent_delay_s` times ``c / (B sin theta)``).
    """
    return abs(1.0 / math.tan(theta_rad)) * od_m * math.sqrt(2.0 / 3.0) / baseline_m


#: Table 2's terms the project does not model, as printed for the satellite column (s): the
#: instrument's dispersive phase and the Earth orientation (the GEO orbits are inertial)
UNMODELLED_S = {key: g * 1e-9 for key, name in (("dispersive", "Dispersive Phase"),
                                                ("eop", "Earth Orientation"))
                for n, _, g in TABLE2_NS if n == name}

#: the angle model's terms (delay-equivalent): random, then the propagation biases
#: (:mod:`.propagation`), then the printed ones
TERMS = ("snr", "clock", "od", *propagation.PROPAGATION_TERMS, *UNMODELLED_S)


def tone_phase_crlb_rad(link, freq_hz: float, power_fraction: float, n_samples: float,
                        ranges_m, sample_rate_hz: float) -> float:
    """Differential phase CRLB of one tone seen by the stations at ``ranges_m``.

    Parameters
    ----------
    link : Link
        The scenario's ``[link]`` (EIRP, receive gain and noise temperature).
    freq_hz, power_fraction : float
        The tone's sky frequency and share of the transmitted power.
    n_samples : float
        Samples integrated per station.
    ranges_m : sequence of float
        Each station's link range (:func:`rings_payload.emulator.model.link_ranges_m`).
    sample_rate_hz : float
        The channel rate (the noise bandwidth of one sample).

    Returns
    -------
    float
        ``sqrt(sum_j 1 / (2 N SNR_j))`` (rad), the correlator's bound
        (:meth:`rings_payload.emulator.truth.Truth.crlb_phase_rad`), with ``SNR_j`` from
        :func:`~rings_payload.signal.linkbudget.link_budget` at the tone's frequency.
    """
    return math.sqrt(sum(
        1.0 / (2.0 * n_samples * undb(link_budget(link, freq_hz, r, sample_rate_hz,
                                                  power_fraction).snr_per_sample_db))
        for r in ranges_m))


def plan_phase_sigmas_rad(scn: Scenario, ranges_m) -> list[float]:
    """Each tone's differential phase CRLB over the scenario's session
    (:func:`tone_phase_crlb_rad`, ``N = duration_s x channel_rate_hz``).

    Parameters
    ----------
    scn : Scenario
        Its tone plan, ``[link]``, duration and channel rate.
    ranges_m : sequence of float
        The stations' link ranges.

    Returns
    -------
    list of float
        rad, in tone order.
    """
    fs = scn.receiver.channel_rate_hz
    return [tone_phase_crlb_rad(scn.link, t.freq_hz, t.power_fraction, scn.duration_s * fs,
                                ranges_m, fs) for t in scn.tones]


def snr_delay_s(link, freqs_hz, power_fractions, n_samples: float, ranges_m,
                sample_rate_hz: float) -> float:
    """The SNR term as a delay: :func:`plan_delay_sigma_s` of the tone plan, each tone's
    sigma its :func:`tone_phase_crlb_rad`.

    Parameters
    ----------
    link : Link
        The ``[link]`` section.
    freqs_hz, power_fractions : sequence of float
        The tone plan.
    n_samples : float
        Samples per station and tone.
    ranges_m : sequence of float
        The stations' link ranges.
    sample_rate_hz : float
        The channel rate.

    Returns
    -------
    float
        Seconds.
    """
    sig = [tone_phase_crlb_rad(link, f, q, n_samples, ranges_m, sample_rate_hz)
           for f, q in zip(freqs_hz, power_fractions, strict=True)]
    return plan_delay_sigma_s(freqs_hz, sig)


def angle_terms_s(scn: Scenario, geom: tuple[float, float],
                  ranges_m: list[float] | None = None, world: dict | None = None) -> dict:
    """The delay-equivalent terms of the angle error (:data:`TERMS`) for a scenario.

    Parameters
    ----------
    scn : Scenario
        The design: tone plan, link, duration, clock preset and GNSS class, OD error,
        ``[propagation]``.
    geom : tuple of float
        ``(baseline_m, theta_rad)`` (:func:`geometry`).
    ranges_m : list of float, optional
        The stations' link ranges (None: computed).
    world : dict, optional
        :func:`.propagation.session_world` of the session (None:
        :func:`.propagation.world_at_centre`, one more session build).

    Returns
    -------
    dict
        ``snr`` (:func:`snr_delay_s`), ``clock`` (:func:`clock_residual_s`), ``od``
        (:func:`od_equivalent_delay_s` of station 1's ``od_error_m``), the propagation
        biases (:func:`.propagation.angle_terms_s`, signed, each tone weighted by its
        :func:`plan_phase_sigmas_rad`) and the unmodelled :data:`UNMODELLED_S` as printed,
        in seconds.
    """
    from rings_payload.emulator.model import link_ranges_m

    ranges_m = link_ranges_m(scn) if ranges_m is None else ranges_m
    world = propagation.world_at_centre(scn) if world is None else world
    freqs = [t.freq_hz for t in scn.tones]
    sig = plan_phase_sigmas_rad(scn, ranges_m)
    out = {"snr": plan_delay_sigma_s(freqs, sig),
           "clock": clock_residual_s(scn),
           "od": od_equivalent_delay_s(scn.stations[0].od_error_m, geom[1])}
    return {**out, **propagation.angle_terms_s(world, freqs, sig), **UNMODELLED_S}


def angle_from_terms_rad(terms_s: dict, baseline_m: float, theta_rad: float) -> float:
    """``c sqrt(sum tau_i^2) / (B sin theta)`` (paper Sec. 4.6).

    Parameters
    ----------
    terms_s : dict
        Delay-equivalent terms (s).
    baseline_m, theta_rad : float
        The geometry.

    Returns
    -------
    float
        The angle error (rad).
    """
    rss = math.sqrt(sum(v * v for v in terms_s.values()))
    return C_M_PER_S * rss / (baseline_m * math.sin(theta_rad))


#: what each propagation row is (:mod:`.propagation`)
PROPAGATION_NOTES = {
    "relativity": "the truth's barycentric light time minus the ground's consensus model "
                  "at the session centre",
    "plasma": "the solar wind's differential slant TEC through the tone plan's group delay "
              "(Leblanc 1998 density, the truth's model), uncorrected on the ground; the "
              "paper's 0.006 ns is a quasar-differenced ground value",
    "ionosphere": "the ionosphere's and plasmasphere's differential slant TEC on the GEO "
                  "rays (Chapman layer, Sheeley 2001), uncorrected on the ground",
}


def recompute(scn: Scenario, geom: tuple[float, float] | None = None) -> dict:
    """Every recomputable figure: ``{key: (value, note)}``.

    Parameters
    ----------
    scn : Scenario
        The scenario (its default holds the paper's inputs).
    geom : tuple of float, optional
        ``(baseline_m, theta_rad)``; None: :func:`geometry` of ``scn``.

    Returns
    -------
    dict
        ``{key: (value, note)}`` for keys of :data:`.figures.FIGURES`; ``value`` None where
        the term is not modelled (dispersive, Earth orientation, the terrestrial angle).

    Notes
    -----
    Formulae in the module notes.  Not everything is from the scenario: ``snr.crlb_2min``
    uses the scenario's ``duration_s`` (120 s by default) but ``snr.crlb_5min`` a fixed
    300 s; ``snr.as_time`` is the paper's printed 0.0054 rad at 32 GHz; the Doppler rows use
    the paper's own ``V = 3075`` m/s, ``T = 300`` s, ``c = 3e8`` m/s and ``df = 100`` kHz,
    typed in here (as in :mod:`rings_payload.studies.paper`) rather than taken from
    :mod:`.figures`; the RSS keeps the dispersive and Earth-orientation terms as printed
    and takes relativity, plasma and ionosphere from the truth's world
    (:mod:`.propagation`).
    """
    F = by_key()
    b_m, th = geom or geometry(scn)
    f0 = scn.tones[0].freq_hz
    rx = scn.receiver
    fs = rx.channel_rate_hz
    n2 = scn.duration_s * fs
    from rings_payload.emulator.model import link_ranges_m

    ranges = link_ranges_m(scn)
    snr = snr_per_sample(scn, ranges)
    lb = link_budget(scn.link, f0, ranges[0], fs, scn.tones[0].power_fraction)
    out: dict = {}

    out["link.received_power"] = (lb.received_power_dbw, f"Friis on the scenario's link inputs "
                                  f"at {scn.stations[0].id}'s range {ranges[0]:.6g} m")
    out["link.noise_power"] = (lb.noise_power_dbw, "k T_op BW")
    s_needed = F["link.snr"].paper + lb.noise_power_dbw
    out["link.snr"] = (lb.snr_db, f"the paper's SNR needs S = {s_needed:.1f} dBW, i.e. "
                                  f"{lb.received_power_dbw - s_needed:.1f} dB less than Friis")
    c2 = crlb_rad(n2, snr)
    out["snr.crlb_2min"] = (c2, f"N = {n2:,.0f}, SNR {10 * math.log10(snr):.2f} dB per sample")
    out["snr.crlb_5min"] = (crlb_rad(300.0 * fs, snr), f"N = {300 * fs:,.0f}")
    snr_p = undb(STATED["snr_printed_db"])
    cp = crlb_rad(STATED["n_2min"], snr_p)
    n_needed = 1.0 / (F["snr.crlb_2min_printed_snr"].paper ** 2 * snr_p)
    out["snr.crlb_2min_printed_snr"] = (cp, f"the printed 0.0054 rad is (N SNR)^-1/2 with "
                                            f"N = {n_needed:,.0f}: 1/10 of the stated N "
                                            "(10 ms sampling, not 1 ms)")
    cp5 = crlb_rad(STATED["n_5min"], snr_p)
    n5_needed = 1.0 / (F["snr.crlb_5min_printed_snr"].paper ** 2 * snr_p)
    out["snr.crlb_5min_printed_snr"] = (cp5, f"the printed 0.0034 rad is (N SNR)^-1/2 with "
                                             f"N = {n5_needed:,.0f}: 1/10 of the stated "
                                             f"{STATED['n_5min']:,} again")
    f_needed = F["snr.crlb_2min"].paper / (2 * math.pi * F["snr.as_time"].paper)
    out["snr.as_time"] = (F["snr.crlb_2min"].paper / (2 * math.pi * STATED["ka_hz"]),
                          f"0.0054 rad at 32 GHz is femtoseconds; 27 ps would need "
                          f"f0 = {f_needed / 1e6:.0f} MHz")
    freqs = sorted(t.freq_hz for t in scn.tones)
    df = freqs[-1] - freqs[0]
    span_needed = math.sqrt(2) * c2 / (2 * math.pi * STATED["snr_table_s"])
    span_needed_p = math.sqrt(2) * F["snr.crlb_2min"].paper / (
        2 * math.pi * STATED["snr_table_s"])
    terms = angle_terms_s(scn, (b_m, th), ranges)
    out["table.snr"] = (terms["snr"],
                        f"group delay over the {df / 1e3:g} kHz span; the paper's 30 ps needs "
                        f"a {span_needed / 1e6:.1f} MHz span at this SNR "
                        f"({span_needed_p / 1e6:.1f} MHz with its 0.0054 rad): Delta-DOR "
                        "tones, not the 100 kHz dual frequency")
    wide = [f0 + d for d in WIDE_PLAN_OFFSETS_HZ]
    plan = ", +".join(f"{d / 1e6:g}" for d in WIDE_PLAN_OFFSETS_HZ[1:])
    out["table.snr_wide"] = (snr_delay_s(scn.link, wide, [scn.tones[0].power_fraction] * 4,
                                         n2, ranges, fs),
                             f"tones at +{plan} MHz from the carrier (ladder ratio 20), the "
                             f"GLS over all four ({group_delay_sigma_s(c2, wide[-1] - f0):.3g} s "
                             "from the widest pair alone)")
    # clocks
    rb = clock_presets.get(scn.clock.preset, "[clock].preset")
    sy = float(sigma_y(rb.h, 1000.0)) if rb.h else 0.0
    span = STATED["clock_span_s"]
    out["clock.rb_drift_1h"] = (sy * span, f"sigma_y(1000 s) = {sy:.3g} of preset "
                                           f"{rb.name} x 3600 s (the paper's reading; a "
                                           "flicker-FM clock wanders more: rings clock-study)")
    out["clock.rb_phase_1h"] = (2 * math.pi * f0 * sy * span, "")
    cs = STATED["cs_sigma_y"] * span
    out["clock.cs_drift_1h"] = (cs, "")
    out["clock.cs_phase_1h"] = (2 * math.pi * f0 * cs, "")
    out["clock.cs_cycles_1h"] = (f0 * cs, "")
    out["clock.cs_residual_phase"] = (2 * math.pi * f0 * STATED["cs_residual_s"], "")
    out["table.clock"] = (clock_residual_s(scn),
                          f"predicted for preset {scn.clock.preset} with GNSS "
                          f"{scn.clock.gnss} at the best correction interval, "
                          f"{scn.duration_s:g} s sessions")
    out["clock.residual_phase"] = (2 * math.pi * f0 * STATED["clock_residual_s"],
                                   "2 pi f0 x 300 ps is 60 rad; 20 rad is the 100 ps of "
                                   "Sec. 4.3.1")
    out["timing.gnss_timestamp"] = (gnss_timestamp_s(scn), "GNSS comparison noise and the "
                                    "latch quantisation averaged over the correction interval")
    # orbit determination
    od = scn.stations[0].od_error_m
    bp = STATED["baseline_m"]
    out["od.fraction_10m"] = (STATED["od_ordinary_m"] / bp, "")
    out["od.angle_10m"] = (STATED["od_ordinary_m"] / bp * STATED["theta_small_rad"],
                           "the paper's dtheta = (dB/B) theta")
    out["od.fraction"] = (od / bp, "")
    cot_small = 1.0 / math.tan(STATED["theta_small_rad"])
    out["od.angle"] = (od / bp * STATED["theta_small_rad"],
                       f"(dB/B) theta is {od / bp * STATED['theta_small_rad'] * 1e12:.2f} prad, "
                       f"not nrad; linearising c dtau = B cos theta gives cot(theta) dB/B = "
                       f"{od / bp * cot_small * 1e6:.2f} urad at 1 mrad")
    out["table.od"] = (od / C_M_PER_S,
                       f"dB/c with the whole {od:g} m on the line of sight; the paper's 1 ns "
                       f"needs {1e-9 * C_M_PER_S:.2f} m. Two independent isotropic {od:g} m "
                       f"errors at theta = {math.degrees(th):.1f} deg give "
                       f"{od_equivalent_delay_s(od, th) * 1e9:.3f} ns (|cos theta| sqrt(2/3) "
                       "od / c)")
    for m in STATED["od_ordinary_range_m"]:
        out[f"od.ordinary_{m:g}m"] = (od_equivalent_delay_s(m, th),
                                      "|cos theta| sqrt(2/3) od / c")
    # RSS and angle: the modelled terms as the project models them, the others as printed
    rss = math.sqrt(sum(t * t for t in terms.values()))
    out["table.rss"] = (rss, f"SNR, clock and OD as modelled here (OD "
                             f"{terms['od'] * 1e9:.3f} ns from the geometry, not the "
                             f"{od / C_M_PER_S * 1e9:.3f} ns of dB/c), relativity, plasma and "
                             "ionosphere from the truth's world, dispersive and Earth "
                             "orientation as printed")
    paper_rss = math.sqrt(sum(g * g for _, _, g in TABLE2_NS if g is not None)) * 1e-9
    b_implied = TABLE2_RSS_NS[1] * 1e-9 * C_M_PER_S / (TABLE2_ANGLE_NRAD[1] * 1e-9)
    out["table.angle"] = (angle_from_terms_rad(terms, b_m, th),
                          f"c RSS / (B sin theta) with B = {b_m / 1e3:,.0f} km, theta = "
                          f"{math.degrees(th):.1f} deg; the paper's 1.044 ns -> 3.73 nrad "
                          f"implies B sin theta = {b_implied / 1e3:,.0f} km")
    ground = math.sqrt(sum(t * t for _, t, _ in TABLE2_NS if t is not None)) * 1e-9
    out["table.rss_ground"] = (ground, "RSS of the printed terrestrial column")
    out["table.rss_printed_geo"] = (paper_rss, "RSS of the printed satellite column")
    b_ground = ground * C_M_PER_S / (TABLE2_ANGLE_NRAD[0] * 1e-9)
    out["table.angle_ground"] = (None, f"no terrestrial baseline is stated; 2.39 nrad implies "
                                       f"B sin theta = {b_ground / 1e3:,.0f} km")
    out["table.dispersive"] = (None, "not modelled: the instrument's dispersive phase "
                                     "(the paper's ground-station term)")
    out["table.eop"] = (None, "not modelled: the GEO orbits are given in an inertial frame, "
                              "so no Earth-orientation error enters")
    for key, what in PROPAGATION_NOTES.items():
        out[f"table.{key}"] = (terms[key], what + "; signed: the angle error as a delay")
    # Doppler (Table 3): 2 V sin theta and 4 pi df V sin theta T / c, paper's V, T, c
    v, t_s, c_p, d_f = 3075.0, 300.0, 3e8, 1e5
    for th_deg, _, dphi_p, _ in DOPPLER:
        s = math.sin(math.radians(th_deg))
        dphi = 4 * math.pi * d_f * v * s * t_s / c_p
        out[f"doppler.dv_{th_deg}"] = (2 * v * s, "")
        out[f"doppler.dphi_{th_deg}"] = (dphi, f"the printed phase follows from T = "
                                               f"{t_s * dphi_p / dphi:.1f} s, not 300 s")
    return out
