"""Materials and the pair table (tumbler.materials; the config's [materials.NAME], [[pairs]],
mixture.small_material / large_material, drum.material / end_wall_material, [contact]
friction_mixing; docs/model.md, "Materials and the pair table").

The mixing rules on numbers worked out by hand, the one-material table bitwise the engine's,
the overrides, one error line per bad input naming the material or pair and the key, the TOML
round trip, and a config without materials unchanged."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from tumbler import _core
from tumbler import materials as mat
from tumbler.contact import ContactParams
from tumbler.materials import (
    IMPLICIT,
    Material,
    MaterialError,
    PairOverride,
    PairTable,
    effective_moduli,
    geometric_mean,
    harmonic_stiffness,
)
from tumbler.presets import Config, ConfigError
from tumbler.presets.keys import MATERIAL_KEYS, PAIR_KEYS
from tumbler.setup.mixtures import Mixture

ROOT = Path(__file__).resolve().parents[1]

# Soda-lime glass and steel (round numbers of the usual handbook values).
GLASS = dict(
    density=2500.0, youngs_modulus=6.3e10, poisson_ratio=0.23, restitution=0.9, friction=0.3
)
STEEL = dict(density=7850.0, youngs_modulus=2.1e11, poisson_ratio=0.3, friction=0.5, k_n=2e5)


def _config(**extra) -> dict:
    """A small valid config with glass beads in a steel drum, as a TOML dict."""
    data = Config().to_dict()
    data["fill"] = {"n_small": 20, "n_large": 10}
    data["mixture"] = {k: v for k, v in data["mixture"].items() if k != "density"}
    data["mixture"].update(small_material="glass", large_material="glass")
    data["drum"]["material"] = "steel"
    data["materials"] = {"glass": dict(GLASS), "steel": dict(STEEL)}
    for key, value in extra.items():
        data[key] = value
    return data


_FIELDS = ("kind", "k_n", "k_s", "restitution", "mu", "rolling_r0", "e_star", "g_star")


def _numbers(table: PairTable) -> list[tuple]:
    """The entries' kinds and coefficients, without the materials' names."""
    return [tuple(getattr(e, f) for f in _FIELDS) for e in table.entries()]


def _error(data: dict) -> str:
    with pytest.raises(ConfigError) as err:
        Config.from_dict(data)
    text = str(err.value)
    assert "\n" not in text, text  # one line
    return text


# --------------------------------------------------------------------------- mixing rules
def test_effective_moduli_of_glass_and_steel_by_hand():
    # E* = 1 / ((1 - 0.23^2) / 6.3e10 + (1 - 0.3^2) / 2.1e11) = 1 / (1.50333e-11 + 4.33333e-12)
    #    = 1 / 1.936667e-11 = 5.163511e10 Pa
    # G_glass = 6.3e10 / 2.46 = 2.560976e10, G_steel = 2.1e11 / 2.6 = 8.076923e10,
    # G* = 1 / (1.77 / 2.560976e10 + 1.7 / 8.076923e10) = 1 / (6.911428e-11 + 2.104762e-11)
    #    = 1 / 9.016190e-11 = 1.109116e10 Pa
    e_star, g_star = effective_moduli(6.3e10, 0.23, 2.1e11, 0.3)
    assert e_star == pytest.approx(5.163511e10, rel=1e-6)
    assert g_star == pytest.approx(1.109116e10, rel=1e-6)
    assert effective_moduli(2.1e11, 0.3, 6.3e10, 0.23) == (e_star, g_star)  # symmetric
    # and in the table, between a glass and a steel bead and between glass and the steel wall
    table = Config.from_dict(_config()).pair_table()
    assert (table.wall("glass", "steel").e_star, table.wall("glass", "steel").g_star) == (
        e_star,
        g_star,
    )


def test_equal_materials_give_the_engines_one_material_floats_bitwise():
    """E* = Y / (2 (1 - nu^2)) and G* = Y / (2 (1 + nu)) / (2 (2 - nu)) as the engine computes
    them, compared with ==; the case below is one where the general two-material formula
    rounds differently, so the closed form is needed."""
    cases = [(5e8, 0.25), (6.3e10, 0.23), (882406111129.5958, 0.3149753698798422)]
    for y, nu in cases:
        e_star, g_star = effective_moduli(y, nu, y, nu)
        assert e_star == y / (2.0 * (1.0 - nu * nu))
        assert g_star == y / (2.0 * (1.0 + nu)) / (2.0 * (2.0 - nu))
    y, nu = cases[-1]
    assert 1.0 / ((1.0 - nu * nu) / y + (1.0 - nu * nu) / y) != y / (2.0 * (1.0 - nu * nu))
    # springs and means: equal values come back exactly
    k = 745031.7670001122
    assert 2.0 * k * k / (k + k) != k and harmonic_stiffness(k, k) == k
    assert harmonic_stiffness(6e4, 2e5) == pytest.approx(92307.6923077, rel=1e-12)  # 2.4e10/2.6e5
    assert geometric_mean(0.9, 0.6) == pytest.approx(0.7348469228, rel=1e-10)  # sqrt(0.54)


def test_one_material_table_holds_the_contact_parameters_exactly():
    for contact in (
        ContactParams(),
        ContactParams(k_n=200.0, k_s=55.5, e_pp=0.5, mu=0.3, rolling_r0=1e-5),
        ContactParams.hertz_mindlin(
            youngs_modulus=882406111129.5958, poisson_ratio=0.3149753698798422
        ),
    ):
        table = PairTable.single(contact)
        y, nu = contact.youngs_modulus, contact.poisson_ratio
        e_star, g_star = y / (2.0 * (1.0 - nu * nu)), y / (2.0 * (1.0 + nu)) / (2.0 * (2.0 - nu))
        pp, pw = table.pair(0, 0), table.wall(0, 0)
        assert (pp.k_n, pp.k_s, pp.restitution, pp.mu, pp.rolling_r0) == (
            contact.k_n,
            -1.0,
            contact.e_pp,
            contact.mu,
            contact.rolling_r0,
        )
        k_s = -1.0 if contact.k_s is None else contact.k_s
        assert (pw.k_n, pw.k_s, pw.restitution, pw.mu, pw.rolling_r0) == (
            contact.k_n,
            k_s,
            contact.e_pw,
            contact.mu_wall,
            contact.rolling_r0,
        )
        assert (pp.e_star, pp.g_star) == (pw.e_star, pw.g_star) == (e_star, g_star)
        assert table.uniform and table.species_materials == (0, 0)
        assert table.wall_assignment == (0, 0, 0) and table.particle_materials == (IMPLICIT,)
        # a material that sets nothing is [contact]'s: the same numbers
        same = PairTable.build(contact, [Material("glass", 2500.0)], ["glass", "glass"], "glass")
        assert _numbers(same) == _numbers(table)


def test_friction_restitution_and_rolling_mix_by_geometric_mean_or_minimum():
    contact = ContactParams()
    a = Material("a", 2500.0, restitution=0.9, friction=0.3, rolling_r0=4e-5)
    b = Material("b", 2500.0, restitution=0.6, friction=0.5, rolling_r0=1e-5)
    c = Material("c", 2500.0)  # sets nothing
    table = PairTable.build(contact, [a, b, c], ["a", "b"], "c")
    ab = table.pair("a", "b")
    assert ab.restitution == pytest.approx(0.7348469228, rel=1e-10)  # sqrt(0.9 x 0.6)
    assert ab.mu == pytest.approx(0.3872983346, rel=1e-10)  # sqrt(0.3 x 0.5)
    assert ab.rolling_r0 == pytest.approx(2e-5, rel=1e-12)  # sqrt(4e-5 x 1e-5)
    assert table.pair("b", "a") is ab and table.pair(1, 0) is ab
    assert (table.pair("a", "a").mu, table.pair("b", "b").mu) == (0.3, 0.5)
    # only one of the two sets it: its value; neither: [contact] of the pair's kind
    assert (table.wall("a", "c").restitution, table.wall("a", "c").mu) == (0.9, 0.3)
    assert table.wall("b", "c").rolling_r0 == 1e-5
    d = Material("d", 2500.0)
    plain = PairTable.build(contact, [c, d], ["c", "d"], "d")
    assert (plain.pair("c", "d").mu, plain.pair("c", "d").restitution) == (contact.mu, contact.e_pp)
    assert (plain.wall("c", "d").mu, plain.wall("c", "d").restitution) == (
        contact.mu_wall,
        contact.e_pw,
    )
    # friction_mixing = "min": the smaller; the restitution is still the geometric mean
    low = PairTable.build(contact, [a, b, c], ["a", "b"], "c", friction_mixing="min")
    assert low.pair("a", "b").mu == 0.3 and low.pair("a", "b").restitution == ab.restitution
    # k_n: the harmonic mean with a material's own spring, [contact].k_n for one that has none
    e = Material("e", 2500.0, k_n=2e5)
    stiff = PairTable.build(contact, [c, e], ["c", "c"], "e")
    assert stiff.wall("c", "e").k_n == pytest.approx(2 * 6e4 * 2e5 / 2.6e5, rel=1e-12)
    assert stiff.pair("c", "c").k_n == contact.k_n


def test_overrides_win_wherever_the_pair_occurs():
    """mu_wall of glass beads in a steel drum from the pair table: the override, not
    [contact].mu_wall nor the materials' mixed friction."""
    data = _config(
        pairs=[
            {
                "materials": ["steel", "glass"],
                "friction": 0.4,
                "k_s": 1234.0,
                "restitution": 0.7,
                "rolling_r0": 0.0,
                "k_n": 9e4,
            }
        ]
    )
    data["mixture"]["large_material"] = "steel"  # a steel bead meets glass beads too
    cfg = Config.from_dict(data)
    table = cfg.pair_table()
    for entry in (table.wall("glass", "steel"), table.pair("glass", "steel")):
        assert (entry.mu, entry.restitution, entry.rolling_r0, entry.k_n) == (0.4, 0.7, 0.0, 9e4)
        assert entry.sources["mu"] == "pairs[0]"
    assert table.wall("glass", "steel").k_s == 1234.0
    assert table.pair("glass", "steel").k_s == -1.0  # no spring between beads
    # the pairs the override does not name keep the mixing rules
    assert table.pair("glass", "glass").mu == 0.3 and table.wall("steel", "steel").mu == 0.5
    assert table.wall("steel", "steel").k_s == -1.0  # 2/7 k_n, [contact].k_s being unset
    assert table.species_materials == (0, 1) and table.particle_materials == ("glass", "steel")
    text = table.format()
    line = next(x for x in text.splitlines() if "glass | steel" in x and " wall " in x)
    assert "0.4" in line and "1234" in line and "mu: pairs[0]" in line


