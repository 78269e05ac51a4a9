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


# --- Hertz-Mindlin ---------------------------------------------------------------------------
# Hertz: F = k_hz delta^{3/2}, k_hz = (4/3) E* sqrt(R*), with E* = Y / (2 (1 - nu^2)) for two
# bodies of one material. Tsuji's dashpot -alpha sqrt(m* k_hz) delta^{1/4} v_n makes the
# collision self-similar: in units X = (m* v^2 / k_hz)^{2/5} of overlap and
# T = (m*^2 / (k_hz^2 v))^{1/5} of time it is x'' = -max(0, x^{3/2} + alpha x^{1/4} x'), x(0) = 0,
# x'(0) = 1, so the restitution depends on alpha alone, not on the impact speed.


def hertz_effective_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    """E* of two bodies of the same material [Pa]."""
    return youngs_modulus / (2.0 * (1.0 - poisson_ratio**2))


def hertz_effective_shear_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    """G* of two bodies of the same material [Pa]: G / (2 (2 - nu)), G = Y / (2 (1 + nu))."""
    return youngs_modulus / (2.0 * (1.0 + poisson_ratio)) / (2.0 * (2.0 - poisson_ratio))


def hertz_time_coefficient() -> float:
    """c in t_c = c (m*^2 / (R* E*^2 v))^{1/5} for the elastic head-on collision at relative
    speed v: 2 (5/4)^{2/5} (2/5) B(2/5, 1/2) (9/16)^{1/5} = 2.868 (the textbook value)."""
    beta = math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
    return 2.0 * 1.25**0.4 * 0.4 * beta * (9.0 / 16.0) ** 0.2


def hertz_contact_time(m_eff: float, r_eff: float, e_star: float, speed: float) -> float:
    """Duration of the elastic Hertz collision at relative impact speed ``speed`` [s]."""
    return hertz_time_coefficient() * (m_eff**2 / (r_eff * e_star**2 * speed)) ** 0.2


def hertz_peak_overlap(m_eff: float, r_eff: float, e_star: float, speed: float) -> float:
    """Largest overlap of the elastic collision [m]: (15 m* v^2 / (16 E* sqrt(R*)))^{2/5}
    (the kinetic energy m* v^2 / 2 stored as (2/5) k_hz delta^{5/2})."""
    return (15.0 * m_eff * speed**2 / (16.0 * e_star * math.sqrt(r_eff))) ** 0.4


def tsuji_collision(alpha: float, clamped: bool = True) -> tuple[float, float]:
    """(restitution, force-carrying duration in units of T) of the dimensionless collision,
    integrated adaptively (scipy): independent of the engine's fixed-step integration.
    clamped=False: the dashpot may pull (the contact ends with the overlap), Tsuji's own model."""

    def force(_t, y):
        x = max(y[0], 0.0)
        return x**1.5 + alpha * x**0.25 * y[1]

    def rhs(t, y):
        f = force(t, y)
        return [y[1], -(max(f, 0.0) if clamped else f)]

    def end(t, y):  # the force vanishes on the way out (clamped) or the overlap does
        return force(t, y) if clamped else y[0]

    end.terminal = True
    end.direction = -1
    x0 = 1e-12  # the dashpot's x^{1/4} is singular at x = 0: start just inside
    sol = solve_ivp(rhs, (x0, 200.0), [x0, 1.0], events=end, rtol=1e-11, atol=1e-14,
                    method="DOP853", first_step=1e-9)  # fmt: skip
    return -float(sol.y_events[0][0][1]), float(sol.t_events[0][0])


def tsuji_damping(e: float, clamped: bool = True) -> float:
    """alpha with tsuji_collision(alpha, clamped)[0] == e."""
    hi = 1.0
    while tsuji_collision(hi, clamped)[0] > e:
        hi *= 2.0
    return brentq(lambda a: tsuji_collision(a, clamped)[0] - e, 0.0, hi, xtol=1e-12, rtol=1e-12)
