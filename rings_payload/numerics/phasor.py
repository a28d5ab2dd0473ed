"""Phasors ``exp(2 pi j c(n))`` of a phase that is smooth in the sample index, by recursion
between exact anchors: what the sky synthesis (:mod:`rings_payload.signal.sky`) and the FX
fringe rotation (:mod:`rings_payload.correlator.fx`) need at every sample.

Per block of ``L`` samples, the exact phase (cycles, any whole-cycle offset) is evaluated at
the offsets :data:`OFFSETS` ``= (0, 1, L/4, L/2, 3L/4, L)``.  The one-sample difference gives
the phase step ``nu`` (``|nu| < 1/2`` cycle for a signal inside the band), which unwraps the
others; the quadratic ``c(n) = c0 + beta n + alpha n^2`` through ``n = 0, L/2, L`` is then
checked against ``L/4`` and ``3L/4`` (:func:`fit_block`).  For a phase with a smooth third
derivative the check bounds the quadratic's error everywhere in the block: the cubic
residual ``k u (u - 1/2)(u - 1)`` peaks at ``k / (12 sqrt 3) = 0.048 k``, and is
``3 k / 64 = 0.047 k`` at ``u = 1/4``.  A block that fails (a clock jump, a kink of the NCO
schedule) is left to the caller's per-sample evaluation.

Between anchors the phasor runs as ``q <- q w``, ``w <- w rr``, in four independent chains
over the samples ``n = 4 j + c`` (``w = exp(2 pi j (4 beta + alpha (8 n + 16)))``, ``rr =
exp(64 pi j alpha)``): a single chain waits on its own product every sample, four
interleaved ones keep the multiplier busy and the memory access contiguous (3x).  The
rounding of ``L`` products is ~``L * 1e-16`` rad.

Where the phase is nearly linear (the fringe rotation after the NCO has taken the Doppler
out), :func:`rows_mul` is cheaper still: the block as rows of :data:`ROW` samples, ``n = R k
+ j``, and the phasor the product ``A_k B_j`` of a row phasor ``A_k = exp(2 pi j c(R k))``
(a quadratic recursion, once per row) and a column phasor ``B_j = exp(2 pi j (beta j +
alpha j^2))`` (once per block).  Every product is independent of the others, so the loop
runs in SIMD registers (2x the chains).  What it leaves out is the cross term ``2 alpha R k
j`` of ``alpha n^2``, at most :func:`rows_error` (``< 2 |alpha| R lb``) cycles; callers use it
where that is within their tolerance.

Complex products in the kernels that rotate samples go through :func:`sample_product` (and
:func:`cmul`), not numba's ``*``: numba compiles its complex product once per process and
reuses it in every later kernel with the floating-point flags of the kernel that needed it
first (FMA contraction or not), so a kernel's result depended on what else the process (or
the process that filled the numba cache) had compiled before.  Written out, a product takes
the flags of the kernel it is in; over integer samples it is never contracted (what the
cold-cache outputs had, kept bit for bit).

Size: over 400 lines with its numpydoc, under 300 of code; the recursions and the anchor fits
they need are one numerical method.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.extending import overload

from rings_payload.numerics.jit import cached_njit

OFFSETS = np.array([0.0, 1.0, 0.25, 0.5, 0.75, 1.0])  # index 1: one sample; others: x L
ROW = 16  # samples per row of rows_mul: 4 AVX2 registers of float64 pairs per component


@cached_njit(inline="always")
def cmul(z, w):
    """``z w`` of two complex numbers as numba's ``*`` computes it (CPython's
    ``_Py_c_prod``), with the flags of the kernel it is inlined into.

    Parameters
    ----------
    z, w : complex
        The factors.

    Returns
    -------
    complex
        ``(a c - b d) + j (a d + b c)`` for ``z = a + j b``, ``w = c + j d``.
    """
    a, b, c, d = z.real, z.imag, w.real, w.imag
    return complex(a * c - b * d, a * d + b * c)


@cached_njit(fastmath=False)
def _cmul_uncontracted(z, w):
    """:func:`cmul` never FMA-contracted, even called from a kernel that contracts (an
    explicit ``fastmath=False`` is not inherited from the caller; LLVM inlines it)."""
    a, b, c, d = z.real, z.imag, w.real, w.imag
    return complex(a * c - b * d, a * d + b * c)


def sample_product(x, z, w):
    """``z w`` (``w`` complex or real) in a kernel rotating the samples ``x`` (their
    interleaved components): for integer samples never contracted, otherwise with the
    kernel's flags (as :func:`cmul`).  A real ``w`` is taken as ``w + 0j``, as numba's
    ``*`` does.

    Parameters
    ----------
    x : numpy.ndarray
        The samples being rotated: only their dtype matters (an integer dtype selects the
        never-contracted product).
    z : complex
        The first factor.
    w : complex or float
        The second factor.

    Returns
    -------
    complex
        ``z w``.

    Notes
    -----
    In Python this is plain ``z * w``; inside numba kernels the ``overload`` below
    replaces it (chosen at compile time from the types of ``x`` and ``w``).
    """
    return z * w


@overload(sample_product, inline="always")
def _sample_product(x, z, w):
    """numba ``overload`` of :func:`sample_product`: the implementation for these types."""
    real_w = isinstance(w, (types.Float, types.Integer))
    if isinstance(x, types.Array) and isinstance(x.dtype, types.Integer):
        if real_w:
            return lambda x, z, w: _cmul_uncontracted(z, complex(w, 0.0))
        return lambda x, z, w: _cmul_uncontracted(z, w)
    if real_w:
        def product(x, z, w):
            """``z (w + 0j)`` written out (the kernel's flags).

            Parameters
            ----------
            x, z, w
                As :func:`sample_product`, ``w`` real.
            """
            a, b, c, d = z.real, z.imag, w, 0.0
            return complex(a * c - b * d, a * d + b * c)
    else:
        def product(x, z, w):
            """``z w`` written out (the kernel's flags).

            Parameters
            ----------
            x, z, w
                As :func:`sample_product`, ``w`` complex.
            """
            a, b, c, d = z.real, z.imag, w.real, w.imag
            return complex(a * c - b * d, a * d + b * c)
    return product


def check_tolerance(base_cycles: float, rate_hz: float, t_max_s: float) -> float:
    """The check tolerance: ``base_cycles``, or the exact evaluation's own precision where
    that is coarser.  A phase that turns at ``rate_hz`` evaluated at a float64 time near
    ``t_max_s`` moves by ``rate_hz ulp(t)`` per rounding of the time (a 280 kHz Doppler at
    600 s: 3e-8 cycles, and the per-sample reference carries it too); four roundings are
    allowed for.

    Parameters
    ----------
    base_cycles : float
        The wanted tolerance (cycles).
    rate_hz : float
        How fast the checked phase turns (cycles/s), e.g. ``max|f| x`` a delay rate bound.
    t_max_s : float
        The largest ``|t|`` (s) at which the phase is evaluated.

    Returns
    -------
    float
        ``max(base_cycles, 4 |rate_hz| spacing(|t_max_s| + 1))`` (cycles).
    """
    return max(base_cycles, 4.0 * abs(rate_hz) * float(np.spacing(abs(t_max_s) + 1.0)))


def anchor_offsets(count: int, block: int) -> np.ndarray:
    """Sample offsets ``(n_blocks, 6)`` of the anchors of ``count`` samples cut in blocks of
    ``block`` (the last one shorter).

    Parameters
    ----------
    count : int
        Number of samples.
    block : int
        Block length ``L`` (samples).

    Returns
    -------
    numpy.ndarray
        float64, shape ``(ceil(count / block), 6)``: for block ``b`` starting at
        ``s = b L`` with length ``lb = min(L, count - s)``, the offsets
        ``s + (0, 1, lb/4, lb/2, 3 lb/4, lb)`` (:data:`OFFSETS`; the second is always
        ``s + 1``).  The last anchor is one past the block's last sample.
    """
    nb = -(-count // block)
    start = block * np.arange(nb, dtype=float)
    lb = np.minimum(block, count - start)
    offs = start[:, None] + OFFSETS[None, :] * lb[:, None]
    offs[:, 1] = start + 1.0
    return offs


@cached_njit(inline="always")
def _wrap(c):
    """``c`` wrapped to [-0.5, 0.5) cycles."""
    return c - math.floor(c + 0.5)


@cached_njit
def fit_block(c, lb, tol):
    """``(ok, c0, beta, alpha)`` of the quadratic through the anchors ``c[0..5]`` (cycles)
    of a block of ``lb`` samples; ``ok`` if it meets the check anchors within ``tol``.

    Parameters
    ----------
    c : numpy.ndarray
        The exact phase (cycles, any whole-cycle offsets) at the offsets :data:`OFFSETS`
        ``x lb`` (the second at one sample), shape (6,).
    lb : int
        Block length (samples).
    tol : float
        Check tolerance (cycles), e.g. from :func:`check_tolerance`.

    Returns
    -------
    ok : bool
        Whether the quadratic meets ``c`` at ``lb/4`` and ``3 lb/4`` within ``tol``.
    c0 : float
        ``c[0]`` as given.
    beta, alpha : float
        ``c(n) = c0 + beta n + alpha n^2`` (cycles per sample, cycles per sample^2).

    Notes
    -----
    ``nu = wrap(c[1] - c[0])``, and each anchor is unwrapped about the line
    ``nu o``: ``d(o) = nu o + wrap(c(o) - c0 - nu o)``.  Through ``n = 0, lb/2, lb``:
    ``alpha = 2 (d(lb) - 2 d(lb/2)) / lb^2``, ``beta = (4 d(lb/2) - d(lb)) / lb``.  The
    unwrapping holds while the phase departs from ``nu o`` by less than half a cycle at
    every anchor.
    """
    nu = _wrap(c[1] - c[0])
    d1 = nu * (0.5 * lb) + _wrap(c[3] - c[0] - nu * (0.5 * lb))
    d3 = nu * lb + _wrap(c[5] - c[0] - nu * lb)
    alpha = 2.0 * (d3 - 2.0 * d1) / (lb * lb)
    beta = (4.0 * d1 - d3) / lb
    ok = True
    for j in (2, 4):
        o = OFFSETS[j] * lb
        d = nu * o + _wrap(c[j] - c[0] - nu * o)
        if abs(beta * o + alpha * o * o - d) > tol:
            ok = False
    return ok, c[0], beta, alpha


@cached_njit(inline="always")
def _cis(c):
    """``exp(2 pi j c)`` of ``c`` cycles."""
    g = 2.0 * math.pi * c
    return complex(math.cos(g), math.sin(g))


@cached_njit(inline="always")
def _starts(c0, beta, alpha, amp, qa, wa, x):
    """Chain ``c`` (``c = 0..3``) holds samples ``n = 4 j + c``: its phasor at ``n = c`` and
    its first step ``exp(2 pi j (c(n + 4) - c(n)))``, ``c(n + 4) - c(n) = 4 beta + alpha
    (8 n + 16)``; every step multiplies by ``exp(2 pi j 32 alpha)``.  ``x``: the samples
    the chains rotate (:func:`sample_product`)."""
    for ch in range(4):
        qa[ch] = sample_product(x, _cis(c0 + (beta + alpha * ch) * ch), amp)
        wa[ch] = _cis(4.0 * beta + alpha * (8 * ch + 16))


@cached_njit
def chains_add(out, s, lb, c0, beta, alpha, amp):
    """``out[s + n] += amp exp(2 pi j (c0 + beta n + alpha n^2))`` for ``n < lb``.

    Parameters
    ----------
    out : numpy.ndarray
        complex128 samples, added to in place.
    s : int
        First index of the block in ``out``.
    lb : int
        Block length (samples).
    c0, beta, alpha : float
        The block's quadratic phase (cycles; :func:`fit_block`).
    amp : float
        Real amplitude.

    Notes
    -----
    Four interleaved chains (module notes): chain ``ch`` starts at ``n = ch`` with
    ``amp exp(2 pi j c(ch))`` and steps by ``w_ch = exp(2 pi j (4 beta + alpha (8 ch +
    16)))``, itself multiplied by ``rr = exp(2 pi j 32 alpha)`` per step.  Rounding grows as
    ~``lb x 1e-16`` rad over the block.
    """
    qa = np.empty(4, dtype=np.complex128)
    wa = np.empty(4, dtype=np.complex128)
    _starts(c0, beta, alpha, amp, qa, wa, out)
    rr = _cis(32.0 * alpha)
    q0, q1, q2, q3 = qa[0], qa[1], qa[2], qa[3]
    w0, w1, w2, w3 = wa[0], wa[1], wa[2], wa[3]
    m = lb // 4
    for j in range(m):
        o = s + 4 * j
        out[o] += q0
        out[o + 1] += q1
        out[o + 2] += q2
        out[o + 3] += q3
        q0 *= w0
        q1 *= w1
        q2 *= w2
        q3 *= w3
        w0 *= rr
        w1 *= rr
        w2 *= rr
        w3 *= rr
    qa[0], qa[1], qa[2], qa[3] = q0, q1, q2, q3
    for ch in range(lb - 4 * m):  # the tail: each chain is at n = 4 m + ch
        out[s + 4 * m + ch] += qa[ch]


@cached_njit(fastmath={"contract"})
def chains_mul(raw, xs, out, s, lb, c0, beta, alpha):
    """``out[s + n] = x[xs + n] exp(2 pi j (c0 + beta n + alpha n^2))`` for ``n < lb``, the
    complex samples ``x`` read from the interleaved components ``raw`` (any dtype);
    ``alpha = 0`` runs the cheaper linear recursion.

    Parameters
    ----------
    raw : numpy.ndarray
        Interleaved real, imaginary components of the input samples (integer or float).
    xs : int
        Index (in complex samples) of the block's first input sample.
    out : numpy.ndarray
        complex128 output, written (not added) at ``out[s:s + lb]``.
    s : int
        First index of the block in ``out``.
    lb : int
        Block length (samples).
    c0, beta, alpha : float
        The block's quadratic phase (cycles).

    Notes
    -----
    Compiled with ``fastmath={"contract"}``: products on float samples may be
    FMA-contracted; on integer samples they never are (:func:`sample_product`).
    """
    qa = np.empty(4, dtype=np.complex128)
    wa = np.empty(4, dtype=np.complex128)
    _starts(c0, beta, alpha, 1.0, qa, wa, raw)
    q0, q1, q2, q3 = qa[0], qa[1], qa[2], qa[3]
    w0, w1, w2, w3 = wa[0], wa[1], wa[2], wa[3]
    m = lb // 4
    if alpha == 0.0:  # a linear phase: one step for all chains, one product fewer (the
        # loop is written out again rather than multiplying by rr = 1: that product is the
        # saving, ~35 % of the rotation)
        for j in range(m):
            i = 2 * (xs + 4 * j)
            o = s + 4 * j
            out[o] = sample_product(raw, complex(raw[i], raw[i + 1]), q0)
            out[o + 1] = sample_product(raw, complex(raw[i + 2], raw[i + 3]), q1)
            out[o + 2] = sample_product(raw, complex(raw[i + 4], raw[i + 5]), q2)
            out[o + 3] = sample_product(raw, complex(raw[i + 6], raw[i + 7]), q3)
            q0 = sample_product(raw, q0, w0)
            q1 = sample_product(raw, q1, w0)
            q2 = sample_product(raw, q2, w0)
            q3 = sample_product(raw, q3, w0)
        qa[0], qa[1], qa[2], qa[3] = q0, q1, q2, q3
        for ch in range(lb - 4 * m):
            i = 2 * (xs + 4 * m + ch)
            out[s + 4 * m + ch] = sample_product(raw, complex(raw[i], raw[i + 1]), qa[ch])
        return
    rr = _cis(32.0 * alpha)
    for j in range(m):
        i = 2 * (xs + 4 * j)
        o = s + 4 * j
        out[o] = sample_product(raw, complex(raw[i], raw[i + 1]), q0)
        out[o + 1] = sample_product(raw, complex(raw[i + 2], raw[i + 3]), q1)
        out[o + 2] = sample_product(raw, complex(raw[i + 4], raw[i + 5]), q2)
        out[o + 3] = sample_product(raw, complex(raw[i + 6], raw[i + 7]), q3)
        q0 = sample_product(raw, q0, w0)
        q1 = sample_product(raw, q1, w1)
        q2 = sample_product(raw, q2, w2)
        q3 = sample_product(raw, q3, w3)
        w0 = sample_product(raw, w0, rr)
        w1 = sample_product(raw, w1, rr)
        w2 = sample_product(raw, w2, rr)
        w3 = sample_product(raw, w3, rr)
    qa[0], qa[1], qa[2], qa[3] = q0, q1, q2, q3
    for ch in range(lb - 4 * m):
        i = 2 * (xs + 4 * m + ch)
        out[s + 4 * m + ch] = sample_product(raw, complex(raw[i], raw[i + 1]), qa[ch])


@cached_njit(inline="always")
def rows_error(alpha, lb):
    """The largest phase (cycles) :func:`rows_mul` leaves out over ``lb`` samples: the
    cross term ``2 |alpha| R k j`` at its largest ``k j`` over ``R k + j < lb``, ``j < R``
    (the last row, or the last whole one).

    Parameters
    ----------
    alpha : float
        The quadratic coefficient (cycles per sample^2).
    lb : int
        Block length (samples, >= 1).

    Returns
    -------
    float
        ``2 |alpha| R max(k_m min(R - 1, lb - 1 - R k_m), (k_m - 1)(R - 1))`` cycles,
        ``k_m = (lb - 1) // R``, ``R`` = :data:`ROW`.
    """
    km = (lb - 1) // ROW
    kj = max(km * min(ROW - 1, lb - 1 - ROW * km), (km - 1) * (ROW - 1))
    return 2.0 * abs(alpha) * ROW * kj


@cached_njit(inline="always")
def rows_mul(raw, xs, outf, s, lb, c0, beta, alpha, col):
    """``out[s + n] = x[xs + n] exp(2 pi j (c0 + beta n + alpha n^2))`` for ``n < lb`` but
    for the cross term (:func:`rows_error`), as ``A_k B_j`` (``n = R k + j``, ``R`` =
    :data:`ROW`); ``outf``: ``out`` as interleaved float64, ``raw``: ``x``'s interleaved
    components (any dtype), ``col``: scratch of ``(2, R)`` float64 (the column phasors,
    real and imaginary parts).  The arrays are sliced first so that every index is a
    non-negative loop variable: numba then drops its negative-index wraparound and LLVM
    vectorises the row loop.

    Parameters
    ----------
    raw : numpy.ndarray
        Interleaved components of the input samples (integer or float).
    xs : int
        Index (complex samples) of the block's first input sample.
    outf : numpy.ndarray
        The complex output viewed as interleaved float64, written at samples
        ``s .. s + lb - 1``.
    s : int
        First index of the block in the output (complex samples).
    lb : int
        Block length (samples).
    c0, beta, alpha : float
        The block's quadratic phase (cycles).
    col : numpy.ndarray
        float64 scratch, shape ``(2, R)``: overwritten with the column phasors ``B_j``.

    Notes
    -----
    ``A_k = exp(2 pi j (c0 + beta R k + alpha R^2 k^2))`` by a quadratic recursion
    (ratio ``exp(2 pi j (R beta + R^2 alpha))`` at ``k = 0``, itself stepping by
    ``exp(2 pi j 2 R^2 alpha)``), ``B_j = exp(2 pi j (beta j + alpha j^2))``; the sample
    ``R k + j`` is ``x A_k B_j``, short of ``exp(2 pi j 2 alpha R k j)``.
    """
    R = ROW
    b = complex(1.0, 0.0)
    e = _cis(beta + alpha)  # B_{j+1} / B_j = exp(2 pi j (beta + alpha (2 j + 1)))
    e2 = _cis(2.0 * alpha)
    cre, cim = col[0], col[1]
    for j in range(R):
        cre[j] = b.real
        cim[j] = b.imag
        b = sample_product(raw, b, e)
        e = sample_product(raw, e, e2)
    A = _cis(c0)
    ra = _cis(R * beta + alpha * R * R)  # A_{k+1} / A_k at k = 0
    ga = _cis(2.0 * R * R * alpha)  # its step per row
    x = raw[2 * xs: 2 * (xs + lb)]
    y = outf[2 * s: 2 * (s + lb)]
    m = lb // R
    for k in range(m):  # whole rows: a constant trip count, unrolled and vectorised
        _row(x, y, 2 * R * k, R, A, cre, cim)
        A = sample_product(raw, A, ra)
        ra = sample_product(raw, ra, ga)
    _row(x, y, 2 * R * m, lb - R * m, A, cre, cim)  # the rest


@cached_njit(inline="always")
def _row(x, y, o, cnt, A, cre, cim):
    """``cnt`` samples of a row of :func:`rows_mul` from component ``o``: ``y = x A B_j``."""
    ar, ai = A.real, A.imag
    for j in range(cnt):
        pr = ar * cre[j] - ai * cim[j]
        pi = ar * cim[j] + ai * cre[j]
        xr = float(x[o + 2 * j])
        xi = float(x[o + 2 * j + 1])
        y[o + 2 * j] = xr * pr - xi * pi
        y[o + 2 * j + 1] = xr * pi + xi * pr
