// Articulated-body factorisation of H = M(q) + X on the kinematic tree (tree.hpp).
//
// Joint i's subtree, its own coordinates x_i eliminated, leaves a quadratic form
// in w = [a_p; x_O]: a_p the spatial velocity change of the parent body (world
// frame, 6) and x_O the open ancestor coordinates it is coupled with through X.
// Before elimination the form is F on [a_i; x_i; x_O] (body i's inertia, the
// children's reduced forms, X's entries of joint i); with a_i = a_p + S_i x_i it
// becomes G on [a_p; x_i; x_O] and x_i is eliminated by its Schur complement:
//
//   G_pi = F_aa S + F_ai,  G_ii = F_ii + S^T G_pi + F_ai^T S,  G_Oi = F_aO^T S + F_Oi,
//   U = [G_pi; G_Oi],  P = G_ww - U G_ii^{-1} U^T  (added to the parent's F).
//
// A joint with one coordinate and nothing open ("simple") is ABA's step:
// u = F_aa S, d = S^T u + X_ii, P = F_aa - u u^T / d; one coordinate with open
// ones ("scalar") is the same with the rows of x_O carried along; a joint of
// several coordinates ("block") takes dense blocks.
#include "tree.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Cholesky>
#include <pinocchio/multibody/visitor.hpp>

namespace flexarm_kernel {

namespace {
struct ForwardStep : pinocchio::fusion::JointUnaryVisitorBase<ForwardStep> {
  typedef boost::fusion::vector<const pinocchio::Model&, pinocchio::Data&, const Vector&,
                                const Vector&, bool>
      ArgsType;

  template <typename JointModel>
  static void algo(const pinocchio::JointModelBase<JointModel>& jmodel,
                   pinocchio::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const pinocchio::Model& model, pinocchio::Data& data, const Vector& q,
                   const Vector& v, bool massless) {
    const pinocchio::JointIndex i = jmodel.id();
    const pinocchio::JointIndex parent = model.parents[i];
    jmodel.calc(jdata.derived(), q, v);
    const pinocchio::SE3 liMi = model.jointPlacements[i] * jdata.M();  // not stored: unread
    if (parent > 0)
      data.oMi[i] = data.oMi[parent] * liMi;
    else
      data.oMi[i] = liMi;
    jmodel.jointCols(data.J) = data.oMi[i].act(jdata.S());
    data.ov[i] = data.oMi[i].act(jdata.v());
    data.oa_gf[i] = data.oMi[i].act(jdata.c());
    if (parent > 0) {
      data.oa_gf[i] += (data.ov[parent] ^ data.ov[i]);
      data.ov[i] += data.ov[parent];
    }
    data.oa_gf[i] += data.oa_gf[parent];
    if (massless) {
      data.oinertias[i].setZero();
      data.of[i].setZero();
      return;
    }
    data.oinertias[i] = data.oMi[i].act(model.inertias[i]);
    const pinocchio::Force h = data.oinertias[i] * data.ov[i];  // the momentum (not stored)
    data.of[i] = data.oinertias[i] * data.oa_gf[i] + data.ov[i].cross(h);
  }
};

bool is_ancestor(const pinocchio::Model& model, int anc, int j) {
  for (int k = j; k > 0; k = static_cast<int>(model.parents[k]))
    if (k == anc) return true;
  return anc == 0;
}

void check_pivot(double d, int joint) {
  if (!(d > 0.0) || !std::isfinite(d))
    throw SolverError("the step matrix is not positive definite (joint " +
                      std::to_string(joint) + ")");
}
}  // namespace

void TreeFactor::forward_pass(const pinocchio::Model& model, pinocchio::Data& data,
                              const Vector& q, const Vector& v) const {
  data.oa_gf[0] = -model.gravity;
  data.ov[0].setZero();
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i)
    ForwardStep::run(model.joints[i], data.joints[i],
                     ForwardStep::ArgsType(model, data, q, v, joints_[i].massless));
}

