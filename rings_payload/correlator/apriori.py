"""The ground's a-priori model, built only from what the recordings carry.

From each station's ``rings:ephemeris`` (its orbit as the ground knows it, OD error included)
and the ``rings:target_apriori`` trajectory, the ground forms the same kind of delay model the
payload's predicts came from (:class:`~rings_payload.geometry.delaypoly.DelayPolynomial`,
relative to a common reference) and the alignment of the two stations: station 2's reception
``t2'`` of the wavefront that station 1 received at ``t1`` according to the a-priori model,
``t2' - dtau_2(t2') = t1 - dtau_1(t1)`` (equal a-priori emission times).
"""

from __future__ import annotations

import numpy as np

from rings_payload.constants import C_M_PER_S
from rings_payload.geometry.delaypoly import DelayPolynomial, reception_times
from rings_payload.geometry.lighttime import DelayReference, relative_delay_s
from rings_payload.geometry.orbits import TableEphemeris
from rings_payload.geometry.target import TabulatedTarget


class GroundModel:
    def __init__(self, metas: list[dict], t_lo_s: float, t_hi_s: float):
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
        self.delay = [
            DelayPolynomial.fit(lambda t, e=e: relative_delay_s(e, self.prior, ref, t),
                                t_lo_s, t_hi_s)
            for e in self.eph
        ]

    def t2_of(self, t1_s):
        """Station-2 reception time of the wavefront station 1 received at ``t1_s`` (a float,
        or an array of them)."""
        t = np.ascontiguousarray(np.atleast_1d(np.asarray(t1_s, dtype=float)).ravel())
        a, b = self.delay
        out = np.empty(t.size)
        reception_times(t, a.t_lo_s, a.h_s, a.tau0_s, a.coef, b.t_lo_s, b.h_s, b.tau0_s,
                        b.coef, 5, out)
        return float(out[0]) if np.ndim(t1_s) == 0 else out.reshape(np.shape(t1_s))

    def delay_rate(self, j: int, t_s: float) -> float:
        return float(self.delay[j](t_s, deriv=1)[0])

    def baseline_m(self, t_s: float) -> float:
        return float(np.linalg.norm(self.eph[1].position_m(t_s) - self.eph[0].position_m(t_s)))

    def apriori_delay_sigma_s(self, t_s: float) -> float:
        """1-sigma of the a-priori differential delay (prior direction and OD errors)."""
        b = self.baseline_m(t_s)
        var = (b * self.prior_direction_sigma_rad) ** 2 + sum(s * s for s in self.od_sigma_m)
        return float(np.sqrt(var)) / C_M_PER_S
