"""The tone correlator's picture, ``result.png``: where the group delay comes from.

Four panels, each with its one-line meaning under the title:

(a) per tone the differential phase ``D_k(u) = phi_1,k(t1 + u) - phi_2,k(t2 + u)`` of every
    segment (after counter-rotation by the a-priori model and the clock estimate) with the
    line the product fitted, whose value at ``u = 0`` is the reported ``D_k``; the tones
    share the clock's wander ``2 pi f dx(t)``;
(b) the tone-to-tone differential phase ``dd_k(u)`` (each station's tone ``k`` relative to
    its reference tone, then differenced), in which the wander cancels, drawn as the group
    delay it gives, ``-dd_k / (2 pi (f_k - f_ref) g)`` less the a-priori delay (ns), with
    the reported group delay and its ±1 sigma band;
(c) the clock correction ``x_hat(t)`` of each station (ns) over its fit window, with the
    1PPS comparisons it was fitted to and the session shaded;
(d) the ambiguity ladder: from the a-priori delay through each stage, each estimate's sigma
    against the half ambiguity spacing the next stage must clear, the margin, and each
    stage's delay.

The series functions (:func:`differential_phase_series`, :func:`tone_difference_series`,
:func:`group_delay_series`, :func:`ladder_rows`) compute what is drawn from the
:class:`~rings_payload.correlator.result.CorrelationResult` alone; their fitted lines are
the product's (their intercepts are ``diff_phase_rad``, the ladder's unwrapped phases and
its stage delays).

Size: the four panels' drawing (about 180 lines) sits beside the series it draws, so a
reader checks each curve against its definition in one file.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rings_payload.correlator.ambiguity import SAFE_SIGMAS
from rings_payload.correlator.clockfit import pps_comparisons
from rings_payload.correlator.result import wrap
from rings_payload.correlator.tonephase import TonePhase, line_fit, relative_segments
from rings_payload.util.plots import save_png

NS = 1e9  # ns per s


@dataclass
class Series:
    """A per-segment series against time from the epoch, and the line fitted to it.

    Attributes
    ----------
    u_s : ndarray
        Time from the epoch, s (station 1's ``t1_s`` for a differential series; station 2's
        points are at ``t2_s + u_s``).
    y : ndarray
        The values (unit as the function returning it says).
    intercept : float
        The fitted line's value at ``u_s = 0``.
    slope : float
        Its slope, per s.
    curvature : float
        The fit's quadratic coefficient, per s^2 (0 for a line: ``phase_fit``).
    """

    u_s: np.ndarray
    y: np.ndarray
    intercept: float
    slope: float
    curvature: float = 0.0

    def line(self, u_s):
        """The fit at ``u_s``: ``intercept + slope u_s + curvature u_s^2``."""
        u = np.asarray(u_s, dtype=float)
        return self.intercept + self.slope * u + self.curvature * u * u


def station_phase_series(p: TonePhase) -> Series:
    """One station's residual phase of one tone per segment, unwrapped, with its fit.

    Parameters
    ----------
    p : TonePhase
        The estimate.

    Returns
    -------
    Series
        ``u_s = seg_t_s - t_ev_s``; ``y = phase_rad + rate_rad_per_s u_s +
        curvature_rad_per_s2 u_s^2 + seg_resid_rad`` (rad): the counter-rotated segment phase,
        continuous over the session; the fit is the estimator's, intercept ``phase_rad``,
        slope ``rate_rad_per_s`` and curvature (0 for a line).
    """
    u = p.seg_t_s - p.t_ev_s
    a2 = p.curvature_rad_per_s2
    return Series(u, p.phase_rad + p.rate_rad_per_s * u + a2 * u * u + p.seg_resid_rad,
                  p.phase_rad, p.rate_rad_per_s, a2)


def _difference(a: Series, b: Series):
    """``a.y - b.y`` at ``a``'s points, ``b`` taken from its nearest segment (within 0.6 of
    its median spacing, so not across a gap) moved to ``a``'s time by ``b``'s fitted
    slope: each point's noise is one segment's of each series, independent of the next."""
    d = np.diff(b.u_s)
    near = 0.6 * (np.median(d) if d.size else np.inf)
    hi = np.searchsorted(b.u_s, a.u_s)  # b.u_s[hi - 1] < a.u_s <= b.u_s[hi]
    lo, hi = np.clip(hi - 1, 0, b.u_s.size - 1), np.clip(hi, 0, b.u_s.size - 1)
    i = np.where(np.abs(a.u_s - b.u_s[lo]) <= np.abs(b.u_s[hi] - a.u_s), lo, hi)
    du = a.u_s - b.u_s[i]
    ok = np.abs(du) <= near
    return a.u_s[ok], a.y[ok] - (b.y[i[ok]] + b.slope * du[ok])


def _unwrap_to(intercept: float, target: float) -> float:
    """The multiple of 2 pi that brings ``intercept`` to ``target``."""
    return 2 * np.pi * round((target - intercept) / (2 * np.pi))


def differential_phase_series(result, k: int) -> Series:
    """Tone ``k``'s differential phase (station 1 minus station 2) per segment.

    Parameters
    ----------
    result : CorrelationResult
        The correlation.
    k : int
        Tone index.

    Returns
    -------
    Series
        rad, at station 1's segment times ``u_s`` (station 2's nearest segment moved to
        ``t2_s + u_s`` by its fitted rate); the line is the difference of the two
        stations' fits: slope ``rate_1 - rate_2``, intercept ``result.diff_phase_rad[k]``,
        the series moved by the same multiple of 2 pi.
    """
    s1 = station_phase_series(result.phases[(0, k)])
    s2 = station_phase_series(result.phases[(1, k)])
    u, d = _difference(s1, s2)
    c = s1.intercept - s2.intercept
    shift = _unwrap_to(c, float(result.diff_phase_rad[k]))
    return Series(u, d + shift, c + shift, s1.slope - s2.slope, s1.curvature - s2.curvature)


def _relative(tk: TonePhase, tr: TonePhase):
    """One station's tone ``k`` relative to tone ``r`` per common segment, as
    :func:`~rings_payload.correlator.tonephase.relative_phase` forms it, with its fit."""
    tt, ph, w = relative_segments(tk, tr)
    a0, a1, _, _ = line_fit(tt, ph, w)
    return Series(tt, ph, a0, a1)


def tone_difference_series(result, k: int) -> Series:
    """Tone ``k``'s differential phase relative to the reference tone per segment.

    Parameters
    ----------
    result : CorrelationResult
        The correlation.
    k : int
        Tone index, not 0 (the reference).

    Returns
    -------
    Series
        rad: ``dd_k(u) = rel_1,k(u) - rel_2,k(u)``, each station's phase of tone ``k``
        relative to tone 0 (segments both tones hold), station 2's nearest segment moved
        to station 1's ``u_s`` by its fitted slope; the line is the difference of the
        stations' relative-phase fits, its intercept ``wrap(wrap(a_1) - wrap(a_2)) + 2 pi
        cycles[k]``: the unwrapped phase the ladder resolved.
    """
    r1 = _relative(result.phases[(0, k)], result.phases[(0, 0)])
    r2 = _relative(result.phases[(1, k)], result.phases[(1, 0)])
    u, d = _difference(r1, r2)
    c = r1.intercept - r2.intercept
    dd = float(wrap(float(wrap(r1.intercept)) - float(wrap(r2.intercept))))
    shift = _unwrap_to(c, dd + 2 * np.pi * float(result.solution.cycles[k]))
    return Series(u, d + shift, c + shift, r1.slope - r2.slope)


def group_delay_series(result, k: int) -> Series:
    """Tone ``k``'s tone-to-tone differential phase as a delay, less the a-priori delay.

    Parameters
    ----------
    result : CorrelationResult
        The correlation.
    k : int
        Tone index, not 0.

    Returns
    -------
    Series
        s: :func:`tone_difference_series` times ``-1 / (2 pi (f_k - f_0) g)``; its
        intercept is the ladder stage's ``delay_s - apriori_delay_s`` of that tone (with
        two tones, the group delay's).
    """
    s = tone_difference_series(result, k)
    f = result.rs.freqs_hz
    scale = -1.0 / (2 * np.pi * (f[k] - f[0]) * result.g)
    return Series(s.u_s, s.y * scale, s.intercept * scale, s.slope * scale,
                  s.curvature * scale)


@dataclass
class LadderRow:
    """One rung of the ladder as panel (d) draws it (:func:`ladder_rows`).

    Attributes
    ----------
    label : str
        ``"a priori"``, the stage's spacing (``"100 kHz"``) or ``"all tones"``.
    delay_s : float
        The estimate less the a-priori delay, s.
    sigma_s : float
        Its 1-sigma, s.
    half_ambiguity_s : float or None
        Half the stage's ambiguity spacing, s (None for the a priori and the final fit).
    margin_sigmas : float or None
        ``half_ambiguity_s`` over the previous row's ``sigma_s`` (the stage's margin).
    safe : bool
        The margin is at least ``SAFE_SIGMAS`` (True where there is no stage).
    """

    label: str
    delay_s: float
    sigma_s: float
    half_ambiguity_s: float | None = None
    margin_sigmas: float | None = None
    safe: bool = True


def ladder_rows(result) -> list[LadderRow]:
    """The a priori, each ladder stage, and (with more than one stage) the final fit.

    Parameters
    ----------
    result : CorrelationResult
        The correlation.

    Returns
    -------
    list of LadderRow
        In the ladder's order; the stages' numbers are the solution's ``stages``.
    """
    ap = result.apriori_delay_s
    rows = [LadderRow("a priori", 0.0, result.apriori_sigma_s)]
    for st in result.solution.stages:
        rows.append(LadderRow(_hz(st.spacing_hz), st.delay_s - ap, st.sigma_s,
                              0.5 * st.ambiguity_s, st.margin_sigmas, bool(st.safe)))
    if len(result.solution.stages) > 1:
        s = result.solution
        rows.append(LadderRow("all tones", s.delay_s - ap, s.sigma_s))
    return rows


def _hz(f: float) -> str:
    """``f`` with its SI prefix (``100 kHz``, ``32.0001 GHz``)."""
    for div, unit in ((1e9, "GHz"), (1e6, "MHz"), (1e3, "kHz")):
        if abs(f) >= div:
            return f"{f / div:.10g} {unit}"
    return f"{f:.10g} Hz"


def _bins(u, y, n_max: int = 24):
    """Means of ``y`` over up to ``n_max`` equal runs of points, with their standard errors."""
    n = max(1, min(n_max, u.size // 10))
    parts = [(a, b) for a, b in zip(np.array_split(u, n), np.array_split(y, n), strict=True)
             if a.size > 1]
    uc = np.array([a.mean() for a, _ in parts])
    m = np.array([b.mean() for _, b in parts])
    e = np.array([b.std(ddof=1) / math.sqrt(b.size) for _, b in parts])
    return uc, m, e


def _caption(ax, title: str, caption: str):
    """The panel's bold title, and under it its meaning in small type (wrapped)."""
    lines = textwrap.wrap(caption, 92)
    ax.set_title(title + "\n" * len(lines), fontsize=10.5, fontweight="bold", loc="left")
    ax.text(0.0, 1.012, "\n".join(lines), transform=ax.transAxes, fontsize=8.3,
            va="bottom", color="0.25")