TreeFactor::TreeFactor(const pinocchio::Model& model, const Matrix& X_const) : nv_(model.nv) {
  const int nj = static_cast<int>(model.njoints);
  if (X_const.rows() != nv_ || X_const.cols() != nv_)
    throw InputError("the constant step matrix part has the wrong size");
  if (!(X_const.array() == X_const.transpose().array()).all())
    throw InputError("the step matrix's spring and damping part must be symmetric");
  joints_.resize(nj);
  body_forces_.assign(nj, Vector6::Zero());
  std::vector<int> joint_of(nv_, 0);
  for (int i = 1; i < nj; ++i) {
    Joint& J = joints_[i];
    J.parent = static_cast<int>(model.parents[i]);
    J.iv = model.idx_vs[i];
    J.nv = model.nvs[i];
    J.massless = model.inertias[i].matrix().isZero(0.0);
    for (int k = 0; k < J.nv; ++k) joint_of[J.iv + k] = i;
  }
  // Open sets: an entry X(a, b), joint(a) a strict ancestor of joint(b), is open on
  // the path from joint(b) up to, not including, joint(a).
  for (long a = 0; a < nv_; ++a)
    for (long b = a + 1; b < nv_; ++b) {
      if (X_const(a, b) == 0.0) continue;
      int ja = joint_of[a], jb = joint_of[b];
      if (ja == jb) continue;
      long anc = a;
      if (is_ancestor(model, jb, ja)) {
        std::swap(ja, jb);
        anc = b;
      } else if (!is_ancestor(model, ja, jb)) {
        throw InputError("the springs or damping couple coordinates " + std::to_string(a) +
                         " and " + std::to_string(b) +
                         " of joints on different branches; the kernel's tree solve needs "
                         "couplings between a joint and its ancestors only");
      }
      for (int j = jb; j != ja; j = joints_[j].parent) {
        auto& o = joints_[j].open;
        if (std::find(o.begin(), o.end(), anc) == o.end()) o.push_back(static_cast<int>(anc));
      }
    }
  for (int i = 1; i < nj; ++i) {
    Joint& J = joints_[i];
    std::sort(J.open.begin(), J.open.end());
    max_open_ = std::max<int>(max_open_, static_cast<int>(J.open.size()));
    if (J.nv != 1)
      J.kind = Kind::Block;
    else if (!J.open.empty() && J.kind == Kind::Simple)
      J.kind = Kind::Scalar;
    if (!J.open.empty() && J.parent > 0 && joints_[J.parent].kind == Kind::Simple)
      joints_[J.parent].kind = Kind::Scalar;  // children's open rows reach the parent
  }
  for (int i = 1; i < nj; ++i) {
    Joint& J = joints_[i];
    const long c = static_cast<long>(J.open.size()), k = J.nv + c;
    J.X_rest.setZero(J.nv, k);
    for (int r = 0; r < J.nv; ++r) {
      for (int s = 0; s < J.nv; ++s)
        if (r != s) J.X_rest(r, s) = X_const(J.iv + r, J.iv + s);
      for (long m = 0; m < c; ++m) J.X_rest(r, J.nv + m) = X_const(J.iv + r, J.open[m]);
    }
    if (J.parent > 0) {
      const Joint& P = joints_[J.parent];
      for (int o : J.open) {
        if (o >= P.iv && o < P.iv + P.nv) {
          J.to_parent.push_back(o - P.iv);
        } else {
          const auto it = std::find(P.open.begin(), P.open.end(), o);
          J.to_parent.push_back(P.nv + static_cast<int>(it - P.open.begin()));
        }
      }
    }
    if (J.kind != Kind::Simple) {
      J.Far.setZero(6, k);
      J.Frr.setZero(k, k);
      J.uo.setZero(c);
      J.lr.setZero(k, MAX_COLS);
      J.y.setZero(J.nv, MAX_COLS);
    }
    if (J.kind == Kind::Block) {
      J.U.setZero(6 + c, J.nv);
      J.Dinv.setZero(J.nv, J.nv);
    }
    J.S.setZero(6, J.nv);
  }
  xdiag_ = X_const.diagonal() + model.armature;  // crba's M holds the rotor inertias
}

void TreeFactor::factorize(const pinocchio::Data& data, const Vector& d) {
  const int nj = static_cast<int>(joints_.size());
  for (int i = 1; i < nj; ++i) {
    Joint& J = joints_[i];
    J.S = data.J.middleCols(J.iv, J.nv);
    J.faa_set = !J.massless;  // a massless body's F_aa is zero until a child adds to it
    if (J.faa_set) data.oinertias[i].matrix(J.Faa);
    if (J.kind != Kind::Simple) {
      const long c = static_cast<long>(J.open.size());
      J.Far.setZero();
      J.Frr.setZero();
      for (int r = 0; r < J.nv; ++r) J.Frr(r, r) = d(J.iv + r) + xdiag_(J.iv + r);
      J.Frr.topRows(J.nv) += J.X_rest;
      J.Frr.bottomLeftCorner(c, J.nv) += J.X_rest.rightCols(c).transpose();
    }
  }
  for (int i = nj - 1; i > 0; --i) {
    Joint& J = joints_[i];
    if (!J.faa_set) {  // a massless leaf
      J.Faa.setZero();
      J.faa_set = true;
    }
    if (J.kind == Kind::Scalar) {
      factor_scalar(J);
      continue;
    }
    if (J.kind == Kind::Block) {
      factor_block(J);
      continue;
    }
    J.u.noalias() = J.Faa * J.S.col(0);
    const double dd = J.S.col(0).dot(J.u) + d(J.iv) + xdiag_(J.iv);
    check_pivot(dd, i);
    J.dinv = 1.0 / dd;
    if (J.parent > 0) add_reduced(joints_[J.parent], J.Faa, J.u, J.dinv);
  }
}

