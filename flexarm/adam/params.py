"""Every ADAM parameter flexarm uses, with its source.

This is the single place where values for the ADAM dual-arm robot (the reference
paper, section 5) live. Each entry says where it comes from: ``"Table 1"`` (or
another part of the paper), or ``"assumed, because ..."`` when the paper does
not give it. Values marked *feasibility study* come from
``shared/adam-notes.md``, a study of the planar ADAM pair that found them to
work.

All values are SI: metres, kilograms, seconds, radians, newtons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["PARAMS", "AdamParams", "Param"]


@dataclass(frozen=True)
class Param:
    """A value with its unit and source."""

    value: object
    unit: str
    source: str


def _p(value, unit, source):
    return Param(value, unit, source)


@dataclass(frozen=True)
class AdamParams:
    """The ADAM parameter set (one arm's values apply to both arms)."""

    # --- link 3 (Table 1) -----------------------------------------------------
    link3_length: Param = _p(0.5, "m", "Table 1")
    link3_elastic_length: Param = _p(0.359, "m", "Table 1")
    link3_diameter: Param = _p(0.013, "m", "Table 1")
    link3_EI: Param = _p(288.1, "N m^2", "Table 1")
    link3_GJ: Param = _p(224.32, "N m^2", "Table 1")
    link3_mass: Param = _p(0.7, "kg", "Table 1; lumped at the link tip as in Fig. 5")
    # --- link 5 (Table 1) -----------------------------------------------------
    link5_length: Param = _p(0.5, "m", "Table 1")
    link5_elastic_length: Param = _p(0.394, "m", "Table 1")
    link5_diameter: Param = _p(0.010, "m", "Table 1")
    link5_EI: Param = _p(100.8, "N m^2", "Table 1")
    link5_GJ: Param = _p(78.54, "N m^2", "Table 1")
    link5_mass: Param = _p(0.5, "kg", "Table 1; lumped at the link tip as in Fig. 5")
    # --- rods of the finer link models (flexarm.links) ------------------------------
    rod_density: Param = _p(
        7850.0,
        "kg/m^3",
        "assumed, because the paper gives the material (SUP-6 spring steel, Table 1) but "
        "not its density; steel. With Table 1's diameters the rods weigh 0.374 kg (link 3) "
        "and 0.243 kg (link 5). urdf/adam_arm_spec.toml carries the same diameters and density, "
        "so that every link model builds from the shipped spec",
    )
    rod_tip_mass_rule: Param = _p(
        "Table 1 mass minus rod mass",
        "-",
        "assumed, because Table 1 gives one mass per link: in the beam and precise models "
        "the rod carries its own mass rho*A*l and the rest of Table 1's mass is a point "
        "mass at the elastic tip (0.326 kg at link 3, 0.257 kg at link 5); the paper "
        "model lumps all of Table 1's mass at the tip (Fig. 5)",
    )
    # --- hand -------------------------------------------------------------------
    hand_length: Param = _p(
        0.1, "m", "assumed, because the paper gives no hand geometry (foundation issue)"
    )
    hand_mass: Param = _p(0.3, "kg", "assumed, because the paper gives no hand mass")
    hand_radius: Param = _p(
        0.02, "m", "assumed, because only the hand's rotational inertia needs a size"
    )
    # --- joints and motors (eqs. 24-25) -----------------------------------------
    joint_names: Param = _p(("joint2", "joint4", "joint6"), "-", "section 5.1: joints 2, 4, 6")
    gear_ratio: Param = _p(
        (100.0, 100.0, 100.0),
        "-",
        "assumed, because the paper gives no G_r; 100:1 is a typical harmonic drive",
    )
    rotor_inertia: Param = _p(
        (3.0e-5, 1.5e-5, 0.5e-5),
        "kg m^2",
        "assumed, because the paper gives none; G_r^2 J_m = 0.30/0.15/0.05 kg m^2 "
        "reflected (feasibility study)",
    )
    servo_gain_Ksv: Param = _p(
        (0.02, 0.02, 0.02),
        "V s/rad",
        "assumed, because the paper gives none; a small DC servo's voltage/velocity ratio",
    )
    servo_gain_Ksp: Param = _p(
        (0.2, 0.1, 0.015),
        "N m/V",
        "assumed, because the paper tuned K_sp to its experiment without giving it; "
        "chosen so that Lambda = G_r^2 K_sp K_sv = [40, 20, 3] N m s/rad, the "
        "feasibility study's gains (a quarter is unstable at 15 ms, five times locks "
        "the motors); with this model the joint velocity loops of one arm (rigid, "
        "unconstrained) have poles at -29, -51, -73 1/s, at least 7 x K_zp = 4 1/s",
    )
    joint_limit: Param = _p(math.pi, "rad", "assumed, because the paper gives no joint limits")
    joint_effort: Param = _p(50.0, "N m", "assumed, because the paper gives no torque limits")
    joint_velocity: Param = _p(3.0, "rad/s", "assumed, because the paper gives no speed limits")
    damping_ratio: Param = _p(
        0.02, "-", "assumed, because the paper gives none; steel beam (feasibility study)"
    )
    # --- the pair and the object --------------------------------------------------
    base_positions: Param = _p(
        ((0.0, 0.35, 0.0), (0.0, -0.35, 0.0)),
        "m",
        "assumed, because the paper gives no base spacing (feasibility study)",
    )
    posture_arm1: Param = _p(
        (math.radians(37.76), math.radians(-103.59), math.radians(-24.17)),
        "rad",
        "assumed, because the paper gives no posture; hands 0.2 m apart at x = 0.6 m, "
        "cond(J_D) about 11-13 (feasibility study); arm 2 is the mirror image",
    )
    object_size: Param = _p(
        (0.1, 0.2, 0.1), "m", "assumed, because the paper gives no object (feasibility study)"
    )
    object_mass: Param = _p(0.5, "kg", "assumed, because the paper gives no object mass")
    object_centre: Param = _p(
        (0.6, 0.0, 0.0), "m", "assumed: midway between the hands of the posture above"
    )
    gravity: Param = _p((0.0, 0.0, -9.81), "m/s^2", "joints are vertical (section 5.2)")
    # --- the experiment (section 6) ----------------------------------------------
    K_zp: Param = _p(4.0, "1/s", "section 6")
    K_hp: Param = _p(0.4, "-", "section 6")
    control_period: Param = _p(0.015, "s", "section 6: sampling time 15 ms")
    desired_internal_force: Param = _p(10.0, "N", "section 6")
    desired_internal_moment: Param = _p(0.5, "N m", "section 6")
    motion_distance: Param = _p(
        0.1, "m", "assumed, because the paper shows the motion only in Fig. 7/8"
    )
    motion_duration: Param = _p(3.0, "s", "assumed: quintic over 3 s")
    scenario_duration: Param = _p(6.0, "s", "assumed: hold until 6 s")
    K_i: Param = _p(
        16.0,
        "1/s",
        "assumed: integral gain of the improved law, well below the sampled "
        "critical value 2(1-K_hp)/T_s = 80 1/s (feasibility study)",
    )
    physics_step: Param = _p(0.001, "s", "assumed: 1 ms semi-implicit Euler (feasibility study)")
    baumgarte_beta: Param = _p(
        0.2, "-", "assumed: velocity-level loop-closure gain (feasibility study)"
    )

    def value(self, name: str):
        """The bare value of parameter ``name``."""
        return getattr(self, name).value

    def table(self) -> list[tuple[str, object, str, str]]:
        """All parameters as ``(name, value, unit, source)`` rows."""
        return [
            (name, p.value, p.unit, p.source)
            for name, p in self.__dict__.items()
            if isinstance(p, Param)
        ]


PARAMS = AdamParams()
