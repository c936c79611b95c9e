// The step's KKT by the Schur complement of the tree factorisation (schur.hpp).
#include "schur.hpp"

#include <proxsuite/linalg/dense/ldlt.hpp>

namespace flexarm_kernel {

namespace veg = proxsuite::linalg::veg;

struct SchurKKT::Ldlt {
  using L = proxsuite::linalg::dense::Ldlt<double>;
  L ldlt;
  veg::Vec<unsigned char> memory;  // as proxsuite::proxqp::dense::Workspace's ldl_stack
  long size = -1;
  void reserve(long r) {
    if (r == size) return;
    memory.resize_for_overwrite((L::factorize_req(r) | L::solve_in_place_req(r)).alloc_req());
    ldlt.reserve_uninit(r);
    size = r;
  }
  veg::dynstack::DynStackMut stack() {
    return veg::dynstack::DynStackMut{veg::tags::from_slice_mut, memory.as_mut()};
  }
};

SchurKKT::SchurKKT(double rank_tol) : rank_tol_(rank_tol), ldlt_(std::make_unique<Ldlt>()) {}
SchurKKT::~SchurKKT() = default;

void SchurKKT::solve(TreeFactor& tree, const Vector& rhs, const Matrix& A, const Vector& b,
                     KKTResult& out, bool body_forces) {
  const long n = rhs.size(), m = A.rows();
  red_.reduce(A, b, rank_tol_);
  const Matrix& Ar = *red_.A;
  const long r = red_.r;
  R_.resize(n, 1 + r);
  R_.col(0) = rhs;
  R_.rightCols(r) = Ar.transpose();
  tree.solve_in_place(R_, body_forces);
  out.x = R_.col(0);
  out.rank = static_cast<int>(r);
  out.iterations = 0;
  if (r == 0) {
    out.multiplier.setZero(m);
    return;
  }
  S_.noalias() = Ar.lazyProduct(R_.rightCols(r));
  mu_.noalias() = Ar.lazyProduct(out.x);
  mu_ -= *red_.b;
  Ldlt& f = *ldlt_;
  f.reserve(r);
  auto stack = f.stack();
  f.ldlt.factorize(S_, stack);
  const auto d = f.ldlt.d();
  for (long i = 0; i < r; ++i)
    if (!(d(i) > 0.0)) throw SolverError("the step's constraint Schur complement is singular");
  f.ldlt.solve_in_place(mu_, stack);
  out.x.noalias() -= R_.rightCols(r).lazyProduct(mu_);
  red_.expand(mu_, m, out.multiplier);
}

}  // namespace flexarm_kernel
