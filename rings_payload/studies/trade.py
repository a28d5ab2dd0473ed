"""``rings trade``: what a GEO baseline needs to reach an angle accuracy -- the budget's
angle-error model swept over the design, the requirement sets that reach each target, and a
Monte Carlo through the whole chain at a few of its points (docs/trade.md).

The model is the budget's (:func:`rings_payload.budget.recompute.angle_terms_s`), paper
Sec. 4.6 with the project's terms, each computed by the project's own code::

    dtheta = c sqrt(tau_snr^2 + tau_clock^2 + tau_od^2 + tau_rel^2 + tau_plasma^2
                    + tau_iono^2 + tau_disp^2 + tau_eop^2) / (B sin theta)

* ``tau_snr``: the GLS group-delay sigma of the tone plan
  (:func:`~rings_payload.budget.recompute.snr_delay_s`), each tone's differential phase at
  its CRLB ``sqrt(sum_j 1 / (2 N SNR_j))`` with ``N = duration x channel rate`` and
  ``SNR_j`` from the link budget (EIRP, the geometry's range, G/T);
* ``tau_clock``: the predicted differential clock residual after the GNSS fit for the clock
  preset and GNSS class (:func:`~rings_payload.budget.recompute.differential_clock_residual_s`,
  the PSD integral of :mod:`rings_payload.clocks.gnss`) at the best correction interval;
* ``tau_od``: :func:`~rings_payload.budget.recompute.od_equivalent_delay_s` of the OD error
  at the geometry's theta;
* ``tau_rel``, ``tau_plasma``, ``tau_iono``: the propagation biases of the scenario's world
  (:mod:`rings_payload.budget.propagation`: what the ground's consensus model leaves of the
  relativistic light time; the solar wind's and the Earth's differential TEC through the
  design's tone plan), 0 where ``[propagation]`` is off;
* the dispersive and Earth-orientation terms as the paper prints them (not modelled;
  :data:`~rings_payload.budget.recompute.UNMODELLED_S`);
* ``B`` and ``theta`` from the scenario's true geometry at the centre of a session of the
  design's duration (:func:`~rings_payload.budget.recompute.geometry`).

A design (:class:`Design`) is the spanned bandwidth of the tone plan, the integration time,
the EIRP, the clock preset, the GNSS class, the OD error and theta.  A spanned bandwidth
other than the scenario's gets a Delta-DOR ladder (:meth:`TradeModel.plan_offsets_hz`):
tones at ``span, span / 20, span / 400, ...`` above the first tone, down to the scenario's
narrowest spacing (the rung the a-priori delay resolves), each with the first tone's power
fraction.  A ladder stage is safe when half its ambiguity exceeds 5 sigma of the stage
before it (:data:`rings_payload.correlator.ambiguity.SAFE_SIGMAS`), the clock residual
included in that sigma.

Requirement sets (:func:`requirements`): for each target, clock preset, GNSS class and
duration (the scenario's and one hour), whether the target is reachable with the other
terms at their best on the grid (100 MHz, 1 cm), the largest OD error and the smallest
span that still reach it, and what limits it.  EIRP and theta stay at the scenario's: they
belong to the spacecraft and the sky, not to the GEO design.  The cheapest change from the
scenario's design (:func:`cheapest_change`) tries one parameter, then two, then three, in
the order of :data:`COST_ORDER`.

Size: over 400 lines with its numpydoc: the model, the grid, the requirement search and
the Monte Carlo's points, which share one :class:`TradeModel` (the files and figures are
:mod:`.trade_output`).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from rings_payload.budget import montecarlo as mc
from rings_payload.budget import propagation
from rings_payload.budget.recompute import (
    TERMS,
    UNMODELLED_S,
    angle_from_terms_rad,
    comparison_sigma_s,
    differential_clock_residual_s,
    geometry,
    od_equivalent_delay_s,
    plan_delay_sigma_s,
    tone_phase_crlb_rad,
)
from rings_payload.clocks import presets as clock_presets
from rings_payload.correlator.ambiguity import SAFE_SIGMAS
from rings_payload.errors import RingsError
from rings_payload.scenario import Scenario

#: ratio of successive ladder rungs (:data:`rings_payload.budget.recompute.WIDE_PLAN_OFFSETS_HZ`)
LADDER_RATIO = 20.0
#: the sweeps (issue 18): spanned bandwidth, integration time, OD error, theta, EIRP offset
SPAN_HZ = tuple(float(x) for x in np.geomspace(1e5, 1e8, 31))
DURATION_S = tuple(float(x) for x in np.geomspace(10.0, 3600.0, 21))
OD_M = tuple(float(x) for x in np.geomspace(0.01, 100.0, 25))
THETA_DEG = tuple(float(x) for x in np.linspace(5.0, 90.0, 18))
EIRP_OFFSET_DB = tuple(float(x) for x in np.arange(-20.0, 31.0, 5.0))
#: GNSS classes swept, worst to best ('none' leaves the clock offset unobserved: no angle)
GNSS_SWEEP = ("plain", "twstt", "carrier-phase", "ideal")
#: durations of the requirement sets besides the scenario's
REQUIREMENT_DURATIONS_S = (3600.0,)
#: the order in which changes are tried, cheapest first: an operations choice (the tone
#: plan, the integration time), then the ground segment (orbit determination, time
#: transfer), then the payload's clock, then the spacecraft's transmitter
COST_ORDER = ("spanned_bw_hz", "duration_s", "od_error_m", "gnss", "clock", "eirp_dbw")
#: the longest session a Monte Carlo point may have (its cost)
MC_MAX_DURATION_S = 600.0


@dataclass(frozen=True)
class Design:
    """One point of the trade space.

    Attributes
    ----------
    spanned_bw_hz : float
        Highest minus lowest tone frequency.
    duration_s : float
        Integration time (session length).
    eirp_dbw : float
        Spacecraft EIRP, ``10 log10(tx_power_w) + tx_gain_dbi``.
    clock : str
        Clock preset (:data:`rings_payload.clocks.presets.PRESETS`).
    gnss : str
        GNSS class (:data:`rings_payload.clocks.gnss.GNSS_CLASSES`).
    od_error_m : float
        3-D rms orbit-determination error of each satellite.
    theta_rad : float or None
        The angle theta; None: the geometry's at the session's centre.
    """

    spanned_bw_hz: float
    duration_s: float
    eirp_dbw: float
    clock: str
    gnss: str
    od_error_m: float
    theta_rad: float | None = None

    def as_dict(self) -> dict:
        """The design as JSON-ready values (``theta_deg`` None for the geometry's)."""
        d = dataclasses.asdict(self)
        th = d.pop("theta_rad")
        d["theta_deg"] = None if th is None else math.degrees(th)
        return d


class TradeModel:
    """The angle-error model of one scenario, fast to evaluate at many designs.

    Parameters
    ----------
    scn : Scenario
        The base design (its tones, link, clock, OD error, receiver and geometry).

    Attributes
    ----------
    scn : Scenario
    base : Design
        The scenario's own design.
    ranges_m : list of float
        The stations' link ranges (:func:`rings_payload.emulator.model.link_ranges_m`).
    world : dict
        :func:`rings_payload.budget.propagation.world_at_centre` of the scenario: the
        relativity residual and the media's differential TEC, which every design shares
        (the plasma terms follow each design's tone plan).
    """

    def __init__(self, scn: Scenario):
        from rings_payload.emulator.model import link_ranges_m

        self.scn = scn
        self.ranges_m = link_ranges_m(scn)
        self.world = propagation.world_at_centre(scn)
        f = [t.freq_hz for t in scn.tones]
        self._f0 = f[0]
        self._offsets = [x - f[0] for x in f]
        self._span = max(f) - min(f)
        self._first_rung = min(abs(x) for x in self._offsets[1:])
        self._eirp0 = 10 * math.log10(scn.link.tx_power_w) + scn.link.tx_gain_dbi
        self.base = Design(self._span, scn.duration_s, self._eirp0, scn.clock.preset,
                           scn.clock.gnss, scn.stations[0].od_error_m)

    # ------------------------------------------------------------------ the design's parts
    def plan_offsets_hz(self, span_hz: float) -> list[float]:
        """Tone offsets from the first tone for a spanned bandwidth.

        Parameters
        ----------
        span_hz : float
            The spanned bandwidth.

        Returns
        -------
        list of float
            The scenario's own offsets at its own span; otherwise ``0`` and the rungs
            ``span / 20^k``, ``k = 0, 1, ...`` down to the first at or below the scenario's
            narrowest spacing (just ``[0, span]`` for a span at or below it).
        """
        if math.isclose(span_hz, self._span, rel_tol=1e-12):
            return list(self._offsets)
        rungs = [span_hz]
        while rungs[-1] > self._first_rung * (1 + 1e-9):
            rungs.append(rungs[-1] / LADDER_RATIO)
        return [0.0] + sorted(rungs)

    def link(self, eirp_dbw: float):
        """The scenario's ``[link]`` with ``tx_power_w`` giving ``eirp_dbw``."""
        if math.isclose(eirp_dbw, self._eirp0, abs_tol=1e-12):
            return self.scn.link
        return dataclasses.replace(
            self.scn.link, tx_power_w=10 ** ((eirp_dbw - self.scn.link.tx_gain_dbi) / 10))

    @functools.lru_cache(maxsize=4096)  # noqa: B019 -- one model per run, kept for it
    def clock_s(self, preset: str, gnss: str, duration_s: float) -> float:
        """The clock term (s): :func:`~rings_payload.budget.recompute.clock_residual_s`'s
        computation for this preset, GNSS class and duration (the scenario's own
        ``gnss_sigma_s`` only for its own class)."""
        h = clock_presets.get(preset, "clock preset").h
        sigma = comparison_sigma_s(self.scn, None if gnss == self.scn.clock.gnss else gnss)
        return differential_clock_residual_s(h, sigma, duration_s,
                                             duration_s + 2.0 * self.scn.clock.pps_margin_s)

    @functools.lru_cache(maxsize=256)  # noqa: B019
    def geometry(self, duration_s: float) -> tuple[float, float]:
        """``(baseline_m, theta_rad)`` at the centre of a session of ``duration_s``."""
        if duration_s == self.scn.duration_s:
            return geometry(self.scn)
        return geometry(self.scn.replace(session={"duration_s": duration_s}))

    # ------------------------------------------------------------------ evaluation
    @functools.lru_cache(maxsize=4096)  # noqa: B019
    def tone_plan(self, d: Design) -> tuple:
        """``(offsets_hz, freqs_hz, sigmas_rad)`` of the design's tone plan: each tone's
        differential phase CRLB (:func:`~rings_payload.budget.recompute.tone_phase_crlb_rad`,
        the scenario's power fractions for its own plan, the first tone's otherwise)."""
        fs = self.scn.receiver.channel_rate_hz
        offs = self.plan_offsets_hz(d.spanned_bw_hz)
        if offs == self._offsets:
            fr = [t.power_fraction for t in self.scn.tones]
        else:
            fr = [self.scn.tones[0].power_fraction] * len(offs)
        link = self.link(d.eirp_dbw)
        freqs = [self._f0 + x for x in offs]
        sig = [tone_phase_crlb_rad(link, f, q, d.duration_s * fs, self.ranges_m, fs)
               for f, q in zip(freqs, fr, strict=True)]
        return offs, freqs, sig

    def terms_s(self, d: Design) -> dict:
        """The delay-equivalent terms of :data:`~rings_payload.budget.recompute.TERMS` (s):
        the SNR term :func:`~rings_payload.budget.recompute.plan_delay_sigma_s` of
        :meth:`tone_plan` (what ``snr_delay_s`` gives for it), the propagation biases of
        :attr:`world` through that plan."""
        _, freqs, sig = self.tone_plan(d)
        return {"snr": plan_delay_sigma_s(freqs, sig),
                "clock": self.clock_s(d.clock, d.gnss, d.duration_s),
                "od": od_equivalent_delay_s(d.od_error_m, self.theta_rad(d)),
                **propagation.angle_terms_s(self.world, freqs, sig), **UNMODELLED_S}

    def theta_rad(self, d: Design) -> float:
        """The design's theta, or the geometry's at its session centre."""
        return self.geometry(d.duration_s)[1] if d.theta_rad is None else d.theta_rad

    def ladder_margin(self, d: Design) -> float:
        """The smallest margin (sigmas) of the ladder's stages after the first, the clock
        residual included in each stage's starting sigma (inf for two tones)."""
        offs, _, sig = self.tone_plan(d)
        var = [x * x for x in sig]
        clock = self.clock_s(d.clock, d.gnss, d.duration_s)
        stages = sorted(range(1, len(offs)), key=lambda k: abs(offs[k]))
        margin = math.inf
        for a, b in itertools.pairwise(stages):
            sig = math.hypot(math.sqrt(var[a] + var[0]) / (2 * math.pi * abs(offs[a])), clock)
            margin = min(margin, 0.5 / abs(offs[b]) / sig)
        return margin

    def evaluate(self, d: Design) -> dict:
        """One grid entry.

        Parameters
        ----------
        d : Design
            The design.

        Returns
        -------
        dict
            ``design`` (:meth:`Design.as_dict`), ``angle_nrad`` (all terms),
            ``modelled_nrad`` (SNR, clock and OD only: what the emulator can measure),
            ``terms_ns``, ``dominant`` (the largest term), ``ladder_margin_sigmas`` and
            ``ladder_safe``.
        """
        t = self.terms_s(d)
        b_m = self.geometry(d.duration_s)[0]
        th = self.theta_rad(d)
        modelled = {k: t[k] for k in ("snr", "clock", "od")}
        margin = self.ladder_margin(d)
        return {"design": d.as_dict(),
                "angle_nrad": angle_from_terms_rad(t, b_m, th) * 1e9,
                "modelled_nrad": angle_from_terms_rad(modelled, b_m, th) * 1e9,
                "terms_ns": {k: v * 1e9 for k, v in t.items()},
                "dominant": max(t, key=t.get),
                "ladder_margin_sigmas": margin, "ladder_safe": margin >= SAFE_SIGMAS}

    def angle_nrad(self, d: Design) -> float:
        """The angle error of a design (nrad), inf where its ladder is not safe."""
        e = self.evaluate(d)
        return e["angle_nrad"] if e["ladder_safe"] else math.inf

    def scenario(self, d: Design) -> Scenario:
        """The design as a scenario for the Monte Carlo (theta: the scenario's geometry).

        Parameters
        ----------
        d : Design
            The design (``theta_rad`` must be None: the sky is not a design parameter of
            the emulator here).

        Returns
        -------
        Scenario
            The base scenario with the design's tone plan, duration, transmitter power,
            clock preset and GNSS class, OD error on both satellites, the fast receiver and
            an exact a-priori target (the prior is not a term of the budget).
        """
        if d.theta_rad is not None:
            raise RingsError("a Monte Carlo point keeps the scenario's geometry (theta None)")
        offs = self.plan_offsets_hz(d.spanned_bw_hz)
        if offs == self._offsets:
            tones = [t.as_dict() for t in self.scn.tones]
        else:
            pf = self.scn.tones[0].power_fraction
            tones = [{"name": f"t{i}", "freq_hz": self._f0 + x, "power_fraction": pf}
                     for i, x in enumerate(offs)]
        st = [dict(vars(s), od_error_m=d.od_error_m) for s in self.scn.stations]
        return self.scn.replace(
            tones=tones, stations=st, session={"duration_s": d.duration_s},
            link={"tx_power_w": self.link(d.eirp_dbw).tx_power_w},
            clock={"preset": d.clock, "gnss": d.gnss}, receiver={"model": "fast"},
            target={"prior_direction_error_rad": 0.0, "prior_range_error_m": 0.0})


# ---------------------------------------------------------------------- the grid
def axes(model: TradeModel) -> dict:
    """Each swept axis and its values (the EIRP as absolute dBW)."""
    b = model.base
    return {"spanned_bw_hz": SPAN_HZ, "duration_s": DURATION_S,
            "eirp_dbw": tuple(b.eirp_dbw + x for x in EIRP_OFFSET_DB),
            "od_error_m": OD_M, "theta_rad": tuple(math.radians(x) for x in THETA_DEG)}


def grid(model: TradeModel) -> list[dict]:
    """Every grid entry (:meth:`TradeModel.evaluate`) with its ``sweep``.

    Parameters
    ----------
    model : TradeModel
        The model.

    Returns
    -------
    list of dict
        The scenario's design (``sweep`` ``"default"``); one-axis sweeps about it over
        :func:`axes`; clock preset x GNSS class (:data:`GNSS_SWEEP`); and the contour's
        spanned bandwidth x OD error (``sweep`` ``"spanned_bw_hz x od_error_m"``).
    """
    b = model.base
    out = [{"sweep": "default", **model.evaluate(b)}]
    for name, values in axes(model).items():
        out += [{"sweep": name, **model.evaluate(dataclasses.replace(b, **{name: v}))}
                for v in values]
    for c, g in itertools.product(clock_presets.PRESETS, GNSS_SWEEP):
        out.append({"sweep": "clock x gnss",
                    **model.evaluate(dataclasses.replace(b, clock=c, gnss=g))})
    for s, o in itertools.product(SPAN_HZ, OD_M):
        out.append({"sweep": "spanned_bw_hz x od_error_m",
                    **model.evaluate(dataclasses.replace(b, spanned_bw_hz=s, od_error_m=o))})
    return out


def contour(model: TradeModel) -> np.ndarray:
    """Angle error (nrad) over :data:`SPAN_HZ` x :data:`OD_M`, shape ``(len(OD_M),
    len(SPAN_HZ))``, the other terms at the scenario's values (NaN where the ladder is not
    safe)."""
    b = model.base
    z = np.empty((len(OD_M), len(SPAN_HZ)))
    for (i, o), (j, s) in itertools.product(enumerate(OD_M), enumerate(SPAN_HZ)):
        e = model.evaluate(dataclasses.replace(b, spanned_bw_hz=s, od_error_m=o))
        z[i, j] = e["angle_nrad"] if e["ladder_safe"] else np.nan
    return z


# ---------------------------------------------------------------------- requirements
def _solve_log(f, lo: float, hi: float) -> float:
    """The root of ``f`` (sign change on ``[lo, hi]``) found on a log axis."""
    return float(math.exp(brentq(lambda u: f(math.exp(u)), math.log(lo), math.log(hi),
                                 xtol=1e-10, rtol=1e-10)))


def od_error_max_m(model: TradeModel, d: Design, target_nrad: float) -> float | None:
    """The largest OD error with which ``d`` (its other terms as given) reaches the target;
    None where even 0 m does not (up to 10 km, the field's limit)."""
    def f(o):
        """Angle above the target at OD error ``o`` (nrad)."""
        return model.angle_nrad(dataclasses.replace(d, od_error_m=o)) - target_nrad
    if f(0.0) > 0:
        return None
    return 1e4 if f(1e4) <= 0 else _solve_log(f, 1e-9, 1e4)


def span_min_hz(model: TradeModel, d: Design, target_nrad: float) -> float | None:
    """The smallest spanned bandwidth on ``[SPAN_HZ[0], SPAN_HZ[-1]]`` with which ``d``
    reaches the target (the smallest grid span where it already does); None where the
    widest does not."""
    lo, hi = SPAN_HZ[0], SPAN_HZ[-1]

    def f(s):
        """Angle above the target at span ``s`` (nrad)."""
        return model.angle_nrad(dataclasses.replace(d, spanned_bw_hz=s)) - target_nrad
    if f(hi) > 0:
        return None
    if f(lo) <= 0:
        return lo
    return _solve_log(f, lo, hi)


def requirements(model: TradeModel, targets_nrad) -> list[dict]:
    """The requirement sets for each target (module docstring).

    Parameters
    ----------
    model : TradeModel
        The model.
    targets_nrad : sequence of float
        The targets.

    Returns
    -------
    list of dict
        Per target, clock preset, GNSS class (:data:`GNSS_SWEEP`) and duration (the
        scenario's, :data:`REQUIREMENT_DURATIONS_S`): ``target_nrad``, ``feasible`` (at
        the best span and OD of the grid, the ladder safe), ``od_error_max_m`` (with the
        widest span), ``spanned_bw_min_hz`` (with the smallest OD),
        ``spanned_bw_min_at_scenario_od_hz``, ``gnss_class``, ``clock``, ``duration_s``,
        ``best_nrad`` (the angle at the best span and OD), ``best_terms_ns`` (its terms),
        ``dominant`` (its largest term) and ``note``.
    """
    b = model.base
    durations = sorted({b.duration_s, *REQUIREMENT_DURATIONS_S})
    out = []
    for target, c, g, dur in itertools.product(targets_nrad, clock_presets.PRESETS,
                                               GNSS_SWEEP, durations):
        d = dataclasses.replace(b, clock=c, gnss=g, duration_s=dur)
        best = dataclasses.replace(d, spanned_bw_hz=SPAN_HZ[-1], od_error_m=OD_M[0])
        e = model.evaluate(best)
        feasible = e["ladder_safe"] and e["angle_nrad"] <= target
        clock_alone = angle_from_terms_rad(
            {"clock": model.clock_s(c, g, dur), **UNMODELLED_S},
            model.geometry(dur)[0], model.theta_rad(d)) * 1e9
        if feasible:
            note = (f"reached; at the best span and OD the {e['dominant']} term dominates "
                    f"({e['angle_nrad']:.3g} nrad)")
        elif clock_alone > target:
            note = (f"with {g} GNSS timing and the {c} clock over {dur:g} s the clock term "
                    f"alone gives {clock_alone:.3g} nrad: no tone plan or orbit reaches it")
        elif not e["ladder_safe"]:
            note = "the ladder is not safe at the widest span (too little SNR per rung)"
        else:
            note = (f"even {SPAN_HZ[-1] / 1e6:g} MHz and {OD_M[0] * 100:g} cm give "
                    f"{e['angle_nrad']:.3g} nrad ({e['dominant']} dominates)")
        out.append({
            "target_nrad": float(target), "feasible": bool(feasible),
            "od_error_max_m": od_error_max_m(model, dataclasses.replace(
                d, spanned_bw_hz=SPAN_HZ[-1]), target) if feasible else None,
            "spanned_bw_min_hz": span_min_hz(model, dataclasses.replace(
                d, od_error_m=OD_M[0]), target) if feasible else None,
            "spanned_bw_min_at_scenario_od_hz": span_min_hz(model, d, target)
            if feasible else None,
            "gnss_class": g, "clock": c, "duration_s": dur, "best_nrad": e["angle_nrad"],
            "best_terms_ns": e["terms_ns"], "dominant": e["dominant"], "note": note})
    return out


def _improving(model: TradeModel) -> dict:
    """Per axis of :data:`COST_ORDER`, the values that improve on the scenario's design,
    least change first."""
    b = model.base
    ax = axes(model)
    clocks = sorted((c for c in clock_presets.PRESETS
                     if model.clock_s(c, b.gnss, b.duration_s)
                     < model.clock_s(b.clock, b.gnss, b.duration_s)),
                    key=lambda c: -model.clock_s(c, b.gnss, b.duration_s))
    gi = GNSS_SWEEP.index(b.gnss) if b.gnss in GNSS_SWEEP else -1
    return {"spanned_bw_hz": [v for v in ax["spanned_bw_hz"] if v > b.spanned_bw_hz],
            "duration_s": [v for v in ax["duration_s"] if v > b.duration_s],
            "od_error_m": [v for v in reversed(ax["od_error_m"]) if v < b.od_error_m],
            "gnss": list(GNSS_SWEEP[gi + 1:]), "clock": clocks,
            "eirp_dbw": [v for v in ax["eirp_dbw"] if v > b.eirp_dbw]}


def cheapest_change(model: TradeModel, target_nrad: float) -> dict:
    """The cheapest change from the scenario's design that reaches ``target_nrad``.

    Parameters
    ----------
    model : TradeModel
        The model.
    target_nrad : float
        The target.

    Returns
    -------
    dict
        ``target_nrad``, ``changes`` (``{axis: value}``, empty where the design already
        reaches it; None where no change of up to three axes on the grid does),
        ``angle_nrad`` and ``dominant`` of the changed design.

    Notes
    -----
    One axis, then two, then three, each set in :data:`COST_ORDER`; within a set the
    costliest axis takes the least change that lets the cheaper ones, at their best, reach
    the target, then the next costliest, and the cheapest last.
    """
    b = model.base
    if model.angle_nrad(b) <= target_nrad:
        e = model.evaluate(b)
        return {"target_nrad": target_nrad, "changes": {}, "angle_nrad": e["angle_nrad"],
                "dominant": e["dominant"], "terms_ns": e["terms_ns"]}
    imp = {k: v for k, v in _improving(model).items() if v}

    def reach(ch: dict) -> bool:
        """The scenario's design with the changes ``ch`` reaches the target."""
        return model.angle_nrad(dataclasses.replace(b, **ch)) <= target_nrad

    def least(names: tuple, fixed: dict) -> dict | None:
        """The least changes of ``names`` (costliest first) on top of ``fixed``."""
        if not names:
            return fixed if reach(fixed) else None
        *cheaper, last = names
        for v in imp[last]:
            trial = {**fixed, last: v, **{n: imp[n][-1] for n in cheaper}}
            if reach(trial):
                return least(tuple(cheaper), {**fixed, last: v})
        return None

    order = [n for n in COST_ORDER if n in imp]
    for k in (1, 2, 3):
        for names in itertools.combinations(order, k):
            ch = least(names, {})
            if ch is not None:
                e = model.evaluate(dataclasses.replace(b, **ch))
                return {"target_nrad": target_nrad, "changes": ch,
                        "angle_nrad": e["angle_nrad"], "dominant": e["dominant"],
                        "terms_ns": e["terms_ns"]}
    return {"target_nrad": target_nrad, "changes": None, "angle_nrad": None, "dominant": None,
            "terms_ns": None}


# ---------------------------------------------------------------------- Monte Carlo
def mc_designs(model: TradeModel, entries: list[dict], targets_nrad, n_points: int) -> list:
    """The designs of the Monte Carlo checks.

    Parameters
    ----------
    model : TradeModel
        The model.
    entries : list of dict
        :func:`grid` output.
    targets_nrad : sequence of float
        The targets.
    n_points : int
        How many (at least ``len(targets_nrad)``; 0: none).

    Returns
    -------
    list of Design
        For each target the grid design (geometry's theta, ladder safe, at most
        :data:`MC_MAX_DURATION_S`) whose angle is nearest it in ratio; then the scenario's
        design; then designs whose dominant term is not yet among the chosen, nearest the
        geometric mean of the targets.
    """
    if n_points <= 0:
        return []
    cand = [e for e in entries if e["ladder_safe"] and e["design"]["theta_deg"] is None
            and e["design"]["duration_s"] <= MC_MAX_DURATION_S]

    def design(e):
        """The :class:`Design` of a grid entry."""
        d = dict(e["design"])
        d.pop("theta_deg")
        return Design(**d)

    chosen: list[tuple[Design, str]] = []

    def add(e):
        """Choose the entry's design unless it is chosen already."""
        d = design(e)
        if all(d != c for c, _ in chosen):
            chosen.append((d, e["dominant"]))

    for t in targets_nrad:
        add(min(cand, key=lambda e, t=t: abs(math.log(e["angle_nrad"] / t))))
    if len(chosen) < n_points:
        add({"design": model.base.as_dict(), "dominant": model.evaluate(model.base)["dominant"]})
    mid = math.exp(float(np.mean(np.log(list(targets_nrad)))))
    for e in sorted(cand, key=lambda e: abs(math.log(e["angle_nrad"] / mid))):
        if len(chosen) >= n_points:
            break
        if e["dominant"] not in {dom for _, dom in chosen}:
            add(e)
    for e in sorted(cand, key=lambda e: abs(math.log(e["angle_nrad"] / mid))):
        if len(chosen) >= n_points:
            break
        add(e)
    return [d for d, _ in chosen[:max(n_points, len(list(targets_nrad)))]]


def mc_tasks(model: TradeModel, designs: list, sessions: int, seed: int) -> list[dict]:
    """The Monte Carlo's sessions: ``sessions`` per design, as
    :func:`rings_payload.budget.montecarlo.run_one` tasks (``source`` ``"trade-<i>"``; the
    seed of session ``k`` of design ``i`` from ``SeedSequence(seed, spawn_key=(i, k))``)."""
    out = []
    for i, d in enumerate(designs):
        sd = model.scenario(d).to_dict()
        out += [{"source": f"trade-{i}", "k": k, "scenario": sd,
                 "seed": mc.session_seed(seed, i, k)} for k in range(sessions)]
    return out


def mc_checks(model: TradeModel, designs: list, results: list[dict]) -> list[dict]:
    """Each Monte Carlo point against the model.

    Parameters
    ----------
    model : TradeModel
        The model.
    designs : list of Design
        :func:`mc_designs` output.
    results : list of dict
        :func:`rings_payload.budget.montecarlo.run_one` outputs of :func:`mc_tasks`.

    Returns
    -------
    list of dict
        ``point`` (the design), ``analytic_nrad`` (the modelled terms: SNR, clock, OD; the
        emulator has no dispersive, Earth-orientation or plasma error), ``analytic_total_nrad``
        (all terms), ``measured_nrad`` (sample standard deviation of the theta errors),
        ``ci95`` (its chi-square 95 % interval), ``inside``, ``sessions``, ``mean_nrad``
        and ``dominant``.
    """
    out = []
    for i, d in enumerate(designs):
        th = [r["theta_error_rad"] for r in results if r["source"] == f"trade-{i}"]
        sp = mc.Spread.of(np.asarray(th) * 1e9)
        e = model.evaluate(d)
        a = e["modelled_nrad"]
        out.append({"point": d.as_dict(), "analytic_nrad": a,
                    "analytic_total_nrad": e["angle_nrad"], "measured_nrad": sp.std,
                    "ci95": [sp.lo, sp.hi], "inside": bool(sp.lo <= a <= sp.hi),
                    "sessions": sp.n, "mean_nrad": sp.mean, "dominant": e["dominant"]})
    return out


def default_point(model: TradeModel) -> dict:
    """``{"angle_nrad", "terms": {term: ns}, "design", "dominant"}`` of the scenario's
    design (equal to ``rings budget``'s recomputed ``table.angle``)."""
    e = model.evaluate(model.base)
    return {"angle_nrad": e["angle_nrad"], "terms": e["terms_ns"], "terms_unit": "ns",
            "design": e["design"], "dominant": e["dominant"],
            "modelled_nrad": e["modelled_nrad"]}


__all__ = ["TERMS", "Design", "TradeModel", "axes", "cheapest_change", "contour",
           "default_point", "grid", "mc_checks", "mc_designs", "mc_tasks", "requirements"]
