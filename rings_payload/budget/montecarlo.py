"""Monte Carlo through the whole chain, one error source at a time.

Each *source* is the scenario with everything else switched off:

==============  ============================================================================
source          what is on
==============  ============================================================================
``snr``         thermal noise (the scenario's tone plan); perfect clocks and orbits
``snr_wide``    thermal noise with the wide Delta-DOR plan (:data:`.recompute.WIDE_PLAN_...`)
``clock``       the scenario's clock noise and offsets, GNSS comparisons and their noise,
                timestamp quantisation; no thermal noise, perfect orbits
``timing``      GNSS timing noise and timestamp quantisation only (a noiseless clock with the
                scenario's offsets and rates, so comparisons exist and are fitted)
``od``          the scenario's orbit-determination error (each satellite, isotropic)
``od_10m``      ordinary GEO orbit knowledge, 10 m
``od_100m``     100 m
``all``         the scenario as it is
``noiseless``   nothing: no noise, perfect clocks and orbits, the vacuum world -- the
                chain's own floor (fixed point, quantisation of a noiseless tone)
``relativity``  the truth's relativistic world (``[propagation].relativity``) alone, noiseless
``plasma``      the scenario's solar plasma alone, noiseless
``ionosphere``  the scenario's ionosphere and plasmasphere alone, noiseless
==============  ============================================================================

Every source but ``all`` and the three propagation ones runs in the vacuum world
(:data:`rings_payload.emulator.model.PROPAGATION_OFF`), so each row holds one term.  The
propagation sources are biases, not noise: the budget reads their sessions' *mean* angle
error (:meth:`Spread.mean_ci95`) against what each session's truth predicts,
:func:`rings_payload.budget.propagation.angle_terms_s` (``predicted_<term>_s``).

In every one-source run the ground's a-priori target is exact (the navigation prior is not a
term of the paper's budget; its error only moves the non-dispersive phase).

The orbit error is a deterministic, linear function of the offsets each session draws: its
angle error as a delay is ``cos(theta) b_hat . (dX_2 - dX_1) / c`` to 2e-5 (the velocity
errors add 0.3 % of it over a 120 s session).  :func:`od_linear_delay_s` evaluates it on the
session's own ground and true orbits, so each session records what its draws predict beside
what the chain measured; 30 draws' spread scatters about the population value
``|cos theta| sqrt(2/3) od / c`` by ~13 % (1 sigma), which the report's OD rows therefore do
not test against (:func:`.report.rows_for`).

Session ``k`` of source ``s`` takes its seed from ``SeedSequence(seed, spawn_key=(s, k))``,
so the numbers are identical serially and on any Dask cluster.  Each session runs the
emulator into a temporary directory, correlates the recordings and compares with the truth.

Size: over 400 lines with its numpydoc, under 300 of code: the sources, the session and the
statistics the report reads, in one place.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from rings_payload.budget.propagation import (
    PROPAGATION_TERMS,
    angle_terms_s,
    session_world,
    world_of,
)
from rings_payload.budget.recompute import plan_phase_sigmas_rad, wide_tones
from rings_payload.constants import C_M_PER_S
from rings_payload.scenario import Scenario, from_dict

#: the sources; new ones go last, so the others keep their seeds (:func:`session_seed`)
SOURCES = ("snr", "snr_wide", "clock", "timing", "od", "od_10m", "od_100m", "all",
           "noiseless", *PROPAGATION_TERMS)


def source_scenario(base: Scenario, source: str) -> Scenario:
    """The base scenario with only ``source`` switched on.

    Parameters
    ----------
    base : Scenario
        The scenario as configured.
    source : str
        One of :data:`SOURCES` (module table).

    Returns
    -------
    Scenario
        ``base`` itself for ``"all"``; otherwise a copy with the a-priori target exact and
        the other sources off: for ``snr``/``snr_wide`` zero clock offsets, rates, drifts
        and OD errors and the ideal clock preset; for ``clock`` and ``timing`` zero OD
        errors and no thermal noise (``timing`` also the ideal preset); for the OD sources
        zero clock terms, the ideal preset, no thermal noise and the OD error of the
        scenario, 10 m or 100 m on both stations; for ``noiseless`` and the propagation
        sources no noise, perfect clocks and orbits, exact 1PPS comparisons
        (``gnss_sigma_s = 0``), and ``[propagation]`` off but for the
        source's own keys (at the values of
        :func:`~rings_payload.budget.propagation.world_of`).  Every source but ``all`` runs
        with ``[propagation]`` off unless it is its own.

    Raises
    ------
    ValueError
        ``source`` is not in :data:`SOURCES`.
    """
    if source not in SOURCES:
        raise ValueError(f"source {source!r}; accepted: {', '.join(SOURCES)}")
    if source == "all":
        return base
    from rings_payload.emulator.model import PROPAGATION_OFF

    world = _world_of(base, source)
    # the navigation prior is not one of the paper's terms: exact in the one-source runs
    base = base.replace(target={"prior_direction_error_rad": 0.0, "prior_range_error_m": 0.0},
                        propagation=PROPAGATION_OFF)
    if world is not None:
        st = [dict(vars(s), clock_offset_s=0.0, clock_rate=0.0, clock_drift_per_s=0.0,
                   od_error_m=0.0) for s in base.stations]
        # exact 1PPS comparisons: the GEO clocks' proper time (relativity) is fitted out
        # without the timing row's noise
        return base.replace(stations=st, clock={"preset": "ideal", "gnss_sigma_s": 0.0},
                            noise={"thermal": False}, propagation=world)
    quiet_clock = [dict(vars(s), clock_offset_s=0.0, clock_rate=0.0, clock_drift_per_s=0.0,
                        od_error_m=0.0) for s in base.stations]
    no_od = [dict(vars(s), od_error_m=0.0) for s in base.stations]
    if source in ("snr", "snr_wide"):
        upd = {"stations": quiet_clock, "clock": {"preset": "ideal"}}
        if source == "snr_wide":
            upd["tones"] = wide_tones(base)
        return base.replace(**upd)
    off = {"noise": {"thermal": False}}
    if source == "clock":
        return base.replace(stations=no_od, **off)
    if source == "timing":
        return base.replace(stations=no_od, clock={"preset": "ideal"}, **off)
    od = {"od": None, "od_10m": 10.0, "od_100m": 100.0}[source]
    st = [dict(vars(s), clock_offset_s=0.0, clock_rate=0.0, clock_drift_per_s=0.0,
               od_error_m=s.od_error_m if od is None else od) for s in base.stations]
    return base.replace(stations=st, clock={"preset": "ideal"}, **off)


#: the noiseless sources: biases, whose sessions differ only in the chain's floor
BIAS_SOURCES = ("noiseless", *PROPAGATION_TERMS)
#: at most this many sessions of each (their mean is read, not their spread)
BIAS_SESSIONS = 8


def _world_of(base: Scenario, source: str) -> dict | None:
    """The ``[propagation]`` of a noiseless source (None for the others): the vacuum for
    ``noiseless``, else only the source's own keys at the values of
    :func:`~rings_payload.budget.propagation.world_of` (the scenario's world, or the
    reference world for a vacuum scenario)."""
    from rings_payload.emulator.model import PROPAGATION_OFF

    p = world_of(base)
    keys = {"noiseless": (), "relativity": ("relativity",), "plasma": ("solar_plasma_scale",),
            "ionosphere": ("ionosphere_vtec_tecu", "plasmasphere_scale")}.get(source)
    if keys is None:
        return None
    return {**PROPAGATION_OFF, **{k: getattr(p, k) for k in keys}}


def session_seed(seed: int, source_index: int, k: int) -> int:
    """The seed of session ``k`` of source number ``source_index``.

    Parameters
    ----------
    seed : int
        The study's seed.
    source_index : int
        Index of the source in :data:`SOURCES`.
    k : int
        Session number.

    Returns
    -------
    int
        The first 64-bit word of ``SeedSequence(seed, spawn_key=(source_index, k))``
        shifted right by one (a non-negative 63-bit integer).
    """
    ss = np.random.SeedSequence(seed, spawn_key=(source_index, k))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def tasks(base: Scenario, n: int, seed: int, sources=SOURCES) -> list[dict]:
    """The Monte Carlo's work list: ``n`` sessions of each source, as picklable dicts.

    Parameters
    ----------
    base : Scenario
        The scenario as configured.
    n : int
        Sessions per source.
    seed : int
        The study's seed.
    sources : sequence of str, optional
        Which of :data:`SOURCES` to run, in this order.

    Returns
    -------
    list of dict
        ``{"source", "k", "scenario" (the one-source scenario as a dict), "seed"}`` per
        session (``min(n,`` :data:`BIAS_SESSIONS` ``)`` for the :data:`BIAS_SOURCES`),
        grouped by source; the seed depends on the source's index in
        :data:`SOURCES`, so a subset of sources gets the same seeds.
    """
    out = []
    for s in sources:
        d = source_scenario(base, s).to_dict()
        i = SOURCES.index(s)
        for k in range(min(n, BIAS_SESSIONS) if s in BIAS_SOURCES else n):
            out.append({"source": s, "k": k, "scenario": d,
                        "seed": session_seed(seed, i, k)})
    return out


def run_one(task: dict) -> dict:
    """One session: emulate, correlate, compare with the truth (runs on a worker).

    Parameters
    ----------
    task : dict
        One entry of :func:`tasks` (its seed replaces the scenario's session seed).

    Returns
    -------
    dict
        ``source``, ``k``, ``seed`` and the session's errors against the truth:
        ``delay_error_s``, ``theta_error_rad``, ``phase_error_rad`` (first tone's
        differential phase) and ``phase_crlb_rad``, ``delay_sigma_s``, ``snr_db`` (the
        first tone's SNR per sample as the correlator estimates it, mean of the two
        stations' dB), ``clock_sigma_s``, ``baseline_m`` and ``theta_rad`` (true), and
        ``od_linear_delay_s`` (:func:`od_linear_delay_s`: the OD term its draws predict);
        in a session with any of ``[propagation]`` on, ``predicted_<term>_s`` for each of
        :data:`~rings_payload.budget.propagation.PROPAGATION_TERMS` (:func:`world_terms_s`).
    """
    from rings_payload.correlator.pipeline import correlate
    from rings_payload.emulator.session import generate
    from rings_payload.emulator.truth import Truth

    d = dict(task["scenario"])
    d["session"] = dict(d["session"], seed=task["seed"])
    scn = from_dict(d, source=f"budget:{task['source']}")
    with tempfile.TemporaryDirectory(prefix="rings-budget-") as tmp:
        run = generate(scn, tmp)
        s = correlate([run["collection"]]).summary(Truth.load(run["truth"]))
    od_linear = od_linear_delay_s(run["model"], float(s["t1_s"]))
    world = {f"predicted_{k}_s": v
             for k, v in world_terms_s(run["model"], float(s["t1_s"])).items()}
    return {**world,
        "source": task["source"], "k": task["k"], "seed": task["seed"],
        "delay_error_s": float(s["delay_error_s"]),
        "theta_error_rad": float(s["theta_error_rad"]),
        "phase_error_rad": float(s["tones"][0]["diff_phase_error_rad"]),
        "phase_crlb_rad": float(s["tones"][0]["crlb_rad"]),
        "delay_sigma_s": float(s["delay_sigma_s"]),
        "snr_db": float(np.mean(s["tones"][0]["snr_per_sample_db"])),
        "clock_sigma_s": float(s["clock_sigma_s"]),
        "baseline_m": float(s["baseline_m"]), "theta_rad": float(s["theta_true_rad"]),
        "od_linear_delay_s": od_linear,
    }


def world_terms_s(model, t1_s: float) -> dict:
    """The propagation terms one session's truth predicts (empty in the vacuum world).

    Parameters
    ----------
    model : SessionModel
        The session's model.
    t1_s : float
        Station 1's reception time of the wavefront the angle is estimated at (s).

    Returns
    -------
    dict
        ``{term: s}``: :func:`~rings_payload.budget.propagation.angle_terms_s` of the
        session's :func:`~rings_payload.budget.propagation.session_world` at ``t1_s``, the
        tones weighted by their phase CRLBs; ``{}`` with ``[propagation]`` all off.
    """
    from rings_payload.emulator.model import link_ranges_m

    scn = model.scenario
    if model.delay_true is model.newtonian and model.media is None:
        return {}
    sig = plan_phase_sigmas_rad(scn, link_ranges_m(scn, model.target_true))
    return angle_terms_s(session_world(model, t1_s), [t.freq_hz for t in scn.tones], sig)


def od_linear_delay_s(model, t1_s: float) -> float:
    """The orbit-determination term of one session predicted from its own drawn errors:
    the linearised angle error as a delay, ``B sin(theta) dtheta / c``.

    Parameters
    ----------
    model : SessionModel
        The session's model (:func:`rings_payload.emulator.model.build`): its true orbits,
        target and the ground's orbit tables.
    t1_s : float
        Station 1's reception time of the wavefront the angle is estimated at (s).

    Returns
    -------
    float
        ``cos(theta) b_hat . (dX_2(t2) - dX_1(t1)) / c`` (s), with ``dX_j`` the ground's
        table minus the true orbit of station ``j`` at its reception time (the drawn
        position error propagated, velocity error and table interpolation included),
        ``b_hat`` and ``theta`` of the true wavefront; ~1e-16 s for exact orbits (the
        table's interpolation error).

    Notes
    -----
    The measured delay fixes ``|b| cos(theta)``; an error of the baseline's length alone
    moves the estimated theta, ``B sin(theta) dtheta = cos(theta) dB`` (the components
    across the baseline enter at second order, and the near field at ``B / R``).  Through the
    whole chain a session's ``theta_error_rad B sin(theta) / c`` equals this to ~1e-4 of
    the term's rms (``tests/budget/test_od_10m.py``).
    """
    from rings_payload.geometry.angle import theta_of
    from rings_payload.geometry.lighttime import wavefront_at_station1

    wf = wavefront_at_station1(model.eph_true[0], model.eph_true[1], model.target_true,
                               np.array([t1_s]))
    b = (wf.x2_m - wf.x1_m)[0]
    d1 = model.eph_ground[0].position_m(wf.t1_s)[0] - wf.x1_m[0]
    d2 = model.eph_ground[1].position_m(wf.t2_s)[0] - wf.x2_m[0]
    return float(math.cos(theta_of(wf)[0]) * np.dot(b, d2 - d1) / np.linalg.norm(b)
                 / C_M_PER_S)


@dataclass
class Spread:
    """Sample standard deviation of an error and its 95 % chi-square interval.

    Attributes
    ----------
    std : float
        ``numpy.std(x, ddof=1)``: about the sample mean (not about zero, although the
        errors' true mean is zero).
    lo, hi : float
        ``std sqrt((n - 1) / chi2.ppf(0.975, n - 1))`` and ``std sqrt((n - 1) /
        chi2.ppf(0.025, n - 1))``.
    n : int
        Number of values.
    mean : float
        The sample mean (for a bias check).
    """

    std: float
    lo: float
    hi: float
    n: int
    mean: float

    def mean_ci95(self) -> list[float]:
        """The 95 % interval of the mean: ``mean -/+ t_{0.975, n-1} std / sqrt(n)`` (the
        propagation sources are biases; their sessions differ only in the floor)."""
        from scipy.stats import t

        h = float(t.ppf(0.975, self.n - 1)) * self.std / math.sqrt(self.n)
        return [self.mean - h, self.mean + h]

    @classmethod
    def of(cls, x) -> Spread:
        """The spread of the values ``x``; all NaN (with ``n``) for fewer than two."""
        x = np.asarray(x, dtype=float)
        n = x.size
        if n < 2:
            return cls(math.nan, math.nan, math.nan, n, math.nan)
        s = float(np.std(x, ddof=1))
        a, b = chi2.ppf([0.975, 0.025], n - 1)
        return cls(s, s * math.sqrt((n - 1) / a), s * math.sqrt((n - 1) / b), n,
                   float(np.mean(x)))


def summarise(results: list[dict]) -> dict:
    """Per source: spreads of the delay error, the angle error and its delay equivalent
    ``B sin(theta) dtheta / c``, the carrier phase error; the mean SNR and formal sigmas.

    Parameters
    ----------
    results : list of dict
        :func:`run_one` outputs, any order.

    Returns
    -------
    dict
        ``{source: {...}}`` for each source with results: ``n``; :class:`Spread` of
        ``delay``, ``theta``, ``theta_as_delay`` and ``phase``, and of ``od_linear`` and
        ``od_linear_theta`` (the OD term the sessions' drawn orbit errors predict, as a delay
        and as the angle ``c x / (B sin theta)``; absent from results without
        ``od_linear_delay_s``); the means of ``snr_db``,
        ``phase_crlb_rad``, ``clock_sigma_s``, ``baseline_m`` and ``theta_rad``; and the rms
        of ``delay_sigma_s``.
    """
    out = {}
    for s in SOURCES:
        r = [x for x in results if x["source"] == s]
        if not r:
            continue
        eq = [x["theta_error_rad"] * x["baseline_m"] * math.sin(x["theta_rad"]) / C_M_PER_S
              for x in r]
        out[s] = {
            "n": len(r),
            "delay": Spread.of([x["delay_error_s"] for x in r]),
            "theta": Spread.of([x["theta_error_rad"] for x in r]),
            "theta_as_delay": Spread.of(eq),
            "phase": Spread.of([x["phase_error_rad"] for x in r]),
            "snr_db": float(np.mean([x["snr_db"] for x in r])),
            "phase_crlb_rad": float(np.mean([x["phase_crlb_rad"] for x in r])),
            "delay_sigma_s": float(np.sqrt(np.mean(np.square([x["delay_sigma_s"] for x in r])))),
            "clock_sigma_s": float(np.mean([x["clock_sigma_s"] for x in r])),
            "baseline_m": float(np.mean([x["baseline_m"] for x in r])),
            "theta_rad": float(np.mean([x["theta_rad"] for x in r])),
        }
        for k in PROPAGATION_TERMS:
            if all(f"predicted_{k}_s" in x for x in r):
                out[s][f"predicted_{k}"] = Spread.of([x[f"predicted_{k}_s"] for x in r])
        if all("od_linear_delay_s" in x for x in r):
            lin = [x["od_linear_delay_s"] for x in r]
            out[s]["od_linear"] = Spread.of(lin)
            out[s]["od_linear_theta"] = Spread.of(
                [v * C_M_PER_S / (x["baseline_m"] * math.sin(x["theta_rad"]))
                 for v, x in zip(lin, r, strict=True)])
    return out
