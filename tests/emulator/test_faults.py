"""Injected faults (scenario ``[faults]``): the payload records each as a real payload would,
the truth says what happened, and the correlator masks, detects and still lands within its
(degraded) sigma of truth -- or refuses, clearly, when too little is left."""

from __future__ import annotations

import json
import math
import re

import h5py
import pytest
from click.testing import CliRunner
from conftest import short

from rings_payload.cli import main
from rings_payload.correlator.pipeline import correlate
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth
from rings_payload.recording.reader import open_recording

K_SIGMA = 5.0  # the estimate must lie within 5 of its formal sigmas of truth


def _run(tmp_path, **faults):
    sc = short(faults=faults)
    run = generate(sc, tmp_path)
    s = correlate([run["collection"]]).summary(Truth.load(run["truth"]))
    return run, s


def _within(s):
    total = math.hypot(s["delay_sigma_s"], s["clock_sigma_s"])
    assert abs(s["delay_error_s"]) < K_SIGMA * total, (s["delay_error_s"], total)


def _faulty_recordings(run):
    return [open_recording(p) for p in run["recordings"] if "GEO-E" in p.name]


def test_dropped_frames_are_masked_and_the_estimate_holds(tmp_path):
    run, s = _run(tmp_path, frame_drop_probability=0.2, seed=3)
    for rec in _faulty_recordings(run):
        c = rec.glob["rings:receiver"]["counters"]
        assert c["frames_dropped_on_link"] > 0 and c["frames_lost"] == c["frames_dropped_on_link"]
        assert len(rec.meta["captures"]) > 1
    loss = {(d["station"], d["tone"]): d for d in s["data_loss"]}
    for tone in ("carrier", "tone100k"):
        assert loss[("GEO-W", tone)]["valid_fraction"] == 1.0
        frac = loss[("GEO-E", tone)]["valid_fraction"]
        assert 0.6 < frac < 0.95 and loss[("GEO-E", tone)]["masked_s"]
    _within(s)
    # the formal sigma grew with the loss (fewer samples): compare with the loss-free run
    _, s0 = _run(tmp_path / "ref")
    assert s["delay_sigma_s"] > s0["delay_sigma_s"]
    with h5py.File(run["truth"]) as f:  # the truth says what really happened
        ev = json.loads(f["faults"].attrs["events_json"])
        assert f["faults"].attrs["frame_drop_probability"] == 0.2
    assert ev["GEO-E/carrier"]["frames_dropped_on_link"] == _faulty_recordings(run)[0].glob[
        "rings:receiver"]["counters"]["frames_dropped_on_link"]


def test_corrupted_frames_are_detected_by_their_crc(tmp_path):
    run, s = _run(tmp_path, frame_corrupt_probability=0.15, seed=4)
    for rec in _faulty_recordings(run):
        c = rec.glob["rings:receiver"]["counters"]
        # every corrupted frame was caught (one flipped bit, CRC-32) and none passed as data
        assert c["frames_corrupt"] == c["frames_corrupted_on_link"] > 0
        assert c["frames_lost"] == c["frames_corrupt"]
        notes = [a["core:comment"] for a in rec.meta["annotations"]
                 if a["core:label"] == "data loss"]
        found = [re.search(r"\((\d+) of them arrived corrupted", n) for n in notes]
        assert sum(int(m.group(1)) for m in found) == c["frames_corrupt"]
    _within(s)


@pytest.mark.parametrize("at_s", [150.0, 5.0])
def test_clock_time_jump_is_detected_and_modelled(tmp_path, at_s):
    """A 20 ns step of GEO-E's clock, outside the session (but in the 1PPS window) or in its
    middle: the ground finds it in the comparisons' residuals and removes it."""
    run, s = _run(tmp_path, clock_step_s=2e-8, clock_step_at_s=at_s)
    est = {c["station"]: c for c in s["clock_estimate"]}
    assert est["GEO-W"]["jump"] is None
    j = est["GEO-E"]["jump"]
    assert j is not None and j["kind"] == "time"
    assert abs(j["t_s"] - at_s) <= 5.0
    assert j["size"] == pytest.approx(2e-8, abs=1e-9)
    _within(s)


def test_clock_frequency_jump_is_detected(tmp_path):
    run, s = _run(tmp_path, clock_freq_step=2e-10, clock_freq_step_at_s=-100.0)
    j = {c["station"]: c for c in s["clock_estimate"]}["GEO-E"]["jump"]
    assert j is not None and j["kind"] == "frequency"
    assert abs(j["t_s"] + 100.0) <= 10.0
    assert j["size"] == pytest.approx(2e-10, rel=0.1)
    _within(s)


