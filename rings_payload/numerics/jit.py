"""The decorator of rings_payload's numba kernels: ``njit`` with a cache that follows the
sources of every project module a kernel depends on (rings_payload and firmware_model), so
that editing a helper a kernel inlines from another module recompiles it.  See
:mod:`firmware_model.jit` (it lives there because firmware_model imports nothing of
rings_payload)."""

from __future__ import annotations

from firmware_model.jit import cached_njit_for

__all__ = ["cached_njit"]

cached_njit = cached_njit_for(["rings_payload", "firmware_model"])
