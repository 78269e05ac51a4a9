"""benchmarks/peers/dosta_liggghts.py --resume: a LIGGGHTS run of the community drum benchmark
killed at any moment continues from its newest complete restart file and gives the rows of the
uninterrupted run (times exactly, counts exactly, centres of mass to 1e-7 m); a finished run
extends to a longer duration; a resume with other settings, or a fresh run over an unfinished
one, is refused in one line; a restart file cut by a kill is never chosen."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from reproduction_scripts import load_script

ROOT = Path(__file__).resolve().parents[2]
DRIVER = ROOT / "benchmarks" / "peers" / "dosta_liggghts.py"
DOSTA = ROOT / "examples" / "dosta2024"

needs_liggghts = pytest.mark.skipif(
    shutil.which("liggghts") is None or not DOSTA.exists(),
    reason="no liggghts or no benchmark inputs in examples/dosta2024",
)


drv = load_script("dosta_liggghts", "benchmarks/peers")

# 300 soft steps (1.6e-5 s), a row every 50, a restart file every 100: ~10 s of LIGGGHTS
DT = 1.6e-5
T, HALF = "0.0048", "0.0032"  # 300 and 200 steps
COMMON = ["--variant", "soft", "--output-every", "0.0008", "--restart-every", "0.0016"]
# The resumed run's centres of mass differ from the uninterrupted one's by up to 2.4e-8 m
# (measured, 200 steps after a resume at step 100). Not from the restart file: splitting the
# run into two `run` commands in one LIGGGHTS process gives the same 2.4e-8 m (the restart adds
# 4e-10 m to that). Each run's set-up computes the forces again with the full-step velocities,
# where the time step used the half-step ones: the damping differs for one half kick. A tenth
# of a micrometre is 4x the measured difference and 1/10000 of an M1 radius.
COM_TOLERANCE = 1e-7  # [m]


def read_csv(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f))


def argv(out: Path, duration: str = T) -> list[str]:
    return [*COMMON, "--duration", duration, "-o", str(out), "--workdir", str(out.parent / "w")]


def kill_after_row(args: list[str], log: Path, step: int) -> int:
    """Run the driver in its own session and SIGKILL it (and LIGGGHTS) once LIGGGHTS has
    printed the thermo line of ``step``; its return code."""
    proc = subprocess.Popen(
        [sys.executable, str(DRIVER), *args],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 300
    while proc.poll() is None and time.monotonic() < deadline:
        text = log.read_text(errors="replace") if log.exists() else ""
        if any(t[0] >= step for t in drv.thermo_lines(text)):
            os.killpg(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.02)
    code = proc.wait()
    for _ in range(500):  # LIGGGHTS, in the same process group, is gone too
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.02)
    return code


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("resume")
    full, cut = base / "full" / "full.csv", base / "cut" / "cut.csv"
    assert drv.main(argv(full)) == 0
    # killed once the row at step 150 is out: its newest complete restart file is step 100's
    code = kill_after_row(argv(cut), cut.parent / "w" / "log.dosta", 150)
    zones_at_kill = (cut.parent / "w" / "zones.txt").read_text()
    refused = drv.main(argv(cut))  # a fresh run over the unfinished one
    csv_after_refusal = cut.exists()
    assert drv.main([*argv(cut), "--resume"]) == 0
    return {
        "full": full,
        "cut": cut,
        "code": code,
        "zones_at_kill": zones_at_kill,
        "refused": refused,
        "csv_after_refusal": csv_after_refusal,
    }


def assert_same_rows(a: list[list[str]], b: list[list[str]], exact_until: float) -> float:
    """Same header and times, equal counts, centres of mass within COM_TOLERANCE, the rows up
    to ``exact_until`` identical as text; the largest centre-of-mass difference."""
    assert a[0] == b[0] == list(drv.COLUMNS)
    times = [float(r[0]) for r in b[1:]]
    assert times == [float(r[0]) for r in a[1:]]
    assert np.allclose(np.diff(times), 0.0008, rtol=1e-9, atol=0) and times[0] == 0.0
    assert times[-1] == pytest.approx(0.0048, rel=1e-12) and len(set(times)) == len(times)
    worst = 0.0
    for ra, rb in zip(a[1:], b[1:], strict=True):
        assert ra[1:5] == rb[1:5]  # zone counts
        if float(ra[0]) <= exact_until + 1e-12:
            assert ra == rb
        d = np.abs(np.array(ra[5:], float) - np.array(rb[5:], float))
        worst = max(worst, float(d.max()))
    assert worst < COM_TOLERANCE
    return worst


@needs_liggghts
def test_a_killed_run_resumes_to_the_rows_of_the_uninterrupted_one(runs, capsys):
    """The run killed after its row at step 150 (past the restart at 100) gives, resumed, the
    uninterrupted run's times (0 to 4.8 ms every 0.8 ms, none twice or missing), its counts, its
    rows up to the restart bit for bit and its centres of mass within 1e-7 m; the JSON lists
    segments 0 (steps 0-100, killed, its lost loop time counted apart) and 1 (from
    restart_a.bin); the drum's final pose is the uninterrupted one's."""
    assert runs["code"] == -signal.SIGKILL
    kill_steps = [int(line.split()[0]) for line in runs["zones_at_kill"].splitlines()[1:]]
    assert kill_steps[:4] == [0, 50, 100, 150]  # a row past the restart the resume uses
    full, cut = read_csv(runs["full"]), read_csv(runs["cut"])
    worst = assert_same_rows(full, cut, exact_until=100 * DT)
    print(f"largest centre-of-mass difference after the resume: {worst:.3g} m")
    work = runs["cut"].parent / "w"
    first = (work / "zones.1.txt").read_text().splitlines()[1]
    kept = runs["zones_at_kill"].splitlines()[3]
    assert first.split()[0] == "100" and first == kept  # the restart reproduces its row
    info = json.loads(runs["cut"].with_suffix(".json").read_text())
    segs = info["segments"]
    assert [(s["start_step"], s["end_step"], s["completed"]) for s in segs] == [
        (0, 100, False),
        (100, 300, True),
    ]
    assert segs[1]["resumed_from"] == "restart_a.bin" and segs[0]["lost_loop_s"] > 0
    assert info["loop_time_s"] == pytest.approx(sum(s["loop_time_s"] for s in segs))
    assert info["wall_s_per_simulated_s"] == pytest.approx(info["loop_time_s"] / 0.0048)
    assert info["rows"] == 7 and info["atoms_end"] == 38000
    mesh_cut = drv.read_stl(work / "drum_300.stl")
    mesh_full = drv.read_stl(runs["full"].parent / "w" / "drum_300.stl")
    assert drv.mesh_distance(mesh_cut, mesh_full) < 1e-6  # 6 printed digits
    assert info["mesh_rotation_error_m"] < drv.MESH_TOLERANCE
    # the mesh came from the restart file, at its pose, and the contact histories with it
    log = (work / "log.dosta.1").read_text()
    for fix in ("drum", "turn", "contacthistory", "tracker_drum", "tracker_ends"):
        assert f"Resetting per-atom state of Fix {fix} " in log or (
            f"Resetting global state of Fix {fix} " in log
        ), fix


@needs_liggghts
def test_a_fresh_run_over_an_unfinished_one_is_refused(runs):
    """Without --resume the killed run's directory is not wiped: one line, nothing written."""
    assert runs["refused"] == 1 and not runs["csv_after_refusal"]


