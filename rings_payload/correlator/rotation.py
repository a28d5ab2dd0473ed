"""Fringe rotation: a recording's samples counter-rotated by the phase the receiver and the
a-priori model put in, the first step of both correlators (:mod:`.tonephase`, :mod:`.fx`).

For file samples at station times ``T`` (from their global index, :func:`.tonephase.
global_at`), with the ground's clock estimate ``x_hat`` (true time ``t_hat = T - x_hat``),
the logged NCO phase ``psi`` and the a-priori delay ``dtau`` at the sky frequency ``f``::

    z = x exp(+2 pi j [psi(T) + f (dtau(t_hat) + x_hat(T))] - j w0 (t_hat - t_ev))

(``w0``: an extra counter-rotation in rad/s about ``t_ev``, the tone correlator's residual
rate; 0 for FX).  :func:`residual` evaluates it at every sample (the reference).  The fast
path plans first (:func:`anchored`):

* the runs to rotate are cut in blocks of at most :data:`ROT_BLOCK` samples, and also at the
  phase model's known kinks (:func:`kinks`: the a-priori delay's interval ends, the NCO
  model's segments, a clock jump the ground fitted), so that a block holds one smooth piece;
* each block's phase is evaluated exactly at 6 anchors on its own samples (first, second,
  quarter, half, three quarters, last) and checked against the quadratic through three of
  them (:func:`rings_payload.numerics.phasor.fit_block`);
* a block that fails (a kink nothing announced: a capture boundary, an undetected jump) is
  anchored again in sub-blocks of :data:`ROT_SUB`, and a sub-block that fails too is
  rotated sample by sample.

:func:`rotate_into` then runs the phasor recursion per block (:mod:`rings_payload.numerics.phasor`:
the vectorised row x column product where its cross term is within tolerance, else the
exact chains) and copies the pre-rotated failures in.  Agreement with the per-sample
rotation to :data:`ROT_TOL_CYCLES` (or the exact phase's own precision late in long
recordings, :func:`tolerance`), tested (tests/test_fx.py, tests/test_correlator.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rings_payload.geometry.delaypoly import cycles_at
from rings_payload.numerics.jit import cached_njit
from rings_payload.numerics.phasor import (
    OFFSETS,
    ROW,
    chains_mul,
    check_tolerance,
    fit_block,
    rows_error,
    rows_mul,
)
from rings_payload.recording.indexmap import file_at, global_at

ROT_BLOCK = 1024  # samples between exact anchors of the fringe rotation
ROT_SUB = 128  # anchors of a block that fails its check: sub-blocks, so that only the one
# holding the kink (a delay-polynomial interval boundary, a clock jump) goes sample by sample
ROT_TOL_CYCLES = 1e-8  # largest quadratic-vs-exact phase difference at the check anchors


@cached_njit
def _rotate(x, t, psi, xh, f, w0, t_ev, d_lo, d_h, tau0, coef, out):
    """The reference rotation, every phase evaluated at every sample."""
    for n in range(x.size):
        th = t[n] - xh[n]
        dc = cycles_at(f, th, d_lo, d_h, tau0, coef)[0] + f * xh[n]
        c = psi[n] - math.floor(psi[n]) + dc
        ph = 2.0 * math.pi * (c - math.floor(c)) - w0 * (th - t_ev)
        out[n] = x[n] * complex(math.cos(ph), math.sin(ph))


@cached_njit
def _fit(c_anch, bl, tol, coef, bad):
    """Block ``i`` (``bl[i]`` samples, anchors ``c_anch[i]``): ``coef[i] = (c0, beta,
    alpha)``, the quadratic through its anchors (:func:`rings_payload.numerics.phasor.fit_block`),
    with ``alpha = 0`` where the quadratic term stays below ``tol / 2`` over the block (a
    linear phase, cheaper); ``bad[i]``: it fails the check at ``tol / 2``."""
    for i in range(bl.size):
        lb = bl[i]
        ok, c0, beta, alpha = fit_block(c_anch[i], max(lb - 1, 1), 0.5 * tol)
        if abs(alpha) * lb * lb <= 0.5 * tol:
            alpha = 0.0
        coef[i, 0], coef[i, 1], coef[i, 2] = c0, beta, alpha
        bad[i] = not ok


@cached_njit(fastmath={"contract"})
def _rotate_blocks(raw, s0, bs, bl, bd, d0, k0, k1, coef, tol, outf, fix_idx, fix):
    """Blocks ``k0 .. k1-1``: the ``bl[i]`` samples from file index ``bs[i]`` (``raw``: the
    interleaved components of the file from ``s0`` on) into the complex samples of ``outf``
    (interleaved float64) from ``bd[i] - d0``, rotated by the phase ``coef[i]`` (:func:`_fit`)
    -- or, if ``fix_idx[i] >= 0`` (a block that failed its check), copied from that row of
    ``fix``.  The fit meets the anchors within ``tol / 2``; the other half goes to the
    recursion: where the row-phasor cross term stays below it
    (:func:`rings_payload.numerics.phasor.rows_error`)
    :func:`~rings_payload.numerics.phasor.rows_mul` runs, else the exact quadratic chains.
    (FMA contraction only, no reassociation: reproducible on a machine.)"""
    col = np.empty((2, ROW))
    out = outf.view(np.complex128)
    for i in range(k0, k1):
        lb, d = bl[i], bd[i] - d0
        if fix_idx[i] >= 0:
            out[d: d + lb] = fix[fix_idx[i], :lb]
            continue
        c0, beta, alpha = coef[i, 0], coef[i, 1], coef[i, 2]
        if rows_error(alpha, lb) <= 0.5 * tol:
            rows_mul(raw, bs[i] - s0, outf, d, lb, c0, beta, alpha, col)
        else:
            chains_mul(raw, bs[i] - s0, out, d, lb, c0, beta, alpha)


@cached_njit
def _cut(starts, lengths, dest, block, cuts, out_s, out_l, out_d):
    """The blocks of :func:`blocks` into ``out_*`` (empty arrays: count only); returns
    how many."""
    nb = 0
    c = 0
    for r in range(starts.size):
        a, end = starts[r], starts[r] + lengths[r]
        while c < cuts.size and cuts[c] <= a:  # cuts sorted; runs need not be
            c += 1
        while c > 0 and cuts[c - 1] > a:
            c -= 1
        j = c
        while a < end:
            b = end
            if j < cuts.size and cuts[j] < end:
                b = cuts[j]
                j += 1
            while a < b:  # the piece [a, b) in blocks of at most `block`
                m = min(block, b - a)
                if out_s.size:
                    out_s[nb], out_l[nb], out_d[nb] = a, m, dest[r] + a - starts[r]
                nb += 1
                a += m
    return nb


def blocks(starts, lengths, dest, block: int = ROT_BLOCK, cuts=None):
    """Runs (``lengths[r]`` file samples from ``starts[r]``, to the output position
    ``dest[r]``) cut at the file indices ``cuts`` (sorted; a block then starts there) and in
    blocks of at most ``block`` samples: ``(start, length, dest)`` of each block, in run
    order."""
    starts, lengths, dest = (np.ascontiguousarray(x, dtype=np.int64)
                             for x in (starts, lengths, dest))
    cuts = np.zeros(0, dtype=np.int64) if cuts is None else np.ascontiguousarray(cuts,
                                                                                dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    nb = _cut(starts, lengths, dest, int(block), cuts, none, none, none)
    out = [np.empty(nb, dtype=np.int64) for _ in range(3)]
    _cut(starts, lengths, dest, int(block), cuts, *out)
    return tuple(out)


def kinks(rec, delay, clock, nco, i0: int, i1: int) -> np.ndarray:
    """File indices in ``(i0, i1)`` at which the rotation phase's model starts a new piece
    (the a-priori delay's next interval, the NCO model's next segment, a clock jump the
    ground fitted): blocks are cut there, so that none fails its anchor check for a kink
    known in advance.  Each is the first sample at or after the break."""
    fs = rec.sample_rate_hz
    t_start = rec.start_s
    T0, T1 = (t_start + float(global_at(rec, [i])[0]) / fs for i in (i0, max(i1 - 1, i0)))
    x0 = float(np.broadcast_to(clock(T0), ()))
    t_delay = delay.breaks_s(T0 - x0 - 1.0, T1 - x0 + 1.0)  # true times
    T = [nco.breaks_s(T0, T1), t_delay + np.broadcast_to(clock(t_delay), t_delay.shape)]
    if getattr(clock, "jump_kind", ""):
        T.append(np.array([clock.jump_t_s]))
    T = np.concatenate(T)
    g = np.ceil((T[(T > T0) & (T < T1)] - t_start) * fs).astype(np.int64)
    i = file_at(rec, g)
    return np.unique(i[(i > i0) & (i < i1)])


def tolerance(rec, delay) -> float:
    """The anchors' check tolerance for a recording: :data:`ROT_TOL_CYCLES`, or the
    precision of the exact phase at its last sample's time where that is coarser
    (:func:`rings_payload.numerics.phasor.check_tolerance`; the rotation turns at up to ``f`` times
    the a-priori delay rate)."""
    t_end = rec.start_s + (
        float(global_at(rec, [rec.n_samples - 1])[0]) + 1.0) / rec.sample_rate_hz
    return check_tolerance(ROT_TOL_CYCLES, rec.sky_freq_hz * delay.max_rate,
                           t_end)


def _exact(rec, delay, clock, x: np.ndarray, idx: np.ndarray, w0: float, t_ev: float,
           nco) -> np.ndarray:
    """The per-sample rotation of the complex samples ``x`` at file indices ``idx``."""
    t = rec.start_s + global_at(rec, idx) / rec.sample_rate_hz
    nco = nco or rec.nco
    xh = np.ascontiguousarray(np.broadcast_to(clock(t), t.shape), dtype=float)
    out = np.empty(idx.size, dtype=np.complex128)
    f = rec.sky_freq_hz
    _rotate(np.ascontiguousarray(x, dtype=np.complex128), t, nco.cycles(t), xh, f, float(w0),
            float(t_ev), delay.t_lo_s, delay.h_s, delay.tau0_s, delay.coef, out)
    return out


def residual(rec, delay, clock, start: int, count: int, w0: float = 0.0,
             t_ev: float = 0.0, nco=None) -> np.ndarray:
    """Rotated samples ``z`` of file samples ``start .. start+count-1``, every phase
    evaluated at every sample (the reference of :func:`rotate_into`)."""
    return _exact(rec, delay, clock, rec.samples(start, count),
                  np.arange(start, start + count, dtype=np.int64), w0, t_ev, nco)


def anchor_cycles(rec, delay, clock, bs, bl, w0: float = 0.0, t_ev: float = 0.0,
                  nco=None) -> np.ndarray:
    """The rotation phase (cycles, any whole-cycle offset) ``(blocks, 6)`` at the anchors
    :data:`~rings_payload.numerics.phasor.OFFSETS` ``x (bl - 1)`` (the first and the last sample of
    a block are anchors, so a block that ends at a kink is fitted on its side of it; one
    sample: ``x 1``) of the blocks of ``bl`` file samples from ``bs``; a real file position
    ``p`` is at global index ``global_at(floor p) + frac p``."""
    bs, bl = np.asarray(bs, dtype=np.int64), np.asarray(bl, dtype=np.int64)
    nco = nco or rec.nco
    offs = OFFSETS[None, :] * np.maximum(bl - 1, 1)[:, None]  # the block's own samples
    offs[:, 1] = 1.0
    p = (bs[:, None] + offs).ravel()
    ip = np.minimum(np.floor(p).astype(np.int64), rec.n_samples - 1)
    g = global_at(rec, ip) + (p - ip)
    T = rec.start_s + g / rec.sample_rate_hz
    xh = np.broadcast_to(clock(T), T.shape)
    f = rec.sky_freq_hz
    th = T - xh
    c = nco.cycles(T) + delay.cycles(f, th) + f * xh - w0 * (th - t_ev) / (2.0 * math.pi)
    return c.reshape(bs.size, 6)


@dataclass
class Anchored:
    """What the rotation of a set of blocks needs besides their samples: the blocks
    (file start ``bs``, length ``bl``, output position ``bd``; from :func:`blocks`), their
    phase ``coef`` (``(blocks, 3)``, :func:`_fit` of their :func:`anchor_cycles`), the check
    tolerance ``tol``, and the blocks that fail their check already rotated:
    ``fix[fix_idx[i]]`` (``-1``: none)."""

    bs: np.ndarray
    bl: np.ndarray
    bd: np.ndarray
    coef: np.ndarray
    tol: float
    fix_idx: np.ndarray
    fix: np.ndarray


def _plan(rec, delay, clock, bs, bl, L, tol, raw, s0, w0, t_ev, nco):
    """``(coef, fix_idx, fix)`` for blocks of at most ``L`` samples: their fitted phase, and
    the blocks failing their check re-anchored every :data:`ROT_SUB` samples (the same
    recursion, one call for all of them), the sub-blocks failing theirs rotated sample by
    sample (one call)."""
    c = anchor_cycles(rec, delay, clock, bs, bl, w0, t_ev, nco)
    coef = np.empty((bl.size, 3))
    bad = np.zeros(bl.size, dtype=np.bool_)
    _fit(c, bl, tol, coef, bad)
    fix_idx = np.full(bl.size, -1, dtype=np.int64)
    sel = np.flatnonzero(bad)
    fix = np.zeros((sel.size, L), dtype=np.complex128)
    if sel.size == 0:
        return coef, fix_idx, fix
    fix_idx[sel] = np.arange(sel.size)
    fs, fl = bs[sel], bl[sel]
    if L <= ROT_SUB:  # sample by sample
        rows = np.repeat(np.arange(sel.size), fl)
        pos = np.arange(fl.sum()) - np.repeat(np.cumsum(fl) - fl, fl)
        idx = fs[rows] + pos
        comp = raw[2 * (idx - s0)[:, None] + np.arange(2)].astype(np.float64)
        fix[rows, pos] = _exact(rec, delay, clock, comp[:, 0] + 1j * comp[:, 1], idx, w0,
                                t_ev, nco)
        return coef, fix_idx, fix
    ss, sl, sd = blocks(fs, fl, np.arange(sel.size) * L, ROT_SUB)
    sub_coef, sub_idx, sub_fix = _plan(rec, delay, clock, ss, sl, ROT_SUB, tol, raw, s0, w0,
                                       t_ev, nco)
    _rotate_blocks(raw, s0, ss, sl, sd, 0, 0, ss.size, sub_coef, tol,
                   fix.reshape(-1).view(np.float64), sub_idx, sub_fix)
    return coef, fix_idx, fix


def anchored(rec, delay, clock, starts, lengths, dest, raw, w0: float = 0.0,
             t_ev: float = 0.0, nco=None, tol: float | None = None,
             cuts: np.ndarray | None = None) -> Anchored:
    """The :class:`Anchored` of the runs of ``lengths[r]`` file samples from ``starts[r]``
    (rotated to ``dest[r]``), in :func:`blocks` cut at the model's :func:`kinks`; ``raw =
    (components, s0)``: the file's samples from ``s0`` on, covering the runs; ``tol``:
    :func:`tolerance` and ``cuts``: :func:`kinks` (over the runs at least), if the caller
    has them."""
    starts, lengths = np.asarray(starts, dtype=np.int64), np.asarray(lengths, dtype=np.int64)
    nco = nco or rec.nco
    tol = tolerance(rec, delay) if tol is None else tol
    if cuts is None:
        cuts = kinks(rec, delay, clock, nco, int(starts.min()), int((starts + lengths).max()))
    bs, bl, bd = blocks(starts, lengths, dest, ROT_BLOCK, cuts)
    coef, fix_idx, fix = _plan(rec, delay, clock, bs, bl, ROT_BLOCK, tol, raw[0], raw[1], w0,
                               t_ev, nco)
    return Anchored(bs, bl, bd, coef, tol, fix_idx, fix)


def rotate_into(anch: Anchored, raw, out: np.ndarray, k0: int = 0, k1: int | None = None,
                d0: int = 0) -> None:
    """Blocks ``k0 .. k1-1`` of ``anch`` (default: all) rotated into the flat complex
    ``out`` (C-contiguous, any shape) at their positions less ``d0``; ``raw = (components,
    s0)`` as for :func:`anchored`."""
    k1 = anch.bs.size if k1 is None else k1
    if k1 > k0:
        _rotate_blocks(raw[0], raw[1], anch.bs, anch.bl, anch.bd, d0, k0, k1, anch.coef,
                       anch.tol, out.reshape(-1).view(np.float64), anch.fix_idx, anch.fix)


def rotate_runs(rec, delay, clock, file_starts, n: int, w0: float = 0.0,
                t_ev: float = 0.0, nco=None) -> np.ndarray:
    """Rotated samples of the runs ``file_starts[a] .. + n``, one per row (``nco``: the
    recording's parsed ``rings:nco``, to save parsing it again)."""
    file_starts = np.asarray(file_starts, dtype=np.int64)
    out = np.empty((file_starts.size, n), dtype=np.complex128)
    if file_starts.size:
        s0 = int(file_starts.min())
        raw = (rec.read(s0, int(file_starts.max()) + n - s0), s0)
        an = anchored(rec, delay, clock, file_starts, np.full(file_starts.size, n),
                      np.arange(file_starts.size) * n, raw, w0, t_ev, nco)
        rotate_into(an, raw, out)
    return out
