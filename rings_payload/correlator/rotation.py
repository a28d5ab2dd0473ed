"""Fringe rotation: a recording's samples counter-rotated by the phase the receiver and the
a-priori model put in, the first step of both correlators (:mod:`.tonephase`, :mod:`.fx`).

For file samples at station times ``T`` (from their global index, :func:`.tonephase.
global_at`), with the ground's clock estimate ``x_hat`` (true time ``t_hat = T - x_hat``),
the logged NCO phase ``psi`` and the a-priori delay ``dtau`` at the sky frequency ``f``::

    z = x exp(+2 pi j [psi(T) + f (dtau(t_hat) + x_hat(T))] - j w0 (t_hat - t_ev))

(``w0``: an extra counter-rotation in rad/s about ``t_ev``, the tone correlator's residual
rate; 0 for FX).  :func:`residual` evaluates it at every sample (the reference);
:func:`rotate_into` at 6 anchors per :data:`ROT_BLOCK` samples, by phasor recursion between
(:mod:`rings_payload.phasor`), and sample by sample where a block fails the check (a kink of
the NCO model, a clock jump, a capture boundary); agreement to :data:`ROT_TOL_CYCLES` (or
the exact phase's own precision late in long recordings, :func:`tolerance`), tested
(tests/test_fx.py, tests/test_correlator.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..geometry.delaypoly import cycles_at
from ..phasor import (
    ROW,
    anchor_offsets,
    chains_mul,
    check_tolerance,
    fit_block,
    rows_error,
    rows_mul,
)
from ..receiver import nco_from_meta
from .tonephase import global_at

ROT_BLOCK = 1024  # samples between exact anchors of the fringe rotation
ROT_SUB = 128  # anchors of a block that fails its check: sub-blocks, so that only the one
# holding the kink (a delay-polynomial interval boundary, a clock jump) goes sample by sample
ROT_TOL_CYCLES = 1e-8  # largest quadratic-vs-exact phase difference at the check anchors


@njit(cache=True)
def _rotate(x, t, psi, xh, f, w0, t_ev, d_lo, d_h, tau0, coef, out):
    """The reference rotation, every phase evaluated at every sample."""
    for n in range(x.size):
        th = t[n] - xh[n]
        dc = cycles_at(f, th, d_lo, d_h, tau0, coef)[0] + f * xh[n]
        c = psi[n] - math.floor(psi[n]) + dc
        ph = 2.0 * math.pi * (c - math.floor(c)) - w0 * (th - t_ev)
        out[n] = x[n] * complex(math.cos(ph), math.sin(ph))


@njit(cache=True)
def _check(c_anch, n, L, tol, bad):
    """``bad[a, b]``: block ``b`` of run ``a`` (``L`` samples, the last one of a run shorter)
    fails its anchor check at ``tol / 2``."""
    for a in range(c_anch.shape[0]):
        for b in range(c_anch.shape[1]):
            bad[a, b] = not fit_block(c_anch[a, b], min(L, n - b * L), 0.5 * tol)[0]


@njit(cache=True)
def _rotate_rows(raw, starts, n, L, c_anch, tol, out, fix_idx, fix):
    """Row ``a`` of ``out``: the ``n`` samples of file index ``starts[a]`` on (``raw``: the
    interleaved components), rotated by the phase anchored in ``c_anch[a]`` (blocks x 6),
    except blocks with ``fix_idx[a, b] >= 0``, which failed their check (:func:`_check`)
    and are copied from that row of ``fix``.  The quadratic through the anchors meets
    them within ``tol / 2``; the other half goes to the recursion: where the quadratic term
    stays below it over the block it is dropped (a linear phase), else where the
    row-phasor cross term does (:func:`rings_payload.phasor.rows_error`)
    :func:`~rings_payload.phasor.rows_mul` runs, else the exact quadratic chains."""
    col = np.empty((2, ROW))
    outf = out.reshape(-1).view(np.float64)
    for a in range(starts.size):
        for b in range(c_anch.shape[1]):
            s = b * L
            lb = min(L, n - s)
            if fix_idx[a, b] >= 0:
                out[a, s: s + lb] = fix[fix_idx[a, b], :lb]
                continue
            _, c0, beta, alpha = fit_block(c_anch[a, b], lb, 0.5 * tol)  # passed _check
            if abs(alpha) * lb * lb <= 0.5 * tol:
                alpha = 0.0
            if rows_error(alpha, lb) <= 0.5 * tol:
                rows_mul(raw, starts[a] + s, outf, a * n + s, lb, c0, beta, alpha, col)
            else:
                chains_mul(raw, starts[a] + s, out[a], s, lb, c0, beta, alpha)


def tolerance(rec, delay) -> float:
    """The anchors' check tolerance for a recording: :data:`ROT_TOL_CYCLES`, or the
    precision of the exact phase at its last sample's time where that is coarser
    (:func:`rings_payload.phasor.check_tolerance`; the rotation turns at up to ``f`` times
    the a-priori delay rate)."""
    t_end = float(rec.glob["rings:time"]["start_s"]) + (
        float(global_at(rec, [rec.n_samples - 1])[0]) + 1.0) / rec.sample_rate_hz
    return check_tolerance(ROT_TOL_CYCLES, float(rec.glob["rings:sky_freq_hz"]) * delay.max_rate,
                           t_end)


def _exact(rec, delay, clock, x: np.ndarray, idx: np.ndarray, w0: float, t_ev: float,
           nco) -> np.ndarray:
    """The per-sample rotation of the complex samples ``x`` at file indices ``idx``."""
    t = float(rec.glob["rings:time"]["start_s"]) + global_at(rec, idx) / rec.sample_rate_hz
    nco = nco or nco_from_meta(rec.glob["rings:nco"])
    xh = np.ascontiguousarray(np.broadcast_to(clock(t), t.shape), dtype=float)
    out = np.empty(idx.size, dtype=np.complex128)
    f = float(rec.glob["rings:sky_freq_hz"])
    _rotate(np.ascontiguousarray(x, dtype=np.complex128), t, nco.cycles(t), xh, f, float(w0),
            float(t_ev), delay.t_lo_s, delay.h_s, delay.tau0_s, delay.coef, out)
    return out


def residual(rec, delay, clock, start: int, count: int, w0: float = 0.0,
             t_ev: float = 0.0, nco=None) -> np.ndarray:
    """Rotated samples ``z`` of file samples ``start .. start+count-1``, every phase
    evaluated at every sample (the reference of :func:`rotate_into`)."""
    return _exact(rec, delay, clock, rec.samples(start, count),
                  np.arange(start, start + count, dtype=np.int64), w0, t_ev, nco)


def anchor_cycles(rec, delay, clock, file_starts: np.ndarray, n: int, w0: float = 0.0,
                  t_ev: float = 0.0, nco=None, block: int = ROT_BLOCK) -> np.ndarray:
    """The rotation phase (cycles, any whole-cycle offset) ``(runs, blocks, 6)`` at the
    anchors of each run of ``n`` file samples from ``file_starts`` cut in blocks of
    ``block``; a real file position ``p`` is at global index ``global_at(floor p) + frac
    p``."""
    file_starts = np.asarray(file_starts, dtype=np.int64)
    nco = nco or nco_from_meta(rec.glob["rings:nco"])
    offs = anchor_offsets(n, block)
    p = (file_starts[:, None, None] + offs[None]).ravel()
    ip = np.minimum(np.floor(p).astype(np.int64), rec.n_samples - 1)
    g = global_at(rec, ip) + (p - ip)
    T = float(rec.glob["rings:time"]["start_s"]) + g / rec.sample_rate_hz
    xh = np.broadcast_to(clock(T), T.shape)
    f = float(rec.glob["rings:sky_freq_hz"])
    th = T - xh
    c = nco.cycles(T) + delay.cycles(f, th) + f * xh - w0 * (th - t_ev) / (2.0 * math.pi)
    return c.reshape(file_starts.size, offs.shape[0], 6)


@dataclass
class Anchored:
    """What the rotation of a set of runs (``n`` file samples from each of ``file_starts``)
    needs besides their samples: the anchors ``c`` (``(runs, blocks, 6)``, from
    :func:`anchor_cycles`), the check tolerance ``tol``, and the blocks that fail their
    check already rotated: ``fix[fix_idx[a, b]]`` for block ``b`` of run ``a`` (``-1``: none)."""

    file_starts: np.ndarray
    n: int
    c: np.ndarray
    tol: float
    fix_idx: np.ndarray
    fix: np.ndarray


def _fixups(rec, delay, clock, starts, n, c, L, tol, raw, s0, w0, t_ev, nco):
    """``(fix_idx, fix)`` for runs anchored every ``L`` (``c``): the blocks failing their
    check are re-anchored every :data:`ROT_SUB` samples (the same recursion, one call for
    all of them), and the sub-blocks failing theirs rotated sample by sample (one call)."""
    bad = np.zeros(c.shape[:2], dtype=np.bool_)
    _check(c, n, L, tol, bad)
    fix_idx = np.full(bad.shape, -1, dtype=np.int64)
    ra, rb = np.nonzero(bad)
    fix = np.zeros((ra.size, L), dtype=np.complex128)
    if ra.size == 0:
        return fix_idx, fix
    fix_idx[ra, rb] = np.arange(ra.size)
    lb = np.minimum(L, n - rb * L)
    bs = starts[ra] + rb * L  # the failed blocks' file starts
    if L <= ROT_SUB:  # sample by sample
        rows = np.repeat(np.arange(ra.size), lb)
        pos = np.arange(lb.sum()) - np.repeat(np.cumsum(lb) - lb, lb)
        idx = bs[rows] + pos
        comp = raw[2 * (idx - s0)[:, None] + np.arange(2)].astype(np.float64)
        fix[rows, pos] = _exact(rec, delay, clock, comp[:, 0] + 1j * comp[:, 1], idx, w0,
                                t_ev, nco)
        return fix_idx, fix
    for m in np.unique(lb):  # one length (all but the short last block of a run)
        sel = np.flatnonzero(lb == m)
        m = int(m)
        c_sub = anchor_cycles(rec, delay, clock, bs[sel], m, w0, t_ev, nco, ROT_SUB)
        sub_idx, sub_fix = _fixups(rec, delay, clock, bs[sel], m, c_sub, ROT_SUB, tol, raw,
                                   s0, w0, t_ev, nco)
        tmp = np.empty((sel.size, m), dtype=np.complex128)
        _rotate_rows(raw, bs[sel] - s0, m, ROT_SUB, c_sub, tol, tmp, sub_idx, sub_fix)
        fix[sel, :m] = tmp
    return fix_idx, fix


def anchored(rec, delay, clock, file_starts, n: int, raw, w0: float = 0.0, t_ev: float = 0.0,
             nco=None, tol: float | None = None) -> Anchored:
    """The :class:`Anchored` of the runs ``file_starts[a] .. + n``; ``raw = (components,
    s0)``: the file's samples from ``s0`` on, covering the runs; ``tol``:
    :func:`tolerance`, if the caller has it."""
    file_starts = np.asarray(file_starts, dtype=np.int64)
    nco = nco or nco_from_meta(rec.glob["rings:nco"])
    tol = tolerance(rec, delay) if tol is None else tol
    c = anchor_cycles(rec, delay, clock, file_starts, n, w0, t_ev, nco)
    fix_idx, fix = _fixups(rec, delay, clock, file_starts, n, c, ROT_BLOCK, tol, raw[0],
                           raw[1], w0, t_ev, nco)
    return Anchored(file_starts, n, c, tol, fix_idx, fix)


def rotate_into(anch: Anchored, raw, out: np.ndarray, rows=slice(None)) -> None:
    """``out[i]`` = the rotated samples of run ``rows[i]`` of ``anch`` (``raw = (components,
    s0)`` as for :func:`anchored`)."""
    starts = anch.file_starts[rows]
    if starts.size:
        _rotate_rows(raw[0], starts - raw[1], anch.n, ROT_BLOCK, anch.c[rows], anch.tol, out,
                     anch.fix_idx[rows], anch.fix)


def rotate_runs(rec, delay, clock, file_starts, n: int, w0: float = 0.0,
                t_ev: float = 0.0, nco=None) -> np.ndarray:
    """Rotated samples of the runs ``file_starts[a] .. + n``, one per row (``nco``: the
    recording's parsed ``rings:nco``, to save parsing it again)."""
    file_starts = np.asarray(file_starts, dtype=np.int64)
    out = np.empty((file_starts.size, n), dtype=np.complex128)
    if file_starts.size:
        s0 = int(file_starts.min())
        raw = (rec.read(s0, int(file_starts.max()) + n - s0), s0)
        rotate_into(anchored(rec, delay, clock, file_starts, n, raw, w0, t_ev, nco), raw, out)
    return out