// P.Faa += F, then P.Faa -= (dinv u) u^T column by column as Eigen's outer product
// does (each element (P + F) - u_c (dinv u_r), the same operations). A massless
// parent's first child writes 0 + F - ... (the sum with the zero it replaces, which
// turns a -0 into +0 as before) without zeroing it first.
void TreeFactor::add_reduced(Joint& P, const Matrix6& F, const Vector6& u, double dinv) {
  const Vector6 du = dinv * u;
  if (P.faa_set) {
    for (int c = 0; c < 6; ++c) P.Faa.col(c) = (P.Faa.col(c) + F.col(c)) - u(c) * du;
  } else {
    for (int c = 0; c < 6; ++c) P.Faa.col(c) = (Vector6::Zero() + F.col(c)) - u(c) * du;
    P.faa_set = true;
  }
}

// P.Faa += F (F the whole term), a massless parent's first write 0 + F.
void TreeFactor::add_faa(Joint& P, const Matrix6& F) {
  if (P.faa_set) {
    P.Faa += F;
  } else {
    P.Faa = Matrix6::Zero() + F;
    P.faa_set = true;
  }
}

void TreeFactor::factor_scalar(Joint& J) {
  const long c = static_cast<long>(J.open.size());
  const auto s = J.S.col(0);
  const auto Fai = J.Far.col(0);
  J.u.noalias() = J.Faa * s;
  const double gii = J.Frr(0, 0) + s.dot(J.u) + 2.0 * Fai.dot(s);
  J.u += Fai;
  for (long m = 0; m < c; ++m) J.uo(m) = J.Far.col(1 + m).dot(s) + J.Frr(1 + m, 0);
  check_pivot(gii, static_cast<int>(&J - joints_.data()));
  J.dinv = 1.0 / gii;
  if (J.parent == 0) return;
  Joint& P = joints_[J.parent];
  add_reduced(P, J.Faa, J.u, J.dinv);
  for (long m = 0; m < c; ++m) {
    const int pm = J.to_parent[m];
    P.Far.col(pm) += J.Far.col(1 + m) - (J.dinv * J.uo(m)) * J.u;
    for (long n = 0; n < c; ++n)
      P.Frr(pm, J.to_parent[n]) += J.Frr(1 + m, 1 + n) - J.dinv * J.uo(m) * J.uo(n);
  }
}

void TreeFactor::factor_block(Joint& J) {
  const long nv = J.nv, c = static_cast<long>(J.open.size());
  const auto S = J.S.leftCols(nv);
  const Matrix Fai = J.Far.leftCols(nv);
  Matrix Gpi = J.Faa * S + Fai;
  Matrix Gii = J.Frr.topLeftCorner(nv, nv);
  Gii.noalias() += S.transpose() * Gpi;
  Gii.noalias() += Fai.transpose() * S;
  J.U.topRows(6) = Gpi;
  J.U.bottomRows(c).noalias() = J.Far.rightCols(c).transpose() * S;
  J.U.bottomRows(c) += J.Frr.bottomLeftCorner(c, nv);
  Eigen::LLT<Matrix> llt(Gii);
  if (llt.info() != Eigen::Success || !Gii.allFinite())
    throw SolverError("the step matrix is not positive definite (a multi-coordinate joint)");
  J.Dinv = llt.solve(Matrix::Identity(nv, nv));
  if (J.parent == 0) return;
  Joint& P = joints_[J.parent];
  const Matrix Pw = -(J.U * J.Dinv) * J.U.transpose();  // - U G_ii^{-1} U^T on [a_p; x_O]
  add_faa(P, J.Faa + Pw.topLeftCorner<6, 6>());
  for (long m = 0; m < c; ++m) {
    const int pm = J.to_parent[m];
    P.Far.col(pm) += J.Far.col(nv + m) + Pw.block(0, 6 + m, 6, 1);
    for (long n = 0; n < c; ++n)
      P.Frr(pm, J.to_parent[n]) += J.Frr(nv + m, nv + n) + Pw(6 + m, 6 + n);
  }
}

void TreeFactor::solve_in_place(Eigen::Ref<Matrix> R, bool with_body_forces) {
  for (long c0 = 0; c0 < R.cols(); c0 += MAX_COLS)
    solve_chunk(R.middleCols(c0, std::min<long>(MAX_COLS, R.cols() - c0)),
                with_body_forces && c0 == 0);
}

