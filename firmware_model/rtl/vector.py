"""A golden vector (``iq_vectors/<name>/``) as a testbench reads it: the receiver's
configuration rebuilt from ``config.json`` (and checked against its ``widths_bits``), each
channel's NCO schedule, gain word, coefficients and stage files, the ADC codes.

Every missing piece is one line naming the vector and what it lacks (a stage's file, the
FIR's or the half-bands' coefficients, a channel's schedule): :class:`~firmware_model.rtl.
RtlError`.  Stage names follow ``config.json``'s ``order_of_operations``; a channel's stage
``s`` is the file ``<prefix><s>.sigmf-data`` (prefix ``ch<c>_`` in a vector of several
channels, empty otherwise).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware_model.adc import AdcConfig
from firmware_model.cic import CicConfig
from firmware_model.fir import FirConfig
from firmware_model.halfband import HalfbandConfig
from firmware_model.nco import NcoConfig
from firmware_model.receiver import FirmwareConfig
from firmware_model.rtl import RtlError
from firmware_model.timestamp import TimestampConfig

#: SigMF datatype -> numpy dtype of one component
DTYPES = {"ci16_le": "<i2", "cu16_le": "<u2", "ci32_le": "<i4", "ci8": "i1", "cf32_le": "<f4"}


@dataclass(frozen=True)
class Channel:
    """One channel of a vector: file prefix, NCO schedule, gain word, expected counters."""

    index: int
    prefix: str
    schedule: dict
    gain_word: int
    counters: dict


@dataclass(frozen=True)
class Vector:
    """A golden vector read for a testbench (module docstring)."""

    path: Path
    name: str
    config: FirmwareConfig
    n_samples: int
    adc_rate_hz: float
    fir_taps: tuple[int, ...]
    hb_taps: tuple[int, ...]
    channels: tuple[Channel, ...]
    meta: dict

    def channel_stages(self) -> tuple[str, ...]:
        """A channel's stages after the ADC, in order: lo, mixer, cic, half-bands, fir,
        requant."""
        k = self.config.halfband.count
        return ("lo", "mixer", "cic", *(f"halfband{i + 1}" for i in range(k)), "fir",
                "requant")

    def stage_decimation(self, stage: str) -> int:
        """ADC samples per output of ``stage`` (1 up to the mixer)."""
        c = self.config
        if stage in ("levels", "lo", "mixer"):
            return 1
        if stage == "cic":
            return c.cic.ratio
        if stage.startswith("halfband"):
            return c.cic.ratio * 2 ** int(stage.removeprefix("halfband"))
        return c.decimation

    def read(self, stage: str, prefix: str = "") -> np.ndarray:
        """The stage's samples as int64, shape ``(n, 2)`` (I, Q)."""
        name = stage if stage in ("input", "adc", "levels") else prefix + stage
        entry = self.meta.get("stages", {}).get(name)
        if entry is None:
            raise RtlError(f"{self.path}: config.json lists no stage {name!r}; accepted: a "
                           "golden vector written by iq_vectors/regenerate.py")
        f = self.path / entry["file"]
        if not f.is_file():
            raise RtlError(f"{self.path}: stage {name!r} has no taps file {entry['file']} "
                           "(config.json lists it)")
        data = np.fromfile(f, dtype=DTYPES[entry["datatype"]]).astype(np.int64)
        return data.reshape(-1, 2)


def _need(d: dict, key: str, where: str, what: str):
    if not isinstance(d, dict) or key not in d:
        raise RtlError(f"{where}: config.json lacks {what}")
    return d[key]


