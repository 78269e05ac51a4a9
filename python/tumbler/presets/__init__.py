"""Ready-made experiments: the paper's cases (Dury & Ristow 1998) and quick variants of them.

>>> cfg = tumbler.presets.paper(fill=0.5, r_small=1.0e-3, small_fraction=0.5)
>>> experiment = tumbler.from_config(cfg, threads=2)   # filled, ready to settle

Each preset is also a TOML file in ``examples/`` (``tumbler run examples/paper_mixed.toml``).
"""

from __future__ import annotations

from tumbler import validation as check
from tumbler.contact import ContactParams
from tumbler.presets.config import (
    Config,
    ConfigError,
    DrumConfig,
    EngineConfig,
    FillConfig,
    MixtureConfig,
    RunConfig,
    SettleConfig,
    SizeEstimate,
)
from tumbler.setup.filling import ARRANGEMENTS

#: What :func:`quick` changes, and why that is acceptable for a first look.
QUICK_LENGTH = 0.008  #: drum length [m]: 2.7 large diameters, the shortest periodic axis allowed
QUICK_K_N = 200.0  #: normal spring [N/m]: dt 2e-5 s instead of 1.2e-6 s
QUICK_PACKING = 0.63  #: settled packing with the soft springs (measured)
QUICK_DURATION = 8.0  #: simulated seconds of rotation

#: The calibrated tangential damping between beads, as a multiple of each pair's gamma_n: pure
#: Coulomb friction. The paper gives no gamma_s; with gamma_s = gamma_n the headline mixture
#: segregates 2-3x slower than the paper's and its surface is 2-6 deg too flat (docs/model.md,
#: "The paper preset's calibration"; reproduction/calibration).
PAPER_GAMMA_S_RATIO = 1.0e4
#: The paper's large-bead radius [m]; its small beads are at most as large.
PAPER_R_LARGE = 1.5e-3


def paper(
    fill: float = 0.5,
    r_small: float = 1.0e-3,
    small_fraction: float = 0.5,
    arrangement: str = "mixed",
    quick: bool = False,
) -> Config:
    """A segregation run of the paper (section 4): D = 7 cm, L = 2.5 cm periodic, 15 rpm, glass
    beads (2500 kg/m^3), large radius 1.5 mm, the linear contact law with the calibrated pure
    Coulomb friction between beads (``PAPER_GAMMA_S_RATIO``; docs/model.md).

    Args:
        fill: filling fraction f (paper: 0.1 .. 0.95).
        r_small: small radius [m] (paper: 0.75, 1.0, 1.25 mm).
        small_fraction: small-bead volume concentration (paper: 0.5 or 0.33).
        arrangement: "mixed" or "split".
        quick: return :func:`quick` of it.

    Raises:
        ConfigError: an argument of the wrong type or out of range, named (``paper(fill="0.5")``:
            "paper(): fill must be a number in (0, 1], got '0.5'").
    """
    fill, r_small, small_fraction, arrangement, quick = _arguments(
        "paper", fill, r_small, small_fraction, arrangement, quick
    )
    cfg = Config(
        name=f"paper-f{round(100 * fill)}-r{r_small * 1e3:g}mm-s{round(100 * small_fraction)}"
        f"-{arrangement}",
        description=(
            f"Dury & Ristow (1998) segregation run: f = {fill:g}, r = {r_small * 1e3:g} mm, "
            f"R = 1.5 mm, {100 * small_fraction:g} % small by volume, {arrangement} start"
        ),
        drum=DrumConfig(diameter=0.07, length=0.025, rpm=15.0),
        contact=ContactParams(gamma_s_ratio=PAPER_GAMMA_S_RATIO),
        mixture=MixtureConfig(
            r_small=r_small, r_large=PAPER_R_LARGE, small_fraction=small_fraction
        ),
        fill=FillConfig(filling_fraction=fill, arrangement=arrangement),
        settle=SettleConfig(),
        run=RunConfig(duration=40.0),
    ).validate()
    return make_quick(cfg) if quick else cfg


def _arguments(
    preset: str,
    fill: object,
    r_small: object,
    small_fraction: object,
    arrangement: object,
    quick: object = False,
) -> tuple:
    """The preset's arguments checked before any is used: a :class:`ConfigError` naming the
    argument (the preset's name first), not a TypeError from the formatting of its name."""
    where = f"{preset}(): "
    fill = check.real(
        where + "fill", fill, 0.0, 1.0, error=ConfigError, type_error=None, kind="a number"
    )
    r_small = check.real(
        where + "r_small",
        r_small,
        0.0,
        PAPER_R_LARGE,
        unit="m",
        error=ConfigError,
        type_error=None,
        kind="a radius",
    )
    small_fraction = check.real(
        where + "small_fraction",
        small_fraction,
        0.0,
        1.0,
        low_open=False,
        error=ConfigError,
        type_error=None,
        kind="a number",
    )
    arrangement = check.choice(where + "arrangement", arrangement, ARRANGEMENTS, ConfigError)
    quick = check.boolean(where + "quick", quick, ConfigError)
    return fill, r_small, small_fraction, arrangement, quick


