"""VDIF export (``rings export vdif``), read back with the independent reader baseband.

The expected codes are computed here from the mapping documented in
``rings_payload/recording/vdif/`` (written again, not imported), and the decoded values
from the decoder levels baseband documents (``baseband.base.encoding``).

The sessions start in 2025, not at the default scenario's 2030 epoch: baseband 4.3 builds its
table of VDIF reference epochs only up to the current half-year, and astropy (ERFA) warns
"dubious year" for UTC dates beyond its leap-second table; pytest turns warnings into errors.
"""

from __future__ import annotations

import json
import math

import astropy.units as u
import numpy as np
import pytest
from astropy.time import Time
from baseband import vdif
from click.testing import CliRunner
from conftest import short

from rings_payload.cli import main
from rings_payload.emulator.session import generate
from rings_payload.recording.reader import open_recording
from rings_payload.recording.vdif import (
    HEADER_FIELDS,
    export_vdif,
    pack_headers,
    unpack_headers,
)
from rings_payload.recording.vdif.payload import RMS_SAMPLES
from rings_payload.recording.writer import RecordingWriter

EPOCH = "2025-03-14T01:02:03.000000000Z"
DURATION_S = 3.0
#: decoded value of each code, as documented by baseband (base/encoding.py)
LEVELS = {8: (np.arange(256) - 127.5) / 35.5, 4: (np.arange(16) - 8.0) / 2.95,
          2: np.array([-3.316505, -1.0, 1.0, 3.316505])}
TARGET = {8: 35.5, 4: 2.95}
SRC_BITS = {"ci16_le": 16, "ci8": 8}


def expected_codes(x: np.ndarray, datatype: str, bits: int, rms: float) -> np.ndarray:
    """The documented mapping from recorded integer components to VDIF codes."""
    x = x.astype(np.int64)
    if bits == 2:
        t = max(1, math.floor(rms + 0.5))
        return np.where(x >= 0, 2 + (x >= t), 1 - (x <= -t))
    s = min(max(round(math.log2(rms / TARGET[bits])), 0), SRC_BITS[datatype] - bits)
    if bits == 8:
        return np.clip(np.floor_divide(x, 2**s), -128, 127) + 128
    q = np.sign(x) * np.floor(np.abs(x) / 2**s + 0.5)
    return (np.clip(q, -7, 7) + 8).astype(np.int64)


def component_rms(rec) -> float:
    head = np.asarray(rec.read(0, RMS_SAMPLES), dtype=np.float64)
    return float(np.sqrt(np.mean(head**2)))


def decoded_codes(values: np.ndarray, bits: int) -> np.ndarray:
    """The code behind each decoded (real) value: the nearest decoder level, which must match
    to float32 precision."""
    lv = LEVELS[bits]
    idx = np.abs(values[..., None] - lv).argmin(-1)
    np.testing.assert_allclose(values, lv[idx], rtol=0, atol=1e-5)
    return idx


def as_time(dt64: np.datetime64) -> Time:
    return Time(np.datetime_as_string(dt64, unit="ns"), format="isot", scale="utc", precision=9)


def station_code(station_id: str) -> str:
    chars = [c for c in station_id if c.isascii() and c.isalnum()]
    return (chars[0] + chars[-1]).upper()


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    """3 s of the default scenario, once with ci16_le and once with ci8 recordings."""
    out = {}
    for dt in ("ci16_le", "ci8"):
        d = tmp_path_factory.mktemp(dt)
        out[dt] = generate(short(session={"duration_s": DURATION_S, "epoch_utc": EPOCH,
                                          "seed": 404}, receiver={"output_datatype": dt}), d)
    return out


def station_metas(run, index=0):
    recs = [open_recording(p) for p in run["recordings"]]
    return [r.meta_path for r in recs if r.glob["rings:station_index"] == index]


@pytest.mark.parametrize("datatype,bits", [("ci16_le", 8), ("ci16_le", 4), ("ci8", 8),
                                           ("ci8", 4)])
