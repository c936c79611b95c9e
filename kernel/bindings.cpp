// Python bindings of the flexarm step kernel (module flexarm._kernel).
//
// Thin: flexarm/kernel.py validates the inputs, builds the configuration from
// a CooperativeSystem and turns these results into flexarm's NamedTuples.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pinocchio/config.hpp>
#include <proxsuite/config.hpp>

#include "src/kernel.hpp"
#include "src/kkt.hpp"

namespace py = pybind11;
using namespace flexarm_kernel;

namespace {

std::unique_ptr<StepKernel> make_kernel(
    const std::string& model, std::vector<int> constrained, std::array<int, 2> object_frames,
    std::vector<int> theta_idx_v, std::vector<int> e_idx_v, std::vector<int> e_idx_q,
    const Matrix& K_ee, const Matrix& C_ee, const Vector& e_rest, double dt, double beta,
    bool damping, bool implicit_springs, double eps_abs, double rank_tol, int max_iter,
    double object_mass, const Matrix3& object_inertia, const Vector3& grasp1,
    const Vector3& grasp2) {
  Config c;
  c.model = model;
  c.constrained = std::move(constrained);
  c.object_frames = object_frames;
  c.theta_idx_v = std::move(theta_idx_v);
  c.e_idx_v = std::move(e_idx_v);
  c.e_idx_q = std::move(e_idx_q);
  c.K_ee = K_ee;
  c.C_ee = C_ee;
  c.e_rest = e_rest;
  c.dt = dt;
  c.beta = beta;
  c.damping = damping;
  c.implicit_springs = implicit_springs;
  c.eps_abs = eps_abs;
  c.rank_tol = rank_tol;
  c.max_iter = max_iter;
  c.object_mass = object_mass;
  c.object_inertia = object_inertia;
  c.grasp_translations = {grasp1, grasp2};
  py::gil_scoped_release release;
  return std::make_unique<StepKernel>(c);
}

}  // namespace

PYBIND11_MODULE(_kernel, m) {
  m.doc() = "flexarm's compiled physics step (Pinocchio + ProxSuite C++); use flexarm.kernel.";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("PROXSUITE_VERSION") = PROXSUITE_VERSION;
#ifdef __VERSION__
  m.attr("COMPILER") = __VERSION__;
#endif
  py::register_exception<SolverError>(m, "KernelSolverError", PyExc_RuntimeError);
  py::register_exception<InputError>(m, "KernelInputError", PyExc_ValueError);

  m.def(
      "solve_kkt",
      [](const Matrix& H, const Vector& g, const Matrix& A, const Vector& b, double eps_abs,
         double rank_tol, int max_iter) {
        KKTSolver solver(eps_abs, rank_tol, max_iter);
        KKTResult r;
        solver.solve(H, g, A, b, r);
        return py::make_tuple(r.x, r.multiplier, r.rank, r.iterations);
      },
      py::arg("H"), py::arg("g"), py::arg("A"), py::arg("b"), py::arg("eps_abs"),
      py::arg("rank_tol"), py::arg("max_iter"),
      "One KKT solve as the kernel does it: (x, multiplier, rank, iterations).");

  py::class_<StepKernel>(m, "StepKernel")
      .def(py::init(&make_kernel), py::arg("model"), py::arg("constrained"),
           py::arg("object_frames"), py::arg("theta_idx_v"), py::arg("e_idx_v"),
           py::arg("e_idx_q"), py::arg("K_ee"), py::arg("C_ee"), py::arg("e_rest"),
           py::arg("dt"), py::arg("beta"), py::arg("damping"), py::arg("implicit_springs"),
           py::arg("eps_abs"), py::arg("rank_tol"), py::arg("max_iter"), py::arg("object_mass"),
           py::arg("object_inertia"), py::arg("grasp1"), py::arg("grasp2"))
      .def_property_readonly("nq", &StepKernel::nq)
      .def_property_readonly("nv", &StepKernel::nv)
      .def_property_readonly("n_constraints", &StepKernel::n_constraints)
      .def("model_string", &StepKernel::model_string)
      .def("set_state", &StepKernel::set_state, py::arg("q"), py::arg("v"))
      .def_property_readonly("q", [](const StepKernel& k) { return Vector(k.q()); })
      .def_property_readonly("v", [](const StepKernel& k) { return Vector(k.v()); })
      .def("closure_error", &StepKernel::closure_error)
      .def("mass_matrix", &StepKernel::mass_matrix)
      .def("nonlinear_effects", &StepKernel::nonlinear_effects)
      .def(
          "advance",
          [](StepKernel& k, int n, const Vector& tau, const Vector& gain, const Vector& command) {
            Period p;
            {
              py::gil_scoped_release release;
              p = k.advance(n, tau, gain, command);
            }
            return py::make_tuple(p.closure_max, p.closure_last, p.impulse, p.iterations);
          },
          py::arg("n"), py::arg("tau"), py::arg("gain"), py::arg("command"),
          "n steps; returns (closure_max, closure_last, impulse, iterations)")
      .def(
          "sense",
          [](StepKernel& k, const Vector& tau) {
            Sensors s = k.sense(tau);
            return py::make_tuple(s.ddq, s.f_r, s.f_b, s.f_h, s.rank);
          },
          py::arg("tau"), "returns (ddq, f_r, f_b, f_h, rank)")
      .def(
          "task_sample",
          [](StepKernel& k, const Vector& tau) {
            TaskSample s = k.task_sample(tau);
            return py::make_tuple(s.z, s.h, s.rotation_absolute, s.task_jacobian, s.f_r,
                                  Vector(k.q()), py::make_tuple(s.svd_U, s.svd_s, s.svd_Vt));
          },
          py::arg("tau"), "(z, h, R_a, J_Dtheta, f_r, q, (U, s, Vt) of J_Dtheta)")
      .def(
          "kinematics",
          [](const StepKernel& k) {
            Kinematics kin = k.kinematics();
            return py::make_tuple(kin.J_object, kin.rotation[0], kin.rotation[1],
                                  kin.translation[0], kin.translation[1]);
          },
          "(J_object (12, nv), R_b1, R_b2, p_b1, p_b2)");
}
