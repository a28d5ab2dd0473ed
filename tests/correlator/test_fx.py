"""The FX mode on a wideband signal (telemetry phase-modulated on the carrier): the residual
delay is recovered without noise, and with noise the scatter over sessions matches the
formal sigma."""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import short
from scipy.stats import chi2

from rings_payload.cli import main
from rings_payload.correlator.fx import fx_correlate
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth

TONES = [{"name": "tlm", "freq_hz": 32e9, "modulation": "pm-bpsk", "mod_index_rad": 1.2,
          "symbol_rate_hz": 19876.5}, {"name": "t100k", "freq_hz": 32.0001e9}]
RX = {"model": "fast", "channel_rate_hz": 100000.0, "decimation": 4, "frame_samples": 1000}


def _scn(**kw):
    return short(session={"duration_s": 4.0, **kw.pop("session", {})}, tones=TONES,
                 receiver=RX, **kw)


def test_noiseless_fx_recovers_the_residual_delay(tmp_path):
    """A 1e-6 rad a-priori direction error leaves a residual of ~0.16 us in the model; the
    FX fringe fit finds it, and what is left is within 5 formal sigmas (the data's own
    self-noise sets the sigma without thermal noise)."""
    sc = _scn(session={"seed": 5}, noise={"thermal": False},
              target={"prior_direction_error_rad": 1e-6})
    run = generate(sc, tmp_path)
    s = fx_correlate([run["collection"]]).summary(Truth.load(run["truth"]))
    apriori_error = s["apriori_delay_s"] - s["delay_true_s"]
    assert abs(apriori_error) > 1e-7  # the test has something to find
    assert abs(s["delay_error_s"]) < 0.05 * abs(apriori_error)
    assert abs(s["delay_error_s"]) < 5 * s["delay_sigma_s"]


def test_fx_scatter_matches_its_formal_sigma(tmp_path):
    """n sessions with thermal noise: (n-1) s^2 / sigma^2 is chi-square(n-1), so s / sigma
    lies in the 99.9 % interval; the mean is within 3.3 standard errors of zero."""
    n = 12
    err, sig = [], []
    for i in range(n):
        run = generate(_scn(session={"seed": 300 + i}), tmp_path / f"s{i}")
        s = fx_correlate([run["collection"]]).summary(Truth.load(run["truth"]))
        err.append(s["delay_error_s"])
        sig.append(s["delay_sigma_s"])
    err = np.array(err)
    formal = math.sqrt(np.mean(np.square(sig)))
    lo, hi = (math.sqrt(v / (n - 1)) for v in chi2.ppf([0.0005, 0.9995], n - 1))
    ratio = np.std(err, ddof=1) / formal
    assert lo < ratio < hi, f"scatter / formal sigma = {ratio:.3f}"
    assert abs(err.mean()) < 3.3 * formal / math.sqrt(n)


