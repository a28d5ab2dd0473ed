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
    """:class:`~rings_payload.signal.sky.SkyTone` arguments of tone ``k``'s telemetry.

    Parameters
    ----------
    scn : Scenario
        The scenario.
    k : int
        Tone index in ``scn.tones``.

    Returns
    -------
    dict
        Empty unless the tone's ``modulation`` is ``"pm-bpsk"``; then ``mod_index_rad``,
        ``symbol_rate_hz`` and ``symbol_seed = (seed * 1000003 + k) mod 2^62`` (``seed``
        the scenario's): the transmitter's data stream, the same at both stations.
    """
    t = scn.tones[k]
    if t.modulation != "pm-bpsk":
        return {}
    return {"mod_index_rad": t.mod_index_rad, "symbol_rate_hz": t.symbol_rate_hz,
            "symbol_seed": (scn.seed * 1_000_003 + k) % (1 << 62)}


def sky_components(scn, k: int, delay, amplitude: float,
                   phase_rad: float) -> tuple[list[SkyTone], list[float]]:
    """What a station receives of tone ``k``, as sky components.

    Parameters
    ----------
    scn : Scenario
        The scenario.
    k : int
        Tone index.
    delay : DelayPolynomial
        The station's true light-time model ``dtau(t)``.
    amplitude : float
        The tone's total amplitude, ``sqrt(SNR)`` in the noise units of the receiver path.
    phase_rad : float
        The transmitter's phase of the tone.

    Returns
    -------
    components : list of SkyTone
        With the spacecraft oscillator's offset ``[target].frac_freq_offset``.
    offsets_hz : list of float
        Each component's frequency offset from the tone's ``freq_hz``.

    Notes
    -----
    A carrier (plain or with telemetry, :func:`telemetry`) is one component at offset 0.
    A noise source (``modulation = "noise"``, quasar-like) is ``noise_lines`` lines of
    amplitude ``amplitude / sqrt(noise_lines)`` (equal power, the same total), at offsets
    uniform over ``+/- noise_bandwidth_hz / 2`` and with phases ``phase_rad`` plus a
    uniform draw, drawn from ``SeedSequence(seed, spawn_key=(0x9A5A, k))``: the same
    emission at both stations, each delayed by its own light time; by the central limit
    theorem a Gaussian, noise-like signal with a flat band (its lines do not fall on a
    grid, so its autocorrelation has no repeat within a session).
    """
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
