"""``flexarm run --template``: an annotated configuration, every section and key.

:func:`config_template` is a working configuration (the ADAM pair of the
paper, with its files named ``flexarm:...`` so that it runs from any folder)
with every optional key written out as a comment, its default and its unit.
``flexarm run --template > my_pair.toml`` then ``flexarm run my_pair.toml --out
results/mine`` runs it; tests/test_config.py checks that it parses and that it
names every key :mod:`flexarm.control.config.loader` accepts.
"""

from __future__ import annotations

__all__ = ["config_template"]

_TEMPLATE = """\
# A flexarm pair configuration: `flexarm run THIS.toml --out DIR`.
# Every value in SI units. Commented lines show optional keys with their default.
name = "ADAM pair, section-6 experiment (flexarm lumped model)"   # title of the figure

# ---- the two arms (exactly two [[arm]] tables) -------------------------------
# Paths: relative to this file, example-robot-data:<path> (under its robots/
# folder), or flexarm:<path> for flexarm's own files.
[[arm]]
urdf = "flexarm:urdf/adam_arm.urdf"         # rigid (or already flexible) URDF
spec = "flexarm:urdf/adam_arm_spec.toml"    # flexible links and joints; or [[arm.link]]
                                            # and [[arm.joint]] tables
hand = "grasp"                              # grasp frame of the arm's URDF
base = { xyz = [0.0, 0.35, 0.0] }           # base pose: xyz [m], rpy [rad] (default 0)
q_guess = { joint2 = 0.6590363255530588, joint4 = -1.807986572140926, joint6 = -0.42184608020702946 }  # [rad or m]
# locked = {}                              # joints kept rigid, { name = value } [rad or m]
# velocity_scale = 1.0                      # fraction of the URDF's velocity limits used [-]
# link_side_sensors = false                 # the arm measures its flexible joints' link
#                                           # side too (default: the law sees the motors)
# [[arm.link]]                              # instead of spec: one table per link,
# link = "link3"                            #   the keys of `flexarm make-flexible --help`
# length = 0.359                            #   elastic length [m]
# EI = 288.1                                #   bending stiffness [N m^2]
# [[arm.joint]]                             # a flexible joint (docs/flexible-joints.md),
# joint = "joint6"                          #   an actuated joint of the URDF
# stiffness = 2000.0                        #   gear stiffness [N m/rad] (prismatic: N/m)
# damping = 0.0                             #   [N m s/rad]
# rotor_inertia = 1e-3                      #   G_r^2 J_m [kg m^2] (default: the servo's)

[[arm]]
urdf = "flexarm:urdf/adam_arm.urdf"
spec = "flexarm:urdf/adam_arm_spec.toml"
hand = "grasp"
base = { xyz = [0.0, -0.35, 0.0] }
q_guess = { joint2 = -0.6590363255530588, joint4 = 1.807986572140926, joint6 = 0.42184608020702946 }

# ---- the object ---------------------------------------------------------------
[object]
mass = 0.5                         # [kg]
size = [0.1, 0.2, 0.1]             # box dimensions [m]
placement = "between_hands"        # or a pose { xyz = [...], rpy = [...] } [m, rad]
# grasp = [{ xyz = [-0.05, 0, 0] }, { xyz = [0.05, 0, 0] }]  # with a pose: grasp points
#                                  # in the object frame, one per hand [m, rad]

# ---- the task -----------------------------------------------------------------
[task]
law = "paper"                      # "paper" (eq. 29) or "integral" (adds K_i)
gravity = [0.0, 0.0, -9.81]        # [m/s^2]
internal_force = 10.0              # desired squeeze ^aF_rx [N] (or three components)
internal_moment = 0.5              # desired ^aN_rz [N m] (or three components)
motion_distance = 0.1              # travel along the motion direction [m]
motion_duration = 3.0              # time of the quintic [s]
duration = 6.0                     # simulated time [s]
K_zp = 4.0                         # position gain [1/s]
K_hp = 0.4                         # force gain [-]
K_i = 16.0                         # integral gain of the integral law [1/s]
control_period = 0.015             # controller sample time [s]
physics_step = 0.001               # integration step [s]; control_period a multiple
baumgarte_beta = 0.2               # loop-closure gain [-]
# selection = [1,1,1,1,1,1, 0,0,0,0,0,0]   # diagonal of S: 1 position, 0 force
# posture_gain = 10.0              # null-space posture gain [1/s]: 10 on redundant arms
#                                  # (more joints than the task needs), 0 (none) on the others
# motion_direction = [0.0, 1.0, 0.0]       # in the object's initial frame
# gravity_compensation = false     # add g(q) to the servo torque
# velocity_feedforward = false     # add the motion's velocity to the position law
# controller = "hybrid"            # the law: "hybrid" (the law above), "qp" (joint limits
#                                  # in a QP) or "package.module:factory" (your own)
# joint_dynamics = true            # apply the URDFs' joint damping and Coulomb friction
# friction_feedforward = false     # add that friction at the commanded motion to the torque
# inertia_feedforward = false      # add the torque M_theta theta_dd of the planned motion
# K_zi = 0.0                       # integral gain on the position directions [1/s]
# K_zi_limit = 0.05                # its anti-windup bound on the added rate [m/s, rad/s]
# rest_start = true                # settle the closed loop before t = 0
# rest_time = 5.0                  # longest settling before t = 0 [s]
# rest_tolerance = 1e-6            # settled when every velocity is below it [rad/s, m/s]

# ---- the velocity servos (per joint of one arm, repeated for the other) -------
[servo]
gear_ratio = [100.0, 100.0, 100.0]         # [-]
K_sp = [0.2, 0.1, 0.015]                   # [N m/V]
K_sv = [0.02, 0.02, 0.02]                  # [V s/rad]
rotor_inertia = [3e-05, 1.5e-05, 5e-06]    # [kg m^2]

# ---- the grasp (optional) -----------------------------------------------------
[grasp]
model = "rigid"                    # "rigid" (hands welded) or "compliant" (friction)
# with model = "compliant":
# normal_stiffness = 1e4           # contact stiffness k_n [N/m]
# normal_damping = 20.0            # c_n [N s/m]
# friction_coefficient = 0.2       # Coulomb mu [-]
# patch_radius = 0.05              # contact patch radius [m]
# friction_model = "elasto-plastic"   # or "regularized"
# tangential_stiffness = 1e4       # bristle k_t [N/m] (default k_n)
# tangential_damping = 20.0        # bristle c_t [N s/m] (default c_n)
# velocity_band = 1e-3             # regularised law's band [m/s]

# ---- the QP law's options (optional; with [task] controller = "qp") ----------
# [qp]
# position_gain = 0.1              # k_p in (0, 1]: how gently a joint nears its position limit [-]
# velocity_margin = 0.15           # fraction of each velocity limit kept free [-]
# position_margin = 0.05           # kept from each position limit [rad or m]
# posture_weight = 0.01            # null-space posture weight, relative to sigma_1^2 [-]
# internal_weight = 100.0          # internal task rows' weight against the absolute ones [-]
# effort_limits = false            # bound the servo torque by the URDF effort limits
# retime = false                   # slow the plan ahead of the velocity limits

# ---- outputs (optional) -------------------------------------------------------
[output]
layout = "paper"                   # "generic" (any pair, default) or "paper" (ADAM's
                                   # CSV columns and Fig. 8)
"""


def config_template() -> str:
    """The annotated configuration (TOML text)."""
    return _TEMPLATE
