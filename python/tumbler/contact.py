"""Contact parameters: the paper's linear law or Hertz-Mindlin (docs/model.md). Units: SI.

The defaults are defined once, in the engine (cpp/core/defaults.h), and read here from
``_core.defaults``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from tumbler import _core
from tumbler.validation import is_real as _real

#: The contact laws the engine runs (docs/model.md, "Contact laws").
LAWS = ("linear", "hertz_mindlin")
#: What the rolling resistance acts on (docs/model.md, "Rolling resistance"): "relative", the
#: relative rolling velocity of the two bodies; "own_spin", the paper's appendix, each body's
#: own spin.
ROLLING_LAWS = ("relative", "own_spin")
#: The rolling law of every run made before ``rolling_law`` could be chosen, and the default
#: until the paper's Fig. 12 decided for "own_spin": what a file or a recorded config without
#: the key ran with.
RECORDED_ROLLING_LAW = "relative"


def as_recorded(config: Any) -> Any:
    """A recorded config's TOML tables (a run's, a figure's record) with the rolling law it
    ran with made explicit: RECORDED_ROLLING_LAW where ``[contact]`` names none (records
    written since the default changed always do)."""
    if not isinstance(config, dict):
        return config  # not a config: Config.from_dict refuses it
    contact = config.get("contact", {})
    if not isinstance(contact, dict) or "rolling_law" in contact:
        return config
    return {**config, "contact": {**contact, "rolling_law": RECORDED_ROLLING_LAW}}


def has_rolling_resistance(config: Mapping[str, Any]) -> bool:
    """Whether a config, as its TOML tables (``Config.to_dict()`` or the parsed text), has
    any rolling resistance: ``[contact] rolling_r0`` (its default when absent), a material's
    or a pair override's ``rolling_r0`` above 0. Without any, the rolling laws are one model
    (no rolling torque), so a difference in ``rolling_law`` alone changes nothing computed."""
    contact = config.get("contact", {})
    if contact.get("rolling_r0", _DEFAULTS["rolling_r0"]) > 0:
        return True
    tables = [*config.get("materials", {}).values(), *config.get("pairs", [])]
    return any((table.get("rolling_r0") or 0.0) > 0 for table in tables)


#: How Hertz-Mindlin's damping follows from the restitution (docs/model.md, "Hertz-Mindlin"):
#: "exact", the damping whose clamped collision restitutes e; "peers", the closed form of
#: LIGGGHTS, MercuryDPM and Yade (its collisions restitute more than e).
HERTZ_DAMPINGS = ("exact", "peers")
#: The tangential part between beads (docs/model.md, "Contact laws"): None, the law's own
#: (viscous Coulomb for the linear law, Mindlin's spring for Hertz-Mindlin); "viscous_coulomb";
#: "static_spring", a spring with history per pair, capped by Coulomb.
TANGENTIAL_LAWS = ("viscous_coulomb", "static_spring")
#: The adhesive part (docs/model.md, "Cohesion"): "none" or "dmt" (Derjaguin-Muller-Toporov).
COHESIONS = ("none", "dmt")

_DEFAULTS = _core.defaults
#: The parameters whose values are names, not numbers.
_NAMED = ("law", "rolling_law", "hertz_damping", "tangential_law", "cohesion")


def _check(name: str, value: object) -> None:
    if name == "law":
        if value not in LAWS:
            raise ValueError(f"law must be one of {', '.join(map(repr, LAWS))}, got {value!r}")
        return
    if name == "tangential_law":
        if value is not None and value not in TANGENTIAL_LAWS:
            raise ValueError(
                f"tangential_law must be None (the law's own) or one of "
                f"{', '.join(map(repr, TANGENTIAL_LAWS))}, got {value!r}"
            )
        return
    if name == "cohesion":
        if value not in COHESIONS:
            raise ValueError(
                f"cohesion must be one of {', '.join(map(repr, COHESIONS))}, got {value!r}"
            )
        return
    if name == "hertz_damping":
        if value not in HERTZ_DAMPINGS:
            raise ValueError(
                f"hertz_damping must be one of {', '.join(map(repr, HERTZ_DAMPINGS))}, "
                f"got {value!r}"
            )
        return
    if name == "rolling_law":
        if value not in ROLLING_LAWS:
            raise ValueError(
                f"rolling_law must be one of {', '.join(map(repr, ROLLING_LAWS))}, got {value!r}"
            )
        return
    if name in ("gamma_s", "k_s"):
        if value is None:
            return
        if not (_real(value) and math.isfinite(value) and value >= 0):
            raise ValueError(
                f"{name} must be None (the default rule) or a finite number >= 0, got {value!r}"
            )
        return
    if name == "gamma_s_ratio":
        if not _real(value):
            raise TypeError(f"gamma_s_ratio must be a finite number > 0, got {value!r}")
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"gamma_s_ratio must be a finite number > 0, got {value!r}")
        return
    if not _real(value) or not math.isfinite(value):
        raise TypeError(f"{name} must be a finite number, got {value!r}")
    if name == "k_n" and not value > 0:
        raise ValueError(f"k_n must be > 0 [N/m], got {value!r}")
    if name in ("e_pp", "e_pw") and not 0 < value <= 1:
        raise ValueError(f"{name} must be in (0, 1], got {value!r}")
    if name in ("mu", "mu_wall", "rolling_r0", "surface_energy") and value < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    if name == "youngs_modulus" and not value > 0:
        raise ValueError(f"youngs_modulus must be > 0 [Pa], got {value!r}")
    if name == "poisson_ratio" and not -1 < value < 0.5:
        raise ValueError(f"poisson_ratio must be in (-1, 0.5), got {value!r}")


@dataclass
class ContactParams:
    """Parameters of the contact law, with friction and rolling resistance.

    Every assignment is validated, so a bad value raises at once and never reaches a run.
    ``law`` selects the normal and tangential model (docs/model.md, "Contact laws"):
    ``"linear"`` (the paper's spring-dashpot; uses k_n and k_s) or ``"hertz_mindlin"`` (Hertz
    normal force with Tsuji damping from the restitution, Mindlin's spring with history at the
    walls and between beads; uses youngs_modulus and poisson_ratio instead of k_n and k_s, and
    no gamma_s).

    Attributes:
        law: "linear" or "hertz_mindlin".
        k_n: normal spring constant [N/m] (the paper's "Y~ = 6e4 Pa m", read as a spring);
            linear law.
        e_pp: particle-particle restitution in (0, 1]; sets gamma_n per pair.
        e_pw: particle-wall restitution in (0, 1].
        mu: particle-particle Coulomb coefficient (of the viscous friction, paper eq. 2; of
            Mindlin's spring for Hertz-Mindlin).
        mu_wall: particle-wall Coulomb coefficient of the static friction (paper eq. 3).
        gamma_s: particle-particle tangential damping [kg/s]; None: ``gamma_s_ratio`` times
            the pair's gamma_n; linear law.
        gamma_s_ratio: gamma_s / gamma_n of each pair when ``gamma_s`` is None (default 1).
            Large values (1e4) make the friction between beads pure Coulomb at any slip speed
            that matters, whatever the stiffness.
        k_s: particle-wall tangential spring [N/m]; None: 2/7 k_n; linear law.
        rolling_r0: rolling-resistance length r0 [m] (paper appendix).
        rolling_law: what the rolling torque r0 |F_n| opposes: ``"own_spin"`` (default), the
            paper's appendix, each body's own spin perpendicular to the normal (w_i; at the
            wall too), capped by that body's I w / dt; ``"relative"``, the relative rolling
            velocity of the two bodies (w_i - w_j; w_i - Omega at the wall), equal and opposite
            on both (frame-independent; the default before Fig. 12 chose, docs/reproduction.md).
        youngs_modulus: Young's modulus Y of beads and walls [Pa]; Hertz-Mindlin.
        poisson_ratio: Poisson's ratio nu in (-1, 0.5) of beads and walls; Hertz-Mindlin.
        hertz_damping: how Hertz-Mindlin's damping follows from e_pp and e_pw: ``"exact"``
            (default), the damping whose (clamped) collision restitutes exactly e; ``"peers"``,
            the closed form of LIGGGHTS, MercuryDPM and Yade, alpha = sqrt(5) |ln e| /
            sqrt(ln^2 e + pi^2), whose clamped collisions restitute more than e.
        tangential_law: the tangential part between beads: None (default), the law's own
            (viscous Coulomb for the linear law, Mindlin's spring for Hertz-Mindlin);
            ``"viscous_coulomb"``; ``"static_spring"`` (a spring with history per pair, capped
            by Coulomb: k_s for the linear law, Mindlin's for Hertz-Mindlin). At the walls it is
            always the static spring.
        cohesion: ``"none"`` (default) or ``"dmt"``: a pull 2 pi w R* while two bodies touch
            (Derjaguin-Muller-Toporov), w the pair's work of adhesion (2 surface_energy for one
            material; the pair table's with materials).
        surface_energy: the beads' and walls' surface energy gamma [J/m^2], >= 0 (cohesion).
    """

    law: str = "linear"
    k_n: float = _DEFAULTS["k_n"]
    e_pp: float = _DEFAULTS["e_pp"]
    e_pw: float = _DEFAULTS["e_pw"]
    mu: float = _DEFAULTS["mu"]
    mu_wall: float = _DEFAULTS["mu_wall"]
    gamma_s: float | None = None
    gamma_s_ratio: float = _DEFAULTS["gamma_s_ratio"]
    k_s: float | None = None
    rolling_r0: float = _DEFAULTS["rolling_r0"]
    rolling_law: str = "own_spin"
    youngs_modulus: float = _DEFAULTS["youngs_modulus"]
    poisson_ratio: float = _DEFAULTS["poisson_ratio"]
    hertz_damping: str = "exact"
    tangential_law: str | None = None
    cohesion: str = "none"
    surface_energy: float = 0.0

    def __setattr__(self, name: str, value: object) -> None:
        if name not in {f.name for f in fields(self)}:
            raise AttributeError(f"ContactParams has no parameter {name!r}")
        _check(name, value)
        if name not in _NAMED and value is not None:
            value = float(value)  # type: ignore[arg-type]
        object.__setattr__(self, name, value)

    @classmethod
    def paper(cls) -> ContactParams:
        """The values of Dury & Ristow (1998), with the choices of docs/model.md where the
        paper is silent (gamma_s = gamma_n). The paper preset (:func:`tumbler.presets.paper`)
        replaces that gamma_s by the calibrated pure Coulomb friction."""
        return cls()

    @classmethod
    def hertz_mindlin(cls, **values: object) -> ContactParams:
        """Hertz-Mindlin with the paper's restitution, friction and rolling resistance;
        ``values`` override any parameter (youngs_modulus=..., poisson_ratio=...)."""
        return cls(law="hertz_mindlin", **values)  # type: ignore[arg-type]

    def to_core(self) -> _core.ContactParams:
        core = _core.ContactParams()
        for f in fields(self):
            if f.name == "gamma_s_ratio":
                continue
            value = getattr(self, f.name)
            if f.name == "tangential_law":
                value = "law_default" if value is None else value
            setattr(core, f.name, -1.0 if value is None else value)
        if self.gamma_s is None:  # the engine reads a negative gamma_s as -ratio x gamma_n
            core.gamma_s = -self.gamma_s_ratio
        return core

    @classmethod
    def from_core(cls, core: _core.ContactParams) -> ContactParams:
        values: dict[str, object] = {
            f.name: getattr(core, f.name) for f in fields(cls) if f.name != "gamma_s_ratio"
        }
        gamma_s = float(core.gamma_s)
        values["gamma_s_ratio"] = -gamma_s if gamma_s < 0 else _DEFAULTS["gamma_s_ratio"]
        for name in ("gamma_s", "k_s"):
            if getattr(core, name) < 0:
                values[name] = None
        if values["tangential_law"] == "law_default":
            values["tangential_law"] = None
        return cls(**values)  # type: ignore[arg-type]


def damping_ratio(e: float) -> float:
    """Damping ratio gamma / (2 sqrt(k m_eff)) that gives restitution e with the clamped law."""
    _check("e_pp", e)
    return _core.damping_ratio_for_restitution(float(e))
