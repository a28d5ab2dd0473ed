"""What reaches a station's ADC: every sky component of every tone at its IF (light time,
Doppler, telemetry, noise sources; paper eqs. 6-9, :mod:`rings_payload.signal.sky`), the
faults' interferer, and thermal noise, in blocks of ADC samples.  The firmware path
(:mod:`.payload`) digitises it; ``rings stimulus`` (:mod:`.stimulus`) writes it to a file.
"""

from __future__ import annotations

import math

import numpy as np

from rings_payload.emulator.components import sky_components
from rings_payload.emulator.plan import StationPlan
from rings_payload.numerics.splitphase import frac_product_array
from rings_payload.signal.sky import add_thermal_noise, add_tones


class AnalogInput:
    """The signal at station ``j``'s ADC (step 2), in blocks of ADC samples in order.

    Every sky component of every tone at its IF, the interferer of the faults, and thermal
    noise.

    Parameters
    ----------
    model : SessionModel
        The session model (true delay, clock, transmitter phases).
    j : int
        Station index.
    plan : StationPlan
        The station's tuning and timing (:func:`~rings_payload.emulator.plan.plan_station`).
    snr : list of float
        Per tone, the SNR per channel sample (linear): tone ``k``'s amplitude is
        ``sqrt(snr[k])``.
    rng : numpy.random.Generator
        The thermal-noise stream (one per station: all tones share the ADC), drawn from
        in sample order.
    """

    def __init__(self, model, j: int, plan: StationPlan, snr: list[float], rng):
        scn = model.scenario
        self.plan, self.clock = plan, model.clocks[j]
        self.comps, self.comp_if = [], []  # every sky component of every tone, and its IF
        for k in range(len(scn.tones)):
            c, off = sky_components(scn, k, model.delay_of_tone(j, k), math.sqrt(snr[k]),
                                    model.tx_phase_rad[k])
            self.comps += c
            self.comp_if += [plan.if_hz[k] + o for o in off]
        self.thermal = bool(scn.noise.thermal)
        self.noise_rng = rng
        self.rfi = None

    def add_rfi(self, if_hz: float, amplitude: float, phase_cycles: float) -> None:
        """Add a fixed-frequency carrier at ``if_hz`` (station frame) on top of the sky.

        Parameters
        ----------
        if_hz : float
            Its frequency relative to the first LO, Hz.
        amplitude : float
            Its amplitude, in the units where tone ``k``'s is ``sqrt(SNR_k)``.
        phase_cycles : float
            Its phase at ADC sample 0, cycles.
        """
        self.rfi = (if_hz, amplitude, phase_cycles)

    def block(self, n0: int, count: int) -> np.ndarray:
        """The analog input at ADC samples ``n0 .. n0 + count - 1``.

        Parameters
        ----------
        n0 : int
            First ADC sample (blocks must come in order: the noise stream is sequential).
        count : int
            Number of samples.

        Returns
        -------
        ndarray of complex128
            In units where tone ``k``'s amplitude is ``sqrt(SNR_k)``: the tones at station
            times ``T_n = t_adc0_s + n / f_adc``
            (:func:`~rings_payload.signal.sky.add_tones`, the clock applied), the
            interferer ``a exp(2 pi j (phi + frac(n f_if / f_adc)))``, and circular
            Gaussian noise of variance ``D`` per sample (``[noise].thermal``), so that the
            SNR per channel sample is ``SNR_k``.
        """
        plan, D = self.plan, self.plan.config.decimation
        out = np.zeros(count, dtype=np.complex128)
        add_tones(out, self.comps, plan.t_adc0_s, plan.adc_rate_hz, n0, self.clock,
                  self.comp_if)
        if self.rfi is not None:
            f_if, amp, ph0 = self.rfi
            c = ph0 + frac_product_array(f_if / plan.adc_rate_hz,
                                         n0 + np.arange(count, dtype=float))
            out += amp * np.exp(2j * np.pi * c)
        if self.thermal:
            add_thermal_noise(out, self.noise_rng, float(D))
        return out


def station_input(model, j: int, plan: StationPlan, snr: list[float]):
    """What reaches station ``j``'s ADC (step 2) and the station's fault stream.

    Parameters
    ----------
    model : SessionModel
        The session model.
    j : int
        Station index.
    plan : StationPlan
        The station's plan (:func:`~rings_payload.emulator.plan.plan_station`).
    snr : list of float
        Per tone, the SNR per channel sample (linear).

    Returns
    -------
    tuple
        ``(analog, fault_rng)``: the :class:`AnalogInput` (with the faults' interferer,
        whose phase is the fault stream's first draw) and the fault stream, positioned for
        the downlink's draws.  The firmware path and ``rings stimulus`` both start here, so
        a stimulus played back through the receiver meets the same downlink.
    """
    scn, faults = model.scenario, model.faults
    sky = AnalogInput(model, j, plan, snr, model.noise_rng(j, 0))
    frng = faults.rng(j)
    if (name := faults.rfi_tone(j)) is not None:
        k_rfi = [t.name for t in scn.tones].index(name)
        off, amp, ph = faults.rfi_carrier(model, j, snr[k_rfi], frng)
        sky.add_rfi(plan.if_hz[k_rfi] + off, amp, ph)
    return sky, frng


def input_rms(plan: StationPlan, thermal: bool, snr: list[float]) -> float:
    """RMS per component of a station's analog input, in the units where tone ``k``'s
    amplitude is ``sqrt(SNR_k)``: ``sqrt((D [thermal] + sum_k SNR_k) / 2)``, ``D`` the ADC
    samples per channel sample (the level the input AGC is set from; an interferer is not
    counted)."""
    D = plan.config.decimation
    return math.sqrt(0.5 * ((D if thermal else 0.0) + sum(snr)))
