"""Materials and the pair table (docs/model.md, "Materials and the pair table"). Units: SI.

A :class:`Material` is what a species of beads or a wall is made of: its density and,
optionally, its elastic data (``youngs_modulus`` and ``poisson_ratio`` for Hertz-Mindlin, ``k_n``
for the linear law), restitution, friction, rolling-resistance length and surface energy. A
:class:`PairTable` holds the resolved coefficients of every pair that can touch: each pair of
particle materials and each particle material against each wall material, filled from the
mixing rules below and overridden pair by pair (:class:`PairOverride`, the ``[[pairs]]`` list of
a config). The engine receives the table resolved (:meth:`PairTable.to_core`); nothing is mixed
in C++.

Mixing rules (a, b the two materials of a pair; for a wall pair b is the wall's material):

- ``k_n = 2 k_a k_b / (k_a + k_b)`` (springs in series, twice: equal materials give k),
  ``k_a`` the material's ``k_n`` or ``[contact].k_n``;
- ``E* = 1 / ((1 - nu_a^2) / E_a + (1 - nu_b^2) / E_b)``, ``G* = 1 / ((2 - nu_a) / G_a +
  (2 - nu_b) / G_b)`` with ``G = E / (2 (1 + nu))``; equal elastic data give exactly the
  engine's one-material values ``E / (2 (1 - nu^2))`` and ``E / (2 (1 + nu)) / (2 (2 - nu))``;
- restitution, friction and rolling_r0: an override if given; else, when both materials set
  the property, the geometric mean ``sqrt(x_a x_b)`` (friction: or the minimum, with
  ``friction_mixing = "min"``); when one sets it, its value; else the [contact] default of the
  pair's kind (e_pp, mu, rolling_r0 between beads; e_pw, mu_wall, rolling_r0 at a wall);
- ``k_s`` (the linear law's static-friction spring, used at the walls only): an override, else
  ``[contact].k_s``, else -1 (the engine's rule 2/7 k_n of the pair).

Equal values are never put through a mixing formula (``2 k k / (k + k)`` and ``sqrt(e e)``
need not round back to k and e), so a table of one material holds bitwise the numbers of
the engine's one-material run.
"""

from __future__ import annotations

import difflib
import functools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from tumbler import _core
from tumbler import validation as check
from tumbler.contact import ContactParams

#: How the friction of two materials that both set one is mixed (docs/model.md).
FRICTION_MIXING = ("geometric", "min")
#: The material of a config without materials: [contact]'s values, [mixture].density.
IMPLICIT = "contact"
#: Kinds of pair: two particle materials, or a particle material and a wall material.
PARTICLE, WALL = "particle", "wall"
#: The walls of a drum, in the engine's order (WallId): cylinder, low end wall, high end wall.
WALLS = ("cylinder", "end_low", "end_high")

_NAME = re.compile(r"[A-Za-z0-9_-]+")  # a TOML bare key: [materials.NAME] needs no quotes


class MaterialError(ValueError):
    """A material, a pair override or a pair table's input is not valid (the message names the
    material or pair and the key)."""


@dataclass(frozen=True)
class Range:
    """The allowed values of a material's or a pair's property (``tumbler.presets.keys`` lists
    them from here)."""

    unit: str
    low: float
    high: float | None = None
    low_open: bool = True
    high_open: bool = False
    help: str = ""


