#include "contact/hertz_mindlin.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace tumbler {

namespace {
//! The clamped force of the dimensionless collision (unclamped: its sign ends the contact).
double tsuji_force(double alpha, double x, double y) {
    const double root = std::sqrt(std::max(x, 0.0));
    return x > 0.0 ? x * root + alpha * std::sqrt(root) * y : 0.0;
}

//! Steps per unit of dimensionless time: the elastic collision lasts 3.2 units, so some 6400
//! steps; the restitution then agrees with an adaptive integration to about 1e-7.
constexpr double kStep = 5e-4;
//! Give up after this long (heavy damping creeps back along f = 0): the speed reached then.
constexpr double kMaxTime = 100.0;
//! The largest damping coefficient searched for a restitution.
constexpr double kMaxAlpha = 1e3;
}  // namespace

HertzCollision hertz_collision(double alpha) {
    // Fourth-order Runge-Kutta on (x, y = x'); the force is continuous, so RK4 keeps its order
    // except in the step where the clamp engages, where the end is interpolated.
    const auto accel = [alpha](double x, double y) {
        return -std::max(0.0, tsuji_force(alpha, x, y));
    };
    double x = 0.0, y = 1.0, t = 0.0;
    const double h = kStep;
    while (t < kMaxTime) {
        const double k1x = y, k1y = accel(x, y);
        const double k2x = y + 0.5 * h * k1y, k2y = accel(x + 0.5 * h * k1x, y + 0.5 * h * k1y);
        const double k3x = y + 0.5 * h * k2y, k3y = accel(x + 0.5 * h * k2x, y + 0.5 * h * k2y);
        const double k4x = y + h * k3y, k4y = accel(x + h * k3x, y + h * k3y);
        const double x_new = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        const double y_new = y + h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
        const double f_old = tsuji_force(alpha, x, y), f_new = tsuji_force(alpha, x_new, y_new);
        if (y_new < 0.0 && (x_new <= 0.0 || f_new <= 0.0)) {
            // The force vanished within this step: at the overlap's zero (elastic) or at the
            // dashpot's balance of the spring (damped). Linear interpolation of that quantity.
            const double theta =
                x_new <= 0.0 && !(f_new < 0.0) ? x / (x - x_new) : f_old / (f_old - f_new);
            return {-(y + theta * (y_new - y)), t + theta * h};
        }
        x = x_new;
        y = y_new;
        t += h;
    }
    return {y < 0.0 ? -y : 0.0, t};
}

double hertz_elastic_duration() {
    // 2 x_max int_0^1 dx / sqrt(1 - x^{5/2}), x_max = (5/4)^{2/5}.
    const double beta = std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9);
    return 2.0 * std::pow(1.25, 0.4) * 0.4 * beta;
}

double hertz_peers_damping(double e) {
    if (!(e > 0.0 && e <= 1.0)) throw std::invalid_argument("restitution must be in (0, 1]");
    constexpr double kPi = 3.14159265358979323846;
    const double log_e = std::log(e);
    return std::sqrt(5.0) * std::fabs(log_e) / std::sqrt(log_e * log_e + kPi * kPi);
}

double hertz_damping_for_restitution(double e) {
    if (!(e > 0.0 && e <= 1.0)) throw std::invalid_argument("restitution must be in (0, 1]");
    if (e == 1.0) return 0.0;
    // e(alpha) decreases monotonically from 1 at alpha = 0; bracket, then bisect.
    double lo = 0.0, hi = 1.0;
    while (hertz_collision(hi).restitution > e) {
        if (hi >= kMaxAlpha) {
            throw std::invalid_argument("restitution " + std::to_string(e) +
                                        " is below what the Hertz-Mindlin law's damping reaches (" +
                                        std::to_string(hertz_collision(kMaxAlpha).restitution) +
                                        ")");
        }
        lo = hi;
        hi *= 2.0;
    }
    for (int it = 0; it < 60 && hi - lo > 1e-12 * hi; ++it) {
        const double mid = 0.5 * (lo + hi);
        (hertz_collision(mid).restitution > e ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
}

}  // namespace tumbler
