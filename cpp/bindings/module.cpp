// The one pybind11 translation unit of pcsim: thin wrappers over the C++ core.
// The solve runs with the GIL released; Python is only called back at output times.
#include <algorithm>

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "pcsim/busbar/busbar.hpp"
#include "pcsim/loads/moving_loads.hpp"
#include "pcsim/multibody/system.hpp"
#include "pcsim/solver/integrator.hpp"
#include "pcsim/tire/ua_tire.hpp"
#include "pcsim/track/girders.hpp"

namespace py = pybind11;
using namespace pcsim;

namespace {

py::dict stats_dict(const SolverStats& s) {
  py::dict d;
  d["steps"] = s.steps;
  d["residual_evals"] = s.residual_evals;
  d["jacobian_evals"] = s.jacobian_evals;
  d["jacobian_fresh"] = s.jacobian_fresh;  // evaluations of the partials (the rest re-formed)
  d["nonlinear_iterations"] = s.nonlinear_iterations;
  d["nonlinear_failures"] = s.nonlinear_failures;
  d["error_test_failures"] = s.error_test_failures;
  d["linear_setups"] = s.linear_setups;
  d["linear_solves"] = s.linear_solves;
  d["klu_symbolic"] = s.klu_symbolic;
  d["klu_numeric"] = s.klu_numeric;
  d["klu_pivoting"] = s.klu_pivoting;
  d["lu_nnz"] = s.lu_nnz;
  d["eliminated_rows"] = s.eliminated_rows;
  d["klu_ordering"] = s.klu_ordering;
  d["root_returns"] = s.root_returns;
  d["reinits"] = s.reinits;
  d["scheduled_events"] = s.scheduled_events;
  d["event_restart_retries"] = s.event_restart_retries;
  d["static_iterations"] = s.static_iterations;
  d["last_order"] = s.last_order;
  d["last_step"] = s.last_step;
  d["wall_total"] = s.wall_total;
  d["wall_residual"] = s.wall_residual;
  d["wall_jacobian"] = s.wall_jacobian;
  d["wall_linear_setup"] = s.wall_linear_setup;
  d["wall_linear_solve"] = s.wall_linear_solve;
  d["wall_static"] = s.wall_static;
  if (!s.order_steps.empty()) {  // SolverOptions::step_report
    py::dict groups;  // most first
    for (const auto& [name, steps] : s.step_groups) groups[py::str(name)] = steps;
    d["step_groups"] = groups;
    d["order_steps"] = s.order_steps;
  }
  d["n_unknowns"] = s.n_unknowns;
  d["jacobian_nnz"] = s.jacobian_nnz;
  return d;
}

template <class T>
py::array_t<T> to_array(const std::vector<T>& v) {
  return py::array_t<T>(static_cast<py::ssize_t>(v.size()), v.data());
}

// CSC arrays (data, indices, indptr) for scipy.sparse.csc_matrix((data, indices, indptr)).
py::tuple csc_tuple(const CscPattern& p, const std::vector<double>& values) {
  return py::make_tuple(to_array(values), to_array(p.rowidx()), to_array(p.colptr()));
}

const double* vec_ptr(const py::array_t<double, py::array::c_style | py::array::forcecast>& a,
                      Index n, const char* what) {
  if (a.ndim() != 1 || a.shape(0) != n)
    throw py::value_error(std::string(what) + ": expected a vector of length " + std::to_string(n));
  return a.data();
}

using Vec = py::array_t<double, py::array::c_style | py::array::forcecast>;

// Keeps a MarkerContact alive inside the model (a component without unknowns).
struct MarkerContactHolder : Component {
  MarkerContactHolder(std::string name, const mb::MultibodySystem& s, mb::Marker m, double x0,
                      double v)
      : Component(std::move(name)), point(s, m, x0, v) {}
  Index size() const override { return 0; }
  mb::MarkerContact point;
};

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "pcsim C++ core: busbar FE, moving loads, IDA+KLU integrator";
  m.attr("__version__") = PCSIM_VERSION;

  py::enum_<BeamEnd>(m, "BeamEnd")
      .value("free", BeamEnd::Free)
      .value("pinned", BeamEnd::Pinned)
      .value("clamped", BeamEnd::Clamped);

  py::class_<BusbarSupport>(m, "BusbarSupport")
      .def(py::init<>())
      .def_readwrite("x", &BusbarSupport::x)
      .def_readwrite("stiffness", &BusbarSupport::stiffness)
      .def_readwrite("damping", &BusbarSupport::damping)
      .def_readwrite("mass", &BusbarSupport::mass)
      .def_readwrite("rotational_stiffness", &BusbarSupport::rotational_stiffness)
      .def_readwrite("rigid", &BusbarSupport::rigid);

