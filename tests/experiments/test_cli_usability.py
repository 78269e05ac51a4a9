"""The command line from a new user's pass (issue 31): a quick start-up, help with examples, a
listing of every config key, ``--set`` overrides typed and validated as in the file and stored
in the run's config, ``--duration``, a snapshot time outside the run refused, and outputs into a
missing folder refused unless ``--mkdir``."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest

import tumbler
from subprocess_env import subprocess_env
from tumbler.cli import main, read_config
from tumbler.io import Trajectory
from tumbler.presets import Config, ConfigError
from tumbler.presets.keys import KEYS, config_keys
from tumbler.simulation import MAX_STEPS

from .conftest import small_config

#: Modules that take seconds to import and that `tumbler --help` does not need.
HEAVY = ("scipy", "matplotlib", "pandas", "dask", "h5py", "xarray")


def _cli(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


# --------------------------------------------------------------------------- start-up
def test_help_and_version_load_no_heavy_module():
    """Importing the CLI and building its parsers (``--help``, ``--version``, ``run --help``)
    loads none of scipy, matplotlib, pandas, dask, h5py, xarray, nor the set-up and file
    layers: sys.modules, which does not depend on the machine's speed. The import itself (past
    the package's numpy and engine) is also timed, with a generous bound: before the lazy
    imports it took 2-6 s here."""
    probe = f"""
import json, sys, time
import tumbler
start = time.perf_counter()
import tumbler.cli
seconds = time.perf_counter() - start
for argv in (["--help"], ["--version"], ["run", "--help"], ["config", "--help"]):
    try:
        tumbler.cli.main(argv)
    except SystemExit as exit:
        assert exit.code == 0, (argv, exit.code)
loaded = [m for m in {HEAVY!r} + ("tumbler.presets", "tumbler.io", "tumbler.setup")
          if m in sys.modules]
print(json.dumps({{"seconds": seconds, "loaded": loaded}}))
"""
    r = subprocess.run([sys.executable, "-c", probe], env=subprocess_env(), capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    found = json.loads(r.stdout.strip().splitlines()[-1])
    assert found["loaded"] == []
    assert found["seconds"] < 1.0


def test_help_shows_examples_and_the_new_options(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    text = capsys.readouterr().out
    assert done.value.code == 0
    for word in ("examples:", "--set drum.rpm=30", "--from run.h5", "tumbler config keys",
                 "--mkdir", "export", "analyze", "sweep"):  # fmt: skip
        assert word in text, word
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = capsys.readouterr().out
    for word in ("--set KEY=VALUE", "--duration SECONDS", "--from RUN.h5", "--from-frame K",
                 "--from-time T", "--from-velocities", "--mkdir", "examples:"):  # fmt: skip
        assert word in text, word
    # the commands whose parsers load slow modules still parse their own options in full
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    assert "--format" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["analyze", "--help"])
    assert "4 small-bead diameters" in capsys.readouterr().out


# --------------------------------------------------------------------------- config keys
def test_config_keys_lists_every_key_with_unit_default_and_range(capsys):
    code, out, _ = _cli(capsys, "config", "keys")
    assert code == 0
    lines = {line.split()[0]: line for line in out.splitlines()[1:] if line.strip()}
    assert set(config_keys(Config())) <= set(lines)
    assert lines["drum.rpm"].split()[1:3] == ["rpm", "15"]
    assert lines["drum.diameter"].split()[1:4] == ["m", "0.07", ">"]
    assert "in (0, 1]" in lines["contact.e_pp"] and "0.831" in lines["contact.e_pp"]
    assert lines["dt"].split()[1:3] == ["s", "none"] and "contact time / 25" in lines["dt"]
    assert "'mixed' | 'split'" in lines["fill.arrangement"]
    assert "integer >= 1" in lines["run.frame_every"]
    assert "in (-1, 0.5)" in lines["contact.poisson_ratio"]
    assert "?" not in out  # every key described


def _outside(key: str) -> list[object]:
    """Values just outside a key's stated range (or of the wrong type)."""
    k = KEYS[key]
    if k.kind == "choice":
        return ["nonsense", 3]
    if k.kind == "bool":
        return ["yes", 1]
    if k.kind in ("text", "texts"):
        return [3] if k.kind == "text" else ["not a list", [1]]
    values: list[object] = ["abc"]
    if k.kind == "integer":
        values.append(1.5)
    if k.low is not None:
        values.append(k.low if k.low_open else np.nextafter(k.low, -math.inf))
        if k.kind == "integer":
            values[-1] = int(k.low) - 1
    if k.high is not None:
        values.append(k.high if k.high_open else np.nextafter(float(k.high), math.inf))
        if k.kind == "integer":
            values[-1] = int(k.high) + 1
    return values


