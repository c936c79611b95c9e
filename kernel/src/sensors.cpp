// The wrist-sensor solve of flexarm.dynamics.forward_dynamics (eqs. 20-22 and the
// hand wrenches), the kinematics the controller reads, and the tree solve's checks.
#include "step_impl.hpp"

#include <pinocchio/multibody/visitor.hpp>

namespace flexarm_kernel {

namespace {
using RefVector = Eigen::Ref<const Vector>;  // the argument types of Pinocchio's passes

// NLEForwardStep (rnea.hxx) and ForwardKinematicSecondStep's acceleration (kinematics.hxx)
// at joint i, verbatim: one jcalc, liMi and v for both (each pass computes them with the
// same formulas). The placements oMi and Jacobian columns J that forwardKinematics and
// crba also write are the tree step's forward pass's, and so are crba's oYcrb = oMi
// act(I) (oinertias, but for a massless body, which the pass leaves zero).
struct DenseSensorForward : pinocchio::fusion::JointUnaryVisitorBase<DenseSensorForward> {
  typedef boost::fusion::vector<const pinocchio::Model&, pinocchio::Data&, const RefVector&,
                                const RefVector&, const RefVector&>
      ArgsType;

  template <typename JointModel>
  static void algo(const pinocchio::JointModelBase<JointModel>& jmodel,
                   pinocchio::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const pinocchio::Model& model, pinocchio::Data& data, const RefVector& q,
                   const RefVector& v, const RefVector& a) {
    const pinocchio::JointIndex i = jmodel.id();
    const pinocchio::JointIndex parent = model.parents[i];
    jmodel.calc(jdata.derived(), q.derived(), v.derived());
    data.liMi[i] = model.jointPlacements[i] * jdata.M();
    data.v[i] = jdata.v();
    if (parent > 0) data.v[i] += data.liMi[i].actInv(data.v[parent]);
    data.a_gf[i] = jdata.c() + (data.v[i] ^ jdata.v());
    data.a_gf[i] += data.liMi[i].actInv(data.a_gf[parent]);
    data.f[i] = model.inertias[i] * data.a_gf[i] + model.inertias[i].vxiv(data.v[i]);
    data.a[i] =
        jdata.S() * jmodel.JointMappedVelocitySelector(a) + jdata.c() + (data.v[i] ^ jdata.v());
    data.a[i] += data.liMi[i].actInv(data.a[parent]);
    if (model.inertias[i].mass() == 0.0)
      data.oYcrb[i] = data.oMi[i].act(model.inertias[i]);
    else
      data.oYcrb[i] = data.oinertias[i];
  }
};

// NLEBackwardStep and CrbaWorldConventionBackwardStep (crba.hxx) at joint i, verbatim
// (models without mimic joints).
struct DenseSensorBackward : pinocchio::fusion::JointUnaryVisitorBase<DenseSensorBackward> {
  typedef boost::fusion::vector<const pinocchio::Model&, pinocchio::Data&> ArgsType;

  template <typename JointModel>
  static void algo(const pinocchio::JointModelBase<JointModel>& jmodel,
                   pinocchio::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const pinocchio::Model& model, pinocchio::Data& data) {
    algo_impl(jmodel, jdata, model, data);
  }

  template <typename JointModel>
  static void algo_impl(const pinocchio::JointModelBase<JointModel>& jmodel,
                        pinocchio::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                        const pinocchio::Model& model, pinocchio::Data& data) {
    typedef typename pinocchio::SizeDepType<JointModel::NV>::template ColsReturn<
        pinocchio::Data::Matrix6x>::Type ColsBlock;
    const pinocchio::JointIndex i = jmodel.id();
    const pinocchio::JointIndex parent = model.parents[i];
    jmodel.JointMappedVelocitySelector(data.nle) += jdata.S().transpose() * data.f[i];
    if (parent > 0) data.f[parent] += data.liMi[i].act(data.f[i]);
    ColsBlock Ag_cols = jmodel.jointCols(data.Ag);
    ColsBlock J_cols = jmodel.jointExtendedModelCols(data.J);
    pinocchio::motionSet::inertiaAction(data.oYcrb[i], J_cols, Ag_cols);
    data.M.block(jmodel.idx_v(), jmodel.idx_v(), jmodel.nv(), data.nvSubtree[i]).noalias() =
        J_cols.transpose() * data.Ag.middleCols(jmodel.idx_v(), data.nvSubtree[i]);
    data.oYcrb[parent] += data.oYcrb[i];
  }

