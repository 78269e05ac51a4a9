"""Sweeps (tumbler.sweeps, ``tumbler sweep``): the sweep file, a LocalCluster sweep of tiny
drums, rerun and resume, a failing case, a worker killed mid-case, an external scheduler, the
directory lock and the cost plan."""

from __future__ import annotations

import json
import math
import os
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
from subprocess_env import subprocess_env  # noqa: E402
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


def test_a_failing_case_is_recorded_and_the_others_finish(tmp_path):
    """dt = 1e-3 s is far above the contact time / 5: that case fails at start with the engine's
    message; the other finishes; the table says which is which."""
    path = write_sweep(tmp_path, "[[cases]]\nseed = 1\n[[cases]]\nseed = 1\ndt = 1e-3\n")
    table = tumbler.sweep(path, tmp_path / "out", workers=2, progress=False)
    by = table.set_index("case")
    assert by.loc["seed=1", "status"] == "complete"
    bad = by.loc["seed=1__dt=0.001"]
    assert bad["status"] == "failed"
    assert "dt = 0.001 s is unsafe" in bad["error"], bad["error"]
    record = json.loads((tmp_path / "out/seed=1__dt=0.001.json").read_text())
    assert record["status"] == "failed" and "Traceback" in record["traceback"]
    # a rerun keeps the failure (no work) unless asked to retry it
    again = tumbler.sweep(path, tmp_path / "out", workers=1, progress=False)
    assert again.set_index("case").loc["seed=1__dt=0.001", "status"] == "failed"
    done = cli("sweep", str(path), "-o", str(tmp_path / "out"), "--no-progress")
    assert done.returncode == 3 and "1 failed" in done.stdout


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
    assert len(table) == 4
    for case, row in zip(spec.cases, table.itertuples(), strict=True):
        sim = tumbler.from_config(case.config).simulation
        assert row.n_particles == sim.n_particles
        steps = math.ceil(0.4 / sim.dt) + math.ceil(0.5 / sim.dt)
        assert row.steps == steps and row.particle_steps == sim.n_particles * steps
    rate = table.attrs["particle_steps_per_second"]
    assert 1e5 < rate < 1e9
    assert table.attrs["projected_wall_s"] == pytest.approx(
        table["particle_steps"].sum() / rate / 2, rel=1e-9)  # fmt: skip
    done = cli("sweep", str(tmp_path / "s.toml"), "--plan")
    assert done.returncode == 0 and "4 cases" in done.stdout and "wall time" in done.stdout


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
