"""The NCO (firmware_model/nco.py): DDS phase truncation, SFDR, schedules.

How its expectations are made (theory or an independent computation, never a number
copied from the model; seeded inputs, tolerances from the statistics): fw_reference.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_model.nco import Nco, NcoConfig, NcoSchedule, lut


@pytest.mark.parametrize("P, A", [(2, 2), (4, 6), (8, 12), (12, 14), (14, 18)])
def test_nco_lut_quarter_wave_symmetry(P, A):
    """The tables are exactly quarter-wave symmetric (what an HDL storing a quarter wave
    reproduces) and each entry is rhaz(peak sin(2 pi k / 2^P)), peak 2^(A-1) - 1."""
    cfg = NcoConfig(acc_bits=32, lut_addr_bits=P, lut_amp_bits=A)
    cos, sin = lut(cfg)
    size, q = 1 << P, 1 << (P - 2)
    assert cos.dtype == sin.dtype == np.int64 and cos.size == sin.size == size
    k = np.arange(size)
    np.testing.assert_array_equal(sin[(size - k) % size], -sin)  # odd
    np.testing.assert_array_equal(sin[(size // 2 - k) % size], sin)  # sin(pi - x) = sin x
    np.testing.assert_array_equal(sin[(k + size // 2) % size], -sin)  # half-wave
    np.testing.assert_array_equal(cos, sin[(k + q) % size])  # cos x = sin(x + pi/2)
    np.testing.assert_array_equal(cos[(size - k) % size], cos)  # even
    assert sin[0] == 0 and sin[q] == cfg.peak == (1 << (A - 1)) - 1
    ref = [int(math.copysign(math.floor(abs(cfg.peak * math.sin(2 * math.pi * i / size)) + 0.5),
                             math.sin(2 * math.pi * i / size))) for i in range(q)]
    assert sin[:q].tolist() == ref
    assert np.abs(sin).max() == np.abs(cos).max() == cfg.peak


def _sfdr_db(cfg: NcoConfig, ftw: int, nfft: int) -> tuple[float, int]:
    """SFDR of the LO exp(-2 pi j phase) for a constant FTW; coherent: ``nfft * ftw`` is a
    multiple of 2^W, so the LO repeats exactly over the FFT and every spur is on a bin (no
    window, no leakage).  Returns (SFDR dB, carrier bin)."""
    assert (nfft * ftw) % (1 << cfg.acc_bits) == 0
    sch = NcoSchedule(cfg, nfft, np.array([ftw]), np.array([0]), 0)
    lo = Nco(sch).block(0, nfft)
    s = np.abs(np.fft.fft(lo[0::2] - 1j * lo[1::2])) ** 2
    i = int(np.argmax(s))
    return float(10 * np.log10(s[i] / np.delete(s, i).max())), i


@pytest.mark.parametrize("P", [8, 10, 12])
def test_nco_sfdr(P):
    """Spurious-free dynamic range of the phase-truncated LO (A = P + 4 amplitude bits):
    at least 6.02 P - 3.92 dB (Nicholas & Samueli 1987, worst case over FTWs) for an awkward
    FTW, and at the worst-case FTW (truncated phase bits toggling between 0 and half an
    address step, period 2) the spur is where theory puts it: the period-2 phase error
    exp(-j e_n), e_n in {0, pi 2^-P}, has carrier cos(pi 2^-(P+1)) and spur sin(pi 2^-(P+1)),
    SFDR = 20 log10 cot(pi / 2^(P+1)).  The amplitude-rounding error (<= 1/2 LSB of 2^(A-1),
    spread over the period's bins) moves that spur by ~0.01 dB; 0.1 dB is allowed."""
    W, nfft = 48, 1 << 16
    cfg = NcoConfig(acc_bits=W, lut_addr_bits=P, lut_amp_bits=P + 4, update_samples=1)
    k = 40503  # odd: phase period exactly nfft, truncated bits exercised
    sfdr, i = _sfdr_db(cfg, k << (W - 16), nfft)
    assert i == (-k) % nfft  # lo = exp(-2 pi j k n / nfft)
    assert sfdr >= cfg.sfdr_theory_db
    kw = (1 << (16 - P - 1)) * 12345  # ftw mod 2^(W-P) = 2^(W-P-1): the worst case
    sfdr_w, _ = _sfdr_db(cfg, kw << (W - 16), nfft)
    exact = 20 * math.log10(1 / math.tan(math.pi / 2 ** (P + 1)))
    assert exact == pytest.approx(cfg.sfdr_theory_db, abs=0.01)
    assert sfdr_w == pytest.approx(exact, abs=0.1)


def _schedule_fixture(W=32):
    cfg = NcoConfig(acc_bits=W, lut_addr_bits=10, lut_amp_bits=12, update_samples=16)
    m = 1 << W
    f0 = np.array([123456789, -98765432, m // 2 - 12345, -(m // 2) + 777, 5])
    f1 = np.array([1000003, -77777, 0, 123456, -(1 << 20)])
    return NcoSchedule(cfg, 96, f0, f1, acc0=m - 31337)  # 6 updates per interval


def _simulate_acc(s: NcoSchedule) -> tuple[list[int], list[int]]:
    """Accumulator and FTW per ADC sample, stepped in Python integers from the definition:
    ``acc[n+1] = acc[n] + F0[i] + u F1[i] (mod 2^W)``, ``u = floor((n - S[i]) / U)``."""
    m, U, T = 1 << s.config.acc_bits, s.config.update_samples, s.interval_samples
    acc, accs, ftws = int(s.acc0), [], []
    for n in range(T * s.f0.size):
        i = n // T
        ftw = int(s.f0[i]) + ((n - i * T) // U) * int(s.f1[i])
        accs.append(acc)
        ftws.append(ftw)
        acc = (acc + ftw) % m
    return accs, ftws


def test_nco_closed_form_and_streaming():
    """``acc_at`` (closed form) equals the stepped accumulator over five intervals with
    nonzero, signed F1 and F0 near +/- 2^(W-1); ``cycles_at`` at integer n is acc / 2^W and
    half way between samples adds half the (signed) FTW; ``Nco.block`` started at any n0,
    any count, gives the table words of the closed-form accumulator."""
    s = _schedule_fixture()
    W, P = s.config.acc_bits, s.config.lut_addr_bits
    accs, ftws = _simulate_acc(s)
    n = np.arange(len(accs))
    assert s.acc_at(n).tolist() == accs
    np.testing.assert_array_equal(s.cycles_at(n.astype(float)), np.array(accs) / 2.0**W)
    half = s.cycles_at(n + 0.5)
    want = np.array([(a + f / 2) / 2**W for a, f in zip(accs, ftws, strict=True)]) % 1.0
    d = (half - want + 0.5) % 1.0 - 0.5
    assert np.max(np.abs(d)) < 1e-12
    nco = Nco(s)
    addr = np.array(accs) >> (W - P)
    rng = np.random.default_rng(3)
    for n0, count in [(0, len(accs)), (1, 1), (95, 2), (191, 7)] + [
            (int(a), int(b)) for a, b in zip(rng.integers(0, 400, 20), rng.integers(1, 80, 20),
                                             strict=True)]:
        lo = nco.block(n0, count)
        np.testing.assert_array_equal(lo[0::2], nco.cos[addr[n0: n0 + count]])
        np.testing.assert_array_equal(lo[1::2], nco.sin[addr[n0: n0 + count]])


def test_nco_schedule_interval_not_multiple_of_update():
    """A schedule whose interval is not a whole number of update periods (possible through
    the constructor and ``from_meta``, which the ground uses; only ``from_frequency``
    refuses it) must either be refused or be applied by the streaming NCO as the documented
    closed form defines it (u = floor((n - S[i]) / U), restarting at each interval start).
    The payload's Nco.block and the ground's acc_at must never disagree silently."""
    cfg = NcoConfig(acc_bits=32, lut_addr_bits=10, lut_amp_bits=12, update_samples=16)
    meta = {**cfg.to_meta(), "interval_samples": 100, "acc0": 0,
            "f0_ftw": [10**7, 3 * 10**7, 5 * 10**6], "f1_ftw": [1000, -5000, 7]}
    try:
        s = NcoSchedule.from_meta(meta)
    except ValueError:
        return
    accs, _ = _simulate_acc(s)
    assert s.acc_at(np.arange(len(accs))).tolist() == accs  # the closed form is the definition
    nco = Nco(s)
    lo = nco.block(0, len(accs))
    np.testing.assert_array_equal(lo[0::2], nco.cos[np.array(accs) >> (32 - 10)])


def test_nco_schedule_from_frequency():
    """The quantised schedule follows a linear frequency law: at the centre of every update
    period the FTW is within F0's rounding (1/2) plus u times F1's rounding (1/2) of the law,
    and the schedule's start phase is the requested one to 2^-W."""
    cfg = NcoConfig(acc_bits=40, lut_addr_bits=10, lut_amp_bits=12, update_samples=64)
    fs, T, ni = 32e6, 64 * 10, 6

    def law(n):  # Hz at ADC sample n
        return 3.1e6 + 0.731 * n

    s = NcoSchedule.from_frequency(cfg, law, fs, T, ni, 0.3)
    assert s.acc0 == round(0.3 * 2**40)
    accs, ftws = _simulate_acc(s)
    scale = 2.0**40 / fs
    for i in range(ni):
        for u in range(10):
            n = i * T + u * 64
            assert abs(ftws[n] - law(n + 32) * scale) <= 0.5 + 0.5 * u + 1e-6
