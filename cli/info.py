"""One arm's springs, sag and locked-joint frequencies (``flexarm info``).

The arm is ADAM's (no argument: the default, as before), the arm of a URDF and
its spec (``URDF --spec SPEC [--posture ...]``) or each arm of a pair
configuration at the posture in which the pair holds the object (``CONFIG.toml``).
"""

from __future__ import annotations

import argparse

from flexarm.cli.common import add_arms_arguments, add_model_options, named_arms

__all__ = ["NAME", "add_parser", "handle"]

#: The subcommand.
NAME = "info"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``info`` subcommand's options."""
    p = sub.add_parser(
        "info",
        help="print an arm's springs, sag and frequencies (ADAM's, a URDF's or a pair's)",
        description="The springs (stiffness, damping) of one arm, its tip sag under gravity "
        "at its posture [mm] and its locked-joint natural frequencies [Hz]. No argument: "
        "one ADAM arm at the experiment's posture. URDF --spec SPEC [--posture ...]: that "
        "arm at the posture (default: the URDF's neutral one). CONFIG.toml: each arm of the "
        "pair at the posture in which it holds the object.",
    )
    add_arms_arguments(p)
    add_model_options(p, "paper", arms=True)
    return p


def _is_revolute(fm, joint: str) -> bool:
    return fm.model.joints[fm.model.getJointId(joint)].shortname().startswith("JointModelR")


def print_arm(fm, q) -> None:
    """The springs, the gravity sag at ``q`` and the locked-joint frequencies of ``fm``."""
    from flexarm.mechanics import locked_joint_modes, static_equilibrium

    shown = fm.springs if fm.n_e <= 8 else fm.springs[:3]
    for s in shown:
        k_unit, c_unit = ("N m/rad", "N m s/rad") if _is_revolute(fm, s.joint) else ("N/m", "N s/m")
        print(
            f"  spring {s.joint:14s} k = {s.stiffness:10.1f} {k_unit}   "
            f"c = {s.damping:6.3f} {c_unit}"
        )
    if len(shown) < fm.n_e:
        print(f"  ... {fm.n_e} springs in all")
    eq = static_equilibrium(fm, q)
    sag = fm.tip_deflections(eq.q)
    print("  gravity sag at the posture (tip deflection along each bending axis):")
    for k, spec in enumerate(fm.links):
        axes = spec.axes or ("y", "z")
        print(
            f"    {spec.link}: {axes[0]} {1e3 * sag[2 * k]:7.3f} mm, "
            f"{axes[1]} {1e3 * sag[2 * k + 1]:7.3f} mm"
        )
    modes = locked_joint_modes(fm, eq.q)
    freqs = ", ".join(f"{f:.2f} Hz" for f in modes.frequencies[:8])
    print(f"  locked-joint natural frequencies: {freqs}")


def _adam(args) -> None:
    from flexarm.adam import PARAMS, adam_arm_model

    model = args.model or "paper"
    fm = adam_arm_model(model=model, segments=10 if args.segments is None else args.segments)
    q = fm.neutral()
    q[fm.theta_idx_v] = PARAMS.value("posture_arm1")
    shown = "" if model == "paper" else f", {model} model"
    print(f"ADAM arm (joints 2, 4, 6; links 3 and 5 flexible{shown})")
    print_arm(fm, q)


def _one_arm(arm, args) -> None:
    fm = arm.model(args.model, args.segments)
    models = ", ".join(sorted({s.model for s in fm.links}))
    links = ", ".join(s.link for s in arm.links)
    print(f"{arm.label} (links {links} flexible, {models} model)")
    if arm.posture:
        values = ", ".join(
            f"{name} {value:.4f} {'rad' if _is_revolute(fm, name) else 'm'}"
            for name, value in arm.posture
        )
        print(f"  {arm.posture_name}: {values}")
    else:
        print(f"  {arm.posture_name}: the URDF's neutral configuration")
    print_arm(fm, arm.configuration(fm))


def handle(args) -> int:
    named = named_arms(args)
    if named.kind == "adam":
        _adam(args)
    elif named.kind == "arm":
        _one_arm(named.arm, args)
    else:
        from flexarm.control.config.arms import pair_arms

        for k, arm in enumerate(pair_arms(named)):
            if k:
                print()
            _one_arm(arm, args)
    return 0
