"""Experiment configuration: one nested dataclass, read from and written to TOML.

Every value is SI (m, s, kg/m^3, N/m) except the drum's rotation, given in rpm as in the paper.
Unknown keys and bad values raise :class:`ConfigError` naming the key and what is allowed, before
anything runs; so does a typo'd attribute on a config object (``cfg.drum.diamter = 0.05``:
AttributeError naming the section, the closest key and the allowed ones).

Sizes are checked before anything is allocated (:meth:`Config.estimate`, arithmetic only): the
bead count, the peak memory of the run, its file, the time step and the steps of the settling and
the run, and the order parameter's shells. A config past ``MAX_BEADS``, the memory the machine
has (``MEMORY_FRACTION``), ``MAX_FILE_BYTES``, ``MAX_RUN_STEPS`` or ``MAX_SHELLS`` is refused with
one line naming the key and the numbers, unless ``[engine] allow_large = true`` lets it through
on purpose (``Config.from_toml(path, allow_large=True)``, ``tumbler run --allow-large``). What the
engine cannot count (``ENGINE_MAX_BEADS``, ``ENGINE_MAX_CELLS``) is refused even then.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import functools
import math
import os
import re
import resource
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from tumbler import _core
from tumbler import validation as check
from tumbler.analysis.order_parameter import N_SHELLS
from tumbler.analysis.regions import Region, region_from_dict
from tumbler.contact import ContactParams, as_recorded
from tumbler.io.hdf5 import Trajectory, estimated_size
from tumbler.materials import (
    FRICTION_MIXING,
    IMPLICIT,
    WALL,
    Material,
    MaterialError,
    PairOverride,
    PairTable,
)
from tumbler.recording import SAMPLE_INTERVAL
from tumbler.setup.coordinates import (
    AXES,
    COLUMNS,
    DEFAULT_COLUMNS,
    FileBed,
    check_columns,
    frame_rotation,
    load_bed,
)
from tumbler.setup.filling import (
    ARRANGEMENTS,
    MAX_PACKING,
    PACKING,
    SETTLE_CHECK_INTERVAL,
    SETTLE_MAX_TIME,
    SETTLE_TOLERANCE,
    particle_counts,
    placement_region,
)
from tumbler.setup.meshes import FORMATS, lifters, read_mesh
from tumbler.setup.mixtures import Mixture, SizeDistribution
from tumbler.simulation import MAX_RUN_STEPS, MAX_STEPS


class ConfigError(ValueError):
    """A configuration key is unknown or its value is not allowed."""


#: The most samples a run may record: ~1e8 rows of each observable (and their step and time)
#: are already gigabytes, and more would not fit the engine's step count at sensible dt.
MAX_SAMPLES = 1e8

# Size limits (Config.validate; ``engine.allow_large = true`` lifts them). The paper's drums hold
# 1.4e3 (8 mm) to 9.2e3 beads (25 mm, r = 0.75 mm), need ~0.26 GB and at most 1.3e8 steps (100 s
# at k_n = 6e4 N/m with r = 0.75 mm).
#: The most beads of a run: 5e7 beads are ~60 GB of memory and, at ~2e7 bead-steps/s, 2.5 s per
#: step; the issue's 1.5e9 (r_small = 1e-5 m) is a unit typo.
MAX_BEADS = 50_000_000
#: Shells of the order parameter: 1e4 shells of the paper's drum are 3.5 um wide, 1/300 of a
#: small bead's radius; more only allocate (n_shells = 1e9: gigabytes of empty shells per
#: sample).
MAX_SHELLS = 10_000
#: The share of the memory this process may use (:func:`available_memory`) a run may plan on:
#: the rest is the system's and other processes'.
MEMORY_FRACTION = 0.8
#: The largest run file: 1 TB (the paper's 25 mm drum with r = 0.75 mm, a frame every 0.1 s for
#: 100 s: 0.78 GB).
MAX_FILE_BYTES = 1e12
#: What the engine cannot count, refused even with ``allow_large``: its Verlet list indexes its
#: pairs with int32 offsets (~4 pairs per bead in a packed bed, measured 3.8; 8 allowed), and its
#: cell grid counts cells in an int.
ENGINE_MAX_BEADS = 2**31 // 8
ENGINE_MAX_CELLS = 2**31 - 1
#: Peak memory of a filled, settled and recorded run [bytes]: per bead, and fixed. Measured (VmHWM)
#: at 9.4e3 and 3.8e4 beads of the quick drum: 0.85 kB per bead at the fill (the placement's
#: arrays and cKDTree pairs, then the engine's), 0.96 kB with a recorded run (the checkpoints'
#: state copy); the engine alone 0.64 kB (88e3 beads: ParticleState 172 B, the wall springs 75 B,
#: packed rows 32 B, the Verlet list ~60 B, the workers' halos 56 B each, the sort's copies).
#: 1.2 kB leaves a quarter for other beds. Hertz-Mindlin adds the springs of its pair history
#: (measured +0.28 kB). The fixed part: the interpreter, numpy, scipy, h5py (measured 0.16 GB).
BYTES_PER_BEAD = 1200.0
PAIR_HISTORY_BYTES_PER_BEAD = 400.0
FIXED_BYTES = 2.5e8
#: Bytes per cell of the engine's neighbour grid (its start offset and a cursor, int32 each) and
#: per shell of the order parameter (its arrays at a sample: counts, areas, densities).
CELL_BYTES = 8.0
SHELL_BYTES = 64.0
#: The engine's automatic dt is this fraction of the contact time, and it accepts at most 1/5 of
#: it (cpp/engine/engine.cc: dt_fraction, max_safe_dt).
_DT_FRACTION = _core.defaults["dt_fraction"]
_MAX_DT_FRACTION = 0.2
#: Observers of a config's run (kinetic energy, q, angle of repose), for the file's size.
_N_OBSERVERS = 3
_OPT_IN = "set [engine] allow_large = true to run it anyway"
#: The default gravity [m/s^2] (along -y): the Simulation's.
GRAVITY = 9.81

#: A region's name (``[regions.NAME]``): it names the columns of ``tumbler regions``' table.
REGION_NAME = re.compile(r"[A-Za-z0-9_-]+")


def available_memory() -> float:
    """Bytes of memory this process may use: the machine's physical memory (``os.sysconf``), or
    less under a cgroup's ``memory.max`` (v2) or ``memory.limit_in_bytes`` (v1) or an
    address-space limit (``ulimit -v``: what is left of it). ``inf`` where none is known."""
    limits = [math.inf]
    try:
        limits.append(float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(path).read_text().strip()
        except OSError:
            continue
        if text.isdigit():  # "max": no limit
            limits.append(float(text))
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        used = 0.0
        try:  # the address space taken already (libraries, arenas) counts against the limit
            used = float(Path("/proc/self/statm").read_text().split()[0]) * os.sysconf(
                "SC_PAGE_SIZE"
            )
        except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
            pass
        limits.append(max(float(soft) - used, 0.0))
    return min(limits)


@dataclass(frozen=True)
class SizeEstimate:
    """What a config's run will take, from its values alone (:meth:`Config.estimate`).

    Attributes:
        beads: beads of the fill (float: a typo'd radius gives more than an int64 holds).
        memory: peak memory [bytes]: ``FIXED_BYTES`` + beads x ``BYTES_PER_BEAD`` (+
            ``PAIR_HISTORY_BYTES_PER_BEAD`` for Hertz-Mindlin) + the neighbour grid's cells x
            ``CELL_BYTES`` + n_shells x ``SHELL_BYTES``.
        available_memory: what this process may use [bytes] (:func:`available_memory`).
        file_size: the run's H5MD file [bytes] (``tumbler.io.hdf5.estimated_size``).
        contact_time: the engine's contact time of the lightest beads [s] (docs/model.md,
            "Time step and blow-ups").
        dt: the time step [s]: the config's, or contact_time x dt_fraction (1/25).
        steps: steps of the settling (its ``max_time``) and the run together.
        cells: cells of the engine's neighbour grid.
    """

    beads: float
    memory: float
    available_memory: float
    file_size: float
    contact_time: float
    dt: float
    steps: float
    cells: float

    def __str__(self) -> str:
        return (
            f"{self.beads:.4g} beads, ~{self.memory / 1e9:.3g} GB of memory (of "
            f"{self.available_memory / 1e9:.3g} GB), a ~{self.file_size / 1e9:.3g} GB file, "
            f"dt = {self.dt:.3g} s, {self.steps:.3g} steps"
        )


def _number(
    key: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = True,
    integer: bool = False,
) -> float | int:
    """A number of the config (an integer with ``integer``) in the range, else ConfigError."""
    if integer:
        return check.integer(key, value, low, high, error=ConfigError, type_error=None)
    return check.real(
        key,
        value,
        low,
        high,
        low_open=low_open,
        error=ConfigError,
        type_error=None,
        kind="a number",
    )


def _choice(key: str, value: Any, allowed: tuple[str, ...]) -> str:
    return check.choice(key, value, allowed, error=ConfigError)


def _check_frame(p: str, axis: str | None, up: str | None) -> None:
    """A file's frame (``axis``, ``up``; None: the defaults z, y): each one of AXES, and two
    different axes, else ConfigError naming the section."""
    for name, value in (("axis", axis), ("up", up)):
        if value is not None:
            _choice(f"{p}.{name}", value, AXES)
    try:
        frame_rotation(axis or FILE_DEFAULTS["axis"], up or FILE_DEFAULTS["up"])
    except ValueError as err:
        raise ConfigError(f"{p}.axis and {p}.up: {err}") from None


def _material_name(key: str, value: Any) -> str | None:
    """None, or the name of a material (letters, digits, '_', '-'), else ConfigError."""
    if value is None:
        return None
    if not isinstance(value, str) or not value:
        raise ConfigError(
            f"{key} must be the name of a [materials.NAME] table (a string), got {value!r}"
        )
    return value


def read_toml(path: str | Path, kind: str = "config") -> dict[str, Any]:
    """The tables of a TOML file; a missing, unreadable or malformed file raises
    :class:`ConfigError` naming it (``kind``: what the file is, for the messages)."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{kind} file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not a TOML text file (not UTF-8: {err.reason} at byte {err.start})"
        ) from None
    except OSError as err:
        raise ConfigError(f"{kind} file {str(path)!r} cannot be read: {err.strerror}") from None


