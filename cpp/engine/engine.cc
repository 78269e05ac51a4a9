#include "engine/engine.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "contact/restitution.h"
#include "integrate/velocity_verlet.h"

namespace tumbler {

namespace {
constexpr double kPi = 3.14159265358979323846;

void require(bool ok, const std::string& message) {
    if (!ok) throw std::invalid_argument(message);
}

bool finite3(const double* v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

std::string fmt(double v) {
    std::ostringstream s;
    s.precision(6);
    s << v;
    return s.str();
}
}  // namespace

Engine::Engine(const DrumGeometry& drum, const ContactParams& contact, const Vec3& gravity,
               const EngineOptions& options)
    : drum_(drum), contact_(contact), gravity_(gravity), options_(options) {
    require(std::isfinite(drum.radius) && drum.radius > 0.0,
            "drum radius must be finite and > 0 [m]");
    require(std::isfinite(drum.length) && drum.length > 0.0,
            "drum length must be finite and > 0 [m]");
    require(std::isfinite(drum.omega), "drum omega must be finite [rad/s]");
    require(finite3(gravity.data()), "gravity must be finite [m/s^2]");
    require(std::isfinite(options.skin), "skin must be finite [m] (negative: automatic)");
    require(std::isfinite(options.dt_fraction) && options.dt_fraction > 0.0 &&
                options.dt_fraction <= 0.2,
            "dt_fraction must be in (0, 0.2] (dt above contact_time / 5 is unsafe)");
    require(std::isfinite(options.max_overlap_fraction) && options.max_overlap_fraction > 0.0 &&
                options.max_overlap_fraction < 1.0,
            "max_overlap_fraction must be in (0, 1)");
    require(options.threads >= 1, "threads must be >= 1");
    require(options.sort_every >= 0, "sort_every must be >= 0 steps (0: never)");
    validate(contact);
    axis_.length = drum.length;
    axis_.periodic = !drum.end_walls;
    walls_ = DrumWalls(drum.radius, drum.length, drum.omega, drum.end_walls);
    model_ = ContactModel(contact);
}

double Engine::skin() const {
    if (options_.skin >= 0.0) return options_.skin;
    double r_min = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < state_.n; ++i) r_min = std::min(r_min, state_.radius[i]);
    return state_.n ? 0.2 * r_min : 0.0;  // measured best on the paper's drum (docs/performance.md)
}

void Engine::add_particles(std::size_t count, const double* position, const double* radius,
                           const std::int32_t* species, const double* density,
                           const double* velocity, const double* angular_velocity,
                           const std::int32_t* material) {
    const double allowed = options_.max_overlap_fraction;
    // The checks run on every particle; the messages are built only for the one that fails.
    for (std::size_t k = 0; k < count; ++k) {
        const double r = radius[k];
        const double* x = position + 3 * k;
        const double rho = std::hypot(x[0], x[1]);
        const bool ok =
            std::isfinite(r) && r > 0.0 && r < drum_.radius && std::isfinite(density[k]) &&
            density[k] > 0.0 && finite3(x) && (velocity == nullptr || finite3(velocity + 3 * k)) &&
            (angular_velocity == nullptr || finite3(angular_velocity + 3 * k)) &&
            rho + r - drum_.radius <= allowed * r &&
            (!drum_.end_walls || std::fabs(x[2]) - 0.5 * drum_.length + r <= allowed * r);
        if (!ok) reject_particle(k, position, radius, density, velocity, angular_velocity);
        if (material != nullptr)
            require(material[k] >= 0 && material[k] < model_.materials().n_materials(),
                    "particle " + std::to_string(k) + ": material " + std::to_string(material[k]) +
                        " is not in the pair table (materials 0 to " +
                        std::to_string(model_.materials().n_materials() - 1) + ")");
    }
    // Tentatively grow; restore the old arrays if the enlarged system is not acceptable.
    const ParticleState old_state = state_;
    const DrumWalls old_walls = walls_;
    const double old_dt = dt_;
    const std::size_t first = state_.n;
    state_.grow(count);
    walls_.resize(state_.n);
    for (std::size_t k = 0; k < count; ++k) {
        const std::size_t i = first + k;
        const double r = radius[k];
        const double m = density[k] * (4.0 / 3.0) * kPi * r * r * r;
        state_.radius[i] = r;
        state_.mass[i] = m;
        state_.inv_mass[i] = 1.0 / m;
        state_.inv_inertia[i] = 1.0 / (0.4 * m * r * r);
        state_.species[i] = species[k];
        state_.material[i] = material ? material[k] : 0;
        state_.image[i] = 0;
        state_.id[i] = static_cast<std::int64_t>(i);
        for (int d = 0; d < 3; ++d) {
            state_.position[3 * i + d] = position[3 * k + d];
            state_.velocity[3 * i + d] = velocity ? velocity[3 * k + d] : 0.0;
            state_.angular_velocity[3 * i + d] =
                angular_velocity ? angular_velocity[3 * k + d] : 0.0;
            state_.force[3 * i + d] = 0.0;
            state_.torque[3 * i + d] = 0.0;
        }
        axis_.wrap(state_.position[3 * i + 2], state_.image[i]);
    }
    try {
        double r_max = 0.0;
        for (std::size_t i = 0; i < state_.n; ++i) r_max = std::max(r_max, state_.radius[i]);
        if (axis_.periodic) {
            require(
                2.0 * (2.0 * r_max + skin()) < drum_.length,
                "drum length " + fmt(drum_.length) +
                    " m is too short for the periodic axis: it must exceed 2 (2 R_max + skin) = " +
                    fmt(2.0 * (2.0 * r_max + skin())) + " m");
        }
        if (dt_automatic_) {
            update_dt();
        } else {
            check_dt(dt_);
        }
        invalidate();
        rebuild_list();
        for (const Pair& p : contact_pairs()) {
            const double* a = state_.position.data() + 3 * p.i;
            const double* b = state_.position.data() + 3 * p.j;
            const double dz = axis_.minimum_image(a[2] - b[2]);
            const double d =
                std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + dz * dz);
            const double overlap = state_.radius[p.i] + state_.radius[p.j] - d;
            const double r_small = std::min(state_.radius[p.i], state_.radius[p.j]);
            require(overlap <= allowed * r_small,
                    "particles " + std::to_string(p.i) + " and " + std::to_string(p.j) +
                        " overlap by " + fmt(overlap / r_small * 100.0) +
                        " % of the smaller radius; at most " + fmt(allowed * 100.0) +
                        " % (max_overlap_fraction) is allowed");
        }
    } catch (...) {
        state_ = old_state;
        walls_ = old_walls;
        dt_ = old_dt;
        invalidate();
        throw;
    }
    fit_mesh_grid();
}

