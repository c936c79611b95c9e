// The step matrix H = M(q) + X factorised on the kinematic tree in O(nv).
//
// M(q) is never formed: the factorisation is Featherstone's articulated-body
// elimination (the backward pass of ABA, in Pinocchio's world convention) on the
// bodies' spatial inertias and the joints' motion subspaces that Pinocchio
// computes, with X (servo gains, damping, friction slopes, implicit springs)
// added in joint space. A diagonal X is ABA's armature. An off-diagonal entry of
// X between a joint and one of its ancestors (beam2's flex-slope couplings) is
// carried up the tree as an extra ("open") variable of the eliminated subtree
// until the ancestor joint is eliminated: the reduced form of a subtree is a
// quadratic in [a_parent (6); x_open], of size 6 + (number of open ancestor
// coordinates, 2 for beam2). Cost: O(nv (6 + c)^2) to factorise, O(nv (6 + c) k)
// to solve k right-hand sides, where a serial chain's dense M costs O(nv^2) to
// form and O(nv^3) to factorise (its branch-induced sparsity is no sparsity).
#pragma once

#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include "kernel.hpp"

namespace flexarm_kernel {

using Matrix6 = Eigen::Matrix<double, 6, 6>;

class TreeFactor {
 public:
  /// Right-hand sides solved together (more are solved in chunks of this size).
  static constexpr int MAX_COLS = 8;
  using Cols6 = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, MAX_COLS>;
  using Row = Eigen::Matrix<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, MAX_COLS>;

  TreeFactor() = default;
  /// X_const: the constant part of X (nv x nv, symmetric): its off-diagonal entries
  /// must couple a joint with itself or with one of its ancestors (InputError
  /// otherwise); its diagonal and model.armature (which Pinocchio's M includes)
  /// are added to the diagonal of each factorize().
  TreeFactor(const pinocchio::Model& model, const Matrix& X_const);

  /// One pass over the joints at (q, v), Pinocchio's joint visitors as in the first
  /// pass of ABA (world convention): placements data.oMi, world joint Jacobians
  /// data.J, body velocities data.ov, the bias accelerations of zero ddq in the
  /// gravity field data.oa_gf (a - g), world inertias data.oinertias, and each body's
  /// bias force data.of = I (a - g) + v x* I v, so that nle = sum_i J_i^T of_i (what
  /// RNEA's backward pass sums). data.liMi and the momenta data.oh, which nothing
  /// reads, are left as they were. Massless bodies (the lumped links' joint frames)
  /// skip their inertia terms (all zero).
  void forward_pass(const pinocchio::Model& model, pinocchio::Data& data, const Vector& q,
                    const Vector& v) const;

  /// Factorise H = M(q) + diag(d) + X_const at data.J and data.oinertias (forward_pass()).
  /// Throws SolverError if H is not positive definite.
  void factorize(const pinocchio::Data& data, const Vector& d);

  /// R (nv x k) <- H^{-1} R with the last factorisation; with body_forces, column 0
  /// is H^{-1} (R_0 + sum_i J_i^T w_i), w_i = body_forces()[i] a world-frame spatial
  /// force on body i (J_i its world Jacobian): how the bias forces (nle) enter.
  void solve_in_place(Eigen::Ref<Matrix> R, bool with_body_forces = false);
  /// The body forces w_i of solve_in_place, by joint index (the caller fills them).
  std::vector<Vector6>& body_forces() { return body_forces_; }

  /// The largest number of open ancestor coordinates of a subtree (0: plain ABA).
  int max_open() const { return max_open_; }

 private:
  /// simple: one coordinate, nothing open here or below (ABA's step); scalar: one
  /// coordinate with open ones; block: a multi-coordinate joint (dense blocks).
  enum class Kind { Simple, Scalar, Block };
  struct Joint {
    int parent = 0, iv = 0, nv = 0;
    Kind kind = Kind::Simple;
    bool massless = false;       // zero spatial inertia
    bool faa_set = false;        // factorize: Faa written (else an implied zero)
    std::vector<int> open;       // open ancestor coordinates (v indices), ascending
    std::vector<int> to_parent;  // position of each open coordinate in the parent's rest
    Matrix X_rest;               // constant X on x_i x [x_i; x_open] (nv x k)
    // factorisation (rest = [x_i; x_open], k = nv + c)
    Matrix6 Faa;                 // reduced inertia of the subtree on its body's motion
    Matrix Far, Frr;             // scalar, block: the rest's rows and columns
    Vector6 u;                   // simple, scalar: G_pi (= Faa S for simple joints)
    Vector uo;                   // scalar: G_Oi
    double dinv = 0.0;           // simple, scalar: 1 / G_ii
    Matrix U, Dinv;              // block: G_wi ((6 + c) x nv), G_ii^{-1}
    Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, 6> S;  // world subspace
    // solve scratch
    Cols6 la, a;
    Matrix lr, y;
    Row ys;
  };
  void factor_scalar(Joint& J);
  void add_reduced(Joint& P, const Matrix6& F, const Vector6& u, double dinv);
  void add_faa(Joint& P, const Matrix6& F);
  void factor_block(Joint& J);
  void back_general(Joint& J, long k);
  void forward_general(Joint& J, Eigen::Ref<Matrix> R, long k);
  void solve_chunk(Eigen::Ref<Matrix> R, bool with_body_forces);
  std::vector<Joint> joints_;  // by Pinocchio joint index (0: the universe, unused)
  std::vector<Vector6> body_forces_;
  Vector xdiag_;  // the diagonal of X_const and the model's armature (rotor inertias)
  int max_open_ = 0;
  long nv_ = 0;
};

}  // namespace flexarm_kernel
