"""The bridge from a scenario's ``[receiver]`` section to the firmware's configuration
(:class:`firmware_model.receiver.FirmwareConfig`), and the firmware's cross-field rules."""

from __future__ import annotations

from firmware_model.params import configure
from firmware_model.receiver import FirmwareConfig
from rings_payload.errors import ScenarioError
from rings_payload.scenario.sections import Receiver


def firmware_config(rx: Receiver) -> FirmwareConfig:
    """The firmware configuration a scenario's ``[receiver]`` section describes.

    Every firmware parameter declared with a scenario key
    (:func:`firmware_model.params.param`) takes that key's value (``output_datatype``
    through ``firmware_model.receiver.OUTPUT_BITS``: ``cf32_le``, the fast model's, leaves
    the default 16 bits); the parameters without a key keep their defaults.

    Parameters
    ----------
    rx : Receiver
        A checked ``[receiver]`` section.

    Returns
    -------
    FirmwareConfig
        The configuration (its own checks run on construction and raise ``ValueError``).
    """
    return configure(FirmwareConfig, lambda key: getattr(rx, key))


def check_firmware(rx: dict, source: str) -> None:
    """Cross-field checks of the firmware receiver.

    Parameters
    ----------
    rx : dict
        The checked ``[receiver]`` table (:func:`~.fields.check_table`).
    source : str
        What the messages name as the file.

    Raises
    ------
    ScenarioError
        One line naming the field: ``output_datatype = "cf32_le"`` (the firmware records
        integers); an even ``fir_taps`` (linear phase needs an odd number);
        ``adc_mode = "vlbi2"`` with ``adc_bits != 2``; a configuration the firmware
        refuses (:func:`firmware_config` raising ``ValueError``); ``nco_update_s`` not a
        whole multiple of ``nco_update_samples`` ADC samples (within 1e-6 sample); a
        ``frame_samples`` that does not divide ``channel_rate_hz``.
    """
    def bad(key, why):
        """The :class:`ScenarioError` for ``[receiver].key`` and the reason ``why``.

        Parameters
        ----------
        key : str
            The field.
        why : str
            What is wrong and what is accepted.
        """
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
