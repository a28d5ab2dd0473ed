"""The dispersive term of the multi-tone fit (issue 27 item 4): the two-term GLS (delay and
differential TEC) recovers both from noiseless phases, its formal sigmas match the scatter
of noisy ones, its variance is the one-term fit's plus the bias it removes; and through the
chain, a wide S-band plan with the solar wind scaled up: ``none`` carries the bias the
truth's media predict, ``fit`` removes it and measures the truth's differential TEC."""

import json

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import noise_off
from scipy.stats import chi2

from rings_payload.cli import main
from rings_payload.constants import C_M_PER_S, K_PLASMA_M3_PER_S2, TECU_PER_M2
from rings_payload.correlator.ambiguity import solve_group_delay
from rings_payload.correlator.dispersive import (
    A_PER_TECU,
    AUTO_MAX_TEC_SIGMA_TECU,
    fit_dispersive,
)
from rings_payload.correlator.pipeline import correlate
from rings_payload.correlator.result import wrap
from rings_payload.emulator.model import PROPAGATION_OFF, build
from rings_payload.emulator.session import generate

#: S band, 300 MHz wide (13 % fractional bandwidth), with a 100 kHz tone to start the ladder
S_WIDE_HZ = np.array([2.3e9, 2.3001e9, 2.2e9, 2.5e9])
XBAND_DOR_HZ = np.array([8.42e9, 8.4162e9, 8.4238e9, 8.4008e9, 8.4392e9])
TAU_AP = 0.1396597716  # s
G = 1.0 - 1.3e-5


def _phases(f, tau, tec_tecu, g=G, tau_ap=TAU_AP):
    """The model's unwrapped relative phases ``u_k`` (tones ``k != 0``)."""
    a = tec_tecu * A_PER_TECU
    return 2 * np.pi * g * (f[1:] - f[0]) * (tau_ap - tau) + 2 * np.pi * a * (1 / f[1:] - 1 / f[0])


def _cov(f, seed=0):
    """Relative-phase covariance of unequal tone sigmas (var_k on the diagonal + var_0)."""
    s = np.random.default_rng(seed).uniform(1e-3, 2e-3, f.size)
    return np.diag(s[1:] ** 2) + s[0] ** 2


@pytest.mark.parametrize("f", [S_WIDE_HZ, np.array([8.42e9, 8.4201e9, 7.9e9, 8.9e9])],
                         ids=["s-wide", "x-wide"])
@pytest.mark.parametrize("tec", [-2.7, 0.35, 40.0])
def test_noiseless_phases_give_the_delay_and_tec(f, tec):
    """The fit recovers ``tau`` and ``dTEC`` to 1e-12 relative, from the unwrapped phases
    and through the ladder from the wrapped ones (``solve_group_delay``, ``fit``; there the
    TEC to 1e-11 TECU as well, the phases' rounding)."""
    tau = TAU_AP + 3.2e-9
    u = _phases(f, tau, tec)
    fit = fit_dispersive(f, u, _cov(f), TAU_AP, G)
    assert fit.estimable and fit.n_tones == f.size
    assert abs(fit.delay_s - tau) <= 1e-12 * tau
    assert fit.dtec_tecu == pytest.approx(tec, rel=1e-12, abs=0)
    # the reference tone's phase delay: tau - a / (g f_ref^2)
    assert fit.phase_delay_s == pytest.approx(tau - tec * A_PER_TECU / (G * f[0] ** 2),
                                              rel=1e-12, abs=0)
    dd = np.concatenate([[0.0], wrap(u)])
    d_ref = float(wrap(2 * np.pi * f[0] * G * (TAU_AP - fit.phase_delay_s)))
    small = _cov(f) * 1e-4  # a safe ladder from 100 kHz to 300 MHz
    sol = solve_group_delay(f, dd, small, TAU_AP, 1e-10, G, 0, d_ref, 1e-8, "fit")
    assert sol.dispersive_fitted and sol.all_safe
    assert abs(sol.delay_s - tau) <= 1e-12 * tau
    # wrapping and unwrapping rounds each phase once (~4e-16 rad): ~1e-12 TECU at X band
    assert sol.dispersive.dtec_tecu == pytest.approx(tec, rel=1e-12, abs=1e-11)
    assert abs(sol.phase_delay_s - fit.phase_delay_s) < 1e-15
    # the one-term fit carries the bias b a, b = bias_per_tecu_s
    assert sol.group_delay_s - tau == pytest.approx(fit.bias_per_tecu_s * tec, rel=1e-9)


