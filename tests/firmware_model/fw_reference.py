"""Independent references shared by the firmware_model tests (written with divmod and plain
slicing, not the model's own arithmetic).

Every expectation here comes from theory (quantisation, Bussgang/Price, Van Vleck, DDS phase
truncation, Hogenauer, filter closed forms) or from an independent computation written in
these tests or in fw_reference.py (Python-int accumulators, direct convolutions, exact
rational rounding, quadrature); none is a number copied from running the model.  Random
inputs use fixed seeds and the tolerances are derived from the statistics of the estimator
they bound (stated where used).
"""

from __future__ import annotations

import numpy as np


def rhaz_ref(v, s: int) -> np.ndarray:
    """Round half away from zero of ``v / 2^s`` written with divmod (not the model's
    ``(|v| + 2^(s-1)) >> s``): ``q = floor(|v| / 2^s)``, plus one when the remainder is at
    least half."""
    v = np.asarray(v, dtype=np.int64)
    if s == 0:
        return v.copy()
    q, r = np.divmod(np.abs(v), np.int64(1) << s)
    q = q + (2 * r >= (1 << s))
    return np.sign(v) * q


def sat_ref(v: np.ndarray, full: int) -> tuple[np.ndarray, int]:
    return np.clip(v, -full, full), int(np.count_nonzero(np.abs(v) > full))


def chunk_sizes(rng: np.random.Generator, total: int, choices=(1, 7, 13, 100, 257, 1000, 2049)):
    """Random block sizes (including 1 and 7: not multiples of anything) summing to total."""
    out, n = [], 0
    while n < total:
        s = min(int(rng.choice(choices)), total - n)
        out.append(s)
        n += s
    return out


def split(x: np.ndarray, sizes: list[int], per_sample: int = 2) -> list[np.ndarray]:
    """``x`` cut into consecutive blocks of ``sizes`` samples (``per_sample`` words each)."""
    edges = np.cumsum([0] + sizes) * per_sample
    return [x[a:b] for a, b in zip(edges[:-1], edges[1:], strict=True)]
