"""``rings trade``'s run and files: the model's grid, requirement sets and cheapest changes,
the Monte Carlo checks (:mod:`.trade`), and ``trade.json``, ``trade.h5``, ``trade.md``,
``trade_contour.png`` and ``trade_terms.png``, staged and moved in together
(:func:`rings_payload.util.outdir.staged_folder`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from rings_payload import __version__
from rings_payload.scenario import Scenario
from rings_payload.studies import trade as tr
from rings_payload.util import jsontext

OUTPUTS = ("trade.json", "trade.h5", "trade.md", "trade_contour.png", "trade_terms.png")
#: the term names as the figures and tables print them
LABELS = {"snr": "SNR (tone plan)", "clock": "clock after GNSS", "od": "orbit determination",
          "relativity": "relativity (truth - consensus)", "plasma": "solar plasma",
          "ionosphere": "ionosphere + plasmasphere",
          "dispersive": "dispersive (printed)", "eop": "Earth orientation (printed)"}


def run(scn: Scenario, targets_nrad, mc_points: int = 4, mc_sessions: int = 40, seed: int = 0,
        scheduler: str | None = None, workers: int = 2, progress=None) -> dict:
    """The whole trade study of a scenario.

    Parameters
    ----------
    scn : Scenario
        The base design.
    targets_nrad : sequence of float
        The target accuracies.
    mc_points : int, optional
        Monte Carlo points (0: none; otherwise at least one per target).
    mc_sessions : int, optional
        Sessions per point.
    seed : int, optional
        The Monte Carlo's seed.
    scheduler : str, optional
        A Dask scheduler address.
    workers : int, optional
        Local Dask workers (0: serial).
    progress : callable, optional
        Called with 1 per finished session.

    Returns
    -------
    dict
        ``requirements``, ``cheapest``, ``grid``, ``mc_checks``, ``default`` (with
        ``budget_angle_nrad``, ``rings budget``'s recomputed ``table.angle``), ``contour``
        (``span_hz``, ``od_m``, ``angle_nrad``), ``meta``.
    """
    from rings_payload.budget import montecarlo as mc
    from rings_payload.budget.recompute import recompute
    from rings_payload.util.parallel import map_tasks

    targets = [float(t) for t in targets_nrad]
    model = tr.TradeModel(scn)
    entries = tr.grid(model)
    designs = tr.mc_designs(model, entries, targets, mc_points)
    tasks = tr.mc_tasks(model, designs, mc_sessions, seed)
    results = map_tasks(mc.run_one, tasks, scheduler=scheduler, workers=workers,
                        progress=progress) if tasks else []
    default = tr.default_point(model)
    default["budget_angle_nrad"] = recompute(scn, model.geometry(scn.duration_s))[
        "table.angle"][0] * 1e9
    return {
        "requirements": tr.requirements(model, targets),
        "cheapest": [tr.cheapest_change(model, t) for t in targets],
        "grid": entries, "mc_checks": tr.mc_checks(model, designs, results),
        "default": default,
        "contour": {"span_hz": list(tr.SPAN_HZ), "od_m": list(tr.OD_M),
                    "angle_nrad": tr.contour(model).tolist()},
        "meta": {"rings_version": __version__, "scenario": scn.source, "targets_nrad": targets,
                 "mc_points": len(designs), "mc_sessions": mc_sessions, "seed": seed,
                 "scheduler": scheduler or (f"local cluster, {workers} workers" if workers > 0
                                            else "serial"),
                 "baseline_m": model.geometry(scn.duration_s)[0],
                 "theta_deg": math.degrees(model.geometry(scn.duration_s)[1])},
    }


def _fmt_hz(v) -> str:
    """A frequency in kHz/MHz, ``-`` for None."""
    if v is None:
        return "-"
    return f"{v / 1e6:.3g} MHz" if v >= 1e6 else f"{v / 1e3:.3g} kHz"


def _fmt_change(ch: dict | None) -> str:
    """A cheapest change in words."""
    if ch is None:
        return "none of up to three changes on the grid"
    if not ch:
        return "already reached"
    words = {"spanned_bw_hz": lambda v: f"span {_fmt_hz(v)}",
             "duration_s": lambda v: f"{v:.0f} s sessions",
             "od_error_m": lambda v: f"OD {v * 100:.3g} cm",
             "gnss": lambda v: f"GNSS {v}", "clock": lambda v: f"clock {v}",
             "eirp_dbw": lambda v: f"EIRP {v:.1f} dBW"}
    return ", ".join(words[k](v) for k, v in ch.items())


def summary_rows(res: dict, clock: str | None = None) -> list[dict]:
    """The requirement sets the report tables show: the scenario's clock (or ``clock``)."""
    c = clock or res["default"]["design"]["clock"]
    return [r for r in res["requirements"] if r["clock"] == c]


def markdown(res: dict) -> str:
    """``trade.md``: the default point, the cheapest changes, the requirement sets of the
    scenario's clock, the best clock per target, the Monte Carlo checks."""
    d = res["default"]
    lines = [f"Default design: {d['angle_nrad']:.3f} nrad (budget's recomputed angle "
             f"{d['budget_angle_nrad']:.3f} nrad); terms (ns): "
             + ", ".join(f"{k} {v:.3g}" for k, v in d["terms"].items())
             + f"; dominant: {d['dominant']}.", "",
             "| target | cheapest change from the scenario's design | angle | dominant |",
             "|---|---|---|---|"]
    for c in res["cheapest"]:
        a = "-" if c["angle_nrad"] is None else f"{c['angle_nrad']:.3g} nrad"
        lines.append(f"| {c['target_nrad']:g} nrad | {_fmt_change(c['changes'])} | {a} | "
                     f"{c['dominant'] or '-'} |")
    lines += ["", f"Requirement sets, clock {d['design']['clock']} (EIRP and theta as the "
              "scenario's; OD max with a 100 MHz span, span min with 1 cm OD):", "",
              "| target | GNSS | duration | feasible | OD max | span min | span min at the "
              "scenario's OD | best | note |", "|---|---|---|---|---|---|---|---|---|"]
    for r in summary_rows(res):
        od = "-" if r["od_error_max_m"] is None else f"{r['od_error_max_m']:.3g} m"
        lines.append(f"| {r['target_nrad']:g} nrad | {r['gnss_class']} | {r['duration_s']:g} s "
                     f"| {'yes' if r['feasible'] else 'no'} | {od} | "
                     f"{_fmt_hz(r['spanned_bw_min_hz'])} | "
                     f"{_fmt_hz(r['spanned_bw_min_at_scenario_od_hz'])} | "
                     f"{r['best_nrad']:.3g} nrad | {r['note']} |")
    lines += ["", "Clock presets and GNSS classes that cannot reach each target (at the "
              "scenario's duration):", ""]
    dur = d["design"]["duration_s"]
    for t in res["meta"]["targets_nrad"]:
        bad = [f"{r['clock']}/{r['gnss_class']}" for r in res["requirements"]
               if r["target_nrad"] == t and r["duration_s"] == dur and not r["feasible"]]
        lines.append(f"- {t:g} nrad: " + (", ".join(bad) if bad else "all reach it"))
    if res["mc_checks"]:
        lines += ["", "Monte Carlo through the whole chain (fast receiver; the modelled terms "
                  "only: the emulator has no dispersive or Earth-orientation error, and the "
                  "propagation terms are biases, not spread):",
                  "", "| point | analytic | measured | 95 % | inside | sessions |",
                  "|---|---|---|---|---|---|"]
        for m in res["mc_checks"]:
            p = m["point"]
            lines.append(f"| span {_fmt_hz(p['spanned_bw_hz'])}, OD {p['od_error_m']:.3g} m, "
                         f"{p['duration_s']:g} s, {p['clock']}/{p['gnss']} | "
                         f"{m['analytic_nrad']:.3g} nrad | {m['measured_nrad']:.3g} nrad | "
                         f"[{m['ci95'][0]:.3g}, {m['ci95'][1]:.3g}] | "
                         f"{'yes' if m['inside'] else 'NO'} | {m['sessions']} |")
    return "\n".join(lines)


def contour_figure(res: dict):
    """Angle error over spanned bandwidth x OD error, the targets drawn (a figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = res["contour"]
    s = np.asarray(c["span_hz"]) / 1e6
    o = np.asarray(c["od_m"])
    z = np.asarray(c["angle_nrad"], dtype=float)
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    levels = np.geomspace(max(np.nanmin(z), 1e-3), np.nanmax(z), 14)
    cs = ax.contourf(s, o, z, levels=levels, norm=matplotlib.colors.LogNorm(), cmap="viridis")
    fig.colorbar(cs, ax=ax, label="angle error [nrad]", format="%.2g")
    tl = ax.contour(s, o, z, levels=sorted(res["meta"]["targets_nrad"]), colors="white",
                    linewidths=2)
    ax.clabel(tl, fmt=lambda v: f"{v:g} nrad", fontsize=9)
    d = res["default"]["design"]
    ax.plot(d["spanned_bw_hz"] / 1e6, d["od_error_m"], "r*", ms=14,
            label=f"scenario: {res['default']['angle_nrad']:.2f} nrad")
    for m in res["mc_checks"]:
        p = m["point"]
        if p["duration_s"] == d["duration_s"] and p["clock"] == d["clock"] \
                and p["gnss"] == d["gnss"] and p["eirp_dbw"] == d["eirp_dbw"]:
            ax.plot(p["spanned_bw_hz"] / 1e6, p["od_error_m"], "wo" if m["inside"] else "rx",
                    mec="k", ms=7)
    ax.plot([], [], "wo", mec="k", label="Monte Carlo point (95 % contains the model)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("spanned bandwidth of the tone plan [MHz]")
    ax.set_ylabel("OD error per satellite, 3-D rms [m]")
    ax.set_title(f"What RINGS needs: angle error, {d['clock']} clock, {d['gnss']} GNSS, "
                 f"{d['duration_s']:g} s", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    return fig


def terms_figure(res: dict):
    """Term-stack bars: per target, the scenario's design, its cheapest change and the
    requirement sets at their best (scenario's clock, each GNSS class); each bar's
    length is the angle, its segments each term's share of the variance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model_rows = []
    d = res["default"]
    model_rows.append(("scenario's design", d["terms"], d["angle_nrad"]))
    targets = res["meta"]["targets_nrad"]
    fig, axes = plt.subplots(len(targets), 1, figsize=(9, 1.0 + 2.2 * len(targets)),
                             squeeze=False)
    colours = {k: f"C{i}" for i, k in enumerate(LABELS)}
    for ax, t in zip(axes[:, 0], targets, strict=True):
        rows = list(model_rows)
        ch = next(c for c in res["cheapest"] if c["target_nrad"] == t)
        if ch.get("terms_ns"):
            rows.append((f"cheapest: {_fmt_change(ch['changes'])}", ch["terms_ns"],
                         ch["angle_nrad"]))
        for r in summary_rows(res):
            if r["target_nrad"] == t and r["duration_s"] == d["design"]["duration_s"] \
                    and r.get("best_terms_ns"):
                rows.append((f"best: {r['gnss_class']} GNSS, 100 MHz, 1 cm", r["best_terms_ns"],
                             r["best_nrad"]))
        for i, (_label, terms, angle) in enumerate(rows):
            tot = sum(v * v for v in terms.values())
            left = 0.0
            for k, v in terms.items():
                w = angle * v * v / tot if tot > 0 else 0.0
                ax.barh(i, w, left=left, color=colours[k], label=LABELS[k] if i == 0 else None)
                left += w
        ax.axvline(t, color="k", ls="--", lw=1.5)
        ax.text(t, -0.55, f" target {t:g} nrad", fontsize=8, va="bottom")
        ax.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("angle error [nrad] (segments: each term's share of the variance)")
        ax.set_title(f"Reaching {t:g} nrad: where the error comes from", fontsize=10)
    axes[0, 0].legend(fontsize=7, loc="lower right", ncol=2)
    return fig


def write(out_dir: Path, res: dict, force: bool = False) -> list[Path]:
    """Write :data:`OUTPUTS` into ``out_dir`` together (nothing is replaced without
    ``force``; a run that fails leaves the folder as it was).

    Parameters
    ----------
    out_dir : path-like
        The output folder.
    res : dict
        :func:`run` output.
    force : bool, optional
        Replace earlier outputs.

    Returns
    -------
    list of pathlib.Path
        The final paths, in :data:`OUTPUTS` order.
    """
    import h5py
    import matplotlib.pyplot as plt

    from rings_payload.util.outdir import staged_folder

    out_dir = Path(out_dir)
    finals = [out_dir / n for n in OUTPUTS]
    doc = {k: v for k, v in res.items() if k != "contour"}
    with staged_folder(out_dir, finals, force) as stage:
        (stage / "trade.json").write_text(jsontext.dumps(doc, default=float), encoding="utf-8")
        with h5py.File(stage / "trade.h5", "w") as f:
            f.attrs["meta_json"] = json.dumps(res["meta"], default=float)
            f.attrs["default_json"] = json.dumps(res["default"], default=float)
            f.attrs["requirements_json"] = json.dumps(res["requirements"], default=float)
            f.attrs["mc_checks_json"] = json.dumps(res["mc_checks"], default=float)
            g = f.create_group("contour")
            g["span_hz"] = np.asarray(res["contour"]["span_hz"])
            g["od_m"] = np.asarray(res["contour"]["od_m"])
            g["angle_nrad"] = np.asarray(res["contour"]["angle_nrad"], dtype=float)
            g["angle_nrad"].attrs["axes"] = "od_m, span_hz"
        (stage / "trade.md").write_text(markdown(res) + "\n", encoding="utf-8")
        for name, fig in (("trade_contour.png", contour_figure(res)),
                          ("trade_terms.png", terms_figure(res))):
            fig.tight_layout()
            fig.savefig(stage / name, format="png", dpi=110)
            plt.close(fig)
    return finals
