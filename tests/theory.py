"""Closed-form results the validation tests compare with, written independently of the engine.

Linear spring-dashpot with a non-attractive normal force F = max(0, k xi - gamma v_n): the
contact ends when F = 0. With omega_0 = sqrt(k/m), beta = gamma/(2m), x = beta/omega_0 < 1 and
w = sqrt(1 - x^2), the force vanishes at omega_0 t* = atan2(2 x w, x^2 - w^2) / w and the
rebound speed is v0 exp(-x omega_0 t*).
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

import tumbler


def clamped_restitution(x: float) -> float:
    w = math.sqrt(1.0 - x * x)
    return math.exp(-x * math.atan2(2.0 * x * w, x * x - w * w) / w)


def damping_ratio(e: float) -> float:
    """x such that the clamped law rebounds with restitution e (underdamped range)."""
    if e == 1.0:
        return 0.0
    return brentq(lambda x: clamped_restitution(x) - e, 0.0, 0.999999, xtol=1e-15)


def contact_duration(k: float, m_eff: float, e: float) -> float:
    """Duration of the force-carrying contact [s]."""
    x = damping_ratio(e)
    w = math.sqrt(1.0 - x * x)
    return math.atan2(2.0 * x * w, x * x - w * w) / w * math.sqrt(m_eff / k)


def sphere_mass(radius: float, density: float = 2500.0) -> float:
    return density * 4.0 / 3.0 * math.pi * radius**3


def frictionless(**overrides: float) -> tumbler.ContactParams:
    """Paper parameters without tangential friction or rolling resistance."""
    params = tumbler.ContactParams.paper()
    params.mu = 0.0
    params.mu_wall = 0.0
    params.rolling_r0 = 0.0
    for name, value in overrides.items():
        setattr(params, name, value)
    return params