@needs_liggghts
def test_a_finished_run_extends_with_resume(runs, tmp_path):
    """200 steps, then --resume --duration 0.0048: the last restart (step 200) continues; the
    rows up to 200 are the uninterrupted run's bit for bit, the rest within 1e-7 m; the CSV and
    JSON of the 200-step run are replaced by the longer run's."""
    out = tmp_path / "ext.csv"
    assert drv.main(argv(out, HALF)) == 0
    assert len(read_csv(out)) == 1 + 5
    assert drv.main([*argv(out), "--resume"]) == 0
    assert_same_rows(read_csv(runs["full"]), read_csv(out), exact_until=200 * DT)
    segs = json.loads(out.with_suffix(".json").read_text())["segments"]
    assert [(s["start_step"], s["completed"]) for s in segs] == [(0, True), (200, True)]


@needs_liggghts
@pytest.mark.parametrize(
    "extra, named",
    [
        (["--jitter", "1"], "--jitter"),
        (["--ranks", "2"], "--ranks"),
        (["--dt", "8e-6"], "--dt"),
        (["--variant", "stiff"], "--variant"),
        (["--output-every", "0.0016"], "--output-every"),
        (["--restart-every", "0.0008"], "--restart-every"),
        (["--model", "defaults"], "--model"),
    ],
)
def test_a_resume_with_other_settings_is_refused(runs, capsys, extra, named):
    """One line naming the setting; the finished run's CSV, JSON and record untouched."""
    cut = runs["cut"]
    before = [f.read_bytes() for f in (cut, cut.with_suffix(".json"), cut.parent / "w/run.json")]
    assert drv.main([*argv(cut), *extra, "--resume"]) == 1
    err = capsys.readouterr().err.strip()
    assert "made with other settings" in err and named in err and len(err.splitlines()) == 1
    after = [f.read_bytes() for f in (cut, cut.with_suffix(".json"), cut.parent / "w/run.json")]
    assert after == before