  py::class_<BusbarWindow>(m, "BusbarWindow")
      .def(py::init<>())
      .def_readwrite("enabled", &BusbarWindow::enabled)
      .def_readwrite("x0", &BusbarWindow::x0)
      .def_readwrite("speed", &BusbarWindow::speed)
      .def_readwrite("start", &BusbarWindow::start)
      .def_readwrite("shift_length", &BusbarWindow::shift_length)
      .def_readwrite("lag", &BusbarWindow::lag)
      .def_readwrite("max_shifts", &BusbarWindow::max_shifts)
      .def_readwrite("sponge_back", &BusbarWindow::sponge_back)
      .def_readwrite("sponge_front", &BusbarWindow::sponge_front)
      .def_readwrite("sponge_damping", &BusbarWindow::sponge_damping)
      .def_readwrite("static_end_length", &BusbarWindow::static_end_length)
      .def_readwrite("line_length", &BusbarWindow::line_length);

  py::class_<BracketLine>(m, "BracketLine")
      .def(py::init<>())
      .def_readwrite("x0", &BracketLine::x0)
      .def_readwrite("dx", &BracketLine::dx)
      .def_readwrite("y", &BracketLine::y)
      .def("value", &BracketLine::value)
      .def("slope", &BracketLine::slope);

  py::class_<BusbarModes>(m, "BusbarModes")
      .def(py::init<>())
      .def_readwrite("omega", &BusbarModes::omega)
      .def_readwrite("damping", &BusbarModes::damping)
      .def_readwrite("shapes", &BusbarModes::shapes)
      .def_readwrite("static_y", &BusbarModes::static_y)
      .def_readwrite("flexibility", &BusbarModes::flexibility)
      .def_readwrite("quasi_static", &BusbarModes::quasi_static)
      .def_readwrite("exact_jacobian", &BusbarModes::exact_jacobian);

  py::class_<BusbarParams>(m, "BusbarParams")
      .def(py::init<>())
      .def_readwrite("node_x", &BusbarParams::node_x)
      .def_readwrite("EI", &BusbarParams::EI)
      .def_readwrite("mass_per_length", &BusbarParams::mass_per_length)
      .def_readwrite("rayleigh_alpha", &BusbarParams::rayleigh_alpha)
      .def_readwrite("rayleigh_beta", &BusbarParams::rayleigh_beta)
      .def_readwrite("left_end", &BusbarParams::left_end)
      .def_readwrite("right_end", &BusbarParams::right_end)
      .def_readwrite("supports", &BusbarParams::supports)
      .def_readwrite("probes", &BusbarParams::probes)
      .def_readwrite("window", &BusbarParams::window)
      .def_readwrite("brackets", &BusbarParams::brackets)
      .def_readwrite("modes", &BusbarParams::modes);

  py::class_<OscillatorParams>(m, "OscillatorParams")
      .def(py::init<>())
      .def_readwrite("masses", &OscillatorParams::masses)
      .def_readwrite("stiffness", &OscillatorParams::stiffness)
      .def_readwrite("damping", &OscillatorParams::damping)
      .def_readwrite("static_force", &OscillatorParams::static_force)
      .def_readwrite("x0", &OscillatorParams::x0)
      .def_readwrite("speed", &OscillatorParams::speed);

  py::class_<ContactParams>(m, "ContactParams")
      .def(py::init<>())
      .def_readwrite("stiffness", &ContactParams::stiffness)
      .def_readwrite("damping", &ContactParams::damping)
      .def_readwrite("gap0", &ContactParams::gap0);

  py::class_<Component>(m, "Component")
      .def_property_readonly("name", &Component::name)
      .def_property_readonly("offset", &Component::offset)
      .def_property_readonly("size", &Component::size);
  py::class_<Busbar, Component>(m, "Busbar")
      .def_property_readonly("n_free", &Busbar::n_free)
      .def_property_readonly("n_nodes", &Busbar::n_nodes)
      .def_property_readonly("n_modes", &Busbar::n_modes, "modal form: its modes (0: the FE form)")
      .def("y_index", &Busbar::y_index, "global index of nodal dof d = 2*node + {0: v, 1: theta}, -1 if fixed")
      .def("v_index", &Busbar::v_index)
      .def("fixed_value", &Busbar::fixed_value,
           "value of a fixed nodal dof d: 0, or its bracket's position/slope")
      .def_property_readonly("origin", &Busbar::origin)
      .def_property_readonly("shifts", &Busbar::shifts)
      .def("interior_static_end_stiffness", &Busbar::interior_static_end_stiffness,
           py::arg("front"),
           "2 x 2 stiffness (row-major, on the end node's v, theta) of a window's static end "
           "at its full length: what the windowed modal form's modes are computed with")
      .def("deflection", [](const Busbar& b, double x, const Vec& y) {
        return b.deflection(x, y.data());
      });
  py::class_<GirderTire>(m, "GirderTire")
      .def(py::init<>())
      .def_readwrite("tire", &GirderTire::tire)
      .def_readwrite("plane", &GirderTire::plane)
      .def_readwrite("sign", &GirderTire::sign)
      .def_readwrite("x0", &GirderTire::x0)
      .def_readwrite("speed", &GirderTire::speed);
  py::class_<GirderCoupling, Component>(m, "GirderCoupling");
  py::class_<Oscillator, Component>(m, "Oscillator");
  py::class_<PenaltyContact, Component>(m, "PenaltyContact");
  py::class_<MovingForce, Component>(m, "MovingForce");