def test_the_formal_sigmas_match_the_scatter():
    """200 draws of Gaussian phase noise (seed 27): sum of squared errors over sigma^2 inside
    the chi-square(200) 95 % interval, for the delay and for the TEC; means unbiased."""
    f, tau, tec, n = S_WIDE_HZ, TAU_AP - 1.1e-9, 1.7, 200
    cov = _cov(f) * 400.0  # ~0.03 rad per tone: TEC sigma ~2 TECU
    u0 = _phases(f, tau, tec)
    noise = np.random.default_rng(27).multivariate_normal(np.zeros(f.size - 1), cov, n)
    fits = [fit_dispersive(f, u0 + e, cov, TAU_AP, G) for e in noise]
    lo, hi = chi2.ppf(0.025, n), chi2.ppf(0.975, n)
    for est, true, sig in (([x.delay_s for x in fits], tau, fits[0].delay_sigma_s),
                           ([x.dtec_tecu for x in fits], tec, fits[0].dtec_sigma_tecu)):
        err = np.asarray(est) - true
        assert lo < np.sum(err ** 2) / sig ** 2 < hi
        assert abs(err.mean()) < 3 * sig / np.sqrt(n)
    assert 0.5 < fits[0].dtec_sigma_tecu < 5


@pytest.mark.parametrize("f", [S_WIDE_HZ, XBAND_DOR_HZ], ids=["s-wide", "xband-dor"])
def test_the_fit_costs_the_bias_it_removes(f):
    """Nested GLS: the fit's delay variance is the one-term fit's plus ``(b sigma_a)^2``; so
    it lowers the mean-square error exactly where ``|dTEC|`` exceeds its sigma."""
    cov = _cov(f)
    fit = fit_dispersive(f, np.zeros(f.size - 1), cov, TAU_AP, G)
    group = solve_group_delay(f, np.zeros(f.size), cov, TAU_AP, 1e-10, G)
    assert fit.delay_sigma_s ** 2 == pytest.approx(
        group.sigma_s ** 2 + (fit.bias_per_tecu_s * fit.dtec_sigma_tecu) ** 2, rel=1e-6)


def test_two_tones_name_the_term_unmodelled():
    """Two tones: not estimable, ``fit`` refused, ``auto`` and ``none`` the group delay; the
    bias per TECU is K 1e16 / (c g f_a f_b) (1.31 ps for the default Ka-band plan)."""
    f = np.array([32e9, 32.0001e9])
    fit = fit_dispersive(f, [0.0], [[1e-6]], TAU_AP, G)
    assert not fit.estimable and fit.dtec_sigma_tecu is None
    want = K_PLASMA_M3_PER_S2 * TECU_PER_M2 / (C_M_PER_S * G * f[0] * f[1])
    assert fit.bias_per_tecu_s == pytest.approx(want, rel=1e-12)
    assert fit.bias_per_tecu_s == pytest.approx(1.3125e-12, rel=1e-3)
    assert not fit.use("none") and not fit.use("auto")
    with pytest.raises(ValueError, match="3 or more"):
        fit.use("fit")
    with pytest.raises(ValueError, match="accepted"):
        fit.use("tec")


def test_auto_fits_where_the_plan_tec_sigma_is_under_one_tecu():
    """``auto`` follows the plan's TEC sigma across :data:`AUTO_MAX_TEC_SIGMA_TECU`, never the
    estimate; ``none`` reports the group delay bit for bit."""
    f = S_WIDE_HZ
    unit = fit_dispersive(f, np.zeros(3), _cov(f), TAU_AP, G).dtec_sigma_tecu
    for factor, fitted in ((0.9, True), (1.1, False)):
        scale = (factor * AUTO_MAX_TEC_SIGMA_TECU / unit) ** 2
        u = _phases(f, TAU_AP, 30.0)  # a large TEC does not make auto fit
        fit = fit_dispersive(f, u, _cov(f) * scale, TAU_AP, G)
        assert fit.dtec_sigma_tecu == pytest.approx(factor, rel=1e-9)
        assert fit.use("auto") is fitted
    dd = np.concatenate([[0.0], _phases(f, TAU_AP + 1e-9, 3.0)])
    a = solve_group_delay(f, dd, _cov(f), TAU_AP, 1e-10, G, 0, 0.3, 1e-8)
    b = solve_group_delay(f, dd, _cov(f), TAU_AP, 1e-10, G, 0, 0.3, 1e-8, "none")
    assert (a.delay_s, a.sigma_s, a.phase_delay_s) == (b.delay_s, b.sigma_s, b.phase_delay_s)
    assert a.delay_s == a.group_delay_s and not a.dispersive_fitted


