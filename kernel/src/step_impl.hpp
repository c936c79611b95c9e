// StepKernel's state and its physics step (the implementation behind kernel.hpp's
// pimpl), shared by step.cpp (the step, advance) and sensors.cpp (the wrist-sensor
// solve, kinematics, the tree solve's checks). See step.cpp for the scheme.
#pragma once

#include <cmath>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include "kernel.hpp"
#include "kkt.hpp"
#include "model_io.hpp"
#include "schur.hpp"
#include "tree.hpp"

namespace flexarm_kernel {

constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;

/// nonLinearEffects(q, v), forwardKinematics(q, v, zero_a) and crba(q, WORLD) bit for bit
/// (data.nle, v, a, a_gf, f and the upper triangle of M with the armature; not crba's
/// centroidal map), in one forward and one backward visit that take the placements,
/// joint Jacobians and body inertias of the tree step's forward pass at the same (q, v)
/// (sensors.cpp). No mimic joints.
void dense_sensor_passes(const pinocchio::Model& model, pinocchio::Data& data, const Vector& q,
                         const Vector& v, const Vector& zero_a);

struct StepKernel::Impl {
  Config cfg;
  pinocchio::Model model;
  pinocchio::Data data;
  KKTSolver step_solver, sensor_solver;
  bool tree_mode = true;  // StepSolver::Tree
  TreeFactor tree;
  SchurKKT schur;
  // The wrist-sensor solve on the tree (tree step): M factorised on the step's own
  // forward pass (no crba, nonLinearEffects, forwardKinematics or ProxSuite).
  TreeFactor mass_tree;
  SchurKKT sensor_schur;
  Vector zero_d;  // M's "extra" diagonal: none (the armature is the tree's own)
  bool tree_sensors = false;  // StepKernel::set_tree_sensors
  bool has_mimic = false;     // the model has mimic joints (update() zeroes J)
  bool m_current = false;     // M holds the mass matrix of the current state
  bool nle_current = false;   // nle holds the nonlinear effects of the current state
  bool pass_current = false;  // data holds forward_pass() of the current state
  long nv = 0, nq = 0, m = 0, n_theta = 0, n_e = 0;
  Vector q, v;
  Matrix M;
  Vector nle;
  std::array<Eigen::Matrix<double, 6, Eigen::Dynamic>, 2> J;
  std::array<pinocchio::SE3, 2> oMb;
  Vector d_struct;  // structural damping on the diagonal (uncoupled springs), or zero
  Matrix H_extra;   // dt C (coupled springs) + dt^2 K (implicit springs), as SemiImplicitEuler
  bool has_extra = false;
  // H_extra's nonzero entries (the tree step's H_extra v, O(nv) for the link models)
  std::vector<std::array<long, 2>> extra_at;
  std::vector<double> extra_value;
  // scratch
  Matrix H, A;
  Vector f, g, bvec, e, dq, Ke, dvec, q_next, zero_a;
  Vector sf, sve, sspring, sb, sg;  // the wrist-sensor solve's scratch
  Vector6 closure_now = Vector6::Zero();  // c(q) of the current state
  bool a_current = false;
  KKTResult sol, sensor_sol;  // the step's and the wrist sensors' solutions (reused)

  explicit Impl(const Config& c)
      : cfg(c),
        step_solver(c.eps_abs, c.rank_tol, c.max_iter),
        sensor_solver(c.eps_abs, c.rank_tol, c.max_iter),
        tree_mode(c.step_solver == StepSolver::Tree),
        schur(c.rank_tol),
        sensor_schur(c.rank_tol) {
    load_model(cfg.model, model);
    data = pinocchio::Data(model);
    nv = model.nv;
    nq = model.nq;
    m = static_cast<long>(cfg.constrained.size());
    n_theta = static_cast<long>(cfg.theta_idx_v.size());
    n_e = static_cast<long>(cfg.e_idx_v.size());
    check();
    J[0].setZero(6, nv);
    J[1].setZero(6, nv);
    has_mimic = !model.mimicking_joints.empty();
    M.setZero(nv, nv);
    A.setZero(m, nv);
    bvec.setZero(m);
    d_struct.setZero(nv);
    H_extra.setZero(nv, nv);
    // FlexibleModel.coupled: any off-diagonal entry in K_ee or C_ee.
    const bool coupled = !cfg.K_ee.isDiagonal(0.0) || !cfg.C_ee.isDiagonal(0.0);
    if (cfg.damping) {
      if (coupled) {
        for (long a = 0; a < n_e; ++a)
          for (long b = 0; b < n_e; ++b)
            H_extra(cfg.e_idx_v[a], cfg.e_idx_v[b]) += cfg.dt * cfg.C_ee(a, b);
      } else {
        for (long k = 0; k < n_e; ++k) d_struct(cfg.e_idx_v[k]) = cfg.C_ee(k, k);
      }
    }
    if (cfg.implicit_springs) {
      const double dt2 = cfg.dt * cfg.dt;
      for (long a = 0; a < n_e; ++a)
        for (long b = 0; b < n_e; ++b)
          H_extra(cfg.e_idx_v[a], cfg.e_idx_v[b]) += dt2 * cfg.K_ee(a, b);
    }
    has_extra = (H_extra.array() != 0.0).any();
    for (long j = 0; j < nv; ++j)
      for (long i = 0; i < nv; ++i)
        if (H_extra(i, j) != 0.0) {
          extra_at.push_back({i, j});
          extra_value.push_back(H_extra(i, j));
        }
    if (tree_mode) {
      tree = TreeFactor(model, H_extra);
      mass_tree = TreeFactor(model, Matrix::Zero(nv, nv));
      zero_d.setZero(nv);
    }
    q = pinocchio::neutral(model);
    v.setZero(nv);
    update();
  }

