#pragma once
//! Materials: the coefficients of every pair of materials (docs/model.md, "Materials and the
//! pair table"). The pair table is resolved in Python (tumbler.materials: the materials, their
//! mixing rules and the user's overrides); the engine receives it resolved, one entry per pair of
//! particle materials and per particle material and wall material. SI units.
//!
//! A run without materials has the one-material table of its ContactParams
//! (MaterialTable::single): every particle and wall of one material, the coefficients those of
//! ContactParams. A table whose entries are all equal (uniform()) runs the engine's
//! one-material loop, bitwise the same as a run without materials.
#include <array>
#include <cstddef>
#include <vector>

#include "core/contact_params.h"

namespace tumbler {

//! The coefficients of one pair: two particle materials, or a particle and a wall material.
struct PairCoefficients {
    double k_n = defaults::kNormalStiffness;  //!< linear law: normal spring [N/m], > 0
    double k_s = -1.0;                        //!< linear law, walls: spring [N/m]; < 0: 2/7 k_n
    double restitution = defaults::kRestitutionPair;  //!< normal restitution, (0, 1]
    double mu = defaults::kFrictionPair;              //!< Coulomb coefficient, >= 0
    double rolling_r0 = defaults::kRollingLength;     //!< rolling-resistance length [m], >= 0
    double e_star = 0.0;  //!< Hertz-Mindlin: effective modulus E* [Pa], > 0
    double g_star = 0.0;  //!< Hertz-Mindlin: effective shear modulus G* [Pa], > 0
    //! Work of adhesion w [J/m^2], >= 0 (cohesion; the DMT pull-off force is 2 pi w R*).
    double work_of_adhesion = 0.0;

    //! The linear law's static-friction spring at a wall [N/m].
    double wall_spring() const { return k_s < 0.0 ? defaults::kWallSpringRatio * k_n : k_s; }
    bool operator==(const PairCoefficients& o) const {
        return k_n == o.k_n && k_s == o.k_s && restitution == o.restitution && mu == o.mu &&
               rolling_r0 == o.rolling_r0 && e_star == o.e_star && g_star == o.g_star &&
               work_of_adhesion == o.work_of_adhesion;
    }
    bool operator!=(const PairCoefficients& o) const { return !(*this == o); }
};

//! Hertz's effective moduli of two spheres of one material (Young's modulus Y, Poisson's ratio
//! nu): E* = Y / (2 (1 - nu^2)), G* = G / (2 (2 - nu)) with G = Y / (2 (1 + nu)).
double hertz_effective_modulus(double youngs_modulus, double poisson_ratio);
double hertz_effective_shear_modulus(double youngs_modulus, double poisson_ratio);

class MaterialTable {
  public:
    MaterialTable() : MaterialTable(1, 1) {}
    //! n_materials particle materials, n_wall_materials wall materials, every entry the
    //! default PairCoefficients (not valid until set: e_star = 0).
    MaterialTable(int n_materials, int n_wall_materials);
    //! Every particle and wall of one material, with the coefficients of p: particle pairs
    //! (k_n, e_pp, mu, rolling_r0), walls (k_n, k_s, e_pw, mu_wall, rolling_r0), Hertz's
    //! E* and G* from youngs_modulus and poisson_ratio, the work of adhesion 2 surface_energy.
    static MaterialTable single(const ContactParams& p);

    int n_materials() const { return n_; }
    int n_wall_materials() const { return n_wall_; }
    //! Particle materials a and b (either order).
    const PairCoefficients& pair(int a, int b) const { return pair_[index(a, b)]; }
    //! Particle material a against wall material w.
    const PairCoefficients& wall(int a, int w) const { return wall_[wall_index(a, w)]; }
    void set_pair(int a, int b, const PairCoefficients& c);  //!< both (a, b) and (b, a)
    void set_wall(int a, int w, const PairCoefficients& c);
    //! The wall material of each wall (WallId order: cylinder, low end, high end).
    const std::array<int, 3>& wall_materials() const { return wall_materials_; }
    void set_wall_materials(const std::array<int, 3>& w);
    //! The mesh wall's material (-1: none set, the cylinder's).
    int mesh_material() const { return mesh_material_; }
    void set_mesh_material(int w);
    //! The material of a wall by its WallId index: the three analytic walls, then the mesh.
    int wall_material(std::size_t wall) const {
        if (wall < wall_materials_.size()) return wall_materials_[wall];
        return mesh_material_ >= 0 ? mesh_material_ : wall_materials_[0];
    }
    //! Whether every particle pair has the same coefficients, so has every particle-wall pair
    //! of the walls in use (the mesh's included), and pairs and walls share k_n, E* and G*: the
    //! engine then runs its one-material loop.
    bool uniform() const;

    //! Flat index of the pair (a, b) in [0, n^2) and of (a, w) in [0, n n_wall): the per-class
    //! arrays of the laws are laid out so.
    std::size_t index(int a, int b) const { return static_cast<std::size_t>(a * n_ + b); }
    std::size_t wall_index(int a, int w) const { return static_cast<std::size_t>(a * n_wall_ + w); }

  private:
    void check_material(int a) const;
    void check_wall_material(int w) const;
    int n_ = 1, n_wall_ = 1;
    std::vector<PairCoefficients> pair_, wall_;
    std::array<int, 3> wall_materials_{0, 0, 0};
    int mesh_material_ = -1;
};

//! Throws std::invalid_argument naming the first entry (pair or wall pair) out of range.
void validate(const MaterialTable& t);

}  // namespace tumbler