def test_material_ids_follow_the_species_and_the_walls():
    cfg = Config.from_dict(
        _config(
            materials={
                "glass": GLASS,
                "steel": STEEL,
                "rubber": {"density": 1100.0, "friction": 0.9},
            }
        )
    )
    cfg.mixture.small_material, cfg.mixture.large_material = "steel", "glass"
    cfg.drum.end_walls, cfg.drum.end_wall_material = True, "rubber"
    cfg.validate()
    table = cfg.pair_table()
    assert table.particle_materials == ("steel", "glass") and table.species_materials == (0, 1)
    assert table.wall_materials == ("steel", "rubber") and table.wall_assignment == (0, 1, 1)
    assert table.at_wall("glass", "end_high") is table.wall("glass", "rubber")
    assert table.at_wall("glass", "end_high").mu == pytest.approx(math.sqrt(0.3 * 0.9))
    assert set(table.materials) == {"steel", "glass", "rubber"}
    # densities per species: the materials'
    assert cfg.species_densities() == (7850.0, 2500.0)
    mixture = cfg.to_mixture()
    assert [s.density for s in mixture.species] == [7850.0, 2500.0]
    with pytest.raises(ConfigError, match="Config.to_mixture"):
        cfg.mixture.to_mixture()
    # beads of [contact]'s material in a steel drum: the implicit material, of mixture.density
    plain = Config()
    plain.materials = {"steel": Material("steel", 7850.0, friction=0.5)}
    plain.drum.material = "steel"
    plain.mixture.density = 1800.0
    plain.validate()
    table = plain.pair_table()
    assert table.particle_materials == (IMPLICIT,) and table.wall_materials == ("steel",)
    assert table.materials[IMPLICIT].density == 1800.0
    assert table.wall(IMPLICIT, "steel").mu == 0.5 and table.pair(0, 0).mu == plain.contact.mu
    assert plain.species_densities() == (1800.0, 1800.0)


