"""The ground correlator against truth: noise off, quantisation-limited, mismatched sets."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import noise_off, short

from rings_payload.constants import C_M_PER_S
from rings_payload.correlator.pipeline import correlate
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth
from rings_payload.errors import RecordingError


def _summary(run):
    return correlate([run["collection"]]).summary(Truth.load(run["truth"]))


def test_noise_off_recovers_delay_and_angle(noiseless_run):
    s = _summary(noiseless_run)
    assert abs(s["delay_error_s"]) < 1e-12  # < 1 ps
    assert abs(s["theta_error_rad"]) < 1e-11
    # the a-priori model was wrong by the prior's 5e-8 rad: the estimate moved from it
    assert abs(s["apriori_delay_s"] - s["delay_true_s"]) > 1e3 * abs(s["delay_error_s"])
    assert s["ambiguity_safe"]


def test_noise_off_sel1_target(tmp_path):
    """SEL1 moves (~300 m/s) during the light time: the per-sample light-time solution and
    the near-field angle still hold to the same precision."""
    run = generate(noise_off().replace(target={"kind": "sel1"}), tmp_path)
    s = _summary(run)
    assert abs(s["delay_error_s"]) < 1e-12
    assert abs(s["theta_error_rad"]) < 1e-11


def test_ci16_noise_off_is_limited_by_quantisation_theory(tmp_path):
    """With thermal noise off, ci16 rounding noise (1/12 LSB^2 per component) is all that is
    left; the delay scatter must follow from it."""
    sc = noise_off(output_datatype="ci16_le")
    run = generate(sc, tmp_path)
    s = _summary(run)
    rx = sc.receiver
    amp_lsb = rx.agc_rms_fraction * 32767 * math.sqrt(2.0)  # AGC: tone RMS = fraction FS
    snr_q = amp_lsb**2 / (2.0 / 12.0)
    n = int(sc.duration_s * rx.channel_rate_hz)
    df = sc.tones[1].freq_hz - sc.tones[0].freq_hz
    sigma_pred = math.sqrt(2 * 1.0 / (n * snr_q)) / (2 * math.pi * df)
    assert 0.8 < s["delay_sigma_s"] / sigma_pred < 1.25
    assert abs(s["delay_error_s"]) < 5 * sigma_pred


def test_default_run_is_consistent_with_its_sigma(default_run):
    s = _summary(default_run)
    assert abs(s["delay_error_s"]) < 5 * s["delay_sigma_s"]
    # formal phase sigma at the link-budget SNR equals the CRLB (1/(N SNR))^(1/2)
    assert s["tone_phase_sigma_rad"] == pytest.approx(s["tone_phase_crlb_rad"], rel=0.05)
    # angle sigma: c sigma_tau / (B sin theta)
    assert s["theta_sigma_rad"] == pytest.approx(
        C_M_PER_S * s["delay_sigma_s"] / (s["baseline_m"] * math.sin(s["theta_rad"])), rel=1e-3)


def test_ambiguity_ladder_with_wide_tones(tmp_path):
    """A Delta-DOR style plan (carrier, 100 kHz, 1 MHz, 10 MHz): each stage resolves the next
    and the final sigma scales with the widest spacing."""
    tones = [{"name": n, "freq_hz": 32e9 + d, "power_fraction": 1.0}
             for n, d in (("c", 0.0), ("t100k", 1e5), ("t1m", 1e6), ("t10m", 1e7))]
    # a 10 MHz span would need a 20+ Msps ADC in the firmware model: the fast receiver here
    run = generate(short(tones=tones, link={"snr_override_db": 4.5},
                         receiver={"model": "fast"}), tmp_path)
    s = _summary(run)
    assert [round(st["spacing_hz"]) for st in s["ambiguity_ladder"]] == [100_000, 1_000_000,
                                                                         10_000_000]
    assert all(st["safe"] for st in s["ambiguity_ladder"])
    assert abs(s["delay_error_s"]) < 5 * s["delay_sigma_s"]
    assert s["delay_sigma_s"] < 0.2e-9


def _copy(run, dst: Path) -> Path:
    src = Path(run["collection"]).parent
    for p in src.glob("*.sigmf-*"):
        shutil.copy(p, dst / p.name)
    return dst


def test_refuses_mismatched_sets(default_run, tmp_path):
    d = _copy(default_run, tmp_path)
    metas = sorted(d.glob("*.sigmf-meta"))
    east = [m for m in metas if "GEO-E" in m.name]
    west = [m for m in metas if "GEO-W" in m.name]
    with pytest.raises(RecordingError, match="exactly 2 stations"):
        correlate(east)
    with pytest.raises(RecordingError, match="tones do not match"):
        correlate(east + west[:1])
    with pytest.raises(RecordingError, match="two recordings of"):
        correlate(east + west + east[:1])
    other = generate(short(session={"name": "other", "duration_s": 2.0}), tmp_path / "o")
    with pytest.raises(RecordingError, match="different sessions"):
        correlate(east + [other["recordings"][0]])


def test_formal_phase_sigma_formula_matches_design(noiseless_run):
    """The per-station phase sigma at an off-centre epoch grows as
    sqrt(1/N + (t - tbar)^2 / S_tt); evaluating at the centre gives 1/(2 N SNR)."""
    res = correlate([noiseless_run["collection"]], phase_fit="line")
    p = res.phases[(0, 0)]
    t = p.seg_t_s
    n = p.n_samples
    w = np.full(t.size, n / t.size)
    tbar = np.average(t, weights=w)
    stt = np.sum(w * (t - tbar) ** 2)
    want = math.sqrt((1 / n + (p.t_ev_s - tbar) ** 2 / stt) / (2 * p.snr_per_sample))
    assert p.sigma_rad == pytest.approx(want, rel=1e-6)
    # where auto takes the quadratic (the declared prior errors here), the line's sigma is
    # kept for the ladder, and the quadratic's is 9/4 of its variance at the span's centre
    q = correlate([noiseless_run["collection"]]).phases[(0, 0)]
    assert q.fit_degree == 2 and q.line_sigma_rad == pytest.approx(want, rel=1e-6)
    assert q.sigma_rad / q.line_sigma_rad == pytest.approx(1.5, rel=2e-3)


def test_telemetry_on_a_tone_leaves_a_residual_carrier_of_cos2_m(tmp_path):
    """Phase-modulated telemetry (pm-bpsk, index m) moves sin^2(m) of a tone's power into
    data sidebands: the tone correlator sees the residual carrier, its measured SNR drops by
    cos^2(m) (the data sidebands spread over the channel act as extra noise only to the
    extent they fall in it), and the group delay still lands within its sigma."""
    m = 1.0
    tones = [{"name": "tlm", "freq_hz": 32e9, "modulation": "pm-bpsk", "mod_index_rad": m,
              "symbol_rate_hz": 2000.0 / 3.0}, {"name": "t100k", "freq_hz": 32.0001e9}]
    sc = short(tones=tones, receiver={"model": "fast"}, clock={"preset": "ideal"},
               stations=[dict(vars(s), clock_offset_s=0.0, clock_rate=0.0)
                         for s in short().stations])
    s = _summary(generate(sc, tmp_path))
    snr = {t["name"]: np.mean(t["snr_per_sample_db"]) for t in s["tones"]}
    # carrier power cos^2 m; the sidebands (symbol rate 667 Hz in a 1 kHz channel) add
    # noise of at most sin^2 m: the SNR falls by at least cos^2 m
    drop_db = snr["t100k"] - snr["tlm"]
    assert drop_db > -10 * np.log10(np.cos(m) ** 2) - 0.5
    assert abs(s["delay_error_s"]) < 5 * s["delay_sigma_s"]


def test_global_and_file_index_maps_agree_with_the_capture_table():
    """global_at / file_at on a recording whose captures skip lost samples and start out of
    order in global index: each equals the capture-table lookup written out, and file_at
    inverts global_at on the file's samples (-1 where no capture holds a global index)."""
    from rings_payload.recording.indexmap import file_at, global_at

    class Rec:  # the capture table is all the maps read
        def __init__(self, segs):
            self._s = segs

        def segments(self):
            return self._s

    segs = [(0, 100, 50), (50, 170, 30), (80, 160, 5), (85, 400, 1)]
    rec = Rec(segs)
    idx = np.arange(-3, 95)
    want = []
    for i in idx:
        hit = [g + i - s for s, g, c in segs if s <= i < s + c]
        want.append(hit[-1] if hit else i)
    assert np.array_equal(global_at(rec, idx), want)
    g = np.arange(90, 410)
    want = []
    for x in g:
        hit = [s + x - g0 for s, g0, c in sorted(segs, key=lambda r: r[1]) if g0 <= x < g0 + c]
        want.append(hit[-1] if hit else -1)
    assert np.array_equal(file_at(rec, g), want)
    inside = np.arange(86)
    assert np.array_equal(file_at(rec, global_at(rec, inside)), inside)
