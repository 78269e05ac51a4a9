"""Sizes checked before work starts, and typos refused (issue 31).

A config whose run could not end (a time step from a typo), would not fit the machine (a radius
in the wrong unit: 1e9 beads) or would only allocate (1e9 shells of the order parameter) is
refused by the config itself, in milliseconds and without allocating, with one line naming the
key and the numbers; ``[engine] allow_large = true`` lets it through on purpose. A typo'd
attribute on a config object and a wrong type in a preset's argument are refused by name.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import pickle
import resource
import signal
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import tumbler
import tumbler.simulation
from tumbler import presets
from tumbler.experiment import build
from tumbler.presets import Config, ConfigError
from tumbler.presets import config as config_module
from tumbler.presets.config import MAX_BEADS, MAX_SHELLS
from tumbler.simulation import MAX_RUN_STEPS

ROOT = Path(__file__).resolve().parents[2]
#: "well under a second": the refusals are arithmetic (Hertz-Mindlin's damping, the slowest
#: part, takes some 40 ms); a loaded machine gets ten times that.
FAST = 0.5  # s
#: Python allocations a refusal may make (the config objects, the message): the issue's configs
#: asked numpy for 36 GB (1.5e9 beads) and more.
SMALL = 2 * 2**20  # bytes


def _toml(data: dict) -> str:
    """A config table as TOML text (scalars only, one level of sections)."""
    lines, tables = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append(f"[{key}]")
            tables += [f"{k} = {_value(v)}" for k, v in value.items()]
        else:
            lines.append(f"{key} = {_value(value)}")
    return "\n".join(lines + tables) + "\n"


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if not isinstance(v, str) else f'"{v}"'


def _refused(make, words):
    """``make()`` raises ConfigError with ``words`` in its one-line message, in under FAST
    seconds, with a small Python peak (tracemalloc sees numpy's buffers) and no growth of the
    process's peak resident memory beyond that of a few config objects."""
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(ConfigError) as err:
            make()
        elapsed = time.perf_counter() - start
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    rss_growth = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss_before) * 1024
    message = str(err.value)
    assert "\n" not in message, message
    for w in words:
        assert w in message, (w, message)
    assert elapsed < FAST, (elapsed, message)
    assert peak < SMALL, (peak, message)
    assert rss_growth < 50 * 2**20, (rss_growth, message)
    return message, elapsed


# The issue's configs, with the words each refusal must hold: the key, its value and the numbers.
ISSUE_CASES = {
    # 3.45e9 beads: more than the engine's int32 neighbour list holds (with allow_large too)
    "r_small=1e-5": (
        {"mixture": {"r_small": 1e-5}},
        ["mixture.r_small = 1e-05 m", "3.45e+09 beads", "at most 2.68e+08"],
    ),
    "n_shells=1e9": (
        {"run": {"n_shells": 10**9}},
        ["run.n_shells = 1000000000", f"MAX_SHELLS = {MAX_SHELLS}", "allow_large"],
    ),
    # a paper drum 18 m across: 3.0e8 beads
    "3e8-bead drum": (
        {"drum": {"diameter": 18.15}},
        ["drum.diameter = 18.15 m", "3e+08 beads", "at most 2.68e+08"],
    ),
    "3e8 counted beads": (
        {"drum": {"diameter": 20.0}, "fill": {"n_small": 200_000_000, "n_large": 100_000_000}},
        ["fill.n_small = 200000000", "fill.n_large = 100000000", "3e+08 beads"],
    ),
    # 9e7 beads: past MAX_BEADS but countable (allow_large lets it through)
    "9e7-bead drum": (
        {"drum": {"diameter": 10.0}},
        ["drum.diameter = 10.0 m", "9.11e+07 beads", "MAX_BEADS = 5e+07", "allow_large"],
    ),
    "k_n=1e30": (
        {"contact": {"k_n": 1e30}},
        [
            "contact.k_n = 1e+30 N/m",
            "dt = contact time",
            "2.88e-19 s",
            "32 s is 1.11e+20 steps",
            "MAX_RUN_STEPS = 1e+09",
            "allow_large",
        ],
    ),
    "dt=1e-12": (
        {"dt": 1e-12},
        ["dt = 1e-12 s", "32 s is 3.2e+13 steps", "MAX_RUN_STEPS = 1e+09", "allow_large"],
    ),
    "hertz Y=1e20": (
        {"contact": {"law": "hertz_mindlin", "youngs_modulus": 1e20}},
        ["contact.youngs_modulus = 1e+20 Pa", "1.53e+12 steps", "allow_large"],
    ),
    "file of 375 TB": (
        {
            "drum": {"diameter": 0.7, "length": 0.25},
            "contact": {"k_n": 20.0},
            "run": {"sample_interval": 1e-3, "duration": 1000.0},
        },
        [
            "file would take",
            "run.sample_interval = 0.001 s",
            "run.frame_every = 1",
            "MAX_FILE_BYTES = 1e+12",
            "allow_large",
        ],
    ),
}
#: The cases the engine could not count even on purpose.
ENGINE_LIMITS = {"r_small=1e-5", "3e8-bead drum", "3e8 counted beads"}


