"""reproduction/score.py: the paper's headline numbers against ours, from the committed tables.

Reads the committed tables (reproduction/results, reproduction/paper_data); runs no simulation.
"""

from __future__ import annotations

import contextlib
import io
import math
import shutil
from pathlib import Path

import pandas as pd
import pytest

from reproduction_scripts import load_script
from tumbler import sweeps

ROOT = Path(__file__).resolve().parents[1]


score = load_script("score")


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[dict[str, pd.DataFrame], str, Path]:
    """main on the committed tables: (its tables, what it printed, the CSV it wrote)."""
    csv = tmp_path_factory.mktemp("score") / "score.csv"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        tables = score.main(["--markdown", "--csv", str(csv)])
    return tables, out.getvalue(), csv


@pytest.fixture(scope="module")
def committed(run) -> dict[str, pd.DataFrame]:
    return run[0]


def _row(table: pd.DataFrame, id_: int) -> pd.Series:
    return table.set_index("id").loc[id_]


def test_main_on_the_committed_tables(run):
    tables, out, csv = run
    assert out.startswith("| id | figure |")
    assert set(tables) == {"relative", "own_spin"}
    for table in tables.values():
        assert len(table) == score.N_ROWS == 44
        assert int(table["goal"].sum()) == score.N_GOAL == 33
        assert list(table["id"]) == list(range(1, 45))
    assert out.count("inside: ") == 2 and "of 33 goal rows (default q)" in out
    written = pd.read_csv(csv)
    # the own-spin law's rows added: Fig. 12, Figs. 3-4 at 50 %, Fig. 5's 0.75 mm series and
    # Fig. 7's points at 6000 N/m, the split drum in the paper's drum
    own = tables["own_spin"]
    added = set(own.loc[own["law"] == "own_spin", "id"])
    always = set(range(33, 45)) | {1, 2, 5, 7}
    assert always <= added <= always | {8, 9, 10} | set(range(18, 27)) | set(range(27, 33))
    assert len(written) == 44 + len(added)


@pytest.mark.parametrize(
    ("id_", "ours", "err", "seeds", "digits"),
    [
        (1, 0.583, 0.020, 3, 3),  # Fig. 3, 50 %: q_inf at 6000 N/m, 3 seeds
        (2, 6.1, 0.7, 3, 1),  # t_c [s]
        (3, 0.608, 0.023, 3, 3),  # Fig. 3, 80 %
        (4, 9.7, 1.1, 3, 1),
        (11, 0.615, 0.037, 2, 3),  # Fig. 5: the best q_inf of r = 1.0 mm
        (17, 2.24, 0.18, 2, 2),  # Fig. 6: n_c at 65.7 %
        (18, 0.631, 0.005, 2, 3),  # Fig. 7: q_inf at Phi = 0.5
        (25, 1.13, 0.16, 2, 2),  # Fig. 7: c [its fit's standard error]
        (26, 1.13, 0.05, 2, 2),  # Phi_0
        (27, 2.47, 0.02, 2, 2),  # split: the period, counter-clockwise
        (29, 26.7, 3.2, 2, 1),  # split: t_c, counter-clockwise
        (30, 25.8, 4.3, 2, 1),  # stretched t_c
        (31, 0.58, 0.03, 2, 2),  # beta
    ],
)
def test_rows_carry_the_numbers_docs_quote(committed, id_, ours, err, seeds, digits):
    row = _row(committed["relative"], id_)
    half = 0.5 * 10.0**-digits + 1e-12
    assert row["ours"] == pytest.approx(ours, abs=half)
    assert row["ours_err"] == pytest.approx(err, abs=half)
    assert row["seeds"] == seeds


def test_the_own_spin_table_scores_the_default_laws_time_series(committed):
    """With the own-spin law (the default), the 50 % fill of Figs. 3 and 4 comes from
    time_series_own_spin (2 seeds: q_inf 0.586 and 0.594, t_c 5.615 and 5.613 s, T 2.507 s
    both), labelled with the law; the 80 % rows stay the relative law's, unlabelled."""
    own, relative = committed["own_spin"], committed["relative"]
    for id_, ours, err in ((1, 0.590, 0.005), (2, 5.614, 0.002), (5, 2.507, 0.0005)):
        row = _row(own, id_)
        assert row["law"] == "own_spin" and row["seeds"] == 2
        assert row["ours"] == pytest.approx(ours, abs=5e-4)
        assert row["ours_err"] == pytest.approx(err, abs=5e-4)
    assert _row(own, 5)["inside"] and not _row(relative, 5)["inside"]
    assert _row(own, 7)["law"] == "own_spin"
    for id_ in (3, 4, 6):
        assert _row(own, id_)["law"] == "" and _row(own, id_)["ours"] == _row(relative, id_)["ours"]


