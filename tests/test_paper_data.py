"""The paper's figure data (reproduction/paper_data/*.csv) against the numbers its text states.

The CSVs are extracted from the LaTeX picture code of Dury & Ristow (1998) by
reproduction/paper_data/extract.py. Picture coordinates are integers, so the data are exact to
half a picture unit; the tolerances below are a few units (see manifest.csv, column *_per_unit)
unless the paper states a larger error. A wrong axis calibration (an offset or scale error of a
few units) fails these checks. Pure numpy; no tumbler import.
"""

from __future__ import annotations

import csv
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1] / "reproduction" / "paper_data"
TEX = DATA.parents[1] / ".." / "shared" / "paper" / "dury_ristow_1998.tex"

OMEGA = 15 * 2 * math.pi / 60  #: the paper's drum speed [rad/s]


def load(name: str) -> dict[str, dict[str, np.ndarray]]:
    """series name -> column name -> values (NaN where empty)."""
    with open(DATA / name, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out: dict[str, dict[str, list]] = {}
    for r in rows:
        d = out.setdefault(r["series"], {})
        for k, v in r.items():
            if k != "series":
                d.setdefault(k, []).append(float(v) if v != "" else math.nan)
    return {s: {k: np.array(v) for k, v in d.items()} for s, d in out.items()}


def manifest() -> dict[str, dict[str, str]]:
    with open(DATA / "manifest.csv", newline="") as fh:
        return {r["label"]: r for r in csv.DictReader(fh)}


def saturation_fit(t, q, tcs, t0s=(0.0,)):
    """Least squares q = q_inf (1 - exp(-(t - t0)/t_c)) on a (t0, t_c) grid; q_inf linear.

    Returns q_inf, t_c, t0 and the RMS residual.
    """
    t0g, tcg = np.meshgrid(np.asarray(t0s, float), np.asarray(tcs, float), indexing="ij")
    b = 1 - np.exp(-(t[None, None, :] - t0g[..., None]) / tcg[..., None])
    a = (b @ q) / np.einsum("ijk,ijk->ij", b, b)
    rss = np.sum((q - a[..., None] * b) ** 2, axis=-1)
    i, j = np.unravel_index(np.argmin(rss), rss.shape)
    return float(a[i, j]), float(tcg[i, j]), float(t0g[i, j]), math.sqrt(rss[i, j] / len(t))


def periodogram(t, r, periods):
    """Power of the least-squares sinusoid fit at each period (uneven sampling allowed)."""
    power = []
    for T in periods:
        w = 2 * math.pi / T
        A = np.c_[np.cos(w * t), np.sin(w * t), np.ones_like(t)]
        c = np.linalg.lstsq(A, r, rcond=None)[0]
        power.append(c[0] ** 2 + c[1] ** 2)
    return np.array(power)


# ---------------------------------------------------------------------------------------------
def test_manifest_calibration_and_missing_figures():
    m = manifest()
    extracted = {k for k, r in m.items() if r["status"] == "extracted"}
    assert extracted == {"density", "q_time_series", "q_max", "q_time", "critical", "theta_rolling"}
    for k in extracted:
        r = m[k]
        assert (DATA / r["file"]).is_file()
        # the fitted axis maps reproduce every tick label to better than half a picture unit
        assert float(r["x_residual_pic"]) < 0.5 and float(r["y_residual_pic"]) < 0.5, k
        assert int(r["x_ticks"]) >= 6 and int(r["y_ticks"]) >= 6, k
    for k, name in (("q_fourier", "fourier.tex"), ("centroid", "centroid.tex")):
        assert name in m[k]["status"]
    assert "psfig" in m["center"]["status"] and "center.tex" in m["center"]["status"]


def test_series_names_and_sizes():
    sizes = {
        "volume_fraction_profile.csv": {"small": 11, "large": 11, "total": 11},
        "q_time_series.csv": {"50% filled": 197, "80% filled": 133, "fit": 95},
        "q_inf_vs_filling.csv": {"0.75mm": 8, "1.0mm": 7, "1.25mm": 7},
        "n_c_vs_filling.csv": {"0.75mm": 6, "1.0mm": 6, "1.25mm": 6},
        "q_inf_vs_size_ratio.csv": {"Phi_T": 2, "data": 7, "fit": 53},
        "angle_of_repose_vs_rolling.csv": {
            f"R={r}mm, mu={mu}": 3 for r in ("1.0", "1.5") for mu in ("0.1", "0.2", "0.3")
        },
    }
    for name, want in sizes.items():
        got = {s: len(next(iter(d.values()))) for s, d in load(name).items()}
        assert got == want, name


# --- Fig. 2 (density): volume fraction per shell ------------------------------------------------
def test_volume_fraction_profile():
    d = load("volume_fraction_profile.csv")
    s, big, tot = d["small"], d["large"], d["total"]
    np.testing.assert_array_equal(s["r_cm"], tot["r_cm"])
    # small + large = total in every shell: fails for any offset of the eta axis
    np.testing.assert_allclose(s["eta"] + big["eta"], tot["eta"], atol=0.002)
    # text: "an average value in each cylinder of eta = 0.64" (random packing)
    assert abs(tot["eta"][tot["r_cm"] > 1.0].mean() - 0.64) < 0.01
    assert 0.58 < tot["eta"].min() and tot["eta"].max() < 0.66
    # small beads mostly in the middle, large ones outside (radial segregation, Phi = 0.5)
    assert s["eta"][0] > 0.5 and s["eta"][-1] < 0.2
    assert big["eta"][0] < 0.06 and big["eta"][-1] > 0.45
    # as drawn, the points sit at (i - 1/2) (D/2)/12, i = 1..11, with D/2 = 3.5 cm (not at the
    # centres of n = 11 shells of width (D/2)/11 that the text describes; see README)
    np.testing.assert_allclose(s["r_cm"], (np.arange(1, 12) - 0.5) * 3.5 / 12, atol=0.006)


# --- Fig. 3 (q_time_series): q(t), its fit and its fluctuations ---------------------------------
def test_q_time_series_data():
    d = load("q_time_series.csv")
    q50, q80 = d["50% filled"], d["80% filled"]
    assert abs(q50["t_s"].max() - 35.0) < 0.05 and abs(q80["t_s"].max() - 18.9) < 0.1
    assert q50["q"][:3].max() < 0.15  # random start: q ~ 0
    assert 0.62 < q50["q"][q50["t_s"] > 30].mean() < 0.74
    # 80 % segregates slower: below the 50 % series' fit curve everywhere after 5 s
    fit = d["fit"]
    late = q80["t_s"] > 5
    assert np.all(q80["q"][late] < np.interp(q80["t_s"][late], fit["t_s"], fit["q"]))


def test_q_time_series_fit_curve():
    """The smooth curve is an exact saturating exponential, but not the one the text states.

    Text: q_inf = 0.644 +- 0.040, t_c = 6.1 +- 0.3 s. The drawn curve is
    0.690 (1 - exp(-(t - 1.85 s) / 5.43 s)): it starts at t = 1.85 s and saturates 0.046 higher
    (outside the stated error); the 50 % data alone give q_inf ~ 0.71 (t0 = 0).
    """
    fit = load("q_time_series.csv")["fit"]
    t, q = fit["t_s"], fit["q"]
    a, tc, t0, rms = saturation_fit(
        t, q, t0s=np.linspace(1.6, 2.1, 26), tcs=np.linspace(4.5, 6.5, 101)
    )
    assert rms < 0.0015  # about one picture unit: the curve is this function
    assert abs(a - 0.690) < 0.003 and abs(tc - 5.43) < 0.1 and abs(t0 - 1.85) < 0.05
    assert abs(q[0]) < 0.0015 and abs(t[0] - 1.85) < 0.05  # starts on the frame: q = 0
    stated = 0.644 * (1 - np.exp(-t / 6.1))
    dev = q - stated
    assert 0.15 < -dev[0] < 0.19  # 0.17 apart at the start of the curve
    assert 0.040 < dev[-1] < 0.055  # and 0.047 at t = 35 s
    assert a - 0.644 > 0.040  # the drawn asymptote lies outside q_inf = 0.644 +- 0.040


def test_q_time_series_data_fit():
    q50 = load("q_time_series.csv")["50% filled"]
    a, tc, _, _ = saturation_fit(q50["t_s"], q50["q"], tcs=np.linspace(3, 15, 1201))
    assert abs(a - 0.711) < 0.01 and abs(tc - 7.8) < 0.3


@pytest.mark.parametrize(
    "series, T_paper, T_err", [("50% filled", 2.56, 0.09), ("80% filled", 3.18, 0.15)]
)
def test_fluctuation_period(series, T_paper, T_err):
    """Text: main Fourier peaks of q(t) at T = 2.56 +- 0.09 s (50 %) and 3.18 +- 0.15 s (80 %).

    The Fourier figure (fourier.tex) is not in the source; the peak is found on the extracted
    q(t) minus its saturation fit instead.
    """
    d = load("q_time_series.csv")[series]
    t, q = d["t_s"], d["q"]
    a, tc, _, _ = saturation_fit(t, q, tcs=np.linspace(2, 30, 561))
    r = q - a * (1 - np.exp(-t / tc))
    periods = np.linspace(1.2, 8.0, 681)
    p = periodogram(t, r, periods)
    T = periods[np.argmax(p)]
    assert abs(T - T_paper) < T_err, T
    if series == "50% filled":  # "higher harmonics are also visible": T/2
        half = (periods > 1.2) & (periods < 1.4)
        assert p[half].max() > 0.08 * p.max()


# --- Fig. 5 (q_max): q_inf against filling fraction ---------------------------------------------
def test_q_inf_vs_filling():
    d = load("q_inf_vs_filling.csv")
    for s in ("0.75mm", "1.0mm", "1.25mm"):
        f, q = d[s]["f_percent"], d[s]["q_inf"]
        # best segregation for a more than half-filled drum (text: ~60 %; the maxima at 66 %)
        assert 60 <= f[np.argmax(q)] <= 67, s
    one = d["1.0mm"]
    k = np.argmin(abs(one["f_percent"] - 50))
    assert abs(one["f_percent"][k] - 50) < 0.2
    assert abs(one["q_inf"][k] - 0.644) < 0.003  # text: q_inf = 0.644 +- 0.040 at 50 %
    assert abs(one["q_inf_err"][k] - 0.040) < 0.003
    # the largest small beads (1.25 mm, Phi = 0.83) segregate least at every filling 15..95 %
    for s in ("0.75mm", "1.0mm"):
        f = d[s]["f_percent"]
        sel = f > 15
        big = np.interp(f[sel], d["1.25mm"]["f_percent"], d["1.25mm"]["q_inf"])
        assert np.all(d[s]["q_inf"][sel] > big), s
    # clipped error bars: y_err is the unclipped half-length
    m = d["0.75mm"]
    assert m["q_inf_hi"].max() == pytest.approx(1.0, abs=0.002)
    assert m["q_inf_lo"].min() == pytest.approx(0.0, abs=0.002)


# --- Fig. 6 (q_time): n_c against filling fraction ----------------------------------------------
def test_n_c_vs_filling():
    d = load("n_c_vs_filling.csv")
    one = d["1.0mm"]
    k = np.argmin(abs(one["f_percent"] - 50))
    assert abs(one["f_percent"][k] - 50) < 0.2
    # n_c = Omega t_c / (2 pi) with t_c = 6.1 +- 0.3 s -> 1.525 +- 0.075
    assert abs(one["n_c"][k] - OMEGA * 6.1 / (2 * math.pi)) < 0.02
    assert abs(one["n_c_err"][k] - OMEGA * 0.3 / (2 * math.pi)) < 0.01
    # "segregation times are sufficiently smaller for the smaller particles"
    for f, n in zip(d["1.25mm"]["f_percent"], d["1.25mm"]["n_c"], strict=True):
        assert n > np.interp(f, d["0.75mm"]["f_percent"], d["0.75mm"]["n_c"])
    # "the filling fraction of the maximal t_c decreases with decreasing particle size"
    fmax = [d[s]["f_percent"][np.argmax(d[s]["n_c"])] for s in ("0.75mm", "1.0mm", "1.25mm")]
    assert fmax[0] < fmax[1] < fmax[2] and fmax[0] > 50


# --- Fig. 7 (critical): q_inf against the size ratio --------------------------------------------
def test_q_inf_vs_size_ratio():
    d = load("q_inf_vs_size_ratio.csv")
    fit, data = d["fit"], d["data"]
    slope, icept = np.polyfit(fit["Phi"], fit["q_inf"], 1)
    assert np.abs(fit["q_inf"] - (icept + slope * fit["Phi"])).max() < 0.003  # a straight line
    c, phi0 = -slope, -icept / slope
    assert abs(c - 1.6) < 0.1 and abs(phi0 - 1.00) < 0.02  # text: 1.6 +- 0.1, 1.00 +- 0.02
    # "when all seven data points are used": the unweighted fit of the points is the line
    s2, i2 = np.polyfit(data["Phi"], data["q_inf"], 1)
    assert abs(-s2 - c) < 0.01 and abs(-i2 / s2 - phi0) < 0.003
    # the points are r / R with R = 1.5 mm, the q_inf-vs-filling values at f = 50 %
    np.testing.assert_allclose(
        data["Phi"] * 1.5, [0.75, 1.0, 1.125, 1.25, 1.3125, 1.375, 1.4375], atol=0.005
    )
    one = load("q_inf_vs_filling.csv")["1.0mm"]
    assert abs(data["q_inf"][1] - one["q_inf"][np.argmin(abs(one["f_percent"] - 50))]) < 0.002
    # the vertical dashed line: Phi_T = (2 - sqrt 3) / sqrt 3
    assert np.all(np.abs(d["Phi_T"]["Phi"] - (2 - math.sqrt(3)) / math.sqrt(3)) < 0.002)


# --- Fig. 12 (theta_rolling): angle of repose against rolling resistance ------------------------
def test_angle_of_repose():
    d = load("angle_of_repose_vs_rolling.csv")
    allv = np.concatenate([s["theta_deg"] for s in d.values()])
    assert 20.0 <= allv.min() < 20.5 and 35.5 < allv.max() <= 36.0  # text: 20..36 degrees
    for s in d.values():
        np.testing.assert_allclose(s["r0_mm"], [0.0, 0.025, 0.05], atol=0.0001)
        assert np.all(np.diff(s["theta_deg"]) > 0)  # rolling resistance steepens the heap
    for mu in ("0.1", "0.2", "0.3"):
        small, large = d[f"R=1.0mm, mu={mu}"], d[f"R=1.5mm, mu={mu}"]
        # "the higher friction of smaller particles results in a steeper slope"
        assert np.all(np.diff(small["theta_deg"]) > np.diff(large["theta_deg"]))
    # r0 = 0.025 mm gives both sizes the same angle, ~29 degrees at mu = 0.2 (the paper preset)
    a, b = d["R=1.0mm, mu=0.2"]["theta_deg"][1], d["R=1.5mm, mu=0.2"]["theta_deg"][1]
    assert abs(a - b) < 0.3 and abs(a - 29.0) < 0.3
    for r in ("1.0", "1.5"):  # mu = 0.1, 0.2, 0.3 from bottom to top at every r0
        th = [d[f"R={r}mm, mu={mu}"]["theta_deg"] for mu in ("0.1", "0.2", "0.3")]
        assert np.all(th[0] < th[1]) and np.all(th[1] < th[2])


# --- the committed tables are what the extractor makes of the paper -----------------------------
@pytest.mark.skipif(not TEX.is_file(), reason="the paper's .tex is not at ../shared/paper")
def test_tables_up_to_date():
    spec = importlib.util.spec_from_file_location("paper_extract", DATA / "extract.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    try:
        spec.loader.exec_module(mod)
    finally:
        del sys.modules[spec.name]
    figs, results = mod.extract_all(TEX.resolve())
    for name, text in mod.outputs(figs, results).items():
        assert (DATA / name).read_text() == text, f"{name} is stale: rerun extract.py"