def _panel_phase(ax, result):
    """(a): per tone the differential phase of every segment and the product's line."""
    ids = result.rs.station_ids
    for k, name in enumerate(result.rs.tone_names):
        s = differential_phase_series(result, k)
        col = f"C{k}"
        ax.plot(s.u_s, s.y, ".", ms=4.5 if k == 0 else 1.5, color=col, alpha=0.6 if k else 0.5)
        ax.plot(s.u_s, s.line(s.u_s), "--", lw=1.3, color=col, gid=f"diff-phase-fit-{k}",
                label=f"{name}: D = {result.diff_phase_rad[k]:+.4f} ± "
                      f"{result.diff_sigma_rad[k]:.4f} rad, slope {s.slope:+.3f} rad/s, "
                      f"rms about it {np.std(s.y - s.line(s.u_s)):.2g} rad")
        ax.plot([0.0], [s.intercept], "o", color=col, mec="k", ms=5, zorder=5)
    ax.axvline(0.0, color="0.5", lw=0.7)
    ax.set_xlabel("time from the epoch t₁ [s]")
    ax.set_ylabel("differential phase D [rad]")
    ax.legend(fontsize=7.5, loc="best")
    _caption(ax, f"(a) Differential phase per tone, {ids[0]} − {ids[1]}",
             "dots: 0.1 s segments after counter-rotation; dashed: the fit, D at the epoch "
             "(●). The wander is the clocks', common to all tones.")


