"""``rings receive``: the bit-exact receiver on an external SigMF recording (written here with
sigmf-python, as an SDR tool would)."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest
import sigmf
from click.testing import CliRunner
from sigmf import SigMFFile

from rings_payload.cli import main
from rings_payload.recording.format import paths_for
from rings_payload.recording.nco import nco_from_meta

FS_HZ = 256_000.0
OFFSET_HZ = 12_500.25
PHASE0_RAD = 0.7
RX_TOML = """
[receiver]
adc_bits = 8
cic_ratio = 64
fir_decimation = 2
nco_update_s = 0.5
output_datatype = "ci16_le"

[[channels]]
name = "tone"
offset_hz = {offset}

[[channels]]
name = "empty"
offset_hz = -40000.0
"""


def _sdr_capture(path, noise: bool, seconds: float = 2.0):
    """A ci16 capture of a tone at OFFSET_HZ from the centre, as an SDR would write it."""
    n = int(seconds * FS_HZ)
    t = np.arange(n) / FS_HZ
    x = 0.2 * np.exp(1j * (2 * np.pi * OFFSET_HZ * t + PHASE0_RAD))
    if noise:
        x = x + 0.05 * np.random.default_rng(7).standard_normal(2 * n).view(np.complex128)
    iq = np.empty(2 * n, dtype="<i2")
    iq[0::2] = np.round(x.real * 32767)
    iq[1::2] = np.round(x.imag * 32767)
    data = path.with_name(path.name + ".sigmf-data")
    iq.tofile(data)
    meta = SigMFFile(data_file=str(data), global_info={
        sigmf.DATATYPE_KEY: "ci16_le", sigmf.SAMPLE_RATE_KEY: FS_HZ,
        sigmf.VERSION_KEY: sigmf.__specification__})
    meta.add_capture(0, metadata={sigmf.FREQUENCY_KEY: 8.4e9,
                                  sigmf.DATETIME_KEY: "2026-12-14T00:00:00.000000Z"})
    meta.tofile(str(path.with_name(path.name + ".sigmf-meta")))
    return path.with_name(path.name + ".sigmf-meta")


@pytest.fixture
def capture(tmp_path):
    cfg = tmp_path / "rx.toml"
    cfg.write_text(RX_TOML.format(offset=OFFSET_HZ))
    return _sdr_capture(tmp_path / "sdr", noise=False), cfg


def test_receive_tunes_the_tone_to_dc_with_a_removable_phase(capture, tmp_path):
    """The recorded channel times exp(+2 pi j psi(T_m)) (the logged NCO phase at each
    sample's documented centre time) is the input tone's own phase at T_m: constant
    PHASE0 + 2 pi f T_m - 2 pi f T_m = PHASE0, so the ground can undo the receiver exactly."""
    meta, cfg = capture
    before = hashlib.sha256(paths_for(tmp_path / "sdr")[0].read_bytes()).hexdigest()
    r = CliRunner().invoke(main, ["receive", str(meta), "--config", str(cfg), "--out",
                                  str(tmp_path / "out"), "--quiet"])
    assert r.exit_code == 0, r.output
    assert hashlib.sha256(paths_for(tmp_path / "sdr")[0].read_bytes()).hexdigest() == before
    out = tmp_path / "out" / "sdr_tone.sigmf-meta"
    f = sigmf.sigmffile.fromfile(str(out))
    assert f.validate() is None
    d = json.loads(out.read_text())
    g = d["global"]
    fs_ch = FS_HZ / 128
    assert g["core:sample_rate"] == fs_ch
    assert d["captures"][0]["core:frequency"] == pytest.approx(8.4e9 + OFFSET_HZ)
    iq = np.fromfile(out.with_name("sdr_tone.sigmf-data"), dtype="<i2").astype(float)
    z = iq[0::2] + 1j * iq[1::2]
    t_m = g["rings:time"]["start_s"] + np.arange(z.size) / fs_ch
    psi = nco_from_meta(g["rings:nco"]).cycles(t_m)
    ph = np.angle(z * np.exp(2j * np.pi * psi) * np.exp(-2j * np.pi * OFFSET_HZ * t_m))
    # 8-bit ADC on a noiseless tone: the error per sample is the quantisation's, < 1e-2 rad
    assert np.max(np.abs(np.angle(np.exp(1j * (ph - PHASE0_RAD))))) < 1e-2
    # the output AGC put the RMS at agc_rms_fraction (0.25) of full scale
    rms = math.sqrt(np.mean(np.abs(z) ** 2) / 2)
    assert rms == pytest.approx(0.25 * 32767, rel=0.01)
    # the other channel holds only the filters' leakage from 52.5 kHz away and the ADC's
    # quantisation noise (SQNR ~40 dB over 256 kHz, 1/128 of it in the channel: ~ -60 dB);
    # its output AGC amplified that to the same RMS, so compare input levels via the gains
    ge = json.loads((tmp_path / "out" / "sdr_empty.sigmf-meta").read_text())["global"]
    e = np.fromfile(tmp_path / "out" / "sdr_empty.sigmf-data", dtype="<i2").astype(float)
    g_t, g_e = (x["rings:receiver"]["output_gain_word"] for x in (g, ge))
    level_db = 10 * np.log10((np.mean(e**2) / g_e**2) / (np.mean(iq**2) / g_t**2))
    assert level_db < -45.0


def test_receive_refuses_to_overwrite_and_names_bad_config(capture, tmp_path):
    meta, cfg = capture
    run = CliRunner().invoke
    args = ["receive", str(meta), "--config", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]
    assert run(main, args).exit_code == 0
    first = (tmp_path / "o" / "sdr_tone.sigmf-data").read_bytes()
    r = run(main, args)
    assert r.exit_code == 2 and "--force" in r.output and len(r.output.splitlines()) == 1
    assert (tmp_path / "o" / "sdr_tone.sigmf-data").read_bytes() == first
    bad = tmp_path / "bad.toml"
    for text, needle in [
        (RX_TOML.format(offset=OFFSET_HZ).replace("adc_bits = 8", "adc_bitz = 8"), "adc_bitz"),
        (RX_TOML.format(offset=200000.0), "offset_hz = 200000.0"),
        ("[receiver]\nadc_bits = 8\n", "[[channels]]"),
        ("[receiver\n", "not readable TOML"),
    ]:
        bad.write_text(text)
        r = run(main, ["receive", str(meta), "--config", str(bad), "--out",
                       str(tmp_path / "x"), "--quiet"])
        assert r.exit_code == 2 and needle in r.output, (needle, r.output)
        assert len(r.output.strip().splitlines()) == 1
        assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())
