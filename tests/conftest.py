"""Shared fixtures and generators: the shipped arm, random robots, random SPD matrices."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, settings

import wbqp

# derandomize: hypothesis draws its examples from a fixed seed, so every run (CI's and a
# developer's) checks the same cases; every random draw inside a test comes from a seeded
# numpy Generator
settings.register_profile(
    "wbqp",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    print_blob=True,
)
settings.load_profile("wbqp")

SOLVERS = wbqp.solvers.native_solvers()


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """Every kernel compiled (or loaded from numba's cache) before the first test, so that
    each controller runs its compiled path from its first tick, as after ``wbqp.warm_up()``
    (a fresh environment otherwise runs the general path until a background build is done;
    ``tests/test_warmup.py`` checks that)."""
    wbqp.warm_up()


def random_spd(rng: np.random.Generator, n: int, cond: float = 50.0) -> np.ndarray:
    """A random SPD matrix with eigenvalues in [1, cond]."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (Q * np.geomspace(1.0, cond, n)) @ Q.T


def random_se3(rng: np.random.Generator) -> pin.SE3:
    """A random pose from a seeded Generator (``pin.SE3.Random()`` draws from pinocchio's
    global, unseeded RNG): a uniformly random rotation (a normalised Gaussian quaternion) and
    a translation uniform in ``[-1, 1]^3``, as ``pin.SE3.Random()``."""
    quat = rng.standard_normal(4)
    quat /= np.linalg.norm(quat)
    R = pin.Quaternion(quat[0], quat[1], quat[2], quat[3]).toRotationMatrix()
    return pin.SE3(R, rng.uniform(-1.0, 1.0, 3))


def random_robot(
    seed: int, n_joints: int = 7, n_branches: int = 2, frames: int = 2, name: str = "random"
) -> wbqp.Robot:
    """A random fixed-base tree of revolute (any axis) and prismatic joints.

    The first ``n_joints - n_branches*k`` joints form a trunk; the rest are split in
    branches that start at the trunk's end.  A frame ``tip<i>`` is placed at the end of
    each branch (or of the trunk), ``frames`` of them at most.
    """
    rng = np.random.default_rng(seed)
    model = pin.Model()
    model.name = name
    n_branch_joints = max(0, n_joints // 2) if n_branches > 1 else 0
    trunk = n_joints - n_branch_joints
    per_branch = (
        [
            n_branch_joints // n_branches + (1 if i < n_branch_joints % n_branches else 0)
            for i in range(n_branches)
        ]
        if n_branch_joints
        else []
    )

    def add(parent: int, k: int) -> int:
        R = pin.utils.rotate("z", rng.uniform(-np.pi, np.pi)) @ pin.utils.rotate(
            "x", rng.uniform(-1.0, 1.0)
        )
        placement = pin.SE3(R, rng.uniform(-0.1, 0.1, 3) + np.array([0.0, 0.0, 0.25]))
        if rng.uniform() < 0.12:
            axis = rng.standard_normal(3)
            jm = pin.JointModelPrismaticUnaligned(axis / np.linalg.norm(axis))
        else:
            axis = rng.standard_normal(3)
            jm = pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis))
        jid = model.addJoint(
            parent,
            jm,
            placement,
            f"j{k}",
            np.array([rng.uniform(20.0, 200.0)]),
            np.array([3.0]),
            np.array([-2.5]),
            np.array([2.5]),
        )
        mass = rng.uniform(0.5, 3.0)
        com = np.array([0.0, 0.0, 0.12]) + rng.uniform(-0.03, 0.03, 3)
        I = np.diag(rng.uniform(0.005, 0.05, 3))
        model.appendBodyToJoint(jid, pin.Inertia(mass, com, I), pin.SE3.Identity())
        return jid

    k = 0
    parent = 0
    for _ in range(trunk):
        parent = add(parent, k)
        k += 1
    ends = []
    for nb in per_branch:
        p = parent
        for _ in range(nb):
            p = add(p, k)
            k += 1
        ends.append(p)
    if not ends:
        ends = [parent]
    for i, jid in enumerate(ends[:frames]):
        model.addFrame(
            pin.Frame(f"tip{i}", jid, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.25])), pin.OP_FRAME)
        )
    return wbqp.Robot(model, name=name)


def random_state(robot: wbqp.Robot, rng: np.random.Generator, spread: float = 1.0):
    q = np.clip(rng.uniform(-spread, spread, robot.nq), -2.0, 2.0)
    v = rng.uniform(-1.0, 1.0, robot.nv)
    return q, v


@pytest.fixture(scope="session")
def arm() -> wbqp.Robot:
    return wbqp.robots.load("bifurcated")


def paper_stack(
    W2=None, posture=True, inertia1="passive", inertia2="passive", target2=(0.96, 1.016, 0.0)
):
    """The Section V stack: POR 1 pose impedance, POR 2 position impedance, optional posture."""
    t1 = wbqp.CartesianImpedance(
        "por1", K=[45] * 3 + [10] * 3, B=[25] * 3 + [5] * 3, axes="pose", inertia=inertia1
    )
    t2 = wbqp.CartesianImpedance(
        "por2", K=20, B=25, axes="position", target=list(target2), W=W2, inertia=inertia2
    )
    levels = [t1, t2]
    if posture:
        levels.append(wbqp.JointImpedance(K=1.0, B=2.0))
    return wbqp.Stack(*levels)