  // ---- rigid multibody
  py::enum_<mb::JointType>(m, "JointType")
      .value("spherical", mb::JointType::Spherical)
      .value("revolute", mb::JointType::Revolute)
      .value("point_in_plane", mb::JointType::PointInPlane)
      .value("fixed", mb::JointType::Fixed)
      .value("prismatic", mb::JointType::Prismatic)
      .value("prescribed", mb::JointType::Prescribed)
      .value("driven", mb::JointType::Driven)
      .value("rotor", mb::JointType::Rotor);
  m.attr("GROUND") = mb::kGround;
  m.attr("MAX_MODES") = mb::kMaxModes;
  m.attr("LOAD_CASES") = mb::kLoadCases;
  py::class_<mb::Marker>(m, "Marker")
      .def(py::init<>())
      .def(py::init([](int body, std::array<double, 3> s, int node) { return mb::Marker{body, s, node}; }),
           py::arg("body"), py::arg("s") = std::array<double, 3>{0, 0, 0}, py::arg("node") = -1)
      .def_readwrite("body", &mb::Marker::body)
      .def_readwrite("s", &mb::Marker::s)
      .def_readwrite("node", &mb::Marker::node);
  py::class_<mb::FlexibleData>(m, "FlexibleData")
      .def(py::init<>())
      .def(py::init([](int nf, const Vec& pm, const Vec& px, const Vec& pphi, const Vec& nx,
                       const Vec& nphi, const Vec& npsi, const Vec& ninertia, const Vec& K,
                       const Vec& D) {
        // arrays as built by pcsim.flexible: shapes (np,), (np,3), (np,3,nf), (nn,3),
        // (nn,3,nf), (nn,3,nf), (nn,3,3), (nf,nf), (nf,nf); checked by add_body
        mb::FlexibleData f;
        f.n_modes = nf;
        auto flat = [](const Vec& a) { return std::vector<double>(a.data(), a.data() + a.size()); };
        auto v3 = [](const Vec& a) {
          std::vector<mb::V3<double>> v(a.size() / 3);
          for (size_t k = 0; k < v.size(); ++k) v[k] = {a.data()[3 * k], a.data()[3 * k + 1], a.data()[3 * k + 2]};
          return v;
        };
        f.point_mass = flat(pm);
        f.point_x = v3(px);
        f.point_phi = flat(pphi);
        f.node_x = v3(nx);
        f.node_phi = flat(nphi);
        f.node_psi = flat(npsi);
        f.node_inertia.resize(ninertia.size() / 9);
        for (size_t k = 0; k < f.node_inertia.size(); ++k)
          std::copy(ninertia.data() + 9 * k, ninertia.data() + 9 * k + 9, f.node_inertia[k].begin());
        f.stiffness = flat(K);
        f.damping = flat(D);
        return f;
      }), py::arg("n_modes"), py::arg("point_mass"), py::arg("point_x"), py::arg("point_phi"),
          py::arg("node_x"), py::arg("node_phi"), py::arg("node_psi"), py::arg("node_inertia"),
          py::arg("stiffness"), py::arg("damping"))
      .def_readwrite("n_modes", &mb::FlexibleData::n_modes)
      .def_readwrite("q0", &mb::FlexibleData::q0)
      .def_readwrite("u0", &mb::FlexibleData::u0)
      .def_property("geometric", [](const mb::FlexibleData& f) {
        const py::ssize_t nf = f.n_modes;
        py::array_t<double> a({f.geometric.empty() ? py::ssize_t(0) : py::ssize_t(mb::kLoadCases), nf, nf});
        std::copy(f.geometric.begin(), f.geometric.end(), a.mutable_data());
        return a;
      }, [](mb::FlexibleData& f, const Vec& a) {
        // (LOAD_CASES, n_modes, n_modes) or empty; the size is checked by add_body
        f.geometric.assign(a.data(), a.data() + a.size());
      }, "geometric stiffness of the unit inertia-load cases, (LOAD_CASES, n_modes, n_modes)")
      .def_property_readonly("n_points", [](const mb::FlexibleData& f) { return f.point_mass.size(); })
      .def_property_readonly("n_nodes", [](const mb::FlexibleData& f) { return f.node_x.size(); });
  py::class_<mb::BodyParams>(m, "BodyParams")
      .def(py::init<>())
      .def_readwrite("name", &mb::BodyParams::name)
      .def_readwrite("mass", &mb::BodyParams::mass)
      .def_readwrite("inertia", &mb::BodyParams::inertia)
      .def_readwrite("r0", &mb::BodyParams::r0)
      .def_readwrite("p0", &mb::BodyParams::p0)
      .def_readwrite("v0", &mb::BodyParams::v0)
      .def_readwrite("w0", &mb::BodyParams::w0)
      .def_readwrite("flex", &mb::BodyParams::flex);
  py::class_<mb::TireParams>(m, "TireParams")
      .def(py::init<>())
      .def_readwrite("name", &mb::TireParams::name)
      .def_readwrite("wheel", &mb::TireParams::wheel)
      .def_readwrite("axis", &mb::TireParams::axis)
      .def_readwrite("normal", &mb::TireParams::normal)
      .def_readwrite("track", &mb::TireParams::track)
      .def_readwrite("surface", &mb::TireParams::surface)
      .def_readwrite("profile", &mb::TireParams::profile)
      .def_readwrite("profile_shift", &mb::TireParams::profile_shift)
      .def_readwrite("law", &mb::TireParams::law);
  py::class_<mb::SensorParams>(m, "SensorParams")
      .def(py::init<>())
      .def(py::init([](std::string name, const mb::Marker& at) { return mb::SensorParams{std::move(name), at}; }),
           py::arg("name"), py::arg("at"))
      .def_readwrite("name", &mb::SensorParams::name)
      .def_readwrite("at", &mb::SensorParams::at);
  py::class_<mb::JointParams>(m, "JointParams")
      .def(py::init<>())
      .def_readwrite("name", &mb::JointParams::name)
      .def_readwrite("type", &mb::JointParams::type)
      .def_readwrite("i", &mb::JointParams::i)
      .def_readwrite("j", &mb::JointParams::j)
      .def_readwrite("axis_i", &mb::JointParams::axis_i)
      .def_readwrite("axis_j", &mb::JointParams::axis_j)
      .def_readwrite("rel_orientation", &mb::JointParams::rel_orientation)
      .def_readwrite("amplitude", &mb::JointParams::amplitude)
      .def_readwrite("frequency", &mb::JointParams::frequency)
      .def_readwrite("phase", &mb::JointParams::phase)
      .def_readwrite("offset", &mb::JointParams::offset)
      .def_readwrite("speed", &mb::JointParams::speed)
      .def_readwrite("ramp_time", &mb::JointParams::ramp_time);
  py::class_<mb::ForceParams>(m, "ForceParams")
      .def(py::init<>())
      .def_readwrite("name", &mb::ForceParams::name)
      .def_readwrite("i", &mb::ForceParams::i)
      .def_readwrite("j", &mb::ForceParams::j)
      .def_readwrite("stiffness", &mb::ForceParams::stiffness)
      .def_readwrite("damping", &mb::ForceParams::damping)
      .def_readwrite("free_length", &mb::ForceParams::free_length)
      .def_readwrite("preload", &mb::ForceParams::preload)
      .def_readwrite("point_force", &mb::ForceParams::point_force)
      .def_readwrite("force", &mb::ForceParams::force)
      .def_readwrite("bushing", &mb::ForceParams::bushing)
      .def_readwrite("k3", &mb::ForceParams::k3)
      .def_readwrite("c3", &mb::ForceParams::c3)
      .def_readwrite("preload3", &mb::ForceParams::preload3)
      .def_readwrite("offset", &mb::ForceParams::offset);
  py::class_<mb::MultibodySystem, Component>(m, "MultibodySystem")
      .def("add_body", &mb::MultibodySystem::add_body)
      .def("add_joint", &mb::MultibodySystem::add_joint)
      .def("add_force", &mb::MultibodySystem::add_force)
      .def("force_index", &mb::MultibodySystem::force_index, py::arg("name"))
      .def("set_force_preload", &mb::MultibodySystem::set_force_preload, py::arg("force"),
           py::arg("preload"))
      .def("force_preload", &mb::MultibodySystem::force_preload, py::arg("force"))
      .def_property_readonly("n_bodies", &mb::MultibodySystem::n_bodies)
      .def_property_readonly("n_constraints", &mb::MultibodySystem::n_constraints)
      .def("add_sensor", &mb::MultibodySystem::add_sensor)
      .def("add_profile", [](mb::MultibodySystem& s, double x0, double dx, const Vec& v) {
        return s.add_profile(x0, dx, std::vector<double>(v.data(), v.data() + v.size()));
      }, py::arg("x0"), py::arg("dx"), py::arg("values"))
      .def("add_tire", &mb::MultibodySystem::add_tire)
      .def("q_index", &mb::MultibodySystem::q_index)
      .def("u_index", &mb::MultibodySystem::u_index)
      .def("n_modes", &mb::MultibodySystem::n_modes)
      .def("mass_matrix", [](const mb::MultibodySystem& s, int b, const Vec& y) {
        const Index n = s.offset() + s.size();
        if (y.ndim() != 1 || y.shape(0) < n) throw py::value_error("y: too short for this system");
        const std::vector<double> M = s.mass_matrix(b, y.data());
        const py::ssize_t k = 6 + s.n_modes(b);
        py::array_t<double> a({k, k});
        std::copy(M.begin(), M.end(), a.mutable_data());
        return a;
      }, "generalized mass matrix [v (world), w (body), modal] of body b at the model state y")
      .def("kinetic_energy", [](const mb::MultibodySystem& s, const Vec& y) {
        if (y.ndim() != 1 || y.shape(0) < s.offset() + s.size()) throw py::value_error("y: too short");
        return s.kinetic_energy(y.data());
      })
      .def("constraint_violation", [](const mb::MultibodySystem& s, const Vec& y, double t) {
        if (y.ndim() != 1 || y.shape(0) < s.offset() + s.size()) throw py::value_error("y: too short");
        return s.constraint_violation(y.data(), t);
      }, py::arg("y"), py::arg("t") = 0.0);
  py::class_<mb::MarkerContact>(m, "MarkerContact");

