"""``result.png``: the series it draws are the product's numbers, and the figure draws them."""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import pytest
from conftest import short

from rings_payload.correlator import figure
from rings_payload.correlator.ambiguity import DelaySolution
from rings_payload.correlator.figure import plot_observables
from rings_payload.correlator.pipeline import correlate
from rings_payload.correlator.result import wrap
from rings_payload.correlator.tonephase import relative_phase
from rings_payload.emulator.session import generate
from rings_payload.errors import OutputExistsError


@pytest.fixture(scope="module")
def res(default_run):
    return correlate([default_run["collection"]])


@pytest.fixture(scope="module")
def res_clean(noiseless_run):
    return correlate([noiseless_run["collection"]])


@pytest.fixture(scope="module")
def res_wide(tmp_path_factory):
    """Four tones (carrier, 100 kHz, 1 MHz, 10 MHz): a ladder of three stages."""
    tones = [{"name": n, "freq_hz": 32e9 + d, "power_fraction": 1.0}
             for n, d in (("c", 0.0), ("t100k", 1e5), ("t1m", 1e6), ("t10m", 1e7))]
    run = generate(short(tones=tones, link={"snr_override_db": 4.5},
                         receiver={"model": "fast"}), tmp_path_factory.mktemp("wide"))
    return correlate([run["collection"]])


def test_station_series_is_the_estimators_line(res):
    """The segment phases drawn, refitted with the estimator's weights, give back its
    phase and rate (the residuals are the fit's, so the refit is exact)."""
    for p in res.phases.values():
        s = figure.station_phase_series(p)
        w = p.counts
        a1, a0 = np.polyfit(s.u_s, s.y, 1, w=np.sqrt(w))
        assert a0 == pytest.approx(p.phase_rad, abs=1e-9)
        assert a1 == pytest.approx(p.rate_rad_per_s, abs=1e-9)


def test_differential_phase_line_is_the_reported_one(res, res_clean):
    for k in range(len(res.rs.freqs_hz)):
        s = figure.differential_phase_series(res, k)
        p1, p2 = res.phases[(0, k)], res.phases[(1, k)]
        assert s.intercept == res.diff_phase_rad[k]
        assert s.slope == pytest.approx(p1.rate_rad_per_s - p2.rate_rad_per_s, rel=1e-12)
        # the points follow the line: their own fit lands on it, to a tenth of the clocks'
        # wander about it (the stations' fits span segments 0.14 s apart); a 2 pi or sign
        # slip would not
        a1, a0 = np.polyfit(s.u_s, s.y, 1)
        wander = np.std(s.y - s.line(s.u_s))
        half_span = 0.5 * np.ptp(s.u_s)
        assert abs(a0 - s.intercept) < 0.1 * wander
        assert abs(a1 - s.slope) * half_span < 0.1 * wander
        assert s.u_s.size >= 0.99 * p1.seg_t_s.size
    # noise and clocks off: every segment on the line
    for k in range(2):
        s = figure.differential_phase_series(res_clean, k)
        assert np.max(np.abs(s.y - s.line(s.u_s))) < 1e-3


def test_group_delay_series_gives_the_reported_delay(res, res_clean):
    sol = res.solution
    g = figure.group_delay_series(res, 1)
    assert g.intercept == pytest.approx(sol.delay_s - res.apriori_delay_s, abs=1e-15)
    # the unwrapped tone-to-tone phase is the pipeline's dd plus the ladder's cycles
    dd = figure.tone_difference_series(res, 1)
    r1, _ = relative_phase(res.phases[(0, 1)], res.phases[(0, 0)])
    r2, _ = relative_phase(res.phases[(1, 1)], res.phases[(1, 0)])
    assert dd.intercept == pytest.approx(float(wrap(r1 - r2)) + 2 * np.pi * sol.cycles[1],
                                         abs=1e-9)
    # the segments drawn carry the delay: their own line meets the product within its sigma
    a1, a0 = np.polyfit(g.u_s, g.y, 1)
    assert abs(a0 - g.intercept) < 0.5 * sol.sigma_s
    g = figure.group_delay_series(res_clean, 1)
    assert np.max(np.abs(g.y - g.line(g.u_s))) < 1e-13