def paper_split(quick: bool = False) -> Config:
    """The paper's pre-set half-filled drum (Figs. 8-10): 4420 beads, r = 1.0 mm, R = 1.5 mm,
    equal volumes, large beads left (x < 0), small right. 1010 large and 3410 small beads carry
    equal volumes and, at f = 0.5, imply eta = 0.594 (docs/experiments.md, "Filling")."""
    quick = check.boolean("paper_split(): quick", quick, ConfigError)
    cfg = paper(fill=0.5, r_small=1.0e-3, small_fraction=0.5, arrangement="split")
    cfg.name = "paper-split"
    cfg.description = (
        "Dury & Ristow (1998) pre-set drum: 4420 beads, half full, large left, small right"
    )
    cfg.fill = FillConfig(filling_fraction=None, n_small=3410, n_large=1010, arrangement="split")
    cfg.run.duration = 60.0
    cfg.validate()
    return make_quick(cfg) if quick else cfg


def make_quick(cfg: Config) -> Config:
    """A variant that runs in about a minute on 2 cores; the changes are listed in ``notes``.

    - Drum length 8 mm instead of 25 mm (periodic): 3.1x fewer beads. Segregation here is
      radial, in the cross-section, so the axial length only sets the statistics.
    - k_n = 200 N/m instead of 6e4 N/m: the time step grows from 1.2e-6 s to 2e-5 s. Contacts
      last 0.5 ms instead of 0.03 ms; the static overlaps stay below ~3 % of a radius and the
      restitution coefficients are kept (gamma_n follows k_n), so the dense flow changes little.
    - 8 s of rotation instead of the full run: two revolutions, about one paper t_c (6 s):
      q(t) rises but does not saturate, the fit is rough.
    Explicit bead counts are scaled with the length.
    """
    if not isinstance(cfg, Config):
        raise ConfigError(
            f"make_quick(): cfg must be a tumbler.presets.Config, got {type(cfg).__name__}"
        )
    q = cfg.copy()
    scale = QUICK_LENGTH / q.drum.length
    q.name = "quick-" + q.name
    q.description = "QUICK variant of: " + q.description
    q.notes = [
        *q.notes,
        f"quick: drum length {q.drum.length * 1e3:g} mm -> {QUICK_LENGTH * 1e3:g} mm (periodic): "
        f"{1 / scale:.1f}x fewer beads; the segregation is radial, so the axial length only "
        "sets the statistics",
        f"quick: k_n {q.contact.k_n:g} N/m -> {QUICK_K_N:g} N/m: ~17x larger time step; static "
        "overlaps stay below ~3 % of a radius, restitution and friction are kept",
        f"quick: fill.packing {q.fill.packing:g} -> {QUICK_PACKING:g}: the soft springs compress "
        "the settled bed to eta ~ 0.63 (measured; 0.605 with k_n = 6e4 N/m)",
        f"quick: {q.run.duration:g} s -> {QUICK_DURATION:g} s of rotation (about one paper t_c): "
        "q(t) rises but does not saturate; samples every 0.2 s (q costs ~0.5 s per sample)",
    ]
    q.drum.length = QUICK_LENGTH
    q.contact.k_n = QUICK_K_N
    q.run.duration = min(q.run.duration, QUICK_DURATION)
    q.run.sample_interval = max(q.run.sample_interval, 0.2)
    if q.fill.filling_fraction is not None:
        q.fill.packing = QUICK_PACKING
    q.settle.max_time = min(q.settle.max_time, 1.5)
    if q.fill.n_small is not None:
        q.fill.n_small = round(q.fill.n_small * scale)
        q.fill.n_large = round(q.fill.n_large * scale)
    return q.validate()


def quick(
    fill: float = 0.5,
    r_small: float = 1.0e-3,
    small_fraction: float = 0.5,
    arrangement: str = "mixed",
) -> Config:
    """``paper(...)`` made quick (:func:`make_quick`)."""
    fill, r_small, small_fraction, arrangement, _ = _arguments(
        "quick", fill, r_small, small_fraction, arrangement
    )
    return paper(fill, r_small, small_fraction, arrangement, quick=True)