def test_the_own_spin_table_scores_fig_7_at_6000_n_per_m_where_it_has_run(committed):
    """With the own-spin law, Fig. 7's points that have run at 6000 N/m (8 mm, 50 % fill) come
    from those runs: Phi = 0.5 and 0.958 from `scale` (q_inf 0.669 and 0.664; 0.164 and 0.155),
    Phi = 0.667 from time_series_own_spin (0.586 and 0.594); the others, and the fit, which
    needs all seven at one stiffness, stay the relative law's 600 N/m runs, unlabelled, until
    they have (Phi = 0.75's first seed from size_ratio_6000: 0.4996)."""
    own, relative = committed["own_spin"], committed["relative"]
    for id_, ours, err in ((18, 0.6668, 0.0036), (19, 0.5901, 0.0050), (24, 0.1594, 0.0063)):
        row = _row(own, id_)
        assert row["law"] == "own_spin" and row["scale"] == "6000 N/m, 8 mm, 2 seeds"
        assert row["ours"] == pytest.approx(ours, abs=1e-4)
        assert row["ours_err"] == pytest.approx(err, abs=1e-4)
    # the middle ratios (size_ratio_6000) as their cases finish
    for id_ in range(19, 24):
        row = _row(own, id_)
        if row["law"] == "own_spin":
            assert row["scale"].startswith("6000 N/m, 8 mm")
        else:
            assert row["law"] == "" and row["ours"] == _row(relative, id_)["ours"]
    # Phi = 0.75: the mean of size_ratio_6000's finished seeds (0.4996 for seed 0), read here
    # straight from its committed table
    table = pd.read_csv(ROOT / "reproduction/results/size_ratio_6000/results.csv")
    done = table[(table["status"] == "complete") & (table["mixture.r_small"] == 0.001125)]
    assert 0.4996 in done["q_inf"].round(4).tolist()
    assert _row(own, 20)["ours"] == pytest.approx(done["q_inf"].mean(), abs=1e-9)
    assert _row(own, 20)["seeds"] == len(done)
    stiff = {id_ for id_ in range(18, 25) if _row(own, id_)["law"] == "own_spin"}
    for id_ in (25, 26):  # the fit: at 6000 N/m only once all seven points are
        assert (_row(own, id_)["law"] == "own_spin") == (len(stiff) == 7)


def test_rows_carry_their_scale(committed):
    table = committed["relative"]
    assert _row(table, 1)["scale"] == "6000 N/m, 8 mm, 3 seeds"
    assert _row(table, 18)["scale"] == "600 N/m, 8 mm, 2 seeds"
    assert _row(table, 39)["L_mm"] == "25"  # the 1.5 mm beads run in the paper's drum length
    assert _row(table, 1)["paper"] == 0.644 and _row(table, 1)["paper_err"] == 0.040
    assert _row(table, 4)["paper"] == pytest.approx(10.6, abs=0.05)  # 2 pi n_c / Omega
    assert _row(table, 7)["paper"] == pytest.approx(0.125)  # 2 R / (2.56 s - pi / Omega)


def test_the_tolerance_rule():
    # the paper's error bar: its edge is inside, just beyond is outside
    tol = score.tolerance(0.644, 0.040, "q")
    assert tol == 0.040
    assert score.is_inside(0.684, 0.644, tol) and score.is_inside(0.604, 0.644, tol)
    assert not score.is_inside(0.6841, 0.644, tol) and not score.is_inside(0.6039, 0.644, tol)
    # no error bar: 0.06 in q, 0.1 in the filling fraction, 10 % for everything else
    assert score.tolerance(0.5, math.nan, "q") == 0.06
    assert score.is_inside(0.56, 0.5, 0.06) and not score.is_inside(0.5601, 0.5, 0.06)
    assert score.tolerance(0.657, math.nan, "fill") == 0.1
    tol = score.tolerance(20.0, math.nan, "time")
    assert tol == pytest.approx(2.0)
    assert score.is_inside(22.0, 20.0, tol) and score.is_inside(18.0, 20.0, tol)
    assert not score.is_inside(22.01, 20.0, tol)
    assert not score.is_inside(math.nan, 20.0, tol)  # not run: outside


