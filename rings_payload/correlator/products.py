"""Correlator products: an HDF5 file (estimates, per-tone phases and residuals, provenance);
the PNG of where the delay comes from is :func:`.figure.plot_observables`.

HDF5 layout::

    /                         attrs: rings_version, summary_json, inputs_json
    /estimates                attrs: every scalar of the summary (delay_s, theta_rad, ...,
                              dtec_tecu, dtec_sigma_tecu) and its dispersive_mode and
                              dispersive_term (text)
    /tones/<tone>             attrs: freq_hz, diff_phase_rad, diff_phase_sigma_rad
    /tones/<tone>/<station>   datasets seg_t_s, seg_resid_rad, seg_amp;
                              attrs: phase_rad, sigma_rad, rate_rad_per_s, snr_per_sample,
                              t_ev_s, fit_degree, curvature_rad_per_s2, line_sigma_rad,
                              nco_mean_phase_rad, curvature_bias_scale_rad
    /ladder                   datasets spacing_hz, ambiguity_s, margin_sigmas, safe,
                              delay_s, sigma_s
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np

from rings_payload import __version__
from rings_payload.util.atomic import atomic_path


def jsonable(x):
    """``x`` with numpy scalars and arrays, tuples and paths made JSON-serialisable.

    Parameters
    ----------
    x : object
        A value, or dicts and lists/tuples of them (recursively).

    Returns
    -------
    object
        Dicts with their values converted; lists and tuples as lists; numpy scalars as
        Python scalars; arrays as nested lists; paths as strings; anything else as is.

    Examples
    --------
    >>> jsonable({"a": np.float64(1.5), "b": (np.arange(2), Path("x"))})
    {'a': 1.5, 'b': [[0, 1], 'x']}
    """
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    return x


def write_product(path: Path, result, summary: dict, force: bool = False) -> Path:
    """Write the tone correlator's ``result.h5`` (layout in the module docstring).

    Parameters
    ----------
    path : Path
        The HDF5 file to write (atomically).
    result : CorrelationResult
        The correlation (:func:`~rings_payload.correlator.pipeline.correlate`).
    summary : dict
        Its summary (``result.summary(truth)``, JSON-serialisable): stored whole as
        ``summary_json``, and its scalar entries (int, float, bool, numpy scalars) as
        attributes of ``/estimates``, with the text of ``dispersive_mode`` and
        ``dispersive_term``.
    force : bool
        Overwrite an existing file.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.

    Notes
    -----
    ``inputs_json`` names each recording's metadata with its SHA-512 (the provenance).
    """
    inputs = [{"meta": str(r.meta_path),
               "sha512": hashlib.sha512(r.meta_path.read_bytes()).hexdigest()}
              for r in result.rs.recs.values()]
    with atomic_path(path, force) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["rings_version"] = __version__
        f.attrs["summary_json"] = json.dumps(jsonable(summary))
        f.attrs["inputs_json"] = json.dumps(inputs)
        est = f.create_group("estimates")
        for k, v in summary.items():
            if isinstance(v, int | float | bool | np.generic) and v is not None:
                est.attrs[k] = v
        for k in ("dispersive_mode", "dispersive_term"):  # how delay_s was formed
            if isinstance(summary.get(k), str):
                est.attrs[k] = summary[k]
        for k, name in enumerate(result.rs.tone_names):
            tg = f.create_group(f"tones/{name}")
            tg.attrs["freq_hz"] = result.rs.freqs_hz[k]
            tg.attrs["diff_phase_rad"] = result.diff_phase_rad[k]
            tg.attrs["diff_phase_sigma_rad"] = result.diff_sigma_rad[k]
            for j, sid in enumerate(result.rs.station_ids):
                p = result.phases[(j, k)]
                sg = tg.create_group(sid)
                sg["seg_t_s"], sg["seg_resid_rad"], sg["seg_amp"] = (
                    p.seg_t_s, p.seg_resid_rad, p.seg_amp)
                for a in ("phase_rad", "sigma_rad", "rate_rad_per_s", "snr_per_sample", "t_ev_s",
                          "fit_degree", "curvature_rad_per_s2", "line_sigma_rad",
                          "nco_mean_phase_rad", "curvature_bias_scale_rad"):
                    sg.attrs[a] = getattr(p, a)
        lad = f.create_group("ladder")
        st = result.solution.stages
        for a in ("spacing_hz", "ambiguity_s", "margin_sigmas", "safe", "delay_s", "sigma_s"):
            lad[a] = np.array([getattr(s, a) for s in st])
    return path
