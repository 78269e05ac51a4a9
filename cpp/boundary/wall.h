#pragma once
//! What a wall of the drum is, for the step loop. Walls are bodies of infinite mass and radius
//! (paper section 2); a sphere touches an analytic wall in at most one point, so each keeps one
//! history slot per particle: its static-friction spring (WallHistory). The mesh wall
//! (mesh_wall.h), which a sphere may touch at several faces, edges and vertices at once, keeps
//! a few slots per particle, one per contact, matched from step to step by their normals.
//!
//! A wall type W (CylinderWall, EndWall<...>; one file each) provides:
//!   static constexpr WallId kId;
//!   //! Particles [first, first + m): touching[k] = 1 if particle first + k touches the wall;
//!   //! returns the first of them whose centre is past the wall (a blow-up), else `end`.
//!   //! One vectorised loop over the block.
//!   std::int64_t check_block(std::size_t first, std::size_t m, const double* x,
//!                            const double* radius, std::uint8_t* touching,
//!                            std::int64_t end) const;
//!   //! Overlap [m] of a sphere centred at xi (3 values) of radius r; <= 0 when apart.
//!   double overlap(const double* xi, double r) const;
//!   //! Contact point, normal and the velocities relative to the wall of the batch's touching
//!   //! particles [0, count) (b.index set), into the WallContactBatch.
//!   void kinematics(WallContactBatch& b, std::size_t count, const double* x, const double* v,
//!                   const double* w, const double* r) const;
//!   void set_omega(double omega);
//! The force loop over the walls (wall_forces.h) is a template on W, and DrumWalls (drum_walls.h)
//! holds the configured walls as members and visits them at compile time: no virtual call per
//! particle or block.
#include <cstddef>
#include <cstdint>

#include "contact/wall_contact_batch.h"
#include "core/shared_array.h"

namespace tumbler {

//! The drum's walls. Their order is the order in which a particle's wall forces are summed.
enum class WallId : std::uint8_t {
    kCylinder,  //!< the rotating cylinder, radius R_d about z
    kEndLow,    //!< the flat end wall at z = -L/2 (normal +z)
    kEndHigh,   //!< the flat end wall at z = +L/2 (normal -z)
    kMesh,      //!< the triangle-mesh wall (boundary/mesh_wall.h), if the drum has one
};
//! The analytic walls (one history slot per particle each); the mesh keeps its own.
constexpr std::size_t kWallCount = 3;
constexpr std::size_t wall_index(WallId wall) { return static_cast<std::size_t>(wall); }

//! For messages: "the cylinder wall", "an end wall (z = -L/2)", ...
inline const char* wall_name(WallId wall) {
    switch (wall) {
        case WallId::kCylinder:
            return "the cylinder wall";
        case WallId::kEndLow:
            return "an end wall (z = -L/2)";
        case WallId::kEndHigh:
            return "an end wall (z = +L/2)";
        case WallId::kMesh:
            return "the mesh wall";
    }
    return "a wall";
}

//! A wall's one history slot per particle: the static-friction spring [m], (N, 3), and a flag
//! per particle that is 1 if the spring may be non-zero. A spring is forgotten when its
//! contact ends; the flags spare touching every particle's spring at every step to find the
//! few that just lost their contact.
struct WallHistory {
    SharedArray<double> spring;
    AlignedVector<std::uint8_t> set;

    //! The flags from the springs (after the springs were written from outside).
    void refresh_flags(std::size_t n) {
        set.resize(n);
        const double* s = spring.data();
        for (std::size_t i = 0; i < n; ++i)
            set[i] = s[3 * i] != 0.0 || s[3 * i + 1] != 0.0 || s[3 * i + 2] != 0.0;
    }
};

//! Velocity of a particle's surface at its contact point relative to the wall's, v - R w x n -
//! v_wall, and its angular velocity relative to the wall's (Omega about z), into batch entry k
//! (whose normal is set).
struct RelativeMotion {
    double *nx, *ny, *nz, *vx, *vy, *vz, *wx, *wy, *wz;
    explicit RelativeMotion(WallContactBatch& b)
        : nx(b.nx.data()),
          ny(b.ny.data()),
          nz(b.nz.data()),
          vx(b.vx.data()),
          vy(b.vy.data()),
          vz(b.vz.data()),
          wx(b.wx.data()),
          wy(b.wy.data()),
          wz(b.wz.data()) {}
    void write(std::size_t k, const double* v, const double* w, double r, double wall_vx,
               double wall_vy, double omega, double wall_vz = 0.0) const {
        vx[k] = v[0] - r * (w[1] * nz[k] - w[2] * ny[k]) - wall_vx;
        vy[k] = v[1] - r * (w[2] * nx[k] - w[0] * nz[k]) - wall_vy;
        vz[k] = v[2] - r * (w[0] * ny[k] - w[1] * nx[k]) - wall_vz;
        wx[k] = w[0];
        wy[k] = w[1];
        wz[k] = w[2] - omega;
    }
};

}  // namespace tumbler