  py::class_<Model>(m, "Model")
      .def(py::init<>())
      .def("add_busbar", [](Model& md, const std::string& name, const BusbarParams& p) -> Busbar& {
        return md.add<Busbar>(name, p);
      }, py::return_value_policy::reference_internal)
      .def("add_oscillator", [](Model& md, const std::string& name, const OscillatorParams& p) -> Oscillator& {
        return md.add<Oscillator>(name, p);
      }, py::return_value_policy::reference_internal)
      .def("add_contact", [](Model& md, const std::string& name, const Busbar& b, const Oscillator& o,
                             const ContactParams& p) -> PenaltyContact& {
        return md.add<PenaltyContact>(name, b, o, p);
      }, py::return_value_policy::reference_internal)
      .def("add_moving_force", [](Model& md, const std::string& name, const Busbar& b, double x0,
                                  double speed, double force) -> MovingForce& {
        return md.add<MovingForce>(name, b, x0, speed, force);
      }, py::return_value_policy::reference_internal)
      .def("add_multibody", [](Model& md, const std::string& name, std::array<double, 3> g)
               -> mb::MultibodySystem& { return md.add<mb::MultibodySystem>(name, g); },
           py::arg("name"), py::arg("gravity") = std::array<double, 3>{0, 0, 0},
           py::return_value_policy::reference_internal)
      .def("add_marker_contact", [](Model& md, const std::string& name, const Busbar& b,
                                    const mb::MultibodySystem& sys, const mb::Marker& marker,
                                    double x0, double speed, const ContactParams& p) {
        // the contact point object lives as long as the model: owned by a holder component
        auto& holder = md.add<MarkerContactHolder>(name + "_point", sys, marker, x0, speed);
        return &md.add<PenaltyContact>(name, b, holder.point, p);
      }, py::return_value_policy::reference_internal)
      .def("add_girder_coupling", [](Model& md, const std::string& name,
                                     std::vector<const Busbar*> vertical,
                                     std::vector<const Busbar*> lateral, mb::MultibodySystem& sys,
                                     std::vector<GirderTire> tires, const Busbar* busbar) {
        return &md.add<GirderCoupling>(name, std::move(vertical), std::move(lateral), sys,
                                       std::move(tires), busbar);
      }, py::arg("name"), py::arg("vertical"), py::arg("lateral"), py::arg("multibody"),
         py::arg("tires"), py::arg("busbar") = nullptr, py::return_value_policy::reference_internal,
         "flexible girders under the tires of `multibody`, carrying the busbar's brackets")
      .def("multibody_systems", [](py::object self) {
        Model& md = self.cast<Model&>();
        py::list l;
        for (auto& c : md.components())
          if (auto* s = dynamic_cast<mb::MultibodySystem*>(c.get()))
            l.append(py::cast(s, py::return_value_policy::reference_internal, self));
        return l;
      }, "the model's multibody systems (references kept alive with the model)")
      .def("finalize", &Model::finalize)
      .def_property_readonly("size", &Model::size)
      .def_property_readonly("nnz", [](const Model& md) { return md.pattern().nnz(); })
      .def("linear_matrices", [](const Model& md) {
        return py::make_tuple(csc_tuple(md.pattern(), md.a0_values()),
                              csc_tuple(md.pattern(), md.a1_values()));
      }, "((data, indices, indptr) of A0 = dF/dy, same of A1 = dF/dy') of the constant part")
      .def("residual", [](const Model& md, double t, const Vec& y, const Vec& yp) {
        std::vector<double> r(md.size());
        md.residual(t, vec_ptr(y, md.size(), "y"), vec_ptr(yp, md.size(), "yp"), r.data());
        return to_array(r);
      })
      .def("jacobian", [](const Model& md, double t, const Vec& y, const Vec& yp, double cj) {
        std::vector<double> v(md.pattern().nnz());
        md.jacobian(t, vec_ptr(y, md.size(), "y"), vec_ptr(yp, md.size(), "yp"), cj, v.data());
        return csc_tuple(md.pattern(), v);
      })
      .def("describe_unknown", [](const Model& md, Index i) {
        if (i < 0 || i >= md.size())
          throw py::index_error("describe_unknown: unknown " + std::to_string(i) + " outside 0.." +
                                std::to_string(md.size() - 1));
        return md.describe_unknown(i);
      }, py::arg("i"), "what unknown i is, in the owning component's words (the step report's)")
      .def("initial_guess", [](const Model& md) { return to_array(md.initial_guess()); })
      .def("evaluate_outputs", [](const Model& md, double t, const Vec& y, const Vec& yp) {
        std::vector<double> out(md.output_info().size());
        md.evaluate_outputs(t, vec_ptr(y, md.size(), "y"), vec_ptr(yp, md.size(), "yp"), out.data());
        return to_array(out);
      }, "the named outputs (output_names) at (t, y, y')")
      .def_property_readonly("output_names", [](const Model& md) {
        std::vector<std::string> v;
        for (auto& o : md.output_info()) v.push_back(o.name);
        return v;
      })
      .def_property_readonly("output_units", [](const Model& md) {
        std::vector<std::string> v;
        for (auto& o : md.output_info()) v.push_back(o.unit);
        return v;
      })
      .def_property_readonly("output_descriptions", [](const Model& md) {
        std::vector<std::string> v;
        for (auto& o : md.output_info()) v.push_back(o.description);
        return v;
      });

