"""The bridge from a scenario's ``[receiver]`` section to the firmware's configuration
(:class:`firmware_model.receiver.FirmwareConfig`), and the firmware's cross-field rules."""

from __future__ import annotations

from firmware_model.adc import AdcConfig
from firmware_model.cic import CicConfig
from firmware_model.fir import FirConfig
from firmware_model.nco import NcoConfig
from firmware_model.receiver import OUTPUT_BITS, FirmwareConfig
from firmware_model.timestamp import TimestampConfig
from rings_payload.errors import ScenarioError
from rings_payload.scenario.sections import Receiver


def firmware_config(rx: Receiver) -> FirmwareConfig:
    """The firmware configuration a scenario's ``[receiver]`` section describes."""
    return FirmwareConfig(
        adc=AdcConfig(rx.adc_bits, rx.adc_encoding, rx.adc_mode, rx.adc_rms_fraction),
        nco=NcoConfig(rx.nco_acc_bits, rx.nco_lut_addr_bits, rx.nco_lut_amp_bits,
                      rx.nco_update_samples),
        cic=CicConfig(rx.cic_order, rx.cic_ratio, rx.cic_delay),
        fir=FirConfig(rx.fir_taps, rx.fir_decimation, rx.fir_coef_bits,
                      rx.fir_pass_fraction),
        output_bits=OUTPUT_BITS.get(rx.output_datatype, 16),
        output_rms_fraction=rx.agc_rms_fraction,
        timestamp=TimestampConfig(rx.timestamp_frac_bits),
    )


def check_firmware(rx: dict, source: str) -> None:
    """Cross-field checks of the firmware receiver (one-line errors naming the field)."""
    def bad(key, why):
        return ScenarioError(f"{source}: [receiver].{key} = {rx[key]!r}: {why}")

    if rx["output_datatype"] == "cf32_le":
        raise bad("output_datatype", "the firmware receiver records integers; accepted: "
                  "ci16_le, ci8 (or model = 'fast')")
    if rx["fir_taps"] % 2 == 0:
        raise bad("fir_taps", "accepted: an odd number (linear-phase FIR)")
    if rx["adc_mode"] == "vlbi2" and rx["adc_bits"] != 2:
        raise bad("adc_bits", "adc_mode = 'vlbi2' is a 2-bit quantiser; accepted: 2")
    try:
        cfg = firmware_config(Receiver(**rx))
    except ValueError as e:
        raise ScenarioError(f"{source}: [receiver]: {e}") from e
    adc_rate = rx["channel_rate_hz"] * cfg.decimation
    upd = rx["nco_update_s"] * adc_rate
    if abs(upd - round(upd)) > 1e-6 or round(upd) % rx["nco_update_samples"]:
        raise bad("nco_update_s", f"is {upd:g} ADC samples at {adc_rate:g} Hz; accepted: a "
                  f"multiple of nco_update_samples = {rx['nco_update_samples']}")
    fps = rx["channel_rate_hz"] / rx["frame_samples"]
    if fps != int(fps):
        raise bad("frame_samples", f"does not divide channel_rate_hz = "
                  f"{rx['channel_rate_hz']:g}; accepted: a divisor (whole frames per second)")