# ------------------------------------------------------------------------ through the chain
@pytest.fixture(scope="module")
def plasma_run(tmp_path_factory):
    """The S-band wide plan, solar wind x10, noise off, 10 s: the collection, the truth, the
    scenario."""
    tones = [dict(name=f"s{k}", freq_hz=float(f)) for k, f in enumerate(S_WIDE_HZ)]
    scn = noise_off().replace(tones=tones,
                              propagation={**PROPAGATION_OFF, "solar_plasma_scale": 10.0})
    out = tmp_path_factory.mktemp("plasma")
    generate(scn, out)
    return sorted(str(p) for p in out.glob("*.sigmf-collection"))[0], out / "truth.h5", scn


def test_the_chain_none_is_biased_fit_is_not(plasma_run, tmp_path):
    """``none``: the delay error is the one-term fit of the truth's per-tone phase delays
    ``-K dTEC / (c f_k^2)`` (weighted as the tones' sigmas, computed here), to 1 %;
    ``fit`` (the CLI, with its products): the delay within 3 sigma of the truth, the fitted
    dTEC within 3 sigma of the truth's differential column; a 2-tone subset refuses ``fit``."""
    coll, truth, scn = plasma_run
    r = correlate([coll])
    s = r.summary(_truth(truth))
    t1 = r.t1_s
    media = build(scn).media
    dtec = float(media.tec_m2(0, t1) - media.tec_m2(1, r.t2_s))
    assert s["dtec_true_tecu"] == pytest.approx(dtec / TECU_PER_M2, rel=1e-6)
    assert dtec / TECU_PER_M2 > 0.5
    # the one-term slope of the dispersive phases 2 pi a / f_k, weighted by 1/var_k
    f = np.asarray(r.rs.freqs_hz)
    var = np.array([sum(r.phases[(j, k)].line_sigma_rad ** 2 for j in range(2))
                    for k in range(f.size)])
    ph = 2 * np.pi * K_PLASMA_M3_PER_S2 * dtec / C_M_PER_S / f
    slope = np.polyfit(f - f.mean(), ph, 1, w=1 / np.sqrt(var))[0]
    bias = -slope / (2 * np.pi)
    assert s["dispersive_term"] == "unmodelled" and s["dispersive_mode"] == "none"
    assert r.solution.delay_s == r.solution.group_delay_s
    assert s["delay_error_s"] == pytest.approx(bias, rel=0.01)
    assert s["dispersive_bias_true_s"] == pytest.approx(bias, rel=0.01)
    assert abs(s["delay_error_s"]) > 1e5 * s["delay_sigma_s"]  # noiseless: a float floor
    # fit, through the CLI
    out = tmp_path / "fit.h5"
    res = CliRunner().invoke(main, ["correlate", coll, "--truth", str(truth), "--out",
                                    str(out), "--dispersive", "fit", "--json", "--quiet"])
    assert res.exit_code == 0, res.output
    sf = json.loads(res.output)
    assert sf["dispersive_term"] == "fitted" and sf["dispersive_mode"] == "fit"
    assert abs(sf["delay_error_s"]) < 3 * sf["delay_sigma_s"]
    assert abs(sf["delay_error_s"]) < 1e-5 * abs(bias)
    assert abs(sf["dtec_error_tecu"]) < 3 * sf["dtec_sigma_tecu"]
    assert sf["delay_sigma_s"] == sf["delay_nondispersive_sigma_s"] > sf["delay_group_sigma_s"]
    assert sf["delay_group_s"] == s["delay_s"]
    with h5py.File(out) as h:
        est = h["estimates"].attrs
        assert est["dispersive_mode"] == "fit" and est["dispersive_term"] == "fitted"
        assert est["dtec_tecu"] == sf["dtec_tecu"]
    # two tones: fit refused in one line (exit 2); auto names the term unmodelled
    metas = sorted(str(p) for p in truth.parent.glob("*_s[01].sigmf-meta"))
    assert len(metas) == 4
    res = CliRunner().invoke(main, ["correlate", *metas, "--out", str(tmp_path / "2.h5"),
                                    "--dispersive", "fit", "--quiet"])
    assert res.exit_code == 2 and "3 or more tones" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    res = CliRunner().invoke(main, ["correlate", coll, "--out", str(tmp_path / "b.h5"),
                                    "--dispersive", "tec"])
    assert res.exit_code == 2


def _truth(path):
    """``truth.h5`` loaded (here: the emulator's reader)."""
    from rings_payload.emulator.truth import Truth

    return Truth.load(path)
