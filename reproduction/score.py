"""The reproduction's score: each headline number of Dury & Ristow (1998) against ours.

    python reproduction/score.py [--markdown] [--csv PATH] [--results DIR]

Reads committed tables only: ``reproduction/results/<figure>/results.csv`` (one row per
finished case, columns of ``tumbler.run_summary.RunSummary``) and ``reproduction/paper_data``
(the paper's digitised figures). It prints one table with a row per headline number, 44 rows,
33 of them goal rows: the paper's value and error bar, the tolerance, ours (the mean over seeds
+- their standard deviation; with one seed the fit's standard error in brackets), the scale it
ran at (k_n, drum length L, seeds) and whether ours is inside. The rows derived from q carry
both normalisations of q: the default (rho_0 over the bed below the free surface) and "by f"
(the paper's literal rho_0 = N_s / (f pi R^2 L)). Fig. 12 is scored twice: with the relative
rolling law (figure ``repose``) and with the paper's own-spin law (``repose_own_spin``, which
runs r0 > 0 only; at r0 = 0 both laws are the same model, so its rise is taken from the
``repose`` run at r0 = 0). The own-spin law, the default, also scores the 50 % fill of Figs. 3
and 4 (rows 1, 2, 5, 7) from ``time_series_own_spin``, and Fig. 7's points that have run at
6000 N/m (``size_ratio_6000``, ``scale``'s ends, the headline case at Phi = 0.667), its fit
once all seven have, Fig. 12's 1.0 mm beads in the paper's 25 mm drum (``repose_length``)
at each mu where both r0 have run there, Fig. 5's 0.75 mm series once ``filling_6000`` has
run its peak and both neighbours (rows 8, 9) or its lowest fill (row 10), and the split drum
(rows 27-32) in the paper's own drum, 4420 beads in 25 mm (``scale_split``), in each
direction that has run there, at the paper's 6e4 N/m once it has and at 6000 N/m until
then; every other row is of the relative law's figure set, which ran before the default
changed.

Tolerance rule ("inside"): |ours - paper| <= the paper's error bar where the paper gives one.
Where it gives none: 0.06 in q; 0.1 in the filling fraction where q_inf peaks; 10 % of the
paper's value for everything else (times, periods, speeds, the rise of the angle of repose, the
centroid distance). Ours is scored on its mean: the seed spread is printed, never added to the
tolerance. A number with no finished case is "not run" and scored outside.

Causes: ``reproduction/causes.toml`` says, for rows outside, what was measured about why (the
cause, or what is ruled out, or the sweep under way that decides it). Every row outside prints
its entry after the table ("no cause measured yet" where there is none), and the CSV carries
it in the columns ``cause_status`` and ``cause``.

Units: SI (s, m/s), except as the quantity names say: lengths in mm, angles in degrees, k_n in
N/m.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10, as tumbler.cli
    import tomli as tomllib  # type: ignore[no-redef]

from tumbler.analysis import fit_size_ratio

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from figure_data import (  # noqa: E402
    FIG5_AT_6000_R,
    error_bar,
    fig5_at_6000,
    fig7_at_6000,
    finished_cases,
    over_seeds,
    rows_at,
    split_at_paper_scale,
)

ROOT = HERE.parent
RESULTS = HERE / "results"
PAPER = HERE / "paper_data"
CAUSES = HERE / "causes.toml"
CAUSE_STATUSES = ("measured", "ruled out", "measuring")
OMEGA = 15 * 2 * math.pi / 60  #: the paper's drum speed, 15 rpm [rad/s]
DRUM_RADIUS = 0.035  #: the paper's drum radius R [m]
LAWS = ("relative", "own_spin")  #: the rolling laws Fig. 12 is scored with
N_ROWS, N_GOAL = 44, 33
#: Fig. 5's 0.75 mm series at 6000 N/m (``figure_data.fig5_at_6000``): the own-spin table
#: scores its best q_inf and where it peaks (rows 8, 9) from those runs once they hold the
#: paper's peak fill and both its neighbours, and its lowest fill (row 10) once that has run
FILLING_6000_PEAK_FILLS = {0.55, 0.664, 0.797}
FILLING_6000_LOW_FILL = 0.09

__all__ = ["Value", "is_inside", "load_causes", "main", "score_tables", "scored_row", "tolerance"]


@dataclass(frozen=True)
class Value:
    """One number of ours: the mean over seeds, its error (``kind`` "spread": the seed-to-seed
    standard deviation; "fit": a fit's standard error), the seeds it rests on, and the
    stiffnesses [N/m] and drum lengths [m] of the runs."""

    value: float = math.nan
    err: float = math.nan
    n: int = 0
    kind: str = "fit"
    k_n: tuple[float, ...] = ()
    length: tuple[float, ...] = ()


NOT_RUN = Value()


def tolerance(paper: float, paper_err: float, kind: str) -> float:
    """The tolerance of a row: the paper's error bar where it gives one (finite), else by
    ``kind``: "q" 0.06, "fill" 0.1, anything else 10 % of the paper's value."""
    if math.isfinite(paper_err):
        return paper_err
    return {"q": 0.06, "fill": 0.1}.get(kind, 0.1 * abs(paper))


def load_causes(path: Path = CAUSES) -> list[dict]:
    """The entries of ``causes.toml``: each with ``ids`` (rows), ``law`` ("" for both tables),
    ``status`` (one of CAUSE_STATUSES), ``cause`` and ``evidence`` (paths from the repository's
    root). A missing file gives no entries; a malformed entry raises ValueError naming it."""
    if not Path(path).exists():
        return []
    with open(path, "rb") as stream:
        entries = tomllib.load(stream).get("entry", [])
    out = []
    for k, entry in enumerate(entries):
        where = f"{path}: entry {k + 1}"
        ids, status = entry.get("ids"), entry.get("status")
        if not ids or not all(isinstance(i, int) and 1 <= i <= N_ROWS for i in ids):
            raise ValueError(f"{where}: ids must be row numbers 1-{N_ROWS}, got {ids!r}")
        if status not in CAUSE_STATUSES:
            raise ValueError(f"{where}: status must be one of {CAUSE_STATUSES}, got {status!r}")
        if entry.get("law", "") not in ("", *LAWS):
            raise ValueError(f"{where}: law must be one of {LAWS}, got {entry['law']!r}")
        if not str(entry.get("cause", "")).strip():
            raise ValueError(f"{where}: no cause")
        out.append({"ids": list(ids), "law": entry.get("law", ""), "status": status,
                    "cause": " ".join(str(entry["cause"]).split()),
                    "evidence": list(entry.get("evidence", []))})  # fmt: skip
    return out


def _with_causes(table: pd.DataFrame, law: str, causes: list[dict]) -> pd.DataFrame:
    """``table`` with the columns cause_status and cause: the entry for each row outside (the
    law's own entry before one for both tables), "" for rows inside."""
    status, text = [], []
    for row in table.itertuples():
        found = None
        if not row.inside:
            mine = [c for c in causes if row.id in c["ids"] and c["law"] in ("", law)]
            mine.sort(key=lambda c: c["law"] == "")  # the law's own entry first
            found = mine[0] if mine else None
        status.append("" if row.inside else (found["status"] if found else "none"))
        text.append("" if found is None else found["cause"])
    return table.assign(cause_status=status, cause=text)


def is_inside(ours: float, paper: float, tol: float) -> bool:
    """|ours - paper| <= tol (an edge value counts as inside, to rounding); False if ours or
    the paper's value is missing (NaN)."""
    if not (math.isfinite(ours) and math.isfinite(paper)):
        return False
    gap = abs(ours - paper)
    return gap <= tol or math.isclose(gap, tol, rel_tol=1e-9, abs_tol=1e-12)


# --------------------------------------------------------------------------- our numbers
def _finished(names: str | tuple[str, ...], results: Path, keys: dict[str, str]) -> pd.DataFrame:
    """The finished cases of figure ``names`` (or of several figures that run the same cases
    with other seeds, as one table): ``figure_data.finished_cases``."""
    return finished_cases((names,) if isinstance(names, str) else names, keys, ROOT, results)


def seed_mean(rows: pd.DataFrame, column: str) -> Value:
    """``column`` over the rows of one point (its seeds): ``figure_data.over_seeds`` and
    ``error_bar`` (the seed spread, or with one seed the fit's ``<column>_err``)."""
    if column not in rows or rows.empty:
        return NOT_RUN
    rows = rows.assign(point_=0)
    if f"{column}_err" not in rows:
        rows[f"{column}_err"] = math.nan
    points = over_seeds(rows, ["point_"], [column, f"{column}_err"])
    n = int(points["n"].iloc[0])
    if n == 0:
        return NOT_RUN
    used = rows[np.isfinite(pd.to_numeric(rows[column], errors="coerce").to_numpy(dtype=float))]
    return Value(float(points[column].iloc[0]), float(error_bar(points, column)[0]), n,
                 "spread" if n > 1 else "fit", tuple(sorted(set(used["k_n_"]))),
                 tuple(sorted(set(used["length_"]))))  # fmt: skip


def _merged(value: float, err: float, parts: list[Value], kind: str | None = None) -> Value:
    """A number derived from ``parts`` (NOT_RUN if any is missing), on their fewest seeds."""
    if any(p.n == 0 for p in parts) or not math.isfinite(value):
        return NOT_RUN
    n = min(p.n for p in parts)
    return Value(value, err, n, kind or ("spread" if n > 1 else "fit"),
                 tuple(sorted({k for p in parts for k in p.k_n})),
                 tuple(sorted({x for p in parts for x in p.length})))  # fmt: skip


# --------------------------------------------------------------------------- rows
def _text(v: float, err: float, kind: str, fmt: str) -> str:
    if not math.isfinite(v):
        return "not run"
    if not math.isfinite(err):
        return f"{v:{fmt}}"
    return f"{v:{fmt}} +- {err:{fmt}}" if kind == "spread" else f"{v:{fmt}} [{err:{fmt}}]"


def _scale(v: Value) -> str:
    if v.n == 0:
        return ""
    k_n = ", ".join(f"{k:g}" for k in v.k_n)
    length = ", ".join(f"{1e3 * x:g}" for x in v.length)
    return f"{k_n} N/m, {length} mm, {v.n} seed{'s' if v.n > 1 else ''}"


def scored_row(id_: int, figure: str, quantity: str, paper: float, paper_err: float,
               kind: str, ours: Value, by_f: Value | None = None, *, goal: bool,
               law: str = "", fmt: str = ".3f", note: str = "") -> dict:  # fmt: skip
    """One row of the table. ``kind`` picks the tolerance where the paper gives no error bar
    (:func:`tolerance`); ``by_f``: ours with q normalised the paper's literal way (q rows only;
    the other rows count with the same verdict in the "by f" score)."""
    tol = tolerance(paper, paper_err, kind)
    inside = is_inside(ours.value, paper, tol)
    inside_by_f = inside if by_f is None else is_inside(by_f.value, paper, tol)
    if math.isfinite(paper_err):
        paper_text, tol_text = f"{paper:{fmt}} +- {paper_err:{fmt}}", "its bar"
    else:
        rule = {"q": "0.06 in q", "fill": "0.1 in f"}.get(kind, "10 %")
        paper_text, tol_text = f"{paper:{fmt}} (no bar)", f"+-{tol:{fmt}} ({rule})"
    return {
        "id": id_, "figure": figure, "quantity": quantity, "law": law,
        "paper": paper, "paper_err": paper_err, "tolerance": tol,
        "ours": ours.value, "ours_err": ours.err, "ours_err_kind": ours.kind, "seeds": ours.n,
        "ours_by_f": math.nan if by_f is None else by_f.value,
        "ours_by_f_err": math.nan if by_f is None else by_f.err,
        "k_n_N_per_m": ", ".join(f"{k:g}" for k in ours.k_n),
        "L_mm": ", ".join(f"{1e3 * x:g}" for x in ours.length),
        "q_row": by_f is not None, "inside": inside, "inside_by_f": inside_by_f, "goal": goal,
        "paper_text": paper_text, "tolerance_text": tol_text,
        "ours_text": _text(ours.value, ours.err, ours.kind, fmt),
        "by_f_text": "" if by_f is None else _text(by_f.value, by_f.err, by_f.kind, fmt),
        "scale": _scale(ours), "note": note,
    }  # fmt: skip


def _rank(v: Value) -> float:
    """The key that picks the largest of some numbers of ours (a missing one is the least)."""
    return v.value if math.isfinite(v.value) else -math.inf


def _paper_point(table: pd.DataFrame, series: str, x_col: str, x: float, y_col: str):
    """(x, y, y_err) of the paper's point of ``series`` nearest to ``x``."""
    s = table[table["series"] == series]
    k = (s[x_col] - x).abs().idxmin()
    return float(s.at[k, x_col]), float(s.at[k, y_col]), float(s.at[k, f"{y_col}_err"])


def _common_rows(results: Path, law: str = "relative") -> list[dict]:
    """Rows 1-32: Figs. 3-10 (everything but Fig. 12). With ``law`` "own_spin", the 50 % fill
    of Figs. 3 and 4 (rows 1, 2, 5, 7) from time_series_own_spin where it has finished cases,
    Fig. 5's 0.75 mm series and Fig. 7's points at 6000 N/m, and the split drum in the paper's
    own drum where they have run (labelled with the law); every other row is of the relative
    law's figure set."""
    rows: list[dict] = []
    paper_q = pd.read_csv(PAPER / "q_inf_vs_filling.csv")
    paper_nc = pd.read_csv(PAPER / "n_c_vs_filling.csv")
    paper_phi = pd.read_csv(PAPER / "q_inf_vs_size_ratio.csv")

    # Figs. 3 and 4: time_series (50 and 80 % fill)
    ts = _finished("time_series", results, {"fill": "fill.filling_fraction"})
    half, full = rows_at(ts, fill=0.5), rows_at(ts, fill=0.8)
    half_law = ""
    if law == "own_spin":
        own = rows_at(_finished("time_series_own_spin", results, {"fill": "fill.filling_fraction"}),
                  fill=0.5)  # fmt: skip
        if len(own):
            half, half_law = own, law
    _, q80, q80_err = _paper_point(paper_q, "1.0mm", "f_percent", 80.4, "q_inf")
    _, nc80, nc80_err = _paper_point(paper_nc, "1.0mm", "f_percent", 80.4, "n_c")
    to_t = 2 * math.pi / OMEGA  # t_c = 2 pi n_c / Omega
    for id_, fill, sub, (q, q_err), (t, t_err), goal, note in (
        (1, 50, half, (0.644, 0.040), (6.1, 0.3), True,
         "paper: its text (the curve its Fig. 3 draws: 0.690, 5.44 s)"),
        (3, 80, full, (q80, q80_err), (to_t * nc80, to_t * nc80_err), False,
         f"paper: Fig. 5 at 80.4 % (q_inf); t_c = 2 pi n_c / Omega from Fig. 6's "
         f"n_c = {nc80:.2f} +- {nc80_err:.2f}"),
    ):  # fmt: skip
        label = half_law if fill == 50 else ""
        rows.append(scored_row(id_, "Fig. 3", f"q_inf, {fill} % fill", q, q_err, "q",
                               seed_mean(sub, "q_inf"), seed_mean(sub, "q_inf_by_f"),
                               goal=goal, law=label, note=note))  # fmt: skip
        rows.append(scored_row(id_ + 1, "Fig. 3", f"t_c [s], {fill} % fill", t, t_err, "time",
                               seed_mean(sub, "t_c"), seed_mean(sub, "t_c_by_f"), goal=goal,
                               law=label, fmt=".2f"))  # fmt: skip
    period = seed_mean(half, "residual_period")
    for id_, fill, sub, (T, T_err), label in ((5, 50, half, (2.56, 0.09), half_law),
                                              (6, 80, full, (3.18, 0.15), "")):  # fmt: skip
        rows.append(scored_row(id_, "Fig. 4", f"residual main period T [s], {fill} % fill", T,
                               T_err, "time", seed_mean(sub, "residual_period"), goal=True,
                               law=label, fmt=".2f"))  # fmt: skip
    # <v> the paper's way: T = alpha / Omega + l / <v>, alpha = pi, l = 2 R at half fill
    gap = period.value - math.pi / OMEGA
    speed = 2 * DRUM_RADIUS / gap if gap > 0 else math.nan
    chord = seed_mean(half, "mean_velocity")
    rows.append(scored_row(
        7, "Fig. 4", "<v> = 2 R / (T - pi / Omega) [m/s], 50 % fill",
        2 * DRUM_RADIUS / (2.56 - math.pi / OMEGA), math.nan, "speed",
        _merged(speed, speed * period.err / gap if gap > 0 else math.nan, [period], period.kind),
        goal=True, law=half_law,
        note="from the 50 % residual period T of row 5 (its spread propagated); not scored: our "
        f"chord-average <v> (results.csv mean_velocity) is "
        f"{_text(chord.value, chord.err, chord.kind, '.3f')} m/s",
    ))  # fmt: skip

    # Figs. 5 and 6: filling
    fl = _finished(
        "filling",
        results,
        {"r": "mixture.r_small", "fill": "fill.filling_fraction", "rpm": "drum.rpm"},
    )
    fl["n_c_by_f"] = fl["t_c_by_f"] * fl["rpm"].abs() / 60.0  # n_c = |Omega| t_c / 2 pi
    fl["n_c_by_f_err"] = fl["t_c_by_f_err"] * fl["rpm"].abs() / 60.0
    stiff = fig5_at_6000(ROOT, results) if law == "own_spin" else fl.iloc[:0]
    stiff_fills = {round(float(f), 3) for f in stiff["fill"]}
    id_ = 8
    for r_mm in (0.75, 1.0, 1.25):
        series = f"{r_mm}mm"
        paper = paper_q[paper_q["series"] == series]
        top, low = paper.loc[paper["q_inf"].idxmax()], paper.loc[paper["f_percent"].idxmin()]
        ours = fl[np.isclose(fl["r"], 1e-3 * r_mm)]
        peak_rows, low_rows, peak_law, low_law = ours, ours, "", ""
        if math.isclose(1e-3 * r_mm, FIG5_AT_6000_R):
            if FILLING_6000_PEAK_FILLS <= stiff_fills:
                peak_rows, peak_law = stiff, law
            if FILLING_6000_LOW_FILL in stiff_fills:
                low_rows, low_law = stiff, law
        peak, best, best_by_f = _over_fills(peak_rows)
        low_fill = min(low_rows["fill"], default=None)
        lowest = rows_at(low_rows, fill=low_fill) if low_fill is not None else low_rows
        stiff_note = "; best over the fills run at 6000 N/m (50-80 %)" if peak_law else ""
        rows.append(scored_row(id_, "Fig. 5", f"best q_inf over fills, r = {r_mm} mm",
                               float(top["q_inf"]), float(top["q_inf_err"]), "q", best,
                               best_by_f, goal=True, law=peak_law,
                               note=f"paper at f = {top['f_percent']:.1f} %"
                               + stiff_note))  # fmt: skip
        rows.append(scored_row(
            id_ + 1, "Fig. 5", f"filling fraction of the best q_inf, r = {r_mm} mm",
            float(top["f_percent"]) / 100, math.nan, "fill",
            seed_mean(rows_at(peak_rows, fill=peak), "filling_fraction")
            if peak is not None else NOT_RUN,
            goal=True, law=peak_law,
            note="ours: the measured fill of the case with the best q_inf (default q)"
            + (f", nominal {peak:g}" if peak is not None else "") + stiff_note,
        ))  # fmt: skip
        rows.append(scored_row(
            id_ + 2, "Fig. 5", f"q_inf at the lowest fill, r = {r_mm} mm", float(low["q_inf"]),
            float(low["q_inf_err"]), "q", seed_mean(lowest, "q_inf"),
            seed_mean(lowest, "q_inf_by_f"), goal=True, law=low_law,
            note=f"paper at f = {low['f_percent']:.1f} %"
            + (f", ours at nominal {low_fill:g}" if low_fill is not None else ""),
        ))  # fmt: skip
        id_ += 3
    top = paper_q[paper_q["series"] == "1.0mm"]
    f_peak = float(top.loc[top["q_inf"].idxmax(), "f_percent"])
    f_nc, nc, nc_err = _paper_point(paper_nc, "1.0mm", "f_percent", f_peak, "n_c")
    ours = fl[np.isclose(fl["r"], 1e-3)]
    fills = np.array(sorted(set(ours["fill"])))
    near = rows_at(ours, fill=fills[np.argmin(abs(fills - f_peak / 100))]) if fills.size else ours
    rows.append(scored_row(17, "Fig. 6", "n_c at the paper's peak fill, r = 1.0 mm", nc, nc_err,
                           "other", seed_mean(near, "n_c"), seed_mean(near, "n_c_by_f"),
                           goal=False, fmt=".2f",
                           note=f"paper at f = {f_nc:.1f} % (its best q_inf); ours at the "
                           "nominal fill nearest to it"))  # fmt: skip

    # Fig. 7: size_ratio (600 N/m, relative law); with the own-spin law its points at
    # 6000 N/m where they have run (figure_data.fig7_at_6000), the fit only once all seven have
    sr = _finished("size_ratio", results, {"r": "mixture.r_small", "r_large": "mixture.r_large"})
    sr["phi"] = sr["r"] / sr["r_large"]
    data = paper_phi[paper_phi["series"] == "data"]
    stiff = fig7_at_6000(ROOT, results) if law == "own_spin" else sr.iloc[:0]
    stiff_phis = {p for p in data["Phi"] if (np.abs(stiff["phi"] - p) < 0.01).any()}
    whole = len(stiff_phis) == len(data)
    if whole:
        sr = stiff
    phis = sorted(set(sr["phi"]))
    means = {c: [seed_mean(rows_at(sr, phi=p), c) for p in phis] for c in ("q_inf", "q_inf_by_f")}
    id_ = 18
    for point in data.itertuples():
        source, label = (stiff, law) if point.Phi in stiff_phis else (sr, "")
        near = source[np.abs(source["phi"] - point.Phi) < 0.01]
        rows.append(scored_row(id_, "Fig. 7", f"q_inf at Phi = {point.Phi:.2f}", point.q_inf,
                               point.q_inf_err, "q", seed_mean(near, "q_inf"),
                               seed_mean(near, "q_inf_by_f"), goal=True,
                               law=label))  # fmt: skip
        id_ += 1
    fits = {}
    for column, values in means.items():
        ok = [(p, v) for p, v in zip(phis, values, strict=True) if math.isfinite(v.value)]
        if len(ok) >= 3:
            fit = fit_size_ratio([p for p, _ in ok], [v.value for _, v in ok])
            parts = [v for _, v in ok]
            fits[column] = (
                _merged(fit.c, fit.c_err, parts, "fit"),
                _merged(fit.phi0, fit.phi0_err, parts, "fit"),
                len(ok),
            )
        else:
            fits[column] = (NOT_RUN, NOT_RUN, len(ok))
    note = (
        f"unweighted fit q_inf = c (Phi_0 - Phi) of our seed means at {fits['q_inf'][2]} "
        "ratios; [ ] its standard error"
    )
    for k, (name, paper, paper_err) in enumerate((("c", 1.6, 0.1), ("Phi_0", 1.00, 0.02))):
        rows.append(scored_row(25 + k, "Fig. 7", f"fit: {name}", paper, paper_err, "other",
                               fits["q_inf"][k], fits["q_inf_by_f"][k], goal=True,
                               fmt=".2f" if name == "c" else ".3f", note=note,
                               law=law if whole else ""))  # fmt: skip

    # Figs. 8-10: split (+15 rpm: counter-clockwise, the paper's sense)
    sp = _finished("split", results, {"rpm": "drum.rpm"})
    sp["distance_mm"] = 1e3 * sp["centroid_distance_final"]
    ccw, cw = sp[sp["rpm"] > 0], sp[sp["rpm"] < 0]
    # with the own-spin law, the paper's own drum (4420 beads, 25 mm) in each direction where
    # it has run (figure_data.split_at_paper_scale)
    ccw_law = cw_law = ""
    if law == "own_spin":
        paper_drum = split_at_paper_scale(ROOT, results)
        paper_drum["distance_mm"] = 1e3 * paper_drum["centroid_distance_final"]
        if (paper_drum["rpm"] > 0).any():
            ccw, ccw_law = paper_drum[paper_drum["rpm"] > 0], law
        if (paper_drum["rpm"] < 0).any():
            cw, cw_law = paper_drum[paper_drum["rpm"] < 0], law
    for id_, quantity, sub, column, paper, paper_err, goal in (
        (27, "period T of xi_c(t) [s], counter-clockwise", ccw, "centroid_period", 2.48,
         math.nan, True),
        (28, "t_c of xi_c(t) [s], clockwise", cw, "centroid_t_c", 20.7, math.nan, False),
        (29, "t_c of xi_c(t) [s], counter-clockwise", ccw, "centroid_t_c", 20.1, math.nan, True),
        (30, "stretched-exponential t_c [s], counter-clockwise", ccw, "stretched_t_c", 14.0, 1.8,
         True),
        (31, "stretched-exponential beta, counter-clockwise", ccw, "stretched_beta", 0.88, 0.05,
         True),
        (32, "final centroid distance [mm], counter-clockwise", ccw, "distance_mm", 2.2,
         math.nan, False),
    ):  # fmt: skip
        rows.append(scored_row(id_, "Figs. 8-10", quantity, paper, paper_err, "other",
                               seed_mean(sub, column), goal=goal, fmt=".2f",
                               law=cw_law if id_ == 28 else ccw_law))  # fmt: skip
    return rows


def _over_fills(rows: pd.DataFrame) -> tuple[float | None, Value, Value]:
    """One series of Fig. 5 (the finished cases of one r, column ``fill``): the nominal fill of
    the best q_inf (None if nothing ran), that best q_inf and the best q_inf read by f (over all
    fills, wherever it peaks)."""
    fills = sorted(set(rows["fill"]))
    points = {f: rows_at(rows, fill=f) for f in fills}
    q_at = {f: seed_mean(p, "q_inf") for f, p in points.items()}
    peak = max(q_at, key=lambda f: _rank(q_at[f]), default=None)
    peak = peak if peak is not None and q_at[peak].n else None
    best = q_at[peak] if peak is not None else NOT_RUN
    best_by_f = max((seed_mean(p, "q_inf_by_f") for p in points.values()), key=_rank,
                    default=NOT_RUN)  # fmt: skip
    return peak, best, best_by_f


def _repose_rows(results: Path, law: str) -> list[dict]:
    """Rows 33-44: Fig. 12 with the rolling law ``law`` ("relative": figure repose; "own_spin":
    figure repose_own_spin at r0 > 0, repose at r0 = 0, where the two laws are one model)."""
    paper = pd.read_csv(PAPER / "angle_of_repose_vs_rolling.csv")
    keys = {"r": "mixture.r_small", "mu": "contact.mu", "r0": "contact.rolling_r0"}
    relative = _finished(("repose", "repose_seed1"), results, keys)
    rolling = (
        relative
        if law == "relative"
        else _finished(("repose_own_spin", "repose_own_spin_seed1"), results, keys)
    )
    # the 1.0 mm beads in the paper's 25 mm drum (own-spin law), where both points have run
    paper_drum = (
        _finished("repose_length", results, {"mu": "contact.mu", "r0": "contact.rolling_r0"})
        if law == "own_spin"
        else pd.DataFrame()
    )
    rows, id_ = [], 33
    for r_mm in (1.0, 1.5):
        for mu in (0.1, 0.2, 0.3):
            series = f"R={r_mm}mm, mu={mu}"
            _, a0, a0_err = _paper_point(paper, series, "r0_mm", 0.0, "theta_deg")
            _, a5, _ = _paper_point(paper, series, "r0_mm", 0.05, "theta_deg")
            in_25 = r_mm == 1.0 and not paper_drum.empty
            at25 = [seed_mean(rows_at(paper_drum, mu=mu, r0=r0), "angle_of_repose")
                    for r0 in (0.0, 5e-5)] if in_25 else []  # fmt: skip
            if at25 and all(v.n for v in at25):
                ours0, ours5 = at25
                angle_note = "the paper's 25 mm drum (repose_length); r0 = 0: one model"
            else:
                ours0 = seed_mean(rows_at(relative, r=1e-3 * r_mm, mu=mu, r0=0.0),
                                  "angle_of_repose")  # fmt: skip
                ours5 = seed_mean(rows_at(rolling, r=1e-3 * r_mm, mu=mu, r0=5e-5),
                                  "angle_of_repose")  # fmt: skip
                angle_note = "r0 = 0: no rolling torque, the same runs as the relative law's"
            rise = _merged(
                ours5.value - ours0.value, math.hypot(ours5.err, ours0.err), [ours0, ours5]
            )
            where = f"R = {r_mm} mm, mu = {mu}"
            rows.append(scored_row(id_, "Fig. 12", f"angle at r0 = 0 [deg], {where}", a0, a0_err,
                                   "other", ours0, goal=r_mm == 1.0, law=law, fmt=".2f",
                                   note=angle_note if law != "relative" else ""))  # fmt: skip
            rows.append(scored_row(id_ + 1, "Fig. 12",
                                   f"rise of the angle r0 = 0 -> 0.05 mm [deg], {where}",
                                   a5 - a0, math.nan, "other", rise, goal=r_mm == 1.0, law=law,
                                   fmt=".2f"))  # fmt: skip
            id_ += 2
    return rows


def score_tables(results: Path = RESULTS, causes: Path = CAUSES) -> dict[str, pd.DataFrame]:
    """The scored table (44 rows) for each rolling law of Fig. 12, from the tables in
    ``results`` (``<figure>/results.csv``; missing ones give "not run" rows), with each row
    outside's cause from ``causes`` (:func:`load_causes`)."""
    entries = load_causes(causes)
    return {
        law: _with_causes(
            pd.DataFrame(_common_rows(Path(results), law) + _repose_rows(Path(results), law)),
            law,
            entries,
        )
        for law in LAWS
    }


# --------------------------------------------------------------------------- output
COLUMNS = {"id": "id", "figure": "figure", "quantity": "quantity", "law": "law",
           "paper_text": "paper", "tolerance_text": "tolerance", "ours_text": "ours",
           "by_f_text": "ours by f", "scale": "scale (k_n, L, seeds)", "inside": "inside",
           "inside_by_f": "inside by f", "goal": "goal"}  # fmt: skip


def combined(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One table: every row with the relative law, then the own-spin law's own rows (Fig. 12,
    the 50 % fill of Figs. 3 and 4, Fig. 7 at 6000 N/m)."""
    own = tables["own_spin"]
    return pd.concat([tables["relative"], own[own["law"] == "own_spin"]], ignore_index=True)


def _shown(table: pd.DataFrame) -> pd.DataFrame:
    """The table's columns as printed (yes / no; '-' for the "by f" verdict of a row not of q)."""
    shown = table.copy()
    for column in ("inside", "goal"):
        shown[column] = np.where(table[column], "yes", "no")
    shown["inside_by_f"] = np.where(
        table["q_row"], np.where(table["inside_by_f"], "yes", "no"), "-"
    )
    return shown[list(COLUMNS)].rename(columns=COLUMNS).astype(str)


def counts(table: pd.DataFrame) -> str:
    """'inside: X of 33 goal rows (default q), Y of 33 (by f); all rows: ...' of one law."""
    goal = table[table["goal"]]
    return (
        f"inside: {int(goal['inside'].sum())} of {len(goal)} goal rows (default q), "
        f"{int(goal['inside_by_f'].sum())} of {len(goal)} (by f); all rows: "
        f"{int(table['inside'].sum())} of {len(table)} (default q), "
        f"{int(table['inside_by_f'].sum())} of {len(table)} (by f)"
    )


def render(tables: dict[str, pd.DataFrame], markdown: bool = False) -> str:
    """The table, its notes and the counts, as plain text or Markdown."""
    table = combined(tables)
    body = _shown(table)
    if markdown:
        lines = ["| " + " | ".join(body.columns) + " |", "|" + "---|" * len(body.columns)]
        lines += ["| " + " | ".join(r) + " |" for r in body.itertuples(index=False)]
    else:
        width = {c: max(len(c), *(len(v) for v in body[c])) for c in body}
        lines = ["  ".join(c.ljust(width[c]) for c in body).rstrip()]
        lines += [
            "  ".join(v.ljust(width[c]) for c, v in zip(body, r, strict=True)).rstrip()
            for r in body.itertuples(index=False)
        ]
    lines.append("")
    bullet = "- " if markdown else "  "
    lines.append("Notes (row id: note):" if not markdown else "Notes:")
    seen = set()
    for r in table.itertuples():
        if r.note and (r.id, r.note) not in seen:
            seen.add((r.id, r.note))
            lines.append(f"{bullet}{r.id}{f' ({r.law})' if r.law else ''}: {r.note}")
    lines.append(
        f"{bullet}ours: mean +- seed standard deviation; [x]: one seed, the fit's "
        "standard error; 'by f': q with rho_0 = N_s / (f pi R^2 L); '-': not a q row "
        "(its verdict counts in both scores)"
    )
    lines.append("")
    lines.append("Why the rows outside are outside (reproduction/causes.toml):")
    groups: dict[tuple[str, str], list[str]] = {}
    for r in table[~table["inside"]].itertuples():
        key = (r.cause_status, r.cause or "no cause measured yet")
        groups.setdefault(key, []).append(f"{r.id}{f' ({r.law})' if r.law else ''}")
    for (status, cause), ids in groups.items():
        lines.append(f"{bullet}{', '.join(ids)} [{status}]: {cause}")
    lines.append("")
    for law, label in (("relative", "relative"), ("own_spin", "own-spin")):
        lines.append(f"{bullet}with the {label} rolling law: {counts(tables[law])}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, pd.DataFrame]:
    """Print the scored table (``--markdown``: as Markdown; ``--csv PATH``: also write it) from
    the tables in ``--results`` (default reproduction/results); returns :func:`score_tables`."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=RESULTS,
                        help="the figures' tables, <DIR>/<figure>/results.csv")  # fmt: skip
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    parser.add_argument("--csv", type=Path, help="also write the table (numbers and text) here")
    args = parser.parse_args(argv)
    tables = score_tables(args.results)
    print(render(tables, markdown=args.markdown))
    if args.csv is not None:
        combined(tables).to_csv(args.csv, index=False, float_format="%.6g")
    return tables


if __name__ == "__main__":
    main()
