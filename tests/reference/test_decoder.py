"""The reference decoder (written from the documents alone) against ``rings correlate``.

Each case makes a session with the CLI (``rings demo``, or ``rings generate`` on a variant
of the default scenario, then ``rings correlate``); ``decoder.decode`` decodes the same
recordings from the specification.  ``result.h5`` is read here only, for the comparison.

Every case is in the vacuum (``[propagation]`` off): the decoder implements the Newtonian
a priori that ``rings:time.light_time = "newtonian"`` states, not the consensus model.
"""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import decoder
import h5py
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
EXTRA_TONE = '[[tones]]\nname = "tone2m"\nfreq_hz = 32.002e9\n\n[receiver]'
#: case: scenario keys replaced in `rings scenario default`, text added (None: `rings demo`)
CASES = {
    "demo": None,
    "demo-seed7": None,
    # firmware receiver, frames lost on the link (captures, global index jumps) and a
    # clock time step at the second station (the jump search of step 2)
    "faults": ({"duration_s": "30.0", "pps_margin_s": "200.0"},
               "\n[faults]\nframe_drop_probability = 0.05\nclock_step_s = 5e-8\n"
               "clock_step_at_s = 12.0\n"),
    # fast receiver (the quadratic NCO), a moving target (SEL1), a two-stage ladder, an
    # OCXO whose window is clipped to the session
    "fast-sel1": ({"duration_s": "30.0", "model": '"fast"', "kind": '"sel1"',
                   "preset": '"ocxo"', "gnss": '"carrier-phase"'}, ""),
}


def _cli(*args) -> str:
    """Run ``python cli.py ARGS`` from the checkout; its stdout."""
    return subprocess.run([sys.executable, str(REPO / "cli.py"), *args], check=True,
                          capture_output=True, text=True).stdout


def _vacuum(text: str) -> str:
    """The scenario text with its ``[propagation]`` section dropped (the vacuum)."""
    return re.sub(r"^\[propagation\].*?(?=^\[|\Z)", "", text, flags=re.M | re.S)


def _make(case: str, tmp: Path) -> Path:
    """Write the case's recordings and ``result.h5``; return their folder."""
    text = _vacuum(_cli("scenario", "default"))
    if CASES[case] is None:
        (tmp / "vacuum.toml").write_text(text)
        _cli("demo", "--scenario", str(tmp / "vacuum.toml"), "--out", str(tmp / "demo"),
             "--quiet", *(("--seed", "7") if "seed7" in case else ()))
        return tmp / "demo"
    keys, extra = CASES[case]
    for key, value in keys.items():
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, key
    if case == "fast-sel1":
        text = text.replace("[receiver]", EXTRA_TONE, 1)
    (tmp / "scenario.toml").write_text(text + extra)
    rec = tmp / "rec"
    _cli("generate", str(tmp / "scenario.toml"), "--out", str(rec), "--quiet")
    _cli("correlate", str(rec / "paper-default.sigmf-collection"), "--out",
         str(rec / "result.h5"), "--quiet")
    return rec


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Per case: the decoder's result, the correlator's summary, its per-channel attrs."""
    h_by_clock = {p["name"]: p["h"] for p in json.loads(_cli("clock", "presets", "--json"))}
    out = {}
    for case in CASES:
        tmp = _make(case, tmp_path_factory.mktemp(case))
        mine = decoder.decode(tmp / "paper-default.sigmf-collection", h_by_clock)
        with h5py.File(tmp / "result.h5", "r") as f:
            summary = json.loads(f.attrs["summary_json"])
            chan = {(j, t["name"]): dict(f["tones"][t["name"]][st].attrs)
                    for t in summary["tones"] for j, st in enumerate(summary["stations"])}
        out[case] = (mine, summary, chan)
    return out


@pytest.mark.parametrize("case", CASES)
def test_delay_matches_correlate(runs, case):
    """The decoded delay is rings correlate's, within 0.2 formal sigma and 1 ps."""
    mine, ref, _ = runs[case]
    sigma = ref["delay_sigma_s"]
    diff = mine["delay_s"] - ref["delay_s"]
    assert abs(diff) < 0.2 * sigma, (diff, sigma)
    # The same formulas on the same samples: what is left is float64 rounding, ~1e-8 rad
    # of differential phase, 2e-14 s at 100 kHz spacing.  1 ps (7e-4 sigma in the demo)
    # still shows a wrong sign, a missed term or an epoch off by a microsecond.
    assert abs(diff) < 1e-12, diff


@pytest.mark.parametrize("case", CASES)
def test_epochs_and_apriori(runs, case):
    """The epochs t1, t2', the a-priori delay and the baseline agree."""
    mine, ref, _ = runs[case]
    # The epochs: a fixed point of the light-time model, without noise; 1 ns is far above
    # their ~1e-14 s float64 rounding, far below the 70 ms a wrong reading of step 3 gives.
    assert abs(mine["t1_s"] - ref["t1_s"]) < 1e-9
    assert abs(mine["t2_s"] - ref["t2_s"]) < 1e-9
    # The a-priori delay, a difference of two light times: 1 ps (0.3 mm of path) against
    # its ~1e-14 s rounding; a wrong model (no light-time iteration, linear interpolation)
    # is off by far more.
    assert abs(mine["apriori_delay_s"] - ref["apriori_delay_s"]) < 1e-12
    assert abs(mine["baseline_m"] - ref["baseline_m"]) < 1e-3  # 1 mm of 84 000 km


