// A sampled run with the compiled QP law on a StepKernel (see qp_law.hpp): the loop of
// sample_loop._sample_run and of rest.settle for the kernel's plant whose law reads
// the state (KernelPlant's split path), one C++ call for all the samples.
#include <algorithm>
#include <chrono>

#include "qp_law.hpp"

namespace flexarm_kernel {

namespace {

/// a + b where either may be empty (interface.add_torques).
Vector add_torques(const Vector& a, const Vector& b) {
  if (a.size() == 0) return b;
  if (b.size() == 0) return a;
  return a + b;
}

/// One sample: the period with the held inputs, the sample torque, the record's row,
/// then the law. Returns the new command; run.ff and run.tau_period updated.
void one_sample(StepKernel& kernel, QPLaw& law, const Vector& gain, const SampleBuffers& b,
                long k, long row, int n, const double* z_d, const double* zdot,
                const double* zdot_next, QPRun& run, QPLogRow& log_row) {
  const QPLawConfig& c = law.config();
  const long nt = static_cast<long>(c.theta_idx_v.size());
  const double closure =
      n > 0 ? kernel.advance(n, run.tau_period, gain, run.command).closure_max : 0.0;
  QPSample s;
  s.k = k;
  s.q = kernel.q();
  s.v = kernel.v();
  s.pre = law.sample_torque(s.q);
  kernel.record_sample(row, closure, gain, run.command, add_torques(s.pre, run.ff), b);
  s.z = b.z + 12 * row;
  s.h = b.h + 12 * row;
  s.rotation = b.rotation + 9 * row;
  s.b = &b;
  s.theta.resize(nt);
  for (long i = 0; i < nt; ++i) s.theta(i) = s.q(c.theta_idx_q[static_cast<size_t>(i)]);
  s.theta_dot = Eigen::Map<const Vector>(b.v_theta + nt * row, nt);
  std::copy(z_d, z_d + 12, s.z_d);
  if (zdot) std::copy(zdot, zdot + 12, s.zdot);
  s.has_next = zdot_next != nullptr;
  if (zdot_next) std::copy(zdot_next, zdot_next + 12, s.zdot_next);
  s.h_d = run.h_desired.data();
  Vector x, ff;
  const auto start = std::chrono::steady_clock::now();
  law.command(s, x, ff, log_row);
  run.law_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.command = x;
  run.ff = ff;
  run.tau_period = add_torques(s.pre, ff);
}

void check_run(StepKernel& kernel, QPLaw& law, const Vector& gain, const QPRun& run) {
  const long nt = static_cast<long>(kernel.theta_indices().size());
  if (static_cast<long>(law.config().theta_idx_v.size()) != nt || gain.size() != nt ||
      run.command.size() != nt || run.h_desired.size() != 12 ||
      (run.ff.size() && run.ff.size() != nt) ||
      (run.tau_period.size() && run.tau_period.size() != nt))
    throw InputError("the QP law's or the run's inputs have the wrong size");
  if (law.kinematics().nq() != kernel.nq() || law.kinematics().nv() != kernel.nv())
    throw InputError("the QP law's model is not the kernel's");
}

}  // namespace

void run_qp(StepKernel& kernel, QPLaw& law, const Vector& gain, const SampleBuffers& b,
            QPRun& run) {
  check_run(kernel, law, gain, run);
  if (run.begin < 0 || run.end > b.rows || run.begin > run.end)
    throw InputError("the samples to run are outside the record arrays");
  const long nt = static_cast<long>(kernel.theta_indices().size());
  for (long k = run.begin; k < run.end; ++k) {
    const int n = k ? run.n_sub : run.first_steps;
    const long next = std::min(k + 1, b.rows - 1);
    QPLogRow row;
    one_sample(kernel, law, gain, b, k, k, n, run.z_desired + 12 * k,
               run.zdot_desired + 12 * k, run.zdot_desired + 12 * next, run, row);
    std::copy(run.command.data(), run.command.data() + nt, run.commands + nt * k);
    if (run.ff.size()) std::copy(run.ff.data(), run.ff.data() + nt, run.torques + nt * k);
    const double values[8] = {row.task_rate_error, row.active, row.iterations, row.solved,
                              row.pose_error, row.change, row.accuracy, row.rate};
    std::copy(values, values + 8, run.log + 8 * k);
  }
}

void settle_qp(StepKernel& kernel, QPLaw& law, const Vector& gain, const SampleBuffers& b,
               QPRun& run) {
  check_run(kernel, law, gain, run);
  if (b.rows < 1) throw InputError("the settling record needs one row");
  const double zero[12] = {};
  run.periods = 0;
  run.v_max = 0.0;
  while (run.periods < run.rest_periods) {
    QPLogRow row;
    one_sample(kernel, law, gain, b, -1, 0, run.periods ? run.n_sub : 0, run.z_desired, zero,
               nullptr, run, row);
    ++run.periods;
    run.v_max = kernel.v().cwiseAbs().maxCoeff();
    if (run.periods > 1 && run.v_max < run.rest_tolerance) break;
  }
}

}  // namespace flexarm_kernel