@pytest.mark.parametrize("case", sorted(ISSUE_CASES))
def test_the_issues_configs_are_refused_at_once_naming_key_and_numbers(tmp_path, case):
    data, words = ISSUE_CASES[case]
    path = tmp_path / "big.toml"
    path.write_text(_toml(data))

    def in_python():
        cfg = Config()
        for key, value in data.items():
            if isinstance(value, dict):
                if key == "fill" and "n_small" in value:
                    cfg.fill.filling_fraction = None
                for k, v in value.items():
                    setattr(getattr(cfg, key), k, v)
            else:
                setattr(cfg, key, value)
        cfg.validate()

    _refused(lambda: Config.from_dict(data), words)
    message, _ = _refused(lambda: Config.from_toml(path), words)
    assert message.startswith(str(path))
    _refused(in_python, words)


def test_memory_past_the_machine_is_refused_naming_beads_and_gigabytes(monkeypatch):
    """Under a 4 GB budget a 2 m paper drum (3.65e6 beads, ~4.65 GB) is refused; the machine's
    budget is what ``available_memory`` says (physical memory, cgroup, ulimit -v)."""
    monkeypatch.setattr(config_module, "available_memory", lambda: 4e9)
    data = {"drum": {"diameter": 2.0}}
    e = Config().estimate()  # the default drum: far inside
    message, _ = _refused(
        lambda: Config.from_dict(data),
        ["~4.65 GB of memory", "3.65e+06 beads", "drum.diameter = 2.0 m", "80 % of the 4 GB"],
    )
    assert e.memory < 0.3e9
    monkeypatch.setattr(config_module, "available_memory", lambda: 8e9)
    assert Config.from_dict(data).estimate().beads == pytest.approx(3.646e6, rel=1e-3)


def test_available_memory_is_the_machine_or_less():
    physical = config_module.os.sysconf("SC_PAGE_SIZE") * config_module.os.sysconf("SC_PHYS_PAGES")
    got = config_module.available_memory()
    assert 0 < got <= physical


@pytest.mark.parametrize("case", sorted(set(ISSUE_CASES) - ENGINE_LIMITS))
def test_allow_large_lets_each_through_validation(tmp_path, case):
    """The opt-in, in each of its forms, lets the config validate (it is not run); it is written
    to TOML when set (a file records it) and left out when not."""
    data, _ = ISSUE_CASES[case]
    cfg = Config.from_dict(data, allow_large=True)
    assert cfg.engine.allow_large is True
    path = tmp_path / "large.toml"
    path.write_text(_toml({**data, "engine": {"allow_large": True}}))
    assert Config.from_toml(path).engine.allow_large is True
    path.write_text(_toml(data))
    assert Config.from_toml(path, allow_large=True).engine.allow_large is True
    again = Config.from_toml_string(cfg.to_toml())
    assert "allow_large = true" in cfg.to_toml() and again.engine.allow_large is True
    with pytest.raises(ConfigError):
        Config.from_toml_string(dataclasses.replace(cfg, engine=presets.EngineConfig()).to_toml())


