"""``rings stimulus``: the signal at each station's receiver input, as SigMF, for playback.

What is written, per station ``j``: the complex baseband around the first LO (the LO the
firmware path tunes, :mod:`.plan`; ``core:frequency`` is that RF centre) at the ADC rate of
the scenario's ``[receiver]``, sample ``n`` taken at station time ``t_adc0_s + n / f_adc``
(``rings:time.start_s`` holds ``t_adc0_s``; the station clock moves the sample times and
the LO phase as it does in ``rings generate``).  It is exactly what the firmware path
digitises (:class:`~rings_payload.emulator.analog.AnalogInput`: every sky component of every
tone with light time and Doppler, telemetry and noise sources, the faults' interferer,
thermal noise at the link budget's SNR), from the same random streams, so

    ``rings receive STATION_stimulus.sigmf-meta --scenario SCENARIO.toml``

with ``--format cf64_le`` writes ``.sigmf-data`` files bit-identical to ``rings generate``'s
for the same scenario and seed (tested): the proof that the stimulus is the signal the
emulator digitises.

Units and scale
---------------
The analog unit is the one the emulator synthesises in: tone ``k`` has amplitude
``sqrt(SNR_k)`` (SNR per channel sample) and the thermal noise variance ``D`` per complex
sample (``D`` ADC samples per channel sample), so the RMS per component is
``sigma = sqrt((D + sum_k SNR_k) / 2)``.  The file holds ``x * scale``, with ``scale`` a
power of two chosen so that the RMS per component lies in ``[1/16, 1/8)`` of full scale
(full scale 1.0 for ``cf32_le``/``cf64_le``, 32767 and 127 counts for ``ci16_le``/``ci8``):
at least 18 dB of headroom, so a playback SDR does not clip Gaussian noise (8 sigma) and the
power of two makes ``x * scale / scale == x`` exact in floating point.  Integer formats
round half away from zero and saturate; the components that saturated are counted in
``rings:stimulus.clipped_components`` (0 unless a strong interferer is injected).

Streams: hours at MHz rates are written in blocks of the receiver's ``block_samples x D``
samples, memory bounded by one block.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from firmware_model.formats import rhaz_float
from rings_payload import __version__
from rings_payload.emulator.analog import input_rms, station_input
from rings_payload.emulator.metadata import latches_for, light_time_model, orbit_meta, pps_meta
from rings_payload.emulator.model import SessionModel, build
from rings_payload.emulator.plan import plan_station
from rings_payload.emulator.truth import write_truth
from rings_payload.errors import RingsError
from rings_payload.geometry.timebase import format_utc
from rings_payload.recording import extension
from rings_payload.recording.collection import write_collection
from rings_payload.recording.format import paths_for
from rings_payload.recording.writer import RecordingWriter
from rings_payload.scenario import Scenario
from rings_payload.signal.linkbudget import undb
from rings_payload.util.names import confined
from rings_payload.util.outdir import staged_folder

#: the formats ``--format`` accepts -> full scale of one component (the file's units)
FULL_SCALE = {"cf32_le": 1.0, "ci16_le": 32767, "ci8": 127, "cf64_le": 1.0}
FORMATS = tuple(FULL_SCALE)
#: the RMS per component is set below this fraction of full scale (and above half of it)
RMS_FRACTION = 1.0 / 8.0


def stimulus_base(scn: Scenario, j: int) -> str:
    """File name stem of station ``j``'s stimulus: ``SESSION_STATION_stimulus``."""
    return f"{scn.session.name}_{scn.stations[j].id}_stimulus"


def output_paths(scn: Scenario, out_dir: Path) -> list[Path]:
    """Every file :func:`write_stimulus` writes into ``out_dir``."""
    paths = [out_dir / f"{scn.session.name}_stimulus.sigmf-collection", out_dir / "truth.h5"]
    for j in range(len(scn.stations)):
        paths.extend(paths_for(out_dir / stimulus_base(scn, j)))
    return paths


def scale_for(sigma: float, fmt: str) -> float:
    """The power of two ``scale`` (file units per analog unit) that puts an RMS per component
    of ``sigma`` analog units in ``[RMS_FRACTION / 2, RMS_FRACTION)`` of ``fmt``'s full scale.

    Examples
    --------
    >>> scale_for(8.0, "cf32_le"), scale_for(8.0, "ci16_le")
    (0.0078125, 256.0)
    """
    if not sigma > 0:
        return 1.0
    return 2.0 ** (math.ceil(math.log2(RMS_FRACTION * FULL_SCALE[fmt] / sigma)) - 1)


