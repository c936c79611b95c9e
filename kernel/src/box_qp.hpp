// One dense ProxSuite QP with box constraints only, created once, updated and
// warm-started: flexarm.control.laws.box_qp.WarmBoxQP in C++ (the same settings).
#pragma once

#include <memory>

#include "kernel.hpp"

namespace flexarm_kernel {

/// ProxSuite's answer to one box QP.
struct BoxResult {
  Vector x;            // the solution [rad/s]
  Vector z;            // the box multipliers (n,)
  int iterations = 0;  // ProxSuite iterations
  bool solved = false; // PROXQP_SOLVED
};

/// min 1/2 x^T H x + g^T x  s.t.  l <= x <= u; eps_abs as given, eps_rel 0, warm start
/// with the previous result (set before init, as the Python class does).
class WarmBoxQP {
 public:
  WarmBoxQP(long n, double eps_abs);
  ~WarmBoxQP();
  WarmBoxQP(const WarmBoxQP&) = delete;
  WarmBoxQP& operator=(const WarmBoxQP&) = delete;

  /// Initialise again at the next solve (a new run).
  void reset() { ready_ = false; }
  /// init (first call) or update (H, g, l, u; the preconditioner kept), then solve.
  const BoxResult& solve(const Matrix& H, const Vector& g, const Vector& l, const Vector& u);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool ready_ = false;
  BoxResult out_;
};

}  // namespace flexarm_kernel
