"""Texts of ``flexarm --help`` that are built, not written: no Sphinx markup in them.

:func:`spec_keys_help` lists the spec file's keys from
:class:`flexarm.spec.FlexibleLinkSpec`'s own docstring (:func:`plain_text` strips
its roles, double backticks and LaTeX); :data:`RUN_EPILOG` lists the sections and
keys of a ``flexarm run`` configuration (tests/test_config.py keeps it equal to
:mod:`flexarm.control.config.loader`'s key tuples).
"""

from __future__ import annotations

__all__ = [
    "EXIT_STATUSES",
    "MODES_DESCRIPTION",
    "REPRODUCE_DESCRIPTION",
    "RUN_EPILOG",
    "joint_keys_help",
    "plain_text",
    "spec_keys_help",
]

#: The exit statuses of the commands that run the experiment (``run``, ``reproduce``).
EXIT_STATUSES = (
    "Exit status 0 when every run reached its duration, 2 on an input error (one line "
    "'flexarm: error: ...'; --debug adds the traceback), 3 if a run ended early (the "
    "compliant grasp lost the object)."
)

#: ``flexarm reproduce --help``'s description.
REPRODUCE_DESCRIPTION = (
    "Run the paper's section-6 experiment on the built-in ADAM pair, once with the paper's "
    "force law (eq. 29; it settles at K_hp/(1+K_hp) of the squeeze by design) and once with "
    "the integral law, print each run's summary (asked against reached) and write paper.csv, "
    "integral.csv and fig8.png (the paper's Fig. 8 layout) to --out. The options change the "
    "link model, the plant, the grasp and the task; each says its default. " + EXIT_STATUSES
)

#: ``flexarm modes --help``'s description.
MODES_DESCRIPTION = (
    "Natural modes at rest. A pair (no argument: the built-in ADAM pair; CONFIG.toml: the "
    "configuration's pair, at the posture in which it holds the object): three tables, the "
    "joints locked, the velocity servos closed with the controller off, and the full sampled "
    "loop with the hybrid controller of its [task] (eq. 34; stable when every |z| < 1). With "
    "flexible joints, also the motors free (no servo). One arm (URDF --spec SPEC "
    "[--posture ...], the spec's [[link]] and [[joint]] tables): its joints locked, at the "
    "static equilibrium of the posture, and with flexible joints its motors free. "
    "Oscillatory modes show their frequency [Hz], damping ratio and character (which links, "
    "joints and directions it moves); real (overdamped) modes their decay rate [1/s]; rigid "
    "modes no strain-energy shares. --json also writes them to a file. Exit status 0, 2 on "
    "an input error."
)

#: ``flexarm run --help``'s list of the configuration's sections and keys (kept equal to
#: flexarm.control.config.loader's key tuples by tests/test_config.py).
RUN_EPILOG = """\
configuration sections and keys (`flexarm run --template` prints them annotated):
  name                        title of the run's figure
  [[arm]] (two)               urdf, spec | [[arm.link]] and [[arm.joint]], hand, base,
                              q_guess, locked, velocity_scale, link_side_sensors
  [[arm.joint]]               joint, stiffness, damping, rotor_inertia (a flexible joint)
  [object]                    mass, size, placement, grasp
  [task]                      law, gravity, K_zp, K_hp, K_i, control_period, physics_step,
                              duration, motion_distance, motion_duration, internal_force,
                              internal_moment, baumgarte_beta, selection, posture_gain,
                              motion_direction, gravity_compensation, velocity_feedforward,
                              controller, joint_dynamics, friction_feedforward,
                              inertia_feedforward, K_zi, K_zi_limit, rest_start,
                              rest_time, rest_tolerance
  [servo]                     gear_ratio, K_sp, K_sv, rotor_inertia
  [grasp] (optional)          model (rigid | compliant), normal_stiffness, normal_damping,
                              friction_coefficient, patch_radius, friction_model,
                              tangential_stiffness, tangential_damping, velocity_band
  [output] (optional)         layout (generic | paper)
  [qp] (optional, with        position_gain, velocity_margin, position_margin,
   controller = "qp")         posture_weight, internal_weight, effort_limits, retime
paths: relative to the file, example-robot-data:<path>, or flexarm:<path> for flexarm's
own files (flexarm:urdf/adam_arm.urdf, flexarm:examples/adam_pair.toml).

examples: flexarm:examples/panda_pair.toml (two flexible Pandas from example-robot-data),
flexarm:examples/ur5_pair.toml (two flexible UR5s), flexarm:examples/adam_pair.toml (the
paper's ADAM pair; its run.csv is `flexarm reproduce`'s paper.csv)."""


def plain_text(text: str) -> str:
    """Docstring text without its Sphinx markup and LaTeX, for ``--help``."""
    import re

    from flexarm.spec import DEFAULT_DENSITY, LINK_MODELS

    names = {
        "LINK_MODELS": ", ".join(LINK_MODELS),
        "DEFAULT_DENSITY": f"{DEFAULT_DENSITY:g} kg/m^3",
    }
    text = re.sub(r":[a-z]+:`~?([^`]*)`", lambda m: m.group(1).split(".")[-1], text)
    text = text.replace("``", "")
    text = re.sub(r"\\sqrt\{([^}]*)\}", r" sqrt(\1)", text)
    text = re.sub(r"\\([a-zA-Z]+)", r" \1 ", text)
    for key, value in names.items():
        text = text.replace(key, value)
    return re.sub(r"\s+", " ", text).strip()


def spec_keys_help() -> str:
    """The spec file's ``[[link]]`` keys, read from :class:`flexarm.spec.FlexibleLinkSpec` itself."""
    from flexarm.spec import FlexibleLinkSpec

    rows = _field_rows(FlexibleLinkSpec)
    width = len(rows[0].split("(")[0]) - 2
    rows.append(f"  {'EI':{width}s}shorthand for EI_y = EI_z = EI")
    return "keys of each [[link]] table of the spec file:\n" + "\n".join(rows)


def joint_keys_help() -> str:
    """The spec file's ``[[joint]]`` keys, from :class:`flexarm.joint_spec.FlexibleJointSpec`."""
    from flexarm.joint_spec import FlexibleJointSpec

    rows = _field_rows(FlexibleJointSpec)
    return "keys of each [[joint]] table of the spec file (a flexible joint):\n" + "\n".join(rows)


def _field_rows(cls) -> list[str]:
    """One ``  name (default) description`` row per field of dataclass ``cls``."""
    import dataclasses
    import inspect

    doc = inspect.getdoc(cls) or ""
    described = {}
    current = None
    for line in doc.split("Attributes:", 1)[-1].splitlines():
        head = line.strip().split(":", 1)
        if line.startswith("    ") and not line.startswith("        ") and len(head) == 2:
            current = head[0].strip()
            described[current] = head[1].strip()
        elif current and line.strip():
            described[current] += " " + line.strip()
    fields = dataclasses.fields(cls)
    width = max(len(f.name) for f in fields) + 1
    rows = []
    for f in fields:
        default = "required" if f.default is dataclasses.MISSING else f"default {f.default!r}"
        rows.append(f"  {f.name:{width}s}({default}) {plain_text(described.get(f.name, ''))}")
    return rows
