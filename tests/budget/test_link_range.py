"""One link range everywhere: the geometry's (issue 18 §2).

Before, ``rings scenario check``, the demo's printout and the budget's recomputation used
``[target].range_m`` while the emulator used the station-to-target distance, so an SEL1
scenario (1.5e9 m, not 1e11 m) printed an SNR 36 dB below what its recordings hold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

from rings_payload.budget.recompute import recompute, snr_per_sample
from rings_payload.cli import main
from rings_payload.emulator.model import build, link_ranges_m
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth
from rings_payload.scenario import default, dumps


def _sel1():
    return default().replace(target={"kind": "sel1"}, receiver={"model": "fast"},
                             session={"duration_s": 20.0})


@pytest.mark.parametrize("kind", ["fixed", "sel1"])
def test_the_link_range_is_the_emulators(kind):
    """The function the printouts use gives the very ranges the session model's link
    budgets hold (bit for bit), and for SEL1 they are the L1 distance, not range_m."""
    sc = default().replace(target={"kind": kind})
    ranges = link_ranges_m(sc)
    assert ranges == [b[0].range_m for b in build(sc).budgets]
    if kind == "sel1":  # L1 is 1.5e6 km from the Earth, within a GEO radius
        assert all(abs(r - 1.5e9) < 5e7 for r in ranges)
        assert sc.target.range_m == 1e11  # the field is there, and unused


def test_sel1_check_and_budget_report_what_the_recordings_hold(tmp_path):
    """The SNR per sample ``rings scenario check`` prints for each station, and the CRLB the
    budget recomputes, equal the truth of an emulated SEL1 session (printed to 0.01 dB;
    the CRLB to 1e-12 relative)."""
    sc = _sel1()
    run = generate(sc, tmp_path / "s")
    truth = Truth.load(run["truth"])
    f = tmp_path / "sel1.toml"
    f.write_text(dumps(sc))
    res = CliRunner().invoke(main, ["scenario", "check", str(f)])
    assert res.exit_code == 0, res.output
    assert "range_m, ra_deg and dec_deg are unused" in res.output
    tone = sc.tones[0].name
    for st in sc.stations:
        line = next(x for x in res.output.splitlines() if x.strip().startswith(f"link {st.id}:"))
        printed_db = float(line.split(",")[-1].split("dB")[0])
        assert abs(printed_db - truth.snr_per_sample_db[(st.id, tone)]) <= 0.005 + 1e-9
    n = sc.duration_s * sc.receiver.channel_rate_hz
    ids = [s.id for s in sc.stations]
    want = truth.crlb_phase_rad(ids, tone, int(n))
    got = recompute(sc)["snr.crlb_2min"][0]
    assert got == pytest.approx(want, rel=1e-12)
    assert 1.0 / (n * snr_per_sample(sc)) == pytest.approx(want ** 2, rel=1e-12)


def test_the_combined_snr_is_the_crlbs_harmonic_mean():
    """Two stations at different ranges: (N SNR)^-1/2 with the combined SNR equals
    sqrt(sum_j 1 / (2 N SNR_j)), the correlator's bound."""
    sc = default()
    snr = [10 ** (b[0].snr_per_sample_db / 10) for b in build(sc).budgets]
    assert not math.isclose(snr[0], snr[1], rel_tol=1e-6)  # the ranges differ by 4e7 m
    n = 1000.0
    assert math.sqrt(1 / (n * snr_per_sample(sc))) == pytest.approx(
        math.sqrt(sum(1 / (2 * n * q) for q in snr)), rel=1e-14)
    assert snr_per_sample(sc) == pytest.approx(float(np.mean(snr)), rel=1e-6)