# --------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: d["materials"]["glass"].update(restitution=1.5),
         ["materials.glass.restitution", "(0, 1]", "1.5"]),
        (lambda d: d["materials"]["glass"].update(frction=0.3),
         ["materials.glass", "'frction'", "did you mean 'friction'"]),
        (lambda d: d["materials"]["steel"].pop("density"), ["materials.steel.density", "missing"]),
        (lambda d: d["materials"]["steel"].update(poisson_ratio=0.5),
         ["materials.steel.poisson_ratio", "(-1, 0.5)"]),
        (lambda d: d["materials"]["steel"].update(surface_energy=-1.0),
         ["materials.steel.surface_energy", ">= 0"]),
        (lambda d: d.update(materials="glass"), ["materials must be a table"]),
        (lambda d: d["materials"].update(contact={"density": 1.0}),
         ["materials.contact", "reserved"]),
        (lambda d: d["materials"].update({"my glass": {"density": 1.0}}),
         ["'my glass'", "bare key"]),
        (lambda d: d.update(pairs=[{"materials": ["glass", "stel"], "friction": 0.4}]),
         ["pairs[0] (glass, stel)", "'stel'", "did you mean 'steel'"]),
        (lambda d: d.update(pairs=[{"materials": ["glass", "steel"], "friction": 0.4},
                                   {"materials": ["steel", "glass"], "restitution": 0.5}]),
         ["pairs[1] (steel, glass)", "same pair as pairs[0]"]),
        (lambda d: d.update(pairs=[{"materials": ["glass", "steel"], "frction": 0.4}]),
         ["pairs[0] (glass, steel)", "'frction'", "did you mean 'friction'"]),
        (lambda d: d.update(pairs=[{"materials": ["glass", "steel"], "friction": -0.1}]),
         ["pairs[0] (glass, steel).friction", ">= 0", "-0.1"]),
        (lambda d: d.update(pairs=[{"materials": ["glass", "steel"], "restitution": 0.0}]),
         ["pairs[0] (glass, steel).restitution", "(0, 1]"]),
        (lambda d: d.update(pairs=[{"materials": ["glass", "steel"], "k_n": "stiff"}]),
         ["pairs[0] (glass, steel).k_n", "'stiff'"]),
        (lambda d: d.update(pairs=[{"materials": ["glass"], "friction": 0.4}]),
         ["pairs[0]", "two material names"]),
        (lambda d: d.update(pairs=[{"friction": 0.4}]), ["pairs[0]", "materials is missing"]),
        (lambda d: d.update(pairs={"materials": ["glass", "steel"]}), ["pairs must be a list"]),
        (lambda d: d.update(pairs=[{"materials": ["steel", "steel"], "friction": 0.4}]),
         ["pairs[0] (steel, steel)", "no two beads and no bead and wall"]),
        (lambda d: d.update(pairs=[{"materials": ["glass", "glass"], "k_s": 10.0}]),
         ["pairs[0] (glass, glass).k_s", "at a wall"]),
        (lambda d: d["mixture"].update(small_material="glas"),
         ["mixture.small_material = 'glas'", "did you mean 'glass'"]),
        (lambda d: d["mixture"].pop("large_material"), ["mixture.large_material", "both species"]),
        (lambda d: d["mixture"].update(density=2500.0), ["mixture.density", "not both"]),
        (lambda d: d["drum"].pop("material"), ["drum.material is missing"]),
        (lambda d: d["drum"].update(material="rubber"),
         ["drum.material = 'rubber'", "materials: glass, steel"]),
        (lambda d: d["drum"].update(end_wall_material="glass"),
         ["drum.end_wall_material", "end_walls = false"]),
        (lambda d: d["contact"].update(friction_mixing="harmonic"),
         ["contact.friction_mixing", "'geometric', 'min'", "'harmonic'"]),
    ],
)  # fmt: skip
def test_each_bad_input_is_one_line_naming_the_material_or_pair_and_the_key(change, words):
    data = _config()
    change(data)
    text = _error(data)
    for w in words:
        assert w in text, (w, text)