def to_file_units(x: np.ndarray, scale: float, fmt: str) -> tuple[np.ndarray, int]:
    """Analog samples ``x`` as ``fmt`` writes them, and the components that saturated.

    Parameters
    ----------
    x : ndarray of complex128
        Analog samples.
    scale : float
        File units per analog unit (:func:`scale_for`).
    fmt : str
        One of :data:`FORMATS`.

    Returns
    -------
    tuple
        ``(block, clipped)``: complex ``x * scale`` for the float formats; for the integer
        formats the interleaved components ``round_half_away(x * scale)`` saturated to
        ``+-full scale``, and how many saturated.
    """
    y = x * scale
    if fmt in ("cf32_le", "cf64_le"):
        return y, 0
    fs = FULL_SCALE[fmt]
    c = y.view(np.float64)
    r = rhaz_float(c)
    clipped = int(np.count_nonzero(np.abs(r) > fs))
    return np.clip(r, -fs, fs).astype(np.int64), clipped


def write_stimulus(scn: Scenario, out_dir: str | Path, fmt: str = "cf32_le",
                   force: bool = False,
                   progress: Callable[[int], None] | None = None) -> dict:
    """Write each station's receiver input, a collection of them and ``truth.h5``.

    Parameters
    ----------
    scn : Scenario
        The validated scenario (its seed fixes every random draw).
    out_dir : str or Path
        Output folder, created if missing; existing outputs are refused unless ``force``.
    fmt : str
        The SigMF datatype written: one of :data:`FORMATS`.
    force : bool
        Overwrite existing outputs.
    progress : callable, optional
        Told of the ADC samples done.

    Returns
    -------
    dict
        ``collection``, ``truth``, ``stimuli`` (the ``.sigmf-meta`` paths), ``samples`` (per
        station), ``adc_rate_hz``, ``scale`` and ``clipped`` (per station), ``model``.

    Raises
    ------
    RingsError
        ``fmt`` not accepted.
    OutputExistsError
        An output exists and ``force`` is false, ``out_dir`` is a file, or another command
        is writing into it.  The stimulus is written all or nothing
        (:func:`~rings_payload.util.outdir.staged_folder`).
    OutputPathError
        An output path would lie outside ``out_dir`` (:func:`~rings_payload.util.names.confined`).
    """
    if fmt not in FORMATS:
        raise RingsError(f"--format = {fmt!r}: accepted: {', '.join(FORMATS)}")
    out_dir = Path(out_dir)
    coll_name = f"{scn.session.name}_stimulus.sigmf-collection"
    finals = confined(out_dir, output_paths(scn, out_dir))  # the names cannot leave --out
    with staged_folder(out_dir, finals, force) as stage:
        model = build(scn)
        metas, samples, scales, clipped = [], [], [], []
        for j in range(len(scn.stations)):
            meta, n, scale, clip, rate = _write_station(model, j, stage, fmt, True, progress)
            metas.append(meta)
            samples.append(n)
            scales.append(scale)
            clipped.append(clip)
        write_collection(stage / coll_name, metas, f"RINGS session {scn.session.name}: "
                         f"receiver inputs of {len(metas)} stations", force=True)
        write_truth(stage / "truth.h5", model, force=True)
    return {"collection": out_dir / coll_name, "truth": out_dir / "truth.h5",
            "stimuli": [out_dir / m.name for m in metas], "samples": samples,
            "adc_rate_hz": rate, "scale": scales, "clipped": clipped, "model": model}


