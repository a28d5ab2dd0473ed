"""Bad input, table-driven, across the commands: exit status 2, one line on stderr naming what
is wrong, no traceback, inputs byte-identical afterwards, no partial outputs left behind."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import short
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rings_payload.cli import main
from rings_payload.emulator.session import generate
from rings_payload.errors import RingsError
from rings_payload.recording.reader import open_recording
from rings_payload.scenario import default_text


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    d = tmp_path_factory.mktemp("src")
    generate(short(session={"duration_s": 2.0}), d / "ci16")
    generate(short(session={"duration_s": 2.0},
                   receiver={"output_datatype": "cf32_le", "model": "fast"}), d / "cf32")
    return d


def _meta(d: Path, i: int = 0) -> Path:
    return sorted(d.glob("*.sigmf-meta"))[i]


def _edit_meta(d, fn, i=0):
    m = _meta(d, i)
    doc = json.loads(m.read_text())
    fn(doc)
    m.write_text(json.dumps(doc))
    return m


def _metas(d):
    return [str(p) for p in sorted(d.glob("*.sigmf-meta"))]


def _coll(d):
    return [str(next(d.glob("*.sigmf-collection")))]


def _archive(d, extra: str | None = None, link: bool = False) -> list[str]:
    """A SigMF archive (tar) of the recordings, optionally with a hostile member."""
    import io
    import tarfile

    path = d / "session.sigmf"
    with tarfile.open(path, "w") as tf:
        for m in sorted(d.glob("*.sigmf-*")):
            tf.add(m, arcname=f"session/{m.name}")
        if extra:
            info = tarfile.TarInfo(extra)
            data = b"{}"
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
        if link:
            info = tarfile.TarInfo("session/evil.sigmf-meta")
            info.type = tarfile.SYMTYPE
            info.linkname = "/etc/passwd"
            tf.addfile(info)
    return [str(path)]


def _data(d, i=0):
    m = _meta(d, i)
    return m.with_name(m.name.replace("-meta", "-data"))


def _toml(d, old, new):
    p = d / "s.toml"
    text = default_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))
    return p


def _nan(d):
    raw = np.fromfile(_data(d), dtype="<f4")
    raw[101] = np.nan
    raw.tofile(_data(d))


CASES = {
    # name: (which recording set, mutate(d) -> args, expected text)
    "meta-not-json": ("ci16", lambda d: (_meta(d).write_text("{not json"), _metas(d))[1],
                      "not readable JSON"),
    "meta-schema": ("ci16", lambda d: (_edit_meta(d, lambda m: m["global"].update(
        {"core:sample_rate": "fast"})), _metas(d))[1], "fails the SigMF schema"),
    "datatype-unknown": ("ci16", lambda d: (_edit_meta(d, lambda m: m["global"].update(
        {"core:datatype": "ci12_le"})), _metas(d))[1], "core:datatype"),
    "data-odd-length": ("ci16", lambda d: (_data(d).write_bytes(_data(d).read_bytes()[:-1]),
                                           _metas(d))[1], "not a whole number"),
    "data-short": ("ci16", lambda d: (_data(d).write_bytes(_data(d).read_bytes()[:-400]),
                                      _metas(d))[1], "SHA-512 does not match"),
    "data-long": ("ci16", lambda d: (_data(d).write_bytes(_data(d).read_bytes() + b"\0" * 8),
                                     _metas(d))[1], "SHA-512 does not match"),
    "data-missing": ("ci16", lambda d: (_data(d).unlink(), _metas(d))[1], "data file missing"),
    "rate-mismatch": ("ci16", lambda d: (_edit_meta(d, lambda m: m["global"].update(
        {"core:sample_rate": 500.0})), _metas(d))[1], "sample rates differ"),
    "tone-mismatch": ("ci16", lambda d: (_edit_meta(d, lambda m: m["global"].update(
        {"rings:sky_freq_hz": 32.0002e9})), _metas(d))[1], "tones do not match"),
    "captures-order": ("ci16", lambda d: (_edit_meta(d, lambda m: m["captures"].append(
        {"core:sample_start": 0})), _edit_meta(d, lambda m: m["captures"].insert(
            0, {"core:sample_start": 5})), _metas(d))[2], "not sorted"),
    "datetime-not-z": ("ci16", lambda d: (_edit_meta(d, lambda m: m["captures"][0].update(
        {"core:datetime": "2030-06-01T00:00:00+01:00"})), _metas(d))[1], "core:datetime"),
    "rings-field-missing": ("ci16", lambda d: (_edit_meta(d, lambda m: m["global"].pop(
        "rings:ephemeris")), _metas(d))[1], "rings:ephemeris"),
    "rings-not-declared": ("ci16", lambda d: (_edit_meta(d, lambda m: m["global"].update(
        {"core:extensions": []})), _metas(d))[1], "not declared"),
    "nan-in-data": ("cf32", lambda d: (_nan(d), _edit_meta(d, lambda m: m["global"].pop(
        "core:sha512")), _metas(d))[2], "non-finite sample"),
    "collection-hash": ("ci16", lambda d: (_edit_meta(d, lambda m: m["global"].update(
        {"core:author": "someone else"})), _coll(d))[1], "does not match its hash"),
    "collection-not-json": ("ci16", lambda d: (Path(_coll(d)[0]).write_text("]"), _coll(d))[1],
                            "not a SigMF collection"),
    "one-station": ("ci16", lambda d: [m for m in _metas(d) if "GEO-E" in m],
                    "exactly 2 stations"),
    "not-a-meta": ("ci16", lambda d: [str(_data(d))], "not a .sigmf-meta"),
    "archive-dotdot": ("ci16", lambda d: _archive(d, "../../escape.sigmf-meta"),
                       "escapes the archive"),
    "archive-absolute": ("ci16", lambda d: _archive(d, "/tmp/abs.sigmf-meta"),
                         "escapes the archive"),
    "archive-symlink": ("ci16", lambda d: _archive(d, link=True), "link or special file"),
    "archive-not-sigmf": ("ci16", lambda d: _archive(d, "session/run.sh"),
                          "accepted: .sigmf-meta"),
    "archive-not-tar": ("ci16", lambda d: ((d / "x.sigmf").write_text("plain"),
                                           [str(d / "x.sigmf")])[1], "not a SigMF archive"),
    "no-such-file": ("ci16", lambda d: [str(d / "nothing.sigmf-meta")], "no such file"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_correlate_refuses_bad_recordings(name, source, tmp_path):
    which, mutate, expect = CASES[name]
    d = tmp_path / which
    shutil.copytree(source / which, d)
    args = mutate(d)
    before = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in d.iterdir()}
    out = tmp_path / "out" / "r.h5"
    r = CliRunner().invoke(main, ["correlate", *args, "--out", str(out)])
    _one_line_error(r, expect)
    assert {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in d.iterdir()} == before
    assert not out.exists() and not (out.parent.exists() and any(out.parent.iterdir()))


def test_a_sigmf_archive_correlates_like_its_recordings(source, tmp_path):
    d = tmp_path / "a"
    shutil.copytree(source / "ci16", d)
    arch = _archive(d)
    r1 = CliRunner().invoke(main, ["correlate", *arch, "--out", str(tmp_path / "1.h5"), "--json"])
    r2 = CliRunner().invoke(main, ["correlate", *_metas(d), "--out", str(tmp_path / "2.h5"),
                                   "--json"])
    assert r1.exit_code == 0 and r2.exit_code == 0, r1.output
    assert json.loads(r1.output)["delay_s"] == json.loads(r2.output)["delay_s"]


SCENARIO_CASES = {
    "negative-power": ("tx_power_w = 20.0", "tx_power_w = -3.0", "tx_power_w = -3.0"),
    "zero-baseline": ("longitude_deg = 80.0", "longitude_deg = -100.0", "zero baseline"),
    "clock-preset": ('preset = "paper-rb"', 'preset = "hydrogen"', "accepted: one of 'ideal'"),
    "toml-syntax": ("[session]", "[session", "not valid TOML"),
    "unknown-section": ("[noise]", "[noize]", "unknown section [noize]"),
    "channel-rate": ("channel_rate_hz = 1000.0", "channel_rate_hz = 0.5", "channel_rate_hz"),
    "bad-epoch": ('epoch_utc = "2030-06-01T00:00:00.000000000Z"',
                  'epoch_utc = "2030-06-01T25:00:00Z"', "epoch_utc"),
}


@pytest.mark.parametrize("name", sorted(SCENARIO_CASES))
@pytest.mark.parametrize("command", ["check", "generate"])
def test_bad_scenarios(name, command, tmp_path):
    old, new, expect = SCENARIO_CASES[name]
    p = _toml(tmp_path, old, new)
    before = p.read_bytes()
    args = (["scenario", "check", str(p)] if command == "check"
            else ["generate", str(p), "--out", str(tmp_path / "o"), "--quiet"])
    r = CliRunner().invoke(main, args)
    _one_line_error(r, expect)
    assert p.read_bytes() == before and not (tmp_path / "o").exists()


OTHER = [
    (["generate", "{toml}", "--out", "{tmp}/o", "--seed", "-1"], "--seed = -1"),
    (["generate", "{toml}", "--out", "/proc/rings-out"], "/proc"),
    (["correlate", "{coll}", "--truth", "{toml}", "--out", "{tmp}/r.h5"], "truth file"),
    (["correlate", "{coll}", "--out", "/proc/x/r.h5"], "/proc"),
    (["availability", "--target", "pluto"], "accepted: sel1"),
    (["availability", "--year", "2077"], "DE421"),
    (["clock-study", "--clock", "ocxo", "--duration", "forever", "--out", "{tmp}/c"],
     "--duration"),
    (["clock-study", "--clock", "quartz", "--out", "{tmp}/c"], "accepted: ideal"),
]


@pytest.mark.parametrize("args,expect", OTHER)
def test_other_commands(args, expect, source, tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text(default_text().replace("duration_s = 120.0", "duration_s = 2.0"))
    d = tmp_path / "rec"
    shutil.copytree(source / "ci16", d)
    fill = {"toml": str(toml), "tmp": str(tmp_path), "coll": _coll(d)[0]}
    r = CliRunner().invoke(main, [a.format(**fill) for a in args])
    _one_line_error(r, expect)


def _one_line_error(r, expect):
    assert r.exit_code == 2, (r.exit_code, r.output, r.exception)
    err = r.stderr.strip()
    assert "\n" not in err, err
    assert err.startswith("rings: error: ") and expect in err, err
    assert "Traceback" not in r.output


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.binary(max_size=400))
def test_metadata_reader_never_crashes_on_arbitrary_bytes(blob, tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    m = d / "x.sigmf-meta"
    m.write_bytes(blob)
    with pytest.raises(RingsError):
        open_recording(m)


@settings(max_examples=60, deadline=None)
@given(doc=st.recursive(st.none() | st.booleans() | st.floats() | st.text(max_size=5),
                        lambda c: st.lists(c, max_size=3) | st.dictionaries(
                            st.sampled_from(["global", "captures", "core:datatype",
                                             "rings:nco", "x"]), c, max_size=3),
                        max_leaves=12))
def test_metadata_reader_never_crashes_on_arbitrary_json(doc, tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzzj")
    m = d / "x.sigmf-meta"
    m.write_text(json.dumps(doc))
    with pytest.raises(RingsError):
        open_recording(m)
