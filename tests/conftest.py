"""Session-wide fixtures: the ADAM default pair and a pair of flexible UR5s.

Only the two cooperative systems live here (they are slow to build and several
test files use them); everything else is module-scoped in its own file.
"""

from __future__ import annotations

import re
import shutil
import sys
import sysconfig
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, settings

from flexarm import FlexibleLinkSpec, make_flexible
from flexarm.adam.system import adam_system
from flexarm.cooperative import CooperativeSystem, box_between_hands, combine_urdfs
from flexarm.model import FlexibleModel

# Property-based tests (hypothesis) run the same examples on every machine and keep no
# database; function-scoped fixtures (tmp_path) are reused across examples on purpose.
# Each test file sets only its own number of examples.
settings.register_profile(
    "flexarm",
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
settings.load_profile("flexarm")

#: The six actuated joints of the UR5, in chain order.
UR5_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
#: A posture found by inverse kinematics of the rigid UR5 (tool0 at (0.4, 0, 0.35) m
#: of its base, tool z axis along the base's +x): singular values of the tool0
#: Jacobian 1.85 ... 0.196, condition number about 9.4.
UR5_POSTURE = (-0.3507, -1.7824, 1.9361, -0.1536, 1.2201, -1.5708)
#: Base 2 faces base 1: rotated by pi about z, 1 m along x.
UR5_BASES = (
    pin.SE3.Identity(),
    pin.SE3(pin.utils.rotate("z", np.pi), np.array([1.0, 0.0, 0.0])),
)
UR5_GRASP_FRAME = "tool0"


def ur5_urdf_path() -> Path:
    import cmeel

    share = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix" / "share"
    path = share / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"
    if not path.is_file():  # pragma: no cover
        pytest.skip("example-robot-data's UR5 is not installed under cmeel.prefix")
    return path


def ur5_flexible_urdf() -> str:
    """The UR5 with flexible upper arm and forearm (links along local z: bend in x, y)."""
    specs = [
        FlexibleLinkSpec("upper_arm_link", 0.4, 5000.0, axes=("x", "y")),
        FlexibleLinkSpec("forearm_link", 0.4, 2000.0, EI_z=3000.0, axes=("x", "y")),
    ]
    return make_flexible(ur5_urdf_path(), specs)


def build_ur5_pair() -> CooperativeSystem:
    """Two flexible UR5s facing each other, holding a 2 kg box between their tools.

    Arm 2 has the same joint angles as arm 1, so its hand is the image of hand 1
    under the base-to-base transform. The object frame sits midway between the
    hands (x from hand 1 to hand 2, z up); its grasp placements come from the
    hands' poses at ``q0`` (all deflections zero).
    """
    urdf = ur5_flexible_urdf()
    probe = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], UR5_BASES))
    model = probe.model
    q0 = probe.neutral()
    for prefix in ("arm1_", "arm2_"):
        for name, angle in zip(UR5_JOINTS, UR5_POSTURE, strict=True):
            q0[model.joints[model.getJointId(prefix + name)].idx_q] = angle
    names = ("arm1_" + UR5_GRASP_FRAME, "arm2_" + UR5_GRASP_FRAME)
    obj = box_between_hands(model, q0, names, 2.0, (0.2, 0.1, 0.1))
    armature = {p + n: 0.1 for p in ("arm1_", "arm2_") for n in UR5_JOINTS}
    return CooperativeSystem(
        [urdf, urdf],
        UR5_BASES,
        (UR5_GRASP_FRAME, UR5_GRASP_FRAME),
        obj,
        q0,
        armature=armature,
    )


@pytest.fixture(scope="session")
def adam() -> CooperativeSystem:
    """The ADAM default (two planar 3-joint arms, 6D weld of rank 4)."""
    return adam_system()


#: Flexible joints 2, 4, 6 of both ADAM arms (docs/flexible-joints.md): 2000 N m/rad, damped by
#: 2 N m s/rad (undamped, the sampled integral law's loop is unstable: spectral radius 1.034).
JOINT_SPECS = tuple((j, 2000.0, 2.0) for j in ("joint2", "joint4", "joint6"))


@pytest.fixture(scope="session")
def joint_pair() -> CooperativeSystem:
    """The ADAM pair with flexible joints 2, 4, 6 on the ``beam`` link model.

    ``beam``, not ``paper``: the paper model's links are point masses, and a point mass
    between two flexible joints turns without inertia (a singular mass matrix, refused).
    """
    from flexarm.joint_spec import FlexibleJointSpec

    return adam_system(model="beam", joints=[FlexibleJointSpec(*s) for s in JOINT_SPECS])