def _panel_delay(ax, result):
    """(b): the widest spacing's tone-to-tone phase as a delay, the group delay and its band."""
    nt = len(result.rs.tone_names)
    if nt < 2:
        ax.text(0.5, 0.5, "one tone: no tone-to-tone difference,\nso no group delay "
                "(it needs 2 tones or more)", ha="center", va="center",
                transform=ax.transAxes, fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
        _caption(ax, "(b) Group delay from the tone-to-tone phase", "")
        return
    s = result.solution
    ap = result.apriori_delay_s
    f = result.rs.freqs_hz
    wide = max(range(1, nt), key=lambda k: abs(f[k] - f[0]))
    g = group_delay_series(result, wide)
    col = f"C{wide}"
    uc, m, e = _bins(g.u_s, g.y * NS)
    ax.plot(g.u_s, g.y * NS, ".", ms=1.2, color=col, alpha=0.18)
    ax.errorbar(uc, m, e, fmt="o", ms=3.5, color=col, capsize=2, lw=1,
                label=f"{result.rs.tone_names[wide]} − {result.rs.tone_names[0]} "
                      f"({_hz(abs(f[wide] - f[0]))}): {uc.size} bins ± s.e.")
    lims = ([np.min(m - 2.5 * e), np.max(m + 2.5 * e)] if m.size
            else [np.min(g.y * NS, initial=0.0), np.max(g.y * NS, initial=0.0)])
    uu = np.array([min(ax.get_xlim()[0], 0.0), ax.get_xlim()[1]])
    y0 = (s.delay_s - ap) * NS
    line = y0 + g.slope * NS * uu
    ax.fill_between(uu, line - s.sigma_s * NS, line + s.sigma_s * NS, color="k", alpha=0.15,
                    lw=0, label=f"±1σ = ±{s.sigma_s * NS:.3g} ns")
    ax.plot(uu, line, "k-", lw=1.2, gid="group-delay",
            label=f"group delay τ − τ_ap = {y0:+.3f} ns")
    ax.errorbar([0.0], [y0], [s.sigma_s * NS], fmt="o", color="k", capsize=3, zorder=5)
    span = lims[1] - lims[0]
    ax.set_ylim(min(lims[0], y0 - s.sigma_s * NS) - 0.1 * span,
                max(lims[1], y0 + s.sigma_s * NS) + 0.1 * span)
    ax.set_xlim(uu)
    ax.set_xlabel("time from the epoch t₁ [s]")
    ax.set_ylabel("delay − a priori [ns]")
    scale = -2 * np.pi * (f[wide] - f[0]) * result.g / NS  # rad per ns
    sec = ax.secondary_yaxis("right", functions=(lambda y: y * scale, lambda p: p / scale))
    sec.set_ylabel(f"{result.rs.tone_names[wide]} − {result.rs.tone_names[0]} "
                   "differential phase [rad]", fontsize=8)
    ax.legend(fontsize=7.5, loc="best")
    others = " (the widest spacing; the narrower: (d))" if nt > 2 else ""
    _caption(ax, "(b) Group delay from the tone-to-tone differential phase",
             "tone relative to the reference tone at each station, then differenced: the "
             f"clocks' wander cancels. Dots: segments{others}.")


def _panel_clock(ax, result):
    """(c): each station's x_hat over its fit window, its comparisons, the session."""
    ids = result.rs.station_ids
    t_seg = np.concatenate([result.phases[(j, 0)].seg_t_s for j in range(2)])
    ax.axvspan(t_seg.min(), t_seg.max(), color="gold", alpha=0.25, lw=0, label="session")
    for j, (sid, c, w) in enumerate(zip(ids, result.clocks, result.clock_windows_s,
                                        strict=True)):
        col = f"C{j}"
        t_ep = result.t1_s if j == 0 else result.t2_s
        t, z = (np.asarray(a, dtype=float) for a in pps_comparisons(result.rs.recs[(j, 0)]))
        inside = np.abs(t - c.t_c_s) <= 0.5 * w
        if inside.any():
            ax.plot(t[inside], z[inside] * NS, ".", ms=2, color=col, alpha=0.35)
            lo, hi = c.t_c_s - 0.5 * w, c.t_c_s + 0.5 * w
        else:
            lo, hi = t_seg.min(), t_seg.max()
        tg = np.linspace(lo, hi, 400)
        what = (f"{c.n_used} comparisons over {w:.0f} s" if c.n_used
                else "no 1PPS comparisons: a perfect clock assumed")
        ax.plot(tg, c(tg) * NS, "-", lw=1.8, color=col, gid=f"clock-{j}",
                label=f"{sid}: x̂(t{j + 1}) = {float(c(t_ep)) * NS:+.3f} ns, {what}")
        ax.plot([t_ep], [float(c(t_ep)) * NS], "o", color=col, mec="k", ms=5, zorder=5)
        if c.jump_kind:
            ax.axvline(c.jump_t_s, color=col, ls=":", lw=1, label=f"{sid}: {c.jump_kind} jump")
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.45 * (hi - lo))  # room for the legend above the comparisons
    ax.set_xlabel("true time from the recording epoch [s]")
    ax.set_ylabel("clock error x̂ = reading − true [ns]")
    ax.legend(fontsize=7.5, loc="upper left")
    _caption(ax, "(c) Clock correction applied per station",
             "dots: 1PPS comparisons; line: the fitted x̂ removed before counter-rotation. "
             f"Residual left in the delay ≈ {result.clock_sigma_s * NS:.2g} ns (predicted).")


