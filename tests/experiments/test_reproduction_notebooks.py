"""The reproduction's notebooks (every notebook in notebooks/ but the quickstart): each runs
against the committed tables of reproduction/ and every cell that draws a figure shows it as an
image; they are stored without outputs. One of them also runs against the tables of a tiny fresh
sweep (exported by reproduction/run_figure.py), which it must draw. And the exports themselves:
the tables of finished cases, ``--export-only``, and the snapshots of split starts."""

from __future__ import annotations

import copy
import re
import shutil
from pathlib import Path

import h5py
import nbformat
import numpy as np
import pandas as pd
import pytest
from nbclient import NotebookClient

import tumbler
from reproduction_scripts import load_script
from subprocess_env import python_path
from tumbler import sweeps
from tumbler.io import Trajectory
from tumbler.io.locking import OutputLock

from .conftest import small_config

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted(p for p in (ROOT / "notebooks").glob("*.ipynb") if p.stem != "quickstart")


run_figure = load_script("run_figure")
figure_data = load_script("figure_data")
cost = load_script("cost")


def execute(path: Path, tmp_path: Path, monkeypatch, results: Path | None = None):
    """The executed notebook (run in tmp_path, headless, against ROOT's tables or ``results``)."""
    monkeypatch.setenv("TUMBLER_REPO", str(ROOT))
    if results is None:
        monkeypatch.delenv("TUMBLER_RESULTS", raising=False)
    else:
        monkeypatch.setenv("TUMBLER_RESULTS", str(results))
    monkeypatch.setenv("PYTHONPATH", python_path())
    monkeypatch.setenv("MPLBACKEND", "Agg")  # what a headless run has; the notebook must cope
    # mixing_indices.ipynb runs a drum of its own: a small one, for a fraction of a second
    monkeypatch.setenv("TUMBLER_MIXING_DRUM", "0.03")
    monkeypatch.setenv("TUMBLER_MIXING_DURATION", "0.6")
    nb = nbformat.read(path, as_version=4)
    NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    return nb


def check_figures(nb, name: str) -> None:
    figure_cells = [c for c in nb.cells if c.cell_type == "code" and "plt.show()" in c.source]
    assert figure_cells, f"{name} draws no figure"
    for cell in figure_cells:
        images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
        assert images, f"{name}: a figure cell shows no image:\n{cell.source[:200]}"
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            assert o.get("output_type") != "error", o


def printed(nb) -> str:
    return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.outputs if o.get("output_type") == "stream")  # fmt: skip


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_stored_without_outputs(path):
    for cell in nbformat.read(path, as_version=4).cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, path.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_every_figure_cell_shows_an_image(path, tmp_path, monkeypatch):
    check_figures(execute(path, tmp_path, monkeypatch), path.name)


# --------------------------------------------------------------------------- a tiny fresh sweep
#: Two cases of the time_series figure (the same case names: 50 % fill, seeds 0 and 1) in a
#: tiny soft drum: D = 3 cm, L = 8 mm, k_n = 200 N/m, ~280 beads, 0.4 s of rotation.
TINY_TIME_SERIES = """
name = "time_series"
base = "quick"
analyses = ["saturation", "spectrum", "angle_of_repose", "flowing_layer"]
[set]
"drum.diameter" = 0.03
"run.duration" = 0.4
"run.sample_interval" = 0.04
"settle.max_time" = 0.3
[vary]
"fill.filling_fraction" = [0.5]
seed = [0, 1]
"""


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    """(sweep, work directory, results root, paths written) of the tiny time_series sweep, its
    tables exported by run_figure.export_figure into <results root>/time_series/."""
    pytest.importorskip("distributed")
    base = tmp_path_factory.mktemp("tiny_sweep")
    (base / "figures").mkdir()
    sweep_file = base / "figures" / "time_series.toml"
    sweep_file.write_text(TINY_TIME_SERIES)
    spec = sweeps.load_sweep(sweep_file)
    work = base / "work" / "time_series"
    tumbler.sweep(spec, work, workers=1, progress=False)
    results = base / "results"
    written = run_figure.export_figure(spec, work, results / "time_series")
    return spec, work, results, written


