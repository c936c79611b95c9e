"""flexarm's compiled physics step against MuJoCo's ``mj_step`` on the lumped ADAM pair.

**The comparison.** The same physical system, stepped at the scenario's
``dt = 1 ms`` with its servo command held, in one run, rounds interleaved:

* flexarm: :meth:`flexarm.kernel.StepKernel.advance` (2000 steps per call; the
  default ``step_solver="tree"``) on ``adam_system()``, the object half on each
  hand, the closed chain a KKT system (eqs. 15-22) with Baumgarte closure;
* MuJoCo: ``mujoco.mj_step(m, d, 2000)`` on the same bodies and springs written as
  MJCF (:func:`lumped_mjcf`): every Pinocchio joint a ``hinge`` or ``slide`` joint
  with the body's inertia, the deflection springs as joint ``stiffness`` and
  ``damping``, the rotor inertias as ``armature``, the servo (eq. 24) as
  ``velocity`` actuators with the same gains, the object a free body and the two
  grasps soft ``weld`` equality constraints; integrator ``implicitfast`` (joint
  damping and the actuators' velocity gains implicit, as flexarm's
  semi-implicit Euler), no contacts. MuJoCo does more per step here (20
  coordinates and 12 weld rows instead of 14 and 4), flexarm has eliminated the
  object; both are the cost of stepping this pair.

It also prints the scaling table of the kernel step over the link models
(``paper``, ``beam2``, ``beam2`` with torsion, ``precise`` with 5/10/20
segments), each step's time and its ratio to the ``paper`` step measured in the
same rounds. Every figure is a ratio against a baseline of the same run, printed
with the load average (``os.getloadavg()``); MuJoCo is not a flexarm dependency:
without it (``pip install mujoco==4.0.0``) the MuJoCo rows are skipped with a message.

Targets (issue 29): kernel step / ``mj_step`` <= 1 (goal 0.6); ``precise`` 20
segments / ``paper`` <= 25; ``precise`` 20 / 10 segments <= 2.3.

Run: ``python benchmarks/bench_mujoco.py [--rounds R] [--no-scaling]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import pinocchio as pin

from flexarm import kernel as fk
from flexarm.adam.system import adam_system
from flexarm.control import Experiment
from flexarm.control.scenario.servo import VelocityServo
from flexarm.free_flyer import free_flyer_model
from flexarm.integrator import SemiImplicitEuler

#: The link models of the scaling table: (label, adam_system keywords).
SCALING = (
    ("paper", {}),
    ("beam2", {"model": "beam2"}),
    ("beam2 + torsion", {"model": "beam2", "torsion": True}),
    ("precise, 5 segments", {"model": "precise", "segments": 5}),
    ("precise, 10 segments", {"model": "precise", "segments": 10}),
    ("precise, 20 segments", {"model": "precise", "segments": 20}),
)

#: Added to each principal inertia of a body [kg m^2]: MuJoCo refuses the point
#: masses of the paper's lumped links (zero rotational inertia); 1e-9 of the arm's.
POINT_INERTIA = 1e-10

_AXES = {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}


def _fmt(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(x))


def _quat(R: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) of a rotation matrix."""
    c = pin.Quaternion(R).coeffs()  # (x, y, z, w)
    return np.array([c[3], c[0], c[1], c[2]])


def _joint_xml(jm, name: str, attrs: str, frame: pin.SE3) -> str:
    """A Pinocchio joint as an MJCF ``hinge`` or ``slide`` joint, its frame in its body's."""
    short = jm.shortname()
    if short in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        kind, axis = "hinge", np.asarray(jm.axis)
    elif short in ("JointModelPrismaticUnaligned",):
        kind, axis = "slide", np.asarray(jm.axis)
    elif short[-2:] in ("RX", "RY", "RZ") or short.startswith("JointModelRUB"):
        kind, axis = "hinge", np.array(_AXES[short[-1]])
    elif short[-2:] in ("PX", "PY", "PZ"):
        kind, axis = "slide", np.array(_AXES[short[-1]])
    else:
        raise ValueError(f"joint {name}: {short} has no MJCF hinge or slide equivalent")
    pos, axis = frame.translation, frame.rotation @ axis
    return f'<joint name="{name}" type="{kind}" pos="{_fmt(pos)}" axis="{_fmt(axis)}" {attrs}/>'