def _with(key: str, value: object) -> dict:
    data = Config().to_dict()
    if key.startswith("fill.n_"):  # explicit counts: both, without a filling fraction
        data["fill"] = {"n_small": 10, "n_large": 10}
    section, _, name = key.rpartition(".")
    (data.setdefault(section, {}) if section else data)[name] = value  # [mesh]: absent
    return data


def test_the_key_table_is_the_configs():
    """Every key of the config is in the table and nothing else, and every value the table
    says is outside a key's range (or of the wrong type) is refused by the config's own
    validation, naming the key: the table is not more permissive than the config."""
    assert set(KEYS) == set(config_keys(Config()))
    assert list(KEYS) == config_keys(Config())  # the order of `tumbler config keys`
    checked = 0
    for key in KEYS:
        for value in _outside(key):
            with pytest.raises(ConfigError) as err:
                Config.from_dict(_with(key, value))
            assert key.rpartition(".")[2] in str(err.value), (key, value, str(err.value))
            checked += 1
    assert checked >= 80
    assert KEYS["engine.sort_every"].high == MAX_STEPS
    assert KEYS["engine.sort_every"].range_text() == "integer in [0, 2**62]"


# --------------------------------------------------------------------------- --set
@pytest.fixture(scope="module")
def config_file(tmp_path_factory):
    cfg = small_config()
    cfg.run.duration = 0.04
    cfg.settle.max_time = 0.2
    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    cfg.write_toml(path)
    return path


def test_set_is_typed_and_validated_as_in_the_file(config_file):
    cfg = read_config(config_file, ["drum.rpm=10", "run.duration=2", "fill.arrangement=split",
                                    "name=my_run", "contact.mu=0.3", "drum.end_walls=false",
                                    "notes=['a', 'b']", "seed=7"])  # fmt: skip
    assert cfg.drum.rpm == 10.0 and cfg.run.duration == 2.0 and cfg.contact.mu == 0.3
    assert cfg.fill.arrangement == "split" and cfg.name == "my_run" and cfg.seed == 7
    assert cfg.contact.k_n == 200.0 and cfg.drum.diameter == 0.04  # the file's other values
    assert cfg.notes[:2] == ["a", "b"] and "--set drum.rpm=10" in cfg.notes[-1]
    assert read_config(config_file, ["drum.rpm=10", "drum.rpm=20"]).drum.rpm == 20.0
    assert read_config(config_file) == Config.from_toml(config_file)
    for override, words in (
        ("drum.rpm=abc", ["drum.rpm", "a number", "'abc'"]),
        ("drum.rpmm=1", ["drum.rpmm", "allowed keys in [drum]"]),
        ("run.frame_every=2.5", ["run.frame_every", "integer"]),
        ("run.duration=-1", ["run.duration", "> 0"]),
        ("contact.e_pp=1.5", ["e_pp", "(0, 1]"]),
        ("drum.end_walls=yes", ["drum.end_walls", "true or false"]),
        ("speed=3", ["speed", "allowed keys"]),
        ("rpm", ["KEY=VALUE"]),
        ("drum.rpm.x=1", ["KEY=VALUE"]),
        ("seed.x=1", ["seed is not a table"]),
    ):
        with pytest.raises(ConfigError) as err:
            read_config(config_file, [override])
        for w in words:
            assert w in str(err.value), (override, str(err.value))


@pytest.fixture(scope="module")
def cli_run(config_file, tmp_path_factory):
    """`tumbler run` with --set and --duration: its output file."""
    out = tmp_path_factory.mktemp("run") / "o.h5"
    assert main(["run", str(config_file), "-o", str(out), "--no-progress", "--set",
                 "drum.rpm=10", "--set", "contact.mu=0.3", "--duration", "0.06"]) == 0  # fmt: skip
    return out


def test_set_and_duration_reach_the_run_and_its_stored_config(cli_run, config_file):
    stored = Config.from_trajectory(cli_run)
    assert stored.drum.rpm == 10.0 and stored.contact.mu == 0.3 and stored.run.duration == 0.06
    assert "--set drum.rpm=10 --set contact.mu=0.3 --set run.duration=0.06" in stored.notes[-1]
    with h5py.File(cli_run, "r") as f:  # what the engine ran, not only the config text
        assert f["parameters/drum"].attrs["rpm"] == 10.0
        assert f["parameters/contact"].attrs["mu"] == 0.3
    with Trajectory(cli_run) as tr:
        assert tr.n_frames == 4 and tr.frame_times[-1] == pytest.approx(0.06, abs=1e-4)