void Engine::reject_particle(std::size_t k, const double* position, const double* radius,
                             const double* density, const double* velocity,
                             const double* angular_velocity) const {
    const double allowed = options_.max_overlap_fraction;
    const std::string at = "[" + std::to_string(k) + "]";
    require(std::isfinite(radius[k]) && radius[k] > 0.0,
            "radii" + at + " = " + fmt(radius[k]) + " must be finite and > 0 [m]");
    require(radius[k] < drum_.radius, "radii" + at + " = " + fmt(radius[k]) +
                                          " must be smaller than the drum radius " +
                                          fmt(drum_.radius) + " m");
    require(std::isfinite(density[k]) && density[k] > 0.0,
            "density" + at + " = " + fmt(density[k]) + " must be finite and > 0 [kg/m^3]");
    const double* x = position + 3 * k;
    require(finite3(x), "positions" + at + " must be finite");
    require(velocity == nullptr || finite3(velocity + 3 * k),
            "velocities" + at + " must be finite");
    require(angular_velocity == nullptr || finite3(angular_velocity + 3 * k),
            "angular_velocities" + at + " must be finite");
    const double rho = std::hypot(x[0], x[1]);
    require(rho + radius[k] - drum_.radius <= allowed * radius[k],
            "positions" + at + " is outside the drum: distance from the axis " + fmt(rho) +
                " m plus radius " + fmt(radius[k]) + " m exceeds the drum radius " +
                fmt(drum_.radius) + " m");
    require(
        !drum_.end_walls || std::fabs(x[2]) - 0.5 * drum_.length + radius[k] <= allowed * radius[k],
        "positions" + at + " is outside the drum: |z| + radius must be <= L/2 = " +
            fmt(0.5 * drum_.length) + " m");
    throw std::invalid_argument("particle" + at + " was rejected");  // not reached
}