def test_ladder_rows_are_the_solution(res, res_wide):
    rows = figure.ladder_rows(res)
    assert [r.label for r in rows] == ["a priori", "100 kHz"]
    assert rows[0].sigma_s == res.apriori_sigma_s and rows[0].delay_s == 0.0
    assert rows[1].delay_s == pytest.approx(res.solution.delay_s - res.apriori_delay_s,
                                            abs=1e-15)
    rows = figure.ladder_rows(res_wide)
    assert [r.label for r in rows] == ["a priori", "100 kHz", "1 MHz", "10 MHz", "all tones"]
    ap = res_wide.apriori_delay_s
    f = res_wide.rs.freqs_hz
    by_spacing = sorted(range(1, len(f)), key=lambda k: abs(f[k] - f[0]))  # the ladder's order
    for i, (r, st, k) in enumerate(zip(rows[1:-1], res_wide.solution.stages, by_spacing,
                                       strict=True)):
        # the margin drawn is half the ambiguity over the previous rung's sigma
        assert r.margin_sigmas == pytest.approx(r.half_ambiguity_s / rows[i].sigma_s)
        assert r.sigma_s == st.sigma_s and r.safe
        assert st.spacing_hz == pytest.approx(abs(f[k] - f[0]))
        # each tone's series meets its stage's delay
        assert figure.group_delay_series(res_wide, k).intercept == pytest.approx(
            st.delay_s - ap, abs=1e-15)
    assert rows[-1].delay_s == pytest.approx(res_wide.solution.delay_s - ap, abs=1e-15)
    assert rows[-1].sigma_s == res_wide.solution.sigma_s


def _line(fig, gid):
    (ln,) = [a for ax in fig.axes for a in ax.get_lines() if a.get_gid() == gid]
    return np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)


@pytest.mark.parametrize("which", ["res", "res_wide"])
def test_the_figure_draws_the_products_numbers(which, request):
    r = request.getfixturevalue(which)
    fig = figure.observables_figure(r)
    try:
        titles = [ax.get_title(loc="left") for ax in fig.axes[:4]]
        assert [t[:3] for t in titles] == ["(a)", "(b)", "(c)", "(d)"]
        assert all("[" in ax.get_ylabel() for ax in fig.axes[:4])  # units
        assert all("[s]" in ax.get_xlabel() for ax in fig.axes[:3])  # (d): the stages
        for k in range(len(r.rs.freqs_hz)):
            x, y = _line(fig, f"diff-phase-fit-{k}")
            assert np.interp(0.0, x, y) == pytest.approx(r.diff_phase_rad[k], abs=1e-9)
        x, y = _line(fig, "group-delay")  # ns
        assert np.interp(0.0, x, y) == pytest.approx(
            (r.solution.delay_s - r.apriori_delay_s) * 1e9, abs=1e-6)
        for j, c in enumerate(r.clocks):
            x, y = _line(fig, f"clock-{j}")
            assert np.allclose(y, c(x) * 1e9)
        _, y = _line(fig, "ladder-sigma")
        assert np.allclose(y, [row.sigma_s * 1e9 for row in figure.ladder_rows(r)])
    finally:
        plt.close(fig)


def test_one_tone_says_why_there_is_no_group_delay(res):
    """A one-tone result (the pipeline refuses one, the figure need not break on one)."""
    rs = dataclasses.replace(res.rs, tone_names=res.rs.tone_names[:1],
                             freqs_hz=res.rs.freqs_hz[:1],
                             recs={jk: v for jk, v in res.rs.recs.items() if jk[1] == 0})
    one = dataclasses.replace(
        res, rs=rs, phases={jk: v for jk, v in res.phases.items() if jk[1] == 0},
        diff_phase_rad=res.diff_phase_rad[:1], diff_sigma_rad=res.diff_sigma_rad[:1],
        solution=DelaySolution(res.apriori_delay_s, res.apriori_sigma_s, np.zeros(1)))
    assert [r.label for r in figure.ladder_rows(one)] == ["a priori"]
    fig = figure.observables_figure(one)
    try:
        assert any("one tone" in t.get_text() for t in fig.axes[1].texts)
    finally:
        plt.close(fig)


def test_plot_observables_writes_the_png(res, tmp_path):
    png = tmp_path / "result.png"
    assert plot_observables(png, res) == png
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    before = png.read_bytes()
    with pytest.raises(OutputExistsError):
        plot_observables(png, res)
    assert png.read_bytes() == before
