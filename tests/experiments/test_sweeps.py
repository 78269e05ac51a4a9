"""Sweeps (tumbler.sweeps, ``tumbler sweep``): the sweep file, a LocalCluster sweep of tiny
drums, rerun and resume, a failing case, a worker killed mid-case, an external scheduler, the
directory lock and the cost plan."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest

pytest.importorskip("distributed")

import tumbler  # noqa: E402
from subprocess_env import lines_within, subprocess_env  # noqa: E402
from tumbler import sweeps  # noqa: E402
from tumbler.io import Trajectory  # noqa: E402

#: A tiny drum: D = 4 cm, L = 8 mm, k_n = 200 N/m, ~400-490 beads, 0.5 s of rotation.
TINY = """
name = "tiny"
base = "quick"
[set]
"drum.diameter" = 0.04
"run.duration" = {duration}
"run.sample_interval" = 0.05
"settle.max_time" = 0.4
"""


def write_sweep(tmp_path: Path, body: str, duration: float = 0.5, name: str = "s.toml") -> Path:
    """TINY + body; top-level keys of the body (before its first table) go before TINY."""
    path = tmp_path / name
    head, sep, rest = body.partition("\n[")
    if body.startswith("["):
        head, rest = "", body
    else:
        rest = sep.lstrip("\n") + rest
    path.write_text(head + "\n" + TINY.format(duration=duration) + rest)
    return path


FOUR = """
[vary]
"fill.filling_fraction" = [0.4, 0.5]
seed = [1, 2]
"""
TIMING = ["wall_time_s", "cpu_time_s", "particle_steps_per_second"]
#: The refusal of dt = 1e-3 s in the tiny drum (the engine's words, or the config's).
UNSAFE = r"dt = 0\.001 s is unsafe: it must be <= contact.time / 5 = 0\.000101[89]"


def cli(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tumbler.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env=subprocess_env())  # fmt: skip


# --------------------------------------------------------------------------- the file
def test_vary_is_the_product_and_cases_combine_with_it(tmp_path):
    spec = sweeps.load_sweep(write_sweep(tmp_path, """
[vary]
"fill.filling_fraction" = [0.3, 0.5, 0.7]
seed = [0, 1]
[[cases]]
"mixture.r_small" = 0.75e-3
[[cases]]
"mixture.r_small" = 1.25e-3
"drum.rpm" = -15.0
"""))  # fmt: skip
    assert len(spec) == 12
    names = [c.name for c in spec.cases]
    assert len(set(names)) == 12
    first = spec.cases[0]
    assert first.parameters == {"mixture.r_small": 0.75e-3, "fill.filling_fraction": 0.3, "seed": 0}
    assert first.config.mixture.r_small == 0.75e-3 and first.config.seed == 0
    assert first.config.drum.diameter == 0.04  # [set] reaches every case
    last = spec.cases[-1].config
    assert (last.drum.rpm, last.fill.filling_fraction, last.seed) == (-15.0, 0.7, 1)
    assert spec.varied == ("mixture.r_small", "fill.filling_fraction", "seed", "drum.rpm")


def test_contact_keys_reach_the_contact_law(tmp_path):
    spec = sweeps.load_sweep(write_sweep(tmp_path, """