double Engine::contact_time() const {
    if (state_.n == 0) return std::numeric_limits<double>::quiet_NaN();
    // The softest-to-stiffest ordering follows the effective mass: the two lightest particles
    // make the shortest particle-particle contact, the lightest one the shortest wall contact.
    double m1 = std::numeric_limits<double>::infinity(), m2 = m1;
    for (std::size_t i = 0; i < state_.n; ++i) {
        const double m = state_.mass[i];
        if (m < m1) {
            m2 = m1;
            m1 = m;
        } else if (m < m2) {
            m2 = m;
        }
    }
    if (!std::isfinite(m2)) m2 = m1;
    // The largest effective radius (the two largest particles) and the impact speed bound a
    // law whose contact time depends on them (Hertz) from below: the fastest a drum makes
    // particles hit is about its wall speed or a fall across its diameter (never below
    // defaults::kMinImpactSpeed). Not the particles' speeds: dt would then depend on the
    // state, and a resumed run could choose another one.
    double r1 = 0.0, r2 = 0.0;
    for (std::size_t i = 0; i < state_.n; ++i) {
        const double r = state_.radius[i];
        if (r > r1) {
            r2 = r1;
            r1 = r;
        } else if (r > r2) {
            r2 = r;
        }
    }
    if (r2 == 0.0) r2 = r1;
    const double speed =
        std::max({std::fabs(drum_.omega) * drum_.radius,
                  std::sqrt(4.0 * gravity_.norm() * drum_.radius), defaults::kMinImpactSpeed});
    return model_.contact_time({m1 * m2 / (m1 + m2), m1, r1 * r2 / (r1 + r2), r1, speed});
}

void Engine::update_dt() {
    const double dt = options_.dt_fraction * contact_time();
    // Masses so small that the contact time underflows would give dt = 0: time would stand
    // still. Refused (the caller restores the state it had).
    require(std::isfinite(dt) && dt > 0.0,
            "the automatic time step dt_fraction x contact time = " + fmt(dt) +
                " s is not a usable time step (are the masses or the stiffness extreme? "
                "contact time " +
                fmt(contact_time()) + " s)");
    dt_ = dt;
}

void Engine::check_dt(double dt) const {
    require(std::isfinite(dt) && dt > 0.0, "dt must be finite and > 0 [s]");
    if (state_.n == 0) return;
    const double limit = max_safe_dt();
    require(dt <= limit, "dt = " + fmt(dt) + " s is unsafe: it must be <= contact_time / 5 = " +
                             fmt(limit) + " s for the particles present");
}

void Engine::set_dt(double dt) {
    check_dt(dt);
    dt_ = dt;
    dt_automatic_ = false;
}

void Engine::use_automatic_dt() {
    if (state_.n) update_dt();
    dt_automatic_ = true;
}

void Engine::use_model(ContactModel model, const ContactParams& contact, bool has_materials) {
    ContactModel old_model = std::move(model_);
    const ContactParams old_contact = contact_;
    const bool old_has = has_materials_;
    model_ = std::move(model);
    contact_ = contact;
    has_materials_ = has_materials;
    try {  // the new law's dt: chosen again (automatic) or checked (set)
        if (dt_automatic_) {
            if (state_.n) update_dt();
        } else {
            check_dt(dt_);
        }
    } catch (...) {  // refused: nothing changes
        model_ = std::move(old_model);
        contact_ = old_contact;
        has_materials_ = old_has;
        throw;
    }
    forces_valid_ = false;
    if (list_valid_) update_pair_coefficients();
}