  void check() const {
    auto in_range = [](const std::vector<int>& idx, long hi, const char* name) {
      for (int i : idx)
        if (i < 0 || i >= hi) throw InputError(std::string(name) + " holds an index out of range");
    };
    in_range(cfg.constrained, 6, "constrained");
    in_range(cfg.theta_idx_v, nv, "theta_idx_v");
    in_range(cfg.e_idx_v, nv, "e_idx_v");
    in_range(cfg.e_idx_q, nq, "e_idx_q");
    for (int fid : cfg.object_frames)
      if (fid < 0 || fid >= static_cast<int>(model.nframes))
        throw InputError("object_frames holds a frame id out of range");
    if (cfg.e_idx_q.size() != cfg.e_idx_v.size() || cfg.K_ee.rows() != n_e ||
        cfg.K_ee.cols() != n_e || cfg.C_ee.rows() != n_e || cfg.C_ee.cols() != n_e ||
        cfg.e_rest.size() != n_e)
      throw InputError("K_ee, C_ee, e_rest and the index sets disagree in size");
    if (cfg.joint_damping.size() != cfg.joint_friction.size() ||
        (cfg.joint_damping.size() && cfg.joint_damping.size() != n_theta) ||
        !(cfg.friction_band > 0.0))
      throw InputError("joint_damping and joint_friction need one entry per actuated joint "
                       "(or none), friction_band > 0");
    if (!(cfg.dt > 0.0) || !(cfg.beta >= 0.0) || !(cfg.eps_abs > 0.0) || cfg.max_iter < 1)
      throw InputError("dt, eps_abs must be > 0, beta >= 0, max_iter >= 1");
  }

  // Pinocchio passes at (q, v), as flexarm.state.SystemState.update. The step
  // needs nle, the object-frame Jacobians and placements, and (ProxSuite step) M.
  // Tree step: forward_pass (tree.hpp: placements, world Jacobians and inertias,
  // bias forces), M and nle only when asked for (mass(), nonlinear(): the wrist
  // sensors and the checks). ProxSuite step: crba (world convention, which also fills
  // the joint Jacobians and placements) and nonLinearEffects give them bit for
  // bit as computeAllTerms does. The zero-acceleration bias of the wrist-sensor
  // solve (data.a) is computed only there (bias_accelerations()).
  void update() {
    if (tree_mode) {
      tree.forward_pass(model, data, q, v);
      pass_current = true;
      m_current = nle_current = false;
    } else {
      pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
      symmetric_mass_matrix();
      pinocchio::nonLinearEffects(model, data, q, v);
      nle = data.nle;
      nle_current = true;
    }
    a_current = false;
    // getFrameJacobian writes the columns of the frame's supporting joints (the
    // others stay the zeros of the constructor; a mimic joint adds to a column, so
    // then J is zeroed first) and data.oMf[fid] = oMi * placement, which is what
    // updateFramePlacement would compute again.
    for (int i = 0; i < 2; ++i) {
      const auto fid = static_cast<pinocchio::FrameIndex>(cfg.object_frames[i]);
      if (has_mimic) J[i].setZero();
      pinocchio::getFrameJacobian(model, data, fid, LWA, J[i]);
      oMb[i] = data.oMf[fid];
    }
    closure_now = closure();
  }

  // nle of the current state (the tree step folds it into the solve as body forces).
  const Vector& nonlinear() {
    if (!nle_current) {
      pinocchio::nonLinearEffects(model, data, q, v);
      nle = data.nle;
      nle_current = true;
      pass_current = false;
    }
    return nle;
  }

  void symmetric_mass_matrix() {
    M = data.M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    m_current = true;
  }

