"""Every key of a config (:class:`tumbler.presets.Config`) with its unit, allowed range and
meaning: what ``tumbler config keys`` lists and what ``tumbler run --set`` may change.

The config's dataclasses carry their defaults but not their units and ranges (those live in
their ``validate`` methods), so they are stated here, once, as a table that the config could
later validate from. It imports nothing of the config (the config may import it). The listing
takes the defaults from a default config's dataclasses (:func:`listing`), and
tests/experiments/test_cli_usability.py checks the table against the config both ways: every
key of the config is here and nothing else, and a value just outside each stated range is
refused by the config's own validation.

The properties of a ``[materials.NAME]`` table and of a ``[[pairs]]`` entry are listed too
(:data:`MATERIAL_KEYS`, :data:`PAIR_KEYS`, from the ranges :mod:`tumbler.materials` validates
with); they are no keys of ``--set`` (a material's name is the user's).

Units: SI (m, s, kg/m^3, N/m, Pa, kg/s, J/m^2), the drum's rotation in rpm; "" for a pure
number.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from tumbler import _core
from tumbler import validation as check
from tumbler.contact import COHESIONS, HERTZ_DAMPINGS, LAWS, ROLLING_LAWS, TANGENTIAL_LAWS
from tumbler.materials import FRICTION_MIXING, MATERIAL_PROPERTIES, PAIR_PROPERTIES, UNSET
from tumbler.setup.coordinates import AXES, DEFAULT_COLUMNS
from tumbler.setup.filling import ARRANGEMENTS, MAX_PACKING
from tumbler.setup.meshes import FORMATS as MESH_FORMATS
from tumbler.simulation import MAX_STEPS


@dataclass(frozen=True)
class Key:
    """One config key.

    Attributes:
        kind: "number", "integer", "bool", "text", "texts" (a list of strings), "numbers",
            "choice",
            "table" (a table, such as a size distribution) or "tables" (a list of tables).
        unit: the unit ("" for a pure number or a text).
        low, high, low_open, high_open: the range of a number or integer (None: unbounded;
            integers are always closed at their bounds).
        choices: the allowed values of a "choice".
        none: what leaving the key out means, for a key whose default is no value.
        also: a constraint that involves other keys.
        help: what the key sets.
    """

    kind: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = True
    high_open: bool = False
    choices: tuple[str, ...] = ()
    none: str = ""
    also: str = ""
    help: str = ""

    def range_text(self) -> str:
        """The allowed values as a message says them: "> 0", "in (0, 1]", "'mixed' | 'split'",
        "true | false", "integer >= 1"."""
        if self.kind == "choice":
            return " | ".join(repr(c) for c in self.choices)
        if self.kind == "bool":
            return "true | false"
        if self.kind == "text":
            return "a string"
        if self.kind == "texts":
            return "a list of strings"
        if self.kind == "numbers":
            return "a list of numbers"
        if self.kind == "table":
            return "a table"
        if self.kind == "tables":
            return "a list of tables"
        if self.kind == "?":
            return "?"
        if self.kind == "integer":  # the largest bound, the engine's 2**62 steps, as a power
            high = "2**62" if self.high == MAX_STEPS else self.high
            return "integer" + check.range_text(self.low, high, False)
        return check.range_text(self.low, self.high, self.low_open, self.high_open).strip() or "any"


def _n(unit: str, low=None, high=None, low_open=True, high_open=False, **kw) -> Key:
    return Key("number", unit, low, high, low_open, high_open, **kw)


def _i(low=None, high=None, **kw) -> Key:
    return Key("integer", "", low, high, False, False, **kw)


#: The largest overlap a bead may have in the engine, / the smaller radius (``fill.max_overlap``).
MAX_OVERLAP = _core.defaults["max_overlap_fraction"]

# fmt: off
#: Every key, as ``section.key`` (top-level keys bare), in the order of the dataclasses.
KEYS: dict[str, Key] = {
    "name": Key("text", help="short identifier"),
    "description": Key("text", help="one line"),
    "notes": Key("texts", help="what a preset changes and why"),
    "seed": _i(0, help="seed of the fill's random numbers"),
    "dt": _n("s", 0.0, none="contact time / 25 (docs/model.md)",
             also="run.sample_interval >= dt / 2", help="time step"),
    "gravity": _n("m/s^2", 0.0, 1e4, help="gravity, along -y"),
    "drum.diameter": _n("m", 0.0, help="drum diameter D"),
    "drum.length": _n("m", 0.0, help="drum length L (the periodic axis)"),
    "drum.rpm": _n("rpm", help="rotation, > 0 counter-clockwise seen from +z"),
    "drum.end_walls": Key("bool", help="flat end walls (false: periodic axis, the paper's)"),
    "drum.material": Key("text", none="the material of [contact]",
                         also="required when the species name materials",
                         help="the walls' material: a [materials.NAME] table's NAME"),
    "drum.end_wall_material": Key("text", none="drum.material", also="with drum.end_walls",
                                  help="the end walls' material, if not drum.material"),
    "contact.law": Key("choice", choices=LAWS, help="contact law"),
    "contact.k_n": _n("N/m", 0.0, help="normal spring constant (linear law)"),
    "contact.e_pp": _n("", 0.0, 1.0, help="particle-particle restitution"),
    "contact.e_pw": _n("", 0.0, 1.0, help="particle-wall restitution"),
    "contact.mu": _n("", 0.0, low_open=False, help="particle-particle friction coefficient"),
    "contact.mu_wall": _n("", 0.0, low_open=False, help="particle-wall friction coefficient"),
    "contact.gamma_s": _n("kg/s", 0.0, low_open=False, none="gamma_s_ratio x gamma_n",
                          help="tangential damping between beads (linear law)"),
    "contact.gamma_s_ratio": _n("", 0.0, help="gamma_s / gamma_n when gamma_s is not given"),
    "contact.k_s": _n("N/m", 0.0, low_open=False, none="2/7 k_n",
                      help="particle-wall tangential spring (linear law)"),
    "contact.rolling_r0": _n("m", 0.0, low_open=False, help="rolling-resistance length r0"),
    "contact.rolling_law": Key("choice", choices=ROLLING_LAWS,
                               help="what the rolling torque opposes"),
    "contact.youngs_modulus": _n("Pa", 0.0, help="Young's modulus (Hertz-Mindlin)"),
    "contact.poisson_ratio": _n("", -1.0, 0.5, high_open=True,
                                help="Poisson's ratio (Hertz-Mindlin)"),
    "contact.hertz_damping": Key("choice", choices=HERTZ_DAMPINGS,
                                 help="how Hertz-Mindlin's damping follows from e"),
    "contact.tangential_law": Key("choice", choices=TANGENTIAL_LAWS, none="the law's own",
                                  help="tangential part between beads"),
    "contact.cohesion": Key("choice", choices=COHESIONS,
                            help="adhesive part (dmt: pull-off 2 pi w R*)"),
    "contact.surface_energy": _n("J/m^2", 0.0, low_open=False,
                                 help="surface energy of beads and walls (cohesion)"),
    "contact.friction_mixing": Key("choice", choices=FRICTION_MIXING,
                                   help="friction of a pair whose two materials both set one: "
                                        "their geometric mean or the smaller"),
    "mixture.r_small": _n("m", 0.0, none="small_distribution", also="<= mixture.r_large",
                          help="small-bead radius"),
    "mixture.r_large": _n("m", 0.0, none="large_distribution", help="large-bead radius"),
    "mixture.density": _n("kg/m^3", 0.0, none="the species' materials' densities",
                          also="not with mixture.small_material",
                          help="material density of the beads"),
    "mixture.small_fraction": _n("", 0.0, 1.0, low_open=False,
                                 help="small beads' share of the bead volume"),
    "mixture.small_distribution": Key("table", none="one radius, r_small",
                                      also="instead of r_small",
                                      help="the small species' radii: {kind = 'uniform' | "
                                           "'normal' | 'lognormal' | 'list' | 'fixed', ...} [m]"),
    "mixture.large_distribution": Key("table", none="one radius, r_large",
                                      also="instead of r_large",
                                      help="the large species' radii, as small_distribution"),
    "mixture.small_material": Key("text", none="the material of [contact], mixture.density",
                                  also="with mixture.large_material and drum.material",
                                  help="the small species' material: a [materials.NAME]'s NAME"),
    "mixture.large_material": Key("text", none="the material of [contact], mixture.density",
                                  also="with mixture.small_material",
                                  help="the large species' material"),
    "fill.filling_fraction": _n("", 0.0, 1.0, none="explicit counts (n_small, n_large)",
                                also="or n_small and n_large, not both",
                                help="share of the drum the bed fills"),
    "fill.n_small": _i(0, none="from filling_fraction", also="with fill.n_large",
                       help="small beads (explicit count)"),
    "fill.n_large": _i(0, none="from filling_fraction", also="with fill.n_small",
                       help="large beads (explicit count)"),
    "fill.arrangement": Key("choice", choices=ARRANGEMENTS, also="not with fill.from_file",
                            help="mixed, or small left / large right"),
    "fill.packing": _n("", 0.0, MAX_PACKING, also="not with fill.from_file",
                       help="bead volume fraction assumed by the fill"),
    "fill.from_file": Key("text", none="the generated fill (filling_fraction or counts)",
                          also="not with filling_fraction, n_small, n_large, arrangement, "
                               "packing; relative to the config file's folder",
                          help="coordinates file of the beads (one row each: radius, centre)"),
    "fill.columns": Key("texts", none=repr(list(DEFAULT_COLUMNS)), also="with fill.from_file",
                        help="the file's columns in order: radius, x, y, z once, species "
                             "(labels 0 small, 1 large: else by radius), skip"),
    "fill.axis": Key("choice", choices=AXES, none="'z'", also="with fill.from_file",
                     help="the file's axis along the drum's axis (becomes z)"),
    "fill.up": Key("choice", choices=AXES, none="'y'", also="with fill.from_file; not axis",
                   help="the file's axis against gravity (becomes y)"),
    "fill.header": _i(0, none="1", also="with fill.from_file",
                      help="lines before the first bead"),
    "fill.radius_tolerance": _n("", 0.0, 1.0, low_open=False, high_open=True, none="1e-3",
                                also="with fill.from_file",
                                help="relative tolerance of a bead's radius against its "
                                     "species' (r_small / r_large or distribution range)"),
    "fill.max_overlap": _n("", 0.0, MAX_OVERLAP, none=f"{MAX_OVERLAP:g} (the engine's)",
                           also="with fill.from_file",
                           help="largest overlap of two beads or a bead and a wall in the "
                                "file, / the smaller radius; more is refused"),
    "fill.relax": _n("s", 0.0, low_open=False, none="0 (none)", also="with fill.from_file",
                     help="relaxation of the file's bed before the settle: drum at rest, "
                          "bead speeds capped (5 % of r_min per contact time), then zeroed"),
    "fill.jitter": _n("m", 0.0, 1e-3, low_open=False, none="0 (none)",
                      also="with fill.from_file",
                      help="every coordinate moved by a uniform random number in [-jitter, "
                           "jitter] (the seed's): runs differing only by a perturbation"),
    "settle.max_time": _n("s", 0.0, help="cap on the settling time"),
    "settle.tolerance": _n("", 0.0, help="at rest when E_kin / sum m g 2R is below"),
    "settle.check_interval": _n("s", 0.0, help="time between the settling checks"),
    "run.duration": _n("s", 0.0, help="rotating run"),
    "run.sample_interval": _n("s", 0.0, also="duration / sample_interval <= 1e8",
                              help="time between samples of the observables"),
    "run.frame_every": _i(1, help="a frame every this many samples"),
    "run.n_shells": _i(1, help="shells of the order parameter q"),
    "engine.sort_every": _i(0, MAX_STEPS, help="steps between spatial sorts (0: never)"),
    "engine.allow_large": Key("bool", help="let a run past the size limits through on purpose"),
    "engine.skin": _n("m", 0.0, 0.1, none="0.2 x the smallest radius",
                      help="Verlet-list skin: more pairs, fewer list rebuilds"),
    "mesh.file": Key("text", none="no mesh file", also="relative to the config file's folder",
                     help="the mesh wall's triangles: STL, or one triangle per row (9 numbers)"),
    "mesh.format": Key("choice", choices=MESH_FORMATS, none="by suffix (.stl: stl)",
                       help="the mesh file's format"),
    "mesh.axis": Key("choice", choices=AXES, also="with mesh.file",
                     help="the mesh file's axis along the drum's axis (becomes z)"),
    "mesh.up": Key("choice", choices=AXES, also="with mesh.file; not axis",
                   help="the mesh file's axis against gravity (becomes y)"),
    "mesh.scale": _n("m", 0.0, also="with mesh.file",
                     help="the mesh file's unit (multiplies its numbers: 0.001 for mm)"),
    "mesh.header": _i(0, also="with mesh.file, a text file",
                      help="lines before the first triangle"),
    "mesh.lifters": _i(0, 1000, help="lifter bars along the cylinder (0: none)"),
    "mesh.lifter_height": _n("m", 0.0, also="with mesh.lifters",
                             help="a lifter's height from the wall into the drum"),
    "mesh.lifter_thickness": _n("m", 0.0, also="with mesh.lifters", help="a lifter's width"),
    "mesh.lifter_phase": _n("deg", help="the first lifter's angle from +x (counter-clockwise)"),
    "mesh.material": Key("text", none="the cylinder's", help="the mesh's [materials.NAME]"),
    "mesh.follows_drum": Key("bool", help="the mesh turns with the drum (else at mesh.rpm)"),
    "mesh.rpm": _n("rpm", none="0 (at rest)", also="with follows_drum = false",
                   help="the mesh's own rate about the axis"),
    "mesh.velocity": Key("numbers", unit="m/s", help="[vx, vy, vz]: the mesh's constant "
                                                     "translation (not along a periodic axis)"),
    "materials": Key("table", none="one material, [contact]'s",
                     help="[materials.NAME] tables, one per material (materials.NAME.* below)"),
    "pairs": Key("tables", none="the mixing rules alone",
                 help="[[pairs]] overrides of pairs of materials (pairs[].* below)"),
    "regions": Key("table", none="no region observables",
                   help="[regions.NAME] tables (type = 'half_space' | 'box' | "
                        "'angular_sector' | 'intersection', ...): beads per region and "
                        "material recorded at every sample (`tumbler regions`)"),
}
# fmt: on


def _property_key(r: Any, none: str = "") -> Key:
    return _n(r.unit, r.low, r.high, r.low_open, r.high_open, none=none, help=r.help)


#: The properties of a ``[materials.NAME]`` table (density required, the others optional).
MATERIAL_KEYS: dict[str, Key] = {
    f"materials.NAME.{name}": _property_key(r, UNSET.get(name, ""))
    for name, r in MATERIAL_PROPERTIES.items()
}
#: The keys of a ``[[pairs]]`` entry: its two materials and what it overrides.
PAIR_KEYS: dict[str, Key] = {
    "pairs[].materials": Key("texts", help='the two materials of the pair, ["glass", "steel"]'),
    **{
        f"pairs[].{name}": _property_key(
            r, "[contact].k_s, else 2/7 k_n" if name == "k_s" else "the mixing rule"
        )
        for name, r in PAIR_PROPERTIES.items()
    },
}


def config_keys(config: Any) -> list[str]:
    """The keys of a config object (``section.key``, top-level keys bare), read from its
    dataclasses: a field whose value is a dataclass is a section; a field of the config with
    ``metadata["section"]`` (``friction_mixing``) is a key of that section, listed after its
    other keys."""
    out = []
    extra = [f for f in dataclasses.fields(config) if "section" in f.metadata]
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if "section" in f.metadata:
            continue
        if dataclasses.is_dataclass(value):
            out.extend(f"{f.name}.{g.name}" for g in dataclasses.fields(value))
            out.extend(f"{f.name}.{g.name}" for g in extra if g.metadata["section"] == f.name)
        else:
            out.append(f.name)
    return out


def _default(config: Any, key: str) -> Any:
    section, _, name = key.rpartition(".")
    held = {f.name for f in dataclasses.fields(config) if f.metadata.get("section") == section}
    if name in held:  # a key of the section held by the config itself
        return getattr(config, name)
    return getattr(getattr(config, section) if section else config, name)


def _text(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, list):
        return "[]" if not value else repr(value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def listing(default_config: Any) -> list[dict[str, str]]:
    """One row per key of ``default_config`` (a default :class:`tumbler.presets.Config`): key,
    unit, default (its value, or what its absence means), allowed range, and what it sets. A
    key the table does not describe yet (added to the config but not here) is listed with "?"
    (the test of this module fails on it)."""
    rows = []
    for key in config_keys(default_config):
        k = KEYS.get(key, Key("?", "?", help="(not described in tumbler.presets.keys)"))
        value = _default(default_config, key)
        notes = [f"none: {k.none}" if k.none else "", k.also]
        text = k.help + "".join(f"; {n}" for n in notes if n)
        rows.append(
            {
                "key": key,
                "unit": k.unit or "-",
                "default": _text(value),
                "range": k.range_text(),
                "help": text,
            }
        )
    for key, k in {**MATERIAL_KEYS, **PAIR_KEYS}.items():
        text = k.help + (f"; none: {k.none}" if k.none else "")
        default = "none" if k.none else "-"
        rows.append(
            {
                "key": key,
                "unit": k.unit or "-",
                "default": default,
                "range": k.range_text(),
                "help": text,
            }
        )
    return rows
