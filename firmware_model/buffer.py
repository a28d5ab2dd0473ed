"""Onboard buffer: frames wait here for the downlink; when it is full, frames are dropped.

A FIFO of at most ``capacity_bytes`` drained at ``downlink_bytes_per_s`` (the link sends
frames whole, in order).  A frame arriving at station time ``t`` first lets the downlink
run until ``t``; if it then does not fit, the policy decides: ``drop-newest`` discards the
arriving frame, ``drop-oldest`` discards waiting frames from the head (never the one being
sent) until it fits.  Every event is counted; dropped frames never reach the ground, which
sees them as a jump in the sequence numbers.
"""

from __future__ import annotations

import math
from collections import deque

POLICIES = ("drop-newest", "drop-oldest")


class OnboardBuffer:
    """The onboard FIFO between the framer and the downlink.

    Parameters
    ----------
    capacity_bytes : int
        Buffer size.
    downlink_bytes_per_s : float
        Drain rate, bytes per second of station time; ``math.inf``: the downlink keeps up
        always (the emulator passes it for ``downlink_bps = 0``).
    policy : {"drop-newest", "drop-oldest"}
        What a full buffer discards.

    Attributes
    ----------
    occupancy : int
        Bytes waiting, the head frame's already-sent part included (reset 0).
    sent_into_head : float
        Bytes of the head frame already sent (reset 0).
    counters : dict
        ``frames_in``, ``frames_out``, ``frames_dropped``, ``bytes_dropped``,
        ``max_occupancy_bytes`` (reset 0).

    Raises
    ------
    ValueError
        An unknown policy.

    Notes
    -----
    Frames go out whole and in order; the link drains continuously between arrivals, a
    frame leaving when its last byte is sent.
    """

    def __init__(self, capacity_bytes: int, downlink_bytes_per_s: float, policy: str):
        if policy not in POLICIES:
            raise ValueError(f"buffer policy {policy!r}; accepted: {', '.join(POLICIES)}")
        self.capacity = int(capacity_bytes)
        self.rate = float(downlink_bytes_per_s)  # inf: the downlink keeps up always
        self.policy = policy
        self.q: deque = deque()  # (bytes, item)
        self.occupancy = 0
        self.t = -math.inf  # time up to which the downlink has run
        self.sent_into_head = 0.0  # bytes of the head frame already sent
        self.counters = {"frames_in": 0, "frames_out": 0, "frames_dropped": 0,
                         "bytes_dropped": 0, "max_occupancy_bytes": 0}

    def _run_until(self, t: float) -> list:
        """Let the downlink send up to time ``t``; returns the frames' items it completed."""
        out = []
        if self.t == -math.inf or math.isinf(self.rate):
            budget = math.inf
        else:
            budget = max(0.0, t - self.t) * self.rate
        self.t = max(self.t, t)
        while self.q and budget > 0:
            size, item = self.q[0]
            need = size - self.sent_into_head
            if budget >= need:
                budget -= need
                self.q.popleft()
                self.occupancy -= size
                self.sent_into_head = 0.0
                self.counters["frames_out"] += 1
                out.append(item)
            else:
                self.sent_into_head += budget
                budget = 0
        return out

    def push(self, size: int, item, t_s: float) -> list:
        """Offer a frame at time ``t_s``; return what the downlink delivered meanwhile.

        Parameters
        ----------
        size : int
            The frame's length in bytes.
        item : object
            What :meth:`push` and :meth:`flush` hand back when the frame is delivered.
        t_s : float
            Arrival time, station seconds; calls come in time order (an earlier time than
            the last lets the downlink send nothing).

        Returns
        -------
        list
            Items of the frames completed by the downlink up to ``t_s``, in order (with an
            infinite rate, the arriving frame included).

        Notes
        -----
        The downlink first runs until ``t_s``.  A frame larger than the capacity is dropped.
        Otherwise, while it does not fit: ``drop-oldest`` discards the oldest waiting frame
        that is not being sent (the head is protected once part of it has been sent), and
        when none is left to discard drops the arriving frame as well; ``drop-newest``
        drops the arriving frame.  Every drop counts in ``frames_dropped`` and
        ``bytes_dropped``.
        """
        out = self._run_until(t_s)
        self.counters["frames_in"] += 1
        if size > self.capacity:  # can never fit: dropping waiting frames would not help
            self._drop(size)
            return out
        while self.occupancy + size > self.capacity:
            victim = 1 if self.sent_into_head > 0 else 0  # never the frame being sent
            if self.policy == "drop-oldest" and len(self.q) > victim:
                s, _ = self.q[victim]
                del self.q[victim]
                self.occupancy -= s
                self._drop(s)
                continue
            self._drop(size)
            return out
        self.q.append((size, item))
        self.occupancy += size
        self.counters["max_occupancy_bytes"] = max(self.counters["max_occupancy_bytes"],
                                                   self.occupancy)
        if math.isinf(self.rate):
            out += self._run_until(t_s)
        return out

    def _drop(self, size: int) -> None:
        """Count one dropped frame of ``size`` bytes."""
        self.counters["frames_dropped"] += 1
        self.counters["bytes_dropped"] += size

    def flush(self) -> list:
        """Run the downlink until the buffer is empty (after the scan); returns the items of
        every waiting frame, in order, whatever the rate (the clock is not advanced)."""
        out = []
        while self.q:
            size, item = self.q.popleft()
            self.occupancy -= size
            self.counters["frames_out"] += 1
            out.append(item)
        self.sent_into_head = 0.0
        return out
