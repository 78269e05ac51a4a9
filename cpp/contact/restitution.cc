#include "contact/restitution.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace tumbler {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Overdamped motion: xi(t) ~ exp(r1 t) - exp(r2 t); the force vanishes at t*, given below.
void overdamped(double x, double* e, double* duration) {
    const double s = std::sqrt(x * x - 1.0);
    const double r1 = -x + s, r2 = -x - s;
    const double t = std::log((x + s) / (x - s)) / s;
    *duration = t;
    *e = -(r1 * std::exp(r1 * t) - r2 * std::exp(r2 * t)) / (r1 - r2);
}
}  // namespace

double restitution_for_damping_ratio(double x) {
    if (x <= 0.0) return 1.0;
    if (std::fabs(x - 1.0) < 1e-9) x = 1.0 + 1e-9;  // critical damping: the limit of either side
    if (x < 1.0) {
        const double w = std::sqrt(1.0 - x * x);
        const double theta = std::atan2(2.0 * x * w, x * x - w * w);
        return std::exp(-x * theta / w);
    }
    double e, t;
    overdamped(x, &e, &t);
    return e;
}

double contact_duration_for_damping_ratio(double x) {
    if (x <= 0.0) return kPi;
    if (std::fabs(x - 1.0) < 1e-9) x = 1.0 + 1e-9;
    if (x < 1.0) {
        const double w = std::sqrt(1.0 - x * x);
        return std::atan2(2.0 * x * w, x * x - w * w) / w;
    }
    double e, t;
    overdamped(x, &e, &t);
    return t;
}

double damping_ratio_for_restitution(double e) {
    if (!(e > 0.0 && e <= 1.0)) throw std::invalid_argument("restitution must be in (0, 1]");
    if (e == 1.0) return 0.0;
    // e(x) decreases monotonically from 1 at x = 0 towards 0; bisect in log space.
    double lo = 0.0, hi = 1.0;
    while (restitution_for_damping_ratio(hi) > e) hi *= 4.0;
    for (int it = 0; it < 200; ++it) {
        const double mid = 0.5 * (lo + hi);
        (restitution_for_damping_ratio(mid) > e ? lo : hi) = mid;
        if (hi - lo <= 1e-15 * hi) break;
    }
    return 0.5 * (lo + hi);
}

double contact_time(double k_n, double m_eff, double damping_ratio) {
    const double omega0 = std::sqrt(k_n / m_eff);
    if (damping_ratio < 1.0) return kPi / (omega0 * std::sqrt(1.0 - damping_ratio * damping_ratio));
    return contact_duration_for_damping_ratio(damping_ratio) / omega0;
}

}  // namespace tumbler