@pytest.mark.parametrize("case", sorted(ENGINE_LIMITS))
def test_what_the_engine_cannot_count_is_refused_even_on_purpose(case):
    data, words = ISSUE_CASES[case]
    message, _ = _refused(lambda: Config.from_dict(data, allow_large=True), words)
    assert "allow_large" not in message


def test_allow_large_must_be_a_boolean_and_is_not_written_by_default():
    with pytest.raises(ConfigError, match="engine.allow_large must be true or false"):
        Config.from_dict({"engine": {"allow_large": "yes"}})
    with pytest.raises(ConfigError, match="allow_large must be True or False"):
        Config.from_dict({}, allow_large=1)
    assert "allow_large" not in Config().validate().to_toml()
    assert "allow_large" not in presets.paper().to_dict()["engine"]


def test_the_paper_scale_runs_fit_the_step_limit_with_margin():
    """The paper's 4420-bead split drum at 6e4 N/m for 60 s (plus 2 s of settling): dt =
    1.18e-6 s, 5.3e7 steps; a 25 mm drum at 6e4 N/m for 100 s, r = 1.0 and 0.75 mm (the paper's
    smallest beads: the shortest dt): 8.7e7 and 1.3e8 steps. The limit is 7x the largest."""
    split = presets.paper_split()
    e = split.estimate()
    assert split.contact.k_n == 6e4 and split.run.duration == 60.0 and e.beads == 4420
    assert e.dt == pytest.approx(1.176e-6, rel=1e-3)
    assert e.steps == pytest.approx(62.0 / e.dt) and e.steps < MAX_RUN_STEPS / 15
    for r_small, steps in ((1.0e-3, 8.67e7), (0.75e-3, 1.33e8)):
        cfg = presets.paper(r_small=r_small)
        cfg.run.duration = 100.0
        cfg.validate()
        got = cfg.estimate()
        assert cfg.drum.length == 0.025 and got.steps == pytest.approx(steps, rel=1e-2)
        assert got.steps < MAX_RUN_STEPS / 7
        assert got.memory < 0.5e9 and got.beads < MAX_BEADS / 1000


def test_estimated_dt_is_the_engines():
    """The estimate's contact time and dt are the engine's (``Simulation.contact_time``, built
    as ``from_config`` builds it and given the beads that set it) for both laws, a stiff wall
    spring, other masses, a spin fast enough to set Hertz's impact speed, one species, and a
    lone small bead (its pair partner is then a large one)."""
    cases = [
        {},
        {"contact": {"k_n": 200.0}},
        {"contact": {"k_s": 1e7}},  # the wall spring's period is the shortest
        {"contact": {"law": "hertz_mindlin"}},
        {"contact": {"law": "hertz_mindlin", "youngs_modulus": 1e7, "e_pp": 0.5}},
        {
            "mixture": {"r_small": 0.5e-3, "density": 7800.0},
            "drum": {"rpm": 600.0},
            "contact": {"law": "hertz_mindlin"},
        },
        {"mixture": {"small_fraction": 0.0}},
        {"mixture": {"small_fraction": 1.0}, "contact": {"law": "hertz_mindlin"}},
        {"fill": {"n_small": 1, "n_large": 3}},
    ]
    for data in cases:
        cfg = Config.from_dict(data)
        e = cfg.estimate()
        sim = build(cfg)
        positions, radii, density = [], [], []
        mixture = cfg.mixture.to_mixture()
        for species, count in zip(mixture.species, cfg.bead_counts(), strict=True):
            for _ in range(min(count, 2)):
                positions.append([-0.02 + 0.005 * len(positions), -0.02, 0.0])
                radii.append(species.radius)
                density.append(species.density)
        sim.add_particles(np.array(positions), np.array(radii), 0, np.array(density))
        assert e.contact_time == pytest.approx(sim.contact_time(), rel=1e-12), data
        assert e.dt == pytest.approx(sim.dt, rel=1e-12), data
    wall = Config.from_dict({"contact": {"k_s": 1e7}}).estimate().contact_time
    assert wall < 0.5 * Config().estimate().contact_time  # that case did take the wall spring


