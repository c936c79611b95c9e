"""Cost of ``flexarm identify``: a five-parameter fit to eight modes at two postures.

Measured in the same run, on the same machine (the load average is printed):

* **the fit**: :func:`flexarm.identify.identify` of the ADAM arm's ``precise`` model
  (10 segments) to eight modes measured at two postures (3 straight, 5 bent: the
  bent arm's fifth mode twists link 5, so all five parameters are seen), free
  ``link3.EI, link3.GJ, link5.EI, link5.GJ, payload.mass``; the measurements are
  the ``precise`` model with 20 segments of rods that differ from the spec.
  Target: at most 15 s on the 2-core machine.
* **one evaluation**: the model's modes at both postures with the parameters
  changed in place (:class:`flexarm.identify.ArmModel`): the fit costs about its
  number of evaluations times this.
* **the subprocess way**: one evaluation done as a user without ``identify``
  would do it: ``flexarm make-flexible`` in a subprocess with the changed spec,
  the URDF loaded, its statics and locked-joint modes at both postures; times
  the fit's evaluation count, an estimate of such a fit (about 50 s).

Run with ``python benchmarks/bench_identify.py``.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from flexarm.adam.arm import adam_arm_specs, adam_rigid_urdf
from flexarm.identify import ArmModel, MeasuredMode, MeasuredModes, MeasuredPosture, identify
from flexarm.identify.spec_file import spec_text
from flexarm.mechanics import locked_joint_modes, static_equilibrium
from flexarm.model import FlexibleModel
from flexarm.payload import Payload

URDF = adam_rigid_urdf()
FREE = "link3.EI,link3.GJ,link5.EI,link5.GJ,payload.mass"
POSTURES = (("straight", {}, 3), ("bent", {"joint4": 1.0, "joint6": -0.6}, 5))


def _measured() -> MeasuredModes:
    factors = {"link3": (0.8, 1.25), "link5": (1.15, 0.85)}
    real = [
        dataclasses.replace(
            s, EI_y=s.EI_y * factors[s.link][0], EI_z=s.EI_z * factors[s.link][0],
            GJ=s.torsional_stiffness * factors[s.link][1],
        )
        for s in adam_arm_specs(model="precise", segments=20)
    ]  # fmt: skip
    arm = ArmModel(URDF, real, payload=Payload("hand", (0.05, 0.0, 0.0), 0.25))
    posts = []
    for name, joints, n in POSTURES:
        m = arm.modes([], joints, n + 2)
        modes = tuple(
            MeasuredMode(float(f), None, k)
            for f, k in zip(m.frequencies[:n], m.kinds[:n], strict=True)
        )
        posts.append(MeasuredPosture(name, joints, modes))
    return MeasuredModes(tuple(posts))


def _subprocess_evaluation(folder: Path) -> float:
    specs = adam_arm_specs(model="precise", segments=10)
    (folder / "arm.urdf").write_text(URDF)
    (folder / "spec.toml").write_text(spec_text(specs))
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "flexarm", "make-flexible", str(folder / "arm.urdf"),
         "--spec", str(folder / "spec.toml"), "-o", str(folder / "flex.urdf")],
        check=True, capture_output=True,
    )  # fmt: skip
    fm = FlexibleModel.from_urdf(folder / "flex.urdf")
    for _, joints, _ in POSTURES:
        q = fm.neutral()
        for name, v in joints.items():
            q[fm.model.joints[fm.model.getJointId(name)].idx_q] = v
        locked_joint_modes(fm, static_equilibrium(fm, q).q)
    return time.perf_counter() - start


def main() -> int:
    measured = _measured()
    load = os.getloadavg()
    specs = adam_arm_specs(model="precise", segments=10)
    place = Payload("hand", (0.05, 0.0, 0.0), 0.0)
    start = time.perf_counter()
    result = identify(URDF, specs, measured, FREE, payload=place, segments=10)
    t_fit = time.perf_counter() - start
    arm = ArmModel(URDF, specs, payload=place)
    arm.modes([], {}, 10)  # the first evaluation fills the per-posture caches
    start = time.perf_counter()
    for _ in range(5):
        for _, joints, _ in POSTURES:
            arm.modes([], joints, 10)
    t_eval = (time.perf_counter() - start) / 5
    with tempfile.TemporaryDirectory() as tmp:
        t_sub = min(_subprocess_evaluation(Path(tmp)) for _ in range(2))
    fitted = sum(p.fitted for p in result.parameters)
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"fit: {t_fit:.2f} s ({fitted} of 5 parameters fitted, {result.evaluations} "
          f"evaluations, converged {result.converged}); target <= 15 s")  # fmt: skip
    print(f"one evaluation (both postures, in place): {1e3 * t_eval:.1f} ms; "
          f"fit / evaluation = {t_fit / t_eval:.0f}")  # fmt: skip
    print(f"one evaluation through a make-flexible subprocess: {t_sub:.2f} s "
          f"({t_sub / t_eval:.0f}x); a fit of {result.evaluations} such evaluations: "
          f"{result.evaluations * t_sub:.0f} s ({result.evaluations * t_sub / t_fit:.1f}x this fit)")  # fmt: skip
    worst = max(abs(m.calibrated / m.measured - 1) for m in result.modes)
    print(f"largest calibrated frequency error: {100 * worst:.3f} %")
    return 0 if np.isfinite(t_fit) else 1


if __name__ == "__main__":
    sys.exit(main())