@pytest.fixture(scope="session")
def ur5_pair() -> CooperativeSystem:
    """Two flexible UR5s holding a box: a spatial pair whose 6D weld has full rank."""
    return build_ur5_pair()


@pytest.fixture(scope="session")
def drifted_state():
    """``drifted_state(system, seed) -> (q, v, rng)``: a state off the equilibrium, joints and
    deflections perturbed, moving (the kernel's tests start from it)."""

    def drifted(system, seed: int):
        fm = system.fmodel
        rng = np.random.default_rng(seed)
        dq = np.zeros(system.nv)
        dq[fm.theta_idx_v] = 0.02 * rng.standard_normal(fm.n_theta)
        dq[fm.e_idx_v] = 1e-4 * rng.standard_normal(fm.n_e)
        q = pin.integrate(system.model, system.q0, dq)
        return q, 0.05 * rng.standard_normal(system.nv), rng

    return drifted


@pytest.fixture(scope="session")
def flexarm_command() -> list[str]:
    """The installed ``flexarm`` console script, as an argv prefix."""
    scripts = Path(sysconfig.get_path("scripts"))
    for candidate in (scripts / "flexarm", Path(sys.executable).parent / "flexarm"):
        if candidate.is_file():
            return [str(candidate)]
    found = shutil.which("flexarm")
    if found is None:  # pragma: no cover
        pytest.fail("the flexarm console script is not installed")
    return [found]


# ------------------------------------------------ the pendulum pair (joint dynamics)
PENDULUM_BASES = (pin.SE3.Identity(), pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0])))


def _pendulum_urdf(damping=0.0, friction=0.0, finger=False) -> str:
    """A 1 kg bar, 1 m pivot-to-hand, swinging about x; ``<dynamics>`` on its joint.

    With ``finger``, a massless link on a joint of its own halfway down the bar (a body
    with no inertia and no child).
    """
    finger_urdf = """
  <link name="finger"/>
  <joint name="flick" type="revolute">
    <parent link="bar"/><child link="finger"/><origin xyz="0 0 -0.25"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
  </joint>"""
    return f"""<robot name="pendulum">
  <link name="base"/>
  <link name="bar">
    <inertial><origin xyz="0 0 -0.5"/><mass value="1.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="hand"/>
  <joint name="swing" type="revolute">
    <parent link="base"/><child link="bar"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
    <dynamics damping="{damping!r}" friction="{friction!r}"/>
  </joint>
  <joint name="wrist" type="fixed">
    <parent link="bar"/><child link="hand"/><origin xyz="0 0 -0.5"/>
  </joint>{finger_urdf if finger else ""}
</robot>"""


def _pendulum_pair(
    damping=0.0, friction=0.0, angle=0.0, finger=False, **kwargs
) -> CooperativeSystem:
    """Two pendulums on one axis whose tips hold a light box: one welded swing."""
    urdf = _pendulum_urdf(damping, friction, finger)
    model = FlexibleModel.from_urdf(combine_urdfs([urdf, urdf], PENDULUM_BASES)).model
    q0 = np.full(model.nq, angle)
    obj = box_between_hands(model, q0, ("arm1_hand", "arm2_hand"), 0.5, (0.3, 0.05, 0.05))
    return CooperativeSystem([urdf, urdf], PENDULUM_BASES, ("hand", "hand"), obj, q0, **kwargs)


@pytest.fixture(scope="session")
def pendulum_urdf():
    """``pendulum_urdf(damping [N m s/rad], friction [N m], finger=False) -> str``."""
    return _pendulum_urdf


@pytest.fixture(scope="session")
def pendulum_pair():
    """``pendulum_pair(damping, friction, angle [rad], finger, **CooperativeSystem kwargs)``."""
    return _pendulum_pair


