"""SigMF recordings: validity for sigmf-python, the rings extension, determinism, corruption."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import short
from sigmf import sigmffile

from rings_payload.emulator.session import generate
from rings_payload.errors import OutputExistsError, RecordingError
from rings_payload.recording import extension
from rings_payload.recording.collection import read_collection
from rings_payload.recording.reader import open_recording

ROOT = Path(__file__).resolve().parents[2]


def test_recordings_open_and_validate_with_sigmf(default_run):
    metas = default_run["recordings"]
    assert len(metas) == 4  # two stations x two tones
    for m in metas:
        f = sigmffile.fromfile(str(m))
        f.validate()
        cap = f.get_captures()[0]
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{9}Z", cap["core:datetime"])
        assert cap["core:global_index"] == 0
        assert cap["core:frequency"] == f.get_global_field("rings:sky_freq_hz")
        for key in ("core:hw", "core:recorder", "core:sample_rate", "core:sha512"):
            assert f.get_global_field(key)
        assert {"name": "rings", "version": extension.VERSION, "optional": False} in \
            f.get_global_field("core:extensions")
        # sigmf autoscales ci16 by 2^-15; our reader returns raw counts
        ours = open_recording(m).samples(0, 100)
        np.testing.assert_allclose(f.read_samples(0, 100), ours / 32768.0, rtol=0, atol=1e-12)
    coll = sigmffile.fromfile(str(default_run["collection"]))
    assert sorted(coll.get_stream_names()) == sorted(m.name[:-11] for m in metas)
    assert read_collection(default_run["collection"]) == metas


def test_extension_document_lists_every_field():
    doc = (ROOT / "rings.sigmf-ext.md").read_text()
    for key, _, _, _ in extension.GLOBAL_FIELDS:
        assert f"`{key}`" in doc
    assert extension.VERSION in doc


def test_truth_stays_out_of_the_recordings(default_run):
    """The metadata carries the ground's orbit (true orbit + OD error), never the truth."""
    model = default_run["model"]
    for j, m in enumerate(default_run["recordings"][::2]):
        g = open_recording(m).glob
        eph = g["rings:ephemeris"]
        t = np.asarray(eph["t_s"])
        diff = np.asarray(eph["pos_m"]) - model.eph_true[j].position_m(t)
        at0 = diff[np.argmin(np.abs(t))]
        np.testing.assert_allclose(at0, model.od_offset_m[j], atol=1e-6)
        assert np.linalg.norm(at0) > 0  # 0.5 m class OD error is present
        text = Path(m).read_text()
        assert "truth" not in text.lower()


def test_same_seed_bit_identical_any_block_size(tmp_path):
    sc = short()
    a = generate(sc, tmp_path / "a")
    b = generate(sc.replace(receiver={"block_samples": 777}), tmp_path / "b")
    c = generate(sc.replace(session={"seed": sc.seed + 1}), tmp_path / "c")
    for pa, pb, pc in zip(a["recordings"], b["recordings"], c["recordings"], strict=True):
        da, db = (p.with_name(p.name.replace("-meta", "-data")) for p in (pa, pb))
        assert hashlib.sha512(da.read_bytes()).digest() == hashlib.sha512(db.read_bytes()).digest()
        dc = pc.with_name(pc.name.replace("-meta", "-data"))
        assert da.read_bytes() != dc.read_bytes()
    # metadata differs only in the recorded block size
    ma = json.loads(a["recordings"][0].read_text())
    mb = json.loads(b["recordings"][0].read_text())
    assert ma["global"]["core:sha512"] == mb["global"]["core:sha512"]