def firmware_config(fw: dict, where: str = "config.json") -> FirmwareConfig:
    """The :class:`FirmwareConfig` a vector's ``firmware`` section describes (the
    parameters an RTL sees; the AGC's and the designs' fractions keep their defaults)."""
    try:
        a, n, c, f = fw["adc"], fw["nco"], fw["cic"], fw["fir"]
        hb = fw.get("halfband")
        cfg = FirmwareConfig(
            adc=AdcConfig(a["bits"], a["encoding"], a["mode"]),
            nco=NcoConfig(n["acc_bits"], n["lut_addr_bits"], n["lut_amp_bits"],
                          n["update_samples"]),
            cic=CicConfig(c["order"], c["ratio"], c["delay"],
                          prune=1 if "pruned_bits" in c else 0),
            halfband=(HalfbandConfig(hb["count"], hb["taps"],
                                     int(hb["coef_format"].split(".")[1]) + 1)
                      if hb else HalfbandConfig(0)),
            fir=FirConfig(f["taps"], f["decimation"], int(f["coef_format"].split(".")[1]) + 1),
            output_bits=fw["requantiser"]["bits"],
            timestamp=TimestampConfig(fw["timestamp"]["frac_bits"]))
    except (KeyError, TypeError, IndexError) as e:
        raise RtlError(f"{where}: config.json's firmware section lacks {e}") from None
    want = fw.get("widths_bits")
    if want is not None and cfg.widths() != want:
        raise RtlError(f"{where}: config.json's widths_bits {want} differ from the model's "
                       f"{cfg.widths()} for the same parameters")
    return cfg


def load(path: str | Path) -> Vector:
    """Read the vector in folder ``path`` (module docstring); errors in one line."""
    path = Path(path)
    cfg_file = path / "config.json"
    if not cfg_file.is_file():
        raise RtlError(f"{path}: no config.json; accepted: a golden vector folder "
                       "(iq_vectors/<name>)")
    try:
        meta = json.loads(cfg_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RtlError(f"{cfg_file}: not readable JSON ({e})") from None
    fw = _need(meta, "firmware", str(path), "its firmware section")
    cfg = firmware_config(fw, str(path))
    fir_taps = _need(fw["fir"], "coefficients", str(path),
                     "firmware.fir.coefficients (the FIR taps the RTL loads)")
    hb_taps = ()
    if cfg.halfband.count:
        hb_taps = _need(fw["halfband"], "coefficients", str(path),
                        "firmware.halfband.coefficients (the half-band taps the RTL loads)")
    counters = meta.get("counters", {}).get("channels", [])
    if "channels" in meta:
        chans = tuple(Channel(i, ch.get("file_prefix", f"ch{i}_"),
                              _need(ch, "nco_schedule", str(path), f"channels[{i}].nco_schedule"),
                              _need(ch, "output_gain_word", str(path),
                                    f"channels[{i}].output_gain_word"),
                              counters[i] if i < len(counters) else {})
                      for i, ch in enumerate(meta["channels"]))
    else:
        chans = (Channel(0, "", _need(meta, "nco_schedule", str(path), "nco_schedule"),
                         _need(meta, "output_gain_word", str(path), "output_gain_word"),
                         counters[0] if counters else {}),)
    v = Vector(path, meta.get("name", path.name), cfg, int(meta["n_adc_samples"]),
               float(meta["adc_rate_hz"]), tuple(int(t) for t in fir_taps),
               tuple(int(t) for t in hb_taps), chans, meta)
    if len(v.fir_taps) != cfg.fir.taps or len(v.hb_taps) != (cfg.halfband.taps
                                                             if cfg.halfband.count else 0):
        raise RtlError(f"{path}: config.json's coefficient lists do not match the tap counts")
    for ch in chans:  # every stage file present before any simulation starts
        for s in v.channel_stages():
            name = ch.prefix + s
            entry = meta.get("stages", {}).get(name)
            if entry is None or not (path / entry["file"]).is_file():
                raise RtlError(f"{path}: stage {name!r} has no taps file {name}.sigmf-data"
                               + (" (config.json lists it)" if entry else ""))
    for s in ("adc", "levels"):
        entry = meta.get("stages", {}).get(s)
        if entry is None or not (path / entry["file"]).is_file():
            raise RtlError(f"{path}: stage {s!r} has no file {s}.sigmf-data")
    return v