  // The mass matrix of the current state (the tree step does not form it).
  const Matrix& mass() {
    if (!m_current) {
      pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
      symmetric_mass_matrix();
      pass_current = false;
    }
    return M;
  }

  // data.a (classical accelerations at zero ddq), as computeAllTerms leaves it.
  void bias_accelerations() {
    if (a_current) return;
    zero_a.setZero(nv);
    pinocchio::forwardKinematics(model, data, q, v, zero_a);
    a_current = true;
    pass_current = false;
  }

  // The classical acceleration of object frame i at zero ddq (world-aligned, at the
  // frame), from the tree step's forward pass: what bias_accelerations() and
  // getFrameClassicalAcceleration(LWA) give, to rounding. With v, a = oa_gf + g the
  // parent joint's world spatial velocity and acceleration (at the world origin):
  // a_lin(p) = a_lin + alpha x p, v_lin(p) = v_lin + omega x p, a_classical = a_lin(p)
  // + omega x v_lin(p).
  Vector6 frame_bias(int i) const {
    const auto fid = static_cast<pinocchio::FrameIndex>(cfg.object_frames[i]);
    const auto j = model.frames[fid].parentJoint;
    const pinocchio::Motion& vj = data.ov[j];
    const pinocchio::Motion aj = data.oa_gf[j] + model.gravity;
    const Vector3& p = oMb[i].translation();
    const Vector3 v_p = vj.linear() + vj.angular().cross(p);
    Vector6 out;
    out.head<3>() = aj.linear() + aj.angular().cross(p) + vj.angular().cross(v_p);
    out.tail<3>() = aj.angular();
    return out;
  }

  // generalized_force (flexarm.dynamics) into sf: springs and damping, tau, joint
  // friction at the current velocity, and -nle unless the tree solve takes it as
  // the bodies' bias forces (with_nle false).
  void sensor_force(const Vector& tau, bool with_nle) {
    if (with_nle)
      sf = -nonlinear();
    else
      sf.setZero(nv);
    deflection(e);
    sve.resize(n_e);
    for (long k = 0; k < n_e; ++k) sve(k) = v(cfg.e_idx_v[k]);
    sspring.noalias() = -(cfg.K_ee * e);
    sspring.noalias() -= cfg.C_ee * sve;
    for (long k = 0; k < n_e; ++k) sf(cfg.e_idx_v[k]) += sspring(k);
    for (long k = 0; k < n_theta; ++k) sf(cfg.theta_idx_v[k]) += tau(k);
    if (cfg.joint_damping.size())  // JointDynamics.torque at the current velocity
      for (long k = 0; k < n_theta; ++k) {
        const int i = cfg.theta_idx_v[k];
        const double vk = v(i);
        sf(i) += -cfg.joint_damping(k) * vk - cfg.joint_friction(k) * std::tanh(vk / cfg.friction_band);
      }
  }

  // The wrist-sensor KKT (eqs. 20-22) as flexarm.dynamics.forward_dynamics: dense M
  // (crba), nle, forwardKinematics' bias and ProxSuite, into sensor_sol.
  // The tree step's forward pass stays valid: nonLinearEffects, forwardKinematics and
  // crba rewrite data.liMi, oMi and J with its own formulas, bit for bit, and leave
  // data.ov, oa_gf, oinertias and of alone (the next step skips a pass per sample).
  void sense_dense(const Vector& tau, std::array<Vector6, 2>& bias) {
    const bool pass = pass_current;
    if (pass && tree_mode && !has_mimic && !nle_current && !a_current && !m_current) {
      // The three passes at once on the step's forward pass (the same bits).
      zero_a.setZero(nv);
      dense_sensor_passes(model, data, q, v, zero_a);
      nle = data.nle;
      nle_current = a_current = true;
      symmetric_mass_matrix();
    }
    sensor_force(tau, true);
    bias_accelerations();  // A ddq = bias_2 - bias_1 (eq. 19)
    for (int i = 0; i < 2; ++i)
      bias[i] = pinocchio::getFrameClassicalAcceleration(
                    model, data, static_cast<pinocchio::FrameIndex>(cfg.object_frames[i]), LWA)
                    .toVector();
    sb.resize(m);
    constraint_rows(bias[1] - bias[0], sb);
    sg = -sf;
    sensor_solver.solve(mass(), sg, A, sb, sensor_sol);
    pass_current = pass;
  }