def test_errors_of_a_file_name_the_file(tmp_path):
    cfg = Config.from_dict(_config())
    text = cfg.to_toml().replace("friction = 0.3", "friction = -0.3")
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        Config.from_toml(path)
    assert str(err.value).startswith(f"{path}: materials.glass.friction must be")


def test_python_objects_are_checked_on_assignment_and_when_the_config_validates():
    m = Material("glass", 2500.0)
    with pytest.raises(MaterialError, match=r"materials.glass.friction must be a number >= 0"):
        m.friction = -1.0
    with pytest.raises(AttributeError, match="did you mean 'friction'"):
        m.frictoin = 0.3  # type: ignore[attr-defined]
    with pytest.raises(MaterialError, match=r"pair \(glass, steel\).k_s must be"):
        PairOverride(("glass", "steel"), k_s=-1.0)
    cfg = Config.from_dict(_config())
    cfg.pairs.append({"materials": ["glass", "steel"], "friction": 0.25})  # a plain table
    cfg.materials["steel"] = {"density": 7850.0}
    cfg.validate()
    assert isinstance(cfg.pairs[0], PairOverride) and isinstance(cfg.materials["steel"], Material)
    assert cfg.pair_table().wall("glass", "steel").mu == 0.25
    cfg.materials["glass"] = Material("steel", 7850.0)
    with pytest.raises(ConfigError, match="materials.glass is a Material named 'steel'"):
        cfg.validate()