def quick_split() -> Config:
    """``paper_split()`` made quick (:func:`make_quick`)."""
    return paper_split(quick=True)


def glass_in_steel() -> Config:
    """Two materials (docs/model.md, "Materials and the pair table"): the quick mixture of
    glass beads in a steel drum (the quick preset's: 7 cm across, 8 mm long; 2 s), the
    glass-steel friction 0.35 and restitution 0.9 from a ``[[pairs]]`` override instead of
    [contact]'s mu_wall and e_pw."""
    from tumbler.materials import Material, PairOverride  # the model layer's, as config's

    cfg = quick()
    cfg.name = "glass-in-steel"
    cfg.description = (
        "Two materials: glass beads (1 mm and 1.5 mm) in a steel drum, their friction at the "
        "wall from the pair table"
    )
    cfg.notes = [
        "materials: the beads are glass, the drum steel ([materials.glass], [materials.steel]);"
        " the species' density is glass's",
        "glass on steel: friction 0.35 and restitution 0.9 from [[pairs]] (not [contact].mu_wall"
        " = 0.6 and e_pw = 0.97)",
        "quick: [contact].k_n for both materials (neither sets k_n), ~1000 beads, at most "
        "1.5 s of settling and 2 s of rotation",
    ]
    cfg.run.duration = 2.0
    cfg.mixture.density = None
    cfg.mixture.small_material = cfg.mixture.large_material = "glass"
    cfg.drum.material = "steel"
    cfg.materials = {
        "glass": Material("glass", 2500.0, restitution=0.831, friction=0.19),
        "steel": Material("steel", 7850.0, friction=0.6),
    }
    cfg.pairs = [PairOverride(("glass", "steel"), restitution=0.9, friction=0.35)]
    return cfg.validate()


def cohesive_quick() -> Config:
    """The quick mixed drum with DMT cohesion (docs/model.md, "The parts of a law"): a surface
    energy of 0.03 J/m^2, so that two 1 mm beads pull each other with 2 pi (2 gamma) R* =
    1.9e-4 N, about twice a small bead's weight (Bond number 2)."""
    cfg = quick()
    cfg.name = "cohesive-quick"
    cfg.description = "The quick mixed drum with DMT cohesion between beads and at the wall"
    cfg.notes = [
        "cohesion: DMT, pull-off 2 pi w R* with w = 2 x 0.03 J/m^2 (about twice a 1 mm bead's "
        "weight between two such beads)",
    ]
    cfg.contact.cohesion = "dmt"
    cfg.contact.surface_energy = 0.03
    return cfg.validate()


def lifters_quick() -> Config:
    """The quick mixed drum with four lifter bars turning with it (a mesh wall: docs/model.md,
    "Mesh walls"): 4 mm high, 2 mm wide, along the whole periodic length, the first at 45 deg."""
    cfg = quick()
    cfg.name = "quick-lifters-f50-mixed"
    cfg.description = (
        "The quick mixed drum (f = 0.5, r = 1 / 1.5 mm) with four lifter bars turning with it"
    )
    cfg.notes = [
        "the quick mixed drum (examples/quick_mixed.toml) with a mesh wall: 4 lifters 4 mm high "
        "and 2 mm wide along the whole periodic length (open ends: the mesh is seen across the "
        "boundary)",
        "beads the fill places inside a lifter are left out (fill report); the lifters carry the "
        "bed up and drop it, so the free surface is no longer a flat layer",
        "run 4 s of rotation: a quick look (tumbler run, then tumbler snapshot)",
    ]
    cfg.mesh.lifters = 4
    cfg.mesh.lifter_height = 0.004
    cfg.mesh.lifter_thickness = 0.002
    cfg.mesh.lifter_phase = 45.0
    cfg.run.duration = 4.0
    return cfg.validate()


#: The presets written to ``examples/<name>.toml``.
EXAMPLES = {
    "paper_mixed": paper,
    "paper_split": paper_split,
    "quick_mixed": quick,
    "quick_split": quick_split,
    "glass_in_steel": glass_in_steel,
    "cohesive_quick": cohesive_quick,
    "lifters_quick": lifters_quick,
}

__all__ = [
    "EXAMPLES",
    "Config",
    "ConfigError",
    "DrumConfig",
    "EngineConfig",
    "FillConfig",
    "MixtureConfig",
    "RunConfig",
    "SettleConfig",
    "SizeEstimate",
    "cohesive_quick",
    "glass_in_steel",
    "lifters_quick",
    "make_quick",
    "paper",
    "paper_split",
    "quick",
    "quick_split",
]