def test_export_matches_recording(sessions, tmp_path, datatype, bits):
    metas = station_metas(sessions[datatype], 0)
    recs = sorted((open_recording(p) for p in metas), key=lambda r: r.glob["rings:tone_index"])
    out = tmp_path / "geo.vdif"
    s = export_vdif(metas, out, bits=bits)
    fs = recs[0].sample_rate_hz
    assert s["bits"] == bits and s["threads"] == [r.glob["rings:tone_index"] for r in recs]
    assert s["invalid_frames"] == 0
    assert s["frames"] * s["samples_per_frame"] == sum(r.n_samples for r in recs)
    with vdif.open(out, "rs", sample_rate=fs * u.Hz) as fh:
        assert abs((fh.start_time - as_time(recs[0].start)).to_value(u.ns)) < 1.0
        assert fh.sample_rate == fs * u.Hz
        assert fh.complex_data and fh.bps == bits
        assert not fh.header0["legacy_mode"] and fh.header0.edv == 0
        assert fh.header0.station == station_code(recs[0].glob["rings:station_id"])
        assert fh.fh_raw.get_thread_ids() == s["threads"]
        assert fh.shape == (recs[0].n_samples, len(recs))
        data = fh.read()
    for j, rec in enumerate(recs):
        raw = np.asarray(rec.read(0, rec.n_samples)).reshape(-1, 2)
        rms = component_rms(rec)
        want = expected_codes(raw, datatype, bits, rms)
        got = np.stack([decoded_codes(data[:, j].real, bits),
                        decoded_codes(data[:, j].imag, bits)], axis=-1)
        np.testing.assert_array_equal(got, want)
        if bits == 8 and datatype == "ci8":  # direct: (x + 0.5) / 35.5
            np.testing.assert_allclose(data[:, j].real, (raw[:, 0] + 0.5) / 35.5, atol=1e-5)
        conv = s["conversion"][j]
        assert conv["datatype"] == datatype and conv["rms"] == pytest.approx(rms)


