// WarmBoxQP through ProxSuite's C++ dense API (see box_qp.hpp).
#include "box_qp.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

namespace flexarm_kernel {

namespace dense = proxsuite::proxqp::dense;

struct WarmBoxQP::Impl {
  dense::QP<double> qp;
  Impl(long n, double eps_abs) : qp(n, 0, 0, true) {
    qp.settings.eps_abs = eps_abs;
    qp.settings.eps_rel = 0.0;
    qp.settings.verbose = false;
    qp.settings.initial_guess =
        proxsuite::proxqp::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
  }
};

WarmBoxQP::WarmBoxQP(long n, double eps_abs) : impl_(std::make_unique<Impl>(n, eps_abs)) {}

WarmBoxQP::~WarmBoxQP() = default;

const BoxResult& WarmBoxQP::solve(const Matrix& H, const Vector& g, const Vector& l,
                                  const Vector& u) {
  auto& qp = impl_->qp;
  using proxsuite::nullopt;
  if (!ready_) {
    qp.init(H, g, nullopt, nullopt, nullopt, nullopt, nullopt, l, u);
    ready_ = true;
  } else {
    qp.update(H, g, nullopt, nullopt, nullopt, nullopt, nullopt, l, u);
  }
  qp.solve();
  const auto& res = qp.results;
  out_.x = res.x;
  out_.z = res.z.tail(H.rows());
  out_.iterations = static_cast<int>(res.info.iter);
  out_.solved = res.info.status == proxsuite::proxqp::QPSolverOutput::PROXQP_SOLVED;
  return out_;
}

}  // namespace flexarm_kernel
