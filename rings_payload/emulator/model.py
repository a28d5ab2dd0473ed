"""The session model: a scenario turned into geometry, clocks, link budgets and the ground's
knowledge -- everything the emulator knows, before any sample is made.

Everything random comes from ``numpy.random.SeedSequence(scenario.seed)``, spawned into
independent streams (orbit-determination errors, the target prior, transmitter phases,
clocks, GNSS comparisons, and one thermal-noise stream per station and tone), so a scenario
and seed give bit-identical files whatever the block size or the order of work.

Above the line: :class:`SessionModel` knows the truth (``eph_true``, ``target_true``,
``delay_true``, ``clocks``).  What crosses to the ground is only what the metadata writer
(:mod:`.metadata`) puts into the recordings: the ground's orbit knowledge ``eph_ground``
(with its OD error), the a-priori target ``target_prior``, the predicts and the NCO model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rings_payload.clocks import presets as clock_presets
from rings_payload.clocks.gnss import GNSS_CLASSES
from rings_payload.clocks.model import StationClock
from rings_payload.constants import C_M_PER_S
from rings_payload.emulator.faults import Faults
from rings_payload.emulator.media import GRID_S, Media, any_medium
from rings_payload.geometry.delaypoly import DelayPolynomial
from rings_payload.geometry.lighttime import DelayReference, relative_delay_s
from rings_payload.geometry.orbits import (
    IntegratedOrbit,
    TableEphemeris,
    circular_mean_motion_rad_per_s,
    geo_initial_state,
    geostationary_radius_m,
)
from rings_payload.geometry.target import (
    FixedTarget,
    SEL1Target,
    TabulatedTarget,
    Target,
    perturbed_table,
)
from rings_payload.geometry.timebase import gmst_rad
from rings_payload.scenario import Scenario
from rings_payload.signal.linkbudget import LinkBudget, link_budget

#: ``[propagation]`` with every effect off: the Newtonian, geocentric, vacuum world of old
PROPAGATION_OFF = {"relativity": False, "solar_plasma_scale": 0.0, "ionosphere_vtec_tecu": 0.0,
                   "plasmasphere_scale": 0.0}
#: ``[propagation]`` as the world is: relativity, the solar wind at its model density, a
#: 20 TECU ionosphere and the plasmasphere (the embedded default scenario's)
PROPAGATION_WORLD = {"relativity": True, "solar_plasma_scale": 1.0, "ionosphere_vtec_tecu": 20.0,
                     "plasmasphere_scale": 1.0}
#: interval of the truth's relativistic and media delay series (degree 6): they differ from
#: the 1 s series by < 2e-16 s on the default session (a few float64 ulps of the delay;
#: measured), at an eighth of the cost; a tone's series takes its delay series' intervals
WORLD_FIT_H_S = GRID_S
EPHEMERIS_STEP_S = 10.0  # spacing of the ephemeris tables written to the metadata
MARGIN_S = 30.0  # ephemeris span beyond the session on either side


@dataclass
class SessionModel:
    """Geometry, truth and the ground's knowledge of one session, per station ``j`` (index in
    ``scenario.stations``) and tone ``k``.

    Attributes
    ----------
    eph_true, eph_ground : list
        The true orbits (integrated, two-body + J2) and the ground's tables of them (with the
        OD error ``od_offset_m`` on the initial state).
    target_true, target_prior : Target
        The target, and the ground's a-priori table of it.
    delay_true, predicts : list of DelayPolynomial
        Light-time delay models of each station: true, and predicted from the ground's
        knowledge (what drives the NCOs).
    budgets : list of list of LinkBudget
        ``budgets[j][k]``: the link budget of tone ``k`` at station ``j``.
    tx_phase_rad : ndarray
        The transmitter's phase of each tone at emission time 0.
    noise_seeds : list of SeedSequence
        One thermal-noise stream per station and tone (:meth:`noise_rng`).
    clocks, pps : list
        Each station's clock (None for a perfect one) and its GNSS 1PPS comparisons
        ``(k_s, offset_s)`` (None without GNSS).
    gnss_sigma_s : float or None
        1-sigma of each 1PPS comparison.
    faults : Faults
        The ``[faults]`` table as both receiver paths apply it.
    """

    scenario: Scenario
    eph_true: list[IntegratedOrbit]
    eph_ground: list[TableEphemeris]
    od_offset_m: list[np.ndarray]
    target_true: Target
    target_prior: TabulatedTarget
    delay_true: list[DelayPolynomial]
    predicts: list[DelayPolynomial]
    budgets: list[list[LinkBudget]]
    tx_phase_rad: np.ndarray
    noise_seeds: list[np.random.SeedSequence]
    clocks: list[StationClock | None]
    pps: list[tuple[np.ndarray, np.ndarray] | None]
    gnss_sigma_s: float | None
    faults: Faults
    tone_delay: list[list[DelayPolynomial]] | None = None
    media: Media | None = None
    newtonian: list[DelayPolynomial] | None = None
    consensus: object | None = None  # the ground's ConsensusModel its predicts came from

    def delay_of_tone(self, j: int, k: int) -> DelayPolynomial:
        """The light-time model tone ``k`` reaches station ``j`` with: ``delay_true[j]`` plus
        the media's phase delay at the tone's frequency (:mod:`.media`)."""
        return self.delay_true[j] if self.tone_delay is None else self.tone_delay[j][k]

    def true_pair_delay_s(self, t1_s) -> np.ndarray:
        """The true non-dispersive ``t1 - t2`` of the wavefronts station 1 receives at
        ``t1_s`` (from ``delay_true``: relativistic when ``[propagation].relativity``)."""
        from rings_payload.geometry.delaypoly import pair_delay_s

        return np.array([pair_delay_s(self.delay_true, float(t))
                         for t in np.atleast_1d(t1_s)])

    @property
    def ids(self) -> list[str]:
        """The station ids, in scenario order."""
        return [s.id for s in self.scenario.stations]

    def noise_rng(self, j: int, k: int) -> np.random.Generator:
        """A new generator on the thermal-noise stream of station ``j``, tone ``k``.

        Parameters
        ----------
        j, k : int
            Station and tone indices.

        Returns
        -------
        numpy.random.Generator
            ``default_rng(noise_seeds[j * n_tones + k])``, from the start of its stream
            on every call.
        """
        return np.random.default_rng(self.noise_seeds[j * len(self.scenario.tones) + k])


def make_target(scn: Scenario) -> Target:
    """The true target of a scenario (``[target].kind``).

    Parameters
    ----------
    scn : Scenario
        The scenario.

    Returns
    -------
    Target
        ``"sel1"``: the Sun-Earth L1 point (DE421) tabulated over emission times from
        ``-MARGIN_S - 60`` to ``duration_s + MARGIN_S + 60`` s; ``"fixed"``: a fixed ECI
        point at ``ra_deg``, ``dec_deg``, ``range_m``.
    """
    tg = scn.target
    if tg.kind == "sel1":  # emission times: ~5 s light time before the span
        return SEL1Target(scn.epoch, -MARGIN_S - 60.0, scn.duration_s + MARGIN_S + 60.0)
    return FixedTarget.from_radec(tg.ra_deg, tg.dec_deg, tg.range_m)


def delay_model(eph, target, ref, t_lo, t_hi) -> DelayPolynomial:
    """The light-time delay of a station relative to a reference, as a Chebyshev model.

    Parameters
    ----------
    eph : Ephemeris
        The station's orbit.
    target : Target
        The emitter.
    ref : DelayReference
        The common reference of both stations' delays.
    t_lo, t_hi : float
        The span of reception times covered, s.

    Returns
    -------
    DelayPolynomial
        ``dtau(t) = tau(t) - tau_ref``
        (:func:`~rings_payload.geometry.lighttime.relative_delay_s`) on intervals of 1 s,
        degree 6 (the defaults of
        :meth:`~rings_payload.geometry.delaypoly.DelayPolynomial.fit`).

    Notes
    -----
    ``t`` is the time of the ephemeris: true time for the truth, and the same axis for the
    predicts, which the payload evaluates at its station time.
    """
    return DelayPolynomial.fit(lambda t: relative_delay_s(eph, target, ref, t), t_lo, t_hi)


def initial_states(scn: Scenario) -> list[np.ndarray]:
    """Each station's true state ``[x, y, z, vx, vy, vz]`` (m, m/s, ECI) at ``t = 0``.

    Parameters
    ----------
    scn : Scenario
        Its stations' longitude, inclination and radius, and the epoch (GMST).

    Returns
    -------
    list of ndarray
        :func:`~rings_payload.geometry.orbits.geo_initial_state` at the station's
        longitude plus the epoch's GMST, in the order of ``scn.stations``.
    """
    g0 = gmst_rad(scn.epoch, 0.0)
    return [geo_initial_state(g0 + math.radians(st.longitude_deg),
                              math.radians(st.inclination_deg), st.radius_m)
            for st in scn.stations]


def link_ranges_m(scn: Scenario, target: Target | None = None) -> list[float]:
    """The range of each station's link budget: the geometry's, for every target kind.

    Parameters
    ----------
    scn : Scenario
        The scenario.
    target : Target, optional
        Its true target (:func:`make_target`; made here when None).

    Returns
    -------
    list of float
        Per station (order of ``scn.stations``), ``|x_j(0) - r_T(-r_0 / c)|`` in metres:
        from the station at ``t = 0`` to the target at the emission time of a signal from
        the geocentre's light time ``r_0 / c`` earlier.  This is the one range the
        emulator's amplitudes, ``rings scenario check``, the demo's printout and the
        budget's recomputation use; ``[target].range_m`` enters it only through the fixed
        target's position (``kind = "sel1"`` ignores it).

    Examples
    --------
    The default's fixed target at 1e11 m, seen from GEO (within the orbit radius):

    >>> from rings_payload.scenario import default
    >>> [abs(r - 1e11) < 4.3e7 for r in link_ranges_m(default())]
    [True, True]
    """
    target = make_target(scn) if target is None else target
    r0 = np.linalg.norm(target.position_m(0.0)[0]) / C_M_PER_S
    x_t = target.position_m(-r0)[0]
    return [float(np.linalg.norm(s0[:3] - x_t)) for s0 in initial_states(scn)]


def build(scn: Scenario) -> SessionModel:
    """Geometry, truth and the ground's knowledge for a scenario (no files).

    Parameters
    ----------
    scn : Scenario
        The validated scenario; its seed fixes every random draw.

    Returns
    -------
    SessionModel

    Notes
    -----
    ``SeedSequence(seed)`` is spawned into six streams, in this order: OD errors, target
    prior, transmitter phases, thermal noise (then one per station and tone), clocks, GNSS
    comparisons.  The ground's orbit of each station starts from the true initial state
    plus a Gaussian error of ``od_error_m / sqrt(3)`` per position axis and that times the
    circular mean motion per velocity axis, and is tabulated every
    :data:`EPHEMERIS_STEP_S` from ``-MARGIN_S`` to at least ``duration_s + MARGIN_S``.  The
    delay models (true and predicted, each relative to its own reference: station 1 at
    ``t = 0``) cover ``[-2, duration_s + 2]`` s.  The link budgets use
    :func:`link_ranges_m`.
    """
    root = np.random.SeedSequence(scn.seed)
    ss_od, ss_target, ss_tx, ss_noise, ss_clock, ss_gnss = root.spawn(6)
    T = scn.duration_s
    lo, hi = -MARGIN_S, T + MARGIN_S
    eph_true, eph_ground, offsets = [], [], []
    grid = lo + EPHEMERIS_STEP_S * np.arange(math.ceil((hi - lo) / EPHEMERIS_STEP_S) + 1)
    hi = float(grid[-1])
    for st, ss, s0 in zip(scn.stations, ss_od.spawn(len(scn.stations)), initial_states(scn),
                          strict=True):
        eph_true.append(IntegratedOrbit(s0, lo - 1, hi + 1))
        rng = np.random.default_rng(ss)
        r = st.radius_m or geostationary_radius_m()
        sig = st.od_error_m / math.sqrt(3.0)
        d = np.concatenate([rng.normal(0, sig, 3),
                            rng.normal(0, sig * circular_mean_motion_rad_per_s(r), 3)])
        g = IntegratedOrbit(s0 + d, lo - 1, hi + 1)
        eph_ground.append(TableEphemeris(grid, *g.table(grid)))
        offsets.append(d[:3])
    target = make_target(scn)
    r0 = np.linalg.norm(target.position_m(0.0)[0]) / C_M_PER_S
    e_grid = np.arange(lo - r0 - 2 * EPHEMERIS_STEP_S, hi - r0 + 3 * EPHEMERIS_STEP_S,
                       EPHEMERIS_STEP_S)
    prior = perturbed_table(target, e_grid, scn.target.prior_direction_error_rad,
                            scn.target.prior_range_error_m, np.random.default_rng(ss_target))
    ref_t = DelayReference.at(eph_true[0], target, 0.0)
    ref_g = DelayReference.at(eph_ground[0], prior, 0.0)
    newtonian = [delay_model(e, target, ref_t, -2.0, T + 2.0) for e in eph_true]
    delay_true, tone_delay, media = _world(scn, eph_true, target, newtonian, r0)
    predicts, consensus = _predicts(scn, eph_ground, prior, ref_g)
    fs = scn.receiver.channel_rate_hz
    budgets = [[link_budget(scn.link, t.freq_hz, rng_m, fs, t.power_fraction)
                for t in scn.tones] for rng_m in link_ranges_m(scn, target)]
    tx_phase = np.random.default_rng(ss_tx).uniform(0, 2 * np.pi, len(scn.tones))
    faults = Faults.of(scn)
    clocks, pps, sigma = _clocks(scn, faults, ss_clock, ss_gnss, eph_true)
    return SessionModel(scn, eph_true, eph_ground, offsets, target, prior, delay_true, predicts,
                        budgets, tx_phase, ss_noise.spawn(len(scn.stations) * len(scn.tones)),
                        clocks, pps, sigma, faults, tone_delay, media, newtonian, consensus)


def _predicts(scn: Scenario, eph_ground, prior, ref_g):
    """The predicts the NCOs follow, and the model they came from: the ground's own a-priori
    model of each station's delay (its consensus model,
    :mod:`rings_payload.correlator.consensus`, in a relativistic world; the Newtonian light
    time, and None, in the vacuum one)."""
    T = scn.duration_s
    if not scn.propagation.relativity:
        return [delay_model(e, prior, ref_g, -2.0, T + 2.0) for e in eph_ground], None
    from rings_payload.correlator.consensus import ConsensusModel

    cm = ConsensusModel(scn.epoch, -2.0 - ref_g.tau_s - 120.0, T + 62.0)
    tau_ref = cm.light_time_s(eph_ground[0], prior, 0.0)[0]
    return [DelayPolynomial.fit(lambda t, e=e: cm.relative_delay_s(e, prior, tau_ref, t),
                                -2.0, T + 2.0) for e in eph_ground], cm


def _world(scn: Scenario, eph_true, target, newtonian, r0_s: float):
    """The truth's delays as ``[propagation]`` asks: ``(delay_true, tone_delay, media)``.

    With relativity, each station's ``delay_true`` is the barycentric light time
    (:mod:`.lighttime_truth`) relative to station 1's at ``t = 0``; without, the Newtonian
    ``newtonian``.  With a medium, ``tone_delay[j][k]`` adds tone ``k``'s phase delay
    (:class:`.media.Media`); else it is None (every tone sees ``delay_true``).  With
    everything off (:data:`PROPAGATION_OFF`) the session is the Newtonian one of old.
    """
    prop = scn.propagation
    if not (prop.relativity or any_medium(prop)):
        return newtonian, None, None
    from rings_payload.emulator import lighttime_truth as lt
    from rings_payload.emulator.spacetime import SolarSystem

    T = scn.duration_s
    sky = SolarSystem(scn.epoch, -MARGIN_S - r0_s - 120.0, T + MARGIN_S + 60.0)
    delay_true = newtonian
    if prop.relativity:
        tau_ref = lt.light_time_s(sky, eph_true[0], target, 0.0)[0]
        delay_true = [DelayPolynomial.fit(
            lambda t, e=e: lt.relative_delay_s(sky, e, target, tau_ref, t), -2.0, T + 2.0,
            h_s=WORLD_FIT_H_S) for e in eph_true]
    media = Media(scn, eph_true, target,
                  lambda t: sky.body_m("sun", t + sky.tdb_minus_tt_s(t)), -2.0, T + 2.0)
    if not media.active:
        return delay_true, None, media
    tone_delay = [[DelayPolynomial.fit(
        lambda t, j=j, f=tn.freq_hz: delay_true[j](t) + media.phase_delay_s(j, f, t),
        -2.0, T + 2.0, h_s=delay_true[j].h_s) for tn in scn.tones] for j in range(len(eph_true))]
    return delay_true, tone_delay, media


def _clocks(scn: Scenario, faults: Faults, ss_clock, ss_gnss, eph_true):
    """Each station's clock and its 1PPS comparisons (faults' jumps and GNSS outage, and with
    relativity the proper time, :mod:`.propertime`); None, None for a perfect clock in TT."""
    from rings_payload.emulator.propertime import clock_term

    rel, ck = scn.propagation.relativity, scn.clock
    h = clock_presets.get(ck.preset, "[clock].preset").h
    sigma = ck.gnss_sigma_s
    if math.isnan(sigma):
        sigma = GNSS_CLASSES[ck.gnss]
    margin, T = ck.pps_margin_s, scn.duration_s
    clocks, pps = [], []
    for j, (st, sc_, sg) in enumerate(zip(scn.stations, ss_clock.spawn(len(scn.stations)),
                                          ss_gnss.spawn(len(scn.stations)), strict=True)):
        jj = faults.clock_jumps(j)
        if (not h and not rel and st.clock_offset_s == 0 and st.clock_rate == 0
                and st.clock_drift_per_s == 0 and jj is None):
            clocks.append(None)
            pps.append(None)
            continue
        extra = clock_term(eph_true[j], -margin - 5.0, T + margin + 5.0) if rel else None
        c = StationClock(h, -margin - 5.0, T + margin + 5.0, np.random.default_rng(sc_),
                         st.clock_offset_s, st.clock_rate, st.clock_drift_per_s, jj, extra)
        clocks.append(c)
        if sigma is None:
            pps.append(None)
            continue
        k, z = c.comparisons(-margin, T + margin, sigma, np.random.default_rng(sg))
        keep = faults.gnss_visible(j, k)  # no 1PPS edges while GNSS is lost
        if not keep.all():
            k, z = k[keep], z[keep]
        pps.append((k, z))
    return clocks, pps, sigma