[vary]
"contact.gamma_s_ratio" = [1.0, 10.0]
"contact.rolling_r0" = [0.0, 2.5e-5]
"""))  # fmt: skip
    c = spec.cases[3].config.contact
    assert (c.gamma_s_ratio, c.rolling_r0) == (10.0, 2.5e-5)


@pytest.mark.parametrize(
    "body, message",
    [
        ('[vary]\n"fill.filing_fraction" = [0.5]\n', "unknown key 'fill.filing_fraction'"),
        ('[vary]\n"pump.rate" = [1]\n', "unknown section in key 'pump.rate'"),
        ('[vary]\nspeed = [1]\n', "unknown key 'speed'"),
        ('[vary]\n"fill.filling_fraction" = [0.5, 1.5]\n',
         r"case fill\.filling_fraction=1\.5: fill\.filling_fraction must be"),
        ('[vary]\n"contact.mu" = [0.2, -0.1]\n', r"case contact\.mu=-0\.1: contact\.mu: mu must"),
        ('[vary]\nseed = [-1]\n', r"case seed=-1: seed must"),
        ('[vary]\n"fill.filling_fraction" = []\n', "empty"),
        ('analyses = ["fourier"]\n', "unknown analysis 'fourier'"),
        ('colour = 1\n', "unknown sweep key 'colour'"),
        ('[[cases]]\nseed = 1\n[[cases]]\nseed = 1\n', "appears twice"),
    ],
)  # fmt: skip
def test_bad_keys_and_values_are_refused_naming_case_and_key(tmp_path, body, message):
    with pytest.raises(sweeps.SweepError, match=message):
        sweeps.load_sweep(write_sweep(tmp_path, body))


def test_base_may_be_a_config_file_next_to_the_sweep(tmp_path):
    cfg = tumbler.presets.quick()
    cfg.drum.rpm = 7.5
    cfg.write_toml(tmp_path / "base.toml")
    (tmp_path / "s.toml").write_text('base = "base.toml"\n[vary]\nseed = [3]\n')
    spec = sweeps.load_sweep(tmp_path / "s.toml")
    assert spec.cases[0].config.drum.rpm == 7.5
    (tmp_path / "t.toml").write_text('base = "nothing.toml"\n')
    with pytest.raises(sweeps.SweepError, match="neither a preset"):
        sweeps.load_sweep(tmp_path / "t.toml")


def test_cli_refuses_a_bad_sweep_before_running(tmp_path):
    path = write_sweep(tmp_path, '[vary]\n"drum.rpn" = [1.0]\n')
    done = cli("sweep", str(path), "-o", str(tmp_path / "out"))
    assert done.returncode == 2, done.stderr
    assert "drum.rpn" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- running
@pytest.fixture(scope="module")
def four_case_sweep(tmp_path_factory):
    """The 4-case sweep run once through the Python API on a 2-worker LocalCluster."""
    tmp = tmp_path_factory.mktemp("sweep4")
    path = write_sweep(tmp, FOUR)
    start = time.perf_counter()
    table = tumbler.sweep(path, tmp / "out", workers=2, progress=False)
    return path, tmp / "out", table, time.perf_counter() - start


def test_a_case_with_a_file_but_no_record_says_what_its_file_is(four_case_sweep, tmp_path):
    """A case under way (or killed) has a file and no record yet: the table must not call it
    "not run" while it shows the observables of the part written so far."""
    path, out, table, _ = four_case_sweep
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    spec = sweeps.load_sweep(path)
    first, second = spec.cases[0].name, spec.cases[1].name
    (copy / f"{first}.json").unlink()
    with h5py.File(copy / f"{first}.h5", "r+") as f:
        f["tumbler/status"][()] = "running"  # as a run being written
    (copy / f"{second}.json").unlink()
    (copy / f"{second}.h5").unlink()
    again = sweeps.collect(spec, copy, write=False).set_index("case")
    assert again.loc[first, "status"] == "file running"
    assert np.isfinite(again.loc[first, "q_inf"])
    assert again.loc[second, "status"] == "not run"
    assert np.isnan(again.loc[second, "q_inf"])


def test_four_cases_give_four_rows_with_finite_fits(four_case_sweep):
    _, out, table, _ = four_case_sweep
    assert len(table) == 4
    assert (table["status"] == "complete").all(), table[["case", "status", "error"]]
    for key in ("q_inf", "t_c", "q_final", "angle_of_repose", *TIMING):
        assert np.isfinite(table[key].to_numpy(dtype=float)).all(), key
    # one thread per case: its CPU time is at most its wall time (less when it waited)
    assert ((table["cpu_time_s"] > 0) & (table["cpu_time_s"] <= table["wall_time_s"] * 1.05)).all()
    assert set(table["fill.filling_fraction"]) == {0.4, 0.5} and set(table["seed"]) == {1, 2}
    # more beads at the higher fill, the same count for both seeds of a fill
    n = table.groupby("fill.filling_fraction")["n_particles"].agg(["min", "max"])
    assert (n["min"] == n["max"]).all() and n.loc[0.5, "min"] > n.loc[0.4, "min"]
    # the table is rebuilt from the files: collect() gives it again, and it is on disk
    pd.testing.assert_frame_equal(sweeps.collect(path_of(out), out, write=False), table)
    on_disk = pd.read_csv(out / sweeps.TABLE)
    assert list(on_disk["case"]) == list(table["case"])
    for case in table["case"]:
        with Trajectory(out / f"{case}.h5") as tr:
            assert tr.status == "complete"
            t, _ = tr.observable("q")
            assert t[-1] == pytest.approx(0.5, abs=0.03)


def test_records_are_strict_json_and_read_back_as_nan(four_case_sweep):
    """JSON has no NaN: a record writes null where a number is missing (resumed_from_t of a
    new run), and the table reads it back as NaN in a float column."""
    _, out, table, _ = four_case_sweep
    records = sorted(out.glob("*.json"))
    assert len(records) == 4
    for path in records:
        record = _strict_json(path)
        assert record["started_as"] == "new" and record["resumed_from_t"] is None
        assert record["wall_time_s"] > 0
    assert table["resumed_from_t"].dtype == float and table["resumed_from_t"].isna().all()


def test_settled_says_whether_the_settle_step_converged(four_case_sweep, tmp_path):
    """The tiny beds do not settle within settle.max_time = 0.4 s (E_kin / E_ref ~ 7e-5 against
    1e-5): the column is False, as each file's settle report says; a file whose report says it
    converged gives True, and a case without a file False."""
    path, out, table, _ = four_case_sweep
    assert table["settled"].dtype == bool
    for row in table.itertuples():
        with Trajectory(out / f"{row.case}.h5") as tr:
            assert row.settled == tr.settle_report.converged and not row.settled
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    spec = sweeps.load_sweep(path)
    first, second = spec.cases[0].name, spec.cases[1].name
    with h5py.File(copy / f"{first}.h5", "r+") as f:
        f["parameters/settle"].attrs["converged"] = True
    (copy / f"{second}.h5").unlink()
    again = sweeps.collect(spec, copy, write=False).set_index("case")["settled"]
    assert again[first] and not again[second]
    assert not again.drop([first, second]).any()


def test_every_column_is_documented(four_case_sweep):
    """docs/sweeps.md names (in backticks) every column of the table, with every analysis,
    and of the plan."""
    _, _, table, _ = four_case_sweep
    doc = (Path(__file__).resolve().parents[2] / "docs/sweeps.md").read_text()
    columns = [c for c in table.columns if c not in ("fill.filling_fraction", "seed")]
    columns += [c for names in sweeps.ANALYSES.values() for c in names]
    columns += ["n_particles", "dt", "steps", "particle_steps", "projected_wall_s", "problem"]
    missing = [c for c in dict.fromkeys(columns) if f"`{c}`" not in doc]
    assert not missing, missing


def path_of(out: Path) -> Path:
    return out.parent / "s.toml"


def test_seeds_differ_and_the_same_case_is_reproducible(four_case_sweep, tmp_path):
    """Two seeds of one fill give different q(t); the same case run again (its own sweep, in
    another directory) gives bitwise the same q(t): a sweep adds no randomness."""
    path, out, table, _ = four_case_sweep
    a = table[table["fill.filling_fraction"] == 0.4]
    q1, q2 = (a[a["seed"] == s]["q_final"].item() for s in (1, 2))
    assert q1 != q2
    spec = sweeps.load_sweep(path)
    one = sweeps.Sweep(spec.name, spec.cases[:1], spec.analyses)
    again = sweeps.sweep(one, tmp_path / "again", workers=1, progress=False)
    case = spec.cases[0].name
    with Trajectory(out / f"{case}.h5") as tr, Trajectory(tmp_path / f"again/{case}.h5") as tr2:
        np.testing.assert_array_equal(tr.observable("q")[1], tr2.observable("q")[1])
    assert again["q_inf"].item() == table[table["case"] == case]["q_inf"].item()


def test_rerun_does_no_work_and_the_cli_gives_the_same_table(four_case_sweep):
    path, out, table, _ = four_case_sweep
    stamps = {p.name: p.stat().st_mtime_ns for p in out.glob("*.h5")}
    written_by_api = (out / sweeps.TABLE).read_bytes()
    start = time.perf_counter()
    done = cli("sweep", str(path), "-o", str(out), "--no-progress")
    assert done.returncode == 0, done.stderr
    assert "4 complete" in done.stdout and "dashboard" not in done.stdout  # no cluster started
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.h5")} == stamps  # untouched
    # the CLI's table is the Python API's, byte for byte (timings too: the records were kept)
    assert (out / sweeps.TABLE).read_bytes() == written_by_api
    np.testing.assert_allclose(pd.read_csv(out / sweeps.TABLE)[TIMING], table[TIMING])
    assert time.perf_counter() - start < 60


def test_an_invalid_case_is_refused_before_any_case_runs_and_the_others_run(tmp_path):
    """dt = 1e-3 s is far above the contact time / 5: that case is recorded failed with the
    engine's reason before any case runs (its callback comes first, before the other case has
    a file; with one worker, a case refused only when its turn came would come second), no
    file is made for it, the other case finishes, and a rerun or --retry-failed keeps it
    failed without running it. The case does not vary the seed: the table shows its seed (the
    base's), not NaN, and the dt it asked for."""
    path = write_sweep(tmp_path, "[[cases]]\nseed = 1\n[[cases]]\ndt = 1e-3\n")
    out = tmp_path / "out"
    calls = []

    def done(case, record) -> None:
        calls.append((case.name, record["status"], (out / "seed=1.h5").exists()))

    table = tumbler.sweep(path, out, workers=1, progress=False, on_case_done=done)
    assert calls == [("dt=0.001", "failed", False), ("seed=1", "complete", True)]
    by = table.set_index("case")
    assert by.loc["seed=1", "status"] == "complete"
    bad = by.loc["dt=0.001"]
    assert bad["status"] == "failed" and bad["started_as"] == "refused"
    assert re.search(UNSAFE, bad["error"]), bad["error"]
    assert bad["seed"] == tumbler.presets.quick().seed == 0 and bad["dt"] == 1e-3
    assert table["seed"].dtype.kind == "i"
    assert not (out / "dt=0.001.h5").exists()
    record = _strict_json(out / "dt=0.001.json")
    assert record["status"] == "failed" and record["started_as"] == "refused"
    assert "unsafe" in record["error"] and record["wall_time_s"] is None
    # a rerun keeps the failure (no work), and so does a retry: it is refused again
    again = tumbler.sweep(path, out, workers=1, progress=False, retry_failed=True)
    assert again.set_index("case").loc["dt=0.001", "status"] == "failed"
    assert not (out / "dt=0.001.h5").exists()
    done = cli("sweep", str(path), "-o", str(out), "--no-progress")
    assert done.returncode == 3 and "1 failed" in done.stdout


def _strict_json(path: Path) -> dict:
    """A JSON file parsed as strict JSON: NaN, Infinity and -Infinity are refused."""

    def refuse(token: str):
        raise ValueError(f"{path.name} holds {token}: not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def test_a_worker_killed_mid_case_gets_its_case_resumed(tmp_path):
    """SIGKILL the worker while its case runs: dask reschedules the case on the restarted
    worker, which resumes from the file's last checkpoint; the file ends complete with every
    sample once, and the table says the case was resumed and from when."""
    from distributed import Client, LocalCluster

    path = write_sweep(tmp_path, "[vary]\nseed = [4]\n", duration=3.0)
    out = tmp_path / "out"
    h5 = out / "seed=4.h5"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=40) as cluster, \
            Client(cluster) as client:  # fmt: skip
        result: dict = {}
        runner = threading.Thread(target=lambda: result.update(table=tumbler.sweep(
            path, out, scheduler=cluster.scheduler_address, progress=False)))  # fmt: skip
        runner.start()
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # wait for a checkpoint past t = 0.5 s
            if h5.exists() and _checkpoint_time(h5) >= 0.5:
                break
            time.sleep(0.2)
        else:
            pytest.fail("the case never reached a checkpoint at t >= 0.5 s")
        (pid,) = client.run(os.getpid).values()
        os.kill(pid, signal.SIGKILL)
        runner.join(timeout=240)
        assert not runner.is_alive(), "the sweep did not finish after the worker was killed"
    row = result["table"].iloc[0]
    assert row["status"] == "complete", row["error"]
    assert row["started_as"] == "resumed" and row["resumed_from_t"] >= 0.5
    with Trajectory(h5) as tr:
        t, q = tr.observable("q")
        assert tr.status == "complete"
    gaps = np.diff(t)  # every sample once, in order, on the grid of whole steps
    np.testing.assert_allclose(gaps, gaps[0], rtol=1e-9)
    assert gaps[0] == pytest.approx(0.05, rel=1e-3)
    assert t[0] == 0.0 and t[-1] == pytest.approx(3.0, abs=0.03)
    assert np.isfinite(q).all()


def _checkpoint_time(h5: Path) -> float:
    try:
        with Trajectory(h5) as tr:
            ck = tr.summary()["checkpoint"]
            return ck["time"] if ck else -1.0
    except Exception:  # being written
        return -1.0


def test_external_scheduler_and_worker_processes(tmp_path):
    """The cluster path: `dask scheduler` and `dask worker` started as separate processes on
    127.0.0.1, `tumbler sweep --scheduler ADDRESS` sends its case there."""
    scheduler_file = tmp_path / "scheduler.json"
    env = subprocess_env()
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    sched = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                              "--scheduler-file", str(scheduler_file)], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                                   "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                                  env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)  # fmt: skip
        path = write_sweep(tmp_path, "[vary]\nseed = [5]\n")
        done = cli("sweep", str(path), "-o", str(tmp_path / "out"), "--scheduler", address,
                   "--no-progress")  # fmt: skip
        assert done.returncode == 0, done.stderr
        record = json.loads((tmp_path / "out/seed=5.json").read_text())
        assert record["status"] == "complete" and record["pid"] != os.getpid()
        assert record["pid"] not in (sched.pid, worker.pid)  # the worker's own child process
    finally:
        for proc in (worker, sched):
            if proc is not None:
                proc.terminate()
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()


