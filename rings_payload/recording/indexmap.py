"""Where each recorded sample sits in the payload's sample stream, and when it was taken.

A recording is a list of runs (SigMF captures): run ``k`` holds file samples
``[sample_start_k, sample_start_k + count_k)``, which are the payload's stream samples
``[global_index_k, global_index_k + count_k)``; the gaps between runs are samples the payload
lost (frames dropped).  Two maps, inverse to one another where samples exist:

* :func:`global_at`: file sample ``s`` -> stream index ``g = s - sample_start_k + global_index_k``;
* :func:`file_at`: stream index ``g`` -> file sample, or -1 where it was lost.

Station time of stream index ``g`` is ``start_s + g / f_s`` (``rings:time.start_s``: the time
of stream index 0, whether or not the payload delivered it); :func:`sample_times`.
"""

from __future__ import annotations

import numpy as np

from rings_payload.numerics.jit import cached_njit


def _segment_arrays(rec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The recording's runs as arrays ``(sample_start, global_index, count)``, made once,
    and the order of their global indices."""
    seg = rec.__dict__.get("_seg_arrays")
    if seg is None:
        a = np.array(rec.segments(), dtype=np.int64).reshape(-1, 3)
        seg = rec.__dict__["_seg_arrays"] = (np.ascontiguousarray(a[:, 0]),
                                             np.ascontiguousarray(a[:, 1]),
                                             np.ascontiguousarray(a[:, 2]),
                                             np.argsort(a[:, 1], kind="stable"))
    return seg


@cached_njit
def _map_index(x, key, other, cnt, order, keep, out):
    """``out[n] = x[n] - key[k] + other[k]`` for the run ``k`` (``key[order]`` sorted) whose
    ``[key[k], key[k] + cnt[k])`` holds ``x[n]``; outside every run ``x[n]`` itself if
    ``keep``, else -1."""
    m = order.size
    for n in range(x.size):
        v = x[n]
        lo, hi = 0, m  # the last run in key order with key <= v
        while lo < hi:
            mid = (lo + hi) // 2
            if key[order[mid]] <= v:
                lo = mid + 1
            else:
                hi = mid
        if lo > 0 and v < key[order[lo - 1]] + cnt[order[lo - 1]]:
            k = order[lo - 1]
            out[n] = v - key[k] + other[k]
        else:
            out[n] = v if keep else -1


def global_at(rec, idx) -> np.ndarray:
    """Global (payload stream) indices of the file samples ``idx``.

    Parameters
    ----------
    rec : Recording
        The recording (its runs, :meth:`~rings_payload.recording.reader.Recording.segments`,
        are parsed once and kept on it).
    idx : int or array_like of int
        File sample indices (0 is the data file's first sample).

    Returns
    -------
    ndarray of int64
        Same shape as ``idx``: ``g = idx - sample_start_k + global_index_k`` for the run
        ``k`` holding ``idx``; ``idx`` itself where no run holds it (before the first
        sample or past the end of the file).

    Notes
    -----
    The runs are searched by bisection on ``core:sample_start``, which the SigMF schema
    check keeps sorted.
    """
    idx = np.asarray(idx, dtype=np.int64)
    s0, g0, cnt, _ = _segment_arrays(rec)
    out = np.empty(idx.size, dtype=np.int64)
    _map_index(np.ascontiguousarray(idx).ravel(), s0, g0, cnt, np.arange(s0.size), True, out)
    return out.reshape(idx.shape)


def file_at(rec, g) -> np.ndarray:
    """File sample indices holding the global (payload stream) indices ``g``.

    Parameters
    ----------
    rec : Recording
        The recording.
    g : int or array_like of int
        Stream indices (``core:global_index`` numbering).

    Returns
    -------
    ndarray of int64
        Same shape as ``g``: ``g - global_index_k + sample_start_k`` for the run ``k``
        whose ``[global_index_k, global_index_k + count_k)`` holds ``g``; -1 where no run
        does (the payload lost that sample, or it lies outside the recording).

    Notes
    -----
    The inverse of :func:`global_at` where samples exist.  Runs are searched by bisection
    in the order of their global indices; runs that overlap in global index (which the
    deframer never writes) are not supported: only the run with the largest
    ``core:global_index`` not above ``g`` is looked at.
    """
    g = np.asarray(g, dtype=np.int64)
    s0, g0, cnt, order = _segment_arrays(rec)
    out = np.empty(g.size, dtype=np.int64)
    _map_index(np.ascontiguousarray(g).ravel(), g0, s0, cnt, order, False, out)
    return out.reshape(g.shape)


def global_index(rec, start: int, count: int) -> np.ndarray:
    """Global indices of the file samples ``start .. start+count-1`` (:func:`global_at`).

    Parameters
    ----------
    rec : Recording
        The recording.
    start : int
        First file sample.
    count : int
        Number of consecutive file samples.

    Returns
    -------
    ndarray of int64
        ``count`` stream indices.
    """
    return global_at(rec, np.arange(start, start + count, dtype=np.int64))


def sample_times(rec, start: int, count: int) -> np.ndarray:
    """Station times of the file samples ``start .. start+count-1``.

    Parameters
    ----------
    rec : Recording
        The recording (``rings:time.start_s`` and ``core:sample_rate``).
    start : int
        First file sample.
    count : int
        Number of consecutive file samples.

    Returns
    -------
    ndarray of float64
        Seconds of station time from ``rings:time.epoch_utc``.

    Notes
    -----
    The sample with global index ``g`` is at ``T = start_s + g / f_s`` (``start_s``: the
    station time of global index 0, the stream's first sample, whether or not the payload
    delivered it), so lost data never moves the times.  For the firmware receiver ``T`` is
    the centre of the sample's impulse response, for the fast receiver the centre of its
    integration window.  Station time is the onboard clock's reading ``T = t + x(t)``, not
    true time.
    """
    t_start = rec.start_s
    return t_start + global_index(rec, start, count) / rec.sample_rate_hz
