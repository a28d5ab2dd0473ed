"""The table-driven header bit fields (firmware_model/bitfields.py) and its two tables: the
RINGS frame header (firmware_model/framer.py) and the VDIF header
(rings_payload/recording/vdif/header.py), the latter against baseband's own VDIF header layout."""

from __future__ import annotations

import numpy as np
import pytest
from baseband.vdif.header import VDIFBaseHeader, VDIFHeader
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model.bitfields import BitField, BitFieldError, BitLayout, FieldInfo
from firmware_model.framer import FRAME_HEADER
from rings_payload.recording.vdif import VDIF_HEADER

LAYOUTS = {"frame": FRAME_HEADER, "vdif": VDIF_HEADER}
#: baseband's name -> ours, where they differ (baseband/vdif/header.py, VDIFBaseHeader)
BASEBAND_NAMES = {"lg2_nchan": "log2_nchan", "bits_per_sample": "bits_per_sample_minus_1",
                  "_1_30_2": "unassigned"}


def header_values(layout: BitLayout):
    """Hypothesis strategy: one value per field, anywhere in its range."""
    return st.fixed_dictionaries({f.name: st.integers(0, f.max_value) for f in layout.fields})


def header_arrays(layout: BitLayout, n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {f.name: rng.integers(0, f.max_value, n, endpoint=True, dtype=np.int64)
            for f in layout.fields}


# --------------------------------------------------------------------------------------------
# the tables


@pytest.mark.parametrize("key", LAYOUTS)
def test_table_has_no_overlapping_bits_and_cites_its_source(key):
    """Within each word no two fields share a bit (and every field lies inside its 32-bit
    word); each field names the document it comes from and a default that fits."""
    layout = LAYOUTS[key]
    used = [0] * layout.n_words
    for f in layout.fields:
        assert 0 <= f.word < layout.n_words and f.first_bit >= 0 and 1 <= f.n_bits
        assert f.first_bit + f.n_bits <= 32, f.name
        mask = ((1 << f.n_bits) - 1) << f.first_bit
        assert used[f.word] & mask == 0, f"{f.name} overlaps in word {f.word}"
        used[f.word] |= mask
        assert 0 <= f.info.default <= f.max_value
        want = "VDIF specification 1.1.1" if key == "vdif" else "firmware_model/README.md"
        assert want in f.info.source and f.info.meaning, f.name
    assert len(set(layout.names)) == len(layout.fields)
    assert layout.n_bytes == 4 * layout.n_words


def test_vdif_table_matches_baseband_layout():
    """Every field of baseband's VDIF base header (words 0-4: the fields common to all EDVs)
    is in our table at the same word, first bit and bit count; ours covers the rest of the
    8 words (extended user data) with fields of its own."""
    theirs = VDIFBaseHeader._header_parser
    assert len(theirs) >= 14
    for name, spec in theirs.items():
        f = VDIF_HEADER[BASEBAND_NAMES.get(name, name)]
        assert (f.word, f.first_bit, f.n_bits) == tuple(spec[:3]), name
    ours_only = set(VDIF_HEADER.names) - {BASEBAND_NAMES.get(n, n) for n in theirs}
    assert ours_only == {"eud_4", "eud_5", "eud_6", "eud_7"}


@settings(max_examples=200, deadline=None, database=None)
@given(header_values(VDIF_HEADER).map(lambda v: v | {"legacy_mode": 0, "edv": 0}))
def test_vdif_words_decode_in_baseband(values):
    """Words we pack read back in baseband's VDIF header as the same values."""
    words = VDIF_HEADER.pack(values)
    h = VDIFHeader(tuple(int(w) for w in words), verify=False)
    for name in VDIFBaseHeader._header_parser:
        assert int(h[name]) == values[BASEBAND_NAMES.get(name, name)], name


# --------------------------------------------------------------------------------------------
# packer and unpacker


@pytest.mark.parametrize("key", LAYOUTS)
def test_round_trip_random_values(key):
    layout = LAYOUTS[key]

    @settings(max_examples=200, deadline=None, database=None)
    @given(header_values(layout))
    def check(values):
        words = layout.pack(values)
        assert words.dtype == np.dtype("<u4") and words.shape == (layout.n_words,)
        assert {k: int(v) for k, v in layout.unpack(words).items()} == values
        raw = words.tobytes()
        for f in layout.fields:  # each field at its documented place, little-endian words
            word = int.from_bytes(raw[4 * f.word: 4 * f.word + 4], "little")
            assert (word >> f.first_bit) & f.max_value == values[f.name]

    check()


@pytest.mark.parametrize("key", LAYOUTS)
def test_vectorised_pack_equals_one_header_at_a_time(key):
    """Arrays of values broadcast (here a (7, 3) grid with one field per column) and give,
    header by header, the words of the scalar call; unpack returns the arrays."""
    layout = LAYOUTS[key]
    values = {k: v.reshape(7, 3) for k, v in header_arrays(layout, 21, seed=3).items()}
    first = layout.names[0]
    values[first] = values[first][:1, :]  # broadcast along the first axis
    words = layout.pack(values)
    assert words.shape == (7, 3, layout.n_words)
    full = {k: np.broadcast_to(v, (7, 3)) for k, v in values.items()}
    for i, j in np.ndindex(7, 3):
        one = layout.pack({k: int(v[i, j]) for k, v in full.items()})
        np.testing.assert_array_equal(words[i, j], one)
    back = layout.unpack(words)
    for k, v in full.items():
        assert back[k].dtype == np.int64
        np.testing.assert_array_equal(back[k], v)


def test_missing_fields_take_their_default():
    words = VDIF_HEADER.pack({"seconds": 5})
    got = VDIF_HEADER.unpack(words)
    assert got["seconds"] == 5 and got["vdif_version"] == VDIF_HEADER["vdif_version"].info.default
    assert all(got[f.name] == f.info.default for f in VDIF_HEADER.fields if f.name != "seconds")
    assert FRAME_HEADER.unpack(FRAME_HEADER.pack({}))["version"] == 1


# --------------------------------------------------------------------------------------------
# errors


@pytest.mark.parametrize("key", LAYOUTS)
def test_one_header_paths_equal_the_array_paths(key):
    """``pack_one``/``unpack_one`` (plain integers, the framer's per-frame path) give the
    bytes and fields of ``pack``/``unpack``, and refuse what they refuse."""
    layout = LAYOUTS[key]

    @settings(max_examples=200, deadline=None, database=None)
    @given(header_values(layout))
    def check(values):
        raw = layout.pack_one(values)
        assert raw == layout.pack(values).tobytes()
        assert layout.unpack_one(raw) == values
        assert layout.unpack_one(raw + b"tail") == values

    check()
    assert layout.pack_one({}) == layout.pack({}).tobytes()
    f = layout.fields[0]
    for bad in (f.max_value + 1, -1, 1.5):
        with pytest.raises(BitFieldError, match=rf"{f.name} = "):
            layout.pack_one({f.name: bad})
    with pytest.raises(BitFieldError, match="unknown"):
        layout.pack_one({"no_such_field": 1})
    with pytest.raises(BitFieldError, match=f"accepted: {layout.n_bytes} bytes"):
        layout.unpack_one(b"\0" * (layout.n_bytes - 1))


@pytest.mark.parametrize("key", LAYOUTS)
def test_out_of_range_raises_one_line_naming_field_value_range(key):
    layout = LAYOUTS[key]
    for f in layout.fields:
        for bad in (f.max_value + 1, -1):
            with pytest.raises(BitFieldError) as e:
                layout.pack({f.name: bad})
            msg = str(e.value)
            assert "\n" not in msg
            assert f"{layout.format_name} header field {f.name} = {bad};" in msg
            assert f"accepted: 0 to {f.max_value} ({f.n_bits} bits)" in msg
        arr = np.array([0, f.max_value, f.max_value + 7, f.max_value + 1])  # first bad one
        with pytest.raises(BitFieldError, match=rf"{f.name} = {f.max_value + 7};"):
            layout.pack({f.name: arr})
    assert issubclass(BitFieldError, ValueError)


def test_other_refusals():
    with pytest.raises(BitFieldError, match="'nope': unknown; accepted: invalid_data, "):
        VDIF_HEADER.pack({"nope": 1})
    with pytest.raises(BitFieldError, match="seconds = 1.5; accepted: integers"):
        VDIF_HEADER.pack({"seconds": 1.5})
    with pytest.raises(BitFieldError, match=f"seconds = {1 << 70};"):
        VDIF_HEADER.pack({"seconds": 1 << 70})
    with pytest.raises(BitFieldError, match="accepted: 8 words"):
        VDIF_HEADER.unpack(np.zeros(6, dtype="<u4"))
    with pytest.raises(KeyError, match="no field 'nope'"):
        VDIF_HEADER["nope"]
    assert int(VDIF_HEADER.unpack(VDIF_HEADER.pack({"invalid_data": True}))["invalid_data"]) == 1


@pytest.mark.parametrize("fields, needle", [
    ([BitField(0, 0, 8, "a", FieldInfo("", "")), BitField(0, 7, 2, "b", FieldInfo("", ""))],
     "field b: bits 7..8 of word 0 overlap"),
    ([BitField(0, 30, 4, "a", FieldInfo("", ""))], "inside a 32-bit word"),
    ([BitField(2, 0, 4, "a", FieldInfo("", ""))], "word 2; accepted: 0 to 1"),
    ([BitField(0, 0, 4, "a", FieldInfo("", "")), BitField(1, 0, 4, "a", FieldInfo("", ""))],
     "defined twice"),
    ([BitField(0, 0, 4, "a", FieldInfo("", "", 16))], "default 16; accepted: 0 to 15"),
])
def test_bad_tables_are_refused(fields, needle):
    with pytest.raises(ValueError, match=needle):
        BitLayout("test", 2, fields)
