"""Closed-form results the validation tests compare with, written independently of the engine.

Linear spring-dashpot with a non-attractive normal force F = max(0, k xi - gamma v_n): the
contact ends when F = 0. With omega_0 = sqrt(k/m), beta = gamma/(2m), x = beta/omega_0 < 1 and
w = sqrt(1 - x^2), the force vanishes at omega_0 t* = atan2(2 x w, x^2 - w^2) / w and the
rebound speed is v0 exp(-x omega_0 t*).
"""

from __future__ import annotations

import math

from scipy.integrate import solve_ivp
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


def textbook_damping_ratio(e: float) -> float:
    """The textbook x = -ln e / sqrt(pi^2 + ln^2 e): right for an attractive (unclamped)
    dashpot, wrong for the clamped law (a plausible wrong engine uses it)."""
    return -math.log(e) / math.sqrt(math.pi**2 + math.log(e) ** 2)


def unclamped_restitution(x: float) -> float:
    """Restitution of the unclamped law (the contact ends when the overlap does): a wrong law."""
    return math.exp(-math.pi * x / math.sqrt(1.0 - x * x))


def integrated_collision(x: float) -> tuple[float, float]:
    """(restitution, force-carrying duration in units of 1/omega_0) of the clamped law for any
    damping ratio x >= 0, by integrating xi'' = -xi - 2 x xi' from xi = 0, xi' = 1 until the
    force xi + 2 x xi' returns to zero: a numerical route independent of both closed forms
    (under- and overdamped) and of the engine."""

    def rhs(_t, y):
        return [y[1], -y[0] - 2.0 * x * y[1]]

    def force(_t, y):
        return y[0] + 2.0 * x * y[1]

    force.terminal = True
    force.direction = -1
    sol = solve_ivp(rhs, (1e-9, 100.0), [1e-9, 1.0 - 2.0 * x * 1e-9], events=force,
                    rtol=1e-12, atol=1e-15, method="DOP853")  # fmt: skip
    t_end = float(sol.t_events[0][0])
    return -float(sol.y_events[0][0][1]), t_end


def damping_ratio_by_integration(e: float) -> float:
    """x with integrated_collision(x)[0] == e, over both branches (x < 1 and x > 1)."""
    hi = 1.0
    while integrated_collision(hi)[0] > e:
        hi *= 2.0
    return brentq(lambda x: integrated_collision(x)[0] - e, 0.0, hi, xtol=1e-13, rtol=1e-13)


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