#: A material's properties; every one but density may be left out (None).
MATERIAL_PROPERTIES: dict[str, Range] = {
    "density": Range("kg/m^3", 0.0, help="material density (unused for a wall)"),
    "youngs_modulus": Range("Pa", 0.0, help="Young's modulus E (Hertz-Mindlin)"),
    "poisson_ratio": Range("", -1.0, 0.5, high_open=True, help="Poisson's ratio (Hertz-Mindlin)"),
    "k_n": Range("N/m", 0.0, help="normal spring (linear law)"),
    "restitution": Range("", 0.0, 1.0, help="restitution, mixed by the geometric mean"),
    "friction": Range(
        "", 0.0, low_open=False, help="Coulomb coefficient, mixed by [contact].friction_mixing"
    ),
    "rolling_r0": Range(
        "m", 0.0, low_open=False, help="rolling-resistance length, mixed by the geometric mean"
    ),
    "surface_energy": Range(
        "J/m^2", 0.0, low_open=False, help="surface energy (stored and checked; no law uses it yet)"
    ),
}
#: What an unset property of a material means.
UNSET: dict[str, str] = {
    "youngs_modulus": "[contact].youngs_modulus",
    "poisson_ratio": "[contact].poisson_ratio",
    "k_n": "[contact].k_n",
    "restitution": "the other material's, else [contact].e_pp / e_pw",
    "friction": "the other material's, else [contact].mu / mu_wall",
    "rolling_r0": "the other material's, else [contact].rolling_r0",
    "surface_energy": "[contact].surface_energy",
}
#: What a ``[[pairs]]`` entry may set besides its ``materials``.
PAIR_PROPERTIES: dict[str, Range] = {
    "restitution": Range("", 0.0, 1.0, help="the pair's restitution"),
    "friction": Range("", 0.0, low_open=False, help="the pair's Coulomb coefficient"),
    "rolling_r0": Range("m", 0.0, low_open=False, help="the pair's rolling-resistance length"),
    "k_n": Range("N/m", 0.0, help="the pair's normal spring (linear law)"),
    "k_s": Range(
        "N/m", 0.0, low_open=False, help="the static-friction spring at a wall (linear law)"
    ),
}