def test_fx_cli_writes_the_visibilities(tmp_path):
    run = generate(_scn(), tmp_path / "r")
    out = tmp_path / "fx.h5"
    r = CliRunner().invoke(main, ["correlate", str(run["collection"]), "--mode", "fx",
                                  "--truth", str(run["truth"]), "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.output)
    assert s["mode"] == "fx" and s["tone"] == "tlm" and "delay_error_s" in s
    with h5py.File(out) as f:
        v = f["fx/visibilities"][()]
        assert v.shape == (s["n_ap"], s["fft_len"]) and np.iscomplexobj(v)
        assert f["fx/freqs_hz"].shape == (s["fft_len"],)
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = CliRunner().invoke(main, ["correlate", str(run["collection"]), "--mode", "fx",
                                  "--out", str(out)])
    assert r.exit_code == 2 and "--force" in r.output
    r = CliRunner().invoke(main, ["correlate", str(run["collection"]), "--mode", "fx",
                                  "--tone", "nope", "--out", str(tmp_path / "x.h5")])
    assert r.exit_code == 2 and "accepted: tlm, t100k" in r.output


@pytest.mark.dask
def test_fx_on_a_dask_local_cluster_gives_the_serial_numbers(tmp_path):
    """A long correlation split into chunks of accumulation periods on 2 workers: the
    visibilities and the fit are bit-identical to the serial run."""
    run = generate(_scn(), tmp_path)
    a = fx_correlate([run["collection"]])
    b = fx_correlate([run["collection"]], workers=2, aps_per_task=16)
    assert np.array_equal(a.visibilities, b.visibilities)
    assert a.delay_s == b.delay_s and a.sigma_s == b.sigma_s


def test_anchored_fringe_rotation_matches_the_per_sample_rotation(tmp_path):
    """The FX rotation by phasor recursion between exact anchors equals the per-sample
    rotation to ROT_TOL_CYCLES (|difference| <= 2 pi tol |x|) over whole recordings of both
    stations, one of whose clocks jumps by 40 ns (the ground models the jump).  Blocks are
    cut at the model's known kinks (the jump, the NCO's segments, the a-priori delay's
    interval ends) and none fails its check; with those cuts withheld, blocks across a kink
    fail theirs, and only those: their sub-blocks of ROT_SUB samples are anchored again (one
    still failing is rotated sample by sample), to the same tolerance."""
    from rings_payload.correlator import rotation as fx
    from rings_payload.correlator.pipeline import setup

    run = generate(_scn(faults={"clock_step_s": 4e-8, "clock_step_at_s": 1.7}), tmp_path)
    su = setup([str(run["collection"])], None, 1)
    assert any(c.jump_kind == "time" for c in su.clocks)
    n = 4096
    for j in range(2):
        rec, delay, clock = su.rs.recs[(j, 0)], su.gm.delay[j], su.clocks[j]
        starts = np.arange(rec.n_samples // n, dtype=np.int64) * n
        want = np.stack([fx.residual(rec, delay, clock, int(s), n) for s in starts])
        x = np.abs(np.stack([rec.samples(int(s), n) for s in starts]))
        tol = fx.tolerance(rec, delay)
        assert tol == fx.ROT_TOL_CYCLES  # a short recording: the base tolerance
        cuts = fx.kinks(rec, delay, clock, rec.nco, 0,
                        rec.n_samples)
        seconds = rec.n_samples / rec.sample_rate_hz
        # the NCO's 1 s segments and the a-priori delay's 1 s intervals, and the jump
        assert math.floor(seconds) - 1 <= cuts.size <= 2 * math.ceil(seconds) + 2
        raw = (rec.read(0, rec.n_samples), 0)
        for given in (None, np.zeros(0, dtype=np.int64)):
            an = fx.anchored(rec, delay, clock, starts, np.full(starts.size, n),
                             np.arange(starts.size) * n, raw, cuts=given)
            got = np.empty((starts.size, n), dtype=complex)
            fx.rotate_into(an, raw, got)
            assert np.all(np.abs(got - want) <= 2 * np.pi * tol * x + 1e-9)
            if given is None:  # cut at the kinks: no block needed the fallback
                assert an.fix.shape[0] == 0
            else:  # only blocks across a kink failed their check and were re-anchored
                f = an.fix_idx >= 0
                assert f.any()
                lo, hi = an.bs[f][:, None], (an.bs + an.bl)[f][:, None]
                assert np.all(np.any((cuts[None, :] > lo) & (cuts[None, :] < hi), axis=1))
        if clock.jump_kind:
            g_jump = (clock.jump_t_s - rec.start_s) * \
                rec.sample_rate_hz
            assert np.any(np.abs(cuts - g_jump) <= 1)


def test_rotation_blocks_cover_the_runs_once_and_never_straddle_a_cut():
    """blocks(): every sample of every run in exactly one block, in order, no block longer
    than asked or across a cut, the output positions following the samples."""
    from rings_payload.correlator.rotation import blocks

    rng = np.random.default_rng(7)
    for _ in range(500):
        n, runs = int(rng.integers(1, 50)), int(rng.integers(1, 6))
        starts = np.cumsum(rng.integers(max(n - 2, 1), n + 3, runs))
        dest = np.arange(runs) * n
        cuts = np.unique(rng.integers(0, starts[-1] + n + 5, rng.integers(0, 8)))
        size = int(rng.integers(1, 20))
        bs, bl, bd = blocks(starts, np.full(runs, n), dest, size, cuts)
        want = np.concatenate([np.arange(s, s + n) for s in starts])
        got = np.concatenate([np.arange(s, s + m) for s, m in zip(bs, bl, strict=True)])
        assert np.array_equal(got, want)
        assert np.all((bl >= 1) & (bl <= size)) and np.all(np.diff(bd) > 0)
        run = np.searchsorted(np.arange(1, runs + 1) * n, np.cumsum(bl) - bl, side="right")
        assert np.array_equal(bd, dest[run] + bs - starts[run])
        assert not np.any((cuts[None, :] > bs[:, None]) & (cuts[None, :] < (bs + bl)[:, None]))


@pytest.mark.parametrize("lb", [1, 15, 16, 1000, 1024])
@pytest.mark.parametrize("alpha", [0.0, 3e-14, 2e-11])
def test_row_phasor_rotation_meets_its_error_bound(lb, alpha):
    """rows_mul(x) = x exp(2 pi j (c0 + beta n + alpha n^2)) but for the cross term it
    leaves out: the phase error stays within rows_error(alpha, lb) (plus float64
    rounding, ~1e-12 cycle for the ~130 cycles of the block) and reaches at least a
    quarter of it where that is above the rounding (the bound is not loose)."""
    from rings_payload.numerics.phasor import ROW, rows_error, rows_mul

    rng = np.random.default_rng(lb)
    raw = rng.integers(-2000, 2000, 2 * (lb + 7)).astype(np.int16)
    c0, beta = 0.37, 0.1234567
    out = np.full(lb + 3, np.nan, dtype=complex)  # a margin either side stays untouched
    rows_mul(raw, 7, out.view(np.float64), 1, lb, c0, beta, alpha, np.empty((2, ROW)))
    x = raw[14: 14 + 2 * lb].astype(float).view(complex)
    n = np.arange(lb)
    err = np.angle(out[1: 1 + lb] / (x * np.exp(2j * np.pi * (c0 + beta * n + alpha * n * n))))
    bound = rows_error(alpha, lb)
    assert np.abs(err).max() / (2 * np.pi) <= bound + 1e-12
    if bound > 1e-9:
        assert np.abs(err).max() / (2 * np.pi) >= 0.25 * bound
    assert np.isnan(out[0]) and np.isnan(out[-2:]).all()


@pytest.mark.parametrize("n", [16, 256, 1024, 4096])
def test_cross_spectrum_kernel_equals_its_formula(n):
    """The cross-spectrum kernel (fractional-delay phasors by rows, exact every 256 bins)
    equals Z1 conj(Z2) exp(-2 pi j f_k delta / f_s) summed per AP row,
    with f_k in FFT order, to float64 rounding."""
    from rings_payload.correlator.fx import _cross_acc

    rng = np.random.default_rng(n)
    Z1 = rng.standard_normal((5, 2 * n)).view(complex)
    Z2 = rng.standard_normal((5, 2 * n)).view(complex)
    delta = rng.uniform(-0.5, 0.5, 5)
    row = np.array([0, 0, 1, 2, 2])
    acc = np.zeros((3, 2, n))
    _cross_acc(Z1, Z2, delta, row, acc)
    V = acc[:, 0] + 1j * acc[:, 1]
    W = Z1 * np.conj(Z2) * np.exp(-2j * np.pi * np.fft.fftfreq(n)[None, :] * delta[:, None])
    want = np.stack([W[0] + W[1], W[2], W[3] + W[4]])
    assert np.abs(V - want).max() < 1e-13 * np.abs(want).max()


QSO = [{"name": "qso", "freq_hz": 32e9, "modulation": "noise", "noise_bandwidth_hz": 6e4,
        "noise_lines": 256}, {"name": "t100k", "freq_hz": 32.0001e9},
       {"name": "t200k", "freq_hz": 32.0002e9}]


def test_quasar_like_noise_source_is_noise_like_and_fx_finds_its_delay(tmp_path):
    """A noise source (256 random-phase lines over 60 kHz, the same emission at both
    stations): its recorded samples have the circular-Gaussian moment ratio
    E|z|^4 / E|z|^2^2 = 2 - 1/K (to 3 %) and nearly all their power inside the band; FX
    recovers a 1e-6 rad a-priori error's ~0.16 us residual from it (noiseless) to 5 % and
    5 formal sigmas; the tone correlator leaves the noise channel out and uses the two
    carriers."""
    from rings_payload.correlator.pipeline import correlate
    from rings_payload.recording.reader import open_recording

    sc = short(session={"duration_s": 4.0, "seed": 5}, tones=QSO, receiver=RX,
               noise={"thermal": False}, target={"prior_direction_error_rad": 1e-6})
    run = generate(sc, tmp_path)
    rec = open_recording(next(m for m in run["recordings"] if "GEO-E_qso" in m.name))
    assert rec.glob["rings:signal"]["kind"] == "noise"
    z = rec.samples(0, rec.n_samples)
    p2 = np.mean(np.abs(z) ** 2)
    assert abs(np.mean(np.abs(z) ** 4) / p2**2 / (2 - 1 / 256) - 1) < 0.03
    spec = np.abs(np.fft.fft(z)) ** 2
    inband = np.abs(np.fft.fftfreq(z.size, 1 / 1e5)) <= 3.1e4
    assert spec[inband].sum() / spec.sum() > 0.99
    s = fx_correlate([run["collection"]], tone="qso").summary(Truth.load(run["truth"]))
    apriori_error = s["apriori_delay_s"] - s["delay_true_s"]
    assert abs(apriori_error) > 1e-7
    assert abs(s["delay_error_s"]) < 0.05 * abs(apriori_error)
    assert abs(s["delay_error_s"]) < 5 * s["delay_sigma_s"]
    res = correlate([run["collection"]])
    assert res.rs.tone_names == ["t100k", "t200k"]
