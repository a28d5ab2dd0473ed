"""Framer (frame header, CRC, numbering) and onboard buffer (downlink, drop policies)."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model.buffer import OnboardBuffer
from firmware_model.framer import (
    HEADER_BYTES,
    HEADER_FIELDS,
    HEADER_WORDS,
    VERSION,
    Frame,
    FrameError,
    Framer,
    pack_header,
    unpack_header,
)

# --------------------------------------------------------------------------------------------
# header layout and frames


def test_header_layout_tiles_the_words():
    """The field table covers every bit of the six 32-bit words exactly once."""
    masks = [0] * HEADER_WORDS
    for w, lsb, nb, _, _ in HEADER_FIELDS:
        m = ((1 << nb) - 1) << lsb
        assert lsb + nb <= 32 and masks[w] & m == 0
        masks[w] |= m
    assert masks == [0xFFFFFFFF] * HEADER_WORDS and HEADER_BYTES == 4 * HEADER_WORDS


def test_header_pack_unpack_round_trip():
    """Each field at its maximum value (the others at 0, then all at once), and at a
    non-trivial pattern, survives pack/unpack; a value one past the maximum is refused;
    the words are little-endian with the field at its documented bit."""
    names = [f[3] for f in HEADER_FIELDS]
    for w, lsb, nb, name, _ in HEADER_FIELDS:
        fields = {n: 0 for n in names} | {name: (1 << nb) - 1}
        buf = pack_header(fields)
        assert len(buf) == HEADER_BYTES
        assert unpack_header(buf) == fields
        word = int.from_bytes(buf[4 * w: 4 * w + 4], "little")
        assert word == ((1 << nb) - 1) << lsb
        with pytest.raises(ValueError, match=name):
            pack_header({name: 1 << nb})
    allmax = {f[3]: (1 << f[2]) - 1 for f in HEADER_FIELDS}
    assert unpack_header(pack_header(allmax)) == allmax
    pattern = {f[3]: (0x9E3779B97F4A7C15 >> i) & ((1 << f[2]) - 1)
               for i, f in enumerate(HEADER_FIELDS)}
    assert unpack_header(pack_header(pattern)) == pattern


def _frame(n_payload: int = 40, seed: int = 0) -> Frame:
    rng = np.random.default_rng(seed)
    hdr = {"invalid": 0, "seconds": 123456, "frame_number": 77, "channel": 3, "station": 1,
           "sequence": 4_000_000_000, "version": VERSION, "bits": 16}
    return Frame(hdr, rng.integers(0, 256, n_payload, dtype=np.uint8).tobytes())


def test_frame_round_trip_and_crc():
    """to_bytes/parse round trip; the CRC word is zlib's CRC-32 of words 0-4 plus payload."""
    fr = _frame()
    buf = fr.to_bytes()
    assert len(buf) == HEADER_BYTES + len(fr.payload)
    back = Frame.parse(buf)
    assert back.payload == fr.payload
    assert {k: back.header[k] for k in fr.header} == fr.header
    assert back.header["payload_bytes"] == len(fr.payload)
    crc = int.from_bytes(buf[HEADER_BYTES - 4: HEADER_BYTES], "little")
    assert crc == zlib.crc32(buf[: HEADER_BYTES - 4] + buf[HEADER_BYTES:])
    assert back.to_bytes() == buf
    empty = Frame(dict(fr.header), b"")
    assert Frame.parse(empty.to_bytes()).payload == b""


