"""The ground's a-priori model, built only from what the recordings carry.

From each station's ``rings:ephemeris`` (its orbit as the ground knows it, OD error included)
and the ``rings:target_apriori`` trajectory, the ground forms the same kind of delay model the
payload's predicts came from (:class:`~rings_payload.geometry.delaypoly.DelayPolynomial`,
relative to a common reference) and the alignment of the two stations: station 2's reception
``t2'`` of the wavefront that station 1 received at ``t1`` according to the a-priori model,
``t2' - dtau_2(t2') = t1 - dtau_1(t1)`` (equal a-priori emission times), and the a-priori
differential delay of such a pair with ``t2'`` rounded to float64
(:meth:`GroundModel.apriori_delay_s`: ``t1 - t2'`` alone carries that rounding, up to 3.6e-15 s
at 60 s, 0.7 mrad at 32 GHz).
"""

from __future__ import annotations

import numpy as np

from rings_payload.constants import C_M_PER_S
from rings_payload.correlator.consensus import TERMS, ConsensusModel
from rings_payload.geometry.delaypoly import DelayPolynomial, pair_delay_s, reception_times
from rings_payload.geometry.lighttime import DelayReference, relative_delay_s
from rings_payload.geometry.orbits import TableEphemeris
from rings_payload.geometry.target import TabulatedTarget
from rings_payload.geometry.timebase import parse_utc

#: the ground's delay models: name -> the consensus terms applied (None: Newtonian, geocentric)
GROUND_MODELS = {"consensus": TERMS, "no-shapiro": ("geometry",), "newtonian": None}