  py::class_<SolverOptions>(m, "SolverOptions")
      .def(py::init<>())
      .def_readwrite("rtol", &SolverOptions::rtol)
      .def_readwrite("atol", &SolverOptions::atol)
      .def_readwrite("atol_rate", &SolverOptions::atol_rate)
      .def_readwrite("atol_rate_modal", &SolverOptions::atol_rate_modal)
      .def_readwrite("atol_multiplier", &SolverOptions::atol_multiplier)
      .def_readwrite("atol_rotation", &SolverOptions::atol_rotation)
      .def_readwrite("lever_tolerances", &SolverOptions::lever_tolerances)
      .def_readwrite("error_norm", &SolverOptions::error_norm)
      .def_readwrite("error_norm_block", &SolverOptions::error_norm_block)
      .def_readwrite("klu_ordering", &SolverOptions::klu_ordering)
      .def_readwrite("kinematic_elimination", &SolverOptions::kinematic_elimination)
      .def_readwrite("max_step", &SolverOptions::max_step)
      .def_readwrite("initial_step", &SolverOptions::initial_step)
      .def_readwrite("max_steps", &SolverOptions::max_steps)
      .def_readwrite("max_order", &SolverOptions::max_order)
      .def_readwrite("t0", &SolverOptions::t0)
      .def_readwrite("t_end", &SolverOptions::t_end)
      .def_readwrite("output_interval", &SolverOptions::output_interval)
      .def_readwrite("output_times", &SolverOptions::output_times)
      .def_readwrite("static_equilibrium", &SolverOptions::static_equilibrium)
      .def_readwrite("static_max_iterations", &SolverOptions::static_max_iterations)
      .def_readwrite("static_tolerance", &SolverOptions::static_tolerance)
      .def_readwrite("reinit_at_roots", &SolverOptions::reinit_at_roots)
      .def_readwrite("store_states", &SolverOptions::store_states)
      .def_readwrite("initial_state", &SolverOptions::initial_state)
      .def_readwrite("max_nonlinear_iterations", &SolverOptions::max_nonlinear_iterations)
      .def_readwrite("nonlinear_convergence_coef", &SolverOptions::nonlinear_convergence_coef)
      .def_readwrite("delta_cj_setup", &SolverOptions::delta_cj_setup)
      .def_readwrite("jacobian_reuse_steps", &SolverOptions::jacobian_reuse_steps)
      .def_readwrite("step_hold_min", &SolverOptions::step_hold_min)
      .def_readwrite("step_report", &SolverOptions::step_report);

