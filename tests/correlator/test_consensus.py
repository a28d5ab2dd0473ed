"""The ground's consensus model through the whole chain: the delay observable does not depend
on the a priori (the tone phases are measured against it and added back), the angle does:
dropping the model's Shapiro term moves theta by the Sun's and Earth's differential delay
times d theta / d delay; and a dispersive medium moves the group delay by K dTEC/(c f_a f_b)."""

import pytest
from conftest import noise_off

from rings_payload.constants import C_M_PER_S, K_PLASMA_M3_PER_S2
from rings_payload.correlator.consensus import ConsensusModel
from rings_payload.correlator.pipeline import correlate
from rings_payload.emulator.model import PROPAGATION_OFF, PROPAGATION_WORLD, build
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth
from rings_payload.geometry.delaypoly import DelayPolynomial, pair_delay_s


def _run(tmp_path, scn, **kw):
    generate(scn, tmp_path)
    coll = sorted(str(p) for p in tmp_path.glob("*.sigmf-collection"))
    return correlate(coll, **kw), Truth.load(tmp_path / "truth.h5")


def test_dropping_shapiro_biases_theta_not_delay(tmp_path):
    """Noise off, the default geometry: the consensus model's delay error is < 1 ps and its
    angle error < 0.01 of the angle sigma at the 1.39 ns delay sigma; without its Shapiro term
    the delay is the same (to 0.1 ps: the a priori only refers the phases) and theta moves by
    -|d theta/d delay| x 4.41 ns."""
    # relativity gives the GEO clocks their proper time and 1PPS comparisons: exact ones,
    # latched with 32 fraction bits, so the clock fit adds nothing (16 bits add ~1 ps)
    scn = noise_off(timestamp_frac_bits=32).replace(
        propagation=PROPAGATION_WORLD, clock={"preset": "ideal", "gnss": "ideal"})
    generate(scn, tmp_path)
    coll = sorted(str(p) for p in tmp_path.glob("*.sigmf-collection"))
    tr = Truth.load(tmp_path / "truth.h5")
    full = correlate(coll)
    no = correlate(coll, ground_model="no-shapiro")
    dt = float(tr.delay_at(full.t1_s))
    assert abs(full.solution.delay_s - dt) < 1e-12
    assert abs(no.solution.delay_s - full.solution.delay_s) < 1e-13
    slope = full.theta_sigma_rad / full.solution.sigma_s  # |d theta / d delay|
    assert abs(full.theta_rad - float(tr.theta_at(full.t1_s))) < 0.01 * slope * 1.39e-9
    m = build(scn)
    cm_full = ConsensusModel(scn.epoch, -600.0, 80.0)
    cm_no = ConsensusModel(scn.epoch, -600.0, 80.0, terms=("geometry",))
    d = []
    for cm in (cm_full, cm_no):
        ref = cm.light_time_s(m.eph_ground[0], m.target_prior, 0.0)[0]
        polys = [DelayPolynomial.fit(
            lambda t, e=e, cm=cm, ref=ref: cm.relative_delay_s(e, m.target_prior, ref, t),
            full.t1_s - 2, full.t1_s + 2) for e in m.eph_ground]
        d.append(pair_delay_s(polys, full.t1_s))
    shapiro = d[0] - d[1]
    assert shapiro == pytest.approx(4.41e-9, abs=0.05e-9)
    assert no.theta_rad - full.theta_rad == pytest.approx(-slope * shapiro, rel=0.01)


def test_plasma_moves_the_group_delay_by_the_dispersion_law(tmp_path):
    """S band (2.3 GHz carrier, a tone 100 kHz above), solar wind x10, noise off: the group
    delay minus the vacuum session's is K (TEC_1 - TEC_2) / (c f_a f_b) (the phase slope of
    tau_phase = -K TEC / (c f^2) between the two tones), here ~0.19 ns, to 1 %."""
    tones = [dict(name="c", freq_hz=2.3e9), dict(name="t", freq_hz=2.3001e9)]
    base = noise_off().replace(tones=tones)
    on = base.replace(propagation={**PROPAGATION_OFF, "solar_plasma_scale": 10.0})
    off = base.replace(propagation=PROPAGATION_OFF)
    (tmp_path / "on").mkdir()
    (tmp_path / "off").mkdir()
    r_on, _ = _run(tmp_path / "on", on)
    r_off, _ = _run(tmp_path / "off", off)
    m = build(on)
    t = r_on.t1_s
    dtec = float(m.media.tec_m2(0, t) - m.media.tec_m2(1, t))
    want = K_PLASMA_M3_PER_S2 * dtec / (C_M_PER_S * 2.3e9 * 2.3001e9)
    got = r_on.solution.delay_s - r_off.solution.delay_s
    assert abs(want) > 0.1e-9
    assert got == pytest.approx(want, rel=0.01)
