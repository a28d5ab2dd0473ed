"""``rings budget``: the paper's error budget, three columns per term.

*paper* as printed (:mod:`.figures`), *recomputed* from the scenario and the paper's stated
inputs (:mod:`.recompute`), *measured* through the whole chain one source at a time
(:mod:`.montecarlo`), with a 95 % interval, and *predicted* where the injected error
statistics give an analytic value.  ``flag`` is ``DIFFERS`` where paper and recomputed
differ by more than 5 % (power ratio for dB rows); ``check`` says whether the prediction
lies inside the measured 95 % interval.

Size: over 400 lines with its numpydoc, under 300 of code: the rows, their predictions and
checks, and the five output formats of one table.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import h5py
import numpy as np

from rings_payload import __version__
from rings_payload.budget import montecarlo as mc
from rings_payload.budget.figures import FIGURES, Figure
from rings_payload.budget.propagation import PROPAGATION_TERMS
from rings_payload.budget.recompute import (
    angle_from_terms_rad,
    geometry,
    od_angle_rad,
    od_equivalent_delay_s,
    recompute,
)
from rings_payload.scenario import Scenario
from rings_payload.util import jsontext
from rings_payload.util.atomic import atomic_path, refuse_existing, write_text_atomic
from rings_payload.util.plots import save_png

FIELDS = ("term", "key", "unit", "paper", "recomputed", "measured", "measured_ci95",
          "predicted", "check", "flag", "note", "where", "sessions")
OUTPUTS = ("budget.json", "budget.csv", "budget.h5", "budget.png", "budget.md")

EXTRA = (
    Figure("od.angle_scenario", "OD 0.5 m: angle error at the scenario's theta", "rad", None,
           "(not in the paper)"),
    Figure("budget.rss_of_parts", "RSS of the measured parts (SNR, clock, OD)", "s", None,
           "(measured)"),
    Figure("budget.noiseless_floor", "the chain's floor: no noise, vacuum (mean angle error "
           "as a delay)", "s", None, "(measured)"),
)

# key -> (source, statistic): what the measured column of a row is
MEASURED = {
    "link.snr": ("snr", "snr_db"),
    "snr.crlb_2min": ("snr", "phase"),
    "table.snr": ("snr", "theta_as_delay"),
    "table.snr_wide": ("snr_wide", "theta_as_delay"),
    "table.clock": ("clock", "theta_as_delay"),
    "timing.gnss_timestamp": ("timing", "theta_as_delay"),
    "table.od": ("od", "theta_as_delay"),
    "od.angle_scenario": ("od", "theta"),
    "od.ordinary_10m": ("od_10m", "theta_as_delay"),
    "od.ordinary_100m": ("od_100m", "theta_as_delay"),
    "table.rss": ("all", "theta_as_delay"),
    "table.angle": ("all", "theta"),
    "budget.noiseless_floor": ("noiseless", "theta_as_delay_mean"),
    "table.relativity": ("relativity", "theta_as_delay_mean"),
    "table.plasma": ("plasma", "theta_as_delay_mean"),
    "table.ionosphere": ("ionosphere", "theta_as_delay_mean"),
}


#: a bias row is consistent when its prediction lies in the mean's 95 % interval widened by
#: this fraction of the prediction: the noiseless sessions' interval is the chain's floor
#: (~1e-16 s for the fast receiver), below the truth's own precision (tone delays are
#: polynomial fits of the media's spline; the S-band x10 plasma case agrees to 1.6e-4)
BIAS_REL_TOL = 1e-3


def _differs(unit: str, paper, rec) -> bool:
    """Paper and recomputed differ by more than 5 % (as a power ratio for dB units)."""
    if paper is None or rec is None:
        return False
    if unit in ("dB", "dBW"):
        return abs(10 ** ((paper - rec) / 10) - 1) > 0.05
    return rec == 0 or abs(abs(paper / rec) - 1) > 0.05  # the biases are signed


def rows_for(scn: Scenario, summary: dict | None, doppler: list | None = None) -> list[dict]:
    """The budget rows (without running anything: ``summary`` from :func:`mc.summarise`).

    Parameters
    ----------
    scn : Scenario
        The scenario (geometry and recomputed values).
    summary : dict or None
        :func:`.montecarlo.summarise` output; None: no measured column.
    doppler : list of dict, optional
        :func:`rings_payload.studies.paper.doppler_table` rows with
        ``dphi_measured_rad``, filling the measured column of the Doppler rows.

    Returns
    -------
    list of dict
        One row per :data:`.figures.FIGURES` entry and :data:`EXTRA`, with the keys of
        :data:`FIELDS` (``measured_ci95`` a ``[lo, hi]`` list or None).

    Notes
    -----
    ``measured`` is the statistic :data:`MEASURED` names for the row (a spread's ``std``,
    or the mean SNR).  ``predicted`` is the recomputed value for the SNR, clock, timing and
    OD-angle rows, :func:`.recompute.od_equivalent_delay_s` for the OD delay rows (with a
    summary: for the OD rows the spread their sessions' drawn orbit errors give,
    :func:`_od_predicted_for_the_draws`, the population value in the note), and for
    ``budget.rss_of_parts`` the all-on measurement (its ``measured`` the RSS of the
    ``snr``, ``clock`` and ``od`` spreads, its interval the RSS of their bounds).  For
    ``table.rss`` and ``table.angle`` (measured with everything on) it is the model's
    modelled part (:func:`.recompute.angle_terms_s`'s SNR and clock rows and the OD
    term, the draws' where the all-on sessions carry it), without the unmodelled printed
    terms.
    ``check`` is ``consistent`` when ``predicted`` lies in ``measured_ci95``.
    """
    geom = geometry(scn)
    rec = recompute(scn, geom)
    od = scn.stations[0].od_error_m
    rec["od.angle_scenario"] = (od_angle_rad(od, *geom), "|cot theta| sqrt(2/3) od / B")
    rows = []
    for f in FIGURES + EXTRA:
        value, note = rec.get(f.key, (None, ""))
        row = {"term": f.term, "key": f.key, "unit": f.unit, "paper": f.paper,
               "recomputed": value, "measured": None, "measured_ci95": None, "predicted": None,
               "check": "", "flag": "DIFFERS" if _differs(f.unit, f.paper, value) else "",
               "note": note, "where": f.where, "sessions": 0}
        src = MEASURED.get(f.key)
        if summary is not None and src and src[0] in summary:
            s = summary[src[0]]
            row["sessions"] = s["n"]
            if src[1] == "snr_db":
                row["measured"] = s["snr_db"]
            elif src[1].endswith("_mean"):  # a bias: the mean and its interval
                sp = s[src[1].removesuffix("_mean")]
                row["measured"], row["measured_ci95"] = sp.mean, sp.mean_ci95()
            else:
                sp = s[src[1]]
                row["measured"], row["measured_ci95"] = sp.std, [sp.lo, sp.hi]
        rows.append(row)
    by = {r["key"]: r for r in rows}
    # analytic predictions from the injected error statistics
    th = geom[1]
    for k in ("snr.crlb_2min", "table.snr", "table.snr_wide", "table.clock",
              "timing.gnss_timestamp", "od.angle_scenario"):
        by[k]["predicted"] = by[k]["recomputed"]
    by["table.od"]["predicted"] = od_equivalent_delay_s(od, th)
    for m in (10, 100):
        by[f"od.ordinary_{m}m"]["predicted"] = od_equivalent_delay_s(float(m), th)
    _od_predicted_for_the_draws(by, summary)
    by["budget.noiseless_floor"]["predicted"] = 0.0
    for k in PROPAGATION_TERMS:
        r = by[f"table.{k}"]
        r["predicted"] = r["recomputed"]
        pred = (summary or {}).get(k, {}).get(f"predicted_{k}")
        if pred is not None:
            r["predicted"] = pred.mean
            r["note"] += (f"; predicted: the {pred.n} sessions' own truth at their epoch; "
                          "measured: their mean angle error, noiseless")
    # the all-on rows: the modelled terms only (the emulator has no dispersive, Earth
    # orientation or plasma error), the OD term the draws' where the sessions carry it
    od_all = summary.get("all", {}).get("od_linear") if summary else None
    modelled = {"snr": rec["table.snr"][0], "clock": rec["table.clock"][0],
                "od": od_equivalent_delay_s(od, th) if od_all is None else od_all.std}
    by["table.rss"]["predicted"] = math.sqrt(sum(v * v for v in modelled.values()))
    by["table.angle"]["predicted"] = angle_from_terms_rad(modelled, *geom)
    if summary is not None and all(s in summary for s in ("snr", "clock", "od")):
        parts = [summary[s]["theta_as_delay"] for s in ("snr", "clock", "od")]
        r = by["budget.rss_of_parts"]
        r["measured"] = math.sqrt(sum(p.std**2 for p in parts))
        r["measured_ci95"] = [math.sqrt(sum(p.lo**2 for p in parts)),
                              math.sqrt(sum(p.hi**2 for p in parts))]
        r["sessions"] = sum(p.n for p in parts)
        r["note"] = "to set beside the all-on measurement (table.rss)"
        r["predicted"] = by["table.rss"]["measured"]
    for r in rows:
        if r["predicted"] is not None and r["measured_ci95"] is not None:
            lo, hi = r["measured_ci95"]
            bias = MEASURED.get(r["key"], ("", ""))[1].endswith("_mean")
            slack = BIAS_REL_TOL * abs(r["predicted"]) if bias else 0.0
            ok = lo - slack <= r["predicted"] <= hi + slack
            r["check"] = "consistent" if ok else "outside 95 %"
    for d in doppler or []:
        r = by[f"doppler.dphi_{d['theta_deg']}"]
        r["measured"], r["sessions"] = d.get("dphi_measured_rad"), 1
    return rows


#: OD rows -> (source, linear statistic of summarise): predicted from the sessions' draws
OD_ROWS = {"table.od": ("od", "od_linear"), "od.angle_scenario": ("od", "od_linear_theta"),
           "od.ordinary_10m": ("od_10m", "od_linear"),
           "od.ordinary_100m": ("od_100m", "od_linear")}


def _od_predicted_for_the_draws(by: dict, summary: dict | None) -> None:
    """The OD rows' ``predicted``: the spread that the sessions' own drawn orbit errors give
    through the linearised geometry (:func:`.montecarlo.od_linear_delay_s`), where the
    summary has it; the population value (kept in ``predicted`` otherwise) goes to the note
    with the chi-square probability of the draws' spread.

    The OD error of a session is a deterministic linear function of its drawn offsets, so
    the chain can be checked against the draws themselves (it agrees to ~1e-4 of the
    term).  Against the population value ``|cos theta| sqrt(2/3) od / c`` the check would
    test the 30 draws instead: their spread scatters by ~13 % (1 sigma) about it, and the
    default run's 10 m draws (seed 0) are 1.32x theirs, 17.9 ns against 13.5 ns
    (chi-square P = 0.0075 on 29 degrees of freedom).
    """
    if summary is None:
        return
    from scipy.stats import chi2

    for key, (src, stat) in OD_ROWS.items():
        s = summary.get(src)
        if s is None or stat not in s:
            continue
        r, lin = by[key], s[stat]
        pop = r["predicted"]
        r["predicted"] = lin.std
        if pop and lin.n > 1:
            q = (lin.n - 1) * (lin.std / pop) ** 2
            p = float(min(chi2.sf(q, lin.n - 1), chi2.cdf(q, lin.n - 1)))
            r["note"] = (f"{r['note']}; predicted: the {lin.n} sessions' drawn orbit errors "
                         f"through the linearised geometry, {lin.std / pop:.3f} x the "
                         f"population value {_fmt(pop)} (chi-square tail P = {p:.3g})")


def _fmt(v) -> str:
    """``-`` for None or NaN, a list in brackets, else 4 significant digits."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"{v:.4g}"


def markdown(rows: list[dict]) -> str:
    """The rows as a Markdown table (``budget.md``).

    Parameters
    ----------
    rows : list of dict
        :func:`rows_for` output.

    Returns
    -------
    str
        Header and one line per row, without a final newline; the flag column joins
        ``DIFFERS`` and a ``check`` other than ``consistent``.
    """
    out = ["| term | unit | paper | recomputed | measured | 95 % | predicted | flag | note |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        flag = " ".join(x for x in (r["flag"], r["check"] if r["check"] != "consistent"
                                    else "") if x)
        out.append(f"| {r['term']} | {r['unit']} | {_fmt(r['paper'])} | "
                   f"{_fmt(r['recomputed'])} | {_fmt(r['measured'])} | "
                   f"{_fmt(r['measured_ci95'])} | {_fmt(r['predicted'])} | {flag} | "
                   f"{r['note']} |")
    return "\n".join(out)