def test_an_unsafe_dt_and_a_short_periodic_axis_are_refused_before_the_fill():
    """What the engine refuses only once the beads are in, refused by the config."""
    limit = 0.2 * Config().estimate().contact_time
    _refused(
        lambda: Config.from_dict({"dt": 1e-3}),
        ["dt = 0.001 s is unsafe", f"contact time / 5 = {limit:.4g} s", "contact.k_n"],
    )
    assert Config.from_dict({"dt": limit}).dt == limit  # the bound itself: the engine's too
    sim = build(Config.from_dict({"dt": limit}))
    sim.add_particles([[0.0, -0.02, 0.0], [0.005, -0.02, 0.0]], [1e-3, 1e-3])
    assert sim.dt == limit
    _refused(
        lambda: Config.from_dict({"drum": {"length": 0.006}}),
        ["drum.length = 0.006 m", "periodic axis", "2 (2 R_max + skin) = 0.0064 m"],
    )
    assert Config.from_dict({"drum": {"length": 0.006, "end_walls": True}}).drum.length == 0.006
    _refused(
        lambda: Config.from_dict({"contact": {"k_n": 1e-6}}),
        ["run.sample_interval = 0.1 s", "time step", "(automatic)"],
    )


@contextlib.contextmanager
def _deadline(seconds: float):
    """Raise TimeoutError in the main thread after ``seconds`` (the engine's step loop answers
    signals between its chunks of steps): a run that would never end fails instead of hanging."""

    def expire(signum, frame):
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def test_recorded_runs_and_settling_refuse_more_than_the_step_limit():
    """The recorded run (tumbler.recording.run) and the settling (tumbler.setup.settle) of a
    Simulation used directly are refused like Simulation.run: at once, nothing stepped, naming
    what asked for the steps, unless allow_large."""
    from tumbler.recording import run as recorded_run
    from tumbler.setup import settle

    drum = tumbler.Drum(0.04, 0.008)
    sim = tumbler.Simulation(drum, dt=1e-12, gravity=(0.0, -9.81, 0.0))
    sim.add_particles([[0.0, -0.015, 0.0], [0.004, -0.015, 0.0]], [1e-3, 1e-3])
    with _deadline(10.0), pytest.raises(ValueError, match=r"duration = 1.0 s is 1e\+12 steps"):
        recorded_run(sim, 1.0, sample_interval=0.1, progress=False)
    with _deadline(10.0), pytest.raises(ValueError, match=r"settling for max_time = 2.0 s is 2e"):
        settle(sim, max_time=2.0)
    assert sim.step_count == 0
    with pytest.raises(TypeError, match="allow_large"):
        sim.check_step_budget(10, "x", allow_large="yes")