def _unknown(where: str, name: object, allowed: Sequence[str]) -> str:
    close = difflib.get_close_matches(str(name), list(allowed), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"{where} has no key {name!r}{hint}; allowed keys: {', '.join(sorted(allowed))}"


def _value(name: str, value: object, r: Range) -> float:
    return check.real(
        name,
        value,
        r.low,
        r.high,
        low_open=r.low_open,
        high_open=r.high_open,
        unit=r.unit,
        error=MaterialError,
        type_error=None,
        kind="a number",
    )


def _check_name(name: object, what: str = "a material's name") -> str:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise MaterialError(
            f"{what} must be letters, digits, '_' or '-' (a TOML bare key), got {name!r}"
        )
    return name


@dataclass
class Material:
    """A material (docs/model.md, "Materials and the pair table"). Every assignment is
    validated; messages name ``materials.NAME.key``.

    Attributes:
        name: letters, digits, ``_``, ``-`` (the ``NAME`` of its ``[materials.NAME]`` table).
        density: [kg/m^3], > 0 (a wall's is not used).
        youngs_modulus: E [Pa], > 0 (Hertz-Mindlin); None: [contact].youngs_modulus.
        poisson_ratio: nu in (-1, 0.5) (Hertz-Mindlin); None: [contact].poisson_ratio.
        k_n: normal spring [N/m], > 0 (linear law); None: [contact].k_n.
        restitution: in (0, 1]; None: the other material's, else e_pp / e_pw.
        friction: Coulomb coefficient >= 0; None: the other material's, else mu / mu_wall.
        rolling_r0: rolling-resistance length [m] >= 0; None: the other's, else rolling_r0.
        surface_energy: [J/m^2] >= 0; the work of adhesion of a pair (cohesion, docs/model.md
            "Cohesion"); unset: [contact].surface_energy.
    """

    name: str
    density: float
    youngs_modulus: float | None = None
    poisson_ratio: float | None = None
    k_n: float | None = None
    restitution: float | None = None
    friction: float | None = None
    rolling_r0: float | None = None
    surface_energy: float | None = None

    def __setattr__(self, key: str, value: object) -> None:
        if key == "name":
            value = _check_name(value)
        elif key in MATERIAL_PROPERTIES:
            where = f"materials.{self.name}.{key}"
            if value is None:
                if key == "density":
                    raise MaterialError(f"{where} is missing (kg/m^3)")
            else:
                value = _value(where, value, MATERIAL_PROPERTIES[key])
        else:
            raise AttributeError(
                _unknown(
                    f"materials.{getattr(self, 'name', '?')}", key, [f.name for f in fields(self)]
                )
            )
        object.__setattr__(self, key, value)

    def to_dict(self) -> dict[str, float]:
        """Its ``[materials.NAME]`` table: the properties that are set."""
        return {k: getattr(self, k) for k in MATERIAL_PROPERTIES if getattr(self, k) is not None}

    @classmethod
    def from_dict(cls, name: str, table: object) -> Material:
        """The material of a ``[materials.NAME]`` table; MaterialError naming the key."""
        _check_name(name, "a [materials] table's name")
        if not isinstance(table, Mapping):
            raise MaterialError(f"materials.{name} must be a table of properties, got {table!r}")
        for key in table:
            if key not in MATERIAL_PROPERTIES:
                raise MaterialError(_unknown(f"materials.{name}", key, list(MATERIAL_PROPERTIES)))
        if "density" not in table:
            raise MaterialError(f"materials.{name}.density is missing (kg/m^3)")
        return cls(name=name, **table)  # type: ignore[arg-type]


@dataclass
class PairOverride:
    """A ``[[pairs]]`` entry: the coefficients of one pair of materials (either order) that
    win over the mixing rules. It applies to that pair wherever it occurs: between beads of the
    two materials and between a bead of one and a wall of the other. ``k_s`` is the linear
    law's static-friction spring at a wall, so a ``k_s`` for a pair that never meets at a wall
    is refused."""

    materials: tuple[str, str]
    restitution: float | None = None
    friction: float | None = None
    rolling_r0: float | None = None
    k_n: float | None = None
    k_s: float | None = None

    def __setattr__(self, key: str, value: object) -> None:
        if key == "materials":
            value = self._names(value, "pair")
        elif key in PAIR_PROPERTIES:
            if value is not None:
                value = _value(f"{self.label()}.{key}", value, PAIR_PROPERTIES[key])
        else:
            raise AttributeError(_unknown(self.label(), key, [f.name for f in fields(self)]))
        object.__setattr__(self, key, value)

    def label(self, where: str = "pair") -> str:
        """``pairs[1] (glass, steel)``: the entry as messages name it."""
        names = getattr(self, "materials", None)
        return f"{where} ({', '.join(names)})" if names else where

    @staticmethod
    def _names(value: object, where: str) -> tuple[str, str]:
        if (
            isinstance(value, str)
            or not isinstance(value, Sequence)
            or len(value) != 2
            or not all(isinstance(v, str) for v in value)
        ):
            raise MaterialError(
                f"{where}: materials must be a list of two material names, "
                f'such as ["glass", "steel"], got {value!r}'
            )
        return (value[0], value[1])

    def check(self, where: str) -> None:
        """Validate every value again, naming the entry ``where`` (``pairs[1]``): a Python
        user may have replaced a value after construction."""
        names = self._names(self.materials, where)
        label = f"{where} ({', '.join(names)})"
        for key, r in PAIR_PROPERTIES.items():
            value = getattr(self, key)
            if value is not None:
                _value(f"{label}.{key}", value, r)

    def to_dict(self) -> dict[str, Any]:
        """Its ``[[pairs]]`` table: ``materials`` and the values that are set."""
        out: dict[str, Any] = {"materials": list(self.materials)}
        out.update({k: getattr(self, k) for k in PAIR_PROPERTIES if getattr(self, k) is not None})
        return out

    @classmethod
    def from_dict(cls, table: object, where: str = "pair") -> PairOverride:
        """The override of a ``[[pairs]]`` table; MaterialError naming ``where`` (``pairs[1]``),
        the pair and the key."""
        if not isinstance(table, Mapping):
            raise MaterialError(
                f"{where} must be a table (materials = [..., ...] and values), got {table!r}"
            )
        if "materials" not in table:
            raise MaterialError(f'{where}: materials is missing (such as ["glass", "steel"])')
        names = cls._names(table["materials"], where)
        label = f"{where} ({', '.join(names)})"
        for key in table:
            if key != "materials" and key not in PAIR_PROPERTIES:
                raise MaterialError(_unknown(label, key, ["materials", *PAIR_PROPERTIES]))
        values = {}
        for key, value in table.items():
            if key != "materials":
                values[key] = _value(f"{label}.{key}", value, PAIR_PROPERTIES[key])
        return cls(materials=names, **values)


@dataclass(frozen=True)
class PairEntry:
    """The resolved coefficients of one pair (the engine's ``PairCoefficients``).

    Attributes:
        materials: (particle material, other material); the other is a wall's for a wall pair.
        kind: ``"particle"`` or ``"wall"``.
        k_n: normal spring [N/m] (linear law).
        k_s: static-friction spring at a wall [N/m] (linear law); -1: 2/7 k_n. Between beads
            always -1 (the linear law has no spring there).
        restitution, mu, rolling_r0 [m]: as mixed or overridden.
        e_star, g_star: Hertz's effective moduli E*, G* [Pa].
        work_of_adhesion: w [J/m^2] (cohesion, ``[contact] cohesion = "dmt"``): 2 gamma for two
            surfaces of one surface energy gamma, 2 sqrt(gamma_a gamma_b) for two (Berthelot's
            rule); a material without one has [contact].surface_energy.
        sources: where restitution, mu, rolling_r0, k_n and k_s came from, for
            :meth:`PairTable.format` (``"pairs[0]"``, ``"geometric mean"``, ``"min"``, a
            material's name, ``"[contact].mu_wall"``).
    """

    materials: tuple[str, str]
    kind: str
    k_n: float
    k_s: float
    restitution: float
    mu: float
    rolling_r0: float
    e_star: float
    g_star: float
    work_of_adhesion: float = 0.0
    sources: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    def to_core(self) -> Any:
        """This entry as a ``_core.PairCoefficients``."""
        c = _core.PairCoefficients()
        for key in COEFFICIENTS:
            setattr(c, key, getattr(self, key))
        return c


def effective_moduli(e_a: float, nu_a: float, e_b: float, nu_b: float) -> tuple[float, float]:
    """Hertz's E* and G* [Pa] of two materials (Young's moduli [Pa], Poisson's ratios);
    equal materials give exactly the engine's one-material floats (tumbler._core's
    ``hertz_effective_modulus``)."""
    if e_a == e_b and nu_a == nu_b:  # the engine's closed form, bitwise
        return (
            e_a / (2.0 * (1.0 - nu_a * nu_a)),
            e_a / (2.0 * (1.0 + nu_a)) / (2.0 * (2.0 - nu_a)),
        )
    g_a, g_b = e_a / (2.0 * (1.0 + nu_a)), e_b / (2.0 * (1.0 + nu_b))
    e_star = 1.0 / ((1.0 - nu_a * nu_a) / e_a + (1.0 - nu_b * nu_b) / e_b)
    g_star = 1.0 / ((2.0 - nu_a) / g_a + (2.0 - nu_b) / g_b)
    return e_star, g_star


def harmonic_stiffness(k_a: float, k_b: float) -> float:
    """``2 k_a k_b / (k_a + k_b)`` [N/m]; k itself for equal springs."""
    return k_a if k_a == k_b else 2.0 * k_a * k_b / (k_a + k_b)


def geometric_mean(x_a: float, x_b: float) -> float:
    """``sqrt(x_a x_b)``; x itself for equal values."""
    return x_a if x_a == x_b else math.sqrt(x_a * x_b)


def _mixed(
    a: float | None,
    b: float | None,
    names: tuple[str, str],
    default: float,
    default_name: str,
    rule: str = "geometric",
) -> tuple[float, str]:
    """A property of a pair from its two materials' (None: unset), and where it came from."""
    if a is not None and b is not None:
        if a == b:
            return a, names[0] if names[0] == names[1] else "both"
        if rule == "min":
            return min(a, b), "min"
        return math.sqrt(a * b), "geometric mean"
    if a is not None:
        return a, names[0]
    if b is not None:
        return b, names[1]
    return default, default_name


class PairTable:
    """The resolved coefficients of every pair of a run (:meth:`build`).

    Particle materials are numbered (their material id, ``Simulation``'s per-particle
    ``material``) in the order the species name them, small (label 0) first, each once; wall
    materials in the order cylinder, low end wall, high end wall, each once.

    Attributes:
        law: the contact law of the [contact] the table was built with.
        particle_materials: names of the particle materials, by id.
        wall_materials: names of the wall materials, by wall-material index.
        species_materials: the material id of each species, by species label.
        wall_assignment: the wall-material index of the cylinder, the low and the high end wall.
        mesh_assignment: the wall-material index of the mesh wall, or None (no mesh named:
            a mesh takes the cylinder's).
        materials: the :class:`Material` of every name used.
    """

    def __init__(
        self,
        law: str,
        materials: Mapping[str, Material],
        particle_materials: tuple[str, ...],
        wall_materials: tuple[str, ...],
        species_materials: tuple[int, ...],
        wall_assignment: tuple[int, int, int],
        pairs: dict[tuple[int, int], PairEntry],
        walls: dict[tuple[int, int], PairEntry],
        mesh_assignment: int | None = None,
    ) -> None:
        self.law = law
        self.mesh_assignment = mesh_assignment
        self.materials = dict(materials)
        self.particle_materials = particle_materials
        self.wall_materials = wall_materials
        self.species_materials = species_materials
        self.wall_assignment = wall_assignment
        self._pairs = pairs
        self._walls = walls

    # ------------------------------------------------------------------ building
    @classmethod
    def build(
        cls,
        contact: ContactParams,
        materials: Mapping[str, Material] | Sequence[Material],
        species: Sequence[str],
        walls: Sequence[str],
        pairs: Sequence[PairOverride] = (),
        friction_mixing: str = "geometric",
        mesh: str | None = None,
    ) -> PairTable:
        """Resolve the table (module docstring: the mixing rules).

        Args:
            contact: the [contact] parameters: the defaults of what the materials leave unset,
                and the law.
            materials: the materials by name (or a list of them); the names below refer to it.
            species: the material of each species, by species label (small, large).
            walls: the material of the cylinder, or of (cylinder, low end wall, high end wall).
            pairs: overrides; an unknown material, the same pair twice, a pair that no species
                or wall makes, or a ``k_s`` of a pair that never meets at a wall raise
                MaterialError naming ``pairs[i]`` and the pair.
            friction_mixing: ``"geometric"`` or ``"min"``: the friction of two materials that
                both set one.
            mesh: the material of the mesh wall (None: the cylinder's).
        """
        if not isinstance(contact, ContactParams):
            raise TypeError("contact must be a tumbler.ContactParams")
        check.choice("friction_mixing", friction_mixing, FRICTION_MIXING, error=MaterialError)
        if not isinstance(materials, Mapping):
            materials = {m.name: m for m in materials}
        for name, m in materials.items():
            if not isinstance(m, Material):
                raise MaterialError(
                    f"materials.{name} must be a tumbler.materials.Material, got {type(m).__name__}"
                )
            if m.name != name:
                raise MaterialError(f"materials.{name} is named {m.name!r}: the names differ")
        walls = (walls,) * 3 if isinstance(walls, str) else tuple(walls)
        if len(walls) == 1:
            walls = walls * 3
        if len(walls) != 3:
            raise MaterialError(
                f"walls must name the material of the cylinder, or of the "
                f"cylinder and the two end walls; got {walls!r}"
            )
        species = (species,) if isinstance(species, str) else tuple(species)
        if not species:
            raise MaterialError("species must name at least one species' material")
        named = [*(("a species", s) for s in species), *zip(WALLS, walls, strict=True)]
        if mesh is not None:
            named.append(("the mesh wall", mesh))
        for what, name in named:
            if name not in materials:
                raise MaterialError(
                    f"{what} names the material {name!r}, which is not "
                    f"defined{_suggest(name, materials)}"
                )
        particle = tuple(dict.fromkeys(species))
        wall = tuple(dict.fromkeys((*walls, *(() if mesh is None else (mesh,)))))
        species_ids = tuple(particle.index(s) for s in species)
        assignment = tuple(wall.index(w) for w in walls)
        overrides = _overrides(pairs, materials, particle, wall)
        resolve = functools.partial(_resolve, contact, materials, overrides, friction_mixing)
        table_pairs = {
            (i, j): resolve(particle[i], particle[j], PARTICLE)
            for i in range(len(particle))
            for j in range(i, len(particle))
        }
        table_walls = {
            (i, w): resolve(particle[i], wall[w], WALL)
            for i in range(len(particle))
            for w in range(len(wall))
        }
        used = {m: materials[m] for m in (*particle, *wall)}
        return cls(
            contact.law,
            used,
            particle,
            wall,
            species_ids,
            assignment,  # type: ignore[arg-type]
            table_pairs,
            table_walls,
            None if mesh is None else wall.index(mesh),
        )

    @classmethod
    def single(
        cls, contact: ContactParams, density: float = 2500.0, n_species: int = 2
    ) -> PairTable:
        """The table of a run without materials: one material (named ``IMPLICIT``) with
        [contact]'s values and ``density``, for every species and wall; its entries are
        bitwise the engine's ``MaterialTable.single(contact)``."""
        m = Material(IMPLICIT, density)
        return cls.build(contact, {IMPLICIT: m}, [IMPLICIT] * n_species, IMPLICIT)

    # ------------------------------------------------------------------ lookups
    def _particle_id(self, a: str | int) -> int:
        return _index(a, self.particle_materials, "particle material")

    def pair(self, a: str | int, b: str | int) -> PairEntry:
        """The entry of particle materials a and b (names or ids, either order)."""
        i, j = sorted((self._particle_id(a), self._particle_id(b)))
        return self._pairs[(i, j)]

    def wall(self, a: str | int, w: str | int) -> PairEntry:
        """The entry of particle material a against wall material w (names or indices)."""
        return self._walls[(self._particle_id(a), _index(w, self.wall_materials, "wall material"))]

    def at_wall(self, a: str | int, which: str = "cylinder") -> PairEntry:
        """The entry of particle material a against the wall ``which`` (``WALLS``)."""
        k = WALLS.index(check.choice("which", which, WALLS))
        return self.wall(a, self.wall_assignment[k])

    def entries(self) -> list[PairEntry]:
        """Every entry: the particle pairs (a <= b by id), then the wall pairs."""
        return [*self._pairs.values(), *self._walls.values()]

    @property
    def uniform(self) -> bool:
        """Whether every pair and every wall pair in use has the same coefficients as the
        engine's one-material run would (the engine then runs its one-material loop)."""
        pairs = list(self._pairs.values())
        walls = [
            self.wall(a, w)
            for a in range(len(self.particle_materials))
            for w in {*self.wall_assignment, *self._mesh_walls()}
        ]
        first = walls[0]
        return (
            all(p == pairs[0] for p in pairs)
            and all(w == first for w in walls)
            and pairs[0].k_n == first.k_n
            and pairs[0].e_star == first.e_star
            and pairs[0].g_star == first.g_star
        )

    def _mesh_walls(self) -> tuple[int, ...]:
        return () if self.mesh_assignment is None else (self.mesh_assignment,)

    # ------------------------------------------------------------------ output
    def format(self) -> str:
        """The table as text: one line per pair with its coefficients and where each came
        from (what ``tumbler run`` prints). Only the stiffness of the table's law is shown
        (k_n, k_s for the linear law; E*, G* for Hertz-Mindlin)."""
        ids = ", ".join(f"{n} = {i}" for i, n in enumerate(self.particle_materials))

        def where(i: int) -> str:
            names = [WALLS[k] for k, w in enumerate(self.wall_assignment) if w == i]
            return ", ".join([*names, *(["mesh"] if self.mesh_assignment == i else [])])

        walls = ", ".join(f"{n} ({where(i)})" for i, n in enumerate(self.wall_materials))
        hertz = self.law == "hertz_mindlin"
        head = ["pair", "kind", "restitution", "mu", "rolling_r0 [m]"]
        head += ["E* [Pa]", "G* [Pa]"] if hertz else ["k_n [N/m]", "k_s [N/m]"]
        keys = ("restitution", "mu", "rolling_r0") + (() if hertz else ("k_n", "k_s"))
        rows = [head]
        for e in self.entries():
            row = [f"{e.materials[0]} | {e.materials[1]}", e.kind]
            row += [f"{x:.6g}" for x in (e.restitution, e.mu, e.rolling_r0)]
            if hertz:
                row += [f"{e.e_star:.6g}", f"{e.g_star:.6g}"]
            elif e.kind == PARTICLE:  # the linear law has no spring between beads
                row += [f"{e.k_n:.6g}", "-"]
            elif e.k_s < 0:
                ratio = _core.defaults["wall_spring_ratio"]
                row += [f"{e.k_n:.6g}", f"2/7 k_n = {ratio * e.k_n:.6g}"]
            else:
                row += [f"{e.k_n:.6g}", f"{e.k_s:.6g}"]
            rows.append(row)
        froms = ["from"] + [
            ", ".join(f"{k}: {e.sources[k]}" for k in keys if k in e.sources)
            for e in self.entries()
        ]
        widths = [max(len(r[c]) for r in rows) for c in range(len(head))]
        lines = [f"pair table ({self.law} law); particle materials: {ids}; walls: {walls}"]
        for r, f in zip(rows, froms, strict=True):
            cells = [v.ljust(w) for v, w in zip(r, widths, strict=True)]
            lines.append("  " + "  ".join([*cells, f]))
        return "\n".join(line.rstrip() for line in lines)

    def __repr__(self) -> str:
        return (
            f"PairTable(law={self.law!r}, particle_materials={self.particle_materials}, "
            f"wall_materials={self.wall_materials}, "
            f"wall_assignment={self.wall_assignment})"
        )

    def to_core(self) -> Any:
        """The engine's ``_core.MaterialTable``: every entry, and the wall materials of the
        cylinder and the two end walls."""
        table = _core.MaterialTable(len(self.particle_materials), len(self.wall_materials))
        for (i, j), e in self._pairs.items():
            table.set_pair(i, j, e.to_core())
        for (i, w), e in self._walls.items():
            table.set_wall(i, w, e.to_core())
        table.wall_materials = self.wall_assignment
        table.mesh_material = -1 if self.mesh_assignment is None else self.mesh_assignment
        return table


def _suggest(name: str, names: Mapping[str, Any] | Sequence[str]) -> str:
    known = sorted(names)
    close = difflib.get_close_matches(str(name), known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"{hint}; materials: {', '.join(known) if known else 'none'}"


def _index(a: str | int, names: tuple[str, ...], what: str) -> int:
    if isinstance(a, str):
        if a not in names:
            raise KeyError(f"no {what} {a!r} in the table; {what}s: {', '.join(names)}")
        return names.index(a)
    i = check.integer(what, a, 0, len(names) - 1)
    return i


def _overrides(
    pairs: Sequence[PairOverride],
    materials: Mapping[str, Material],
    particle: tuple[str, ...],
    wall: tuple[str, ...],
) -> dict[frozenset[str], tuple[str, PairOverride]]:
    """The overrides by unordered pair of names, checked against the materials and the pairs
    the run makes."""
    out: dict[frozenset[str], tuple[str, PairOverride]] = {}
    for k, p in enumerate(pairs):
        where = f"pairs[{k}]"
        if not isinstance(p, PairOverride):
            raise MaterialError(
                f"{where} must be a tumbler.materials.PairOverride, got {type(p).__name__}"
            )
        p.check(where)
        label = p.label(where)
        a, b = p.materials
        for name in (a, b):
            if name not in materials:
                raise MaterialError(
                    f"{label}: no material {name!r} in [materials]"
                    f"{_suggest(name, [m for m in materials if m != IMPLICIT])}"
                )
        key = frozenset((a, b))
        if key in out:
            raise MaterialError(
                f"{label}: the same pair as {out[key][0]} (a pair may be given "
                "once, in either order)"
            )
        between = a in particle and b in particle
        at_wall = (a in particle and b in wall) or (b in particle and a in wall)
        if not (between or at_wall):
            raise MaterialError(
                f"{label}: no two beads and no bead and wall of these materials meet (particle "
                f"materials: {', '.join(particle)}; wall materials: {', '.join(wall)})"
            )
        if p.k_s is not None and not at_wall:
            raise MaterialError(
                f"{label}.k_s: k_s is the static-friction spring at a wall, and "
                "these materials never meet at one"
            )
        out[key] = (where, p)
    return out


def _resolve(
    contact: ContactParams,
    materials: Mapping[str, Material],
    overrides: Mapping[frozenset[str], tuple[str, PairOverride]],
    friction_mixing: str,
    a_name: str,
    b_name: str,
    kind: str,
) -> PairEntry:
    """One entry: the overrides, else the mixing rules, else [contact]."""
    a, b = materials[a_name], materials[b_name]
    names = (a_name, b_name)
    where, o = overrides.get(frozenset(names), ("", None))
    wall = kind == WALL
    sources: dict[str, str] = {}

    def pick(key: str, mixed: tuple[float, str]) -> float:
        override = getattr(o, "friction" if key == "mu" else key) if o is not None else None
        if override is not None:
            sources[key] = where
            return override
        sources[key] = mixed[1]
        return mixed[0]

    e_default, e_name = (
        (contact.e_pw, "[contact].e_pw") if wall else (contact.e_pp, "[contact].e_pp")
    )
    mu_default, mu_name = (
        (contact.mu_wall, "[contact].mu_wall") if wall else (contact.mu, "[contact].mu")
    )
    restitution = pick(
        "restitution", _mixed(a.restitution, b.restitution, names, e_default, e_name)
    )
    mu = pick("mu", _mixed(a.friction, b.friction, names, mu_default, mu_name, friction_mixing))
    rolling_r0 = pick(
        "rolling_r0",
        _mixed(a.rolling_r0, b.rolling_r0, names, contact.rolling_r0, "[contact].rolling_r0"),
    )
    k_a = a.k_n if a.k_n is not None else contact.k_n
    k_b = b.k_n if b.k_n is not None else contact.k_n
    k_source = (
        "[contact].k_n"
        if a.k_n is None and b.k_n is None
        else "harmonic mean"
        if k_a != k_b
        else a_name
        if a.k_n is not None
        else b_name
    )
    k_n = pick("k_n", (harmonic_stiffness(k_a, k_b), k_source))
    if wall:
        k_s_default = (
            (contact.k_s, "[contact].k_s") if contact.k_s is not None else (-1.0, "2/7 k_n")
        )
        k_s = pick("k_s", k_s_default)
    else:  # the linear law has no spring between beads (viscous friction); the engine's -1
        k_s = -1.0
    e_star, g_star = effective_moduli(
        a.youngs_modulus if a.youngs_modulus is not None else contact.youngs_modulus,
        a.poisson_ratio if a.poisson_ratio is not None else contact.poisson_ratio,
        b.youngs_modulus if b.youngs_modulus is not None else contact.youngs_modulus,
        b.poisson_ratio if b.poisson_ratio is not None else contact.poisson_ratio,
    )
    gamma_a = a.surface_energy if a.surface_energy is not None else contact.surface_energy
    gamma_b = b.surface_energy if b.surface_energy is not None else contact.surface_energy
    # Equal surfaces: 2 gamma exactly (sqrt(gamma gamma) need not round back to gamma).
    w = 2.0 * gamma_a if gamma_a == gamma_b else 2.0 * math.sqrt(gamma_a * gamma_b)
    return PairEntry(names, kind, k_n, k_s, restitution, mu, rolling_r0, e_star, g_star, w, sources)


# --------------------------------------------------------------------------- files
#: The coefficients of a pair table entry, in the order files store them.
COEFFICIENTS = (
    "k_n",
    "k_s",
    "restitution",
    "mu",
    "rolling_r0",
    "e_star",
    "g_star",
    "work_of_adhesion",
)


def table_arrays(table: Any) -> dict[str, Any]:
    """An engine pair table (``_core.MaterialTable``) as plain arrays, for files:
    ``pairs`` (n, n, 8) and ``walls`` (n, n_wall, 8) of the :data:`COEFFICIENTS`, and
    ``wall_materials`` (3,)."""
    import numpy as np  # the model layer's numpy, only here

    n, nw = table.n_materials, table.n_wall_materials
    pairs = np.array(
        [[[getattr(table.pair(a, b), c) for c in COEFFICIENTS] for b in range(n)] for a in range(n)]
    )
    walls = np.array(
        [
            [[getattr(table.wall(a, w), c) for c in COEFFICIENTS] for w in range(nw)]
            for a in range(n)
        ]
    )
    return {"pairs": pairs, "walls": walls, "wall_materials": np.array(table.wall_materials)}


def table_from_arrays(pairs: Any, walls: Any, wall_materials: Any) -> Any:
    """The engine pair table of :func:`table_arrays`' arrays (ValueError if they do not make
    one)."""
    import numpy as np

    pairs, walls = np.asarray(pairs, dtype=float), np.asarray(walls, dtype=float)
    n = pairs.shape[0]
    if pairs.shape != (n, n, len(COEFFICIENTS)) or walls.ndim != 3 or walls.shape[0] != n:
        raise ValueError(
            f"a pair table needs (n, n, {len(COEFFICIENTS)}) pair and (n, n_wall, "
            f"{len(COEFFICIENTS)}) wall coefficients, got {pairs.shape} and "
            f"{walls.shape}"
        )
    table = _core.MaterialTable(n, walls.shape[1])

    def entry(values: Any) -> Any:
        c = _core.PairCoefficients()
        for name, value in zip(COEFFICIENTS, values, strict=True):
            setattr(c, name, float(value))
        return c

    for a in range(n):
        for b in range(a, n):
            table.set_pair(a, b, entry(pairs[a, b]))
        for w in range(walls.shape[1]):
            table.set_wall(a, w, entry(walls[a, w]))
    table.wall_materials = tuple(int(w) for w in wall_materials)
    table.validate()
    return table