# ----------------------------------------------------------------------------- without LIGGGHTS
def fake_restart(path: Path, step: int, cut: bool = False) -> None:
    """The start of a LIGGGHTS 3.x restart file: version, three int sizes, units, step."""
    version = b"LIGGGHTS-PUBLIC 3.8.0\x00"
    head = struct.pack("<ii", 0, len(version)) + version
    head += struct.pack("<iiiiii", 1, 4, 2, 4, 3, 8) + struct.pack("<ii", 4, 3) + b"si\x00"
    head += struct.pack("<iq", 5, step)
    path.write_bytes(head[:30] if cut else head + b"\x00" * 64)


def fake_log(path: Path, steps: list[int]) -> None:
    lines = ["Step Atoms KinEng ts[1] ts[2] ts[3] CPU"]
    lines += [f"{s} 38000 0 0.08 0.02 0.006 {0.1 * s:g}" for s in steps]
    path.write_text("\n".join(lines) + "\n")


def test_the_newest_restart_file_liggghts_finished_is_chosen(tmp_path):
    """A restart file is taken only if a segment that started before its step printed the
    thermo line of that step (printed after the file is closed): killed while writing step
    200's, the run resumes from step 100's; a cut header, a step off the restart interval or
    a file from before the segment started are never chosen."""
    a, b = (tmp_path / n for n in drv.RESTART_FILES)
    seg0 = [{"start_step": 0}]
    fake_restart(a, 100)
    fake_restart(b, 200)
    fake_log(tmp_path / "log.dosta", [0, 50, 100, 150])  # killed before step 200's thermo
    assert drv.restart_step(a) == 100 and drv.restart_step(b) == 200
    assert drv.newest_restart(tmp_path, seg0, 100) == ("restart_a.bin", 100)
    fake_log(tmp_path / "log.dosta", [0, 50, 100, 150, 200])
    assert drv.newest_restart(tmp_path, seg0, 100) == ("restart_b.bin", 200)
    fake_restart(b, 200, cut=True)
    assert drv.restart_step(b) is None
    assert drv.newest_restart(tmp_path, seg0, 100) == ("restart_a.bin", 100)
    fake_restart(b, 250)  # not on the restart interval: not a file this run wrote
    assert drv.newest_restart(tmp_path, seg0, 100) == ("restart_a.bin", 100)
    # segment 1 resumed from step 200 and was killed writing step 300's into restart_a.bin
    fake_restart(a, 300)
    fake_restart(b, 200)
    fake_log(tmp_path / "log.dosta.1", [200, 250])
    segs = [{"start_step": 0}, {"start_step": 200}]
    assert drv.newest_restart(tmp_path, segs, 100) == ("restart_b.bin", 200)
    b.unlink()
    assert drv.newest_restart(tmp_path, segs, 100) is None


def test_the_continuation_deck_reads_the_restart_and_re_declares_the_walls():
    """read_restart instead of read_data; the meshes, their rotation and the walls under the
    IDs the restart file holds them by; the run goes up to the total steps; its first restart
    write goes to the file it did not start from; its first row is the one at the restart."""
    v = drv.VARIANTS["soft"]
    fresh = drv.deck(v, 300, 50, 1, 100).splitlines()
    cont = drv.deck(v, 300, 50, 1, 100, ("restart_a.bin", 100), 1).splitlines()
    assert "read_data particles.data" in fresh and "read_data particles.data" not in cont
    assert "read_restart restart_a.bin" in cont and "run 300 upto" in cont
    assert "restart 100 restart_b.bin restart_a.bin" in cont
    assert "restart 100 restart_a.bin restart_b.bin" in fresh and "run 300" in fresh
    for line in fresh:
        if line.startswith(("fix ", "pair_style", "timestep", "region", "variable", "thermo")):
            assert line.replace("zones.txt", "zones.1.txt") in cont, line
    assert any("zones.1.txt" in line and line.startswith('print "${st}') for line in cont)
    assert not any(line.startswith("restart ") for line in drv.deck(v, 300, 50, 1, 0).splitlines())