def unknown_key(where: str, name: str, allowed: list[str]) -> str:
    """The message for an unknown key ``name`` of ``where`` ("[drum]", "a Config"): the closest
    allowed key (difflib), if one is close, and the allowed ones."""
    close = difflib.get_close_matches(name, allowed, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"{where} has no key {name!r}{hint}; allowed keys: {', '.join(sorted(allowed))}"


class _Strict:
    """A config dataclass that refuses attributes it does not declare (``cfg.drum.diamter =
    0.05`` is a typo, not a new key), as :class:`tumbler.ContactParams` does. ``_where`` names
    it in the message."""

    _where: ClassVar[str] = ""

    def __setattr__(self, name: str, value: Any) -> None:
        allowed = [f.name for f in fields(self)]  # type: ignore[arg-type]
        if name not in allowed:
            raise AttributeError(unknown_key(self._where, name, allowed))
        object.__setattr__(self, name, value)


@dataclass
class DrumConfig(_Strict):
    """diameter D [m], length L [m], rotation [rpm] (> 0 counter-clockwise seen from +z),
    end_walls (False: periodic axis, the paper's setup); ``material``: the name of the walls'
    ``[materials.NAME]`` (None: the material of [contact]), ``end_wall_material``: the end
    walls' if they differ (None: ``material``; only with end_walls)."""

    _where: ClassVar[str] = "[drum] (DrumConfig)"

    diameter: float = 0.07
    length: float = 0.025
    rpm: float = 15.0
    end_walls: bool = False
    material: str | None = None
    end_wall_material: str | None = None

    def validate(self, p: str = "drum") -> None:
        self.diameter = _number(f"{p}.diameter", self.diameter, 0.0)
        self.length = _number(f"{p}.length", self.length, 0.0)
        self.rpm = _number(f"{p}.rpm", self.rpm)
        if not isinstance(self.end_walls, bool):
            raise ConfigError(f"{p}.end_walls must be true or false, got {self.end_walls!r}")
        _material_name(f"{p}.material", self.material)
        _material_name(f"{p}.end_wall_material", self.end_wall_material)
        if self.end_wall_material is not None and not self.end_walls:
            raise ConfigError(
                f"{p}.end_wall_material = {self.end_wall_material!r} is set but the drum has no "
                f"end walls ({p}.end_walls = false): leave it out, or set {p}.end_walls = true"
            )


@dataclass
class MixtureConfig(_Strict):
    """A binary mixture: radii [m] or size distributions, material density [kg/m^3],
    small-bead volume concentration.

    ``small_material`` / ``large_material``: the names of the species' ``[materials.NAME]``
    (both or neither); their densities are then the materials', and ``density`` must be left
    out (None). Neither: both species are of the material of [contact], of ``density``.

    ``small_distribution`` / ``large_distribution``: the radii of a species as a table (a
    :class:`tumbler.setup.SizeDistribution`: ``{kind = "uniform", r_min = ..., r_max = ...}``,
    ``"normal"`` (mean, std, r_min, r_max), ``"lognormal"`` (median, sigma, r_min, r_max),
    ``"list"`` (radii), ``"fixed"`` (radius)), in place of ``r_small`` / ``r_large`` (give one
    of the two per species). The volume shares are then of the expected bead volume, and the
    small species (label 0, the beads q counts) is the one of the smaller mean radius.
    """

    _where: ClassVar[str] = "[mixture] (MixtureConfig)"

    r_small: float | None = 1.0e-3
    r_large: float | None = 1.5e-3
    density: float | None = 2500.0
    small_fraction: float = 0.5
    small_distribution: dict[str, Any] | None = None
    large_distribution: dict[str, Any] | None = None
    small_material: str | None = None
    large_material: str | None = None

    def validate(self, p: str = "mixture") -> None:
        for size in ("small", "large"):
            radius_key, table_key = f"r_{size}", f"{size}_distribution"
            table = getattr(self, table_key)
            if table is None:
                if getattr(self, radius_key) is None:
                    raise ConfigError(f"give {p}.{radius_key} or {p}.{table_key}")
                setattr(
                    self, radius_key, _number(f"{p}.{radius_key}", getattr(self, radius_key), 0.0)
                )
                continue
            if getattr(self, radius_key) is not None:
                raise ConfigError(
                    f"give either {p}.{radius_key} or {p}.{table_key}, not "
                    f"both (in Python: {radius_key}=None)"
                )
            if isinstance(table, SizeDistribution):  # a Python user's object: kept as its table
                table = table.to_dict()
            try:
                distribution = SizeDistribution.from_dict(table, f"{p}.{table_key}")
            except (TypeError, ValueError) as err:
                raise ConfigError(str(err)) from None
            setattr(self, table_key, distribution.to_dict())  # floats, in the canonical order
        small, large = self.distributions()
        if small.mean_radius > large.mean_radius:
            if self.small_distribution is None and self.large_distribution is None:
                raise ConfigError(
                    f"{p}.r_small ({self.r_small} m) must be <= {p}.r_large ({self.r_large} m)"
                )
            raise ConfigError(
                f"{p}: the small species' mean radius ({small.mean_radius:.6g} m) must be <= "
                f"the large species' ({large.mean_radius:.6g} m)"
            )
        small = _material_name(f"{p}.small_material", self.small_material)
        large = _material_name(f"{p}.large_material", self.large_material)
        if (small is None) != (large is None):
            given, missing = ("small", "large") if large is None else ("large", "small")
            raise ConfigError(
                f"{p}.{given}_material is set but {p}.{missing}_material is not: "
                "name the material of both species, or of neither"
            )
        if small is None:
            self.density = _number(f"{p}.density", self.density, 0.0)
        elif self.density is not None:
            raise ConfigError(
                f"give either {p}.density or the species' materials ({p}.small_material = "
                f"{small!r}, {p}.large_material = {large!r}: their densities), not both (in "
                "Python: density=None)"
            )
        self.small_fraction = _number(f"{p}.small_fraction", self.small_fraction, 0.0, 1.0, False)

    def distributions(self) -> tuple[SizeDistribution, SizeDistribution]:
        """The radii of the small and the large species (``fixed`` for r_small / r_large)."""
        return tuple(
            SizeDistribution.fixed(radius) if table is None else SizeDistribution.from_dict(table)
            for radius, table in (
                (self.r_small, self.small_distribution),
                (self.r_large, self.large_distribution),
            )
        )  # type: ignore[return-value]

    def to_mixture(self, densities: tuple[float, float] | None = None) -> Mixture:
        """The :class:`tumbler.setup.Mixture` these values describe (labels: small 0, large 1),
        of ``density``, or of ``densities`` (small, large) [kg/m^3]: the species' materials'
        (:meth:`Config.to_mixture` passes them)."""
        if densities is None:
            if self.density is None:
                raise ConfigError(
                    "the species name materials: their densities are the "
                    "materials' (use Config.to_mixture())"
                )
            densities = (self.density, self.density)
        if self.small_distribution is None and self.large_distribution is None:
            small, large = self.r_small, self.r_large
        else:
            small, large = self.distributions()
        mixture = Mixture.binary(small, large, self.small_fraction, densities[0])
        if densities[1] == densities[0]:
            return mixture
        species = (
            mixture.species[0],
            dataclasses.replace(mixture.species[1], density=densities[1]),
        )
        return Mixture(species, mixture.volume_fractions)


#: The [fill] keys of a fill from a coordinates file, none of them without ``from_file``.
FILE_KEYS = (
    "columns",
    "axis",
    "up",
    "header",
    "radius_tolerance",
    "max_overlap",
    "relax",
    "jitter",
)
#: The [fill] keys of the generated fill, none of them with ``from_file``.
GENERATED_KEYS = ("filling_fraction", "n_small", "n_large", "arrangement", "packing")
#: What a fill from a file takes when its keys are left out: the file's columns and frame,
#: the header lines, the relative radius tolerance of the species' match, the largest overlap
#: read (the engine's limit), no relaxation [s].
FILE_DEFAULTS: dict[str, Any] = {
    "columns": list(DEFAULT_COLUMNS),
    "axis": "z",
    "up": "y",
    "header": 1,
    "radius_tolerance": 1e-3,
    "max_overlap": _core.defaults["max_overlap_fraction"],
    "relax": 0.0,
    "jitter": 0.0,
}


@dataclass
class FillConfig(_Strict):
    """How the drum is filled: a target filling fraction at packing eta, or explicit counts
    (n_small and n_large, then filling_fraction must be absent); arrangement "mixed" | "split".

    Or from a coordinates file (``from_file``, the beads of a bed settled elsewhere, one row
    per bead: :mod:`tumbler.setup.coordinates`), with ``columns``, the file's frame (``axis``,
    ``up``), ``header`` lines, each bead's species from the file's ``species`` column or by its
    radius (the mixture's r_small / r_large or distributions, within ``radius_tolerance``),
    overlaps up to ``max_overlap`` of a radius, every coordinate moved by a uniform random
    number in [-jitter, jitter] [m] (``seed``'s; for runs that differ only by round-off-sized
    perturbations), and ``relax`` seconds of relaxation before the
    settling (:func:`tumbler.setup.coordinates.relax`); the generated fill's keys are then left
    out (None; in Python their defaults are taken as absent). A relative ``from_file`` is taken
    from the config file's folder (``Config.from_toml``) or else the current one, and kept as an
    absolute path once validated, so the run's stored config names the file wherever it is read.
    """

    _where: ClassVar[str] = "[fill] (FillConfig)"

    filling_fraction: float | None = 0.5
    n_small: int | None = None
    n_large: int | None = None
    arrangement: str | None = "mixed"
    packing: float | None = PACKING
    from_file: str | None = None
    columns: list[str] | None = None
    axis: str | None = None
    up: str | None = None
    header: int | None = None
    radius_tolerance: float | None = None
    max_overlap: float | None = None
    relax: float | None = None
    jitter: float | None = None

    def validate(self, p: str = "fill") -> None:
        if self.from_file is not None:
            self._validate_file_keys(p)
            self._drop_generated(p)
            return
        given = [k for k in FILE_KEYS if getattr(self, k) is not None]
        if given:
            raise ConfigError(
                f"{p}.{given[0]} describes a coordinates file, but {p}.from_file is not given"
            )
        if self.arrangement is None:  # left out by a config that no longer reads a file
            self.arrangement = "mixed"
        if self.packing is None:
            self.packing = PACKING
        counts = (self.n_small, self.n_large)
        if any(c is not None for c in counts):
            if self.filling_fraction is not None:
                raise ConfigError(
                    f"give either {p}.filling_fraction or {p}.n_small and {p}.n_large, not both"
                )
            for name in ("n_small", "n_large"):
                value = getattr(self, name)
                if value is None:
                    raise ConfigError(f"{p}.{name} is missing (explicit counts need both)")
                setattr(self, name, _number(f"{p}.{name}", value, 0, None, False, integer=True))
        elif self.filling_fraction is None:
            raise ConfigError(f"give {p}.filling_fraction or {p}.n_small and {p}.n_large")
        else:
            self.filling_fraction = _number(f"{p}.filling_fraction", self.filling_fraction, 0, 1)
        self.arrangement = _choice(f"{p}.arrangement", self.arrangement, ARRANGEMENTS)
        self.packing = _number(f"{p}.packing", self.packing, 0.0, MAX_PACKING)

    def _validate_file_keys(self, p: str) -> None:
        """from_file and the values of the file's keys that are given."""
        if isinstance(self.from_file, os.PathLike):
            self.from_file = os.fspath(self.from_file)
        if not isinstance(self.from_file, str) or not self.from_file.strip():
            raise ConfigError(
                f"{p}.from_file must be the path of a coordinates file (a string), got "
                f"{self.from_file!r}"
            )
        # absolute from here on: the run's stored config names the file wherever it is read
        self.from_file = os.path.abspath(os.path.expanduser(self.from_file))
        if self.columns is not None:
            if isinstance(self.columns, tuple):
                self.columns = list(self.columns)
            if not isinstance(self.columns, list) or not all(
                isinstance(c, str) for c in self.columns
            ):
                raise ConfigError(
                    f"{p}.columns must be a list of column names (of "
                    f"{', '.join(COLUMNS)}), got {self.columns!r}"
                )
            try:
                check_columns(self.columns)
            except ValueError as err:
                raise ConfigError(f"{p}.{err}") from None
        _check_frame(p, self.axis, self.up)
        if self.header is not None:
            self.header = _number(f"{p}.header", self.header, 0, None, False, integer=True)
        if self.radius_tolerance is not None:
            self.radius_tolerance = check.real(
                f"{p}.radius_tolerance",
                self.radius_tolerance,
                0.0,
                1.0,
                low_open=False,
                high_open=True,
                error=ConfigError,
                type_error=None,
                kind="a number",
            )
        if self.max_overlap is not None:
            self.max_overlap = _number(
                f"{p}.max_overlap", self.max_overlap, 0.0, FILE_DEFAULTS["max_overlap"]
            )
        if self.relax is not None:
            self.relax = _number(f"{p}.relax", self.relax, 0.0, low_open=False)
        if self.jitter is not None:
            self.jitter = _number(f"{p}.jitter", self.jitter, 0.0, 1e-3, low_open=False)

    def _drop_generated(self, p: str) -> None:
        """With from_file, the generated fill's keys are absent: refused if set to anything but
        the dataclass's default (which a Python user did not choose), then dropped (None), so
        that the config reads and writes without them."""
        defaults = {f.name: f.default for f in fields(self)}
        given = [
            k
            for k in GENERATED_KEYS
            if getattr(self, k) is not None and getattr(self, k) != defaults[k]
        ]
        if given:
            raise ConfigError(generated_with_file(p, given))
        for k in GENERATED_KEYS:
            setattr(self, k, None)

    def file_option(self, name: str) -> Any:
        """The value of a file key (:data:`FILE_KEYS`): the one given, else its default."""
        value = getattr(self, name)
        return FILE_DEFAULTS[name] if value is None else value


def generated_with_file(p: str, given: list[str]) -> str:
    """The message for the generated fill's keys given with ``from_file``."""
    return (
        f"{p}.from_file fills the drum from a file: leave out {p}."
        f"{f' and {p}.'.join(given)} (the generated fill's {', '.join(GENERATED_KEYS)} do "
        "not apply)"
    )


@dataclass
class SettleConfig(_Strict):
    """Settling before the run (drum at rest): time cap [s], kinetic-energy tolerance
    (E_kin / sum m g 2R), check interval [s]."""

    _where: ClassVar[str] = "[settle] (SettleConfig)"

    max_time: float = SETTLE_MAX_TIME
    tolerance: float = SETTLE_TOLERANCE
    check_interval: float = SETTLE_CHECK_INTERVAL

    def validate(self, p: str = "settle") -> None:
        self.max_time = _number(f"{p}.max_time", self.max_time, 0.0)
        self.tolerance = _number(f"{p}.tolerance", self.tolerance, 0.0)
        self.check_interval = _number(f"{p}.check_interval", self.check_interval, 0.0)


@dataclass
class RunConfig(_Strict):
    """The rotating run: duration [s], sample interval [s] of observables and frames, frames
    every ``frame_every`` samples, shells of the order parameter."""

    _where: ClassVar[str] = "[run] (RunConfig)"

    duration: float = 30.0
    sample_interval: float = SAMPLE_INTERVAL
    frame_every: int = 1
    n_shells: int = N_SHELLS

    def validate(self, p: str = "run") -> None:
        self.duration = _number(f"{p}.duration", self.duration, 0.0)
        self.sample_interval = _number(f"{p}.sample_interval", self.sample_interval, 0.0)
        self.frame_every = _number(f"{p}.frame_every", self.frame_every, 1, None, False, True)
        self.n_shells = _number(f"{p}.n_shells", self.n_shells, 1, None, False, True)
        samples = self.duration / self.sample_interval
        if samples > MAX_SAMPLES:
            raise ConfigError(
                f"{p}.duration / {p}.sample_interval = {samples:.3g} samples: at most "
                f"{MAX_SAMPLES:.0e} fit a run's file (shorten {p}.duration or lengthen "
                f"{p}.sample_interval)"
            )


@dataclass
class EngineConfig(_Strict):
    """Engine options of a config's runs (settling included). ``sort_every``: steps between the
    engine's spatial reorderings of its rows (0: never; see ``tumbler.Simulation``). Files are
    written in particle-id order whatever the row order, so sorting only makes runs faster.
    ``allow_large``: run a config past the size limits (``MAX_BEADS``, the machine's memory,
    ``MAX_FILE_BYTES``, ``MAX_RUN_STEPS``, ``MAX_SHELLS``; :meth:`Config.estimate`) on purpose;
    written to TOML only when true. ``skin``: the Verlet list's skin [m] (None, the default:
    0.2 x the smallest radius, the best on the paper's drum). The list holds every pair closer
    than R_i + R_j + skin and is rebuilt once a bead has moved skin / 2: a larger skin means
    more pairs per step but fewer rebuilds. It changes no contact that is found (results
    agree to round-off, from the order of the sums), only the cost. At most the largest bead's
    diameter (:meth:`Config.validate`): a wider skin lists beads beyond the nearest ones at no
    gain, and its list grows as the cube of the skin."""

    _where: ClassVar[str] = "[engine] (EngineConfig)"

    sort_every: int = 1000
    allow_large: bool = False
    skin: float | None = None

    def validate(self, p: str = "engine") -> None:
        self.sort_every = _number(f"{p}.sort_every", self.sort_every, 0, None, False, True)
        if self.skin is not None:
            self.skin = _number(f"{p}.skin", self.skin, 0.0, 0.1)
        if self.sort_every > MAX_STEPS:
            raise ConfigError(
                f"{p}.sort_every must be an integer >= 0 and <= {MAX_STEPS} "
                f"(steps the engine counts), got {self.sort_every!r}"
            )
        if not isinstance(self.allow_large, bool):
            raise ConfigError(f"{p}.allow_large must be true or false, got {self.allow_large!r}")


@dataclass
class MeshConfig(_Strict):
    """The drum's mesh wall (docs/model.md, "Mesh walls"): triangles read from ``file`` (STL, or
    one triangle per row of a text file such as the benchmark's walls.txt; ``format``, ``axis``,
    ``up``, ``scale`` and ``header`` as :func:`tumbler.setup.read_mesh` takes them) and/or
    ``lifters`` bars along the cylinder (``lifter_height``, ``lifter_thickness`` [m],
    ``lifter_phase`` [deg] of the first from +x), as one rigid body: turning with the drum
    (``follows_drum``) or at its own ``rpm``, translating at ``velocity`` [m/s]; ``material``:
    the name of its ``[materials.NAME]`` (None: the cylinder's). No file and no lifters: no
    mesh (and no [mesh] table written). A relative ``file`` is taken from the config file's
    folder and kept absolute."""

    _where: ClassVar[str] = "[mesh] (MeshConfig)"

    file: str | None = None
    format: str | None = None
    axis: str = "z"
    up: str = "y"
    scale: float = 1.0
    header: int = 1
    lifters: int = 0
    lifter_height: float | None = None
    lifter_thickness: float | None = None
    lifter_phase: float = 0.0
    material: str | None = None
    follows_drum: bool = True
    rpm: float | None = None
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    @property
    def empty(self) -> bool:
        return self.file is None and self.lifters == 0

    def validate(self, p: str = "mesh") -> None:
        if self.file is not None:
            if isinstance(self.file, os.PathLike):
                self.file = os.fspath(self.file)
            if not isinstance(self.file, str) or not self.file.strip():
                raise ConfigError(f"{p}.file must be the path of a mesh file, got {self.file!r}")
            self.file = os.path.abspath(os.path.expanduser(self.file))
        if self.format is not None and self.format not in FORMATS:
            raise ConfigError(
                f"{p}.format must be one of {', '.join(FORMATS)}, got {self.format!r}"
            )
        _check_frame(p, self.axis, self.up)
        self.scale = _number(f"{p}.scale", self.scale, 0.0)
        self.header = _number(f"{p}.header", self.header, 0, None, False, integer=True)
        self.lifters = _number(f"{p}.lifters", self.lifters, 0, 1000, False, integer=True)
        if self.lifters:
            for key in ("lifter_height", "lifter_thickness"):
                if getattr(self, key) is None:
                    raise ConfigError(f"{p}.lifters = {self.lifters} needs {p}.{key} [m]")
                setattr(self, key, _number(f"{p}.{key}", getattr(self, key), 0.0))
        else:
            given = [
                k for k in ("lifter_height", "lifter_thickness") if getattr(self, k) is not None
            ]
            if given:
                raise ConfigError(f"{p}.{given[0]} is set but {p}.lifters = 0")
        self.lifter_phase = _number(f"{p}.lifter_phase", self.lifter_phase)
        _material_name(f"{p}.material", self.material)
        if not isinstance(self.follows_drum, bool):
            raise ConfigError(f"{p}.follows_drum must be true or false, got {self.follows_drum!r}")
        if self.rpm is not None:
            if self.follows_drum:
                raise ConfigError(
                    f"{p}.rpm is the mesh's own rate: set {p}.follows_drum = false with it"
                )
            self.rpm = _number(f"{p}.rpm", self.rpm)
        v = self.velocity
        if not (isinstance(v, list | tuple) and len(v) == 3):
            raise ConfigError(f"{p}.velocity must be 3 numbers [m/s], got {v!r}")
        self.velocity = [_number(f"{p}.velocity[{k}]", c) for k, c in enumerate(v)]

    def build(self, drum: DrumConfig) -> Any:
        """The :class:`tumbler.mesh.Mesh` (the file's triangles, then the lifters), or None."""
        if self.empty:
            return None
        parts = []
        if self.file is not None:
            try:
                parts.append(
                    read_mesh(self.file, self.format, self.axis, self.up, self.scale, self.header)
                )
            except (OSError, ValueError) as err:
                raise ConfigError(f"mesh.file: {err}") from None
        if self.lifters:
            try:
                parts.append(
                    lifters(
                        0.5 * drum.diameter,
                        drum.length,
                        self.lifters,
                        self.lifter_height,
                        self.lifter_thickness,
                        math.radians(self.lifter_phase),
                    )
                )
            except ValueError as err:
                raise ConfigError(f"mesh.{err}") from None
        mesh = parts[0]
        for part in parts[1:]:
            mesh = mesh + part
        return mesh


_SECTIONS = {
    "drum": DrumConfig,
    "contact": ContactParams,
    "mixture": MixtureConfig,
    "fill": FillConfig,
    "settle": SettleConfig,
    "run": RunConfig,
    "engine": EngineConfig,
    "mesh": MeshConfig,
}


@dataclass
class Config(_Strict):
    """A complete experiment: drum, contact law, mixture, filling, settling, run and engine
    options, and the materials (docs/model.md, "Materials and the pair table").

    Attributes:
        name: short identifier. description: one line. notes: what a preset changes and why.
        seed: seed of the filling's random numbers.
        dt: time step [s]; None: contact time / 25 (docs/model.md, "Time step and blow-ups").
        gravity: g [m/s^2], along -y (written to TOML only when not 9.81).
        materials: the ``[materials.NAME]`` tables, by name (:class:`tumbler.materials.Material`;
            a plain dict of properties is converted when validated). Named by
            ``mixture.small_material`` / ``large_material`` and ``drum.material`` /
            ``end_wall_material``; empty: one material, [contact]'s, as before materials.
        pairs: the ``[[pairs]]`` overrides (:class:`tumbler.materials.PairOverride`, or tables).
        regions: the ``[regions.NAME]`` tables, by name: regions of the drum whose beads a run
            counts per material at every sample (:func:`tumbler.analysis.regions.
            region_from_dict`'s tables; a :class:`~tumbler.analysis.regions.Region` is turned
            into its table when validated); empty: no region observables.
        friction_mixing: ``[contact] friction_mixing``: "geometric" (default) or "min", the
            friction of a pair whose two materials both set one (held here, not in
            :class:`tumbler.ContactParams`, which the engine receives; written to TOML in
            [contact] when "min").
    """

    _where: ClassVar[str] = "Config"

    name: str = "custom"
    description: str = ""
    notes: list[str] = field(default_factory=list)
    seed: int = 0
    dt: float | None = None
    gravity: float = GRAVITY
    drum: DrumConfig = field(default_factory=DrumConfig)
    contact: ContactParams = field(default_factory=ContactParams.paper)
    mixture: MixtureConfig = field(default_factory=MixtureConfig)
    fill: FillConfig = field(default_factory=FillConfig)
    settle: SettleConfig = field(default_factory=SettleConfig)
    run: RunConfig = field(default_factory=RunConfig)
    engine: EngineConfig = field(default_factory=EngineConfig)
    mesh: MeshConfig = field(default_factory=MeshConfig)
    materials: dict[str, Material] = field(default_factory=dict)
    pairs: list[PairOverride] = field(default_factory=list)
    regions: dict[str, dict[str, Any]] = field(default_factory=dict)
    friction_mixing: str = field(default="geometric", metadata={"section": "contact"})

    def validate(self, *, read_files: bool = True) -> Config:
        """Check every value, then the sizes (:meth:`estimate`: the bead count, memory, file,
        steps and shells against the limits, unless ``engine.allow_large``); raises
        :class:`ConfigError` naming the key and the numbers. Arithmetic only: nothing of the
        run is allocated. Returns self.

        A fill from a file (``fill.from_file``) is read, its beads labelled and checked against
        the drum (:meth:`file_bed`, cached while the file is unchanged) when the file exists:
        a missing one is refused where the beads are needed (:meth:`file_bed`,
        ``from_config``), and by :meth:`from_toml`, not here, so that a run's stored config
        stays readable after its bed file has moved. ``read_files=False``: not read at all (a
        stored config describing a past run: :meth:`from_trajectory`)."""
        self._validate_values()
        bed = self._bed_if_readable(read_files)
        estimate = self._estimate(bed)
        self._check_engine_limits(estimate)
        if not self.engine.allow_large:
            self._check_sizes(estimate)
        if self.fill.from_file is None:
            self._check_placeable()  # counts as ints: safe now that they are bounded
        self._check_periodic_axis(bed)
        self._check_skin()
        if self.run.sample_interval < 0.5 * estimate.dt:
            raise ConfigError(
                f"run.sample_interval = {self.run.sample_interval!r} s is shorter than the time "
                f"step dt = {estimate.dt:.4g} s{'' if self.dt is not None else ' (automatic)'} "
                "(sample at most once per step)"
            )
        self._check_dt(estimate)
        return self

    def estimate(self) -> SizeEstimate:
        """What this config's run will take (:class:`SizeEstimate`: beads, peak memory, file,
        dt, steps), from its values alone, in milliseconds: the values are checked, the limits
        are not (``validate`` checks them)."""
        self._validate_values()
        return self._estimate(self._bed_if_readable(True))

    def _validate_values(self) -> None:
        if not isinstance(self.name, str) or not isinstance(self.description, str):
            raise ConfigError("name and description must be strings")
        if not isinstance(self.notes, list) or not all(isinstance(n, str) for n in self.notes):
            raise ConfigError("notes must be a list of strings")
        self.seed = _number("seed", self.seed, 0, None, False, integer=True)
        if self.dt is not None:
            self.dt = _number("dt", self.dt, 0.0)
        self.gravity = _number("gravity", self.gravity, 0.0, 1e4)
        for section in _SECTIONS:
            part = getattr(self, section)
            if section == "contact":
                if not isinstance(part, ContactParams):
                    raise ConfigError("contact must be a tumbler.ContactParams")
                continue  # validated on assignment
            if not isinstance(part, _SECTIONS[section]):
                raise ConfigError(f"[{section}] must be a table, got {part!r}")
            part.validate(section)
        self._validate_materials()
        self._validate_regions()

    def _validate_regions(self) -> None:
        """Each ``[regions.NAME]`` table is a region (:func:`tumbler.analysis.regions.
        region_from_dict`), kept as its canonical table."""
        if not isinstance(self.regions, dict):
            raise ConfigError(
                f"regions must be a table of [regions.NAME] tables, got {self.regions!r}"
            )
        for name, table in list(self.regions.items()):
            if not isinstance(name, str) or not REGION_NAME.fullmatch(name):
                raise ConfigError(
                    f"regions.{name}: a region's name must be letters, digits, "
                    "'_' or '-' (it names columns of the region table)"
                )
            try:
                region = table if isinstance(table, Region) else region_from_dict(table)
            except (TypeError, ValueError) as err:
                raise ConfigError(f"regions.{name}: {err}") from None
            self.regions[name] = region.to_dict()

    def region_objects(self) -> dict[str, Region]:
        """The config's regions as :class:`tumbler.analysis.regions.Region` objects, by name."""
        return {name: region_from_dict(table) for name, table in self.regions.items()}

    def file_bed(self) -> FileBed:
        """The beads of ``fill.from_file`` (:func:`tumbler.setup.coordinates.load_bed`): read
        in the file's frame, each given the species of the mixture its radius is (or its
        ``species`` column's, checked against the same radii), checked against the drum.
        ConfigError naming the file's line (or the missing file) and the keys to look at."""
        f = self.fill
        if f.from_file is None:
            raise ConfigError(
                "fill.from_file is not given: the drum is filled by the generated fill"
            )
        m, d = self.mixture, self.drum
        radii, names = [], []
        for size, dist in zip(("small", "large"), m.distributions(), strict=True):
            radii.append((dist.min_radius, dist.max_radius))
            given = getattr(m, f"{size}_distribution") is not None
            names.append(f"{size} (mixture.{f'{size}_distribution' if given else f'r_{size}'})")
        try:
            return load_bed(
                f.from_file,
                columns=f.file_option("columns"),
                axis=f.file_option("axis"),
                up=f.file_option("up"),
                header=f.file_option("header"),
                radii=radii,
                tolerance=f.file_option("radius_tolerance"),
                diameter=d.diameter,
                length=d.length,
                end_walls=d.end_walls,
                max_overlap=f.file_option("max_overlap"),
                names=names,
            )
        except FileNotFoundError:
            raise ConfigError(f"fill.from_file = {f.from_file!r}: no such file") from None
        except (ValueError, OSError) as err:
            text = str(err)
            if "overlap by" in text:
                hint = (
                    "fill.max_overlap sets the limit, at most the engine's "
                    f"{FILE_DEFAULTS['max_overlap']:g}; fill.relax lets such a bed expand"
                )
            elif "beyond the drum" in text:
                hint = (
                    "drum.diameter, drum.length, drum.end_walls, and fill.axis / fill.up "
                    "(the file's frame)"
                )
            elif "species" in text or "none of the mixture's" in text:
                hint = "mixture.r_small / r_large (or distributions), fill.radius_tolerance"
            else:
                hint = "fill.columns, fill.header"
            raise ConfigError(f"fill.from_file: {text} ({hint})") from None

    def _bed_if_readable(self, read_files: bool) -> FileBed | None:
        """:meth:`file_bed` if the config fills from a file that exists (and ``read_files``)."""
        f = self.fill
        if not read_files or f.from_file is None or not os.path.exists(f.from_file):
            return None
        return self.file_bed()

    def check_files(self) -> None:
        """ConfigError if a file the config reads (``fill.from_file``) does not exist: a
        user's config, checked when it is read (:meth:`from_toml`, ``tumbler run``)."""
        f = self.fill
        if f.from_file is not None and not os.path.isfile(f.from_file):
            raise ConfigError(f"fill.from_file = {f.from_file!r}: no such file")

    def _validate_materials(self) -> None:
        """The materials, the overrides and the names that refer to them; then the pair table
        is built once, so that a pair's error is reported before anything runs."""
        self.friction_mixing = _choice(
            "contact.friction_mixing", self.friction_mixing, FRICTION_MIXING
        )
        if not isinstance(self.materials, dict):
            raise ConfigError(
                f"materials must be a table of [materials.NAME] tables, got {self.materials!r}"
            )
        try:
            for name, m in list(self.materials.items()):
                if isinstance(m, dict):  # a Python user's table, as TOML gives it
                    self.materials[name] = m = Material.from_dict(name, m)
                if not isinstance(m, Material):
                    raise ConfigError(
                        f"materials.{name} must be a table of properties (or a "
                        f"tumbler.materials.Material), got {m!r}"
                    )
                if m.name != name:
                    raise ConfigError(
                        f"materials.{name} is a Material named {m.name!r}: the names must agree"
                    )
                for key, value in m.to_dict().items():  # replaced values are checked again
                    setattr(m, key, value)
            if IMPLICIT in self.materials:
                raise ConfigError(
                    f"materials.{IMPLICIT}: the name {IMPLICIT!r} is reserved for the material "
                    "of [contact] and mixture.density (what a species or wall that names no "
                    "material is made of); choose another name"
                )
            if not isinstance(self.pairs, list):
                raise ConfigError(f"pairs must be a list of [[pairs]] tables, got {self.pairs!r}")
            for k, pair in enumerate(self.pairs):
                if isinstance(pair, dict):
                    self.pairs[k] = PairOverride.from_dict(pair, f"pairs[{k}]")
            m, d = self.mixture, self.drum
            named = [
                ("mixture.small_material", m.small_material),
                ("mixture.large_material", m.large_material),
                ("drum.material", d.material),
                ("drum.end_wall_material", d.end_wall_material),
                ("mesh.material", self.mesh.material),
            ]
            for key, name in named:
                if name is not None and name not in self.materials:
                    raise ConfigError(
                        f"{key} = {name!r}: no such [materials.{name}] table"
                        f"{_materials_hint(name, self.materials)}"
                    )
            if m.small_material is not None and d.material is None:
                raise ConfigError(
                    "drum.material is missing: the species name their materials "
                    f"(mixture.small_material = {m.small_material!r}), so the drum must name "
                    "its own (one of [materials]: " + ", ".join(sorted(self.materials)) + ")"
                )
            self.pair_table()
        except MaterialError as err:
            raise ConfigError(str(err)) from None

    def uses_materials(self) -> bool:
        """Whether a species or a wall names a material (else the run is the one-material run
        of [contact], as before materials)."""
        m, d = self.mixture, self.drum
        return any(
            n is not None
            for n in (
                m.small_material,
                m.large_material,
                d.material,
                d.end_wall_material,
                self.mesh.material,
            )
        )

    def pair_table(self) -> PairTable:
        """The resolved pair table of this config's materials (:class:`tumbler.materials.
        PairTable`): particle material ids in the order small, large (each once), wall materials
        in the order cylinder, end walls, mesh. Without materials, the one-material table of
        [contact] (its material named ``"contact"``), bitwise the engine's own. MaterialError
        (a ValueError) naming the pair for a bad override."""
        m, d = self.mixture, self.drum
        materials = dict(self.materials)
        species = [m.small_material or IMPLICIT, m.large_material or IMPLICIT]
        cylinder = d.material or IMPLICIT
        walls = [cylinder, d.end_wall_material or cylinder, d.end_wall_material or cylinder]
        if IMPLICIT in species or IMPLICIT in walls:
            density = m.density if m.density is not None else 2500.0  # unused: a wall's
            materials[IMPLICIT] = Material(IMPLICIT, density)
        mesh = None if self.mesh.empty else self.mesh.material
        return PairTable.build(
            self.contact, materials, species, walls, self.pairs, self.friction_mixing, mesh=mesh
        )

    def species_densities(self) -> tuple[float, float]:
        """The density of the small and the large species [kg/m^3]: their materials', or
        mixture.density."""
        m = self.mixture
        if m.small_material is None:
            return (m.density, m.density)  # type: ignore[return-value]
        return (self.materials[m.small_material].density, self.materials[m.large_material].density)

    def to_mixture(self) -> Mixture:
        """The mixture of this config, each species of its material's density (use this rather
        than ``mixture.to_mixture()``, which knows no materials), and with materials each
        species' material id in the pair table (:attr:`tumbler.setup.Species.material`)."""
        mixture = self.mixture.to_mixture(self.species_densities())
        if not self.uses_materials():
            return mixture
        ids = self.pair_table().species_materials
        species = tuple(dataclasses.replace(s, material=ids[s.label]) for s in mixture.species)
        return Mixture(species, mixture.volume_fractions)

    def bead_counts(self) -> tuple[int, ...]:
        """Beads per species the fill asks for: those of ``fill.from_file`` (read), its explicit
        counts, or the counts of its filling fraction and packing
        (tumbler.setup.filling.particle_counts)."""
        f = self.fill
        if f.from_file is not None:  # the file's beads per species
            return self.file_bed().counts
        if f.n_small is not None:
            return (int(f.n_small), int(f.n_large))
        radius, length = 0.5 * self.drum.diameter, self.drum.length
        mixture = self.to_mixture()
        return particle_counts(mixture, radius, length, f.filling_fraction, f.packing)

    def _expected_counts(self, mixture: Mixture, bed: FileBed | None = None) -> list[float]:
        """:meth:`bead_counts` as floats, unrounded: a radius in the wrong unit asks for more
        beads than an int64 holds, and the limits must see that number, not an overflow. A
        fill from a file: its counts (``bed``), one bead per species while it is not read."""
        f = self.fill
        if f.from_file is not None:
            return (
                [float(c) for c in bed.counts] if bed is not None else [1.0] * len(mixture.species)
            )
        if f.n_small is not None:
            return [float(f.n_small), float(f.n_large)]
        volume = f.filling_fraction * f.packing * math.pi * (0.5 * self.drum.diameter) ** 2
        volume *= self.drum.length  # f eta pi R^2 L (docs/experiments.md), as particle_counts
        shares = zip(mixture.species, mixture.volume_fractions, strict=True)
        return [v * volume / s.volume for s, v in shares]

    def _estimate(self, bed: FileBed | None = None) -> SizeEstimate:
        """:class:`SizeEstimate` of validated values (see :meth:`estimate`); ``bed``: the
        beads of ``fill.from_file``, if read."""
        mixture = self.to_mixture()
        counts = self._expected_counts(mixture, bed)
        present = [(s, c) for s, c in zip(mixture.species, counts, strict=True) if c >= 0.5]
        if not present:  # no bead: _check_placeable says so
            present = list(zip(mixture.species, [1.0] * len(counts), strict=True))
        beads = float(sum(counts))
        # The engine's neighbour grid: cells of 2 R_max + skin over the drum's square
        # cross-section and its length (cpp/neighbor/cell_list.cc).
        r_max = max(s.max_radius for s, _ in present)
        r_min = min(s.min_radius for s, _ in present)
        cell = 2.0 * r_max + self._skin(r_min)
        nx = max(1.0, math.floor(self.drum.diameter / cell))
        cells = nx * nx * max(1.0, math.floor(self.drum.length / cell))
        per_bead = BYTES_PER_BEAD
        if self.contact.law == "hertz_mindlin":
            per_bead += PAIR_HISTORY_BYTES_PER_BEAD
        memory = (
            FIXED_BYTES + beads * per_bead + cells * CELL_BYTES + self.run.n_shells * SHELL_BYTES
        )
        try:
            t_c = _contact_time(
                self.contact, present, 0.5 * self.drum.diameter, self.drum.rpm, self.pair_table()
            )
        except ValueError as err:  # a restitution Hertz-Mindlin's damping cannot reach
            raise ConfigError(f"[contact]: {err}") from None
        dt = self.dt if self.dt is not None else _DT_FRACTION * t_c
        steps = (self.settle.max_time + (self.fill.relax or 0.0) + self.run.duration) / dt
        samples = self.run.duration / self.run.sample_interval + 1.0
        file_size = estimated_size(beads, samples, self.run.frame_every, _N_OBSERVERS)
        return SizeEstimate(beads, memory, available_memory(), file_size, t_c, dt, steps, cells)

    def _bead_origin(self) -> str:
        """The keys that set the bead count, for a message."""
        f, m, d = self.fill, self.mixture, self.drum
        if f.from_file is not None:
            return f"fill.from_file = {f.from_file!r}"
        if f.n_small is not None:
            return f"fill.n_small = {f.n_small}, fill.n_large = {f.n_large}"
        return (
            f"mixture.r_small = {m.r_small!r} m, mixture.r_large = {m.r_large!r} m at "
            f"fill.filling_fraction = {f.filling_fraction!r} of drum.diameter = "
            f"{d.diameter!r} m x drum.length = {d.length!r} m"
        )

    def _stiffness(self) -> str:
        """The contact key that sets the automatic dt, for a message."""
        c = self.contact
        if c.law == "hertz_mindlin":
            return f"contact.youngs_modulus = {c.youngs_modulus:.3g} Pa"
        return f"contact.k_n = {c.k_n:.3g} N/m"

    def _check_engine_limits(self, e: SizeEstimate) -> None:
        """What the engine cannot count, whatever ``allow_large`` says."""
        if e.beads > ENGINE_MAX_BEADS:
            raise ConfigError(
                f"[fill] asks for {e.beads:.3g} beads ({self._bead_origin()}): the engine holds "
                f"at most {ENGINE_MAX_BEADS:.3g} (its neighbour list counts pairs in int32)"
            )
        if e.cells > ENGINE_MAX_CELLS:
            raise ConfigError(
                f"drum.diameter = {self.drum.diameter!r} m x drum.length = {self.drum.length!r} m "
                f"is {e.cells:.3g} cells of the engine's neighbour grid (one per bead diameter): "
                f"at most {ENGINE_MAX_CELLS:.3g} (an int32 count)"
            )

    def _check_periodic_axis(self, bed: FileBed | None = None) -> None:
        """The engine's own check of a periodic axis (cpp/engine/engine.cc), made before the
        fill rather than after it: the axis needs room for two beads and the Verlet skin."""
        if self.drum.end_walls:
            return
        mixture = self.to_mixture()
        if self.fill.from_file is None:
            counts = self.bead_counts()
        else:  # a file not read yet: every species may be there
            counts = bed.counts if bed is not None else (1,) * len(mixture.species)
        present = [s for s, c in zip(mixture.species, counts, strict=True) if c > 0]
        skin = self._skin(min(s.min_radius for s in present))
        need = 2.0 * (2.0 * max(s.max_radius for s in present) + skin)
        if not need < self.drum.length:
            which = "0.2 x the smallest radius" if self.engine.skin is None else "engine.skin"
            raise ConfigError(
                f"drum.length = {self.drum.length!r} m is too short for the periodic axis: it "
                f"must exceed 2 (2 R_max + skin) = {need:.4g} m (skin: {which}), or set "
                "drum.end_walls = true"
            )

    def _check_skin(self) -> None:
        """engine.skin at most the largest bead's diameter (any species of the mixture)."""
        if self.engine.skin is None:
            return
        widest = 2.0 * max(s.max_radius for s in self.to_mixture().species)
        if self.engine.skin > widest:
            raise ConfigError(
                f"engine.skin = {self.engine.skin!r} m is wider than the largest bead's diameter "
                f"({widest:.4g} m): the list would hold beads beyond the nearest ones at no gain "
                "(it grows as the cube of the skin); take at most that"
            )

    def _skin(self, r_min: float) -> float:
        """The engine's Verlet skin [m] for beads of smallest radius ``r_min``."""
        return 0.2 * r_min if self.engine.skin is None else float(self.engine.skin)

    def _check_dt(self, e: SizeEstimate) -> None:
        """A dt the engine would refuse once the beads are in (above contact time / 5)."""
        if self.dt is None:
            return
        limit = _MAX_DT_FRACTION * e.contact_time
        if self.dt > limit * (1.0 + 1e-9):  # the engine's own rounding decides at the bound
            raise ConfigError(
                f"dt = {self.dt!r} s is unsafe: it must be <= contact time / 5 = {limit:.4g} s "
                f"for these beads ({self._stiffness()}; leave dt out for contact time / 25)"
            )

    def _check_sizes(self, e: SizeEstimate) -> None:
        """The limits ``engine.allow_large`` lifts, in the order a typo most often hits them."""
        if e.beads > MAX_BEADS:
            raise ConfigError(
                f"[fill] asks for {e.beads:.3g} beads ({self._bead_origin()}): more than "
                f"MAX_BEADS = {MAX_BEADS:.0e} (~{e.memory / 1e9:.3g} GB of memory); {_OPT_IN}"
            )
        if self.run.n_shells > MAX_SHELLS:
            raise ConfigError(
                f"run.n_shells = {self.run.n_shells} is more than MAX_SHELLS = {MAX_SHELLS} "
                f"(shells {self.drum.diameter / 2 / self.run.n_shells:.3g} m wide); {_OPT_IN}"
            )
        budget = MEMORY_FRACTION * e.available_memory
        if e.memory > budget:
            grid = e.cells * CELL_BYTES
            if grid > 0.5 * e.memory:  # a wide drum of few beads: the neighbour grid
                cause = (
                    f"{e.cells:.3g} cells of the neighbour grid (drum.diameter = "
                    f"{self.drum.diameter!r} m x drum.length = {self.drum.length!r} m)"
                )
            else:
                cause = f"{e.beads:.3g} beads ({self._bead_origin()})"
            raise ConfigError(
                f"the run would need ~{e.memory / 1e9:.3g} GB of memory for {cause}: more than "
                f"{100 * MEMORY_FRACTION:.0f} % of the {e.available_memory / 1e9:.3g} GB this "
                f"process may use; {_OPT_IN}"
            )
        if e.steps > MAX_RUN_STEPS:
            where = (
                f"dt = {self.dt!r} s"
                if self.dt is not None
                else f"{self._stiffness()}: dt = contact time {e.contact_time:.3g} s / "
                f"{1 / _DT_FRACTION:.0f} = {e.dt:.3g} s"
            )
            raise ConfigError(
                f"{where}: settle.max_time + run.duration = "
                f"{self.settle.max_time + self.run.duration:.4g} s is {e.steps:.3g} steps, more "
                f"than MAX_RUN_STEPS = {MAX_RUN_STEPS:.0e}; {_OPT_IN}"
            )
        if e.file_size > MAX_FILE_BYTES:
            raise ConfigError(
                f"the run's file would take ~{e.file_size / 1e9:.3g} GB ({e.beads:.3g} beads, "
                f"a frame every run.frame_every = {self.run.frame_every} samples of "
                f"run.sample_interval = {self.run.sample_interval!r} s for run.duration = "
                f"{self.run.duration!r} s): more than MAX_FILE_BYTES = {MAX_FILE_BYTES:.0e}; "
                f"{_OPT_IN}"
            )

    def _check_placeable(self) -> None:
        """The fill's beads fit into the drum before they settle (tumbler.setup.place's own
        check, arithmetic only): a config that cannot be filled is refused here, not when a
        run (or one case of a sweep) starts."""
        radius, length = 0.5 * self.drum.diameter, self.drum.length
        try:
            placement_region(self.to_mixture(), radius, length, self.bead_counts())
        except ValueError as err:
            raise ConfigError(f"[fill]: {err}") from None

    def copy(self) -> Config:
        """A deep copy."""
        return copy.deepcopy(self)

    # -------------------------------------------------------------- dict / TOML
    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict; keys whose value is None are left out (TOML has no null), and so
        are empty ``materials`` and ``pairs`` and the default ``contact.friction_mixing``, so
        that a config without materials reads and writes as before them."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "gravity" and value == GRAVITY:  # as before the key: left out
                continue
            if f.name == "friction_mixing":
                if value != "geometric":
                    out["contact"]["friction_mixing"] = value
                continue
            if f.name == "materials":
                value = {
                    n: m.to_dict() if isinstance(m, Material) else dict(m) for n, m in value.items()
                } or None
            elif f.name == "pairs":
                value = [
                    p.to_dict() if isinstance(p, PairOverride) else dict(p) for p in value
                ] or None
            elif f.name == "regions":  # left out when empty: configs read and write as before
                value = {
                    n: r.to_dict() if isinstance(r, Region) else copy.deepcopy(r)
                    for n, r in value.items()
                } or None
            elif f.name == "mesh" and value.empty:  # configs without a mesh as before it
                value = None
            elif f.name in _SECTIONS:
                value = {k: v for k, v in dataclasses.asdict(value).items() if v is not None}
                if f.name == "mesh":  # the file's keys without a file, no translation: left out
                    if "file" not in value:
                        for key in ("axis", "up", "scale", "header"):
                            value.pop(key)
                    if not any(value["velocity"]):
                        value.pop("velocity")
                if f.name == "contact":
                    value = _contact_section(value)
                if f.name == "engine" and not value.get("allow_large"):
                    # Written only when set, so that configs (and sweep records) from before
                    # the opt-in read and write the same.
                    value.pop("allow_large", None)
            elif isinstance(value, list):
                value = list(value)
            if value is not None:
                out[f.name] = value
        return out

    @classmethod
    def from_dict(
        cls,
        data: dict[str, Any],
        *,
        allow_large: bool = False,
        base_dir: str | Path | None = None,
        read_files: bool = True,
    ) -> Config:
        """Build and validate a Config; unknown keys raise :class:`ConfigError`.
        ``allow_large=True`` sets ``engine.allow_large`` (whatever the data says) before the
        validation: a run past the size limits on purpose (``tumbler run --allow-large``).
        ``base_dir``: the folder a relative ``fill.from_file`` is taken from (the config file's;
        None: the current folder). ``read_files``: as :meth:`validate`."""
        if not isinstance(data, dict):
            raise ConfigError(f"a config must be a table of keys, got {type(data).__name__}")
        if not isinstance(allow_large, bool):
            raise ConfigError(f"allow_large must be True or False, got {allow_large!r}")
        top = {f.name for f in fields(cls)} - {"friction_mixing"}  # a key of [contact]
        unknown = sorted(set(data) - top)
        if unknown:
            close = difflib.get_close_matches(unknown[0], sorted(top), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(
                f"unknown key {unknown[0]!r}{hint}; allowed keys: {', '.join(sorted(top))}"
            )
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key == "materials":
                kwargs[key] = _materials_from(value)
            elif key == "pairs":
                kwargs[key] = _pairs_from(value)
            elif key in _SECTIONS:
                kind = _SECTIONS[key]
                if not isinstance(value, dict):
                    raise ConfigError(f"[{key}] must be a table")
                allowed = {f.name for f in fields(kind)}
                if key == "contact":  # held by the Config, not by ContactParams
                    allowed.add("friction_mixing")
                    if "friction_mixing" in value:
                        value = dict(value)
                        kwargs["friction_mixing"] = value.pop("friction_mixing")
                bad = sorted(set(value) - allowed)
                if bad:
                    close = difflib.get_close_matches(bad[0], sorted(allowed), n=1)
                    hint = f" (did you mean '{key}.{close[0]}'?)" if close else ""
                    raise ConfigError(
                        f"unknown key '{key}.{bad[0]}'{hint}; allowed keys in [{key}]: "
                        f"{', '.join(sorted(allowed))}"
                    )
                if key == "fill" and "from_file" in value:
                    given = [k for k in GENERATED_KEYS if k in value]
                    if given:
                        raise ConfigError(generated_with_file("fill", given))
                    value = {**value, **{k: None for k in GENERATED_KEYS}}
                    where = value["from_file"]
                    if isinstance(where, str) and base_dir is not None and where.strip():
                        value["from_file"] = os.path.join(base_dir, os.path.expanduser(where))
                where = value.get("file") if key == "mesh" else None
                if isinstance(where, str) and where.strip() and base_dir is not None:
                    value = {**value, "file": os.path.join(base_dir, os.path.expanduser(where))}
                if key == "fill" and ("n_small" in value or "n_large" in value):
                    value = {"filling_fraction": None, **value}
                if key == "mixture":  # a species' distribution stands in for its radius
                    for size in ("small", "large"):
                        if f"{size}_distribution" in value and f"r_{size}" not in value:
                            value = {f"r_{size}": None, **value}
                    # and the species' materials for the density
                    named = "small_material" in value or "large_material" in value
                    if named and "density" not in value:
                        value = {**value, "density": None}
                try:
                    kwargs[key] = kind(**value)
                except (TypeError, ValueError, AttributeError) as err:
                    if isinstance(err, ConfigError):
                        raise
                    raise ConfigError(f"[{key}]: {err}") from None
            else:
                kwargs[key] = value
        cfg = cls(**kwargs)
        if allow_large:
            cfg.engine.allow_large = True
        return cfg.validate(read_files=read_files)

    @classmethod
    def from_toml(cls, path: str | Path, *, allow_large: bool = False) -> Config:
        """Read a TOML file (see ``examples/*.toml``); ``allow_large``: as :meth:`from_dict`. A
        relative ``fill.from_file`` is taken from the file's folder, and must exist."""
        data = read_toml(path)
        try:
            cfg = cls.from_dict(data, allow_large=allow_large, base_dir=Path(path).parent)
            cfg.check_files()
            return cfg
        except ConfigError as err:
            raise ConfigError(f"{path}: {err}") from None

    @classmethod
    def from_trajectory(cls, trajectory: Trajectory | str | Path) -> Config | None:
        """The config stored in a run's file (a :class:`tumbler.io.Trajectory` or its path),
        or None if the run had none."""
        if isinstance(trajectory, Trajectory):
            text = trajectory.config_toml
        else:
            with Trajectory(trajectory) as tr:
                text = tr.config_toml
        return cls.from_record(text) if text else None

    @classmethod
    def from_record(cls, text: str) -> Config:
        """The config of a past run from the TOML text recorded with it (a run file's, a
        sweep's or a figure's ``<case>.config.toml``). Unlike :meth:`from_toml_string`, a
        record without ``contact.rolling_law`` is of the relative law, which every run used
        before the default became "own_spin" (records written since always hold the key); its
        bed file (``fill.from_file``) is not read again."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"not valid TOML: {err}") from None
        return cls.from_dict(as_recorded(data), read_files=False)

    @classmethod
    def from_toml_string(
        cls, text: str, *, allow_large: bool = False, read_files: bool = True
    ) -> Config:
        """A config from TOML text; ``allow_large``, ``read_files``: as :meth:`from_dict`."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"not valid TOML: {err}") from None
        return cls.from_dict(data, allow_large=allow_large, read_files=read_files)

    def to_toml(self) -> str:
        """The config as TOML text (scalars, strings and lists of strings; the materials as
        ``[materials.NAME]`` tables and the overrides as ``[[pairs]]``, last)."""
        data = self.to_dict()
        materials, pairs = data.pop("materials", {}), data.pop("pairs", [])
        lines = []
        for key, value in data.items():
            if not isinstance(value, dict):
                lines.append(f"{key} = {_toml_value(value)}")
        tables = [(key, value) for key, value in data.items() if isinstance(value, dict)]
        tables += [(f"materials.{name}", value) for name, value in materials.items()]
        for key, value in tables:
            lines.append("")
            lines.append(f"[{key}]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in value.items())
        for pair in pairs:
            lines.append("")
            lines.append("[[pairs]]")
            lines.extend(f"{k} = {_toml_value(v, inline=True)}" for k, v in pair.items())
        return "\n".join(lines) + "\n"

    def write_toml(self, path: str | Path) -> None:
        Path(path).write_text(self.to_toml())


@functools.lru_cache(maxsize=64)
def _hertz_duration(e: float) -> float:
    """The clamped Tsuji collision's duration at restitution e, in units (m*^2 / (k_hz^2 v))^{1/5}
    (as ``HertzMindlin``: at most the elastic one). Cached: finding its damping integrates the
    collision some 60 times (~20 ms), and configs are validated often (each case of a sweep)."""
    alpha = _core.hertz_damping_for_restitution(e)
    return min(_core.hertz_elastic_duration(), _core.hertz_collision(alpha)[1])


def _contact_time(
    contact: ContactParams,
    present: list,
    drum_radius: float,
    rpm: float,
    table: PairTable | None = None,
) -> float:
    """The engine's contact time [s] (``Engine::contact_time``; docs/model.md, "Time step and
    blow-ups") of the beads of the species ``present`` ((Species, count) pairs), in
    microseconds and without an engine.

    As the engine: the two lightest beads make the shortest pair contact (m* = m1 m2 /
    (m1 + m2)), the lightest one the shortest wall contact, the two largest the largest
    effective radius (Hertz); the impact speed is max(|Omega| R, sqrt(4 g R), 0.01 m/s). A species
    with a size distribution takes its smallest and largest possible bead: the contact time is
    then a lower bound (the beads drawn are not known before the fill).

    Linear law: t = pi / (omega_0 sqrt(1 - x^2)), omega_0 = sqrt(k_n / m*), x the damping ratio
    of the restitution (the clamped law, Schwager & Poeschel 2007, Phys. Rev. E 78, 051304),
    for pairs and the wall, and the wall spring's period pi sqrt(2/7 m / k_s). Hertz-Mindlin:
    the clamped Tsuji collision's duration in units (m*^2 / (k_hz^2 v))^{1/5}, k_hz = 4/3 E*
    sqrt(R*) (Tsuji, Tanaka & Ishida 1992, Powder Technol. 71, 239), and Mindlin's spring's
    period at the impact's peak overlap. tests/experiments/test_config_limits.py checks it
    against the engine's.

    With materials (``table``: the config's pair table), the shortest over the table's pairs
    of beads (with the lightest pair's mass and radius) and of its particle-wall pairs of the
    walls in use (with the lightest bead): a lower bound, since the lightest beads need not be
    of the stiffest pair's materials. One material: the numbers of [contact], bitwise."""
    if table is None:
        table = PairTable.single(contact)
    masses, radii = [], []
    for s, count in present:
        n = 2 if count >= 1.5 else 1
        masses += [s.density * (4.0 / 3.0) * math.pi * s.min_radius**3] * n
        radii += [s.max_radius] * n
    masses.sort()
    radii.sort(reverse=True)
    m1, m2 = masses[0], masses[1] if len(masses) > 1 else masses[0]
    r1, r2 = radii[0], radii[1] if len(radii) > 1 else radii[0]
    m_pair, m_wall = m1 * m2 / (m1 + m2), m1
    r_pair, r_wall = r1 * r2 / (r1 + r2), r1
    omega = abs(rpm) * 2.0 * math.pi / 60.0
    speed = max(
        omega * drum_radius, math.sqrt(4.0 * 9.81 * drum_radius), _core.defaults["min_impact_speed"]
    )
    # The pairs the engine can make: every pair of particle materials, every particle material
    # at the walls in use.
    n = len(table.particle_materials)
    entries = [(table.pair(a, b), m_pair, r_pair) for a in range(n) for b in range(a, n)]
    entries += [
        (table.wall(a, w), m_wall, r_wall)
        for a in range(n)
        for w in sorted(set(table.wall_assignment))
    ]
    if contact.law == "hertz_mindlin":

        def hertz(c: Any, m: float, r: float) -> float:
            k_hz = (4.0 / 3.0) * c.e_star * math.sqrt(r)
            duration = _hertz_duration(c.restitution) * (m**2 / (k_hz**2 * speed)) ** 0.2
            peak = (1.25 * m * speed * speed / k_hz) ** 0.4
            k_t = 8.0 * c.g_star * math.sqrt(r * peak)
            return min(duration, math.pi * math.sqrt((2.0 / 7.0) * m / k_t))

        return min(hertz(c, m, r) for c, m, r in entries)

    def linear(c: Any, m: float) -> float:
        x = _core.damping_ratio_for_restitution(c.restitution)
        omega_0 = math.sqrt(c.k_n / m)
        if x < 1.0:
            t = math.pi / (omega_0 * math.sqrt(1.0 - x * x))
        else:
            t = _core.contact_duration_for_damping_ratio(x) / omega_0
        if c.kind != WALL:
            return t
        k_s = c.k_s if c.k_s >= 0 else _core.defaults["wall_spring_ratio"] * c.k_n
        return min(t, math.pi * math.sqrt((2.0 / 7.0) * m / k_s) if k_s > 0 else math.inf)

    return min(linear(c, m) for c, m, _ in entries)


def _materials_from(value: Any) -> dict[str, Material]:
    """The materials of a config's ``[materials]`` table of ``[materials.NAME]`` tables."""
    if not isinstance(value, dict):
        raise ConfigError(f"materials must be a table of [materials.NAME] tables, got {value!r}")
    try:
        return {name: Material.from_dict(name, table) for name, table in value.items()}
    except MaterialError as err:
        raise ConfigError(str(err)) from None


def _pairs_from(value: Any) -> list[PairOverride]:
    """The overrides of a config's ``[[pairs]]`` list."""
    if not isinstance(value, list):
        raise ConfigError(f"pairs must be a list of [[pairs]] tables, got {value!r}")
    try:
        return [PairOverride.from_dict(table, f"pairs[{k}]") for k, table in enumerate(value)]
    except MaterialError as err:
        raise ConfigError(str(err)) from None


def _materials_hint(name: str, materials: dict[str, Any]) -> str:
    close = difflib.get_close_matches(name, sorted(materials), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    known = ", ".join(sorted(materials)) if materials else "none"
    return f"{hint}; materials: {known}"


#: [contact] keys written only when they differ from these (see _contact_section).
_CONTACT_DEFAULTS = {
    "hertz_damping": "exact",
    "tangential_law": None,
    "cohesion": "none",
    "surface_energy": 0.0,
}


def _contact_section(values: dict[str, Any]) -> dict[str, Any]:
    """The [contact] table: a linear-law config leaves out the law and the Hertz-Mindlin
    material while they are the defaults, so that configs written before these could be chosen
    read and write the same (their sweeps' records stay those of the same cases). The
    sub-models added later are left out while they are their defaults: ``hertz_damping``
    "exact", ``tangential_law`` the law's own, ``cohesion`` "none" and ``surface_energy`` 0.
    ``rolling_law`` is always written: its default changed (from "relative" to "own_spin"),
    so a record without it is of a run with the relative law
    (:func:`tumbler.contact.as_recorded`)."""
    values = {
        k: v for k, v in values.items() if k not in _CONTACT_DEFAULTS or v != _CONTACT_DEFAULTS[k]
    }
    if values.get("law") != "linear":
        return values
    defaults = ContactParams()
    return {
        k: v
        for k, v in values.items()
        if k != "law"
        and not (k in ("youngs_modulus", "poisson_ratio") and v == getattr(defaults, k))
    }


def _toml_value(value: Any, inline: bool = False) -> str:
    """A value as TOML writes it; ``inline``: on one line (inside an inline table)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        text = value.replace("\\", "\\\\").replace('"', '\\"')
        # a TOML basic string holds no raw control character: a newline in a name made a file
        # whose stored config no reader could parse
        text = "".join(f"\\u{ord(c):04X}" if ord(c) < 32 or ord(c) == 127 else c for c in text)
        return '"' + text + '"'
    if isinstance(value, list):
        if not value:
            return "[]"
        if inline:
            return "[" + ", ".join(_toml_value(v, True) for v in value) + "]"
        return "[\n" + "".join(f"  {_toml_value(v)},\n" for v in value) + "]"
    if isinstance(value, dict):  # an inline table, such as a size distribution
        return "{" + ", ".join(f"{k} = {_toml_value(v, True)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} to TOML")