void Engine::set_contact_params(const ContactParams& contact) {
    validate(contact);
    use_model(has_materials_ ? ContactModel(contact, model_.materials()) : ContactModel(contact),
              contact, has_materials_);
}

void Engine::set_materials(const MaterialTable& materials) {
    for (std::size_t i = 0; i < state_.n; ++i)
        require(state_.material[i] < materials.n_materials(),
                "particle " + std::to_string(i) + " has material " +
                    std::to_string(state_.material[i]) + ", not in a table of " +
                    std::to_string(materials.n_materials()) + " materials");
    use_model(ContactModel(contact_, materials), contact_, true);  // the model validates
}

void Engine::clear_materials() { use_model(ContactModel(contact_), contact_, false); }

void Engine::set_mesh(std::size_t n, const double* vertices, bool follows_drum, double omega,
                      const Vec3& velocity, int wall_material) {
    require(std::isfinite(omega), "the mesh's omega must be finite [rad/s]");
    require(finite3(velocity.data()), "the mesh's velocity must be finite [m/s]");
    require(!axis_.periodic || velocity[2] == 0.0,
            "a mesh along a periodic axis cannot move along it (velocity z must be 0)");
    TriangleMesh mesh(n, vertices);  // validates the triangles
    // The analytic drum stays the container: every vertex inside it (to round-off).
    const double slack = 1e-9 * drum_.radius;
    for (std::size_t v = 0; v < 3 * n; ++v) {
        const double* p = vertices + 3 * v;
        const std::string which =
            "mesh triangle " + std::to_string(v / 3) + ", vertex " + std::to_string(v % 3);
        require(std::hypot(p[0], p[1]) <= drum_.radius + slack,
                which + " lies outside the drum: distance from the axis " +
                    fmt(std::hypot(p[0], p[1])) + " m > R_d = " + fmt(drum_.radius) +
                    " m (the drum must enclose the mesh)");
        // Beyond flat end walls a mesh is out of reach (a faceted drum's plates may run past
        // them); along a periodic axis its images would overlap it.
        require(!axis_.periodic || std::fabs(p[2]) <= 0.5 * drum_.length + slack,
                which + " lies beyond the periodic length: |z| = " + fmt(std::fabs(p[2])) +
                    " m > L/2 = " + fmt(0.5 * drum_.length) + " m");
    }
    if (wall_material >= 0)
        require(wall_material < model_.materials().n_wall_materials(),
                "the mesh's wall material " + std::to_string(wall_material) +
                    " is not in the pair table (wall materials 0 to " +
                    std::to_string(model_.materials().n_wall_materials() - 1) + ")");
    // The table with the mesh's material (it may end the one-material loop).
    MaterialTable table = model_.materials();
    table.set_mesh_material(wall_material);
    if (table.mesh_material() != model_.materials().mesh_material()) {
        require(has_materials_ || wall_material == 0 || wall_material < 0,
                "a mesh wall material needs a pair table (set_materials first)");
        use_model(ContactModel(contact_, table), contact_, has_materials_);
    }
    mesh_.emplace(std::move(mesh), follows_drum, follows_drum ? drum_.omega : omega, velocity);
    fit_mesh_grid();
    mesh_pose_ = MeshPose{};
    std::fill(state_.mesh_normal.data(), state_.mesh_normal.data() + state_.mesh_normal.size(),
              0.0);
    std::fill(state_.mesh_spring.data(), state_.mesh_spring.data() + state_.mesh_spring.size(),
              0.0);
    for (Worker& w : workers_) w.mesh_dropped = 0;
    forces_valid_ = false;
}