def lumped_mjcf(system, gain: np.ndarray, dt: float) -> tuple[str, np.ndarray]:
    """The pair as MJCF (see the module docstring) and its initial ``qpos``.

    Args:
        system: A rigid-grasp :class:`~flexarm.cooperative.CooperativeSystem`.
        gain: Velocity-servo gains ``(n_theta,)`` [N m s/rad].
        dt: Time step [s].
    """
    ff = free_flyer_model(system)
    model, fm = ff.model, system.fmodel
    stiff = dict(zip(fm.e_idx_v.tolist(), np.diag(fm.K)[fm.e_idx_v], strict=True))
    damp = dict(zip(fm.e_idx_v.tolist(), np.diag(fm.C)[fm.e_idx_v], strict=True))
    rest = dict(zip(fm.e_idx_v.tolist(), fm.e_rest, strict=True))
    children = {i: [] for i in range(model.njoints)}
    for i in range(1, model.njoints):
        if i != ff.object_joint:
            children[int(model.parents[i])].append(i)

    def joint_attrs(i: int) -> str:
        iv = model.joints[i].idx_v
        attrs = f'armature="{model.armature[iv]:.17g}"'
        if iv in stiff:
            attrs += (
                f' stiffness="{stiff[iv]:.17g}" damping="{damp[iv]:.17g}"'
                f' springref="{rest[iv]:.17g}"'
            )
        return attrs

    def body(i: int, indent: str) -> str:
        # Massless bodies (MuJoCo refuses them) are merged into their only child:
        # one MJCF body with the joints in chain order, each at its frame at q = 0.
        group = [i]
        while model.inertias[group[-1]].mass == 0.0:
            if len(children[group[-1]]) != 1:
                raise ValueError(f"massless body {model.names[group[-1]]} without one child")
            group.append(children[group[-1]][0])
        last = group[-1]
        B = pin.SE3.Identity()
        for j in group:
            B = B * model.jointPlacements[j]
        lines = [
            f'{indent}<body name="{model.names[last]}" pos="{_fmt(B.translation)}" '
            f'quat="{_fmt(_quat(B.rotation))}">'
        ]
        for k, j in enumerate(group):
            F = pin.SE3.Identity()  # joint j's frame in the body's frame at q = 0
            for jj in reversed(group[k + 1 :]):
                F = F * model.jointPlacements[jj].inverse()
            joint = _joint_xml(model.joints[j], model.names[j], joint_attrs(j), F)
            lines.append(f"{indent}  {joint}")
        Y = model.inertias[last]
        # MuJoCo wants positive principal inertias: a point mass gets POINT_INERTIA.
        I = Y.inertia + POINT_INERTIA * np.eye(3)
        full = (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
        lines.append(
            f'{indent}  <inertial pos="{_fmt(Y.lever)}" mass="{Y.mass:.17g}" '
            f'fullinertia="{_fmt(full)}"/>'
        )
        lines += [body(c, indent + "  ") for c in children[last]]
        lines.append(f"{indent}</body>")
        return "\n".join(lines)

    obj = system.object
    Yo = obj.spatial_inertia
    Io = Yo.inertia
    # Initial state: the system's q0, the object at its placement; welds at that pose.
    data = model.createData()
    qf = np.concatenate([system.q0, pin.SE3ToXYZQUAT(obj.placement)])
    pin.framesForwardKinematics(model, data, qf)
    hand_bodies = [model.frames[f].parentJoint for f in ff.hand_frames]
    welds = []
    for jh in hand_bodies:
        rel = data.oMi[jh].actInv(data.oMi[ff.object_joint])
        welds.append(
            f'<weld body1="{model.names[jh]}" body2="object" '
            f'relpose="{_fmt(rel.translation)} {_fmt(_quat(rel.rotation))}"/>'
        )
    names = [model.names[i] for i in range(1, model.njoints) if i != ff.object_joint]
    theta = [names[k] for k in fm.theta_idx_v]
    acts = [f'<velocity joint="{n}" kv="{g:.17g}"/>' for n, g in zip(theta, gain, strict=True)]
    g = model.gravity.linear
    xml = "\n".join(
        [
            '<mujoco model="flexarm lumped pair">',
            f'  <option timestep="{dt:.17g}" gravity="{_fmt(g)}" integrator="implicitfast">',
            '    <flag contact="disable"/>',
            "  </option>",
            "  <worldbody>",
            *[body(c, "    ") for c in children[0]],
            '    <body name="object">',
            "      <freejoint/>",
            f'      <inertial pos="{_fmt(Yo.lever)}" mass="{Yo.mass:.17g}" '
            f'fullinertia="{_fmt((Io[0, 0], Io[1, 1], Io[2, 2], Io[0, 1], Io[0, 2], Io[1, 2]))}"/>',
            "    </body>",
            "  </worldbody>",
            "  <equality>",
            *[f"    {w}" for w in welds],
            "  </equality>",
            "  <actuator>",
            *[f"    {a}" for a in acts],
            "  </actuator>",
            "</mujoco>",
        ]
    )
    qpos = np.concatenate([system.q0, obj.placement.translation, _quat(obj.placement.rotation)])
    return xml, qpos


def kernel_timer(system, exp, gain, command, n: int, step_solver: str = "tree"):
    """Seconds per kernel step of ``advance(n)`` from ``q0`` at rest."""
    springs = SemiImplicitEuler(system, exp.physics_step, exp.baumgarte_beta).implicit_springs
    kern = fk.StepKernel(
        system,
        exp.physics_step,
        exp.baumgarte_beta,
        implicit_springs=springs,
        step_solver=step_solver,
    )
    zero = np.zeros(system.nv)

    def run() -> float:
        kern.set_state(system.q0, zero)
        t0 = time.perf_counter()
        kern.advance(n, None, gain, command)
        return (time.perf_counter() - t0) / n

    return run


def mujoco_timer(system, exp, gain, command, n: int):
    """Seconds per ``mj_step`` of the lumped pair, or ``None`` without MuJoCo."""
    try:
        import mujoco
    except ImportError:
        return None, "MuJoCo is not installed (pip install mujoco==4.0.0): its rows are skipped"
    xml, qpos = lumped_mjcf(system, gain, exp.physics_step)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)

    def run() -> float:
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpos
        d.ctrl[:] = command
        mujoco.mj_forward(m, d)
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, n)
        return (time.perf_counter() - t0) / n

    return run, f"MuJoCo {mujoco.__version__}: nq {m.nq}, nv {m.nv}, {m.neq} welds"


