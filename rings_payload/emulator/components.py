"""What a station receives of each tone of the plan, as sky components.

A carrier (plain, or phase-modulated by telemetry, paper Sec. 3) is one
:class:`~rings_payload.signal.sky.SkyTone`; a noise source (``modulation = "noise"``,
quasar-like) is many lines.  Both receiver paths synthesise these components
(:func:`rings_payload.signal.sky.add_tones`).
"""

from __future__ import annotations

import math

import numpy as np

from rings_payload.signal.sky import SkyTone


def telemetry(scn, k: int) -> dict:
    """SkyTone arguments of tone ``k``'s telemetry (none unless ``modulation = pm-bpsk``);
    the data stream is the transmitter's, the same at both stations."""
    t = scn.tones[k]
    if t.modulation != "pm-bpsk":
        return {}
    return {"mod_index_rad": t.mod_index_rad, "symbol_rate_hz": t.symbol_rate_hz,
            "symbol_seed": (scn.seed * 1_000_003 + k) % (1 << 62)}


def sky_components(scn, k: int, delay, amplitude: float,
                   phase_rad: float) -> tuple[list[SkyTone], list[float]]:
    """What a station (through its light-time model ``delay``) receives of tone ``k``, as
    :class:`~rings_payload.signal.sky.SkyTone` components and their offsets from the tone's
    frequency (Hz).  A carrier (plain or with telemetry) is one component.  A noise source
    (``modulation = "noise"``, quasar-like) is ``noise_lines`` lines of equal power at
    frequencies uniform over ``noise_bandwidth_hz`` about the tone and with uniform random
    phases, drawn from the scenario's seed and the tone's index: the same emission at both
    stations, each delayed by its own light time; by the central limit theorem a
    Gaussian, noise-like signal with a flat band (its lines do not fall on a grid, so its
    autocorrelation has no repeat within a session)."""
    t = scn.tones[k]
    y = scn.target.frac_freq_offset
    if t.modulation != "noise":
        return [SkyTone(t.freq_hz, delay, amplitude, y, phase_rad, **telemetry(scn, k))], [0.0]
    rng = np.random.default_rng(np.random.SeedSequence(scn.seed, spawn_key=(0x9A5A, k)))
    off = (rng.random(t.noise_lines) - 0.5) * t.noise_bandwidth_hz
    ph = rng.random(t.noise_lines) * 2 * np.pi
    a = amplitude / math.sqrt(t.noise_lines)
    return ([SkyTone(t.freq_hz + float(o), delay, a, y, phase_rad + float(p))
             for o, p in zip(off, ph, strict=True)], [float(o) for o in off])