def test_two_sweeps_on_one_directory_are_refused(tmp_path):
    path = write_sweep(tmp_path, "[vary]\nseed = [1]\n")
    out = tmp_path / "out"
    out.mkdir()
    with sweeps._DirectoryLock(out):
        with pytest.raises(sweeps.SweepLockedError, match="in use by another sweep"):
            tumbler.sweep(path, out, workers=1, progress=False)
        done = cli("sweep", str(path), "-o", str(out), "--no-progress", timeout=60)
    assert done.returncode == 1 and "in use by another sweep" in done.stderr
    assert not list(out.glob("*.h5"))  # nothing was run


def test_plan_counts_particles_and_projects_the_time(tmp_path):
    spec = sweeps.load_sweep(write_sweep(tmp_path, FOUR))
    table = sweeps.plan(spec, workers=2, measure_seconds=0.3)
    assert len(table) == 4 and (table["problem"] == "").all() and table.attrs["invalid"] == 0
    for case, row in zip(spec.cases, table.itertuples(), strict=True):
        sim = tumbler.from_config(case.config).simulation
        assert row.n_particles == sim.n_particles
        steps = math.ceil(0.4 / sim.dt) + math.ceil(0.5 / sim.dt)
        assert row.steps == steps and row.particle_steps == sim.n_particles * steps
    rate = table.attrs["particle_steps_per_second"]
    assert 1e5 < rate < 1e9
    assert table.attrs["projected_wall_s"] == pytest.approx(
        table["particle_steps"].sum() / rate / 2, rel=1e-9)  # fmt: skip
    # the rate is measured on the bed, not on the fill still falling (fewer contacts, faster)
    assert table.attrs["measured_from_time"] >= math.sqrt(2 * 0.04 / 9.81)