# --------------------------------------------------------------------------- files
def test_a_config_with_materials_round_trips_through_toml():
    data = _config(pairs=[{"materials": ["glass", "steel"], "friction": 0.4, "k_s": 100.0}])
    data["contact"]["friction_mixing"] = "min"
    data["materials"]["glass"]["surface_energy"] = 0.05
    cfg = Config.from_dict(data)
    text = cfg.to_toml()
    assert "[materials.glass]" in text and "[materials.steel]" in text
    assert "[[pairs]]" in text and 'materials = ["glass", "steel"]' in text
    assert 'friction_mixing = "min"' in text.split("[contact]")[1].split("\n\n")[0]
    back = Config.from_toml_string(text)
    assert back == cfg and back.to_toml() == text
    assert back.materials["glass"].surface_energy == 0.05
    assert back.friction_mixing == "min" and back.pair_table().pair(0, 0).mu == 0.3
    assert back.pair_table().entries() == cfg.pair_table().entries()


def test_a_config_without_materials_is_unchanged():
    """The examples, written before materials, read and write byte for byte the same, name
    no material, and their pair table is the one-material table of [contact]."""
    for path in sorted((ROOT / "examples").glob("*.toml")):
        text = path.read_text()
        if "[materials." in text:
            continue
        cfg = Config.from_toml(path)
        assert cfg.to_toml() == text, path
        data = cfg.to_dict()
        assert not {"materials", "pairs"} & set(data) and "friction_mixing" not in data["contact"]
        assert not cfg.uses_materials()
        assert cfg.pair_table().entries() == PairTable.single(cfg.contact).entries()
        m = cfg.mixture
        assert (
            cfg.to_mixture()
            == m.to_mixture()
            == Mixture.binary(m.r_small, m.r_large, m.small_fraction, m.density)
        )


def test_the_glass_in_steel_example_takes_mu_wall_from_the_pair_table():
    cfg = Config.from_toml(ROOT / "examples" / "glass_in_steel.toml")
    assert Config.from_toml_string(cfg.to_toml()) == cfg
    table = cfg.pair_table()
    wall = table.at_wall("glass")
    assert wall.mu != cfg.contact.mu_wall and wall.sources["mu"] != "[contact].mu_wall"
    assert table.wall_materials == ("steel",) and table.particle_materials == ("glass",)
    assert cfg.estimate().beads < 2000  # the quick preset's bed


# --------------------------------------------------------------------------- keys, engine
def test_the_key_listing_states_the_ranges_the_validation_uses():
    """A value just outside each stated range of a material's or a pair's property is
    refused, naming it; the value at the closed end is accepted."""
    checked = 0
    for key, k in {**MATERIAL_KEYS, **PAIR_KEYS}.items():
        if k.kind != "number":
            continue
        name = key.rpartition(".")[2]
        outside = [k.low if k.low_open else np.nextafter(k.low, -math.inf)]
        if k.high is not None:
            outside.append(k.high if k.high_open else np.nextafter(k.high, math.inf))
        for value in outside:
            data = _config()
            if key.startswith("materials."):
                data["materials"]["glass"][name] = float(value)
                where = f"materials.glass.{name}"
            else:
                data["pairs"] = [{"materials": ["glass", "steel"], name: float(value)}]
                where = f"pairs[0] (glass, steel).{name}"
            assert where in _error(data)
            checked += 1
    assert checked >= 15


