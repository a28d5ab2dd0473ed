"""Golden vectors of the bit-exact receiver: definitions, generation, verification.

Each vector is a small configuration of :mod:`firmware_model` driven by a deterministic
input; every stage's output is written as its own SigMF recording under
``iq_vectors/<name>/`` with a ``config.json`` describing the configuration, the formats and
the order of operations (see ``firmware_model/README.md``).  An HDL team feeds
``input`` (or ``adc``) to its design and compares every later stage bit for bit.

The input is generated in float64 (numpy), multiplied by the AGC gain and rounded to
float32, and the ADC then quantises those float32 values with gain 1: so the vector's input
file holds exactly the values the converter saw, and regeneration is bit-exact on any IEEE
machine (a float32 rounding boundary would have to fall within one float64 ulp to differ).

Stages, files and SigMF datatypes (one channel per vector):

========  =====================================  ==========================
stage     content                                datatype
========  =====================================  ==========================
input     ADC input, full-scale units            cf32_le
adc       ADC codes (two's complement / offset)  ci16_le / cu16_le
levels    decoded ADC levels ``Q(N+1).0``        ci32_le
lo        NCO table words (cos, sin)             ci32_le  (lo = cos - j sin)
mixer     mixer output ``Q(N+3).(A-1)``          ci32_le
cic       CIC output (after its shift)           ci32_le
fir       FIR output                             ci32_le
requant   recorded samples                       ci16_le / ci8
========  =====================================  ==========================
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from firmware_model.adc import AdcConfig
from firmware_model.cic import CicConfig
from firmware_model.fir import FirConfig
from firmware_model.nco import NcoConfig, NcoSchedule
from firmware_model.receiver import FirmwareConfig, StationReceiver, settle_gain
from rings_payload.errors import RecordingError
from rings_payload.recording.format import DATATYPES, paths_for
from rings_payload.recording.writer import RecordingWriter
from rings_payload.util import jsontext
from rings_payload.util.atomic import refuse_existing, write_text_atomic

STAGES = ("input", "adc", "levels", "lo", "mixer", "cic", "fir", "requant")
DEFAULT_DIR = Path(__file__).resolve().parents[2] / "iq_vectors"


@dataclass(frozen=True)
class VectorDef:
    """One golden vector: a firmware configuration and its deterministic input.

    Attributes
    ----------
    name, description : str
        Folder name under ``iq_vectors/`` and one line for ``config.json``.
    config : FirmwareConfig
        The receiver (one channel).
    adc_rate_hz : float
        ADC sample rate (Hz).
    n_samples : int
        ADC samples of input.
    tone_if_hz : float
        Input tone frequency at ``n = 0`` (Hz), and the NCO's frequency.
    tone_rate_hz_per_s : float
        Linear frequency ramp of the tone (Hz/s).
    tone_amplitude : float
        Tone amplitude relative to the noise sigma per component.
    noise : bool
        Add complex white noise of unit variance per component.
    seed : int
        Seed of the noise (``numpy.random.default_rng``).
    interval_samples : int
        ADC samples per NCO schedule interval.
    nco_ramp : bool
        The NCO follows the ramp (F1 != 0) instead of a fixed frequency.
    extra : dict
        Unused by the generator.
    """

    name: str
    description: str
    config: FirmwareConfig
    adc_rate_hz: float
    n_samples: int
    tone_if_hz: float
    tone_rate_hz_per_s: float = 0.0  # linear frequency ramp of the input tone (Doppler)
    tone_amplitude: float = 0.3  # relative to the noise sigma per component
    noise: bool = True
    seed: int = 0
    interval_samples: int = 4096
    nco_ramp: bool = False  # the NCO follows the ramp (F1 != 0) instead of a fixed frequency
    extra: dict = field(default_factory=dict)


def _cfg(bits, mode="uniform", encoding="twos", out_bits=16, order=3, ratio=8, taps=31,
         lut=(10, 12), upd=64):
    """A small :class:`FirmwareConfig`: 32-bit NCO, CIC delay 1, FIR decimating by 2."""
    return FirmwareConfig(adc=AdcConfig(bits, encoding, mode),
                          nco=NcoConfig(32, lut[0], lut[1], upd),
                          cic=CicConfig(order, ratio, 1), fir=FirConfig(taps, 2, 16),
                          output_bits=out_bits, settle_outputs=256)


VECTORS: tuple[VectorDef, ...] = (
    VectorDef("adc1_bit", "1-bit ADC, weak tone in noise, CIC N=3 R=8, 31-tap FIR",
              _cfg(1), 256_000.0, 16384, 20_031.25, seed=1),
    VectorDef("adc2_vlbi", "optimal 2-bit VLBI quantiser (thresholds 0, +/-0.98 sigma, levels "
              "+/-1, +/-3.31), offset-binary codes, ci8 output",
              _cfg(2, "vlbi2", "offset", out_bits=8), 256_000.0, 16384, -31_250.5, seed=2),
    VectorDef("adc12", "12-bit ADC, strong tone, CIC N=4 R=16, 63-tap FIR, 14-bit LUT",
              _cfg(12, order=4, ratio=16, taps=63, lut=(12, 14)), 512_000.0, 32768, 77_777.0,
              tone_amplitude=4.0, seed=3),
    VectorDef("doppler_ramp", "8-bit ADC, tone ramping at 2 kHz/s, NCO schedule with F1 != 0 "
              "over 8 intervals, FTW update every 64 samples",
              _cfg(8), 256_000.0, 32768, 10_000.0, tone_rate_hz_per_s=2000.0,
              tone_amplitude=2.0, seed=4, nco_ramp=True),
)


def _input(v: VectorDef) -> np.ndarray:
    """The ADC input, AGC gain applied, as complex64 (module notes).

    ``x_n = A exp(2 pi j (f t + r t^2 / 2 + 1/8)) + noise``, ``t = n / f_s``, times the
    ADC's ``gain_for`` the total rms per component ``sqrt((2 + A^2) / 2)`` (noise on) or
    ``A / sqrt(2)``.
    """
    n = np.arange(v.n_samples, dtype=float)
    t = n / v.adc_rate_hz
    ph = v.tone_if_hz * t + 0.5 * v.tone_rate_hz_per_s * t * t + 0.125
    x = v.tone_amplitude * np.exp(2j * np.pi * ph)
    if v.noise:
        rng = np.random.default_rng(v.seed)
        x = x + rng.standard_normal(2 * n.size).view(np.complex128)
    sigma = math.sqrt(0.5 * ((2.0 if v.noise else 0.0) + v.tone_amplitude**2))
    gain = v.config.adc.gain_for(sigma)
    return (x * gain).astype(np.complex64)


def _schedule(v: VectorDef) -> NcoSchedule:
    """The NCO schedule: the tone's frequency (ramping if ``nco_ramp``), one interval more
    than the samples need."""
    n_int = -(-v.n_samples // v.interval_samples) + 1
    fs = v.adc_rate_hz

    def freq(n):
        """NCO frequency (Hz) at ADC sample ``n``."""
        n = np.asarray(n, dtype=float)
        return v.tone_if_hz + (v.tone_rate_hz_per_s * n / fs if v.nco_ramp else 0.0 * n)

    return NcoSchedule.from_frequency(v.config.nco, freq, fs, v.interval_samples, n_int, 0.0)


def run(v: VectorDef) -> tuple[dict[str, np.ndarray], dict]:
    """Every stage's output (interleaved integers / complex64 input) and the config JSON.

    Parameters
    ----------
    v : VectorDef
        The vector.

    Returns
    -------
    stages : dict of numpy.ndarray
        Per stage of :data:`STAGES`: ``input`` complex64, the others interleaved integer
        components.
    meta : dict
        ``config.json``'s content (its ``stages`` entry still empty).

    Notes
    -----
    The output gain is settled first on a probe receiver over the first
    ``(first_output + settle_outputs) x decimation`` ADC samples (or all of them), then
    a fresh receiver with that gain processes the whole input.
    """
    x = _input(v)
    xin = x.astype(np.complex128)
    sched = _schedule(v)
    probe = StationReceiver(v.config, 1.0, [sched])
    settle = min(v.n_samples, (v.config.first_output + v.config.settle_outputs)
                 * v.config.decimation)
    gain = settle_gain(v.config, sched, probe.taps_int, probe.adc(xin[:settle]))
    rx = StationReceiver(v.config, 1.0, [sched], [gain])
    taps = [{}]
    rx.process(xin, taps)
    t = taps[0]
    out = {"input": x, "adc": t["adc"], "levels": t["levels"], "lo": t["lo"],
           "mixer": t["mixer"], "cic": t["cic"], "fir": t["fir"], "requant": t["requant"]}
    cfg = v.config
    meta = {
        "name": v.name, "description": v.description, "adc_rate_hz": v.adc_rate_hz,
        "n_adc_samples": v.n_samples,
        "input": {"tone_if_hz": v.tone_if_hz, "tone_rate_hz_per_s": v.tone_rate_hz_per_s,
                  "tone_amplitude_per_noise_sigma": v.tone_amplitude, "noise": v.noise,
                  "seed": v.seed, "adc_gain": 1.0,
                  "note": "float32 values already include the AGC gain"},
        "firmware": cfg.to_meta(probe.taps_int),
        "nco_schedule": sched.to_meta(),
        "output_gain_word": int(gain),
        "counters": rx.counters(),
        "order_of_operations": list(STAGES),
        "stages": {},
    }
    return out, meta


def _datatype(stage: str, v: VectorDef) -> str:
    """The SigMF datatype of a stage's file (module table)."""
    if stage == "input":
        return "cf32_le"
    if stage == "adc":
        return "cu16_le" if v.config.adc.encoding == "offset" else "ci16_le"
    if stage == "requant":
        return "ci8" if v.config.output_bits == 8 else "ci16_le"
    return "ci32_le"