def _panel_ladder(ax, result):
    """(d): the rungs' sigmas, each stage's half ambiguity and 5 sigma before it, margins."""
    rows = ladder_rows(result)
    x = np.arange(len(rows))
    sig = np.array([r.sigma_s for r in rows]) * NS
    ax.semilogy(x, sig, "o-", color="k", ms=6, gid="ladder-sigma",
                label="1σ of each estimate")
    for i, r in enumerate(rows):
        ax.annotate(f"{r.delay_s * NS:+.3f} ns\n± {r.sigma_s * NS:.3g} ns",
                    (i, r.sigma_s * NS), xytext=(0, -9), textcoords="offset points",
                    fontsize=7.5, ha="center", va="top")
        if r.half_ambiguity_s is None:
            continue
        half, prev5 = r.half_ambiguity_s * NS, SAFE_SIGMAS * rows[i - 1].sigma_s * NS
        col = "tab:green" if r.safe else "tab:red"
        ax.plot([i], [half], "v", color="tab:blue", ms=8,
                label="half ambiguity spacing 1/(2Δf)" if i == 1 else None)
        ax.plot([i - 0.15, i + 0.15], [prev5] * 2, "-", color=col, lw=2.5,
                label=f"{SAFE_SIGMAS:g}σ of the previous estimate" if i == 1 else None)
        ax.plot([i, i], [prev5, half], ":", color=col, lw=1.2)
        ax.annotate(f"margin {r.margin_sigmas:.3g}σ\n{'safe' if r.safe else 'AT RISK'}",
                    (i, math.sqrt(half * rows[i - 1].sigma_s * NS)), xytext=(-8, 0),
                    textcoords="offset points", ha="right", fontsize=7.5, color=col)
    ax.set_xticks(x, [r.label for r in rows])
    ax.set_xlim(-0.4, len(rows) - 0.1)
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo / 8, hi * 12)  # room for the labels below, the legend above
    ax.set_xlabel("ladder stage (tone spacing from the reference)")
    ax.set_ylabel("delay uncertainty [ns]")
    ax.grid(alpha=0.3, which="major")
    ax.legend(fontsize=7.5, loc="upper left", ncol=3)
    _caption(ax, "(d) Ambiguity ladder",
             "a stage picks the integer cycle right when half its ambiguity spacing 1/Δf "
             "clears 5σ of the estimate before it (the margin); under each 1σ: its τ − τ_ap.")