def _gap_recording(tmp_path, template_meta, start, fs, captures_spec, seed):
    """A ci16_le recording written by hand: the template's global metadata, fs, and captures
    given as (global_index, count); seeded Gaussian samples."""
    glob = json.loads(template_meta.read_text())["global"]
    for k in ("core:sha512", "core:datatype", "core:version", "core:num_channels"):
        glob.pop(k)
    glob["core:sample_rate"] = float(fs)
    base = tmp_path / f"gap_{glob['rings:tone_name']}"
    w = RecordingWriter(base, "ci16_le")
    rng = np.random.default_rng(seed)
    caps, pos = [], 0
    for g, cnt in captures_spec:
        x = np.clip(np.round(rng.normal(0.0, 8000.0, 2 * cnt)), -32767, 32767).astype(np.int16)
        w.write(x)
        t = np.datetime64(start[:-1], "ns") + np.timedelta64(int(g * 10**9 // fs), "ns")
        caps.append({"core:sample_start": pos, "core:global_index": g,
                     "core:datetime": np.datetime_as_string(t, unit="ns") + "Z"})
        pos += cnt
    return w.finish(glob, caps, [])


@pytest.mark.parametrize("bits", [8, 2])
def test_gap_frames_are_invalid(sessions, tmp_path, bits):
    fs = 8000  # 8 and 2 bits: 4000 samples per frame, 2 frames per second
    start = "2025-03-14T01:02:03.125000000Z"  # 1000 samples after the second: partial frame
    templates = station_metas(sessions["ci16_le"], 0)
    spf_expected = 4000
    lost = 2 * spf_expected  # a whole number of frames lost after the first capture
    specs = {0: [(0, 7000), (7000 + lost, 5000)], 1: [(0, 20000)]}
    metas = []
    for p in templates:
        tone = open_recording(p).glob["rings:tone_index"]
        metas.append(_gap_recording(tmp_path, p, start, fs, specs[tone], seed=100 + tone))
    out = tmp_path / "gap.vdif"
    s = export_vdif(metas, out, bits=bits)
    spf = s["samples_per_frame"]
    assert spf == spf_expected and s["frames_per_second"] == fs // spf
    second = np.datetime64(start[:19], "ns")  # the UTC second containing the start
    n0 = int((np.datetime64(start[:-1], "ns") - second) / np.timedelta64(1, "ns")) * fs // 10**9
    n_end = max(n0 + g + c for sp in specs.values() for g, c in sp)
    n_frames = -(-n_end // spf)
    covered = {}
    for tone, sp in specs.items():
        cov = np.zeros(n_frames * spf, dtype=bool)
        for g, c in sp:
            cov[n0 + g: n0 + g + c] = True
        covered[tone] = cov
    valid = {t: c.reshape(n_frames, spf).all(axis=1) for t, c in covered.items()}
    assert s["frames"] == 2 * n_frames
    assert s["invalid_frames"] == sum(int((~v).sum()) for v in valid.values())

    # headers, frame by frame: interleaved threads, time order, the invalid flag, zero payload
    seen = []
    with vdif.open(out, "rb") as fr:
        for _ in range(s["frames"]):
            fr_ = fr.read_frame()
            h = fr_.header
            seen.append((h["seconds"], h["frame_nr"], h["thread_id"], h["invalid_data"]))
            if h["invalid_data"]:
                assert not fr_.payload.words.any()
        assert fr.read(1) == b""
    assert [x[2] for x in seen] == [0, 1] * n_frames
    times = [(x[0], x[1]) for x in seen]
    assert times == sorted(times) and times[::2] == times[1::2]
    for k, (_, _, tid, inv) in enumerate(seen):
        assert inv == (not valid[tid][k // 2])

    fill = 1000.0  # not a decoder level
    with vdif.open(out, "rs", sample_rate=fs * u.Hz, fill_value=fill) as fh:
        assert abs((fh.start_time - as_time(second)).to_value(u.ns)) < 1.0
        data = fh.read()
    assert data.shape == (n_frames * spf, 2)
    for meta in metas:
        rec = open_recording(meta)
        tone = rec.glob["rings:tone_index"]
        frame_ok = np.repeat(valid[tone], spf)
        d = data[:, tone]
        assert np.all(d[~frame_ok] == fill)
        raw = np.asarray(rec.read(0, rec.n_samples)).reshape(-1, 2)
        # stream index n of each stored sample, from its capture's global index
        n_of = np.concatenate([n0 + g + np.arange(c) for g, c in specs[tone]])
        keep = frame_ok[n_of]
        want = expected_codes(raw[keep], "ci16_le", bits, component_rms(rec))
        got = np.stack([decoded_codes(d[n_of[keep]].real, bits),
                        decoded_codes(d[n_of[keep]].imag, bits)], axis=-1)
        np.testing.assert_array_equal(got, want)
        assert keep.sum() == int(valid[tone].sum()) * spf


def test_header_table_and_packer_against_baseband():
    for w in range(8):
        bits = np.zeros(32, dtype=int)
        for word, first, n, _, _ in HEADER_FIELDS:
            if word == w:
                bits[first: first + n] += 1
        assert np.all(bits == 1), f"word {w} is not tiled exactly by HEADER_FIELDS"
    rng = np.random.default_rng(7)
    names = {"invalid_data": "invalid_data", "legacy_mode": "legacy_mode",
             "seconds": "seconds", "ref_epoch": "ref_epoch", "frame_nr": "frame_nr",
             "vdif_version": "vdif_version", "log2_nchan": "lg2_nchan",
             "frame_length": "frame_length", "complex_data": "complex_data",
             "bits_per_sample_minus_1": "bits_per_sample", "thread_id": "thread_id",
             "station_id": "station_id", "edv": "edv"}
    width = {f[3]: f[2] for f in HEADER_FIELDS}
    vals = {k: int(rng.integers(0, 1 << width[k])) for k in names}
    vals.update(legacy_mode=0, edv=0)
    words = pack_headers(vals)
    assert unpack_headers(words)["seconds"] == vals["seconds"]
    h = vdif.VDIFHeader(tuple(int(x) for x in words), verify=False)
    for ours, theirs in names.items():
        assert int(h[theirs]) == vals[ours], ours
    with pytest.raises(ValueError, match="frame_nr"):
        pack_headers({"frame_nr": 1 << 24})


def _one_line_error(r, *needles):
    assert r.exit_code == 2, (r.exit_code, r.output, r.exception)
    err = r.stderr.strip()
    assert err.startswith("rings: error: ") and "\n" not in err, err
    assert "Traceback" not in r.output
    for n in needles:
        assert n in err, (n, err)


def test_cli_export_and_errors(sessions, tmp_path):
    run = sessions["ci16_le"]
    metas = station_metas(run, 0)
    out = tmp_path / "w.vdif"
    r = CliRunner().invoke(main, ["export", "vdif", *map(str, metas), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert str(out) in r.output and len(r.output.strip().splitlines()) == 2
    before = out.read_bytes()
    files_before = sorted(p.name for p in tmp_path.iterdir())

    # an existing output without --force: refused, untouched
    r = CliRunner().invoke(main, ["export", "vdif", *map(str, metas), "--out", str(out),
                                  "--bits", "4"])
    _one_line_error(r, str(out), "already exists", "--force")
    assert out.read_bytes() == before

    # mixed stations: the collection holds both satellites
    east = [open_recording(p) for p in run["recordings"]]
    east = next(x for x in east if x.glob["rings:station_index"] == 1)
    west_id = open_recording(metas[0]).glob["rings:station_id"]
    r = CliRunner().invoke(main, ["export", "vdif", str(run["collection"]), "--out",
                                  str(tmp_path / "mixed.vdif")])
    _one_line_error(r, str(east.meta_path), "rings:station_id",
                    repr(east.station_id), f"accepted: {west_id!r}")

    # unsupported bit widths, and 2 bits at a rate no 2-bit frame divides
    r = CliRunner().invoke(main, ["export", "vdif", *map(str, metas), "--out",
                                  str(tmp_path / "b3.vdif"), "--bits", "3"])
    _one_line_error(r, "--bits = 3", "accepted: 8, 4, 2")
    fs = open_recording(metas[0]).glob["core:sample_rate"]
    r = CliRunner().invoke(main, ["export", "vdif", *map(str, metas), "--out",
                                  str(tmp_path / "b2.vdif"), "--bits", "2"])
    _one_line_error(r, f"core:sample_rate = {int(fs)} Hz", "accepted:")
    assert sorted(p.name for p in tmp_path.iterdir()) == files_before  # nothing left behind

    r = CliRunner().invoke(main, ["export", "vdif", *map(str, metas), "--out", str(out),
                                  "--bits", "4", "--force"])
    assert r.exit_code == 0, r.output
    assert out.read_bytes() != before


@pytest.mark.parametrize("bits", [8, 4, 2])
def test_float_recording_scaled_by_rms(sessions, tmp_path, bits):
    """cf32_le: y = x * target / rms (target 35.5, 2.95, or 1 with threshold 1 for 2 bits),
    then floor (8 bits) or round half away from zero (4 bits)."""
    fs = 8000
    glob = json.loads(station_metas(sessions["ci16_le"], 0)[0].read_text())["global"]
    for k in ("core:sha512", "core:datatype", "core:version", "core:num_channels"):
        glob.pop(k)
    glob["core:sample_rate"] = float(fs)
    rng = np.random.default_rng(31)
    x = (rng.normal(0.0, 0.7, 2 * fs) + 1j * rng.normal(0.0, 0.7, 2 * fs)).astype(np.complex64)
    w = RecordingWriter(tmp_path / "f", "cf32_le")
    w.write(x)
    meta = w.finish(glob, [{"core:sample_start": 0, "core:datetime": EPOCH}], [])
    s = export_vdif([meta], tmp_path / "f.vdif", bits=bits)
    comp = np.stack([x.real, x.imag], axis=-1).astype(np.float64)
    rms = float(np.sqrt(np.mean(comp[:RMS_SAMPLES] ** 2)))
    y = comp * ({8: 35.5, 4: 2.95, 2: 1.0}[bits] / rms)
    if bits == 8:
        want = np.clip(np.floor(y), -128, 127) + 128
    elif bits == 4:
        want = np.clip(np.sign(y) * np.floor(np.abs(y) + 0.5), -7, 7) + 8
    else:
        want = np.where(y >= 0, 2 + (y >= 1), 1 - (y <= -1))
    with vdif.open(tmp_path / "f.vdif", "rs", sample_rate=fs * u.Hz) as fh:
        d = fh.read()
    got = np.stack([decoded_codes(d.real, bits), decoded_codes(d.imag, bits)], axis=-1)
    np.testing.assert_array_equal(got, want.astype(np.int64))
    assert s["conversion"][0]["scale"] == pytest.approx({8: 35.5, 4: 2.95, 2: 1.0}[bits] / rms)
