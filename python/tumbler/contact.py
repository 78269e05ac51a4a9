"""Contact parameters of the paper's model (SPEC section 2). Units: SI (N/m, kg/s, m)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from tumbler import _core
from tumbler.validation import is_real as _real


def _check(name: str, value: float | None) -> None:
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
    if name in ("mu", "mu_wall", "rolling_r0") and value < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")


@dataclass
class ContactParams:
    """Parameters of the linear spring-dashpot contact with friction and rolling resistance.

    Every assignment is validated, so a bad value raises at once and never reaches a run.

    Attributes:
        k_n: normal spring constant [N/m] (the paper's "Y~ = 6e4 Pa m", read as a spring).
        e_pp: particle-particle restitution in (0, 1]; sets gamma_n per pair.
        e_pw: particle-wall restitution in (0, 1].
        mu: particle-particle Coulomb coefficient of the viscous friction (paper eq. 2).
        mu_wall: particle-wall Coulomb coefficient of the static friction (paper eq. 3).
        gamma_s: particle-particle tangential damping [kg/s]; None: ``gamma_s_ratio`` times
            the pair's gamma_n.
        gamma_s_ratio: gamma_s / gamma_n of each pair when ``gamma_s`` is None (default 1).
            Large values (1e4) make the friction between beads pure Coulomb at any slip speed
            that matters, whatever the stiffness.
        k_s: particle-wall tangential spring [N/m]; None: 2/7 k_n.
        rolling_r0: rolling-resistance length r0 [m] (paper appendix).
    """

    k_n: float = 6.0e4
    e_pp: float = 0.831
    e_pw: float = 0.97
    mu: float = 0.19
    mu_wall: float = 0.6
    gamma_s: float | None = None
    gamma_s_ratio: float = 1.0
    k_s: float | None = None
    rolling_r0: float = 2.5e-5

    def __setattr__(self, name: str, value: object) -> None:
        if name not in {f.name for f in fields(self)}:
            raise AttributeError(f"ContactParams has no parameter {name!r}")
        _check(name, value)  # type: ignore[arg-type]
        object.__setattr__(self, name, float(value) if value is not None else None)  # type: ignore[arg-type]

    @classmethod
    def paper(cls) -> ContactParams:
        """The values of Dury & Ristow (1998), with SPEC's choices where the paper is silent."""
        return cls()

    def to_core(self) -> _core.ContactParams:
        core = _core.ContactParams()
        for f in fields(self):
            if f.name == "gamma_s_ratio":
                continue
            value = getattr(self, f.name)
            setattr(core, f.name, -1.0 if value is None else value)
        if self.gamma_s is None:  # the engine reads a negative gamma_s as -ratio x gamma_n
            core.gamma_s = -self.gamma_s_ratio
        return core

    @classmethod
    def from_core(cls, core: _core.ContactParams) -> ContactParams:
        values = {f.name: getattr(core, f.name) for f in fields(cls) if f.name != "gamma_s_ratio"}
        values["gamma_s_ratio"] = -values["gamma_s"] if values["gamma_s"] < 0 else 1.0
        for name in ("gamma_s", "k_s"):
            if values[name] < 0:
                values[name] = None
        return cls(**values)


def damping_ratio(e: float) -> float:
    """Damping ratio gamma / (2 sqrt(k m_eff)) that gives restitution e with the clamped law."""
    _check("e_pp", e)
    return _core.damping_ratio_for_restitution(float(e))