def test_a_bad_set_runs_nothing(config_file, tmp_path, capsys):
    out = tmp_path / "never.h5"
    code, _, err = _cli(capsys, "run", config_file, "-o", out, "--set", "drum.rpm=fast")
    assert code == 2 and err.count("\n") == 1 and "drum.rpm" in err and not out.exists()
    code, _, err = _cli(capsys, "run", config_file, "-o", out, "--from-frame", "0")
    assert code == 1 and "--from" in err and not out.exists()


def test_a_run_past_the_size_limits_is_refused_and_allow_large_lifts_it(
    config_file, tmp_path, capsys
):
    """n_shells = 2e4 is past MAX_SHELLS: refused in one line naming the key and the way to
    run it anyway; --allow-large sets engine.allow_large, and the same config is then read
    (read_config is what tumbler run validates with)."""
    from tumbler.cli import read_config

    out = tmp_path / "never.h5"
    code, _, err = _cli(capsys, "run", config_file, "-o", out, "--set", "run.n_shells=20000")
    assert code == 2 and err.count("\n") == 1 and "n_shells" in err and "allow_large" in err
    assert not out.exists()
    cfg = read_config(config_file, ["run.n_shells=20000", "engine.allow_large=true"])
    assert cfg.run.n_shells == 20000 and cfg.engine.allow_large
    with pytest.raises(SystemExit) as done:
        main(["run", "--help"])
    assert done.value.code == 0 and "--allow-large" in capsys.readouterr().out


# --------------------------------------------------------------------------- snapshot --time
def test_a_snapshot_time_outside_the_run_is_refused(cli_run, tmp_path, capsys):
    with Trajectory(cli_run) as tr:
        t = tr.frame_times
        half = 0.5 * float(tr.file["parameters/run"].attrs["sample_interval"])
    png = tmp_path / "s.png"
    for time in (5.0, t[-1] + 1.2 * half, t[0] - 1.2 * half, -3.0):
        code, _, err = _cli(capsys, "snapshot", cli_run, "--time", repr(float(time)), "-o", png)
        assert code == 1 and err.count("\n") == 1, err
        assert "outside the frames" in err and f"t = 0 .. {t[-1]:.6g} s" in err
        assert not png.exists()
    # within half a sample of the ends: the end frames
    for time, frame_time in ((t[-1] + 0.8 * half, t[-1]), (t[0] - 0.8 * half, t[0])):
        code, out, _ = _cli(capsys, "snapshot", cli_run, "--time", repr(float(time)), "-o", png)
        assert code == 0 and f"t = {frame_time:.4g} s" in out
    assert png.read_bytes()[:4] == b"\x89PNG"


# --------------------------------------------------------------------------- -o into a folder
def test_outputs_into_a_missing_folder_are_refused_unless_mkdir(
    cli_run, config_file, tmp_path, capsys
):
    """run, export, snapshot and analyze refuse an output whose folder is missing, with one
    line naming it and nothing created; with --mkdir they create it. The Python API creates
    it (Experiment.run(output=...))."""
    fast = ["--from", cli_run, "--duration", "0.02", "--no-progress"]  # no fill, no settling
    commands = {
        "run": ("run", config_file, *fast, "-o", "{out}/o.h5"),
        "export": ("export", cli_run, "--format", "lammps-dump", "-o", "{out}/o.dump"),
        "snapshot": ("snapshot", cli_run, "-o", "{out}/o.png"),
        "analyze": ("analyze", cli_run, "-o", "{out}/tables"),
    }
    for name, args in commands.items():
        missing = tmp_path / name / "missing"
        argv = [str(a).format(out=missing) for a in args]
        code, _, err = _cli(capsys, *argv)
        assert code == 1 and err.count("\n") == 1, (name, err)
        assert f"the output folder {missing} does not exist" in err and "--mkdir" in err
        assert not (tmp_path / name).exists()  # nothing created
        code, _, err = _cli(capsys, *argv, "--mkdir")
        assert code == 0, (name, err)
    assert (tmp_path / "run" / "missing" / "o.h5").is_file()
    assert (tmp_path / "export" / "missing" / "o.dump").is_file()
    assert (tmp_path / "snapshot" / "missing" / "o.png").is_file()
    assert (tmp_path / "analyze" / "missing" / "tables" / "summary.csv").is_file()
    # an existing folder needs no flag; a file where the folder should be is refused
    (tmp_path / "plain").write_text("")
    code, _, err = _cli(capsys, "snapshot", cli_run, "-o", tmp_path / "plain" / "s.png")
    assert code == 1 and "is not a folder" in err and str(tmp_path / "plain") in err
    # the Python API keeps creating folders, as Python users expect
    experiment = tumbler.from_config(Config.from_toml(config_file), start_from=cli_run)
    experiment.run(0.02, output=tmp_path / "api" / "deep" / "o.h5", progress=False)
    assert (tmp_path / "api" / "deep" / "o.h5").is_file()
