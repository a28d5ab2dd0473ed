"""Monte Carlo at the paper's SNR through the whole chain: the measured scatter of the
differential phase equals the CRLB, and the delay scatter equals its formal sigma.

Statistics: with n independent sessions, ``(n - 1) s^2 / sigma^2`` follows chi-square with
``n - 1`` degrees of freedom, so ``s / sigma`` must lie in
``[sqrt(chi2.ppf(0.005, n-1)/(n-1)), sqrt(chi2.ppf(0.995, n-1)/(n-1))]`` (the 99 % interval;
for n = 400 that is [0.909, 1.092]).  Seeds are fixed, so the test is deterministic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import short
from scipy.stats import chi2

from rings_payload.correlator.pipeline import correlate
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth

N_SESSIONS = 400
PAPER_SNR_DB = 4.5  # the paper's printed single-sample SNR (eq. 27), as an override


def _interval(n):
    lo, hi = chi2.ppf([0.005, 0.995], n - 1) / (n - 1)
    return math.sqrt(lo), math.sqrt(hi)


@pytest.mark.slow
def test_phase_and_delay_scatter_match_crlb_and_formal_sigma(tmp_path):
    # thermal noise is the only error source: perfect clocks
    st = [dict(vars(s), clock_offset_s=0.0, clock_rate=0.0) for s in short().stations]
    sc = short(link={"snr_override_db": PAPER_SNR_DB}, clock={"preset": "ideal"}, stations=st,
               receiver={"model": "fast"})
    phase_err, delay_err, delay_sig, crlb = [], [], [], []
    for i in range(N_SESSIONS):
        out = tmp_path / f"s{i}"
        run = generate(sc.replace(session={"seed": 1000 + i}), out)
        s = correlate([run["collection"]]).summary(Truth.load(run["truth"]))
        phase_err.append([t["diff_phase_error_rad"] for t in s["tones"]])
        crlb.append([t["crlb_rad"] for t in s["tones"]])
        delay_err.append(s["delay_error_s"])
        delay_sig.append(s["delay_sigma_s"])
        for p in out.iterdir():
            p.unlink()
        out.rmdir()
    phase_err, crlb = np.array(phase_err), np.array(crlb)
    lo, hi = _interval(N_SESSIONS)
    n = int(sc.duration_s * sc.receiver.channel_rate_hz)
    # the CRLB of the paper's eq. (28): (1/(N SNR))^(1/2) with the override SNR
    assert crlb[0, 0] == pytest.approx(math.sqrt(1 / (n * 10 ** (PAPER_SNR_DB / 10))), rel=1e-9)
    for k in range(phase_err.shape[1]):
        ratio = np.std(phase_err[:, k], ddof=1) / crlb[0, k]
        assert lo < ratio < hi, f"tone {k}: measured/CRLB = {ratio:.4f} outside [{lo}, {hi}]"
        # unbiased: the mean is within 3 standard errors of zero
        assert abs(np.mean(phase_err[:, k])) < 3 * crlb[0, k] / math.sqrt(N_SESSIONS)
    delay_err = np.array(delay_err)
    formal = math.sqrt(np.mean(np.square(delay_sig)))
    ratio = np.std(delay_err, ddof=1) / formal
    assert lo < ratio < hi, f"delay scatter / formal sigma = {ratio:.4f}"
    assert abs(np.mean(delay_err)) < 3 * formal / math.sqrt(N_SESSIONS)
    print(f"phase scatter/CRLB: {np.std(phase_err, axis=0, ddof=1) / crlb[0]}, "
          f"delay scatter/formal: {ratio:.4f}, 99 % interval [{lo:.4f}, {hi:.4f}]")