def _csv(rows: list[dict]) -> str:
    """The rows as CSV, columns :data:`FIELDS` (the interval as ``lo;hi``)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(FIELDS)
    for r in rows:
        ci = r["measured_ci95"] or [None, None]
        w.writerow([r[k] if k != "measured_ci95" else f"{_fmt(ci[0])};{_fmt(ci[1])}"
                    for k in FIELDS])
    return buf.getvalue()


def _plot(rows: list[dict], path: Path, force: bool) -> Path:
    """Paper, recomputed and measured delays of the rows in seconds, log scale (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sel = [r for r in rows if r["unit"] == "s" and any(
        isinstance(r[c], float) and r[c] > 0 for c in ("paper", "recomputed", "measured"))]
    fig, ax = plt.subplots(figsize=(10, 0.42 * len(sel) + 1.5))
    y = np.arange(len(sel))
    for i, (col, mark) in enumerate((("paper", "s"), ("recomputed", "D"), ("measured", "o"))):
        v = [r[col] if isinstance(r[col], float) and r[col] > 0 else np.nan for r in sel]
        ax.scatter(v, y + (i - 1) * 0.2, marker=mark, label=col, zorder=3)
    for j, r in enumerate(sel):
        if r["measured_ci95"]:
            ax.plot(r["measured_ci95"], [j + 0.2] * 2, color="C2", lw=2)
    ax.set_yticks(y, [r["term"][:60] for r in sel], fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("delay (s)")
    ax.invert_yaxis()
    ax.grid(True, axis="x", which="both", alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title("RINGS error budget: paper, recomputed from its inputs, measured")
    return save_png(fig, path, force)


def write(out_dir: Path, rows: list[dict], results: list[dict], meta: dict,
          force: bool = False) -> list[Path]:
    """Write :data:`OUTPUTS` into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Output folder (created if missing).
    rows : list of dict
        :func:`rows_for` output.
    results : list of dict
        The sessions (:func:`.montecarlo.run_one` outputs), stored per source in
        ``budget.h5`` under ``sessions/<source>/<field>``.
    meta : dict
        Run metadata (JSON and HDF5 attributes).
    force : bool, optional
        Overwrite existing outputs.

    Returns
    -------
    list of pathlib.Path
        The five files, in :data:`OUTPUTS` order.

    Raises
    ------
    OutputExistsError
        Any of the outputs exists and ``force`` is false (checked before anything is
        written).
    """
    out_dir = Path(out_dir)
    paths = [out_dir / n for n in OUTPUTS]
    refuse_existing(paths, force)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {"meta": meta, "rows": rows}
    write_text_atomic(paths[0], jsontext.dumps(doc, default=float), force=force)
    write_text_atomic(paths[1], _csv(rows), force=force)
    with atomic_path(paths[2], force) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["rings_version"] = __version__
        f.attrs["meta_json"] = json.dumps(meta, default=float)
        f.attrs["rows_json"] = json.dumps(rows, default=float)
        for s in mc.SOURCES:
            r = [x for x in results if x["source"] == s]
            if not r:
                continue
            g = f.create_group(f"sessions/{s}")
            for k in r[0]:
                if k != "source":
                    g[k] = np.array([x[k] for x in r])
    _plot(rows, paths[3], force)
    write_text_atomic(paths[4], markdown(rows) + "\n", force=force)
    return paths


def run(scn: Scenario, sessions: int, seed: int = 0, scheduler: str | None = None,
        workers: int = 2, sources=mc.SOURCES, progress=None, doppler: bool = True) -> dict:
    """Monte Carlo on Dask (or serially with ``workers = 0``) and the rows.

    Parameters
    ----------
    scn : Scenario
        The scenario.
    sessions : int
        Sessions per source.
    seed : int, optional
        The study's seed (:func:`.montecarlo.session_seed`).
    scheduler : str, optional
        Address of a running Dask scheduler; None: a local cluster.
    workers : int, optional
        Local worker processes; 0 runs serially.
    sources : sequence of str, optional
        Which sources to run.
    progress : callable, optional
        Called with 1 after each session.
    doppler : bool, optional
        Also measure the Doppler rows (:func:`rings_payload.studies.paper.doppler_table`).

    Returns
    -------
    dict
        ``rows`` (:func:`rows_for`), ``results`` (per session), ``summary``
        (:func:`.montecarlo.summarise`) and ``meta``.

    Raises
    ------
    SchedulerError
        ``scheduler`` cannot be reached.
    """
    from rings_payload.studies.paper import doppler_table
    from rings_payload.util.parallel import map_tasks

    tasks = mc.tasks(scn, sessions, seed, sources)
    results = map_tasks(mc.run_one, tasks, scheduler=scheduler, workers=workers,
                        progress=progress)
    summary = mc.summarise(results)
    dop = doppler_table(measure=True) if doppler else None
    rows = rows_for(scn, summary, dop)
    meta = {"scenario": scn.source, "seed": seed, "sessions_per_source": sessions,
            "sources": list(sources), "receiver": scn.receiver.model,
            "scheduler": scheduler or (f"LocalCluster({workers})" if workers > 0 else "serial"),
            "rings_version": __version__}
    return {"rows": rows, "results": results, "summary": summary, "meta": meta}