def _stage_meta(v: VectorDef, stage: str, n: int) -> dict:
    """The SigMF global fields of a stage's recording (its sample rate after decimation)."""
    rate = v.adc_rate_hz
    if stage == "cic":
        rate /= v.config.cic.ratio
    elif stage in ("fir", "requant"):
        rate /= v.config.decimation
    return {"core:sample_rate": rate,
            "core:description": f"RINGS golden vector {v.name}: stage {stage} ({v.description})",
            "core:author": "rings-payload firmware model",
            "core:recorder": "rings vectors (rings_payload/tools/vectors.py)",
            "core:license": "https://creativecommons.org/publicdomain/zero/1.0/",
            "core:hw": "bit-exact model of the RINGS onboard receiver (firmware_model/)"}


def write(v: VectorDef, out_dir: Path, force: bool = False) -> dict:
    """Write one vector's stage recordings and ``config.json``.

    Parameters
    ----------
    v : VectorDef
        The vector.
    out_dir : path-like
        Parent folder; the files go to ``out_dir / v.name``.
    force : bool, optional
        Overwrite existing files.

    Returns
    -------
    dict
        The ``config.json`` content, with each stage's file, datatype, SHA-512 and sample
        count.

    Raises
    ------
    OutputExistsError
        Any of the vector's files exists and ``force`` is false (checked before writing).
    """
    d = Path(out_dir) / v.name
    stages, meta = run(v)
    paths = [d / "config.json"] + [p for s in STAGES for p in paths_for(d / s)]
    refuse_existing(paths, force)
    for s in STAGES:
        dt = _datatype(s, v)
        w = RecordingWriter(d / s, dt, force)
        try:
            w.write(stages[s])
            mp = w.finish(_stage_meta(v, s, stages[s].size),
                          [{"core:sample_start": 0, "core:global_index": 0}], [])
        except BaseException:
            w.abort()
            raise
        sha = json.loads(mp.read_text(encoding="utf-8"))["global"]["core:sha512"]
        meta["stages"][s] = {"file": f"{s}.sigmf-data", "datatype": dt, "sha512": sha,
                             "samples": int(stages[s].size // (1 if s == "input" else 2))}
    write_text_atomic(d / "config.json", jsontext.dumps(meta), force=force)
    return meta


def write_all(out_dir: Path = DEFAULT_DIR, force: bool = False) -> list[dict]:
    """:func:`write` every vector of :data:`VECTORS`.

    Parameters
    ----------
    out_dir : path-like, optional
        Parent folder (default: the checkout's ``iq_vectors/``).
    force : bool, optional
        Overwrite existing files.

    Returns
    -------
    list of dict
        Each vector's ``config.json`` content.
    """
    return [write(v, out_dir, force) for v in VECTORS]


def _read_stage(d: Path, stage: str, dt: str) -> np.ndarray:
    """A stage file's raw components; :class:`RecordingError` if it is missing."""
    data = paths_for(d / stage)[0]
    if not data.exists():
        raise RecordingError(f"{data}: missing (regenerate with iq_vectors/regenerate.py)")
    comp, _ = DATATYPES[dt]
    return np.fromfile(data, dtype=comp)


def verify(out_dir: Path = DEFAULT_DIR) -> list[dict]:
    """Regenerate every vector and compare with the files bit for bit.  Returns one row per
    vector: ``ok`` and, when not, the first stage and sample index that differ.

    Parameters
    ----------
    out_dir : path-like, optional
        Parent folder of the vectors (default: the checkout's ``iq_vectors/``).

    Returns
    -------
    list of dict
        Per vector of :data:`VECTORS`: ``name``, ``ok``, ``stage`` and ``sample`` (the first
        difference, or None) and ``detail``: a missing file, a different length, the first
        differing component, or a data file whose SHA-512 does not match its metadata's
        ``core:sha512``.  Stages are checked in :data:`STAGES` order and the first failure
        ends a vector's check.
    """
    rows = []
    for v in VECTORS:
        d = Path(out_dir) / v.name
        stages, _ = run(v)
        row = {"name": v.name, "ok": True, "stage": None, "sample": None, "detail": ""}
        for s in STAGES:
            dt = _datatype(s, v)
            try:
                have = _read_stage(d, s, dt)
            except RecordingError as e:
                row.update(ok=False, stage=s, sample=0, detail=str(e))
                break
            want = stages[s].view(np.float32) if s == "input" else stages[s]
            want = want.astype(DATATYPES[dt][0])
            if have.size != want.size or have.tobytes() != want.tobytes():
                m = min(have.size, want.size)
                diff = np.nonzero(have[:m] != want[:m])[0]
                comp = int(diff[0]) if diff.size else m
                row.update(ok=False, stage=s, sample=comp // 2,
                           detail=(f"{have.size // 2} samples in the file, {want.size // 2} "
                                   "regenerated" if not diff.size else
                                   f"component {comp % 2} is {have[comp]}, regenerated "
                                   f"{want[comp]}"))
                break
            digest = hashlib.sha512(have.tobytes()).hexdigest()
            meta = json.loads(paths_for(d / s)[1].read_text(encoding="utf-8"))
            if meta["global"].get("core:sha512") != digest:
                row.update(ok=False, stage=s, sample=0,
                           detail="data matches but core:sha512 in its metadata does not")
                break
        rows.append(row)
    return rows
