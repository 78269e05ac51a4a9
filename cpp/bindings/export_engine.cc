//! The Engine: setup, the interruptible step loop, and zero-copy views of the state.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <type_traits>
#include <utility>

#include "engine/engine.h"

namespace py = pybind11;

namespace tumbler::bindings {

namespace {

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

//! A read-only numpy view of a SharedArray; the view keeps the storage alive.
template <class T>
py::array view(const SharedArray<T>& a, std::size_t rows, std::size_t cols) {
    auto* keep = new std::shared_ptr<T>(a.owner());
    py::capsule base(keep, [](void* p) { delete static_cast<std::shared_ptr<T>*>(p); });
    std::vector<py::ssize_t> shape, strides;
    shape.push_back(static_cast<py::ssize_t>(rows));
    strides.push_back(static_cast<py::ssize_t>(sizeof(T) * cols));
    if (cols > 1) {
        shape.push_back(static_cast<py::ssize_t>(cols));
        strides.push_back(sizeof(T));
    }
    py::array out(py::dtype::of<T>(), shape, strides, a.data(), base);
    out.attr("setflags")(py::arg("write") = false);
    return out;
}

const double* rows_of(const py::object& obj, std::size_t n, std::size_t cols, const char* name,
                      DoubleArray& holder) {
    if (obj.is_none()) return nullptr;
    holder = DoubleArray::ensure(obj);
    if (!holder) throw py::type_error(std::string(name) + " must be an array of numbers");
    const bool ok = cols == 1
                        ? (holder.ndim() == 1 && static_cast<std::size_t>(holder.shape(0)) == n)
                        : (holder.ndim() == 2 && static_cast<std::size_t>(holder.shape(0)) == n &&
                           static_cast<std::size_t>(holder.shape(1)) == cols);
    if (!ok) {
        throw py::value_error(std::string(name) + " must have shape (" + std::to_string(n) +
                              (cols == 1 ? ",)" : ", " + std::to_string(cols) + ")"));
    }
    return holder.data();
}

void step_interruptible(Engine& e, std::int64_t n) {
    if (n < 0) throw py::value_error("n_steps must be >= 0");
    // Chunks of at most ~1e7 particle-steps (the GIL round trip then costs nothing, and the
    // extra kick pass of each call's first step, Engine::step, stays below 1 % on large beds)
    // and, as measured on the previous chunk, of about half a second: Ctrl-C answers within
    // about that on any machine, with any thread count. The first chunk is sized by the speed
    // of the last chunk run (by any engine: the GIL serialises this), or is one step when none
    // ran yet: a step may take long on a machine whose cores are busy. Chunks at most double.
    // The results do not depend on how the steps are split into calls.
    const std::int64_t n_particles = std::max<std::int64_t>(1, e.state().n);
    const std::int64_t most = std::max<std::int64_t>(1, 10000000 / n_particles);
    constexpr double kChunkSeconds = 0.5;
    static double seconds_per_particle_step = 0.0;  // of the last chunk; 0: not known
    std::int64_t chunk = 1;
    if (seconds_per_particle_step > 0.0) {
        const double aim = kChunkSeconds / (seconds_per_particle_step * n_particles);
        chunk = std::clamp<std::int64_t>(
            static_cast<std::int64_t>(std::min(aim, static_cast<double>(most))), 1, most);
    }
    for (std::int64_t done = 0; done < n;) {
        const std::int64_t k = std::min(chunk, n - done);
        const auto start = std::chrono::steady_clock::now();
        {
            py::gil_scoped_release release;
            e.step(k);
        }
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        done += k;
        if (seconds > 0.0)
            seconds_per_particle_step = seconds / static_cast<double>(k * n_particles);
        if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        const double aim = seconds > 0.0 ? kChunkSeconds * static_cast<double>(k) / seconds
                                         : static_cast<double>(most);
        chunk = std::clamp<std::int64_t>(
            static_cast<std::int64_t>(std::min(aim, static_cast<double>(most))), 1,
            std::max<std::int64_t>(1, std::min(most, 2 * k)));
    }
}

py::array pairs_array(const std::vector<Pair>& pairs) {
    py::array_t<std::int32_t> out({static_cast<py::ssize_t>(pairs.size()), py::ssize_t{2}});
    auto a = out.mutable_unchecked<2>();
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        a(k, 0) = pairs[k].i;
        a(k, 1) = pairs[k].j;
    }
    return out;
}

void set_rows(Engine& e, const py::object& values, SharedArray<double>& target, const char* name,
              std::size_t cols = 3) {
    DoubleArray holder;
    const double* data = rows_of(values, e.state().n, cols, name, holder);
    if (data == nullptr) throw py::type_error(std::string(name) + " must not be None");
    for (std::size_t k = 0; k < cols * e.state().n; ++k) {
        if (!std::isfinite(data[k])) {
            throw py::value_error(std::string(name) + "[" + std::to_string(k / cols) +
                                  "] must be finite");
        }
    }
    std::copy(data, data + cols * e.state().n, target.data());
}

//! The mesh wall's vertices, (T, 3, 3) [m].
std::pair<std::size_t, const double*> triangles_of(const py::object& obj, DoubleArray& holder) {
    holder = DoubleArray::ensure(obj);
    if (!holder || holder.ndim() != 3 || holder.shape(1) != 3 || holder.shape(2) != 3)
        throw py::value_error("mesh triangles must be an array of shape (T, 3, 3) [m]");
    return {static_cast<std::size_t>(holder.shape(0)), holder.data()};
}

py::dict contact_dict(const MeshContact& c) {
    static const char* features[] = {"face", "edge", "vertex"};
    py::dict d;
    d["point"] = py::make_tuple(c.point[0], c.point[1], c.point[2]);
    d["normal"] = py::make_tuple(c.normal[0], c.normal[1], c.normal[2]);
    d["depth"] = c.depth;
    d["triangle"] = c.triangle;
    d["feature"] = features[static_cast<int>(c.feature)];
    d["feature_id"] = c.feature_id;
    return d;
}

void set_int64(Engine& e, const py::object& values, SharedArray<std::int64_t>& target,
               const char* name) {
    auto a = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(values);
    if (!a || a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != e.state().n)
        throw py::value_error(std::string(name) + " must have shape (" +
                              std::to_string(e.state().n) + ",)");
    std::copy(a.data(), a.data() + a.shape(0), target.data());
}

py::tuple vec(const Vec3& v) { return py::make_tuple(v[0], v[1], v[2]); }

}  // namespace