def test_simulation_run_refuses_more_than_the_step_limit(monkeypatch):
    """``Simulation.run(duration)`` used directly: a dt set too small, or an automatic one from a
    k_n typo, is refused at once naming dt, its origin and the steps; nothing steps;
    ``allow_large=True`` runs past the limit on purpose (shown with a lowered limit)."""
    drum = tumbler.Drum(0.04, 0.008)
    beads = [[0.0, -0.015, 0.0], [0.004, -0.015, 0.0]], [1e-3, 1e-3]
    sim = tumbler.Simulation(drum, dt=1e-12)
    sim.add_particles(*beads)
    start = time.perf_counter()
    with _deadline(10.0), pytest.raises(ValueError) as err:
        sim.run(1.0)  # 1e12 steps: some days
    assert time.perf_counter() - start < FAST
    for w in ["duration = 1.0 s", "1e+12 steps", "dt = 1e-12 s", "set by dt",
              "MAX_RUN_STEPS = 1e+09", "allow_large=True"]:  # fmt: skip
        assert w in str(err.value), str(err.value)
    stiff = tumbler.Simulation(drum, tumbler.ContactParams(k_n=1e30))
    stiff.add_particles(*beads)
    with _deadline(10.0), pytest.raises(ValueError) as err:
        stiff.run(1.0)
    for w in ["k_n = 1e+30 N/m", "automatic dt", "contact time", "3.47e+18 steps of dt = 2.88e-19",
              "MAX_RUN_STEPS"]:  # fmt: skip
        assert w in str(err.value), str(err.value)
    with pytest.raises(ValueError, match=r"k_n = 1e\+30 N/m\): more than the engine can count"):
        stiff.run(30.0)
    assert sim.step_count == stiff.step_count == 0
    with pytest.raises(TypeError, match="allow_large must be True or False"):
        sim.run(1e-12, allow_large="yes")
    monkeypatch.setattr(tumbler.simulation, "MAX_RUN_STEPS", 10)
    soft = tumbler.Simulation(drum, tumbler.ContactParams(k_n=200.0))
    soft.add_particles(*beads)
    with pytest.raises(ValueError, match="more than MAX_RUN_STEPS = 1e\\+01"):
        soft.run(11.4 * soft.dt)
    assert soft.run(11.4 * soft.dt, allow_large=True) == 11 and soft.step_count == 11
    assert soft.run(10 * soft.dt) == 10  # at the limit: runs


SECTIONS = ["drum", "mixture", "fill", "settle", "run", "engine"]
TYPOS = {"drum": ("diamter", "diameter"), "mixture": ("r_smal", "r_small"),
         "fill": ("filing_fraction", "filling_fraction"), "settle": ("max_tim", "max_time"),
         "run": ("durration", "duration"), "engine": ("sort_evry", "sort_every")}  # fmt: skip


@pytest.mark.parametrize("section", SECTIONS)
def test_a_typo_on_a_section_object_names_section_key_and_the_allowed_ones(section):
    cfg = presets.paper()
    part = getattr(cfg, section)
    typo, meant = TYPOS[section]
    with pytest.raises(AttributeError) as err:
        setattr(part, typo, 1.0)
    message = str(err.value)
    allowed = sorted(f.name for f in dataclasses.fields(part))
    for w in [f"[{section}]", repr(typo), f"did you mean {meant!r}", ", ".join(allowed)]:
        assert w in message, message
    assert not hasattr(part, typo)
    with pytest.raises(AttributeError, match="has no key 'zzz'; allowed keys"):
        part.zzz = 1  # nothing close: no suggestion
    setattr(part, meant, getattr(part, meant))  # the real keys still assign


def test_a_typo_on_the_config_and_its_contact_section_is_refused():
    cfg = presets.paper()
    with pytest.raises(AttributeError, match=r"Config has no key 'sed' \(did you mean 'seed'\?\)"):
        cfg.sed = 3
    with pytest.raises(AttributeError, match="'k_nn'"):
        cfg.contact.k_nn = 1.0
    cfg.seed = 3
    assert cfg.validate().seed == 3