def test_refuses_to_overwrite(tmp_path):
    sc = short(session={"duration_s": 1.0})
    generate(sc, tmp_path)
    before = {p: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(OutputExistsError, match="--force"):
        generate(sc, tmp_path)
    assert {p: p.read_bytes() for p in tmp_path.iterdir()} == before
    generate(sc, tmp_path, force=True)


@pytest.fixture()
def copy_run(default_run, tmp_path):
    src = Path(default_run["collection"]).parent
    for p in src.iterdir():
        shutil.copy(p, tmp_path / p.name)
    return tmp_path


def test_corrupt_data_is_detected(copy_run):
    meta = sorted(copy_run.glob("*.sigmf-meta"))[0]
    data = meta.with_name(meta.name.replace("-meta", "-data"))
    raw = bytearray(data.read_bytes())
    raw[1000] ^= 0xFF
    data.write_bytes(bytes(raw))
    with pytest.raises(RecordingError, match="SHA-512 does not match"):
        open_recording(meta)
    data.write_bytes(bytes(raw[:-1]))
    with pytest.raises(RecordingError, match="not a whole number"):
        open_recording(meta)
    data.unlink()
    with pytest.raises(RecordingError, match="data file missing"):
        open_recording(meta)


def test_corrupt_metadata_is_detected(copy_run):
    meta = sorted(copy_run.glob("*.sigmf-meta"))[0]
    good = meta.read_text()
    meta.write_text(good[: len(good) // 2])
    with pytest.raises(RecordingError, match="not readable JSON"):
        open_recording(meta)
    d = json.loads(good)
    d["global"]["core:extensions"] = []
    meta.write_text(json.dumps(d))
    with pytest.raises(RecordingError, match="not declared"):
        open_recording(meta)
    d = json.loads(good)
    del d["global"]["rings:nco"]
    meta.write_text(json.dumps(d))
    with pytest.raises(RecordingError, match="rings:nco"):
        open_recording(meta)
    d = json.loads(good)
    d["captures"][0]["core:datetime"] = "yesterday"
    meta.write_text(json.dumps(d))
    with pytest.raises(RecordingError, match="core:datetime"):
        open_recording(meta)
    # a changed metadata file no longer matches the collection's hash
    meta.write_text(good.replace('"core:author"', '"core:author" ', 1))
    coll = next(copy_run.glob("*.sigmf-collection"))
    with pytest.raises(RecordingError, match="does not match its hash"):
        read_collection(coll)


def test_readable_json_parses_to_the_same_object():
    """jsontext.dumps (objects indented, arrays of scalars on one line through the C
    encoder) is JSON that loads to what json.dumps would give, for nesting of every kind."""
    from rings_payload.util import jsontext

    obj = {"a": [1, 2.5, -3e-300, None, True, "x\u00e9\"\n"], "b": {}, "c": [], "d": [{"e": [[1],
           [2, {"f": 1.0}]]}, 7], "g": {"h": {"i": 2**70}}, "\u00e9": (1, 2)}
    text = jsontext.dumps(obj)
    assert json.loads(text) == json.loads(json.dumps(obj))
    assert "\n" in text and '"a": [1, 2.5, -3e-300, null, true, "x\\u00e9\\"\\n"]' in text
    assert json.loads(jsontext.dumps([], default=float)) == []
    assert json.loads(jsontext.dumps(np.float32(1.5), default=float)) == 1.5


def test_a_data_file_changed_after_it_was_verified_is_caught(tmp_path):
    """open_recording checks core:sha512; a file this process verified is not read again
    while unchanged, but a same-size edit afterwards (a new modification time) is caught."""
    import os

    run = generate(short(session={"duration_s": 2.0}), tmp_path)
    meta = run["recordings"][0]
    open_recording(meta)
    open_recording(meta)  # cached: the same answer
    data = meta.with_name(meta.name.replace(".sigmf-meta", ".sigmf-data"))
    b = bytearray(data.read_bytes())
    b[10] ^= 1
    st = os.stat(data)
    data.write_bytes(bytes(b))
    os.utime(data, ns=(st.st_atime_ns, st.st_mtime_ns + 1000))
    with pytest.raises(RecordingError, match="SHA-512 does not match"):
        open_recording(meta)