def test_the_seed_spread_does_not_widen_the_tolerance():
    ours = score.Value(0.70, 0.10, 3, "spread")
    row = score.scored_row(1, "Fig. 3", "q_inf", 0.644, 0.040, "q", ours, ours, goal=True)
    assert not row["inside"] and not row["inside_by_f"]
    assert row["ours_text"] == "0.700 +- 0.100" and row["paper_text"] == "0.644 +- 0.040"
    one = score.scored_row(
        2, "Fig. 3", "q_inf", 0.644, 0.040, "q", score.Value(0.66, 0.003, 1, "fit"), goal=True
    )
    assert one["inside"] and one["ours_text"] == "0.660 [0.003]"


def test_missing_tables_are_not_run(tmp_path, capsys):
    results = tmp_path / "results"
    source = ROOT / "reproduction" / "results"
    shutil.copytree(source / "time_series", results / "time_series")
    (results / "split").mkdir()  # a figure directory without its results.csv
    shutil.copy(source / "split" / "drum.rpm=15__seed=0.series.csv", results / "split")
    tables = score.main(["--results", str(results)])
    assert "not run" in capsys.readouterr().out
    for table in tables.values():
        assert len(table) == 44 and int(table["goal"].sum()) == 33
        ran = table["figure"].isin(["Fig. 3", "Fig. 4"])
        assert (table.loc[~ran, "ours_text"] == "not run").all()
        assert not table.loc[~ran, "inside"].any() and not table.loc[~ran, "inside_by_f"].any()
        assert table.loc[~ran, "seeds"].eq(0).all()
        assert _row(table, 1)["ours"] == pytest.approx(0.583, abs=5e-4)


def test_every_row_outside_has_its_measured_cause(committed):
    """causes.toml names a cause (measured, ruled out, or the sweep that measures it) for every
    row of the committed tables that lies outside, and its evidence files exist."""
    for law, table in committed.items():
        outside = table[~table["inside"]]
        assert len(outside) > 0
        assert (outside["cause_status"] != "none").all(), (law, list(outside["id"]))
        assert outside["cause_status"].isin(score.CAUSE_STATUSES).all()
        assert (table.loc[table["inside"], "cause"] == "").all()  # nothing printed for inside
    for entry in score.load_causes():
        assert entry["evidence"], entry["ids"]
        for path in entry["evidence"]:
            assert (ROOT / path).exists(), (entry["ids"], path)
    # the own-spin table's row 2 has its own entry, not the relative law's
    own_t_c = _row(committed["own_spin"], 2)
    assert not own_t_c["inside"] and "5.61 s over two seeds" in own_t_c["cause"]


def test_causes_are_printed_and_a_row_without_one_says_so(tmp_path, capsys):
    causes = tmp_path / "causes.toml"
    causes.write_text(
        '[[entry]]\nids = [13]\nstatus = "measured"\ncause = """the wall\n  layer"""\n'
        'evidence = ["docs/reproduction.md"]\n'
    )
    tables = score.score_tables(causes=causes)
    table = tables["relative"]
    assert _row(table, 13)["cause"] == "the wall layer"  # whitespace folded
    assert _row(table, 10)["cause_status"] == "none" and _row(table, 10)["cause"] == ""
    text = score.render(tables)
    assert "[measured]: the wall layer" in text
    assert "[none]: no cause measured yet" in text
    assert score.load_causes(tmp_path / "absent.toml") == []


@pytest.mark.parametrize(
    ("entry", "words"),
    [
        ('ids = [45]\nstatus = "measured"\ncause = "x"', "ids must be row numbers 1-44"),
        ('ids = []\nstatus = "measured"\ncause = "x"', "ids must be row numbers"),
        ('ids = [3]\nstatus = "guessed"\ncause = "x"', "status must be one of"),
        ('ids = [3]\nstatus = "measured"\nlaw = "hertz"\ncause = "x"', "law must be one of"),
        ('ids = [3]\nstatus = "measured"\ncause = "  "', "no cause"),
    ],
)
def test_a_malformed_cause_is_refused_by_name(tmp_path, entry, words):
    causes = tmp_path / "causes.toml"
    causes.write_text("[[entry]]\nids = [1]\nstatus = \"measuring\"\ncause = \"ok\"\n\n"
                      f"[[entry]]\n{entry}\n")  # fmt: skip
    with pytest.raises(ValueError, match="entry 2") as err:
        score.load_causes(causes)
    assert words in str(err.value)


def _with_table(tmp_path: Path, figure: str, row_of) -> Path:
    """The committed tables plus a results table of ``figure`` whose finished cases are those
    for which ``row_of(case config)`` gives a dict of columns (None: not run)."""
    results = tmp_path / "results"
    shutil.copytree(ROOT / "reproduction" / "results", results)
    spec = sweeps.load_sweep(ROOT / "reproduction" / "figures" / f"{figure}.toml")
    rows = []
    for case in spec.cases:
        row = row_of(case.config)
        if row is not None:
            rows.append({"case": case.name, "seed": case.config.seed, "status": "complete", **row})
    (results / figure).mkdir(exist_ok=True)
    pd.DataFrame(rows).to_csv(results / figure / "results.csv", index=False)
    return results