class FigureChecks:
    """Looks at a matplotlib figure object: legends over data, labels with units.

    The data of an axes are its lines (densified between their points, so that a
    line crossing a legend counts even if no sample falls in it), its bars and
    other patches and its collections' offsets, in display coordinates after a
    layout pass; what lies outside its axes is not drawn and does not count.
    """

    UNIT = re.compile(r"\[[^\]]+\]")

    @staticmethod
    def _data_points(ax) -> np.ndarray:
        box = ax.get_window_extent()
        pts = []
        for line in ax.get_lines():
            if not line.get_visible():
                continue
            xy = np.column_stack([line.get_xdata(orig=False), line.get_ydata(orig=False)])
            xy = line.get_transform().transform(np.asarray(xy, float))
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if len(xy) > 1:  # 16 points per segment
                s = np.linspace(0.0, 1.0, 16)[:, None, None]
                xy = (xy[:-1] * (1 - s) + xy[1:] * s).reshape(-1, 2)
            pts.append(xy)
        for patch in ax.patches:
            if patch.get_visible():
                b = patch.get_window_extent()
                if b.width > 0 and b.height > 0:
                    gx, gy = np.meshgrid(np.linspace(b.x0, b.x1, 8), np.linspace(b.y0, b.y1, 8))
                    pts.append(np.column_stack([gx.ravel(), gy.ravel()]))
        for coll in ax.collections:
            offsets = np.asarray(coll.get_offsets(), float)
            if offsets.size and coll.get_visible():
                pts.append(coll.get_offset_transform().transform(offsets))
        if not pts:
            return np.empty((0, 2))
        xy = np.concatenate(pts)
        inside = (xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1)
        inside &= (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1)
        return xy[inside]

    @classmethod
    def legend_overlaps(cls, fig) -> list[str]:
        """One entry per legend that covers plotted data of any axes of ``fig``."""
        fig.draw_without_rendering()
        legends = [ax.get_legend() for ax in fig.axes] + list(fig.legends)
        legends = [lg for lg in legends if lg is not None and lg.get_visible()]
        assert legends, "the figure has no legend"
        bad = []
        for lg in legends:
            b = lg.get_window_extent()
            for ax in fig.axes:
                xy = cls._data_points(ax)
                hit = (xy[:, 0] > b.x0) & (xy[:, 0] < b.x1) & (xy[:, 1] > b.y0) & (xy[:, 1] < b.y1)
                if hit.any():
                    labels = [t.get_text() for t in lg.get_texts()][:3]
                    bad.append(f"legend {labels} covers data of axes {ax.get_ylabel()!r}")
        return bad

    @classmethod
    def unlabelled(cls, fig) -> list[str]:
        """Visible axes whose y label (or shown x label) lacks a name and a unit ``[..]``."""
        bad = []
        for ax in fig.axes:
            if not ax.get_visible() or not ax.has_data():
                continue
            if not cls.UNIT.search(ax.get_ylabel()):
                bad.append(f"y label {ax.get_ylabel()!r}")
            shown = any(t.get_visible() and t.get_text() for t in ax.get_xticklabels())
            if shown and not cls.UNIT.search(ax.get_xlabel()):
                bad.append(f"x label {ax.get_xlabel()!r} under {ax.get_ylabel()!r}")
        return bad

    @staticmethod
    def legend_labels(fig) -> list[str]:
        legends = [ax.get_legend() for ax in fig.axes] + list(fig.legends)
        return [t.get_text() for lg in legends if lg is not None for t in lg.get_texts()]


@pytest.fixture(scope="session")
def figure_checks() -> FigureChecks:
    """:class:`FigureChecks` (legend over data, labels and units) for figure tests."""
    return FigureChecks()


#: Longest a refusal that once hung may take in a test [s] (a stat, a check, a message).
HANG_LIMIT = 60.0


@pytest.fixture
def bounded():
    """``bounded(call)``: ``call()``'s result (or exception) if it returns within HANG_LIMIT.

    The call runs in a daemon thread: a case that used to hang fails its test
    instead of hanging the suite.
    """
    import threading

    def run(call, limit: float = HANG_LIMIT):
        out = {}

        def target():
            try:
                out["value"] = call()
            except BaseException as exc:  # handed to the test
                out["error"] = exc

        thread = threading.Thread(target=target, daemon=True)
        thread.start()
        thread.join(limit)
        assert not thread.is_alive(), f"did not return within {limit} s (a hang)"
        if "error" in out:
            raise out["error"]
        return out.get("value")

    return run


class FrictionURDF(NamedTuple):
    """A URDF with joint friction written in: its path, damping [N m s/rad] and friction [N m]."""

    path: Path
    damping: tuple
    friction: float


@pytest.fixture(scope="session")
def ur5_friction_urdf(tmp_path_factory) -> FrictionURDF:
    """example-robot-data's UR5 with viscous damping 10/10/5/5/2/2 N m s/rad and 1 N m of
    Coulomb friction on every joint (tests of the friction feed-forward and its compiled twin).
    """
    from flexarm.control.config.loader import resolve_path

    damping, friction = (10.0, 10.0, 5.0, 5.0, 2.0, 2.0), 1.0
    repo = Path(__file__).resolve().parents[1]
    src = resolve_path("example-robot-data:ur_description/urdf/ur5_robot.urdf", repo, "urdf")
    values = iter(damping)
    text = re.sub(
        r'<dynamics damping="0.0" friction="0.0"/>',
        lambda m: f'<dynamics damping="{next(values)}" friction="{friction}"/>',
        src.read_text(),
    )
    urdf = tmp_path_factory.mktemp("ur5") / "ur5_friction.urdf"
    urdf.write_text(text)
    return FrictionURDF(urdf, damping, friction)