def test_the_fill_falls_before_the_rate_is_measured_unless_the_wall_cap_binds(tmp_path):
    """_let_the_fill_fall steps to the fall time sqrt(2 D / |g|) of the drum (D = 4 cm:
    0.0903 s); with no wall time to spare it stops after the first 50 steps."""
    config = sweeps.load_sweep(write_sweep(tmp_path, FOUR)).cases[0].config
    fall = math.sqrt(2 * 0.04 / 9.81)
    sim = tumbler.from_config(config).simulation
    reached = sweeps._let_the_fill_fall(sim, max_wall_seconds=120.0)
    assert fall <= reached == sim.time < fall + 20000 * sim.dt
    capped = tumbler.from_config(config).simulation
    assert sweeps._let_the_fill_fall(capped, max_wall_seconds=0.0) == pytest.approx(50 * capped.dt)
    assert sweeps._measured_rate(capped, 0.2) > 0


#: Three cases, one the engine refuses (dt), two that leave the seed or the rpm to the base.
MIXED = '[[cases]]\nseed = 3\n[[cases]]\n"drum.rpm" = 20.0\n[[cases]]\ndt = 1e-3\n'


def test_plan_lists_every_case_with_the_invalid_ones_marked(tmp_path):
    """An invalid case does not make --plan refuse the sweep: every case is listed, the invalid
    one with its reason, its bead count and dt, no steps and nothing added to the totals; a
    key a case does not set shows the base's value (seed 0, rpm 15), never NaN."""
    path = write_sweep(tmp_path, MIXED)
    spec = sweeps.load_sweep(path)
    table = sweeps.plan(spec, workers=2, measure_seconds=0).set_index("case")
    assert list(table.index) == ["seed=3", "drum.rpm=20", "dt=0.001"]
    assert list(table["seed"]) == [3, 0, 0] and table["seed"].dtype.kind == "i"
    assert list(table["drum.rpm"]) == [15.0, 20.0, 15.0]
    assert (table.loc[["seed=3", "drum.rpm=20"], "problem"] == "").all()
    bad = table.loc["dt=0.001"]
    assert re.search(UNSAFE, bad["problem"]), bad["problem"]
    assert bad["dt"] == 1e-3 and pd.isna(bad["steps"]) and np.isnan(bad["particle_steps"])
    n = tumbler.from_config(spec.cases[0].config).simulation.n_particles
    assert (table["n_particles"] == n).all()  # the same fill: the refused case's count too
    good = table.loc[["seed=3", "drum.rpm=20"]]
    assert table.attrs["invalid"] == 1
    assert table.attrs["total_particle_steps"] == good["particle_steps"].sum() > 0
    dt = good["dt"].iloc[0]
    assert (good["steps"] == math.ceil(0.4 / dt) + math.ceil(0.5 / dt)).all()
    done = cli("sweep", str(path), "--plan")
    assert done.returncode == 0, done.stderr
    assert "3 cases" in done.stdout and "wall time" in done.stdout
    lines = {line.split()[0]: line for line in done.stdout.splitlines() if line.strip()}
    assert "unsafe" in lines["dt=0.001"]
    for case in ("seed=3", "drum.rpm=20"):
        assert "NaN" not in lines[case] and "<NA>" not in lines[case], lines[case]


