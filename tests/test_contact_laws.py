"""The contact law as a choice (Python, configs) and the defaults defined once in C++."""

from __future__ import annotations

import inspect

import pytest

import tumbler
from tumbler import _core
from tumbler.presets import Config


def test_python_defaults_are_the_engines():
    """Each default lives in cpp/core/defaults.h: the C++ ContactParams, the Python one and
    Simulation's keywords agree with _core.defaults to the bit."""
    d = _core.defaults
    assert d["dt_fraction"] == 1 / 25
    assert d["max_overlap_fraction"] == 0.25
    core, py = _core.ContactParams(), tumbler.ContactParams()
    for name in ("k_n", "e_pp", "e_pw", "mu", "mu_wall", "rolling_r0", "youngs_modulus",
                 "poisson_ratio"):  # fmt: skip
        assert getattr(core, name) == getattr(py, name) == d[name], name
    assert (d["k_n"], d["e_pp"], d["e_pw"], d["mu"], d["mu_wall"], d["rolling_r0"]) == (
        6.0e4, 0.831, 0.97, 0.19, 0.6, 2.5e-5)  # fmt: skip
    assert core.gamma_s == -d["gamma_s_ratio"] == -py.gamma_s_ratio
    assert core.law == py.law == "linear"
    params = inspect.signature(tumbler.Simulation.__init__).parameters
    assert params["dt_fraction"].default == d["dt_fraction"]
    assert params["max_overlap_fraction"].default == d["max_overlap_fraction"]
    # The wall spring of the linear law: 2/7 k_n.
    assert d["wall_spring_ratio"] == 2 / 7


def test_hertz_mindlin_round_trips_through_the_core_and_configs():
    hm = tumbler.ContactParams.hertz_mindlin(youngs_modulus=2e9, poisson_ratio=0.3, mu=0.3)
    back = tumbler.ContactParams.from_core(hm.to_core())
    assert back == hm
    cfg = tumbler.presets.quick()
    cfg.contact = hm
    text = cfg.to_toml()
    assert 'law = "hertz_mindlin"' in text
    again = Config.from_toml_string(text)
    assert again.contact == hm
    assert again.to_toml() == text


def test_a_linear_config_reads_and_writes_as_before():
    """No law key and no Hertz material in a linear-law config left at its defaults: files
    written before the law could be chosen round-trip unchanged."""
    text = tumbler.presets.paper().to_toml()
    assert "\nlaw = " not in text  # (rolling_law is always written: test_rolling_law_default)
    assert "youngs_modulus" not in text
    assert Config.from_toml_string(text).to_toml() == text
    lin = tumbler.presets.paper()
    lin.contact.youngs_modulus = 1e9  # kept when it is not the default
    assert Config.from_toml_string(lin.to_toml()).contact.youngs_modulus == 1e9


def test_config_law_is_validated():
    text = tumbler.presets.quick().to_toml().replace("[contact]", '[contact]\nlaw = "hooke"')
    with pytest.raises(tumbler.presets.ConfigError, match="law must be one of"):
        Config.from_toml_string(text)


def test_switching_the_law_of_a_running_simulation(make_sim):
    """set via Simulation.contact: the dt follows the new law's contact time."""
    sim = make_sim(gravity=(0, -9.81, 0))
    sim.add_particles([[0, 0, 0], [0, 0.003, 0]], [1e-3, 1e-3])
    dt_linear = sim.dt
    sim.contact = tumbler.ContactParams.hertz_mindlin()
    assert sim.contact.law == "hertz_mindlin"
    assert sim.dt == pytest.approx(sim.contact_time() / 25, rel=1e-12)
    assert sim.dt != dt_linear
    sim.step(100)
    sim.contact = tumbler.ContactParams.paper()
    assert sim.dt == dt_linear
