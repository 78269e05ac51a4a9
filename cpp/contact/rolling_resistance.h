#pragma once
//! Rolling resistance (paper appendix): a torque r0 |F_n| opposing the relative rolling angular
//! velocity, capped so that within one step it can stop the rolling but never reverse it.
#include <cmath>

namespace tumbler {

//! The law as a factor: torque = factor * w_roll, with |w_roll|^2 = w2, resist = r0 |F_n| and
//! stop_rate = I_eff / dt. The paper's cap F_rmax = (2/5) m R w / dt, written as a torque for a
//! pair of bodies: I_eff w / dt stops the relative rolling in one step. Comparing squares
//! spares the square root whenever the cap applies (and at zero rolling).
inline double rolling_resistance_factor(double w2, double resist, double stop_rate) {
    return stop_rate * stop_rate * w2 <= resist * resist ? -stop_rate : -resist / std::sqrt(w2);
}

}  // namespace tumbler