@pytest.mark.skipif(not hasattr(tumbler.presets.Config, "estimate"),
                    reason="this Config has no size limits")  # fmt: skip
def test_a_case_past_the_size_limits_is_marked_not_the_sweep_refused(tmp_path):
    """A case whose values are each allowed but that the config's limits refuse (1e9 beads) is
    the case's problem, not the sweep file's mistake: the sweep loads, the plan lists it with
    the reason, and a bad value in another case is still refused."""
    path = write_sweep(tmp_path, '[[cases]]\nseed = 3\n[[cases]]\n"mixture.r_small" = 1e-5\n')
    spec = sweeps.load_sweep(path)
    table = sweeps.plan(spec, measure_seconds=0).set_index("case")
    assert table.loc["seed=3", "problem"] == "" and table.attrs["invalid"] == 1
    assert "beads" in table.loc["mixture.r_small=1e-05", "problem"]
    assert table.loc["mixture.r_small=1e-05", "n_particles"] > 1e8
    bad = write_sweep(tmp_path, '[[cases]]\n"mixture.r_small" = 1e-5\n[[cases]]\nseed = -1\n',
                      name="bad.toml")  # fmt: skip
    with pytest.raises(sweeps.SweepError, match="case seed=-1: seed must"):
        sweeps.load_sweep(bad)


