// Python bindings of the flexarm step kernel (module flexarm._kernel).
//
// Thin: flexarm/kernel.py validates the inputs, builds the configuration from
// a CooperativeSystem and turns these results into flexarm's NamedTuples.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pinocchio/config.hpp>
#include <proxsuite/config.hpp>

#include "src/hybrid_law.hpp"
#include "src/kernel.hpp"
#include "src/kkt.hpp"
#include "src/qp_law.hpp"

namespace py = pybind11;
using namespace flexarm_kernel;

namespace {

std::unique_ptr<StepKernel> make_kernel(
    const py::bytes& model, std::vector<int> constrained, std::array<int, 2> object_frames,
    std::vector<int> theta_idx_v, std::vector<int> e_idx_v, std::vector<int> e_idx_q,
    const Matrix& K_ee, const Matrix& C_ee, const Vector& e_rest, double dt, double beta,
    bool damping, bool implicit_springs, double eps_abs, double rank_tol, int max_iter,
    double object_mass, const Matrix3& object_inertia, const Vector3& grasp1,
    const Vector3& grasp2, const Vector& joint_damping, const Vector& joint_friction,
    double friction_band, const std::string& step_solver) {
  Config c;
  if (step_solver == "tree")
    c.step_solver = StepSolver::Tree;
  else if (step_solver == "proxsuite")
    c.step_solver = StepSolver::ProxSuite;
  else
    throw InputError("step_solver must be 'tree' or 'proxsuite'");
  c.model = std::string(model);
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
  c.joint_damping = joint_damping;
  c.joint_friction = joint_friction;
  c.friction_band = friction_band;
  py::gil_scoped_release release;
  return std::make_unique<StepKernel>(c);
}

// The record arrays of a run (NumPy, owned by Python) and the servo gain,
// checked once; StepKernel.record writes into them without copies.
struct SampleRecord {
  std::vector<py::array> arrays;  // kept alive while the record is
  SampleBuffers b;
  Vector gain;
};

double* checked(const py::array& a, const char* name, std::vector<py::ssize_t> shape,
               bool fortran = false) {
  const auto fail = [&](const std::string& what) {
    throw InputError(std::string("record array ") + name + " must be " + what);
  };
  if (!a.dtype().is(py::dtype::of<double>())) fail("of dtype float64");
  if (!(a.flags() & (fortran ? py::array::f_style : py::array::c_style)))
    fail(fortran ? "Fortran-contiguous" : "C-contiguous");
  if (!a.writeable()) fail("writeable");
  if (a.ndim() != static_cast<py::ssize_t>(shape.size())) fail("of another dimension");
  for (size_t i = 0; i < shape.size(); ++i)
    if (a.shape(static_cast<py::ssize_t>(i)) != shape[i]) fail("of another shape");
  return static_cast<double*>(const_cast<void*>(a.data()));
}

std::unique_ptr<SampleRecord> make_record(const StepKernel& k, py::array z, py::array h,
                                          py::array rotation, py::array f_r, py::array q,
                                          py::array v_theta, py::array tau, py::array closure,
                                          py::array J, py::array U, py::array s, py::array Vt,
                                          const Vector& gain) {
  auto rec = std::make_unique<SampleRecord>();
  const py::ssize_t rows = z.ndim() ? z.shape(0) : 0;
  const py::ssize_t nt = static_cast<py::ssize_t>(k.theta_indices().size());
  const py::ssize_t r = std::min<py::ssize_t>(12, nt);
  if (gain.size() != nt) throw InputError("gain must have one entry per actuated joint");
  SampleBuffers& b = rec->b;
  b.rows = rows;
  b.z = checked(z, "z", {rows, 12});
  b.h = checked(h, "h", {rows, 12});
  b.rotation = checked(rotation, "rotation", {rows, 3, 3});
  b.f_r = checked(f_r, "f_r", {rows, 6});
  b.q = checked(q, "q", {rows, k.nq()});
  b.v_theta = checked(v_theta, "v_theta", {rows, nt});
  b.tau = checked(tau, "tau", {rows, nt});
  b.closure = checked(closure, "closure", {rows});
  b.J = checked(J, "J", {12, nt}, true);
  b.U = checked(U, "U", {12, r}, true);
  b.s = checked(s, "s", {r});
  b.Vt = checked(Vt, "Vt", {r, nt}, true);
  rec->arrays = {z, h, rotation, f_r, q, v_theta, tau, closure, J, U, s, Vt};
  rec->gain = gain;
  return rec;
}


std::unique_ptr<HybridLaw> make_law(const Vector& rate_gain, const Vector& force_gain,
                                    const Vector& xi_gain, const Vector& integral_gain,
                                    const Vector& servo_gain, bool integral, int rank,
                                    double damping_sq, double singular_threshold,
                                    std::uintptr_t gemm, std::uintptr_t gemv, bool ilp64) {
  for (const Vector* x : {&rate_gain, &force_gain, &xi_gain, &integral_gain})
    if (x->size() != 12) throw InputError("the hybrid law's gains must have 12 entries");
  auto law = std::make_unique<HybridLaw>();
  law->rate_gain = rate_gain;
  law->force_gain = force_gain;
  law->xi_gain = xi_gain;
  law->integral_gain = integral_gain;
  law->servo_gain = servo_gain;
  law->integral = integral;
  law->rank = rank;
  law->damping_sq = damping_sq;
  law->damped = damping_sq > 0.0;
  law->singular_threshold = singular_threshold;
  law->blas.gemm = gemm;
  law->blas.gemv = gemv;
  law->blas.ilp64 = ilp64;
  return law;
}

// A law's setup is a dict of arrays (flexarm/kernel_qp_law.py names every key).
template <class T>
T item(const py::dict& d, const char* key) {
  if (!d.contains(key)) throw InputError(std::string("the law's setup lacks ") + key);
  return d[key].cast<T>();
}

// The posture task of the redundant arms (compiled_qp._posture_setup's dict).
PostureSpec posture_spec(const py::dict& p) {
  PostureSpec spec;
  spec.gain = item<Vector>(p, "gain");
  spec.q_nominal = item<Vector>(p, "q_nominal");
  spec.arm_index = item<std::vector<int>>(p, "arm_index");
  spec.arm_v = item<std::vector<std::vector<int>>>(p, "arm_v");
  spec.arm_cols = item<std::vector<std::vector<int>>>(p, "arm_cols");
  spec.arm_rank = item<std::vector<int>>(p, "arm_rank");
  return spec;
}

// The hybrid law's built-in terms (hybrid_terms.hpp). kinematics: kernel_qp_law.model_setup's
// dict (the law's own model) or None when neither gravity nor the posture task is active;
// posture: the posture task's dict or None; task_rates: "velocity" or "integral", in order.
std::unique_ptr<HybridTerms> make_terms(const py::object& kinematics, bool gravity,
                                        const py::object& posture,
                                        const std::vector<std::string>& task_rates,
                                        const Vector& selection, const Vector& zi_gain,
                                        const Vector& zi_step, const Vector& zi_max,
                                        bool friction, const Vector& fr_damping,
                                        const Vector& fr_friction, const Vector& fr_band) {
  auto terms = std::make_unique<HybridTerms>();
  if (!kinematics.is_none()) {
    const auto d = kinematics.cast<py::dict>();
    terms->kin = std::make_unique<LawKinematics>(
        std::string(item<py::bytes>(d, "model")), item<std::array<int, 2>>(d, "object_frames"),
        item<std::vector<int>>(d, "theta_idx_v"));
  }
  terms->gravity = gravity;
  if (!posture.is_none()) terms->posture = posture_spec(posture.cast<py::dict>());
  if ((gravity || terms->posture.active()) && !terms->kin)
    throw InputError("gravity compensation and the posture task need the law's kinematics");
  for (const std::string& kind : task_rates) {
    if (kind == "velocity")
      terms->task_rates.push_back(TaskRateKind::VelocityFeedforward);
    else if (kind == "integral")
      terms->task_rates.push_back(TaskRateKind::PositionIntegral);
    else
      throw InputError("a task-rate term is \"velocity\" or \"integral\", not " + kind);
  }
  for (const Vector* x : {&selection, &zi_gain, &zi_step, &zi_max})
    if (x->size() != 12) throw InputError("the terms' task constants must have 12 entries");
  if (fr_damping.size() != fr_friction.size() || fr_damping.size() != fr_band.size())
    throw InputError("the friction constants must have one entry per joint");
  terms->selection = selection;
  terms->zi_gain = zi_gain;
  terms->zi_step = zi_step;
  terms->zi_max = zi_max;
  terms->friction = friction;
  terms->fr_damping = fr_damping;
  terms->fr_friction = fr_friction;
  terms->fr_band = fr_band;
  return terms;
}

// Samples begin .. end - 1 of the hybrid law's run (hybrid_law.hpp): (command, xi, zeta,
// feed-forward, period torque, singular sample or -1); held torques: empty arrays for none.
py::tuple run_law(StepKernel& k, const SampleRecord& rec, const HybridLaw& law,
                  const HybridTerms& terms, std::array<long, 4> samples, py::array z_desired,
                  py::array z_dot, const Vector& h_desired, py::array commands,
                  py::array torques, const Vector& command, const Vector& xi,
                  const Vector& zeta, const Vector& feedforward, const Vector& period_torque) {
  const py::ssize_t rows = rec.b.rows;
  const py::ssize_t nt = static_cast<py::ssize_t>(k.theta_indices().size());
  HybridRun run;
  run.begin = samples[0];
  run.end = samples[1];
  run.first_steps = static_cast<int>(samples[2]);
  run.n_sub = static_cast<int>(samples[3]);
  run.z_desired = checked(z_desired, "z_desired", {rows, 12});
  run.z_dot = checked(z_dot, "z_dot", {rows, 12});
  run.commands = checked(commands, "commands", {rows, nt});
  run.torques = checked(torques, "torques", {rows, nt});
  run.h_desired = h_desired;
  run.command = command;
  run.xi = xi;
  run.zeta = zeta;
  run.feedforward = feedforward;
  run.period_torque = period_torque;
  {
    py::gil_scoped_release release;
    run_hybrid(k, law, terms, rec.gain, rec.b, run);
  }
  return py::make_tuple(run.command, run.xi, run.zeta, run.feedforward, run.period_torque,
                        run.singular);
}


// ------------------------------------------------------------- the QP law (qp_law.hpp)

std::unique_ptr<QPLaw> make_qp_law(const py::dict& d) {
  QPLawConfig c;
  c.rate_gain = item<Vector>(d, "rate_gain");
  c.force_gain = item<Vector>(d, "force_gain");
  c.xi_gain = item<Vector>(d, "xi_gain");
  c.integral_gain = item<Vector>(d, "integral_gain");
  c.servo_gain = item<Vector>(d, "servo_gain");
  c.selection = item<Vector>(d, "selection");
  c.integral = item<bool>(d, "integral");
  c.rank = item<int>(d, "rank");
  c.damping = item<double>(d, "damping");
  c.singular_threshold = item<double>(d, "singular_threshold");
  c.control_period = item<double>(d, "control_period");
  c.row_weights = item<Vector>(d, "row_weights");
  c.posture_weight = item<double>(d, "posture_weight");
  c.eps_abs = item<double>(d, "eps_abs");
  c.always_solve = item<bool>(d, "always_solve");
  for (const auto& t : item<py::list>(d, "limits")) {
    const auto lim = t.cast<std::tuple<int, Vector, Vector, double>>();
    c.limits.push_back(LimitSpec{std::get<0>(lim), std::get<1>(lim), std::get<2>(lim),
                                 std::get<3>(lim)});
  }
  c.velocity_feedforward = item<bool>(d, "velocity_feedforward");
  c.gravity = item<bool>(d, "gravity");
  c.inertia = item<bool>(d, "inertia");
  if (d.contains("posture")) c.posture = posture_spec(d["posture"].cast<py::dict>());
  c.retime = d.contains("retimer");
  if (c.retime) {
    const auto r = d["retimer"].cast<py::dict>();
    RetimeSpec& s = c.retimer;
    s.plan.start = item<Vector3>(r, "start");
    s.plan.goal = item<Vector3>(r, "goal");
    s.plan.t0 = item<double>(r, "t0");
    s.plan.duration = item<double>(r, "duration");
    s.selection3 = item<Vector>(r, "selection3");
    s.cap = item<Vector>(r, "cap");
    s.control_period = c.control_period;
    s.horizon = item<double>(r, "horizon");
    s.bandwidth = item<double>(r, "bandwidth");
    s.steps = item<int>(r, "steps");
    s.refresh = item<int>(r, "refresh");
    s.inverse = LawInverse{c.rank, c.damping, c.singular_threshold};
  }
  c.model = std::string(item<py::bytes>(d, "model"));
  c.object_frames = item<std::array<int, 2>>(d, "object_frames");
  c.theta_idx_v = item<std::vector<int>>(d, "theta_idx_v");
  c.theta_idx_q = item<std::vector<int>>(d, "theta_idx_q");
  return std::make_unique<QPLaw>(c);
}

Vector held(const py::object& x) { return x.is_none() ? Vector() : x.cast<Vector>(); }
py::object none_if_empty(const Vector& x) {
  return x.size() ? py::object(py::cast(x)) : py::object(py::none());
}

// Samples begin .. end - 1 (run) or the settling before t = 0 (settle, begin < 0).
py::tuple run_qp_law(QPLaw& law, StepKernel& k, const SampleRecord& rec, long begin, long end,
                     int first_steps, int n_sub, py::array z_desired, py::array zdot_desired,
                     const Vector& h_desired, py::array commands, py::array torques,
                     py::array log, const Vector& command, const py::object& ff,
                     const py::object& tau_period, long rest_periods, double rest_tolerance) {
  const py::ssize_t rows = rec.b.rows;
  const py::ssize_t nt = static_cast<py::ssize_t>(k.theta_indices().size());
  QPRun run;
  run.begin = begin;
  run.end = end;
  run.first_steps = first_steps;
  run.n_sub = n_sub;
  run.h_desired = h_desired;
  run.command = command;
  run.ff = held(ff);
  run.tau_period = held(tau_period);
  run.rest_periods = rest_periods;
  run.rest_tolerance = rest_tolerance;
  if (begin < 0) {
    run.z_desired = checked(z_desired, "z_desired", {12});
    py::gil_scoped_release release;
    settle_qp(k, law, rec.gain, rec.b, run);
  } else {
    run.z_desired = checked(z_desired, "z_desired", {rows, 12});
    run.zdot_desired = checked(zdot_desired, "zdot_desired", {rows, 12});
    run.commands = checked(commands, "commands", {rows, nt});
    run.torques = checked(torques, "torques", {rows, nt});
    run.log = checked(log, "log", {rows, 8});
    py::gil_scoped_release release;
    run_qp(k, law, rec.gain, rec.b, run);
  }
  return py::make_tuple(run.command, none_if_empty(run.ff), none_if_empty(run.tau_period),
                        run.periods, run.v_max, run.law_seconds);
}

void bind_qp_law(py::module_& m) {
  py::register_exception<SingularError>(m, "KernelSingularError", PyExc_RuntimeError);
  py::class_<QPLaw>(m, "QPLaw", "The QP law compiled, one run's state (qp_law.hpp)")
      .def(py::init(&make_qp_law), py::arg("setup"))
      .def("run", &run_qp_law, py::arg("kernel"), py::arg("record"), py::arg("begin"),
           py::arg("end"), py::arg("first_steps"), py::arg("n_sub"), py::arg("z_desired"),
           py::arg("zdot_desired"), py::arg("h_desired"), py::arg("commands"),
           py::arg("torques"), py::arg("log"), py::arg("command"), py::arg("ff"),
           py::arg("tau_period"), py::arg("rest_periods"), py::arg("rest_tolerance"),
           "samples begin..end-1 (begin < 0: the settling): (command, ff, tau_period, "
           "periods, v_max, law_seconds)")
      .def_property_readonly("xi", [](QPLaw& l) { return Vector(l.xi()); })
      .def_property_readonly("retimer_state", [](QPLaw& l) {
        PlanRetimer* r = l.retimer();
        if (!r) return py::object(py::none());
        return py::object(py::make_tuple(r->tau(), r->rate(), r->rate_dot(), r->last_target()));
      });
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

  m.def(
      "row_reductions",
      [](const std::vector<Matrix>& As, double rank_tol, bool certificate) {
        RowReduction red;
        red.use_certificate = certificate;
        py::list out;
        for (const Matrix& A : As) {
          const Vector b = Vector::Zero(A.rows());
          red.reduce(A, b, rank_tol);
          out.append(py::make_tuple(red.mode, red.rows, red.r, red.certified));
        }
        return out;
      },
      py::arg("As"), py::arg("rank_tol"), py::arg("certificate"),
      "One RowReduction over a sequence of rows, as the step reduces them: (mode, rows, "
      "rank, certified) each (kkt.hpp's RowCertificate; for the tests).");

  py::class_<SampleRecord>(m, "SampleRecord",
                           "Record arrays of a run, bound by StepKernel.sample_record");

  py::class_<HybridLaw>(m, "HybridLaw", "The symmetric hybrid law's constants (hybrid_law.hpp)")
      .def(py::init(&make_law), py::arg("rate_gain"), py::arg("force_gain"), py::arg("xi_gain"),
           py::arg("integral_gain"), py::arg("servo_gain"), py::arg("integral"), py::arg("rank"),
           py::arg("damping_sq"), py::arg("singular_threshold"), py::arg("gemm"),
           py::arg("gemv"), py::arg("ilp64"))
      .def_readwrite("least_squares", &HybridLaw::least_squares,
                     "theta_z by Householder QR where J_Dtheta is certified regular (default); "
                     "False: the SVD's pseudo-inverse, the Python law's arithmetic bit for bit");

  py::class_<HybridTerms>(m, "HybridTerms", "The hybrid law's built-in terms (hybrid_terms.hpp)")
      .def(py::init(&make_terms), py::arg("kinematics"), py::arg("gravity"), py::arg("posture"),
           py::arg("task_rates"), py::arg("selection"), py::arg("zi_gain"), py::arg("zi_step"),
           py::arg("zi_max"), py::arg("friction"), py::arg("fr_damping"),
           py::arg("fr_friction"), py::arg("fr_band"));

  py::class_<StepKernel>(m, "StepKernel")
      .def(py::init(&make_kernel), py::arg("model"), py::arg("constrained"),
           py::arg("object_frames"), py::arg("theta_idx_v"), py::arg("e_idx_v"),
           py::arg("e_idx_q"), py::arg("K_ee"), py::arg("C_ee"), py::arg("e_rest"),
           py::arg("dt"), py::arg("beta"), py::arg("damping"), py::arg("implicit_springs"),
           py::arg("eps_abs"), py::arg("rank_tol"), py::arg("max_iter"), py::arg("object_mass"),
           py::arg("object_inertia"), py::arg("grasp1"), py::arg("grasp2"),
           py::arg("joint_damping"), py::arg("joint_friction"), py::arg("friction_band"),
           py::arg("step_solver") = "tree")
      .def_property_readonly("nq", &StepKernel::nq)
      .def_property_readonly("nv", &StepKernel::nv)
      .def_property_readonly("n_constraints", &StepKernel::n_constraints)
      .def("model_string", &StepKernel::model_string)
      .def("set_state", &StepKernel::set_state, py::arg("q"), py::arg("v"))
      .def_property_readonly("q", [](const StepKernel& k) { return Vector(k.q()); })
      .def_property_readonly("v", [](const StepKernel& k) { return Vector(k.v()); })
      .def("closure_error", &StepKernel::closure_error)
      .def("set_tree_sensors", &StepKernel::set_tree_sensors, py::arg("on"))
      .def("mass_matrix", &StepKernel::mass_matrix)
      .def("nonlinear_effects", &StepKernel::nonlinear_effects)
      .def("tree_factorize", &StepKernel::tree_factorize, py::arg("d"),
           "factorise H = M + diag(d) + X (X: the constant springs' and damping's part)")
      .def("tree_solve", &StepKernel::tree_solve, py::arg("R"), "H^{-1} R (last tree_factorize)")
      .def(
          "tree_kkt",
          [](StepKernel& k, const Vector& rhs, const Matrix& A, const Vector& b) {
            Vector x, mu;
            int rank = 0;
            k.tree_kkt(rhs, A, b, x, mu, rank);
            return py::make_tuple(x, mu, rank);
          },
          py::arg("rhs"), py::arg("A"), py::arg("b"),
          "[H A^T; A 0] [x; mu] = [rhs; b] with the last tree_factorize: (x, mu, rank)")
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
      .def("sample_record", &make_record, py::arg("z"), py::arg("h"), py::arg("rotation"),
           py::arg("f_r"), py::arg("q"), py::arg("v_theta"), py::arg("tau"), py::arg("closure"),
           py::arg("J"), py::arg("U"), py::arg("s"), py::arg("Vt"), py::arg("gain"),
           "bind a run's record arrays (C-contiguous float64, written in place)")
      .def(
          "record",
          [](StepKernel& k, const SampleRecord& rec, long i, int n, const Vector& command,
             const Vector& tau_advance, const Vector& tau_ff, double closure) {
            py::gil_scoped_release release;
            if (n > 0) closure = k.advance(n, tau_advance, rec.gain, command).closure_max;
            k.record_sample(i, closure, rec.gain, command, tau_ff, rec.b);
            return closure;
          },
          py::arg("record"), py::arg("k"), py::arg("n"), py::arg("command"),
          py::arg("tau_advance"), py::arg("tau_ff"), py::arg("closure"),
          "n steps with command held (if n > 0), then sample k into the record; "
          "returns the period's largest closure error (or closure if n == 0)")
      .def("run_hybrid", &run_law, py::arg("record"), py::arg("law"), py::arg("terms"),
           py::arg("samples"), py::arg("z_desired"), py::arg("z_dot"), py::arg("h_desired"),
           py::arg("commands"), py::arg("torques"), py::arg("command"), py::arg("xi"),
           py::arg("zeta"), py::arg("feedforward"), py::arg("period_torque"),
           "samples (begin, end, first_steps, n_sub) with the compiled hybrid law and its "
           "terms: (command, xi, zeta, feedforward, period_torque, singular or -1)")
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
            return py::make_tuple(s.z, s.h, s.rotation_object_to_world, s.task_jacobian, s.f_r,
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
  bind_qp_law(m);
}