void Engine::fit_mesh_grid() {
    if (!mesh_) return;
    double r_max = 0.0;
    for (std::size_t i = 0; i < state_.n; ++i) r_max = std::max(r_max, state_.radius[i]);
    // Room for the beads' near lists (MeshBeadCache): the grid reaches r_max + margin.
    mesh_cache_.margin = MeshBeadCache::kMarginFraction * r_max;
    const double reach = r_max + mesh_cache_.margin;
    if (r_max > 0.0 && reach > mesh_->mesh().grid_radius()) mesh_->mesh().build_grid(reach);
}

void Engine::reset_mesh_cache() {
    if (mesh_) mesh_cache_.reset(state_.n, state_.mesh_normal.data());
}

void Engine::clear_mesh() {
    if (!mesh_) return;
    mesh_.reset();
    mesh_pose_ = MeshPose{};
    std::fill(state_.mesh_normal.data(), state_.mesh_normal.data() + state_.mesh_normal.size(),
              0.0);
    std::fill(state_.mesh_spring.data(), state_.mesh_spring.data() + state_.mesh_spring.size(),
              0.0);
    forces_valid_ = false;
}

void Engine::set_mesh_pose(const MeshPose& pose) {
    require(std::isfinite(pose.angle) && finite3(pose.shift.data()),
            "the mesh's pose must be finite (angle [rad], shift [m])");
    require(mesh_.has_value(), "the drum has no mesh wall");
    mesh_pose_ = pose;
    forces_valid_ = false;
}

std::int64_t Engine::mesh_contacts_dropped() const {
    std::int64_t total = 0;
    for (const Worker& w : workers_) total += w.mesh_dropped;
    return total;
}

const TriangleMesh& Engine::mesh_reaching(double r, std::optional<TriangleMesh>& copy) const {
    // The grid reaches every particle (fit_mesh_grid); a copy only for a larger sphere.
    if (mesh_->mesh().grid_radius() >= r) return mesh_->mesh();
    copy = mesh_->mesh();
    copy->build_grid(r);
    return *copy;
}

void Engine::mesh_depths(std::size_t n, const double* centre, const double* radius,
                         double* depth) const {
    std::fill(depth, depth + n, 0.0);
    if (!mesh_ || n == 0) return;
    const double r_max = *std::max_element(radius, radius + n);
    require(std::isfinite(r_max) && r_max > 0.0, "radii must be finite and > 0 [m]");
    std::optional<TriangleMesh> copy;
    const TriangleMesh& mesh = mesh_reaching(r_max, copy);
    const MeshFrame frame = mesh_frame(mesh_pose_);
    MeshContact found[TriangleMesh::kMaxContacts];
    for (std::size_t k = 0; k < n; ++k) {
        const int m = mesh_contacts_of(mesh, frame, vec3_at(centre, k), radius[k], found, nullptr);
        for (int q = 0; q < m; ++q) depth[k] = std::max(depth[k], found[q].depth);
    }
}

std::vector<MeshContact> Engine::mesh_contacts(std::size_t i) const {
    require(i < state_.n, "particle " + std::to_string(i) + " does not exist");
    std::vector<MeshContact> out;
    if (!mesh_) return out;
    std::optional<TriangleMesh> copy;
    const TriangleMesh& mesh = mesh_reaching(state_.radius[i], copy);
    const MeshFrame frame = mesh_frame(mesh_pose_);
    MeshContact found[TriangleMesh::kMaxContacts];
    const int m = mesh_contacts_of(mesh, frame, vec3_at(state_.position.data(), i),
                                   state_.radius[i], found, nullptr);
    for (int k = 0; k < m; ++k) {
        MeshContact c = found[k];
        c.point = frame.to_lab_vector(c.point) + frame.shift;
        c.normal = frame.to_lab_vector(c.normal);
        out.push_back(c);
    }
    return out;
}

void Engine::set_omega(double omega) {
    require(std::isfinite(omega), "omega must be finite [rad/s]");
    drum_.omega = omega;
    walls_.set_omega(omega);
    if (mesh_) mesh_->drum_turns_at(omega);
    if (dt_automatic_ && state_.n) update_dt();  // a law's contact time may depend on speed
    forces_valid_ = false;
}