  py::class_<Result>(m, "Result")
      .def_property_readonly("t", [](const Result& r) { return to_array(r.t); })
      .def_property_readonly("outputs", [](const Result& r) {
        const py::ssize_t nt = r.t.size(), no = r.output_info.size();
        py::array_t<double> a({nt, no});
        if (nt * no) std::copy(r.outputs.begin(), r.outputs.end(), a.mutable_data());
        return a;
      })
      .def_property_readonly("states", [](const Result& r) {
        const py::ssize_t nt = r.t.size();
        const py::ssize_t n = nt ? static_cast<py::ssize_t>(r.states.size()) / nt : 0;
        py::array_t<double> a({nt, n});
        if (!r.states.empty()) std::copy(r.states.begin(), r.states.end(), a.mutable_data());
        return a;
      })
      .def_property_readonly("y0", [](const Result& r) { return to_array(r.y0); })
      .def_property_readonly("output_names", [](const Result& r) {
        std::vector<std::string> v;
        for (auto& o : r.output_info) v.push_back(o.name);
        return v;
      })
      .def_property_readonly("output_units", [](const Result& r) {
        std::vector<std::string> v;
        for (auto& o : r.output_info) v.push_back(o.unit);
        return v;
      })
      .def_property_readonly("output_descriptions", [](const Result& r) {
        std::vector<std::string> v;
        for (auto& o : r.output_info) v.push_back(o.description);
        return v;
      })
      .def_property_readonly("events", [](const Result& r) {
        py::list l;
        for (auto& e : r.events) l.append(py::make_tuple(e.t, e.kind, e.component));
        return l;
      })
      .def_property_readonly("stats", [](const Result& r) { return stats_dict(r.stats); })
      .def_readonly("status", &Result::status)
      .def_readonly("message", &Result::message)
      .def_readonly("t_reached", &Result::t_reached);