def interleaved(timers: dict, rounds: int) -> dict:
    """Per-round results of ``timers`` (warm-up first), interleaved."""
    for fn in timers.values():
        fn()
    out = {k: [] for k in timers}
    for _ in range(rounds):
        for k, fn in timers.items():
            out[k].append(fn())
    return out


def ratio(res: dict, a: str, b: str) -> float:
    """Median of the per-round ratios ``a / b``."""
    return statistics.median(x / y for x, y in zip(res[a], res[b], strict=True))


def verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds (median)")
    parser.add_argument("--steps", type=int, default=2000, help="steps per call")
    parser.add_argument("--no-scaling", action="store_true", help="skip the link-model table")
    args = parser.parse_args(argv)
    if not fk.AVAILABLE:
        print(f"the compiled kernel is unavailable: {fk.UNAVAILABLE_REASON}")
        return 1
    exp, gain = Experiment(), VelocityServo.adam().gain
    system = adam_system()
    command = 0.05 * np.ones(system.fmodel.n_theta)
    timers = {
        "kernel": kernel_timer(system, exp, gain, command, args.steps),
        "proxsuite": kernel_timer(system, exp, gain, command, args.steps, "proxsuite"),
    }
    mj, what = mujoco_timer(system, exp, gain, command, args.steps)
    print(what)
    if mj is not None:
        timers["mujoco"] = mj
    load0 = os.getloadavg()
    res = interleaved(timers, args.rounds)
    load1 = os.getloadavg()
    print(f"load average {load0[0]:.2f} -> {load1[0]:.2f} (1 min) on {os.cpu_count()} cores")
    print(f"{args.rounds} interleaved rounds of {args.steps} steps; medians")
    print(f"  {'kernel step (StepKernel.advance, tree), ADAM pair':48s} "
          f"{statistics.median(res['kernel']) * 1e6:8.2f} us")  # fmt: skip
    print(f"  {'kernel step, step_solver=proxsuite (the earlier step)':48s} "
          f"{statistics.median(res['proxsuite']) * 1e6:8.2f} us")  # fmt: skip
    if mj is not None:
        r = ratio(res, "kernel", "mujoco")
        print(
            f"  {'mj_step, the lumped pair':48s} {statistics.median(res['mujoco']) * 1e6:8.2f} us"
        )
        print(f"  {'kernel step / mj_step':48s} {r:8.2f} x (<= 1: {verdict(r <= 1.0)}, "
              f"goal 0.6: {verdict(r <= 0.6)})")  # fmt: skip
        r0 = ratio(res, "proxsuite", "mujoco")
        print(f"  {'earlier step (proxsuite) / mj_step':48s} {r0:8.2f} x")
    if not args.no_scaling:
        scaling(exp, gain, args.rounds)
    return 0


def scaling(exp, gain, rounds: int) -> None:
    """The kernel step over the link models, each against ``paper`` in the same rounds."""
    timers, nv = {}, {}
    for label, kw in SCALING:
        s = adam_system(**kw)
        nv[label] = s.nv
        n = 2000 if s.nv < 100 else 400
        timers[label] = kernel_timer(s, exp, gain, 0.05 * np.ones(s.fmodel.n_theta), n)
    load0 = os.getloadavg()
    res = interleaved(timers, rounds)
    load1 = os.getloadavg()
    print(f"scaling over the link models (load {load0[0]:.2f} -> {load1[0]:.2f}):")
    print(f"  {'model':24s} {'nv':>4s} {'step':>10s} {'/ paper':>8s}")
    for label, _ in SCALING:
        t = statistics.median(res[label]) * 1e6
        print(f"  {label:24s} {nv[label]:4d} {t:8.2f} us {ratio(res, label, 'paper'):8.2f}")
    r20 = ratio(res, "precise, 20 segments", "paper")
    r2010 = ratio(res, "precise, 20 segments", "precise, 10 segments")
    print(
        f"  precise 20 / paper {r20:.2f} (<= 25: {verdict(r20 <= 25)}); "
        f"precise 20 / 10 {r2010:.2f} (<= 2.3: {verdict(r2010 <= 2.3)})"
    )


if __name__ == "__main__":
    raise SystemExit(main())