def test_export_figure_writes_the_tables_of_the_finished_cases(tiny_sweep):
    spec, work, results, written = tiny_sweep
    out = results / "time_series"
    table = pd.read_csv(out / "results.csv")
    assert list(table["case"]) == [c.name for c in spec.cases]
    assert (table["status"] == "complete").all()
    assert list(table["fill.filling_fraction"]) == [0.5, 0.5] and list(table["seed"]) == [0, 1]
    assert {"q_inf", "t_c", "residual_period", "mean_velocity", "n_particles"} <= set(table)
    names = {p.name for p in written}
    for case in spec.cases:
        assert {f"{case.name}.series.csv", f"{case.name}.shells.csv"} <= names
        assert f"{case.name}.snapshots.csv" not in names  # a mixed start has none
        series = pd.read_csv(out / f"{case.name}.series.csv")
        with Trajectory(work / f"{case.name}.h5") as tr:
            t, q = tr.observable("q")
        np.testing.assert_allclose(series["t_s"], t, rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(series["q"], q, rtol=1e-5, atol=1e-9)
        shells = pd.read_csv(out / f"{case.name}.shells.csv")
        assert len(shells) == case.config.run.n_shells
        filled = shells["total"] > 0
        np.testing.assert_allclose(
            shells["small"][filled] + shells["large"][filled], shells["total"][filled], rtol=1e-4
        )


def test_export_only_rebuilds_the_same_tables(tiny_sweep, tmp_path, monkeypatch):
    spec, work, results, written = tiny_sweep
    monkeypatch.setattr(run_figure, "FIGURES", work.parents[1] / "figures")
    monkeypatch.setattr(run_figure, "RESULTS", tmp_path)
    assert run_figure.main(["time_series", "--export-only", "--workdir", str(work.parent)]) == 0
    for path in written:
        again = tmp_path / "time_series" / path.name
        assert again.read_text() == path.read_text(), path.name
    assert sorted(p.name for p in (tmp_path / "time_series").iterdir()) == sorted(
        p.name for p in written
    )


def test_committed_tables_stand_in_for_a_lost_work_directory(
    tiny_sweep, tmp_path, monkeypatch, capsys
):
    """A new machine: the committed tables are there, the work directory holds only seed 0's
    file and record. Nothing runs, seed 1 keeps its committed row and every table is
    unchanged."""
    spec, work, results, _ = tiny_sweep
    out = tmp_path / "time_series"
    shutil.copytree(results / "time_series", out)
    before = {p.name: p.read_text() for p in out.iterdir()}
    assert {f"{c.name}.config.toml" for c in spec.cases} <= set(before)
    new_work = tmp_path / "new_machine" / "time_series"
    new_work.mkdir(parents=True)
    seed0, seed1 = spec.cases
    for suffix in (".h5", ".json"):
        shutil.copyfile(work / f"{seed0.name}{suffix}", new_work / f"{seed0.name}{suffix}")
    monkeypatch.setattr(run_figure, "FIGURES", work.parents[1] / "figures")
    monkeypatch.setattr(run_figure, "RESULTS", tmp_path)
    assert run_figure.main(["time_series", "--workdir", str(new_work.parent)]) == 0
    assert "1 of 2 cases kept from the committed tables" in capsys.readouterr().out
    assert not (new_work / f"{seed1.name}.h5").exists()  # not run again
    after = {p.name: p.read_text() for p in out.iterdir()}
    assert set(after) == set(before) | {"sweep.toml"}
    for name, text in before.items():
        assert after[name] == text, name
    table = pd.read_csv(out / "results.csv")
    assert list(table["status"]) == ["complete", "complete"]
    assert table["q_inf"].notna().all()


def test_committed_tables_of_another_config_do_not_stand(tiny_sweep, tmp_path, capsys):
    spec, _, results, _ = tiny_sweep
    out = tmp_path / "time_series"
    shutil.copytree(results / "time_series", out)
    seed0, seed1 = spec.cases
    assert sorted(run_figure.standing_rows(spec, out)) == [seed0.name, seed1.name]
    # Seed 0's run was made with another stiffness: its config file says so.
    config = out / f"{seed0.name}.config.toml"
    edited, n = re.subn(r"(?m)^k_n = .*$", "k_n = 1234.5", config.read_text())
    assert n == 1
    config.write_text(edited)
    # Seed 1's tables are older than the config files: its bead count and duration decide.
    (out / f"{seed1.name}.config.toml").unlink()
    assert sorted(run_figure.standing_rows(spec, out)) == [seed1.name]
    assert "k_n: 1234.5 in the file" in capsys.readouterr().err
    table = pd.read_csv(out / "results.csv")
    table.loc[table["case"] == seed1.name, "n_particles"] += 1
    table.to_csv(out / "results.csv", index=False)
    assert run_figure.standing_rows(spec, out) == {}
    assert "beads in the table" in capsys.readouterr().err
    table.loc[table["case"] == seed1.name, "n_particles"] -= 1
    table.loc[table["case"] == seed1.name, "duration"] += 1.0
    table.to_csv(out / "results.csv", index=False)
    assert run_figure.standing_rows(spec, out) == {}
    assert "s run in the table" in capsys.readouterr().err


def test_reuse_adopts_only_finished_runs_of_the_same_config(tiny_sweep, tmp_path):
    spec, work, _, _ = tiny_sweep
    source = tmp_path / "calibration"
    source.mkdir()
    seed0, seed1 = (work / f"{c.name}.h5" for c in spec.cases)
    shutil.copyfile(seed0, source / "run_a.h5")  # the case's config: adopted
    # Another seed's file under a name that is not a case of this sweep, and one whose config
    # differs from every case (its k_n edited): the first is adopted as seed 1, the second not.
    shutil.copyfile(seed1, source / "other.h5")
    shutil.copyfile(seed1, source / "stiffer.h5")
    with h5py.File(source / "stiffer.h5", "r+") as f:
        text = str(f["parameters"].attrs["config_toml"])
        edited, n = re.subn(r"(?m)^k_n = .*$", "k_n = 1234.5", text)
        assert n == 1
        f["parameters"].attrs["config_toml"] = edited
    target = tmp_path / "figure"
    adopted = run_figure.adopt_runs(spec, target, source)
    assert sorted(adopted) == sorted(c.name for c in spec.cases)
    for case, original in zip(spec.cases, (seed0, seed1), strict=True):
        assert (target / f"{case.name}.h5").read_bytes() == original.read_bytes()
    assert run_figure.adopt_runs(spec, target, source) == []  # complete already: left alone
    # A sweep over the adopted files runs nothing: both cases are skipped.
    table = tumbler.sweep(spec, target, workers=1, progress=False)
    assert list(table["status"]) == ["complete", "complete"]
    assert list(table["started_as"]) == ["skipped", "skipped"]
    # A case being written is never replaced.
    (target / f"{spec.cases[0].name}.h5").unlink()
    with OutputLock(target / f"{spec.cases[0].name}.h5"):
        assert run_figure.adopt_runs(spec, target, source) == []


def test_reuse_adopts_a_shorter_run_which_the_sweep_extends_to_the_same_result(
    tiny_sweep, tmp_path
):
    spec, work, _, _ = tiny_sweep
    case = spec.cases[0]
    short = copy.deepcopy(case.config)
    short.run.duration = 0.2  # half the case's run
    source = tmp_path / "short"
    experiment = tumbler.from_config(short, threads=1)
    experiment.settle()
    experiment.run(output=source / "half.h5", progress=False)
    target = tmp_path / "figure"
    assert run_figure.adopt_runs(spec, target, source) == [case.name]
    table = tumbler.sweep(spec, target, workers=1, progress=False)
    assert table.loc[table["case"] == case.name, "started_as"].item() == "resumed"
    with (
        Trajectory(target / f"{case.name}.h5") as ours,
        Trajectory(work / f"{case.name}.h5") as ref,
    ):
        assert ours.status == "complete"
        t, q = ours.observable("q")
        t_ref, q_ref = ref.observable("q")
        np.testing.assert_array_equal(t, t_ref)
        np.testing.assert_array_equal(q, q_ref)  # the sweep's own run, bitwise


def test_q_time_series_notebook_draws_a_fresh_sweep(tiny_sweep, tmp_path, monkeypatch):
    _, _, results, _ = tiny_sweep
    path = ROOT / "notebooks" / "fig_q_time_series.ipynb"
    nb = execute(path, tmp_path, monkeypatch, results=results)
    check_figures(nb, path.name)
    text = printed(nb)
    planned = len(sweeps.load_sweep(ROOT / "reproduction" / "figures" / "time_series.toml"))
    assert f"time_series: 2 of {planned} cases finished [{results / 'time_series'}]" in text
    assert "drew 2 of our q(t) series" in text
    assert re.search(r"finished cases: \d+(-\d+)? beads, 0.4 s recorded", text)


# --------------------------------------------------------------------------- split snapshots
def test_snapshot_frames_are_the_nearest_reached_times():
    frames = np.arange(0, 601) * 0.1  # a 60 s run with a frame every 0.1 s
    assert run_figure.snapshot_frames(frames) == [0, 16, 28, 53, 78, 562]
    assert run_figure.snapshot_frames(frames[:51]) == [0, 16, 28]  # 5 s: the later ones left out
    assert run_figure.snapshot_frames(frames[:51], (0.0, 0.04, 5.04)) == [0, 50]  # no repeats
    assert run_figure.snapshot_frames(np.zeros(0)) == []


def test_split_start_exports_its_snapshots(tmp_path):
    h5 = tmp_path / "split.h5"
    experiment = tumbler.from_config(small_config(arrangement="split"), threads=1)
    experiment.settle(max_time=0.2)
    experiment.run(0.2, sample_interval=0.02, output=h5, progress=False)
    written = run_figure.export_case(
        h5, tmp_path / "out", "split", snapshot_times=(0.0, 0.1, 0.16, 5.0)
    )
    assert {p.name for p in written} >= {"split.centroids.csv", "split.snapshots.csv"}
    snaps = pd.read_csv(tmp_path / "out" / "split.snapshots.csv")
    assert list(snaps.columns) == ["t_s", "id", "x_m", "y_m", "z_m", "radius_m", "species"]
    with Trajectory(h5) as tr:
        n, t_frames = tr.n_particles, tr.frame_times
        picked = [int(np.argmin(abs(t_frames - t))) for t in (0.0, 0.1, 0.16)]  # 5 s: not reached
        assert len(snaps) == n * len(picked)
        for k, (t, frame) in zip(picked, snaps.groupby("t_s", sort=True), strict=True):
            assert t == pytest.approx(t_frames[k], abs=1e-6)
            assert list(frame["id"]) == list(range(n))
            np.testing.assert_array_equal(frame["species"], tr.species)
            np.testing.assert_allclose(frame["radius_m"], tr.radii, rtol=1e-5)
            np.testing.assert_allclose(
                frame[["x_m", "y_m", "z_m"]], tr.position(k), rtol=1e-5, atol=1e-8
            )
        assert set(tr.species) == {0, 1}


# --------------------------------------------------------------------------- figure_data
def test_over_seeds_and_uniform_times():
    fd = figure_data
    rows = pd.DataFrame(
        {
            "fill": [0.5, 0.5, 0.5, 0.8],
            "seed": [0, 1, 2, 0],
            "q_inf": [0.6, 0.7, np.nan, 0.4],
            "t_c": [6.0, 8.0, 7.0, 9.0],
        }
    )
    m = fd.over_seeds(rows, ["fill"], ["q_inf", "t_c"]).set_index("fill")
    assert m.loc[0.5, "q_inf"] == pytest.approx(0.65)
    assert m.loc[0.5, "q_inf_spread"] == pytest.approx(np.std([0.6, 0.7], ddof=1))
    assert m.loc[0.5, "n"] == 2  # the NaN seed is not counted
    assert m.loc[0.5, "t_c_spread"] == pytest.approx(1.0)
    assert m.loc[0.8, "t_c"] == 9.0 and np.isnan(m.loc[0.8, "t_c_spread"])
    rows["q_inf_err"] = [0.01, 0.03, 0.02, 0.005]
    m = fd.over_seeds(rows, ["fill"], ["q_inf", "q_inf_err"])
    # two seeds at 0.5: their spread; one seed at 0.8: its fit's error
    np.testing.assert_allclose(fd.error_bar(m, "q_inf"), [np.std([0.6, 0.7], ddof=1), 0.005])
    exact = 0.0999801 * np.arange(351)  # samples on whole steps, as a run writes them
    printed = np.array([float(f"{t:.6g}") for t in exact])
    assert np.ptp(np.diff(printed)) > 1e-6 * 0.1  # what fluctuation_spectrum would refuse
    grid = fd.uniform_times(printed)
    assert np.ptp(np.diff(grid)) < 1e-12  # uniform
    np.testing.assert_allclose(grid, exact, rtol=0, atol=2e-5)  # within the printed digits
    with pytest.raises(ValueError, match="not uniformly spaced"):
        fd.uniform_times(np.r_[0.0, 0.1, 0.3, 0.4])


# --------------------------------------------------------------------------- cost
def test_cost_counts_measured_runs_and_projects_the_rest_at_the_measured_rate():
    def case(figure, k_n, steps, status="", started="", wall=np.nan, rate=np.nan, cpu=np.nan):
        return {"figure": figure, "case": f"{figure}{steps}", "k_n": k_n, "length": 0.008,
                "n_particles": 1000, "rotation_particle_steps": steps, "status": status,
                "started_as": started, "wall_time_s": wall, "cpu_time_s": cpu,
                "particle_steps_per_second": rate}  # fmt: skip

    rows = [
        case("a", 6000.0, 1e10, "complete", "new", 1200.0, 1e7),  # measured: its wall time
        case("a", 6000.0, 2e10, "complete", "resumed", 300.0, 3e7),  # partial wall time
        case("a", 6000.0, 4e10),  # unfinished
        case("b", 600.0, 2e10, "complete", "skipped"),  # adopted: no rate of its own
        case("b", 600.0, 2e10),
    ]
    table = pd.DataFrame(rows)
    out = cost.cost([table[table.figure == "a"], table[table.figure == "b"]]).set_index("figure")
    rate_a = 2e7  # the median of the finished cases' rates (1e7, 3e7)
    assert out.loc["a", "rate [particle-steps/s]"] == pytest.approx(rate_a)
    assert out.loc["a", "CPU h measured"] == pytest.approx(1200.0 / 3600)
    here_a = 1200.0 + 2e10 / rate_a + 4e10 / rate_a
    assert out.loc["a", "CPU h here (projected)"] == pytest.approx(here_a / 3600)
    assert out.loc["a", "CPU h still to run"] == pytest.approx(4e10 / rate_a / 3600)
    # figure b has no rate at its k_n: the median over all finished cases with one
    assert out.loc["b", "rate [particle-steps/s]"] == pytest.approx(2e7)
    paper_b = 2 * 2e10 / 2e7 * (0.025 / 0.008) * np.sqrt(6e4 / 600.0)
    assert out.loc["b", "CPU h at paper scale"] == pytest.approx(paper_b / 3600)
    assert (out["finished"] == [2, 1]).all()
    # a case that shared its core (wall 1.5x its CPU time) counts its CPU time, and its rate
    # per CPU second
    shared = pd.DataFrame(
        [case("c", 6000.0, 1e10, "complete", "new", 1500.0, 1e7, 1000.0), case("c", 6000.0, 3e10)]
    )
    out_c = cost.cost([shared]).set_index("figure")
    assert out_c.loc["c", "CPU h measured"] == pytest.approx(1000.0 / 3600)
    assert out_c.loc["c", "rate [particle-steps/s]"] == pytest.approx(1.5e7)
    assert out_c.loc["c", "CPU h still to run"] == pytest.approx(3e10 / 1.5e7 / 3600)
    lines = cost.markdown(out.reset_index()).splitlines()
    assert lines[0].startswith("| figure | cases | finished |") and len(lines) == 4
    assert lines[2].startswith("| a | 3 | 2 | 6e+03 | 8 | 2e+07 |")  # L [mm]: its drums' lengths


def test_cost_counts_each_case_as_the_sweep_plan_does_without_filling_it():
    """figure_cases takes the particles and dt from the configs (no bed is filled, so the
    whole figure set costs in seconds); they are what tumbler sweep --plan finds by filling."""
    import dataclasses

    from tumbler import sweeps

    for name in ("split", "scale"):
        table = cost.figure_cases(name).set_index("case")
        spec = sweeps.load_sweep(ROOT / "reproduction" / "figures" / f"{name}.toml")
        picked = spec.cases[:: max(1, len(spec.cases) // 4)]
        planned = sweeps.plan(dataclasses.replace(spec, cases=picked), measure_seconds=0)
        for row in planned.itertuples():
            cfg = next(c.config for c in picked if c.name == row.case)
            assert table.loc[row.case, "n_particles"] == row.n_particles
            expected = row.n_particles * cfg.run.duration / row.dt
            assert table.loc[row.case, "rotation_particle_steps"] == pytest.approx(expected)