  py::class_<Integrator>(m, "Integrator")
      .def(py::init<Model&, SolverOptions>(), py::keep_alive<1, 2>())
      .def("solve_static", [](Integrator& integ, const Model& md, double t0, const Vec& y0) {
        // Newton solve of F(t0, y, 0) = 0 from y0; returns (y, iterations)
        std::vector<double> y(vec_ptr(y0, md.size(), "y0"), vec_ptr(y0, md.size(), "y0") + md.size());
        int it = 0;
        {
          py::gil_scoped_release nogil;
          it = integ.solve_static(t0, y);
        }
        return py::make_tuple(to_array(y), it);
      }, py::arg("model"), py::arg("t0"), py::arg("y0"),
         "static equilibrium from y0 (RuntimeError with the reason if Newton fails)")
      .def("run", [](Integrator& integ, py::object progress) {
        // Called at output times with the GIL re-acquired: forwards to the Python callback and
        // turns Ctrl-C (a pending KeyboardInterrupt) or a raising callback into a clean stop.
        std::string stop_reason;
        ProgressFn fn = [&](double t, double frac) -> bool {
          py::gil_scoped_acquire gil;
          if (PyErr_CheckSignals() != 0) {
            PyErr_Clear();
            stop_reason = "interrupted by the user (Ctrl-C)";
            return false;
          }
          if (!progress.is_none()) {
            try {
              py::object r = progress(t, frac);
              if (!r.is_none() && !r.cast<bool>()) {
                stop_reason = "stopped by the progress callback";
                return false;
              }
            } catch (py::error_already_set& e) {
              stop_reason = std::string("progress callback raised: ") + e.what();
              return false;
            }
          }
          return true;
        };
        Result r;
        {
          py::gil_scoped_release release;
          r = integ.run(fn);
        }
        if (r.status == "interrupted" && !stop_reason.empty())
          r.message = stop_reason + " at t = " + std::to_string(r.t_reached) + " s";
        return r;
      }, py::arg("progress") = py::none());

  m.def("ida_flag_message", &ida_flag_message);