def test_gnss_outage_leaves_fewer_comparisons_and_a_valid_estimate(tmp_path):
    run, s = _run(tmp_path, gnss_outage_start_s=-200.0, gnss_outage_s=400.0)
    est = {c["station"]: c for c in s["clock_estimate"]}
    assert est["GEO-E"]["comparisons"] < est["GEO-W"]["comparisons"] - 300
    assert est["GEO-E"]["sigma_offset_s"] > est["GEO-W"]["sigma_offset_s"]
    _within(s)


def test_gnss_outage_over_the_whole_window_is_refused(tmp_path):
    sc = short(faults={"gnss_outage_start_s": -2000.0, "gnss_outage_s": 5000.0})
    run = generate(sc, tmp_path)
    r = CliRunner().invoke(main, ["correlate", str(run["collection"]), "--out",
                                  str(tmp_path / "r.h5")])
    assert r.exit_code == 2 and "GNSS comparisons" in r.output
    assert len(r.output.strip().splitlines()) == 1 and not (tmp_path / "r.h5").exists()


def test_agc_misgain_clips_the_adc_and_the_sigma_degrades_honestly(tmp_path):
    """+6 dB: the input RMS is half of full scale, ~4.6 % of components clip (|x| > 2 sigma):
    counted, the frames stay valid, the estimate holds."""
    run, s = _run(tmp_path, agc_misgain_db=6.0)
    loss = {(d["station"], d["tone"]): d for d in s["data_loss"]}
    clipped_e = loss[("GEO-E", "carrier")]["adc_clipped_components"]
    assert clipped_e > 100 * max(loss[("GEO-W", "carrier")]["adc_clipped_components"], 1)
    c = _faulty_recordings(run)[0].glob["rings:receiver"]["counters"]
    assert c["frames_invalid"] == 0
    _within(s)


def test_saturated_adc_frames_go_out_invalid_and_are_refused(tmp_path):
    """+20 dB: the RMS is 2.5 x full scale and ~70 % of components clip, beyond
    invalid_clip_fraction: every frame of that station is flagged invalid, the ground masks
    them all, and the correlator refuses with one line."""
    sc = short(faults={"agc_misgain_db": 20.0})
    run = generate(sc, tmp_path)
    for rec in _faulty_recordings(run):
        c = rec.glob["rings:receiver"]["counters"]
        assert c["frames_invalid"] == c["frames_lost"] > 0 and rec.n_samples == 0
    r = CliRunner().invoke(main, ["correlate", str(run["collection"]), "--out",
                                  str(tmp_path / "r.h5")])
    assert r.exit_code == 2 and "no samples" in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1


def test_interfering_tone_near_a_dor_tone(tmp_path):
    """A fixed carrier 150 Hz from a tone (the Doppler moves the tone +/- 59 Hz over the
    10 s, so the interferer stays 91-209 Hz off): extra noise in that channel, the delay
    within its sigma.  One that crosses the tone's Doppler track (47 Hz here) is stronger
    than the tone in the segments where it crosses and biases the phase beyond its sigma
    (-77 to +53 sigma over fault seeds): docs/faults.md."""
    run, s = _run(tmp_path, rfi_tone="tone100k", rfi_offset_hz=150.0, rfi_power_db=3.0)
    t = {x["name"]: x for x in s["tones"]}
    # the interferer shows up as extra noise in that channel: its measured SNR drops
    assert t["tone100k"]["snr_per_sample_db"][1] < t["tone100k"]["snr_per_sample_db"][0] - 2
    _within(s)


def test_missing_channel_is_left_out_and_reported(tmp_path):
    tones = [{"name": "c", "freq_hz": 32e9}, {"name": "t50k", "freq_hz": 32.00005e9},
             {"name": "t100k", "freq_hz": 32.0001e9}]
    sc = short(tones=tones, faults={"missing_channel": "t50k"})
    run = generate(sc, tmp_path)
    assert not any("GEO-E_t50k" in p.name for p in run["recordings"])
    s = correlate([run["collection"]]).summary(Truth.load(run["truth"]))
    assert [u["station"] for u in s["unpaired_channels"]] == ["GEO-W"]
    assert s["tones_hz"] == [32e9, 32.0001e9]  # t50k left out
    _within(s)


def test_too_little_valid_data_is_refused_with_one_line(tmp_path):
    sc = short(faults={"frame_drop_probability": 0.98, "seed": 1})
    run = generate(sc, tmp_path)
    r = CliRunner().invoke(main, ["correlate", str(run["collection"]), "--out",
                                  str(tmp_path / "r.h5")])
    assert r.exit_code == 2 and "too little valid data" in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1 and not (tmp_path / "r.h5").exists()


def test_fault_fields_are_validated():
    from rings_payload.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"\[faults\].station = 'GEO-X': unknown"):
        short(faults={"station": "GEO-X"})
    with pytest.raises(ScenarioError, match="missing_channel"):
        short(faults={"missing_channel": "carrier"})  # 2 tones: nothing left to correlate
    with pytest.raises(ScenarioError, match="frame_drop_probability"):
        short(faults={"frame_drop_probability": 1.5})