def test_every_single_bit_flip_is_detected():
    """CRC-32 detects every single-bit error; flips in the length or version fields are
    refused before the CRC is checked; all as FrameError."""
    buf = bytearray(_frame(n_payload=40).to_bytes())
    for bit in range(8 * len(buf)):
        bad = bytearray(buf)
        bad[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(FrameError):
            Frame.parse(bytes(bad))


def test_truncated_and_extended_frames_are_refused():
    buf = _frame(n_payload=40).to_bytes()
    for n in range(len(buf)):
        with pytest.raises(FrameError):
            Frame.parse(buf[:n])
    with pytest.raises(FrameError):
        Frame.parse(buf + b"\x00")


@settings(max_examples=300, deadline=None, database=None)
@given(st.one_of(st.binary(max_size=120),
                 st.builds(lambda p, i, x: bytes(p[:i]) + bytes([p[i] ^ x]) + bytes(p[i + 1:])
                           if i < len(p) else p,
                           st.just(_frame(n_payload=16).to_bytes()), st.integers(0, 60),
                           st.integers(1, 255))))
def test_parse_arbitrary_bytes_raises_only_frame_error(buf):
    """Whatever the bytes (random, or a valid frame with one byte changed), parse either
    succeeds, and then the frame serialises back to the same bytes, or raises FrameError."""
    try:
        fr = Frame.parse(buf)
    except FrameError:
        return
    assert fr.to_bytes() == buf


# --------------------------------------------------------------------------------------------
# framer numbering


@pytest.mark.parametrize("bits", [8, 16])
def test_framer_numbering_and_payload(bits):
    """Frames of F samples at a channel rate of fs: frame i starts at global sample i F,
    seconds = floor(i F / fs), frame_number = i mod (fs / F), sequence = i; the payload is
    the interleaved samples in order (little-endian); blocks of any size give the same
    frames; a leftover partial frame waits."""
    fs, F = 2000.0, 250  # 8 frames per second
    n = int(3.6 * fs)  # 28 whole frames + 200 samples
    rng = np.random.default_rng(bits)
    hi = 127 if bits == 8 else 32767
    x = rng.integers(-hi, hi + 1, 2 * n)
    fr = Framer(station=2, channel=5, frame_samples=F, channel_rate_hz=fs, bits=bits)
    frames = []
    k = 0
    while k < n:
        s = int(min(rng.choice([1, 7, 100, 333, 1000]), n - k))
        frames += fr.push(x[2 * k: 2 * (k + s)])
        k += s
    assert len(frames) == n // F
    dt = "<i1" if bits == 8 else "<i2"
    for i, (g, frame) in enumerate(frames):
        assert g == i * F
        back = Frame.parse(frame.to_bytes())
        h = back.header
        assert (h["seconds"], h["frame_number"], h["sequence"]) == (i // 8, i % 8, i)
        assert (h["station"], h["channel"], h["bits"], h["invalid"]) == (2, 5, bits, 0)
        assert h["payload_bytes"] == 2 * F * bits // 8
        np.testing.assert_array_equal(np.frombuffer(back.payload, dtype=dt),
                                      x[2 * g: 2 * (g + F)])
    assert fr.sequence == n // F and fr.first_index == (n // F) * F
    with pytest.raises(ValueError, match="divide"):
        Framer(0, 0, 300, fs, 16)


# --------------------------------------------------------------------------------------------
# onboard buffer


def _drive(buf: OnboardBuffer, n: int, size: int, dt: float) -> list:
    out = []
    for i in range(n):
        out += buf.push(size, i, i * dt)
    return out + buf.flush()


@pytest.mark.parametrize("rate", [100.0, 250.0, float("inf")])
@pytest.mark.parametrize("policy", ["drop-newest", "drop-oldest"])
def test_buffer_fast_downlink_drops_nothing(policy, rate):
    """Frames of 100 bytes every second, a buffer of one frame: a downlink of at least
    100 bytes/s empties it before each arrival (at exactly 100 B/s the previous frame
    finishes just as the next arrives), so nothing is dropped and order is kept."""
    buf = OnboardBuffer(100, rate, policy)
    out = _drive(buf, 20, 100, 1.0)
    assert out == list(range(20))
    c = buf.counters
    assert c["frames_in"] == c["frames_out"] == 20 and c["frames_dropped"] == 0
    assert c["bytes_dropped"] == 0 and c["max_occupancy_bytes"] == 100


@pytest.mark.parametrize("policy, delivered, dropped", [
    # hand computation, frames F0..F9 of 100 B at t = 0..9 s, 300 B buffer, 50 B/s: the
    # downlink completes one frame every 2 s (F0 at t=2, F1 at 4, F2 at 6, F3 at 8 for
    # drop-newest).  Occupancy after each arrival: 100, 200, 200, 300, 300, then at t = 5, 7,
    # 9 a fourth frame would not fit (the head frame is half sent, none completed since the
    # last arrival).  drop-newest discards the arrivals F5, F7, F9; drop-oldest discards the
    # oldest waiting frame that is not being sent: F3 (F2 half sent), then F5 (F4 half
    # sent), then F7 (F6 half sent).  The flush sends the rest in order.
    ("drop-newest", [0, 1, 2, 3, 4, 6, 8], [5, 7, 9]),
    ("drop-oldest", [0, 1, 2, 4, 6, 8, 9], [3, 5, 7]),
])
def test_buffer_slow_downlink_hand_computed(policy, delivered, dropped):
    buf = OnboardBuffer(300, 50.0, policy)
    out = _drive(buf, 10, 100, 1.0)
    assert out == delivered
    assert sorted(set(range(10)) - set(out)) == dropped
    c = buf.counters
    assert c["frames_in"] == 10 and c["frames_dropped"] == len(dropped)
    assert c["frames_in"] == c["frames_out"] + c["frames_dropped"]
    assert c["bytes_dropped"] == 100 * len(dropped) and c["max_occupancy_bytes"] == 300
    assert buf.occupancy == 0 and not buf.q


@pytest.mark.parametrize("policy", ["drop-newest", "drop-oldest"])
def test_buffer_counters_consistent_under_load(policy):
    """Random frame sizes and arrival times at twice the downlink rate: frames_in =
    frames_out + frames_dropped, bytes balance, the occupancy never exceeds the capacity,
    delivered frames keep their order, and the total delivered before the flush is what the
    link could send (at most rate x elapsed time)."""
    rng = np.random.default_rng(1 if policy == "drop-newest" else 2)
    sizes = rng.integers(50, 150, 400)
    times = np.cumsum(rng.exponential(1.0, sizes.size))
    rate = 0.5 * sizes.mean() / 1.0
    buf = OnboardBuffer(1000, rate, policy)
    out = []
    for i, (s, t) in enumerate(zip(sizes, times, strict=True)):
        out += buf.push(int(s), i, float(t))
        assert buf.occupancy <= 1000
    assert sum(int(sizes[i]) for i in out) <= rate * (times[-1] - times[0]) + 1e-6
    out += buf.flush()
    c = buf.counters
    assert c["frames_in"] == sizes.size == c["frames_out"] + c["frames_dropped"]
    assert c["frames_dropped"] > 0 and out == sorted(out)
    assert c["bytes_dropped"] + sum(int(sizes[i]) for i in out) == int(sizes.sum())


def test_buffer_drop_oldest_keeps_waiting_frames_for_a_frame_that_cannot_fit():
    """drop-oldest discards waiting frames "until it fits": a frame larger than the whole
    buffer never fits, so discarding the waiting frames gains nothing; only the arriving
    frame may be dropped (as drop-newest does)."""
    buf = OnboardBuffer(300, 50.0, "drop-oldest")
    for i, t in enumerate((0.0, 0.5, 0.6)):
        buf.push(100, i, t)
    buf.push(400, "big", 0.7)
    assert buf.counters["frames_dropped"] == 1
    assert [item for _, item in buf.q] == [0, 1, 2]