void Engine::set_gravity(const Vec3& gravity) {
    require(finite3(gravity.data()), "gravity must be finite [m/s^2]");
    gravity_ = gravity;
    if (dt_automatic_ && state_.n) update_dt();  // a law's contact time may depend on speed
    forces_valid_ = false;
}

void Engine::restore_forces(const double* force, const double* torque) {
    for (std::size_t k = 0; k < 3 * state_.n; ++k) {
        require(std::isfinite(force[k]) && std::isfinite(torque[k]),
                "forces and torques must be finite");
    }
    std::copy(force, force + 3 * state_.n, state_.force.data());
    std::copy(torque, torque + 3 * state_.n, state_.torque.data());
    if (!list_valid_) rebuild_list();
    forces_valid_ = true;
}

void Engine::raise_blow_up() const {
    fail(blow_up_.describe(state_.position.data(), options_.max_overlap_fraction));
}

void Engine::fail(const std::string& what) const {
    std::ostringstream s;
    s << "simulation blew up at step " << step_ << " (t = " << fmt(time_) << " s): " << what
      << ". The state at the end of that step is kept for inspection.";
    throw SimulationError(s.str());
}

double Engine::kinetic_energy() const {
    double e = 0.0;
    for (std::size_t i = 0; i < state_.n; ++i) {
        e += 0.5 * state_.mass[i] * vec3_at(state_.velocity.data(), i).squaredNorm();
        e += 0.5 / state_.inv_inertia[i] * vec3_at(state_.angular_velocity.data(), i).squaredNorm();
    }
    return e;
}

double Engine::potential_energy() const {
    double e = 0.0;
    for (std::size_t i = 0; i < state_.n; ++i)
        e -= state_.mass[i] * gravity_.dot(vec3_at(state_.position.data(), i));
    return e;
}

double Engine::elastic_energy() const {
    // Re-derives the overlaps from the positions; used by diagnostics, not by the step loop.
    double e = 0.0;
    const auto& offsets = verlet_.offsets();
    const auto& partners = verlet_.partners();
    const double* x = state_.position.data();
    if (list_valid_) {
        for (std::size_t i = 0; i < state_.n; ++i) {
            for (std::int32_t p = offsets[i]; p < offsets[i + 1]; ++p) {
                const std::int32_t j = partners[p];
                Vec3 d = vec3_at(x, i) - vec3_at(x, j);
                d[2] = axis_.minimum_image(d[2]);
                const double overlap = state_.radius[i] + state_.radius[j] - d.norm();
                const int a = state_.material[i], b = state_.material[j];
                if (overlap > 0.0)
                    e += model_.pair_energy(a, b, state_.radius[i], state_.radius[j], overlap);
                if (overlap > 0.0 && pair_history_.pairs() == partners.size())  // Mindlin's
                    e += model_.pair_spring_energy(
                        a, b, state_.radius[i], state_.radius[j], overlap,
                        vec3_at(pair_history_.springs(), p).squaredNorm());
            }
        }
    }
    for (std::size_t i = 0; i < state_.n; ++i) {
        const double* xi = x + 3 * i;
        const double ri = state_.radius[i];
        const int a = state_.material[i];
        walls_.for_each([&](const auto& wall, const WallHistory& history) {
            const std::size_t id = wall_index(std::decay_t<decltype(wall)>::kId);
            const double overlap = wall.overlap(xi, ri);
            if (overlap > 0.0) e += model_.wall_normal_energy(a, id, ri, overlap);
            e += model_.wall_spring_energy(a, id, ri, overlap,
                                           vec3_at(history.spring.data(), i).squaredNorm());
        });
        if (mesh_) {  // contact j of the last evaluation holds slot j
            const std::vector<MeshContact> found = mesh_contacts(i);
            const std::size_t wall = wall_index(WallId::kMesh);
            for (std::size_t j = 0; j < found.size(); ++j) {
                e += model_.wall_normal_energy(a, wall, ri, found[j].depth);
                if (j < static_cast<std::size_t>(kMeshSlots))
                    e += model_.wall_spring_energy(
                        a, wall, ri, found[j].depth,
                        vec3_at(state_.mesh_spring.data() + 3 * kMeshSlots * i, j).squaredNorm());
            }
        }
    }
    return e;
}