  static void algo_impl(const pinocchio::JointModelBase<pinocchio::JointModelMimic>&,
                        pinocchio::JointDataBase<pinocchio::JointDataMimic>&,
                        const pinocchio::Model&, pinocchio::Data&) {
    throw InputError("the fused sensor passes do not take mimic joints");
  }
};
}  // namespace

void dense_sensor_passes(const pinocchio::Model& model, pinocchio::Data& data, const Vector& q,
                         const Vector& v, const Vector& zero_a) {
  const RefVector qr(q), vr(v), ar(zero_a);
  data.nle.setZero();
  data.v[0].setZero();
  data.a_gf[0] = -model.gravity;
  data.a[0].setZero();
  data.oYcrb[0].setZero();
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i)
    DenseSensorForward::run(model.joints[i], data.joints[i],
                            DenseSensorForward::ArgsType(model, data, qr, vr, ar));
  for (pinocchio::JointIndex i = static_cast<pinocchio::JointIndex>(model.njoints - 1); i > 0; --i)
    DenseSensorBackward::run(model.joints[i], data.joints[i],
                             DenseSensorBackward::ArgsType(model, data));
  data.M.diagonal() += model.armature;
}

Sensors StepKernel::sense(const Vector& tau) {
  Sensors out;
  sense_into(tau, out);
  return out;
}

void StepKernel::sense_into(const Vector& tau, Sensors& out) {
  Impl& s = *impl_;
  if (tau.size() != s.n_theta) throw InputError("tau must have one entry per actuated joint");
  std::array<Vector6, 2> bias;
  KKTResult& sol = s.sensor_sol;
  if (!(s.tree_mode && s.tree_sensors && s.sense_tree(tau, bias))) s.sense_dense(tau, bias);
  out.ddq = sol.x;
  out.rank = sol.rank;
  out.f_r.setZero();
  for (long k = 0; k < s.m; ++k) out.f_r(s.cfg.constrained[k]) = sol.multiplier(k);
  // hand_wrenches (flexarm.dynamics): half of the object's Newton-Euler wrench +- f_r.
  const double m_half = 0.5 * s.cfg.object_mass;
  const Matrix3 I_half = 0.5 * s.cfg.object_inertia;
  const Vector3 g0 = s.model.gravity.linear();
  for (int i = 0; i < 2; ++i) {
    const double sign = i == 0 ? 1.0 : -1.0;
    const Vector6 acc = s.J[i] * sol.x + bias[i];
    const Vector6 twist = s.J[i] * s.v;
    const Matrix3& R = s.oMb[i].rotation();
    const Matrix3 Iw = R * I_half * R.transpose();
    const Vector3 w = twist.tail<3>();
    Vector6 fb;
    fb.head<3>() = m_half * (acc.head<3>() - g0) + sign * out.f_r.head<3>();
    fb.tail<3>() = Iw * acc.tail<3>() + pinocchio::skew(w) * (Iw * w) + sign * out.f_r.tail<3>();
    out.f_b.row(i) = fb.transpose();
    const Vector3 stick = -(R * s.cfg.grasp_translations[i]);
    Vector6 fh = fb;
    fh.tail<3>() += pinocchio::skew(stick) * fh.head<3>();
    out.f_h.row(i) = fh.transpose();
  }
}

void StepKernel::set_tree_sensors(bool on) { impl_->tree_sensors = on; }

Kinematics StepKernel::kinematics() const {
  Kinematics k;
  kinematics_into(k);
  return k;
}

void StepKernel::kinematics_into(Kinematics& k) const {
  const Impl& s = *impl_;
  k.J_object.resize(12, s.nv);
  k.J_object.topRows<6>() = s.J[0];
  k.J_object.bottomRows<6>() = s.J[1];
  for (int i = 0; i < 2; ++i) {
    k.rotation[i] = s.oMb[i].rotation();
    k.translation[i] = s.oMb[i].translation();
  }
}

const std::vector<int>& StepKernel::theta_indices() const { return impl_->cfg.theta_idx_v; }
std::array<Vector3, 2> StepKernel::grasp_translations() const {
  return impl_->cfg.grasp_translations;
}

Matrix StepKernel::mass_matrix() const { return impl_->mass(); }
Vector StepKernel::nonlinear_effects() const { return impl_->nonlinear(); }

void StepKernel::tree_factorize(const Vector& d) {
  Impl& s = *impl_;
  if (d.size() != s.nv || !d.allFinite()) throw InputError("d must be finite, one entry per v");
  if (!s.tree_mode) s.tree = TreeFactor(s.model, s.H_extra);
  s.tree.forward_pass(s.model, s.data, s.q, s.v);
  s.pass_current = true;
  s.tree.factorize(s.data, d);
}

Matrix StepKernel::tree_solve(const Matrix& R) {
  if (R.rows() != impl_->nv) throw InputError("R must have nv rows");
  Matrix X = R;
  impl_->tree.solve_in_place(X);
  return X;
}

void StepKernel::tree_kkt(const Vector& rhs, const Matrix& A, const Vector& b, Vector& x,
                          Vector& mu, int& rank) {
  Impl& s = *impl_;
  if (rhs.size() != s.nv || A.cols() != s.nv || b.size() != A.rows())
    throw InputError("rhs (nv,), A (m, nv) and b (m,) disagree in size");
  KKTResult r;
  SchurKKT kkt(s.cfg.rank_tol);
  kkt.solve(s.tree, rhs, A, b, r);
  x = r.x;
  mu = r.multiplier;
  rank = r.rank;
}

}  // namespace flexarm_kernel
