"""The ground's a-priori model: the differential delay of a pair of float64 epochs."""

from __future__ import annotations

import numpy as np
from conftest import noise_off

from rings_payload.correlator.pipeline import setup
from rings_payload.emulator.session import generate
from rings_payload.geometry.lighttime import wavefront_at_station1

#: 0.05 CRLB of the default 120 s session's differential phase (6.2e-4 rad) at 32 GHz, in
#: delay: 3.1e-5 rad / (2 pi 32 GHz).  What the a-priori delay may leave: two light times in
#: split precision (~1e-8 m, 3e-17 s each, geometry.lighttime), the Chebyshev series' sum
#: (~3e-17 s at 0.14 s) and the reference wavefront's own (~4e-17 s): ~1.3e-16 s.
TOL_S = 1.5e-16


def test_apriori_delay_is_exact_for_rounded_epochs(tmp_path):
    """``t1 - t2'`` carries ``t2'``'s float64 rounding (half an ulp: 3.6e-15 s at 60 s,
    1.4e-14 s at 128 s; at 32 GHz 0.7 and 2.8 mrad, 1.2 and 4.5 CRLB of the default
    session): the delay the tone phases at ``t1`` and ``t2'`` are referred to is not it.
    :meth:`GroundModel.apriori_delay_s` is, against an independent light-time solution of
    the same a-priori geometry (:func:`wavefront_at_station1`), over a 240 s span."""
    run = generate(noise_off().replace(session={"duration_s": 240.0}), tmp_path)
    gm = setup([run["collection"]], None, 1, carriers_only=True).gm
    t1 = np.linspace(5.0, 235.0, 47)
    t2 = gm.t2_of(t1)
    ref = wavefront_at_station1(gm.eph[0], gm.eph[1], gm.prior, t1).delay_s
    new = np.array([gm.apriori_delay_s(a, b) for a, b in zip(t1, t2, strict=True)]) - ref
    old = (t1 - t2) - ref
    assert np.max(np.abs(new)) < TOL_S, np.max(np.abs(new))
    # before: the rounding of t2' (measured 1.39e-14 s at most over these epochs)
    assert np.max(np.abs(old)) > 10 * TOL_S
    assert np.all(np.abs(old) <= 0.5 * np.spacing(t2) + TOL_S)