  // ==== UA tire (pcsim/tire/ua_tire.hpp) ========================================================
  // The pure force law for the Python tire rig (pcsim.tire): parameters as a struct or a dict
  // (unknown keys and invalid values raise ValueError naming the field), inputs broadcast like
  // numpy, outputs a dict of arrays. A plain loop: no GIL release needed.
  {
    using tire::UaTireParams;
    using namespace py::literals;
    static const std::vector<std::pair<const char*, double UaTireParams::*>> kFields = {
        {"radius", &UaTireParams::radius}, {"K_z", &UaTireParams::K_z},
        {"C_z", &UaTireParams::C_z}, {"K_s", &UaTireParams::K_s},
        {"K_alpha", &UaTireParams::K_alpha}, {"K_gamma", &UaTireParams::K_gamma},
        {"width", &UaTireParams::width}, {"mu_s", &UaTireParams::mu_s},
        {"mu_d", &UaTireParams::mu_d}, {"slip_mu", &UaTireParams::slip_mu},
        {"rolling_resistance", &UaTireParams::rolling_resistance},
        {"delta_eps", &UaTireParams::delta_eps}, {"force_eps", &UaTireParams::force_eps},
        {"slip_eps", &UaTireParams::slip_eps}, {"ln_eps", &UaTireParams::ln_eps},
        {"mu_eps", &UaTireParams::mu_eps}, {"speed_eps", &UaTireParams::speed_eps},
        {"max_rel_eps", &UaTireParams::max_rel_eps}};
    auto cls = py::class_<UaTireParams>(m, "UaTireParams").def(py::init<>());
    for (const auto& f : kFields) cls.def_readwrite(f.first, f.second);
    cls.def_readwrite("camber", &UaTireParams::camber);
    cls.def("validate", [](const UaTireParams& p) { tire::validate(p); });
    cls.def("to_dict", [](const UaTireParams& p) {
      py::dict d;
      for (const auto& f : kFields) d[f.first] = p.*(f.second);
      d["camber"] = p.camber;
      return d;
    });

    auto params_from = [](py::handle h) {
      if (py::isinstance<UaTireParams>(h)) return h.cast<UaTireParams>();
      if (!py::isinstance<py::dict>(h))
        throw std::invalid_argument("UA tire params must be a UaTireParams or a dict");
      UaTireParams p;
      for (auto item : h.cast<py::dict>()) {
        const std::string key = py::str(item.first);
        if (key == "camber") {
          p.camber = item.second.cast<bool>();
          continue;
        }
        auto it = std::find_if(kFields.begin(), kFields.end(),
                               [&](const auto& f) { return key == f.first; });
        if (it == kFields.end())
          throw std::invalid_argument("UaTireParams has no field '" + key + "'");
        try {
          p.*(it->second) = item.second.cast<double>();
        } catch (const py::cast_error&) {
          throw std::invalid_argument("UaTireParams." + key + " must be a number");
        }
      }
      return p;
    };
    m.def("ua_tire_params", [params_from](py::object params) {
      UaTireParams p = params_from(params);
      tire::validate(p);
      return p;
    }, py::arg("params") = py::dict(), "Validated UaTireParams from a dict (defaults for missing keys).");

    using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;
    m.def("ua_tire",
          [params_from](py::object params, py::object delta, py::object delta_dot,
                        py::object slip_ratio, py::object slip_angle, py::object camber,
                        py::object rolling_speed) {
            const UaTireParams p = params_from(params);
            tire::validate(p);
            py::module_ np = py::module_::import("numpy");
            auto as_f = [&](py::object o) { return np.attr("asarray")(o, "dtype"_a = "float64"); };
            py::tuple b = np.attr("broadcast_arrays")(as_f(delta), as_f(delta_dot), as_f(slip_ratio),
                                                      as_f(slip_angle), as_f(camber),
                                                      as_f(rolling_speed));
            std::vector<Arr> in;
            for (auto a : b) in.push_back(Arr::ensure(a));  // copies the strided broadcast views
            const std::vector<py::ssize_t> shape(in[0].shape(), in[0].shape() + in[0].ndim());
            static const char* names[] = {"Fz", "Fx", "Fy", "Mz", "My", "Frr", "l",
                                          "ln", "mu", "mu_x", "mu_y", "S_alpha", "slip", "area"};
            constexpr int K = 14;
            std::vector<Arr> out;
            for (int k = 0; k < K; ++k) out.emplace_back(shape);
            std::vector<const double*> pin;
            for (auto& a : in) pin.push_back(a.data());
            std::vector<double*> pout;
            for (auto& a : out) pout.push_back(a.mutable_data());
            const py::ssize_t n = in[0].size();
            for (py::ssize_t i = 0; i < n; ++i) {
              tire::UaTireInput<double> x;
              x.delta = pin[0][i], x.delta_dot = pin[1][i], x.slip_ratio = pin[2][i];
              x.slip_angle = pin[3][i], x.camber = pin[4][i], x.rolling_speed = pin[5][i];
              const auto o = tire::ua_tire(p, x);
              const double v[K] = {o.Fz, o.Fx, o.Fy, o.Mz, o.My, o.Frr, o.l,
                                   o.ln, o.mu, o.mu_x, o.mu_y, o.S_alpha, o.slip, o.area};
              for (int k = 0; k < K; ++k) pout[k][i] = v[k];
            }
            py::dict d;
            for (int k = 0; k < K; ++k) d[names[k]] = out[k];
            return d;
          },
          py::arg("params"), py::arg("delta"), py::arg("delta_dot") = 0.0,
          py::arg("slip_ratio") = 0.0, py::arg("slip_angle") = 0.0, py::arg("camber") = 0.0,
          py::arg("rolling_speed") = 1.0,
          "UA tire law, element-wise over broadcast arrays; returns a dict of arrays.");

    m.def("ua_tire_kinematics",
          [params_from](py::object params, std::array<double, 3> centre,
                        std::array<double, 3> velocity, std::array<double, 3> axis, double spin,
                        std::array<double, 3> carrier_omega, std::array<double, 3> normal,
                        std::array<double, 3> track, double height, double slope,
                        double height_rate) {
            const UaTireParams p = params_from(params);
            tire::validate(p);
            tire::UaContactInput<double> c;
            c.centre = centre, c.velocity = velocity, c.axis = axis, c.spin = spin;
            c.carrier_omega = carrier_omega, c.normal = normal, c.track = track;
            c.height = height, c.slope = slope, c.height_rate = height_rate;
            const auto k = tire::ua_contact_kinematics(p, c);
            py::dict d;
            d["delta"] = k.input.delta, d["delta_dot"] = k.input.delta_dot;
            d["slip_ratio"] = k.input.slip_ratio, d["slip_angle"] = k.input.slip_angle;
            d["camber"] = k.input.camber, d["rolling_speed"] = k.input.rolling_speed;
            d["V_x"] = k.V_x, d["V_y"] = k.V_y, d["R_e"] = k.R_e;
            d["x"] = k.x, d["y"] = k.y, d["n"] = k.n, d["point"] = k.point;
            return d;
          },
          py::arg("params"), py::arg("centre"), py::arg("velocity"), py::arg("axis"),
          py::arg("spin"), py::arg("carrier_omega") = std::array<double, 3>{0, 0, 0},
          py::arg("normal") = std::array<double, 3>{0, 0, 1},
          py::arg("track") = std::array<double, 3>{1, 0, 0}, py::arg("height") = 0.0,
          py::arg("slope") = 0.0, py::arg("height_rate") = 0.0,
          "Contact frame, penetration and Gim slips of one wheel (see ua_tire.hpp).");
  }
}
