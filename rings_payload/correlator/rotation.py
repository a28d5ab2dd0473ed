"""Fringe rotation: a recording's samples counter-rotated by the phase the receiver and the
a-priori model put in, the first step of both correlators (:mod:`.tonephase`, :mod:`.fx`).

For file samples at station times ``T`` (from their global index,
:func:`rings_payload.recording.indexmap.global_at`), with the ground's clock estimate
``x_hat`` (true time ``t_hat = T - x_hat``), the logged NCO phase ``psi`` and the a-priori
delay ``dtau`` at the sky frequency ``f``::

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

:func:`rotate_into` then runs the phasor recursion per block
(:mod:`rings_payload.numerics.phasor`: the vectorised row x column product where its cross
term is within tolerance, else the exact chains) and copies the pre-rotated failures in.
Agreement with the per-sample rotation to :data:`ROT_TOL_CYCLES` (or the exact phase's own
precision late in long recordings, :func:`tolerance`), tested
(tests/correlator/test_fx.py, tests/correlator/test_correlator.py).

Size: over 400 lines with its numpydoc, under 300 of code; the rotation plan and the kernels
that execute it belong together.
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
    """Runs of file samples cut into blocks at given indices and at a maximum length.

    Parameters
    ----------
    starts, lengths, dest : array_like of int
        Per run ``r``: its first file sample, its number of samples, and the output
        position of its first sample.
    block : int
        Longest block, samples.
    cuts : array_like of int, optional
        Sorted file indices at which a block must start (a cut at or before a run's
        first sample, or at or past its end, does not cut that run).

    Returns
    -------
    start, length, dest : ndarray of int64
        One entry per block: its first file sample, its length and its output position
        (``dest[r] + start - starts[r]``); runs in the given order (they need not be
        sorted), each run's blocks in ascending order.  Each piece between cuts is cut
        from its start into blocks of ``block`` samples, the last one shorter.
    """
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
    """File indices at which the rotation phase's model starts a new piece.

    Blocks are cut there (:func:`blocks`), so that none fails its anchor check for a kink
    known in advance.

    Parameters
    ----------
    rec : Recording
        The station's recording (sky frequency ``f``, sample timing, logged NCO).
    delay : DelayPolynomial
        The ground's a-priori delay model of this station, ``dtau(t)`` at true time
        (:attr:`.apriori.GroundModel.delay`).
    clock : ClockEstimate
        The ground's clock estimate, ``x_hat(T)`` (s), called with station times.
    nco : NcoModel or IntegerNcoModel
        The recording's NCO model.
    i0, i1 : int
        The span of file samples looked at.

    Returns
    -------
    ndarray of int64
        Sorted, unique file indices strictly inside ``(i0, i1)``: for each break, the first
        sample at or after it.

    Notes
    -----
    With ``T0``, ``T1`` the station times of file samples ``i0`` and ``i1 - 1`` the breaks
    are: the NCO model's segment starts in ``(T0, T1)`` (``nco.breaks_s``); the a-priori
    delay's interval starts over the true times ``[T0 - x0 - 1, T1 - x0 + 1]``
    (``x0 = x_hat(T0)``), moved to station time as ``t + x_hat(t)``; and the time of a
    clock jump the ground fitted (``clock.jump_t_s``).  A break at station time ``T`` in
    ``(T0, T1)`` becomes global index ``ceil((T - start_s) f_s)`` and then a file index
    (:func:`~rings_payload.recording.indexmap.file_at`); breaks in lost data are dropped.
    """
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
    """The anchors' check tolerance for a recording, cycles.

    Parameters
    ----------
    rec : Recording
        The recording (sky frequency, the time of its last sample).
    delay : DelayPolynomial
        The a-priori delay model (its bound on ``|d dtau / dt|``, ``max_rate``).

    Returns
    -------
    float
        :data:`ROT_TOL_CYCLES`, or the precision of the exact phase where that is coarser:
        ``max(ROT_TOL_CYCLES, 4 |f max_rate| ulp(|T_end| + 1))``, ``T_end`` the station time
        just past the last sample (:func:`rings_payload.numerics.phasor.check_tolerance`;
        the rotation turns at up to ``f`` times the a-priori delay rate).
    """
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
    """Rotated samples of file samples ``start .. start+count-1``, phase exact per sample.

    The reference that the fast path (:func:`anchored`, :func:`rotate_into`) is tested
    against.

    Parameters
    ----------
    rec : Recording
        The station's recording (sky frequency ``f``, sample timing, logged NCO).
    delay : DelayPolynomial
        The ground's a-priori delay model of this station, ``dtau(t)`` at true time
        (:attr:`.apriori.GroundModel.delay`).
    clock : ClockEstimate
        The ground's clock estimate, ``x_hat(T)`` (s), called with station times.
    start : int
        First file sample.
    count : int
        Number of samples.
    w0 : float
        Extra counter-rotation, rad/s of true time (0: none).
    t_ev : float
        True time about which ``w0`` turns, s.
    nco : NcoModel or IntegerNcoModel, optional
        The recording's parsed ``rings:nco`` (default: ``rec.nco``), to save parsing it
        again.

    Returns
    -------
    ndarray of complex128
        ``z = x exp(+2 pi j [psi(T) + f (dtau(t_hat) + x_hat(T))] - j w0 (t_hat - t_ev))``
        (module docstring), ``x`` the samples as recorded, ``T`` their station times,
        ``t_hat = T - x_hat(T)``.

    Notes
    -----
    Per sample, in float64: ``c = frac(psi(T)) + frac(f dtau(t_hat)) + f x_hat(T)`` (the
    delay term in split precision), phase ``2 pi frac(c) - w0 (t_hat - t_ev)``.
    """
    return _exact(rec, delay, clock, rec.samples(start, count),
                  np.arange(start, start + count, dtype=np.int64), w0, t_ev, nco)


def anchor_cycles(rec, delay, clock, bs, bl, w0: float = 0.0, t_ev: float = 0.0,
                  nco=None) -> np.ndarray:
    """The rotation phase at the 6 anchors of each block, cycles.

    Parameters
    ----------
    rec : Recording
        The station's recording (sky frequency ``f``, sample timing, logged NCO).
    delay : DelayPolynomial
        The ground's a-priori delay model of this station, ``dtau(t)`` at true time
        (:attr:`.apriori.GroundModel.delay`).
    clock : ClockEstimate
        The ground's clock estimate, ``x_hat(T)`` (s), called with station times.
    bs, bl : array_like of int
        Per block: its first file sample and its length.
    w0 : float
        Extra counter-rotation, rad/s of true time (0: none).
    t_ev : float
        True time about which ``w0`` turns, s.
    nco : NcoModel or IntegerNcoModel, optional
        The recording's parsed ``rings:nco`` (default: ``rec.nco``), to save parsing it
        again.

    Returns
    -------
    ndarray of float64
        ``(blocks, 6)``: ``psi(T) + frac(f dtau(t_hat)) + f x_hat(T) - w0 (t_hat - t_ev) /
        (2 pi)`` (the phase of :func:`residual` over ``2 pi``), not wrapped (it carries
        some whole-cycle offset).

    Notes
    -----
    The anchors are at the file positions ``bs + OFFSETS (bl - 1)``
    (:data:`~rings_payload.numerics.phasor.OFFSETS`: 0, 1/4, 1/2, 3/4, 1 of ``bl - 1``,
    and, second, ``bs + 1``): the first and the last sample of a block are anchors, so a
    block that ends at a kink is fitted on its side of it (``bl = 1``: ``bl - 1`` taken
    as 1).  A real file position ``p`` is at global index ``global_at(floor p) + frac p``
    (``floor p`` clamped to the last file sample).
    """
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
    """Plan the rotation of runs of file samples: blocks, their phase fits, the fixes.

    Parameters
    ----------
    rec : Recording
        The station's recording (sky frequency ``f``, sample timing, logged NCO).
    delay : DelayPolynomial
        The ground's a-priori delay model of this station, ``dtau(t)`` at true time
        (:attr:`.apriori.GroundModel.delay`).
    clock : ClockEstimate
        The ground's clock estimate, ``x_hat(T)`` (s), called with station times.
    starts, lengths, dest : array_like of int
        Per run: first file sample, number of samples, output position.
    raw : tuple
        ``(components, s0)``: the file's interleaved components from file sample ``s0``
        on (:meth:`~rings_payload.recording.reader.Recording.read`), covering the runs.
    w0 : float
        Extra counter-rotation, rad/s of true time (0: none).
    t_ev : float
        True time about which ``w0`` turns, s.
    nco : NcoModel or IntegerNcoModel, optional
        The recording's parsed ``rings:nco`` (default: ``rec.nco``), to save parsing it
        again.
    tol : float, optional
        The check tolerance (default: :func:`tolerance`).
    cuts : array_like of int, optional
        The model's kinks over the runs at least (default: :func:`kinks` over them).

    Returns
    -------
    Anchored
        The runs in :func:`blocks` of at most :data:`ROT_BLOCK` samples cut at the kinks,
        each block's quadratic phase, and the blocks that failed their check already
        rotated (re-anchored every :data:`ROT_SUB` samples, and per sample where that
        fails too).
    """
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
    """Rotate blocks of a plan into an output array.

    Parameters
    ----------
    anch : Anchored
        The plan (:func:`anchored`).
    raw : tuple
        ``(components, s0)`` as given to :func:`anchored`.
    out : ndarray of complex128
        C-contiguous, any shape, seen flat: block ``i`` goes to ``out.flat[bd[i] - d0 :
        bd[i] - d0 + bl[i]]``.
    k0, k1 : int
        The blocks to rotate, ``k0 .. k1-1`` (default: all).
    d0 : int
        Output position of ``out``'s first element.

    Notes
    -----
    Each block runs the phasor recursion of its quadratic
    (:mod:`rings_payload.numerics.phasor`): the row x column product where its cross term
    stays within half the tolerance, else the exact quadratic chains; a block that failed
    its check is copied from the plan's pre-rotated samples.  Nothing is bounds-checked:
    ``out`` and ``raw`` must cover the blocks.
    """
    k1 = anch.bs.size if k1 is None else k1
    if k1 > k0:
        _rotate_blocks(raw[0], raw[1], anch.bs, anch.bl, anch.bd, d0, k0, k1, anch.coef,
                       anch.tol, out.reshape(-1).view(np.float64), anch.fix_idx, anch.fix)


def rotate_runs(rec, delay, clock, file_starts, n: int, w0: float = 0.0,
                t_ev: float = 0.0, nco=None) -> np.ndarray:
    """Rotated samples of runs of ``n`` file samples, one run per row (the fast path).

    Parameters
    ----------
    rec : Recording
        The station's recording (sky frequency ``f``, sample timing, logged NCO).
    delay : DelayPolynomial
        The ground's a-priori delay model of this station, ``dtau(t)`` at true time
        (:attr:`.apriori.GroundModel.delay`).
    clock : ClockEstimate
        The ground's clock estimate, ``x_hat(T)`` (s), called with station times.
    file_starts : array_like of int
        First file sample of each run; every run must lie inside the data file.
    n : int
        Samples per run.
    w0 : float
        Extra counter-rotation, rad/s of true time (0: none).
    t_ev : float
        True time about which ``w0`` turns, s.
    nco : NcoModel or IntegerNcoModel, optional
        The recording's parsed ``rings:nco`` (default: ``rec.nco``), to save parsing it
        again.

    Returns
    -------
    ndarray of complex128
        ``(len(file_starts), n)``: row ``a`` is :func:`residual` of ``file_starts[a] ..
        file_starts[a] + n - 1`` to within the check tolerance (:func:`tolerance`).

    Notes
    -----
    The file span covering every run is read once; the runs are planned together
    (:func:`anchored`) and rotated (:func:`rotate_into`).
    """
    file_starts = np.asarray(file_starts, dtype=np.int64)
    out = np.empty((file_starts.size, n), dtype=np.complex128)
    if file_starts.size:
        s0 = int(file_starts.min())
        raw = (rec.read(s0, int(file_starts.max()) + n - s0), s0)
        an = anchored(rec, delay, clock, file_starts, np.full(file_starts.size, n),
                      np.arange(file_starts.size) * n, raw, w0, t_ev, nco)
        rotate_into(an, raw, out)
    return out