class _FakeTable:
    def __init__(self, n, n_wall):
        self.n, self.n_wall, self.pairs, self.walls = n, n_wall, {}, {}
        self.wall_materials = None

    def set_pair(self, a, b, c):
        self.pairs[(a, b)] = c

    def set_wall(self, a, w, c):
        self.walls[(a, w)] = c


class _FakeCore:
    class PairCoefficients:
        pass

    MaterialTable = _FakeTable
    defaults = _core.defaults


def test_to_core_hands_every_entry_and_the_walls_materials_to_the_engine(monkeypatch):
    cfg = Config.from_dict(_config())
    cfg.mixture.large_material = "steel"
    cfg.drum.end_walls, cfg.drum.end_wall_material = True, "glass"
    cfg.validate()
    table = cfg.pair_table()
    monkeypatch.setattr(mat, "_core", _FakeCore)
    core = table.to_core()
    assert (core.n, core.n_wall) == (2, 2)
    assert set(core.pairs) == {(0, 0), (0, 1), (1, 1)} and len(core.walls) == 4
    assert core.wall_materials == (0, 1, 1)
    fields = ("k_n", "k_s", "restitution", "mu", "rolling_r0", "e_star", "g_star")
    for (a, b), c in core.pairs.items():
        assert tuple(getattr(c, f) for f in fields) == tuple(
            getattr(table.pair(a, b), f) for f in fields
        )
    for (a, w), c in core.walls.items():
        assert tuple(getattr(c, f) for f in fields) == tuple(
            getattr(table.wall(a, w), f) for f in fields
        )


@pytest.mark.skipif(not hasattr(_core, "MaterialTable"), reason="the engine has no MaterialTable")
def test_the_engines_table_holds_the_resolved_entries():
    cfg = Config.from_dict(_config())
    cfg.mixture.large_material = "steel"
    cfg.validate()
    table = cfg.pair_table()
    core = table.to_core()
    assert (core.n_materials, core.n_wall_materials) == (2, 1)
    assert tuple(core.wall_materials) == (0, 0, 0)
    fields = ("k_n", "k_s", "restitution", "mu", "rolling_r0", "e_star", "g_star")
    for a in range(2):
        for b in range(2):
            assert tuple(getattr(core.pair(a, b), f) for f in fields) == tuple(
                getattr(table.pair(a, b), f) for f in fields
            )
        assert tuple(getattr(core.wall(a, 0), f) for f in fields) == tuple(
            getattr(table.wall(a, 0), f) for f in fields
        )
    if hasattr(_core.MaterialTable, "single"):  # the engine's own one-material table
        for contact in (ContactParams(), ContactParams.hertz_mindlin(k_s=10.0)):
            single = _core.MaterialTable.single(contact.to_core())
            mine = PairTable.single(contact)
            assert tuple(getattr(single.pair(0, 0), f) for f in fields) == tuple(
                getattr(mine.pair(0, 0), f) for f in fields
            )
            assert tuple(getattr(single.wall(0, 0), f) for f in fields) == tuple(
                getattr(mine.wall(0, 0), f) for f in fields
            )


def test_the_docs_example_gives_the_numbers_the_docs_state():
    """docs/model.md, "Materials and the pair table": its TOML, completed to a config, gives
    the coefficients the text after it states."""
    text = (ROOT / "docs" / "model.md").read_text()
    section = text.split("## Materials and the pair table")[1].split("\n## ")[0]
    block = section.split("```toml\n")[1].split("```")[0]
    data = tomllib.loads(block)
    base = Config().to_dict()
    for key in ("drum", "contact", "mixture"):
        data[key] = {**base[key], **data[key]}
    data["mixture"].pop("density")
    data["fill"] = {"n_small": 20, "n_large": 10}
    cfg = Config.from_dict(data)
    table = cfg.pair_table()
    glass = table.pair("glass", "glass")
    assert (glass.mu, glass.restitution) == (0.3, 0.9)
    wall = table.at_wall("glass")
    assert (wall.mu, wall.restitution) == (0.4, 0.9)
    assert wall.e_star == pytest.approx(51.6e9, rel=1e-3)
    assert wall.g_star == pytest.approx(11.1e9, rel=1e-2)
    cfg.pairs = []
    assert cfg.validate().pair_table().at_wall("glass").mu == 0.3  # min(0.3, 0.5)
    cfg.friction_mixing = "geometric"
    assert cfg.validate().pair_table().at_wall("glass").mu == pytest.approx(0.387, abs=5e-4)