def test_strict_configs_still_copy_pickle_and_replace():
    cfg = presets.paper_split()
    for other in (cfg.copy(), copy.deepcopy(cfg), pickle.loads(pickle.dumps(cfg))):
        assert other == cfg and other is not cfg
        assert other.to_toml() == cfg.to_toml()
        with pytest.raises(AttributeError, match="diamter"):
            other.drum.diamter = 0.05
    assert dataclasses.replace(cfg.drum, rpm=5.0).rpm == 5.0
    assert Config.from_toml_string(cfg.to_toml()) == cfg


def test_a_typo_in_a_file_suggests_the_key():
    with pytest.raises(
        ConfigError,
        match=r"unknown key 'drum.diamter' \(did you mean "
        r"'drum.diameter'\?\); allowed keys in \[drum\]",
    ):
        Config.from_dict({"drum": {"diamter": 0.05}})
    with pytest.raises(ConfigError, match=r"unknown key 'sed' \(did you mean 'seed'\?\)"):
        Config.from_dict({"sed": 1})


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda: presets.paper(fill="0.5"), ["paper(): fill", "a number in (0, 1]", "'0.5'"]),
        (lambda: presets.paper(fill=1.5), ["paper(): fill", "1.5"]),
        (lambda: presets.paper(r_small="1mm"), ["paper(): r_small", "[m]", "'1mm'"]),
        (lambda: presets.paper(r_small=2e-3), ["paper(): r_small", "(0, 0.0015]", "0.002"]),
        (lambda: presets.paper(small_fraction=None), ["paper(): small_fraction", "None"]),
        (lambda: presets.paper(arrangement="layered"), ["paper(): arrangement", "'split'"]),
        (lambda: presets.paper(quick="yes"), ["paper(): quick", "True or False"]),
        (lambda: presets.quick(fill=[0.5]), ["quick(): fill", "[0.5]"]),
        (lambda: presets.quick(r_small=math.nan), ["quick(): r_small", "nan"]),
        (lambda: presets.paper_split(quick=1), ["paper_split(): quick", "True or False"]),
        (lambda: presets.make_quick("paper"), ["make_quick(): cfg", "Config", "str"]),
    ],
)
def test_preset_arguments_are_checked_by_name(call, words):
    with pytest.raises(ConfigError) as err:
        call()
    assert isinstance(err.value, ValueError)
    for w in words:
        assert w in str(err.value), str(err.value)


def test_preset_arguments_of_numpy_types_are_numbers():
    cfg = presets.paper(fill=np.float32(0.25), r_small=np.float64(1.25e-3))
    assert cfg.fill.filling_fraction == float(np.float32(0.25))
    assert cfg.name == "paper-f25-r1.25mm-s50-mixed"


def _sweep_cases():
    from tumbler.sweeps import load_sweep  # dask on first use

    for path in sorted((ROOT / "reproduction" / "figures").glob("*.toml")):
        for case in load_sweep(path).cases:
            yield path.name, case


def test_every_example_preset_and_reproduction_case_still_validates():
    """The shipped configs sit inside every limit: examples/*.toml, every preset, the
    reproduction's base and each case of its figure sweeps."""
    configs = {p.name: Config.from_toml(p) for p in sorted((ROOT / "examples").glob("*.toml"))}
    assert len(configs) == len(presets.EXAMPLES)
    configs |= {f"preset {name}": make() for name, make in presets.EXAMPLES.items()}
    configs["base.toml"] = Config.from_toml(ROOT / "reproduction" / "base.toml")
    n_cases = 0
    for name, case in _sweep_cases():
        configs[f"{name}: {case.name}"] = case.config
        n_cases += 1
    assert n_cases > 50
    worst = 0.0
    for name, cfg in configs.items():
        cfg.copy().validate()  # would raise naming the key
        e = cfg.estimate()
        assert not cfg.engine.allow_large, name
        assert e.beads < MAX_BEADS / 1000 and e.steps < MAX_RUN_STEPS / 5, (name, e)
        worst = max(worst, e.steps)
    assert worst > 5e7  # the 6e4 N/m cases are in