def _with_filling_6000(tmp_path: Path, q_by_case: dict[tuple[float, int], float]) -> Path:
    """The committed tables plus a filling_6000 table whose finished cases (nominal fill,
    seed) have the q_inf given (and q_inf_by_f 0.1 lower, the fill 0.002 below nominal)."""

    def row_of(config):
        q = q_by_case.get((config.fill.filling_fraction, config.seed))
        if q is None:
            return None
        return {"filling_fraction": config.fill.filling_fraction - 0.002, "q_inf": q,
                "q_inf_err": 0.003, "q_inf_by_f": q - 0.1, "q_inf_by_f_err": 0.004}  # fmt: skip

    return _with_table(tmp_path, "filling_6000", row_of)


def test_the_own_spin_table_scores_fig_5_at_6000_n_per_m_once_its_peak_has_run(tmp_path):
    """Rows 8-10 (Fig. 5, r = 0.75 mm) with the own-spin law: from filling_6000 (with scale's
    50 % case) once the paper's peak fill and both neighbours have run, the lowest fill once
    it has; until then the relative law's 600 N/m runs; the relative table never changes."""
    base = score.score_tables()
    only_peak = score.score_tables(_with_filling_6000(tmp_path / "a", {(0.664, 0): 0.9}))
    for id_ in (8, 9, 10):
        assert _row(only_peak["own_spin"], id_)["ours"] == _row(base["own_spin"], id_)["ours"]
        assert _row(only_peak["own_spin"], id_)["law"] == ""
    q = {(0.55, 0): 0.80, (0.664, 0): 0.90, (0.664, 1): 0.92, (0.797, 0): 0.85}
    peak = score.score_tables(_with_filling_6000(tmp_path / "b", q))
    own = peak["own_spin"]
    best, where = _row(own, 8), _row(own, 9)
    assert best["law"] == "own_spin" and best["seeds"] == 2
    assert best["ours"] == pytest.approx(0.91)
    assert best["ours_err"] == pytest.approx(0.02**0.5 / 10)  # the two seeds' spread
    assert best["ours_by_f"] == pytest.approx(0.81)
    assert best["inside"]  # 0.91 against the paper's 0.919 +- 0.100
    assert best["scale"] == "6000 N/m, 8 mm, 2 seeds"
    assert where["law"] == "own_spin" and where["ours"] == pytest.approx(0.662)
    unchanged = _row(own, 10)  # 9 % has not run at 6000 N/m
    assert unchanged["law"] == "" and unchanged["ours"] == _row(base["own_spin"], 10)["ours"]
    for id_ in (8, 9, 10):
        assert _row(peak["relative"], id_)["ours"] == _row(base["relative"], id_)["ours"]
    low = score.score_tables(_with_filling_6000(tmp_path / "c", {**q, (0.09, 0): 0.015}))
    row = _row(low["own_spin"], 10)
    assert row["law"] == "own_spin" and row["ours"] == pytest.approx(0.015)
    assert row["inside"]  # against the paper's 0.001 +- 0.020


def test_the_own_spin_table_scores_the_split_drum_in_the_papers_drum_where_it_has_run(tmp_path):
    """Rows 27-32 with the own-spin law: from scale_split's 4420 beads in 25 mm, per direction
    (counter-clockwise: rows 27, 29-32; clockwise: row 28), once that direction has run there;
    the 8 mm cases of scale_split never enter, and the relative table never changes."""
    base = score.score_tables()

    def row_of(config):
        if config.drum.length != 0.025:  # the 8 mm cases: far off, so that a leak would show
            return {"centroid_period": 9.0, "centroid_t_c": 99.0, "stretched_t_c": 99.0,
                    "stretched_beta": 0.1, "centroid_distance_final": 0.01}  # fmt: skip
        if config.drum.rpm < 0 or config.contact.k_n != 6000.0:
            return None  # clockwise has not run, nor the paper's 6e4 N/m
        return {"centroid_period": 2.40 + 0.02 * config.seed, "centroid_t_c": 21.0,
                "stretched_t_c": 15.0 - config.seed, "stretched_beta": 0.86,
                "centroid_distance_final": 2.3e-3}  # fmt: skip

    tables = score.score_tables(_with_table(tmp_path, "scale_split", row_of))
    own = tables["own_spin"]
    for id_, ours, err in ((27, 2.41, 0.02 / 2**0.5), (29, 21.0, 0.0), (30, 14.5, 0.5**0.5),
                           (31, 0.86, 0.0), (32, 2.3, 0.0)):  # fmt: skip
        row = _row(own, id_)
        assert row["law"] == "own_spin" and row["seeds"] == 2, id_
        assert row["scale"] == "6000 N/m, 25 mm, 2 seeds"
        assert row["ours"] == pytest.approx(ours)
        assert row["ours_err"] == pytest.approx(err, abs=1e-12)
    assert _row(own, 30)["inside"] and _row(own, 31)["inside"]  # 14.5 s, 0.86: in the paper's bars
    clockwise = _row(own, 28)
    assert clockwise["law"] == "" and clockwise["ours"] == _row(base["own_spin"], 28)["ours"]
    for id_ in range(27, 33):
        assert _row(tables["relative"], id_)["ours"] == _row(base["relative"], id_)["ours"]


