"""``rings import`` on bad descriptions and inputs: one line, exit status 2, nothing written
(no GNU Radio needed: the channel files are written here)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import short

from rings_payload.cli import main
from rings_payload.emulator.stimulus import write_stimulus

GOOD = """[receiver]
name = "test"
input_rate_hz = {fs!r}

[[channels]]
tone = "carrier"
capture = "c.cf32"
datatype = "cf32_le"
center_offset_hz = 100.0
decimation = 16
group_delay_input_samples = 10.0
"""


@pytest.fixture(scope="module")
def stim(tmp_path_factory):
    d = tmp_path_factory.mktemp("imp")
    res = write_stimulus(short(session={"duration_s": 1.0}), d / "s", "ci8")
    meta = res["stimuli"][0]
    fs = json.loads(meta.read_text())["global"]["core:sample_rate"]
    np.zeros(1000, np.complex64).tofile(d / "c.cf32")
    return d, meta, fs


def test_a_good_description_imports(stim, tmp_path):
    d, meta, fs = stim
    desc = d / "good.toml"
    desc.write_text(GOOD.format(fs=fs))
    r = CliRunner().invoke(main, ["import", str(desc), "--stimulus", str(meta), "--out",
                                  str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    out = sorted((tmp_path / "o").glob("*.sigmf-meta"))
    assert len(out) == 1
    g = json.loads(out[0].read_text())["global"]
    assert g["core:sample_rate"] == fs / 16 and g["rings:receiver"]["model"] == "foreign"
    assert g["rings:time"]["start_s"] == pytest.approx(
        json.loads(meta.read_text())["global"]["rings:time"]["start_s"] - 10.0 / fs)


@pytest.mark.parametrize("edit, needle", [
    (lambda t: t.replace('tone = "carrier"', 'tone = "nope"'), "tone = 'nope': not a tone"),
    (lambda t: t.replace("input_rate_hz = ", "input_rate_hz = 1.0 + "), "not readable TOML"),
    (lambda t: t.replace("decimation = 16", "decimation = 0"),
     "decimation = 0: out of range; accepted: an integer in [1, inf]"),
    (lambda t: t.replace("decimation = 16", "decimation = 16\ncolour = 1"), "colour: unknown key"),
    (lambda t: t.replace('capture = "c.cf32"', 'capture = "missing.cf32"'), "no such capture"),
    (lambda t: t.replace('datatype = "cf32_le"', 'datatype = "cf99"'), "datatype = 'cf99'"),
    (lambda t: t.replace('center_offset_hz = 100.0', 'center_offset_hz = "x"'),
     "center_offset_hz = 'x': not a number; accepted: a number"),
    (lambda t: t + "\n[extra]\n", "unknown table(s) ['extra']"),
])
def test_bad_descriptions_are_one_line(stim, tmp_path, edit, needle):
    d, meta, fs = stim
    desc = d / f"{tmp_path.name}.toml"  # one per case, beside the capture it names
    desc.write_text(edit(GOOD.format(fs=fs)))
    r = CliRunner().invoke(main, ["import", str(desc), "--stimulus", str(meta), "--out",
                                  str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert needle in r.output and len(r.output.strip().splitlines()) == 1, r.output
    assert not list(tmp_path.glob("o/*.sigmf-data"))


def test_a_rate_mismatch_and_a_non_stimulus_are_refused(stim, tmp_path, default_run):
    d, meta, fs = stim
    desc = d / "rate.toml"
    desc.write_text(GOOD.format(fs=fs / 2))
    r = CliRunner().invoke(main, ["import", str(desc), "--stimulus", str(meta), "--out",
                                  str(tmp_path / "o")])
    assert r.exit_code == 2 and "input_rate_hz" in r.output and "accepted" in r.output
    desc.write_text(GOOD.format(fs=fs))
    r = CliRunner().invoke(main, ["import", str(desc), "--stimulus",
                                  str(default_run["recordings"][0]), "--out", str(tmp_path / "p")])
    assert r.exit_code == 2 and "not a rings stimulus" in r.output
