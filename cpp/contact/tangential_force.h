#pragma once
//! Tangential laws: viscous friction capped by Coulomb between particles (paper eq. 2), and a
//! static-friction spring with history, truncated at Coulomb, at the walls (paper eq. 3).
#include <cmath>

namespace tumbler {

//! The viscous Coulomb law as a factor: F_t = factor * v_t, with |v_t|^2 = speed2 and the
//! Coulomb limit mu F_n = limit, so that F_t = -min(gamma_s |v_t|, mu F_n) v_t^. Branch-free in
//! effect (both sides are cheap), so a loop over many contacts vectorises.
inline double viscous_coulomb_factor(double speed2, double gamma_s, double limit) {
    // Compare squares: the viscous side, the common one, needs no square root. At zero slip
    // the viscous side is taken, so the Coulomb side's 0/0 is never used.
    return gamma_s * gamma_s * speed2 <= limit * limit ? -gamma_s : -limit / std::sqrt(speed2);
}

//! The static-friction spring of one wall contact, in components so that a loop over many
//! contacts vectorises. (sx, sy, sz): the contact's accumulated tangential displacement [m],
//! updated in place; n: unit normal; (tx, ty, tz): tangential slip velocity [m/s]; limit: mu F_n
//! [N]. Writes the tangential force on the particle [N] to (fx, fy, fz).
inline void static_friction_spring(double& sx, double& sy, double& sz, double nx, double ny,
                                   double nz, double tx, double ty, double tz, double dt,
                                   double k_s, double limit, double& fx, double& fy, double& fz) {
    // The contact frame turns with the particle: keep the stored displacement in the current
    // tangent plane without changing its length, then add this step's slip.
    const double stored2 = sx * sx + sy * sy + sz * sz;
    const double sn = sx * nx + sy * ny + sz * nz;
    double px = sx - sn * nx, py = sy - sn * ny, pz = sz - sn * nz;
    const double projected2 = px * px + py * py + pz * pz;
    // Every division is computed unconditionally and then selected: branch-free, so that the
    // loop vectorises (a guarded division would be a branch).
    const double keep_length =
        projected2 > 0.0 ? std::sqrt(stored2 / (projected2 > 0.0 ? projected2 : 1.0)) : 1.0;
    px = px * keep_length + tx * dt;
    py = py * keep_length + ty * dt;
    pz = pz * keep_length + tz * dt;
    fx = -k_s * px;
    fy = -k_s * py;
    fz = -k_s * pz;
    // Sliding: the force sits at the Coulomb limit and the spring at the matching stretch.
    const double magnitude2 = fx * fx + fy * fy + fz * fz;
    const bool sliding = magnitude2 > limit * limit;  // then magnitude2 > 0
    const double shrink = limit / std::sqrt(magnitude2 > 0.0 ? magnitude2 : 1.0);
    fx = sliding ? fx * shrink : fx;
    fy = sliding ? fy * shrink : fy;
    fz = sliding ? fz * shrink : fz;
    sx = sliding ? -fx / k_s : px;
    sy = sliding ? -fy / k_s : py;
    sz = sliding ? -fz / k_s : pz;
}

}  // namespace tumbler