def test_the_papers_drum_is_scored_at_the_papers_stiffness_in_each_direction_once_run(tmp_path):
    """Rows 27-32 with the own-spin law read, per direction, the stiffest k_n that has run in
    the paper's drum: counter-clockwise the paper's 6e4 N/m (one seed) over 6000 N/m (two),
    clockwise 6000 N/m while 6e4 N/m has not run there."""

    def row_of(config):
        if config.drum.length != 0.025:
            return None
        stiff = config.contact.k_n == 6.0e4
        if config.drum.rpm < 0 and stiff:
            return None
        t_c = 20.5 if stiff else 30.0 + config.seed
        beta = 0.87 if stiff else 0.5
        return {"centroid_period": 2.48, "centroid_t_c": t_c, "stretched_t_c": t_c - 5.0,
                "stretched_beta": beta, "centroid_distance_final": 2.2e-3}  # fmt: skip

    own = score.score_tables(_with_table(tmp_path, "scale_split", row_of))["own_spin"]
    for id_, ours in ((29, 20.5), (30, 15.5), (31, 0.87)):
        row = _row(own, id_)
        assert row["scale"] == "60000 N/m, 25 mm, 1 seed", id_
        assert row["ours"] == pytest.approx(ours) and row["inside"], id_
    clockwise = _row(own, 28)
    assert clockwise["law"] == "own_spin" and clockwise["scale"] == "6000 N/m, 25 mm, 2 seeds"
    assert clockwise["ours"] == pytest.approx(30.5) and not clockwise["inside"]


def test_the_own_spin_table_scores_fig_12s_small_beads_in_the_papers_drum_where_both_ran(tmp_path):
    """Rows 33-38 with the own-spin law: the 1.0 mm beads from repose_length (25 mm) at each mu
    where r0 = 0 and 0.05 mm have both run there; elsewhere the 8 mm slab's runs; the relative
    table and the 1.5 mm rows never change."""
    base = score.score_tables()

    def row_of(config):
        if config.contact.mu == 0.3 and config.contact.rolling_r0 > 0:
            return None  # mu = 0.3 has run only at r0 = 0: it keeps the slab's pair
        return {"contact.mu": config.contact.mu, "contact.rolling_r0": config.contact.rolling_r0,
                "angle_of_repose": 20.0 + 10.0 * config.contact.mu
                + 1e5 * config.contact.rolling_r0, "angle_of_repose_err": 0.1}  # fmt: skip

    tables = score.score_tables(_with_table(tmp_path, "repose_length", row_of))
    own = tables["own_spin"]
    for id_, angle in ((33, 21.0), (35, 22.0)):
        row, rise = _row(own, id_), _row(own, id_ + 1)
        assert row["ours"] == pytest.approx(angle) and rise["ours"] == pytest.approx(5.0)
        assert row["scale"] == rise["scale"] == "6000 N/m, 25 mm, 1 seed"
    # mu = 0.3: the slab's r0 = 0 run (the relative table's) and its own-spin rise (6.61 deg)
    assert _row(own, 37)["ours"] == _row(base["relative"], 37)["ours"]
    assert _row(own, 38)["ours"] == pytest.approx(6.61, abs=0.005)
    assert _row(own, 37)["scale"] == _row(own, 38)["scale"] == "6000 N/m, 8 mm, 1 seed"
    for id_ in range(39, 45):
        assert _row(own, id_)["ours"] == _row(base["own_spin"], id_)["ours"], id_
    for id_ in range(33, 45):
        assert _row(tables["relative"], id_)["ours"] == _row(base["relative"], id_)["ours"], id_