def observables_figure(result):
    """The figure of :func:`plot_observables`, not yet saved.

    Parameters
    ----------
    result : CorrelationResult
        The correlation.

    Returns
    -------
    matplotlib.figure.Figure
        2 x 2 panels (module docstring); the product's lines carry ``gid``s
        (``diff-phase-fit-<k>``, ``group-delay``, ``clock-<j>``, ``ladder-sigma``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(13.5, 9.0))
    _panel_phase(ax[0, 0], result)
    _panel_delay(ax[0, 1], result)
    _panel_clock(ax[1, 0], result)
    _panel_ladder(ax[1, 1], result)
    s = result.solution
    ids = result.rs.station_ids
    sess = result.rs.recs[(0, 0)].glob.get("rings:session", "")
    fig.suptitle(f"{sess}: {ids[0]} − {ids[1]}, group delay τ = {s.delay_s:.12f} s "
                 f"± {s.sigma_s * NS:.3g} ns (with the clock term "
                 f"{result.clock_sigma_s * NS:.2g} ns: ± "
                 f"{math.hypot(s.sigma_s, result.clock_sigma_s) * NS:.3g} ns), "
                 f"θ = {math.degrees(result.theta_rad):.9f}° "
                 f"± {math.degrees(result.theta_sigma_rad):.2g}°", fontsize=11)
    return fig


def plot_observables(path: Path, result, force: bool = False) -> Path:
    """Write ``result.png``: the differential phases, the group delay, clocks and ladder.

    Parameters
    ----------
    path : Path
        The PNG to write.
    result : CorrelationResult
        The correlation.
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
    """
    return save_png(observables_figure(result), path, force)