class StationStimulus:
    """One station's stimulus, block by block: what :func:`write_stimulus` writes and
    ``rings stream --what stimulus`` sends.

    Parameters
    ----------
    model : SessionModel
        The session model (:func:`~rings_payload.emulator.model.build`).
    j : int
        Station index.
    fmt : str
        One of :data:`FORMATS`.

    Attributes
    ----------
    plan : StationPlan
        The firmware path's plan of the station (ADC rate, first LO, ``t_adc0_s``).
    scale : float
        File units per analog unit (:func:`scale_for`).
    sigma : float
        RMS per component of the analog input, analog units.
    block_samples : int
        ADC samples per block: the receiver's ``block_samples x D``.
    clipped : int
        Components saturated so far (integer formats).
    """

    def __init__(self, model: SessionModel, j: int, fmt: str):
        scn = model.scenario
        self.model, self.j, self.fmt = model, j, fmt
        self.plan = plan = plan_station(model, j)
        snr = [undb(model.budgets[j][k].snr_per_sample_db) for k in range(len(scn.tones))]
        self._sky, _ = station_input(model, j, plan, snr)
        self.sigma = input_rms(plan, bool(scn.noise.thermal), snr)
        self.scale = scale_for(self.sigma, fmt)
        self.block_samples = scn.receiver.block_samples * plan.config.decimation
        self.clipped = 0

    @property
    def n_samples(self) -> int:
        """ADC samples in the whole stimulus."""
        return self.plan.n_adc

    def blocks(self, n_max: int | None = None):
        """The stimulus in file units, block by block.

        Parameters
        ----------
        n_max : int, optional
            Stop after this many samples (default: the whole stimulus).

        Yields
        ------
        numpy.ndarray
            :func:`to_file_units` of the next block (complex for the float formats,
            interleaved integer components otherwise); :attr:`clipped` counts as it goes.
        """
        n_end = self.plan.n_adc if n_max is None else min(n_max, self.plan.n_adc)
        for n0 in range(0, n_end, self.block_samples):
            y, c = to_file_units(self._sky.block(n0, min(self.block_samples, n_end - n0)),
                                 self.scale, self.fmt)
            self.clipped += c
            yield y

    def global_fields(self) -> dict:
        """The SigMF ``global`` fields of the stimulus (``core:datatype`` and the hash are
        the writer's), with :attr:`clipped` as counted so far."""
        model, j, plan = self.model, self.j, self.plan
        scn = model.scenario
        st = scn.stations[j]
        # where each tone sits relative to the LO at mid-session (predicted Doppler)
        rate_mid = float(model.predicts[j](np.array([0.5 * scn.duration_s]), deriv=1)[0])
        return {
            "core:sample_rate": plan.adc_rate_hz,
            "core:recorder": f"RINGS payload emulator {__version__} (stimulus)",
            "core:hw": f"GEO satellite {st.id}: the receiver input around the first LO",
            "core:author": "rings-payload emulator",
            "core:description": f"RINGS session {scn.session.name}, station {st.id}: the "
                                "signal at the receiver's input, for playback (rings stimulus)",
            "core:license": "https://creativecommons.org/publicdomain/zero/1.0/",
            "core:collection": f"{scn.session.name}_stimulus",
            "core:extensions": [extension.DECLARATION],
            "rings:session": scn.session.name,
            "rings:station_id": st.id,
            "rings:station_index": j,
            "rings:time": {"epoch_utc": format_utc(scn.epoch), "start_s": plan.t_adc0_s,
                           "clock": scn.clock.preset, "light_time": light_time_model(scn),
                           "gnss_1pps": pps_meta(model, j, latches_for(
                               model, j, plan.adc_rate_hz, plan.t_adc0_s))},
            "rings:stimulus": {
                "lo_freq_hz": plan.lo_freq_hz, "adc_rate_hz": plan.adc_rate_hz,
                "decimation": plan.config.decimation, "samples": plan.n_adc,
                "seed": scn.seed,
                "scale_per_unit": self.scale, "full_scale": FULL_SCALE[self.fmt],
                "rms_per_component": self.sigma * self.scale,
                "clipped_components": self.clipped,
                "units": "file value = scale_per_unit x analog value; analog unit: tone k has "
                         "amplitude sqrt(SNR_k per channel sample), thermal noise variance "
                         "decimation per complex sample",
                "tones": [{"name": t.name, "freq_hz": t.freq_hz, "if_hz": plan.if_hz[k],
                           "offset_mid_hz": plan.if_hz[k] - t.freq_hz * rate_mid}
                          for k, t in enumerate(scn.tones)],
                "sample_time_convention": "sample n at station time start_s + n / "
                                          "core:sample_rate"},
            **orbit_meta(model, j),
        }

    def captures(self) -> list[dict]:
        """The SigMF captures: one, at the first ADC sample's station time."""
        scn = self.model.scenario
        return [{"core:sample_start": 0, "core:global_index": 0,
                 "core:datetime": format_utc(scn.epoch, self.plan.t_adc0_s),
                 "core:frequency": self.plan.lo_freq_hz}]


def _write_station(model: SessionModel, j: int, out_dir: Path, fmt: str, force: bool,
                   progress) -> tuple[Path, int, float, int, float]:
    """Station ``j``'s stimulus file: the blocks the firmware path would digitise; returns
    its meta, samples, scale, clipped components and ADC rate."""
    stim = StationStimulus(model, j, fmt)
    w = RecordingWriter(out_dir / stimulus_base(model.scenario, j), fmt, force)
    try:
        for y in stim.blocks():
            w.write(y)
            if progress:
                progress(y.size if np.iscomplexobj(y) else y.size // 2)
        meta = w.finish(stim.global_fields(), stim.captures(), [])
    except BaseException:
        w.abort()
        raise
    return meta, stim.n_samples, stim.scale, stim.clipped, stim.plan.adc_rate_hz