void export_engine(py::module_& m) {
    py::register_exception<SimulationError>(m, "SimulationError", PyExc_RuntimeError);

    py::class_<Engine> engine(m, "Engine");
    engine
        .def(py::init([](double radius, double length, double omega, bool end_walls,
                         const ContactParams& contact, std::array<double, 3> gravity, double skin,
                         double dt_fraction, double max_overlap_fraction, int threads,
                         std::int64_t sort_every, bool adaptive_threads) {
                 DrumGeometry d{radius, length, omega, end_walls};
                 EngineOptions o{skin,    dt_fraction, max_overlap_fraction,
                                 threads, sort_every,  adaptive_threads};
                 return std::make_unique<Engine>(d, contact,
                                                 Vec3(gravity[0], gravity[1], gravity[2]), o);
             }),
             py::arg("radius"), py::arg("length"), py::arg("omega"), py::arg("end_walls"),
             py::arg("contact"), py::arg("gravity"), py::arg("skin") = -1.0,
             py::arg("dt_fraction") = defaults::kDtFraction,
             py::arg("max_overlap_fraction") = defaults::kMaxOverlapFraction,
             py::arg("threads") = 1, py::arg("sort_every") = 0, py::arg("adaptive_threads") = true)
        .def(
            "add_particles",
            [](Engine& e, const py::object& positions, const py::object& radii,
               const py::object& species, const py::object& density, const py::object& velocities,
               const py::object& angular_velocities, const py::object& material) {
                DoubleArray r_holder, x_holder, d_holder, v_holder, w_holder;
                r_holder = DoubleArray::ensure(radii);
                if (!r_holder || r_holder.ndim() != 1)
                    throw py::value_error("radii must be a 1-d array of numbers");
                const std::size_t n = static_cast<std::size_t>(r_holder.shape(0));
                const double* x = rows_of(positions, n, 3, "positions", x_holder);
                const double* d = rows_of(density, n, 1, "density", d_holder);
                const double* v = rows_of(velocities, n, 3, "velocities", v_holder);
                const double* w = rows_of(angular_velocities, n, 3, "angular_velocities", w_holder);
                if (x == nullptr || d == nullptr)
                    throw py::type_error("positions and density are required");
                auto s =
                    py::array_t<std::int32_t, py::array::c_style | py::array::forcecast>::ensure(
                        species);
                if (!s || s.ndim() != 1 || static_cast<std::size_t>(s.shape(0)) != n)
                    throw py::value_error("species must have shape (" + std::to_string(n) + ",)");
                py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> mat;
                if (!material.is_none()) {
                    mat = py::array_t<std::int32_t,
                                      py::array::c_style | py::array::forcecast>::ensure(material);
                    if (!mat || mat.ndim() != 1 || static_cast<std::size_t>(mat.shape(0)) != n)
                        throw py::value_error("material must have shape (" + std::to_string(n) +
                                              ",)");
                }
                e.add_particles(n, x, r_holder.data(), s.data(), d, v, w,
                                material.is_none() ? nullptr : mat.data());
            },
            py::arg("positions"), py::arg("radii"), py::arg("species"), py::arg("density"),
            py::arg("velocities") = py::none(), py::arg("angular_velocities") = py::none(),
            py::arg("material") = py::none())
        .def("step", &step_interruptible, py::arg("n_steps"))
        .def("set_contact_params", &Engine::set_contact_params)
        .def("set_materials", &Engine::set_materials, py::arg("materials"))
        .def("clear_materials", &Engine::clear_materials)
        .def_property_readonly("materials", [](const Engine& e) { return e.materials(); })
        .def_property_readonly("has_materials", &Engine::has_materials)
        .def("set_dt", &Engine::set_dt)
        .def("use_automatic_dt", &Engine::use_automatic_dt)
        .def("set_omega", &Engine::set_omega)
        .def("set_gravity",
             [](Engine& e, std::array<double, 3> g) { e.set_gravity(Vec3(g[0], g[1], g[2])); })
        .def("set_time", &Engine::set_time)
        .def("set_velocities",
             [](Engine& e, const py::object& v) {
                 set_rows(e, v, e.mutable_state().velocity, "velocities");
             })
        .def("set_angular_velocities",
             [](Engine& e, const py::object& w) {
                 set_rows(e, w, e.mutable_state().angular_velocity, "angular_velocities");
             })
        .def("set_wall_springs",
             [](Engine& e, const py::object& cylinder, const py::object& end0,
                const py::object& end1) {
                 set_rows(e, cylinder, e.wall_springs(WallId::kCylinder), "cylinder wall springs");
                 set_rows(e, end0, e.wall_springs(WallId::kEndLow), "end wall springs (z = -L/2)");
                 set_rows(e, end1, e.wall_springs(WallId::kEndHigh), "end wall springs (z = +L/2)");
             })
        .def(
            "set_pair_springs",
            [](Engine& e, const py::object& pairs, const py::object& springs) {
                auto ij =
                    py::array_t<std::int32_t, py::array::c_style | py::array::forcecast>::ensure(
                        pairs);
                DoubleArray s = DoubleArray::ensure(springs);
                if (!ij || ij.ndim() != 2 || ij.shape(1) != 2)
                    throw py::value_error("pair spring pairs must have shape (m, 2)");
                const std::size_t m = static_cast<std::size_t>(ij.shape(0));
                if (!s || s.ndim() != 2 || static_cast<std::size_t>(s.shape(0)) != m ||
                    s.shape(1) != 3)
                    throw py::value_error("pair springs must have shape (" + std::to_string(m) +
                                          ", 3)");
                std::vector<std::int32_t> i(m), j(m);
                for (std::size_t k = 0; k < m; ++k) {
                    i[k] = ij.data()[2 * k];
                    j[k] = ij.data()[2 * k + 1];
                }
                e.set_pair_springs(m, i.data(), j.data(), s.data());
            },
            py::arg("pairs"), py::arg("springs"))
        .def("set_images",
             [](Engine& e, const py::object& images) {
                 set_int64(e, images, e.mutable_state().image, "images");
             })
        .def("set_ids",
             [](Engine& e, const py::object& ids) {
                 set_int64(e, ids, e.mutable_state().id, "ids");
             })
        .def("restore_forces",
             [](Engine& e, const py::object& forces, const py::object& torques) {
                 DoubleArray fh, th;
                 const double* f = rows_of(forces, e.state().n, 3, "forces", fh);
                 const double* t = rows_of(torques, e.state().n, 3, "torques", th);
                 if (!f || !t) throw py::type_error("forces and torques are required");
                 e.restore_forces(f, t);
             })
        .def_property_readonly("n_particles", [](const Engine& e) { return e.state().n; })
        .def_property_readonly("time", &Engine::time)
        .def_property_readonly("step_count", &Engine::step_count)
        .def_property_readonly("dt", &Engine::dt)
        .def_property_readonly("dt_is_automatic", &Engine::dt_is_automatic)
        .def_property_readonly("skin", &Engine::skin)
        .def_property_readonly("omega", [](const Engine& e) { return e.drum().omega; })
        .def_property_readonly("gravity", [](const Engine& e) { return vec(e.gravity()); })
        .def_property_readonly("contact", [](const Engine& e) { return e.contact(); })
        .def_property_readonly("neighbor_builds", &Engine::neighbor_builds)
        .def(
            "phase_times",
            [](const Engine& e) {
                const auto& p = e.phase_times();
                py::dict d;
                d["first_kick"] = p.first_kick;
                d["neighbor"] = p.neighbor;
                d["pass"] = p.pass;
                d["sync"] = p.sync;
                d["steps"] = p.steps;
                return d;
            },
            "Seconds per step-loop phase since the last reset (worker 0's clock): a run's first "
            "kick, neighbour-list rebuilds, the fused pass (pair forces, walls, integration), "
            "the barrier at the end of a step (waits for earlier workers count in the pass).")
        .def(
            "worker_busy",
            [](const Engine& e) {
                py::list out;
                for (std::size_t t = 0; t < e.n_workers(); ++t) {
                    const double* b = e.worker_busy(t);
                    py::dict d;
                    d["first_kick"] = b[0];
                    d["pairs"] = b[1];
                    d["walls"] = b[2];
                    d["integration"] = b[3];
                    d["first"] = e.worker_first(t);
                    d["last"] = e.worker_last(t);
                    d["list_pairs"] = e.worker_list_pairs(t);
                    out.append(d);
                }
                return out;
            },
            "Per worker: busy seconds by phase since the last reset (waits excluded; pairs, "
            "walls and integration share one pass, split by their cycle counts), and its "
            "particles [first, last) and Verlet list pairs.")
        .def_property_readonly("steps_single_thread", &Engine::steps_single_thread,
                               "Steps run on one OS thread (the team was slower) since the reset.")
        .def_property_readonly("steps_full_team", &Engine::steps_full_team)
        .def("reset_phase_times", &Engine::reset_phase_times)
        .def("contact_time", &Engine::contact_time)
        .def("max_safe_dt", &Engine::max_safe_dt)
        .def("kinetic_energy", &Engine::kinetic_energy)
        .def("potential_energy", &Engine::potential_energy)
        .def("elastic_energy", &Engine::elastic_energy)
        .def("momentum", [](const Engine& e) { return vec(e.momentum()); })
        .def("angular_momentum", [](const Engine& e) { return vec(e.angular_momentum()); })
        .def("neighbor_pairs", [](Engine& e) { return pairs_array(e.neighbor_pairs()); })
        .def(
            "list_pairs", [](Engine& e) { return pairs_array(e.list_pairs()); },
            "Pairs of the Verlet list in use, as of its last build (no rebuild).")
        .def("contact_pairs", [](Engine& e) { return pairs_array(e.contact_pairs()); })
        .def_property_readonly(
            "wall_springs",
            [](Engine& e) { return view(e.wall_springs(WallId::kCylinder), e.state().n, 3); })
        .def_property_readonly("pair_springs",
                               [](const Engine& e) {
                                   // Copies: (m, 2) pairs i < j and (m, 3) springs [m].
                                   std::vector<std::int32_t> i, j;
                                   std::vector<double> s;
                                   e.pair_springs(i, j, s);
                                   const auto m = static_cast<py::ssize_t>(i.size());
                                   py::array_t<std::int32_t> ij({m, py::ssize_t{2}});
                                   py::array_t<double> out({m, py::ssize_t{3}});
                                   for (py::ssize_t k = 0; k < m; ++k) {
                                       ij.mutable_at(k, 0) = i[k];
                                       ij.mutable_at(k, 1) = j[k];
                                       for (int d = 0; d < 3; ++d)
                                           out.mutable_at(k, d) = s[3 * k + d];
                                   }
                                   return py::make_tuple(ij, out);
                               })
        .def_property_readonly("end_wall_springs",
                               [](Engine& e) {
                                   return py::make_tuple(
                                       view(e.wall_springs(WallId::kEndLow), e.state().n, 3),
                                       view(e.wall_springs(WallId::kEndHigh), e.state().n, 3));
                               })
        .def(
            "set_mesh",
            [](Engine& e, const py::object& triangles, bool follows_drum, double omega,
               const std::array<double, 3>& velocity, int wall_material) {
                DoubleArray holder;
                const auto [n, data] = triangles_of(triangles, holder);
                e.set_mesh(n, data, follows_drum, omega,
                           Vec3(velocity[0], velocity[1], velocity[2]), wall_material);
            },
            py::arg("triangles"), py::arg("follows_drum") = true, py::arg("omega") = 0.0,
            py::arg("velocity") = std::array<double, 3>{0.0, 0.0, 0.0},
            py::arg("wall_material") = -1,
            "The mesh wall: triangles (T, 3, 3) [m] in the drum's frame, turning with the drum "
            "(follows_drum) or at omega [rad/s] about z, moving at velocity [m/s]; wall_material "
            "in the pair table (-1: the cylinder's).")
        .def("clear_mesh", &Engine::clear_mesh)
        .def_property_readonly("has_mesh", [](const Engine& e) { return e.mesh() != nullptr; })
        .def_property_readonly(
            "mesh_info",
            [](const Engine& e) -> py::object {
                const MeshWall* w = e.mesh();
                if (!w) return py::none();
                const TriangleMesh& m = w->mesh();
                py::dict d;
                d["triangles"] = m.size();
                d["vertices"] = m.n_vertices();
                d["edges"] = m.n_edges();
                d["boundary_edges"] = m.n_boundary_edges();
                d["grid_cells"] = m.n_cells();
                d["grid_entries"] = m.n_listed();
                d["grid_radius"] = m.grid_radius();
                d["follows_drum"] = w->follows_drum();
                d["omega"] = w->omega();
                d["velocity"] =
                    py::make_tuple(w->velocity()[0], w->velocity()[1], w->velocity()[2]);
                d["wall_material"] = e.materials().mesh_material();
                d["lower"] = py::make_tuple(m.lower()[0], m.lower()[1], m.lower()[2]);
                d["upper"] = py::make_tuple(m.upper()[0], m.upper()[1], m.upper()[2]);
                return d;
            },
            "The mesh wall's size, grid and motion (None without a mesh).")
        .def_property_readonly("mesh_pose",
                               [](const Engine& e) {
                                   const MeshPose& p = e.mesh_pose();
                                   return py::make_tuple(
                                       p.angle, py::make_tuple(p.shift[0], p.shift[1], p.shift[2]));
                               })
        .def(
            "set_mesh_pose",
            [](Engine& e, double angle, const std::array<double, 3>& shift) {
                e.set_mesh_pose(MeshPose{angle, Vec3(shift[0], shift[1], shift[2])});
            },
            py::arg("angle"), py::arg("shift"),
            "The mesh's pose (a checkpoint's): turned by angle [rad] about z, moved by shift [m].")
        .def_property_readonly("mesh_contacts_dropped", &Engine::mesh_contacts_dropped)
        .def(
            "mesh_contacts",
            [](const Engine& e, std::size_t i) {
                py::list out;
                for (const MeshContact& c : e.mesh_contacts(i)) out.append(contact_dict(c));
                return out;
            },
            py::arg("i"),
            "Particle i's contacts with the mesh now (lab frame): point, normal, depth [m], "
            "triangle, feature (face, edge, vertex), feature_id.")
        .def(
            "mesh_depths",
            [](const Engine& e, const py::object& centres, const py::object& radii) {
                DoubleArray xh = DoubleArray::ensure(centres), rh = DoubleArray::ensure(radii);
                if (!xh || xh.ndim() != 2 || xh.shape(1) != 3)
                    throw py::value_error("centres must have shape (n, 3) [m]");
                const auto n = static_cast<std::size_t>(xh.shape(0));
                if (!rh || rh.ndim() != 1 || static_cast<std::size_t>(rh.shape(0)) != n)
                    throw py::value_error("radii must have shape (" + std::to_string(n) + ",)");
                py::array_t<double> out(static_cast<py::ssize_t>(n));
                e.mesh_depths(n, xh.data(), rh.data(), out.mutable_data());
                return out;
            },
            py::arg("centres"), py::arg("radii"),
            "The deepest overlap [m] of each of n spheres (not the run's particles) with the "
            "mesh now; 0 where a sphere touches none.")
        .def(
            "set_particle_field",
            [](Engine& e, const std::string& name, const py::object& values) {
                // Fields a checkpoint restores by copy; the others are set by add_particles
                // (validated) or derived, or restored by their own setters (restore_forces).
                static const char* by_copy[] = {"velocity", "angular_velocity", "mesh_normal",
                                                "mesh_spring"};
                bool found = false;
                for (const char* f : by_copy) found = found || name == f;
                if (!found)
                    throw py::value_error("particle field " + name +
                                          " cannot be set by copy (set_particle_field takes "
                                          "velocity, angular_velocity, mesh_normal, mesh_spring)");
                ParticleState& state = e.mutable_state();
                state.for_each_field([&](const FieldInfo& info, auto& array) {
                    using T = std::decay_t<decltype(*array.data())>;
                    if constexpr (std::is_same_v<T, double>) {
                        if (name == info.name)
                            set_rows(e, values, array, info.name,
                                     static_cast<std::size_t>(info.components));
                    }
                });
            },
            py::arg("name"), py::arg("values"),
            "Copy values (N, components) into a per-particle field of the engine.");
    // One read-only numpy view per per-particle field, from its declaration
    // (ParticleState::for_each_field), and the declarations themselves.
    py::list fields;
    ParticleState().for_each_field([&](const FieldInfo& info, const auto& array) {
        using T = std::decay_t<decltype(*array.data())>;
        const std::string name = info.name;
        const auto columns = static_cast<std::size_t>(info.components);
        engine.def_property_readonly(info.view_name, [name, columns](const Engine& e) {
            py::array out;
            e.state().for_each_field([&](const FieldInfo& f, const auto& a) {
                if (name == f.name) out = view(a, e.state().n, columns);
            });
            return out;
        });
        const char* roles[] = {"state", "evaluation", "derived"};
        py::dict d;
        d["name"] = info.name;
        d["view"] = info.view_name;
        d["components"] = info.components;
        d["role"] = roles[static_cast<int>(info.role)];
        d["dtype"] = py::dtype::of<T>();
        fields.append(d);
    });
    m.def(
        "particle_fields", [fields]() { return fields; },
        "Every per-particle field of the engine: name, the Engine's view, components, role "
        "(state, evaluation, derived) and dtype.");
}

}  // namespace tumbler::bindings