void TreeFactor::solve_chunk(Eigen::Ref<Matrix> R, bool with_body_forces) {
  const int nj = static_cast<int>(joints_.size());
  const long k = R.cols();
  for (int i = 1; i < nj; ++i) {
    Joint& J = joints_[i];
    J.la.resize(6, k);
    if (with_body_forces) {
      J.la.col(0) = body_forces_[i];
      J.la.rightCols(k - 1).setZero();
    } else {
      J.la.setZero();
    }
    if (J.kind != Kind::Simple) {
      J.lr.leftCols(k).setZero();
      J.lr.topLeftCorner(J.nv, k) = R.middleRows(J.iv, J.nv);
    }
    J.ys.resize(k);
    J.a.resize(6, k);
  }
  for (int i = nj - 1; i > 0; --i) {  // backward: eliminate x_i
    Joint& J = joints_[i];
    if (J.kind != Kind::Simple) {
      back_general(J, k);
      continue;
    }
    const auto s = J.S.col(0);
    Cols6* lp = J.parent > 0 ? &joints_[J.parent].la : nullptr;
    for (long c = 0; c < k; ++c) {
      const auto la = J.la.col(c);
      const double y = J.dinv * (s.dot(la) + R(J.iv, c));
      J.ys(c) = y;
      if (lp) lp->col(c) += la - y * J.u;
    }
  }
  for (int i = 1; i < nj; ++i) {  // forward: x_i from the parent's motion and x_O
    Joint& J = joints_[i];
    if (J.kind != Kind::Simple) {
      forward_general(J, R, k);
      continue;
    }
    const auto s = J.S.col(0);
    for (long c = 0; c < k; ++c) {
      double x = J.ys(c);
      if (J.parent > 0) {
        const auto ap = joints_[J.parent].a.col(c);
        x -= J.dinv * J.u.dot(ap);
        J.a.col(c) = ap + x * s;
      } else {
        J.a.col(c) = x * s;
      }
      R(J.iv, c) = x;
    }
  }
}

void TreeFactor::back_general(Joint& J, long k) {
  const long nv = J.nv, c = static_cast<long>(J.open.size());
  Joint* P = J.parent > 0 ? &joints_[J.parent] : nullptr;
  if (J.kind == Kind::Scalar) {
    const auto s = J.S.col(0);
    for (long col = 0; col < k; ++col) {
      const auto la = J.la.col(col);
      const double y = J.dinv * (s.dot(la) + J.lr(0, col));
      J.ys(col) = y;
      if (!P) continue;
      P->la.col(col) += la - y * J.u;
      for (long m = 0; m < c; ++m) P->lr(J.to_parent[m], col) += J.lr(1 + m, col) - y * J.uo(m);
    }
    return;
  }
  Matrix lpi = J.lr.topLeftCorner(nv, k);
  lpi.noalias() += J.S.leftCols(nv).transpose() * J.la;
  J.y.leftCols(k).noalias() = J.Dinv * lpi;
  if (!P) return;
  P->la += J.la;
  P->la.noalias() -= J.U.topRows(6) * J.y.leftCols(k);
  for (long m = 0; m < c; ++m)
    P->lr.row(J.to_parent[m]).head(k) += J.lr.row(nv + m).head(k) - J.U.row(6 + m) * J.y.leftCols(k);
}

void TreeFactor::forward_general(Joint& J, Eigen::Ref<Matrix> R, long k) {
  const long nv = J.nv, c = static_cast<long>(J.open.size());
  const Cols6* ap = J.parent > 0 ? &joints_[J.parent].a : nullptr;
  if (J.kind == Kind::Scalar) {
    const auto s = J.S.col(0);
    for (long col = 0; col < k; ++col) {
      double t = ap ? J.u.dot(ap->col(col)) : 0.0;
      for (long m = 0; m < c; ++m) t += J.uo(m) * R(J.open[m], col);
      const double x = J.ys(col) - J.dinv * t;
      if (ap)
        J.a.col(col) = ap->col(col) + x * s;
      else
        J.a.col(col) = x * s;
      R(J.iv, col) = x;
    }
    return;
  }
  Matrix w = Matrix::Zero(6 + c, k);
  if (ap) w.topRows(6) = *ap;
  for (long m = 0; m < c; ++m) w.row(6 + m) = R.row(J.open[m]);
  Matrix x = J.y.leftCols(k);
  x.noalias() -= J.Dinv * (J.U.transpose() * w);
  if (ap)
    J.a = *ap;
  else
    J.a.setZero(6, k);
  J.a.noalias() += J.S.leftCols(nv) * x;
  R.middleRows(J.iv, nv) = x;
}

}  // namespace flexarm_kernel