class GroundModel:
    """The ground's a-priori geometry of a baseline, from the recordings' metadata only.

    Parameters
    ----------
    metas : list of dict
        The SigMF ``global`` objects of one recording per station, the reference station
        (station 1) first; ``rings:ephemeris`` is read from each, ``rings:target_apriori``
        from the first.
    t_lo_s, t_hi_s : float
        The span of reception times the delay models cover, s from the epoch.
    model : str, optional
        One of :data:`GROUND_MODELS`: ``"consensus"`` (default) the relativistic model of
        :mod:`.consensus`; ``"no-shapiro"`` it without the gravitational delay;
        ``"newtonian"`` the geocentric Newtonian light time
        (:func:`~rings_payload.geometry.lighttime.relative_delay_s`) alone.

    Attributes
    ----------
    eph : list of TableEphemeris
        Each station's orbit as the ground knows it (Hermite interpolation of the table).
    prior : TabulatedTarget
        The a-priori target trajectory, at emission times.
    prior_direction_sigma_rad, prior_range_sigma_m : float
        The prior's 1-sigma errors as the metadata declares them (0 where absent).
    od_sigma_m : list of float
        Each station's declared 1-sigma 3-D orbit error (``rings:ephemeris.sigma_m``).
    delay : list of DelayPolynomial
        Per station ``j``: ``dtau_j(t) = tau_j(t) - tau_ref``, the light time from the
        prior target to station ``j`` for a reception at true time ``t``, relative to the
        common reference ``tau_ref`` (station 1 receiving at ``t = 0``,
        :meth:`~rings_payload.geometry.lighttime.DelayReference.at`).

    Notes
    -----
    The models are functions of *true* reception time (the ephemerides' time); a station
    time ``T`` is converted first with the station's clock estimate, ``t = T - x_hat(T)``.
    """

    def __init__(self, metas: list[dict], t_lo_s: float, t_hi_s: float,
                 model: str = "consensus"):
        """``metas``: the global objects of one recording per station, reference first."""
        self.eph = []
        for g in metas:
            e = g["rings:ephemeris"]
            self.eph.append(TableEphemeris(e["t_s"], e["pos_m"], e["vel_m_per_s"]))
        ta = metas[0]["rings:target_apriori"]
        self.prior = TabulatedTarget(ta["t_s"], ta["pos_m"], ta["vel_m_per_s"])
        self.prior_direction_sigma_rad = float(ta.get("direction_sigma_rad", 0.0))
        self.prior_range_sigma_m = float(ta.get("range_sigma_m", 0.0))
        self.od_sigma_m = [float(g["rings:ephemeris"].get("sigma_m", 0.0)) for g in metas]
        ref = DelayReference.at(self.eph[0], self.prior, 0.0)
        self.model = model
        self.newtonian = [
            DelayPolynomial.fit(lambda t, e=e: relative_delay_s(e, self.prior, ref, t),
                                t_lo_s, t_hi_s)
            for e in self.eph
        ]
        tm = metas[0].get("rings:time", {})
        terms = GROUND_MODELS[model]
        if tm.get("light_time", "newtonian") == "newtonian":  # the vacuum world, older files
            terms = None
        if terms is None:
            self.delay = self.newtonian
            return
        cm = ConsensusModel(parse_utc(tm["epoch_utc"]),
                            t_lo_s - ref.tau_s - 120.0, t_hi_s + 60.0, terms)
        tau_ref = cm.light_time_s(self.eph[0], self.prior, 0.0)[0]
        self.delay = [
            DelayPolynomial.fit(lambda t, e=e: cm.relative_delay_s(e, self.prior, tau_ref, t),
                                t_lo_s, t_hi_s)
            for e in self.eph
        ]

    def relativistic_correction_s(self, t1_s: float) -> float:
        """The ground model's a-priori delay minus the Newtonian one at ``t1_s`` (s).

        Parameters
        ----------
        t1_s : float
            Station 1's reception time (true, s from the epoch).

        Returns
        -------
        float
            ``(t1 - t2')_model - (t1 - t2')_newtonian``, each pair of the same a-priori
            emission under its own model (0 for ``"newtonian"``): what the measured delay
            loses before the Newtonian angle inversion
            (:func:`~rings_payload.geometry.angle.solve_theta`).
        """
        if self.delay is self.newtonian:
            return 0.0
        return pair_delay_s(self.delay, t1_s) - pair_delay_s(self.newtonian, t1_s)

    def t2_of(self, t1_s):
        """Station-2 reception time of the wavefront station 1 received at ``t1_s``.

        Parameters
        ----------
        t1_s : float or array_like
            True reception times at station 1, s from the epoch.

        Returns
        -------
        float or ndarray
            ``t2'`` with ``t2' - dtau_2(t2') = t1 - dtau_1(t1)`` (the same a-priori
            emission time), a float for a scalar ``t1_s``, else an array of its shape.

        Notes
        -----
        Fixed-point iteration ``u <- dtau_2(t1 + u) - dtau_1(t1)`` from ``u = 0``, 5 steps
        (:func:`~rings_payload.geometry.delaypoly.reception_times`); it contracts by
        ``|d dtau_2 / dt|`` (~1e-5) per step.  ``t1 - t2'`` is the a-priori differential
        delay.
        """
        t = np.ascontiguousarray(np.atleast_1d(np.asarray(t1_s, dtype=float)).ravel())
        a, b = self.delay
        out = np.empty(t.size)
        reception_times(t, a.t_lo_s, a.h_s, a.tau0_s, a.coef, b.t_lo_s, b.h_s, b.tau0_s,
                        b.coef, 5, out)
        return float(out[0]) if np.ndim(t1_s) == 0 else out.reshape(np.shape(t1_s))

    def apriori_delay_s(self, t1_s: float, t2_s: float) -> float:
        """The a-priori differential delay at ``t1_s``, exact for a rounded ``t2_s``.

        Parameters
        ----------
        t1_s : float
            Station 1's true reception time, s from the epoch.
        t2_s : float
            Station 2's reception of the same a-priori wavefront as a float64
            (:meth:`t2_of`): rounded to its ulp, 7.1e-15 s for ``32 <= t2 < 64`` s.

        Returns
        -------
        float
            ``tau_ap = t1 - t2*``, ``t2*`` the exact solution of ``t2* - dtau_2(t2*) = t1 -
            dtau_1(t1)``: ``(t1 - t2) - eps / g`` with the emission-time mismatch of the pair
            as given, ``eps = (t1 - t2) - (dtau_1(t1) - dtau_2(t2))``, and ``g = 1 - d
            dtau_2 / dt`` at ``t2``.

        Notes
        -----
        ``t1 - t2`` itself is exact in float64 but carries ``t2``'s rounding: the delay it
        gives is off by up to half an ulp of ``t2`` while the tone phases are measured at
        ``t2`` against ``dtau_2(t2)``, a pair whose a-priori emissions differ by ``eps``.
        A differential phase ``D = 2 pi f (g (tau_ap - tau) ...)`` referred to ``t1 - t2``
        is then off by ``-2 pi f eps`` (3.7e-4 rad, 0.6 CRLB, in the default 120 s session;
        growing with the epochs' ulp, so with session length).  ``eps`` is a difference of
        two small delays (``dtau_1`` ~1e-3 s, ``dtau_2`` ~0.14 s, each ~3e-17 s in float64);
        one step of the linearisation ``t2* = t2 + eps / g`` leaves ``eps^2`` times
        ``d^2 dtau_2 / dt^2`` (~1e-9 s^-1): ~1e-38 s.
        """
        t1, t2 = float(t1_s), float(t2_s)
        a, b = self.delay
        eps = (t1 - t2) - (float(a(t1)[0]) - float(b(t2)[0]))
        return (t1 - t2) - eps / (1.0 - self.delay_rate(1, t2))

    def delay_rate(self, j: int, t_s: float) -> float:
        """Rate of station ``j``'s a-priori delay, ``d dtau_j / dt`` at true time ``t_s``.

        Parameters
        ----------
        j : int
            Station index (0: the reference station).
        t_s : float
            True reception time, s from the epoch.

        Returns
        -------
        float
            s/s: the light time's rate of change (the target's range rate seen from the
            station, over c).
        """
        return float(self.delay[j](t_s, deriv=1)[0])

    def baseline_m(self, t_s: float) -> float:
        """The a-priori baseline length ``|X_2(t) - X_1(t)|``, m.

        Parameters
        ----------
        t_s : float
            Time of both positions (the same instant, not the wavefront-aligned pair).

        Returns
        -------
        float
        """
        return float(np.linalg.norm(self.eph[1].position_m(t_s) - self.eph[0].position_m(t_s)))

    def apriori_delay_sigma_s(self, t_s: float) -> float:
        """1-sigma of the a-priori differential delay (prior direction and OD errors).

        Parameters
        ----------
        t_s : float
            Time of the baseline (:meth:`baseline_m`).

        Returns
        -------
        float
            ``sqrt((B sigma_dir)^2 + sigma_od,1^2 + sigma_od,2^2) / c``, s.

        Notes
        -----
        Each station's whole 3-D orbit sigma counts as range error (not only its
        line-of-sight part), and a direction error ``sigma_dir`` moves the differential
        range by up to ``B sigma_dir``; the prior's range error is not included.  The
        tone correlator seeds the ambiguity ladder with it
        (:func:`~rings_payload.correlator.ambiguity.solve_group_delay`).
        """
        b = self.baseline_m(t_s)
        var = (b * self.prior_direction_sigma_rad) ** 2 + sum(s * s for s in self.od_sigma_m)
        return float(np.sqrt(var)) / C_M_PER_S