@pytest.mark.parametrize(
    "change",
    [
        {},
        {"mixture.small_fraction": 0.0},  # large beads only: a longer contact time
        {"fill.n_small": 1, "fill.n_large": 60},  # one small bead: the lightest pair is mixed
        {"contact": "hertz_mindlin"},
    ],
    ids=["binary", "large_only", "one_small", "hertz_mindlin"],
)
def test_case_problem_is_the_engines_check_of_the_full_bed(change):
    """case_problem refuses exactly the dt the engine refuses on the filled drum: 1 % above
    its limit is refused with the engine's message, 1 % below accepted (and the filled drum
    takes it)."""
    cfg = tumbler.presets.quick()
    cfg.drum.diameter = 0.04
    for key, value in change.items():
        if key == "contact":
            cfg.contact = tumbler.ContactParams.hertz_mindlin()
        else:
            sweeps._set_key(cfg, key, value)
    cfg.validate()
    limit = tumbler.from_config(cfg).simulation.max_safe_dt()
    assert sweeps.case_problem(cfg) is None
    cfg.dt = 1.01 * limit
    problem = sweeps.case_problem(cfg)
    named = re.search(r"is unsafe: it must be <= contact.time / 5 = ([0-9.e+-]+) s", problem or "")
    assert named and float(named.group(1)) == pytest.approx(limit, rel=1e-3), problem
    with pytest.raises(ValueError, match="is unsafe"):
        tumbler.from_config(cfg)
    cfg.dt = 0.99 * limit
    assert sweeps.case_problem(cfg) is None
    assert tumbler.from_config(cfg).simulation.dt == cfg.dt


def test_case_problem_names_a_short_periodic_axis_and_does_not_fill_the_drum():
    """The engine's other check of the beads present (the periodic axis against the largest)
    is found the same way; and a config of ~1e8 beads is judged in well under a second, so
    the drum is not filled to judge it."""
    cfg = tumbler.presets.quick()
    cfg.drum.diameter, cfg.drum.length = 0.04, 0.0063
    problem = sweeps.case_problem(cfg)
    assert problem is not None and "too short for the periodic axis" in problem
    with pytest.raises(ValueError, match="too short for the periodic axis"):
        tumbler.from_config(cfg)
    cfg = tumbler.presets.quick()
    cfg.drum.diameter, cfg.mixture.r_small, cfg.mixture.r_large, cfg.dt = 0.04, 2e-5, 3e-5, 1e-3
    assert sum(cfg.bead_counts()) > 5e7
    start = time.perf_counter()
    assert sweeps.case_problem(cfg) is not None
    assert time.perf_counter() - start < 1.0


