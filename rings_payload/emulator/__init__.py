"""The payload emulator: what knows the truth.

Scenario -> session model (geometry, clocks, faults, the ground's knowledge) -> each station's
receiver (bit-exact firmware path or fast path) -> SigMF recordings and ``truth.h5``.  Nothing
here is imported by the correlator (a test checks the import graph)."""
