"""``rings stimulus`` and ``rings receive --scenario``: the receiver's input written for
playback, and played back through the same firmware path.

The proof that the stimulus is the signal the emulator digitises: a ``cf64_le`` stimulus
played back gives recordings bit-identical to ``rings generate``'s, faults included (frame
losses and corruption draw from the same fault stream, the interferer is in the stimulus).
Other formats differ only by their quantisation, far below the delay's formal sigma.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
import sigmf
from click.testing import CliRunner
from conftest import short

from rings_payload.cli import main
from rings_payload.emulator.session import generate
from rings_payload.emulator.stimulus import FULL_SCALE, RMS_FRACTION, write_stimulus
from rings_payload.scenario import default, dumps, loads


def _hashes(d, pattern):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.glob(pattern))}


def _play(tmp_path, sc, fmt, name):
    stim = write_stimulus(sc, tmp_path / f"stim_{name}", fmt)
    toml = tmp_path / f"{name}.toml"
    toml.write_text(_toml(sc))
    r = CliRunner().invoke(main, ["receive", str(stim["collection"]), "--scenario", str(toml),
                                  "--out", str(tmp_path / f"rx_{name}"), "--quiet"])
    assert r.exit_code == 0, r.output
    return stim, tmp_path / f"rx_{name}"


def _toml(sc) -> str:
    """The scenario as TOML text, to hand to the CLI (it must load back as itself)."""
    text = dumps(sc)
    assert loads(text) == sc
    return text


def test_cf64_stimulus_played_back_is_bit_identical_to_generate_faults_included(tmp_path):
    tones = [dict(vars(t)) for t in default().tones] + [
        {"name": "t50k", "freq_hz": 32.00005e9, "power_fraction": 1.0}]
    sc = short(session={"duration_s": 4.0}, tones=tones, faults={
        "seed": 3, "frame_drop_probability": 0.1, "frame_corrupt_probability": 0.05,
        "rfi_tone": "carrier", "rfi_power_db": -6.0, "agc_misgain_db": 3.0,
        "missing_channel": "t50k", "clock_step_s": 1e-9, "clock_step_at_s": 2.0})
    gen = generate(sc, tmp_path / "gen")
    assert sum(c["frames_dropped_on_link"] for c in gen["counters"].values()) > 0
    _, rx = _play(tmp_path, sc, "cf64_le", "f64")
    for pattern in ("*.sigmf-data", "*.sigmf-meta"):
        want = _hashes(tmp_path / "gen", pattern)
        assert len(want) == 5  # two stations x three tones, one channel not delivered
        assert _hashes(rx, pattern) == want


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    """A 5 s default session: generated, and its correlation."""
    d = tmp_path_factory.mktemp("plain")
    sc = short(session={"duration_s": 5.0})
    gen = generate(sc, d / "gen")
    r = CliRunner().invoke(main, ["correlate", str(gen["collection"]), "--out",
                                  str(d / "gen.h5"), "--json", "--quiet"])
    assert r.exit_code == 0, r.output
    return d, sc, json.loads(r.output)


@pytest.mark.parametrize("fmt", ["ci16_le", "ci8", "cf32_le"])
def test_other_formats_give_the_delay_within_its_formal_sigma(plain, fmt):
    d, sc, ref = plain
    _, rx = _play(d, sc, fmt, fmt)
    r = CliRunner().invoke(main, ["correlate", str(rx / "paper-default.sigmf-collection"),
                                  "--out", str(d / f"{fmt}.h5"), "--json", "--quiet"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.output)
    # the same noise, quantised once more: far inside one formal sigma of the original
    assert abs(got["delay_s"] - ref["delay_s"]) < ref["delay_sigma_s"]


def test_scale_is_a_power_of_two_with_the_documented_headroom(plain):
    d, sc, _ = plain
    for fmt in ("ci16_le", "ci8", "cf32_le"):
        for meta in sorted((d / f"stim_{fmt}").glob("*.sigmf-meta")):
            g = json.loads(meta.read_text())["global"]
            st = g["rings:stimulus"]
            assert np.log2(st["scale_per_unit"]).is_integer()
            frac = st["rms_per_component"] / FULL_SCALE[fmt]
            assert RMS_FRACTION / 2 <= frac < RMS_FRACTION
            assert st["clipped_components"] == 0
            # the measured RMS of the file: its relative scatter is 1/sqrt(2 n) ~ 6e-4
            f = sigmf.sigmffile.fromfile(str(meta), autoscale=False)
            x = f.read_samples(0, 200_000)
            rms = np.sqrt(np.mean(x.real ** 2 + x.imag ** 2) / 2)
            assert rms == pytest.approx(st["rms_per_component"], rel=5e-3)
            assert f.get_global_field("core:sample_rate") == st["adc_rate_hz"]
            assert f.get_captures()[0]["core:frequency"] == st["lo_freq_hz"]


def test_stimulus_is_deterministic_and_refuses_to_overwrite(tmp_path):
    sc = short(session={"duration_s": 1.0})
    a = write_stimulus(sc, tmp_path / "a", "ci16_le")
    write_stimulus(sc, tmp_path / "b", "ci16_le")
    assert _hashes(tmp_path / "a", "*.sigmf-data") == _hashes(tmp_path / "b", "*.sigmf-data")
    assert len(a["stimuli"]) == 2 and a["clipped"] == [0, 0]
    r = CliRunner().invoke(main, ["stimulus", str(tmp_path / "x.toml"), "--out",
                                  str(tmp_path / "a")])
    assert r.exit_code == 2 and "no such scenario file" in r.output
    (tmp_path / "x.toml").write_text(_toml(sc))
    r = CliRunner().invoke(main, ["stimulus", str(tmp_path / "x.toml"), "--out",
                                  str(tmp_path / "a"), "--format", "ci16_le"])
    assert r.exit_code == 2 and "exists" in r.output and len(r.output.splitlines()) == 1
    assert _hashes(tmp_path / "a", "*.sigmf-data") == _hashes(tmp_path / "b", "*.sigmf-data")


def test_playback_refusals_are_one_line(tmp_path):
    sc = short(session={"duration_s": 1.0})
    stim = write_stimulus(sc, tmp_path / "s", "ci8")
    ok = tmp_path / "ok.toml"
    ok.write_text(_toml(sc))
    other = tmp_path / "other.toml"
    other.write_text(_toml(sc.replace(session={"name": "another"})))
    fast = tmp_path / "fast.toml"
    fast.write_text(_toml(sc.replace(receiver={"model": "fast", "output_datatype": "cf32_le"})))
    longer = tmp_path / "longer.toml"
    longer.write_text(_toml(sc.replace(session={"duration_s": 2.0})))
    cases = [
        (["--scenario", str(other)], "rings:session = 'paper-default'; accepted: 'another'"),
        (["--scenario", str(fast)], "[receiver].model = 'fast'"),
        (["--scenario", str(longer)], "rings:stimulus.samples"),
        (["--scenario", str(ok), "--config", str(ok)], "exactly one of --config"),
    ]
    for extra, needle in cases:
        r = CliRunner().invoke(main, ["receive", str(stim["collection"]), "--out",
                                      str(tmp_path / "rx"), "--quiet", *extra])
        assert r.exit_code == 2, (extra, r.output)
        assert needle in r.output and len(r.output.splitlines()) == 1, r.output
    assert not list((tmp_path / "rx").glob("*.sigmf-data")) if (tmp_path / "rx").exists() \
        else True
    # a recording that is not a stimulus
    gen = generate(sc, tmp_path / "g")
    r = CliRunner().invoke(main, ["receive", str(gen["recordings"][0]), "--scenario", str(ok),
                                  "--out", str(tmp_path / "rx2"), "--quiet"])
    assert r.exit_code == 2 and "no rings:stimulus" in r.output


@pytest.mark.parametrize("fmt", ["cf32_le", "ci16_le", "ci8", "cf64_le"])
def test_scale_for_keeps_the_rms_in_its_octave_even_at_powers_of_two(fmt):
    from rings_payload.emulator.stimulus import scale_for

    rng = np.random.default_rng(11)
    sigmas = np.concatenate([2.0 ** np.arange(-10, 20), 10 ** rng.uniform(-3, 6, 200)])
    for sigma in sigmas:
        s = scale_for(float(sigma), fmt)
        assert np.log2(s).is_integer()
        assert RMS_FRACTION / 2 <= sigma * s / FULL_SCALE[fmt] < RMS_FRACTION, sigma
