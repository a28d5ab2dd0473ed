"""Reference decoder of a RINGS session, written from the documents alone.

It follows the numbered steps of *Decoding a delay* in ``rings.sigmf-ext.md``, with the
integer NCO's closed form of ``firmware_model/README.md`` (section 2), and imports nothing
of the project.  ``decode`` is the entry point.  ``# SPEC GAP`` marked what the documents
left to be assumed or found out when it was written; each gap is now stated in the step
the comment names (``# was a gap``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicHermiteSpline

C_LIGHT = 299_792_458.0
GM = 3.986_004_418e14  # m^3/s^2, the value step 6 gives
DTYPES = {"ci16_le": "<i2", "ci8": "i1", "cf32_le": "<f4", "cf64_le": "<f8"}


@dataclass
class Channel:
    """One recording: global metadata ``meta``, samples ``x``, global indices ``g``."""

    meta: dict
    x: np.ndarray
    g: np.ndarray

    @property
    def fs(self) -> float:
        """Sample rate, ``core:sample_rate`` (Hz)."""
        return float(self.meta["core:sample_rate"])

    @property
    def times(self) -> np.ndarray:
        """Station time of every sample, ``start_s + g / f_s`` (s)."""
        return self.meta["rings:time"]["start_s"] + self.g / self.fs


def read_session(path) -> list[Channel]:
    """The recordings of a ``.sigmf-collection`` (or of a list of ``.sigmf-meta`` paths).

    File sample ``m`` of a capture has global index ``core:global_index + m -
    core:sample_start``.
    """
    if isinstance(path, (str, Path)) and str(path).endswith(".sigmf-collection"):
        streams = json.loads(Path(path).read_text())["collection"]["core:streams"]
        path = [Path(path).parent / (s["name"] + ".sigmf-meta") for s in streams]
    out = []
    for meta in map(Path, path):
        doc = json.loads(meta.read_text())
        raw = np.fromfile(meta.with_suffix(".sigmf-data"),
                          dtype=DTYPES[doc["global"]["core:datatype"]]).astype(np.float64)
        x = raw[0::2] + 1j * raw[1::2]
        caps = sorted(doc["captures"], key=lambda c: c["core:sample_start"])
        ends = [c["core:sample_start"] for c in caps[1:]] + [x.size]
        g = np.concatenate([c["core:global_index"] + np.arange(e - c["core:sample_start"])
                            for c, e in zip(caps, ends, strict=True)]).astype(np.int64)
        out.append(Channel(doc["global"], x, g))
    return out


# --- The NCO model -------------------------------------------------------------------

def firmware_acc(nco: dict, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Accumulator ``acc[n]`` (mod ``2^W``) and ``FTW[n]`` at ADC samples ``n >= 0``.

    The closed form of ``firmware_model/README.md`` (*Schedule logging*) in exact Python
    integers (object arrays), from ``rings:nco`` of ``model = "integer"``.
    """
    mod, ls, us = 1 << nco["acc_bits"], nco["interval_samples"], nco["update_samples"]
    f0, f1 = [int(v) for v in nco["f0_ftw"]], [int(v) for v in nco["f1_ftw"]]

    def closed(a, F0, F1, k):
        u, r = k // us, k % us
        return (a + us * (u * F0 + F1 * (u * (u - 1) // 2)) + r * (F0 + u * F1)) % mod

    starts = [int(nco["acc0"]) % mod]
    for i in range(len(f0) - 1):
        end = closed(starts[-1], f0[i], f1[i], ls - 1)
        starts.append((end + f0[i] + ((ls - 1) // us) * f1[i]) % mod)
    n = np.asarray(n).astype(object)
    i = np.array([min(v // ls, len(f0) - 1) for v in n], dtype=np.int64)  # clamped
    k = n - i.astype(object) * ls
    F0, F1 = np.array(f0, dtype=object)[i], np.array(f1, dtype=object)[i]
    return closed(np.array(starts, dtype=object)[i], F0, F1, k), F0 + (k // us) * F1


def nco_phase(nco: dict, T: np.ndarray) -> np.ndarray:
    """Phase ``psi(T)`` (cycles mod 1) the NCO of ``rings:nco`` removed at station times ``T``.

    *The NCO model*: the integer NCO, or the fast (and foreign) receiver's quadratic.
    """
    if nco["model"] == "integer":
        pos = (T - nco["t_adc0_s"]) * nco["adc_rate_hz"]
        n0 = np.floor(pos).astype(np.int64)
        acc, ftw = firmware_acc(nco, n0)
        scale = float(1 << nco["acc_bits"])
        # acc linear between samples: acc[n0] + (pos - n0) FTW[n0]
        cyc = acc.astype(np.float64) / scale + (pos - n0) * (ftw.astype(np.float64) / scale)
        return np.mod(np.mod(cyc, 1.0) - np.mod(nco["if_hz"] * T, 1.0), 1.0)
    p0, p1, p2 = (np.asarray(nco[k], dtype=np.float64)
                  for k in ("p0_cycles", "p1_hz", "p2_hz_per_s"))
    i = np.clip(np.floor((T - nco["t0_s"]) / nco["update_s"]).astype(np.int64), 0, p0.size - 1)
    u = T - (nco["t0_s"] + i * nco["update_s"])
    return np.mod(p0[i] + (p1[i] + p2[i] * u) * u, 1.0)  # Horner, as the writer


# --- Clocks (step 2) -----------------------------------------------------------------

def comparisons(time: dict) -> tuple[np.ndarray, np.ndarray]:
    """The 1PPS comparisons ``(t_s, offset_s)`` of ``rings:time`` (from latches if given)."""
    pps = time.get("gnss_1pps") or {}
    t = np.asarray(pps.get("t_s", []), dtype=np.float64)
    if "offset_s" in pps:
        return t, np.asarray(pps["offset_s"], dtype=np.float64)
    if "latch" not in pps:
        return t[:0], t[:0]
    fb, c0 = pps["frac_bits"], int(pps["counter_at_t0"])
    whole = np.array([float((int(v) >> fb) - c0) for v in pps["latch"]])
    frac = np.array([float(int(v) & ((1 << fb) - 1)) for v in pps["latch"]]) / 2.0**fb
    return t, pps["t0_s"] + (whole + frac) / pps["counter_rate_hz"] - t


def clock_window(T_s, T_c, t_first, t_last, sigma, h) -> float:
    """The fit window ``W`` (s) of step 2; ``h``: ``{alpha: h_alpha}``, None if no preset."""
    w_star = 600.0
    if h is not None:
        nf = 1 << 19  # midpoint rule on (0, 0.5] Hz, step ~1e-6 Hz: resolves sinc(f 86 400 s)
        f = (np.arange(nf) + 0.5) * (0.5 / nf)
        psd_x = (sum(hv * f ** float(a) for a, hv in h.items()) + 0 * f) / (2 * np.pi * f) ** 2
        cand = np.geomspace(max(T_s, 2.0), 86_400.0, 60)
        # was a gap (now stated): "sigma^2 / W" has units s^2/s; read as sigma^2 / (W x 1 Hz), the
        # variance of the mean of W comparisons 1 s apart.
        cost = [sigma**2 / w + np.sum(psd_x * (np.sinc(f * T_s) - np.sinc(f * w)) ** 2)
                * (0.5 / nf) for w in cand]
        w_star = float(cand[int(np.argmin(cost))])
    return max(T_s, min(w_star, 2 * min(T_c - t_first, t_last - T_c) + 1))


def jump_column(t, tj, kind):
    """``H(t - t_j)`` (``kind`` 'time') or ``(t - t_j) H(t - t_j)`` ('frequency'), H(0) = 1."""
    step = (np.asarray(t) >= tj).astype(np.float64)
    return step if kind == "time" else (t - tj) * step


@dataclass
class Clock:
    """``x_hat(t) = a0 + a1 (t - T_c) + b c(t)``; ``jump = (t_j, kind, b)`` or None."""

    a0: float
    a1: float
    T_c: float
    window_s: float = 0.0
    count: int = 0
    jump: tuple | None = None

    def __call__(self, T):
        """Evaluate ``x_hat`` at station times ``T`` (s)."""
        x = self.a0 + self.a1 * (np.asarray(T, dtype=np.float64) - self.T_c)
        return x if self.jump is None else x + self.jump[2] * jump_column(T, *self.jump[:2])


def fit_clock(time: dict, T_s: float, T_c: float, h_by_clock: dict) -> Clock:
    """Step 2: the clock estimate from ``rings:time`` (line, and a jump if one stands out).

    ``T_s``, ``T_c``: the session's length and centre; ``h_by_clock``: ``{clock preset
    name: {alpha: h_alpha}}``.
    """
    t, off = comparisons(time)
    if t.size == 0:
        return Clock(0.0, 0.0, T_c)  # no comparisons (class none): x_hat = 0
    sigma = float(time["gnss_1pps"]["sigma_s"])
    W = clock_window(T_s, T_c, t[0], t[-1], sigma, h_by_clock.get(time.get("clock")))
    sel = np.abs(t - T_c) <= W / 2
    t, off = t[sel], off[sel]
    A = np.column_stack([np.ones_like(t), t - T_c])
    coef = np.linalg.lstsq(A, off, rcond=None)[0]
    r0 = off - A @ coef

    def gain(tj, kind):
        c = jump_column(t, tj, kind)
        cp = c - A @ np.linalg.lstsq(A, c, rcond=None)[0]
        return (cp @ r0) ** 2 / (cp @ cp) if cp @ cp > 0 else 0.0

    grid = np.arange(t.min() + 5.0, t.max() - 5.0, 5.0)
    cands = [(gain(tj, kind), tj, kind) for kind in ("time", "frequency") for tj in grid]
    if cands:
        _, tb, kind = max(cands, key=lambda c: c[0])
        # was a gap (now stated): "refined on a 1 s grid within 5 s of it": t_best - 5 ... t_best +
        # 5 s,
        # the same kind of jump.
        best = max(((gain(tj, kind), tj, kind) for tj in tb + np.arange(-5.0, 6.0)),
                   key=lambda c: c[0])
        rss0 = r0 @ r0
        if best[0] >= 36 * max((rss0 - best[0]) / max(t.size - 3, 1), 1e-6 * sigma**2):
            Aj = np.column_stack([A, jump_column(t, best[1], best[2])])
            cj = np.linalg.lstsq(Aj, off, rcond=None)[0]
            return Clock(cj[0], cj[1], T_c, W, t.size, (best[1], best[2], cj[2]))
    return Clock(coef[0], coef[1], T_c, W, t.size)


# --- A-priori delay (step 3) ---------------------------------------------------------

def hermite(table: dict) -> tuple[np.ndarray, CubicHermiteSpline]:
    """``(ref, spline)``: cubic Hermite spline of a table's ``pos_m - ref`` (``ref``: row 0)."""
    pos = np.asarray(table["pos_m"], dtype=np.float64)
    return pos[0], CubicHermiteSpline(np.asarray(table["t_s"], dtype=np.float64),
                                      pos - pos[0], np.asarray(table["vel_m_per_s"]), axis=0)


class Apriori:
    """The a-priori light times ``tau_j(t)`` of the two stations (*Ephemerides*).

    ``c (t - e) = |d|``, ``d = X_j(t) - X_T(e)``.  ``|d|`` (~1e11 m) rounds to ~1e-5 m in
    float64, 5e-14 s or 0.01 rad at 32 GHz per sample, so it is carried as ``R0 + rho c``
    with ``rho c = delta . (2 d0 + delta) / (|d| + R0)``, ``delta = d - d0`` formed from
    positions relative to the tables' first rows, ``d0`` a fixed vector, ``R0 = |d0|``.
    """

    def __init__(self, stations, target):
        """``stations``: both ``rings:ephemeris``; ``target``: ``rings:target_apriori``."""
        pairs = [hermite(s) for s in stations]
        self.ref, self.st = [p[0] for p in pairs], [p[1] for p in pairs]
        tg_ref, self.tg = hermite(target)
        self.d0 = self.ref[0] - tg_ref
        self.R0 = float(np.linalg.norm(self.d0))
        self.tau_ref = self.rho(0, 0.0)[0]  # tau_ref: station 1 receiving at t = 0

    def position(self, j: int, t) -> np.ndarray:
        """Station ``j``'s position minus station 1's ``ref`` (m) at true time ``t``."""
        return (self.ref[j] - self.ref[0]) + self.st[j](t)

    def rho(self, j: int, t) -> tuple[np.ndarray, np.ndarray]:
        """``tau_j(t) - R0 / c`` (s) and ``d tau_j / dt`` at true reception times ``t``."""
        t = np.asarray(t, dtype=np.float64)
        xs, rho = self.position(j, t), np.zeros_like(t)
        for _ in range(30):
            e = t - (self.R0 / C_LIGHT + rho)
            delta = xs - self.tg(e)
            dist = np.linalg.norm(self.d0 + delta, axis=-1)
            new = np.sum(delta * (2 * self.d0 + delta), axis=-1) / (dist + self.R0) / C_LIGHT
            rho, done = new, np.max(np.abs(new - rho)) == 0.0
            if done:
                break
        u, vt = (self.d0 + delta) / dist[..., None], self.tg(e, 1)
        rate = (np.sum(u * (self.st[j](t, 1) - vt), axis=-1)
                / (C_LIGHT - np.sum(u * vt, axis=-1)))
        return rho, rate

    def dtau(self, j: int, t) -> np.ndarray:
        """``dtau_j(t) = tau_j(t) - tau_ref`` (s)."""
        return self.rho(j, t)[0] - self.tau_ref

    def epochs(self, T_c: float) -> tuple[float, float]:
        """``t1, t2'`` on one wavefront with ``t1 + t2' = 2 T_c``."""
        d = 0.0
        for _ in range(20):  # d = tau_1(t1) - tau_2(t2'): a contraction (factor ~1e-5)
            d = float(self.rho(0, T_c + d / 2)[0] - self.rho(1, T_c - d / 2)[0])
        return T_c + d / 2, T_c - d / 2


# --- Tones (steps 4-8) ---------------------------------------------------------------

def wls_line(t, y, w) -> tuple[float, float]:
    """Weighted least-squares line ``y = a0 + a1 t``: ``(a0, a1)``."""
    sw = np.sqrt(w)
    a0, a1 = np.linalg.lstsq(np.column_stack([sw, sw * t]), sw * y, rcond=None)[0]
    return float(a0), float(a1)


def tone(ch: Channel, clock: Clock, dtau, t_ev: float) -> dict:
    """Steps 4-7 for one channel: counter-rotation, segments, tone phase, SNR, variance.

    ``clock`` and ``dtau`` (a callable, s) are the channel's station's, ``t_ev`` its epoch
    (``t1`` or ``t2'``).  Returns the segment numbers ``seg``, second-pass sums ``S``,
    counts ``n``, true times ``t``, ``w0``, the phase ``a0`` at ``t_ev`` (``phase``), its
    ``rate`` (``w0 + a1``), ``snr`` and ``var``.
    """
    f_k, T = ch.meta["rings:sky_freq_hz"], ch.times
    xh = clock(T)
    t_hat = T - xh
    cyc = nco_phase(ch.meta["rings:nco"], T) + np.mod(f_k * dtau(t_hat), 1.0) \
        + np.mod(f_k * xh, 1.0)
    z = ch.x * np.exp(2j * np.pi * np.mod(cyc, 1.0))
    L = int(round(0.1 * ch.fs))
    seg, inv = np.unique(ch.g // L, return_inverse=True)
    n = np.bincount(inv).astype(np.float64)
    t_mean = np.bincount(inv, T) / n
    t_s = t_mean - clock(t_mean)

    def sums(v):
        return np.bincount(inv, v.real) + 1j * np.bincount(inv, v.imag)

    dense = np.zeros(int(seg[-1] - seg[0] + 1), dtype=complex)
    dense[seg - seg[0]] = sums(z)
    nfft = 1 << int(np.ceil(np.log2(8 * dense.size)))
    mag = np.abs(np.fft.fft(dense, nfft))
    k = int(np.argmax(mag))
    ym, y0, yp = mag[(k - 1) % nfft], mag[k], mag[(k + 1) % nfft]
    den = ym - 2 * y0 + yp
    nu = ((k + (0.5 * (ym - yp) / den if den else 0.0)) / nfft + 0.5) % 1.0 - 0.5
    w0 = 2 * np.pi * nu * ch.fs / L
    S = sums(z * np.exp(-1j * w0 * (t_hat - t_ev)))
    tt = t_s - t_ev
    ph = np.unwrap(np.angle(S))
    a0, a1 = wls_line(tt, ph, n)
    # was a gap (now stated): step 7 does not say which pass's S; the second pass's (derotated by
    # w0)
    # matches the correlator, the first pass's loses ~7 % of the SNR at the demo's 0.3 Hz.
    N, nseg, coh = n.sum(), n.size, np.sum(np.abs(S) ** 2 / n)
    noise = (np.sum(np.abs(z) ** 2) - coh) / (N - nseg)
    snr = (coh - nseg * noise) / N / noise
    tbar = np.sum(n * tt) / N
    design = 1 / N + tbar**2 / np.sum(n * (tt - tbar) ** 2)
    kappa = ch.meta["rings:receiver"].get("noise_variance_ratio", 1.0)
    line_var = design / (2 * snr * kappa)
    # step 6, line or quadratic: the line's bias for the curvature the declared errors allow
    eph, tgt = ch.meta.get("rings:ephemeris"), ch.meta.get("rings:target_apriori")
    a2_max = 0.0
    if eph and tgt:
        r = float(np.mean(np.linalg.norm(np.asarray(eph["pos_m"], dtype=float), axis=1)))
        a2_max = np.pi * f_k * (GM / r**2 * tgt.get("direction_sigma_rad", 0.0)
                                + 2 * GM / r**3 * eph.get("sigma_m", 0.0)) / C_LIGHT
    b = abs(wls_line(tt, tt * tt, n)[0]) * a2_max
    X = np.column_stack([np.ones_like(tt), tt, tt * tt])
    design2 = float(np.linalg.inv(X.T @ (n[:, None] * X))[0, 0])
    var = line_var
    if b * b > (design2 - design) / (2 * snr * kappa):
        sw = np.sqrt(n)
        a0, a1 = np.linalg.lstsq(sw[:, None] * X, sw * ph, rcond=None)[0][:2]
        var = design2 / (2 * snr * kappa)
    return dict(seg=seg, S=S, n=n, t=t_s, w0=w0, phase=float(a0), rate=w0 + a1, snr=snr,
                var=var, line_var=line_var)


def relative_phase(tk: dict, tr: dict, t_ev: float) -> float:
    """Step 8: intercept at ``t_ev`` of tone ``k``'s phase minus the reference tone's."""
    _, ik, ir = np.intersect1d(tk["seg"], tr["seg"], return_indices=True)
    tt = (tk["t"][ik] + tr["t"][ir]) / 2 - t_ev
    # was a gap (now stated): S_k, S_r are the second-pass sums (hence the "+ (w0_k - w0_r) tt").
    y = np.unwrap(np.angle(tk["S"][ik] * np.conj(tr["S"][ir]))) + (tk["w0"] - tr["w0"]) * tt
    return wls_line(tt, y, np.minimum(tk["n"][ik], tr["n"][ir]))[0]


def wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return float((a + np.pi) % (2 * np.pi) - np.pi)


# --- The whole decoding --------------------------------------------------------------

def decode(path, h_by_clock: dict | None = None) -> dict:
    """Decode one session's differential delay (steps 1-9 of *Decoding a delay*).

    Parameters
    ----------
    path : str, Path or list
        A ``.sigmf-collection`` or the session's ``.sigmf-meta`` files.
    h_by_clock : dict, optional
        ``{clock preset name: {alpha: h_alpha}}`` (``rings clock presets --json``).

    Returns
    -------
    dict
        ``delay_s``, ``delay_sigma_s``, ``apriori_delay_s``, ``t1_s``, ``t2_s``, ``g``,
        ``baseline_m``, ``clocks`` (per station), ``tones`` (per ``(station, tone)``),
        ``tone_names``, ``dd`` and ``ladder``.
    """
    by = {(c.meta["rings:station_index"], c.meta["rings:tone_index"]): c
          for c in read_session(path)}
    tones = sorted({k for _, k in by})
    refs = [by[(0, 0)], by[(1, 0)]]
    # 1. session: the overlap of the reference tones' spans of station time
    lo = max(c.times[0] for c in refs)
    hi = min(c.times[-1] + 1 / c.fs for c in refs)
    T_c, T_s = (lo + hi) / 2, hi - lo
    # 2. clocks
    clocks = [fit_clock(c.meta["rings:time"], T_s, T_c, h_by_clock or {}) for c in refs]
    # 3. a-priori delay, epochs, g and the baseline
    ap = Apriori([c.meta["rings:ephemeris"] for c in refs], refs[0].meta["rings:target_apriori"])
    t_ev = ap.epochs(T_c)
    g = 1.0 - float(ap.rho(1, t_ev[1])[1])
    # t2' is a rounded float64: the delay of the pair as it is (step 3, rounding of t2')
    eps = (t_ev[0] - t_ev[1]) - float(ap.dtau(0, t_ev[0]) - ap.dtau(1, t_ev[1]))
    tau_ap = (t_ev[0] - t_ev[1]) - eps / g
    # "The a-priori baseline at t1" (step 9) is |X2(t1) - X1(t1)|; the product's
    # baseline_m is model.md's b = X2(t2') - X1(t1) (1 mm longer in the demo).
    B = float(np.linalg.norm(ap.position(1, t_ev[0]) - ap.position(0, t_ev[0])))
    b_m = float(np.linalg.norm(ap.position(1, t_ev[1]) - ap.position(0, t_ev[0])))
    # 4.-7. every channel
    res = {(j, k): tone(ch, clocks[j], lambda t, j=j: ap.dtau(j, t), t_ev[j])
           for (j, k), ch in by.items()}
    # 8. relative phases, differenced between the stations
    f = {k: by[(0, k)].meta["rings:sky_freq_hz"] for k in tones}
    var = {k: res[(0, k)]["line_var"] + res[(1, k)]["line_var"] for k in tones}
    others = sorted((k for k in tones if k), key=lambda k: abs(f[k] - f[0]))
    dd = {k: wrap(relative_phase(res[(0, k)], res[(0, 0)], t_ev[0])
                  - relative_phase(res[(1, k)], res[(1, 0)], t_ev[1])) for k in others}
    # 9. the ladder, then the GLS slope over every tone
    sig_m = [c.meta["rings:ephemeris"].get("sigma_m", 0.0) for c in refs]
    sig_dir = refs[0].meta["rings:target_apriori"].get("direction_sigma_rad", 0.0)
    est, sig = tau_ap, np.sqrt((B * sig_dir) ** 2 + sig_m[0] ** 2 + sig_m[1] ** 2) / C_LIGHT
    nk, ladder = {}, []
    for k in others:
        x = f[k] - f[0]
        nk[k] = int(np.round((2 * np.pi * x * g * (tau_ap - est) - dd[k]) / (2 * np.pi)))
        margin = 0.5 / abs(x) / sig
        # was a gap (now stated): a stage's estimate (the next stage's "previous estimate") is its
        # own
        # tone's, tau_ap - (dd_k + 2 pi n_k) / (2 pi x_k g), with sigma
        # sqrt(var_k + var_r) / (2 pi |x_k| g); not the GLS over the stages so far.
        est = tau_ap - (dd[k] + 2 * np.pi * nk[k]) / (2 * np.pi * x * g)
        sig = np.sqrt(var[k] + var[0]) / (2 * np.pi * abs(x) * g)
        ladder.append(dict(spacing_hz=abs(x), n=nk[k], margin_sigmas=margin,
                           safe=bool(margin >= 5), delay_s=est, sigma_s=sig))
    x = np.array([f[k] - f[0] for k in others])
    u = np.array([dd[k] + 2 * np.pi * nk[k] for k in others])
    Ci = np.linalg.inv(np.diag([var[k] for k in others]) + var[0])
    info = x @ Ci @ x
    return dict(
        delay_s=float(tau_ap - (x @ Ci @ u / info) / (2 * np.pi * g)),
        delay_sigma_s=float(info ** -0.5 / (2 * np.pi * g)),
        apriori_delay_s=tau_ap, t1_s=t_ev[0], t2_s=t_ev[1], g=g, baseline_m=b_m,
        T_c=T_c, T_s=T_s, dd=dd, ladder=ladder,
        tone_names={k: by[(0, k)].meta["rings:tone_name"] for k in tones},
        # x_hat_s at the station's epoch (t1 or t2'), as rings correlate reports it
        clocks=[dict(station=c.meta["rings:station_id"], x_hat_s=float(ck(te)), rate=ck.a1,
                     window_s=ck.window_s, comparisons=ck.count, jump=ck.jump)
                for c, ck, te in zip(refs, clocks, t_ev, strict=True)],
        tones={jk: {key: r[key] for key in ("phase", "rate", "snr", "var", "w0")}
               for jk, r in res.items()},
    )