def test_layout_uses_the_cores_without_oversubscribing():
    cores = len(os.sched_getaffinity(0))
    assert sweeps.default_layout() == (cores, 1)
    assert sweeps.default_layout(threads_per_run=2) == (max(1, cores // 2), 2)
    assert sweeps.default_layout(workers=3) == (3, 1)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(sweeps.SweepError):
            sweeps.default_layout(threads_per_run=bad)


def _wait(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_progress_counts_the_cases_running_not_those_handed_out():
    """One single-threaded worker with three tasks queued runs one of them: the scheduler hands
    the worker more than its thread (so ``client.processing()`` says 2), the bar must say 1."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster, Client(cluster) as client:  # fmt: skip
        futures = [client.submit(_wait, 1.5, pure=False) for _ in range(3)]
        deadline = time.monotonic() + 10
        while sweeps._running(client) == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert sweeps._running(client) == 1
        client.gather(futures)
        assert sweeps._running(client) == 0


def test_changed_settings_are_refused_and_a_longer_run_continues_the_file(tmp_path):
    """A rerun whose [set] changed a setting would pass the old file off as the new case: it is
    refused, naming the key. A longer run.duration continues the file from its checkpoint; a
    shorter one is refused (a sweep never shortens a run)."""
    out = tmp_path / "out"
    path = write_sweep(tmp_path, "[vary]\nseed = [6]\n", duration=0.3)
    first = tumbler.sweep(path, out, workers=1, progress=False)
    assert first["status"].item() == "complete"
    stiffer = write_sweep(tmp_path, "[vary]\nseed = [6]\n", duration=0.3, name="k.toml")
    stiffer.write_text(stiffer.read_text().replace("[vary]", '"contact.k_n" = 400.0\n[vary]'))
    with pytest.raises(sweeps.SweepError, match=r"case seed=6: .*contact\.k_n: 200\.0 in the "
                       r"file, 400\.0 in the sweep"):  # fmt: skip
        tumbler.sweep(stiffer, out, workers=1, progress=False)
    shorter = write_sweep(tmp_path, "[vary]\nseed = [6]\n", duration=0.2, name="short.toml")
    with pytest.raises(sweeps.SweepError, match="never shortens"):
        tumbler.sweep(shorter, out, workers=1, progress=False)
    longer = write_sweep(tmp_path, "[vary]\nseed = [6]\n", duration=0.5, name="long.toml")
    table = tumbler.sweep(longer, out, workers=1, progress=False)
    row = table.iloc[0]
    assert row["status"] == "complete" and row["started_as"] == "resumed"
    with Trajectory(out / "seed=6.h5") as tr:
        t, _ = tr.observable("q")
    assert t[-1] == pytest.approx(0.5, abs=0.03)
    gaps = np.diff(t)
    np.testing.assert_allclose(gaps, gaps[0], rtol=1e-9)  # the continuation kept the grid


# --------------------------------------------------------------------------- foreign files
def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_foreign_file_at_a_case_path_is_a_failed_case_and_is_kept(tmp_path, monkeypatch):
    """A `tumbler run` (another seed, a longer duration) writes a not-yet-started case's path
    after the sweep's start check. Before, the case skipped it as "complete" (its samples
    reach the case's duration) and the table listed the other run's results as the case's.
    Now each case compares the file's stored config with its own before it takes it: the case
    fails, naming the seed, the file is kept byte for byte, its row shows no results, and a
    rerun keeps it failed instead of refusing the whole sweep."""
    path = write_sweep(tmp_path, "[vary]\nseed = [11, 12]\n", duration=0.2)
    spec = sweeps.load_sweep(path)
    other = spec.cases[1].config.copy()
    other.seed, other.run.duration = 99, 0.3
    foreign = tmp_path / "foreign.h5"
    experiment = tumbler.from_config(other, threads=1)
    experiment.settle()
    experiment.run(output=foreign, progress=False)
    out = tmp_path / "out"
    target = out / "seed=12.h5"
    real = sweeps._check_existing_files

    def then_a_foreign_run(spec_, out_):
        real(spec_, out_)
        shutil.copyfile(foreign, target)  # written after the check, before the case starts

    monkeypatch.setattr(sweeps, "_check_existing_files", then_a_foreign_run)
    table = tumbler.sweep(path, out, workers=1, progress=False).set_index("case")
    assert table.loc["seed=11", "status"] == "complete"
    row = table.loc["seed=12"]
    assert row["status"] == "failed", row.to_dict()
    assert "seed: 99 in the file, 12 in the sweep" in row["error"], row["error"]
    assert math.isnan(row["q_final"]) and math.isnan(row["angle_of_repose"])
    record = _strict_json(out / "seed=12.json")
    assert record["status"] == "failed" and record["started_as"] == "foreign"
    assert _sha(target) == _sha(foreign)
    monkeypatch.setattr(sweeps, "_check_existing_files", real)
    again = tumbler.sweep(path, out, workers=1, progress=False).set_index("case")
    assert again.loc["seed=12", "status"] == "failed" and _sha(target) == _sha(foreign)


def test_run_case_refuses_an_unreadable_file_and_keeps_it(tmp_path):
    """A file at a case's path that is not a readable tumbler file: before, run_case deleted
    it and ran the case from scratch; now the case fails with the reason and the file stays."""
    path = write_sweep(tmp_path, "[vary]\nseed = [13]\n", duration=0.2)
    case = sweeps.load_sweep(path).cases[0]
    h5 = tmp_path / "seed=13.h5"
    h5.write_bytes(b"not an HDF5 file, but someone's data\n")
    outcome = sweeps.run_case(case.config.to_toml(), str(h5))
    assert outcome["status"] == "failed" and outcome["started_as"] == "unreadable"
    assert "not a readable tumbler file" in outcome["error"]
    assert h5.read_bytes() == b"not an HDF5 file, but someone's data\n"


def test_an_interrupted_sweep_that_extends_durations_leaves_no_stale_table(tmp_path):
    """Two cases complete at 0.2 s; the sweep is rerun at 0.3 s and interrupted after its first
    case. Before, results.csv still listed both cases complete at 0.2 s while the files were
    being extended. Now the table is rebuilt before any case runs (both "file complete, short
    of run.duration" while the first case runs) and again at the interrupt: every row that
    says complete reaches 0.3 s."""
    out = tmp_path / "out"
    short = write_sweep(tmp_path, "[vary]\nseed = [21, 22]\n", duration=0.2)
    first = tumbler.sweep(short, out, workers=1, progress=False)
    assert (first["status"] == "complete").all()
    longer = write_sweep(tmp_path, "[vary]\nseed = [21, 22]\n", duration=0.3, name="l.toml")
    seen = []

    def interrupt(case, record):
        seen.append((case.name, pd.read_csv(out / sweeps.TABLE)))
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        tumbler.sweep(longer, out, workers=1, progress=False, on_case_done=interrupt)
    ((done, during),) = seen
    assert (during["status"] == "file complete, short of run.duration").all(), during
    after = pd.read_csv(out / sweeps.TABLE).set_index("case")
    assert after.loc[done, "status"] == "complete"
    for name, row in after.iterrows():
        if row["status"] == "complete":
            assert row["duration"] == pytest.approx(0.3, abs=0.03), (name, row["duration"])
    assert (after["status"] != "complete").sum() == 1  # the other case: not finished


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_the_sweep_command_stops_on_a_signal_with_one_line(tmp_path, signum):
    """Ctrl-C at the terminal (SIGINT to the whole process group: the workers too) or SIGTERM
    to the client, while the cases run: before, SIGTERM ended the client silently (143) and
    Ctrl-C printed the workers' and dask's tracebacks. Now: exit 130, no traceback, one
    line saying the files' state, and the rebuilt table lists no case as complete."""
    path = write_sweep(tmp_path, "[vary]\nseed = [31, 32]\n", duration=30.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "tumbler.cli", "sweep", str(path), "-o",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=subprocess_env(), start_new_session=True)  # fmt: skip
    try:
        for line in lines_within(proc, 120):
            if line.startswith("dask dashboard"):
                break
        deadline = time.monotonic() + 120
        while not list(out.glob("*.h5")) and time.monotonic() < deadline:
            time.sleep(0.2)  # a case under way
        time.sleep(1.0)
        if signum == signal.SIGINT:
            os.killpg(proc.pid, signum)  # as the terminal sends it
        else:
            proc.send_signal(signum)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    err = err.decode()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Error" not in err, err
    lines = [x for x in err.replace("\r", "\n").splitlines() if x.startswith("tumbler:")]
    word = "interrupted" if signum == signal.SIGINT else "terminated (SIGTERM)"
    assert len(lines) == 1 and lines[0].startswith(f"tumbler: sweep {word}: "), err
    assert "results.csv was rebuilt from the files" in lines[0]
    table = pd.read_csv(out / sweeps.TABLE)
    assert not (table["status"] == "complete").any()


def test_the_sweeps_cluster_keeps_workers_that_missed_heartbeats():
    """A sweep's LocalCluster has no heartbeat deadline (a sweep suspended as a whole, a laptop
    asleep or a job stopped and continued, would otherwise lose every worker, and each case its
    progress since the last checkpoint, on waking), and dask's own setting is left as it was."""
    import dask

    before = dask.config.get("distributed.scheduler.worker-ttl")
    cluster = sweeps._local_cluster(1)
    try:
        assert cluster.scheduler.worker_ttl is None
        assert len(cluster.workers) == 1
    finally:
        cluster.close()
    assert dask.config.get("distributed.scheduler.worker-ttl") == before