  // The same KKT solved directly on the tree (tree step): the step's forward pass
  // gives the bias (frame_bias) and nle (body forces), M is factorised on the tree
  // and the rows by their Schur complement, exact to rounding. False (nothing
  // solved) if M is not numerically positive definite there: sense_dense() then.
  bool sense_tree(const Vector& tau, std::array<Vector6, 2>& bias) {
    if (!pass_current) {
      tree.forward_pass(model, data, q, v);
      pass_current = true;
    }
    try {
      mass_tree.factorize(data, zero_d);
    } catch (const SolverError&) {
      return false;
    }
    sensor_force(tau, false);
    for (int i = 0; i < 2; ++i) bias[i] = frame_bias(i);
    sb.resize(m);
    constraint_rows(bias[1] - bias[0], sb);
    auto& w = mass_tree.body_forces();
    for (size_t i = 1; i < w.size(); ++i) w[i] = -data.of[i].toVector();
    sensor_schur.solve(mass_tree, sf, A, sb, sensor_sol, true);
    return true;
  }

  Vector6 closure() const {
    Vector6 c;
    c.head<3>() = oMb[0].translation() - oMb[1].translation();
    const Matrix3 R = oMb[0].rotation() * oMb[1].rotation().transpose();
    c.tail<3>() = pinocchio::log3(R);
    return c;
  }

  void constraint_rows(const Vector6& rhs_full, Vector& rhs) {
    for (long k = 0; k < m; ++k) {
      const int d = cfg.constrained[k];
      A.row(k) = J[0].row(d) - J[1].row(d);
      rhs(k) = rhs_full(d);
    }
  }

  void deflection(Vector& out) const {
    out.resize(n_e);
    for (long k = 0; k < n_e; ++k) out(k) = q(cfg.e_idx_q[k]) - cfg.e_rest(k);
  }

  void step(const Vector& tau, const Vector& gain, const Vector& command) {
    const double dt = cfg.dt;
    // f = -nle; f[e] -= K (q_e - e0); f[th] += tau; f[th] += Lambda theta_c (the
    // tree step leaves -nle out of f: it enters the solve as the bodies' bias forces)
    if (tree_mode)
      f.setZero(nv);
    else
      f = -nle;
    deflection(e);
    Ke.noalias() = cfg.K_ee * e;  // FlexibleModel.elastic_force(e) = -K_ee e
    for (long k = 0; k < n_e; ++k) f(cfg.e_idx_v[k]) -= Ke(k);
    if (tau.size())
      for (long k = 0; k < n_theta; ++k) f(cfg.theta_idx_v[k]) += tau(k);
    dvec = d_struct;
    if (gain.size()) {
      for (long k = 0; k < n_theta; ++k) dvec(cfg.theta_idx_v[k]) += gain(k);
      if (command.size())
        for (long k = 0; k < n_theta; ++k) f(cfg.theta_idx_v[k]) += gain(k) * command(k);
    }
    if (cfg.joint_damping.size()) {
      // JointDynamics.linearization about v: D = c + F_c/v_b sech^2, tau_0 + D v.
      for (long k = 0; k < n_theta; ++k) {
        const int i = cfg.theta_idx_v[k];
        const double vk = v(i);
        const double c = cfg.joint_damping(k), Fc = cfg.joint_friction(k);
        const double th = std::tanh(vk / cfg.friction_band);
        const double torque = -c * vk - Fc * th;
        const double slope = c + (Fc / cfg.friction_band) * (1.0 - th * th);
        dvec(i) += slope;
        f(i) += torque + slope * vk;
      }
    }
    constraint_rows(closure_now, bvec);
    bvec *= (-cfg.beta / dt);
    if (tree_mode) {
      // H dv + A^T mu = dt f - (H - M) v, A dv = b - A v.
      // -dt nle = sum_i J_i^T (-dt of_i): the bodies' bias forces of forward_pass().
      if (!pass_current) tree.forward_pass(model, data, q, v);
      dvec *= dt;
      tree.factorize(data, dvec);
      auto& w = tree.body_forces();
      for (size_t i = 1; i < w.size(); ++i) w[i] = -dt * data.of[i].toVector();
      g.noalias() = dt * f;
      g -= dvec.cwiseProduct(v);
      for (size_t k = 0; k < extra_at.size(); ++k)
        g(extra_at[k][0]) -= extra_value[k] * v(extra_at[k][1]);
      bvec.noalias() -= A * v;
      schur.solve(tree, g, A, bvec, sol, true);
      v += sol.x;
    } else {
      H = M;
      H.diagonal() += dt * dvec;
      if (has_extra) H += H_extra;
      g.noalias() = M * v;
      g += dt * f;
      g = -g;
      step_solver.solve(H, g, A, bvec, sol);
      v = sol.x;
    }
    dq = v * dt;
    q_next.resize(nq);
    pinocchio::integrate(model, q, dq, q_next);
    q.swap(q_next);
    update();
  }
};

}  // namespace flexarm_kernel