Vec3 Engine::momentum() const {
    Vec3 p = Vec3::Zero();
    for (std::size_t i = 0; i < state_.n; ++i)
        p += state_.mass[i] * vec3_at(state_.velocity.data(), i);
    return p;
}

Vec3 Engine::angular_momentum() const {
    Vec3 l = Vec3::Zero();
    for (std::size_t i = 0; i < state_.n; ++i) {
        const Vec3 xi = vec3_at(state_.position.data(), i);
        l += state_.mass[i] * xi.cross(vec3_at(state_.velocity.data(), i));
        l += vec3_at(state_.angular_velocity.data(), i) / state_.inv_inertia[i];
    }
    return l;
}

void Engine::set_pair_springs(std::size_t m, const std::int32_t* i, const std::int32_t* j,
                              const double* spring) {
    if (m > 0 && !model_.has_pair_history())
        throw std::invalid_argument("pair springs given, but the contact law keeps none");
    std::vector<Pair> seen(m);
    for (std::size_t k = 0; k < m; ++k) {
        const auto n = static_cast<std::int64_t>(state_.n);
        if (i[k] < 0 || j[k] < 0 || i[k] >= n || j[k] >= n || i[k] == j[k])
            throw std::invalid_argument("pair spring " + std::to_string(k) +
                                        ": particles must be distinct and in [0, N)");
        for (int d = 0; d < 3; ++d)
            if (!std::isfinite(spring[3 * k + d]))
                throw std::invalid_argument("pair spring " + std::to_string(k) + " is not finite");
        seen[k] = {std::min(i[k], j[k]), std::max(i[k], j[k])};
    }
    std::sort(seen.begin(), seen.end(),
              [](const Pair& a, const Pair& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
    for (std::size_t k = 1; k < m; ++k)
        if (seen[k].i == seen[k - 1].i && seen[k].j == seen[k - 1].j)
            throw std::invalid_argument("pair springs: a pair is given twice");
    pair_history_.assign(state_.n, m, i, j, spring);
    // Onto the list in use; otherwise at its next build.
    if (list_valid_)
        pair_history_.carry_over(verlet_.offsets().data(), verlet_.partners().data(), state_.n);
}

std::vector<Pair> Engine::neighbor_pairs() {
    rebuild_list();
    return list_pairs();
}

std::vector<Pair> Engine::list_pairs() {
    if (!list_valid_) rebuild_list();
    std::vector<Pair> out;
    const auto& offsets = verlet_.offsets();
    const auto& partners = verlet_.partners();
    for (std::size_t i = 0; i < state_.n; ++i)
        for (std::int32_t p = offsets[i]; p < offsets[i + 1]; ++p)
            out.push_back({static_cast<std::int32_t>(i), partners[p]});
    return out;
}

std::vector<Pair> Engine::contact_pairs() {
    if (!list_valid_) rebuild_list();
    std::vector<Pair> out;
    const auto& offsets = verlet_.offsets();
    const auto& partners = verlet_.partners();
    const double* x = state_.position.data();
    for (std::size_t i = 0; i < state_.n; ++i) {
        for (std::int32_t p = offsets[i]; p < offsets[i + 1]; ++p) {
            const std::int32_t j = partners[p];
            Vec3 d = vec3_at(x, i) - vec3_at(x, j);
            d[2] = axis_.minimum_image(d[2]);
            const double reach = state_.radius[i] + state_.radius[j];
            if (d.squaredNorm() < reach * reach) out.push_back({static_cast<std::int32_t>(i), j});
        }
    }
    return out;
}

}  // namespace tumbler