@pytest.mark.parametrize("case", CASES)
def test_clock_estimates(runs, case):
    """The clock fit of step 2 (window, comparisons, x_hat, rate, jump) agrees."""
    mine, ref, _ = runs[case]
    for a, b in zip(mine["clocks"], ref["clock_estimate"], strict=True):
        assert a["station"] == b["station"]
        assert a["comparisons"] == b["comparisons"]
        assert a["window_s"] == pytest.approx(b["window_s"], rel=1e-12)  # one of 60, exactly
        # x_hat at the epoch: 1 % of its formal sigma (sigma_s / sqrt(K): 0.13 ns for a
        # plain receiver over 571 s) is 1.3 ps; half a timestamp LSB (0.06 ns), the one
        # documented bias, is ~50 times that.
        assert abs(a["x_hat_s"] - b["x_hat_s"]) < 0.01 * b["sigma_offset_s"]
        # the rate: 1e-15 s/s moves x_hat by < 0.3 ps over half a 570 s window
        assert abs(a["rate"] - b["rate"]) < 1e-15
        assert (a["jump"] is None) == (b["jump"] is None)
        if b["jump"] is not None:
            tj, kind, size = a["jump"]
            assert (tj, kind) == (b["jump"]["t_s"], b["jump"]["kind"])
            assert abs(size - b["jump"]["size"]) < 0.01 * b["sigma_offset_s"]
    if case == "faults":  # the case must exercise what it is there for
        assert ref["clock_estimate"][1]["jump"] is not None
        assert any(d["masked_s"] for d in ref["data_loss"])


@pytest.mark.parametrize("case", CASES)
def test_formal_sigma_and_tone_phases(runs, case):
    """Formal sigma, SNRs, tone phases and the ladder agree."""
    mine, ref, chan = runs[case]
    # The formal sigma is exact arithmetic on the same segment sums: 1e-4 relative (0.14 ps
    # in the demo).  A light time computed naively in float64 (|X_j - X_T| of 1e11 m,
    # rounded to ~5e-14 s = 0.01 rad per sample at 32 GHz) already moves it by ~4e-4, the
    # measured SNR by ~7e-4.
    assert mine["delay_sigma_s"] == pytest.approx(ref["delay_sigma_s"], rel=1e-4)
    names = mine["tone_names"]
    for (j, k), tone in mine["tones"].items():
        attrs = chan[(j, names[k])]
        assert tone["snr"] == pytest.approx(attrs["snr_per_sample"], rel=2e-4)
        assert np.sqrt(tone["var"]) == pytest.approx(attrs["sigma_rad"], rel=1e-4)
    # Each tone's differential phase phi_1(t1) - phi_2(t2') (step 6 at both stations):
    # 1e-4 rad is 0.5 fs at 32 GHz and a sixth of the demo's phase sigma; the phase of one
    # station alone is not compared (it holds the rounding of tau_ref, ~0.01 rad).
    for t in ref["tones"]:
        k = next(k for k, n in names.items() if n == t["name"])
        dphi = mine["tones"][(0, k)]["phase"] - mine["tones"][(1, k)]["phase"]
        assert abs(decoder.wrap(dphi - t["diff_phase_rad"])) < 1e-4
    for i, (a, b) in enumerate(zip(mine["ladder"], ref["ambiguity_ladder"], strict=True)):
        assert a["spacing_hz"] == b["spacing_hz"] and a["safe"] == b["safe"]
        # The first stage's margin is geometry only (the prior sigma, B sigma_dir and the
        # OD sigmas): 1e-12 relative tells step 9's baseline at t1, |X2(t1) - X1(t1)|,
        # from the product's baseline_m, |X2(t2') - X1(t1)| (1 mm, 1.3e-11, longer).
        # Later stages divide by the previous stage's sigma: 1e-4, as the formal sigma.
        assert a["margin_sigmas"] == pytest.approx(b["margin_sigmas"], rel=1e-4 if i else 1e-12)
        assert abs(a["delay_s"] - b["delay_s"]) < 1e-12
        assert a["sigma_s"] == pytest.approx(b["sigma_s"], rel=1e-4)


def test_agreement_is_not_trivial(runs):
    """The match is not the a-priori model, nor anything common to two sessions."""
    (m0, r0, _), (m7, r7, _) = runs["demo"], runs["demo-seed7"]
    for mine, ref in ((m0, r0), (m7, r7)):  # the delay is 5.5 and 9 sigma from a-priori
        assert abs(mine["delay_s"] - mine["apriori_delay_s"]) > 3 * ref["delay_sigma_s"]
    # the other seed's correlation would fail the 0.2-sigma test (1.7 sigma apart)
    assert abs(m0["delay_s"] - r7["delay_s"]) > 0.2 * r7["delay_sigma_s"]
    assert abs(m7["delay_s"] - r0["delay_s"]) > 0.2 * r0["delay_sigma_s"]


def test_decoder_imports_nothing_of_the_project():
    """decoder.py imports only the standard library, numpy and scipy."""
    tree = ast.parse(Path(decoder.__file__).read_text())
    names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
             for a in n.names}
    names |= {n.module.split(".")[0] for n in ast.walk(tree)
              if isinstance(n, ast.ImportFrom) and n.module}
    assert names <= {"__future__", "json", "dataclasses", "pathlib", "numpy", "scipy"}, names
