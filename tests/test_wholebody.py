"""The whole-body cascade on the shipped humanoid: contact wrench cones, centre-of-mass rows,
the contact level (equation of motion, rigid contacts, friction), laws.prioritized, contact
ramps, the standing scenario under a push, and bad inputs.

Every expected value here comes from an independent computation: pinocchio directly, finite
differences, linear programs over corner forces, numpy least squares, or physics (the weight,
K x = f).
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_spd
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.linalg import null_space
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

import wbqp
from wbqp import laws
from wbqp.contacts import wrench_cone
from wbqp.model_state import ModelState

SEEDS = st.integers(0, 2**32 - 1)
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: The soles' half extents (robots/humanoid/robot.toml: the foot box is 0.22 m x 0.12 m).
HALF_LENGTH, HALF_WIDTH = 0.11, 0.06
SOLES = ("left_sole", "right_sole")


@functools.cache
def humanoid() -> wbqp.Robot:
    return wbqp.robots.load("humanoid")


def weight(robot: wbqp.Robot) -> float:
    """m g from pinocchio's model (kg times the model's gravity)."""
    mass = pin.computeTotalMass(robot.model)
    return float(mass * np.linalg.norm(robot.model.gravity.linear))


def soles(kd: float = 0.0, mu: float = 0.7):
    return [wbqp.SurfaceContact(f, HALF_LENGTH, HALF_WIDTH, mu=mu, kd=kd) for f in SOLES]


def pin_dynamics(robot: wbqp.Robot, q: np.ndarray, v: np.ndarray, frames=SOLES):
    """M, h and, per frame, (R, J, dJ v) in LOCAL_WORLD_ALIGNED, straight from pinocchio."""
    model = robot.model
    data = model.createData()
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(model, data, q, v).copy()
    pin.forwardKinematics(model, data, q, v, np.zeros(robot.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out = {}
    for name in frames:
        fid = model.getFrameId(name)
        J = pin.getFrameJacobian(model, data, fid, LWA).copy()
        dJv = pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector.copy()
        out[name] = (data.oMf[fid].rotation.copy(), J, dJv)
    return M, h, out


def near_q0(robot: wbqp.Robot, rng: np.random.Generator, dq: float, dv: float):
    """A state near the standing configuration: q0 moved by up to dq along every coordinate
    (the base included), a velocity of up to dv."""
    q = pin.integrate(robot.model, robot.q0, rng.uniform(-dq, dq, robot.nv))
    v = rng.uniform(-dv, dv, robot.nv)
    return q, v


def random_configuration(robot: wbqp.Robot, rng: np.random.Generator) -> np.ndarray:
    """A random configuration within the joint limits (base: a random pose near the origin)."""
    lo, hi = robot.lower_position_limit, robot.upper_position_limit
    q = np.zeros(robot.nq)
    q[:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.standard_normal(4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(lo[7:], hi[7:])
    return q


def standing_tasks(robot: wbqp.Robot, hand_W=None, reach: float = 0.05, at=None):
    """The standing stack's tasks with their targets at configuration ``at`` (default q0; set
    from pinocchio, not latched), the left hand's ``reach`` (m) forward of it; the posture's
    target is q0."""
    model, data = robot.model, robot.model.createData()
    at = robot.q0 if at is None else at
    pin.framesForwardKinematics(model, data, at)
    pose = {f: data.oMf[model.getFrameId(f)].copy() for f in ("right_hand", "left_hand", "pelvis")}
    c0 = pin.centerOfMass(model, data, at).copy()
    tasks = {
        "com": wbqp.CenterOfMass(K=3000.0, B=800.0, target=c0),
        "base": wbqp.BaseOrientation(K=300.0, B=60.0, target=pose["pelvis"].rotation),
        "right_hand": wbqp.CartesianImpedance(
            "right_hand",
            K=[1000.0] * 3 + [5.0] * 3,
            B=[80.0] * 3 + [0.2] * 3,
            W=hand_W,
            target=pose["right_hand"],
        ),
        "left_hand": wbqp.CartesianImpedance(
            "left_hand",
            K=100.0,
            B=20.0,
            axes="position",
            target=pose["left_hand"].translation + np.array([reach, 0.0, 0.0]),
        ),
        "posture": wbqp.JointImpedance(K=10.0, B=2.0, target=robot.q0),
    }
    return tasks


def contact_residuals(robot, q, v, tau, qdd, forces, contacts):
    """The equation of motion's and the rigid contacts' residuals, from pinocchio."""
    M, h, fr = pin_dynamics(robot, q, v, [c.frame for c in contacts])
    rhs = tau.copy()
    acc = []
    for c in contacts:
        _, J, dJv = fr[c.frame]
        rhs += J.T @ forces[c.name]
        acc.append(J @ qdd + dJv + c.kd * (J @ v))
    return M @ qdd + h - rhs, np.concatenate(acc), h


def cone_violation(contact, R: np.ndarray, w: np.ndarray) -> float:
    """max of U w_local (> 0: outside the cone) for a world-aligned wrench at the frame; the
    negative normal force counts too."""
    local = np.concatenate([R.T @ w[:3], R.T @ w[3:]])
    U = wrench_cone(contact.half_length, contact.half_width, contact.mu)
    return float(max((U @ local).max(), -local[2]))


# ----------------------------------------------------------------------------- 1. cone
def corner_map(X: float, Y: float) -> np.ndarray:
    """6 x 12: four corner forces (x, y, z each) -> the wrench at the rectangle's centre."""
    G = np.zeros((6, 12))
    for i, (x, y) in enumerate([(X, Y), (X, -Y), (-X, -Y), (-X, Y)]):
        G[:3, 3 * i : 3 * i + 3] = np.eye(3)
        G[3:, 3 * i : 3 * i + 3] = pin.skew(np.array([x, y, 0.0]))  # p x f
    return G


CONE = dict(X=st.floats(0.01, 0.3), Y=st.floats(0.01, 0.3), mu=st.floats(0.1, 1.5), seed=SEEDS)


@settings(max_examples=60, deadline=None)
@given(**CONE)
def test_wrench_cone_contains_every_corner_force_combination(X, Y, mu, seed):
    """Corner forces inside their friction pyramids make wrenches with U w <= 0."""
    rng = np.random.default_rng(seed)
    U = wrench_cone(X, Y, mu)
    assert U.shape == (16, 6)
    G = corner_map(X, Y)
    for _ in range(20):
        fz = rng.uniform(0.0, 100.0, 4) * (rng.uniform(size=4) < 0.8)
        # tangential parts anywhere in the pyramid, often on its edges
        t = rng.uniform(-1.0, 1.0, (4, 2))
        t = np.where(rng.uniform(size=(4, 2)) < 0.3, np.sign(t), t)
        f = np.column_stack([mu * fz[:, None] * t, fz]).ravel()
        w = G @ f
        assert (U @ w).max() <= 1e-9 * (1.0 + fz.sum())


def _lp_max(c, A_ub, b_ub, n):
    res = linprog(-c, A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * n, method="highs")
    assert res.status == 0, res.message  # unbounded (status 3): the cone lets fz go negative
    return -res.fun


@settings(max_examples=40, deadline=None)
@given(**CONE)
def test_wrench_cone_is_exactly_the_corner_force_cone(X, Y, mu, seed):
    """Along random directions d, max d.w over {U w <= 0, fz <= 1} equals max d.w over the
    wrenches of corner forces in their pyramids with total normal force <= 1 (no missing and
    no extra wrenches)."""
    rng = np.random.default_rng(seed)
    U = wrench_cone(X, Y, mu)
    G = corner_map(X, Y)
    ez = np.eye(6)[2]
    # the corner-force polytope: |fx|, |fy| <= mu fz at each corner, sum fz <= 1
    P = []
    for i in range(4):
        for k, s in ((0, 1), (0, -1), (1, 1), (1, -1)):
            row = np.zeros(12)
            row[3 * i + k], row[3 * i + 2] = s, -mu
            P.append(row)
    P.append(np.tile([0.0, 0.0, 1.0], 4))
    P = np.array(P)
    bP = np.zeros(len(P))
    bP[-1] = 1.0
    for _ in range(4):
        d = rng.standard_normal(6)
        d[3:] /= max(X, Y)  # moments of a comparable size to the forces
        by_cone = _lp_max(d, np.vstack([U, ez]), np.r_[np.zeros(len(U)), 1.0], 6)
        by_corners = _lp_max(G.T @ d, P, bP, 12)
        assert by_cone == pytest.approx(by_corners, abs=1e-7 * (1.0 + abs(by_corners)))


# ------------------------------------------------------------------- 2. CoM kinematics
def _path(robot, q, v, qdd):
    model = robot.model
    return lambda t: pin.integrate(model, q, v * t + 0.5 * qdd * t * t)


@settings(max_examples=40, deadline=None)
@given(seed=SEEDS)
def test_com_and_sole_rows_match_finite_differences(seed):
    """Along q(t) = q (+) (v t + qdd t^2 / 2): dc/dt = J v and d2c/dt2 = J qdd + dJ v for the
    centre of mass (ModelState.com() and the CenterOfMass task's rows), and the same for the
    sole's origin (ModelState.frame, linear rows), at random states within the joint limits."""
    robot = humanoid()
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(seed)
    q = random_configuration(robot, rng)
    v = rng.uniform(-1.0, 1.0, robot.nv)
    qdd = rng.uniform(-3.0, 3.0, robot.nv)
    state = ModelState(robot)
    state.update(q, v)
    cq = state.com()
    target = rng.uniform(-1.0, 1.0, 3)
    rows = wbqp.CenterOfMass(K=1.0, B=1.0, target=target).rows(state, {})
    path = _path(robot, q, v, qdd)
    path0 = _path(robot, q, v, np.zeros(robot.nv))  # the drift alone: qdd = 0

    def com(qq):
        return pin.centerOfMass(model, data, qq).copy()

    def sole(qq):
        pin.framesForwardKinematics(model, data, qq)
        return data.oMf[model.getFrameId("left_sole")].translation.copy()

    def d1(x, p, h=1e-6):
        return (x(p(h)) - x(p(-h))) / (2 * h)

    def d2(x, p, h=1e-4):
        return (x(p(h)) - 2 * x(p(0.0)) + x(p(-h))) / h**2

    fq = state.frame("left_sole")
    cases = [
        (com, cq.J_world[:3], cq.drift_world[:3], cq.pose.translation),
        (com, rows.J, rows.drift, None),
        (sole, fq.J_world[:3], fq.drift_world[:3], fq.pose.translation),
    ]
    for x, J, drift, position in cases:
        assert J.shape == (3, robot.nv)
        if position is not None:
            np.testing.assert_allclose(position, x(q), atol=1e-12)
        vel, acc, acc0 = d1(x, path), d2(x, path), d2(x, path0)
        assert np.linalg.norm(J @ v - vel) <= 1e-6 * (1.0 + np.linalg.norm(vel))
        assert np.linalg.norm(J @ qdd + drift - acc) <= 1e-5 * (1.0 + np.linalg.norm(acc))
        assert np.linalg.norm(drift - acc0) <= 1e-5 * (1.0 + np.linalg.norm(acc0))
    # the task's error is c - target
    np.testing.assert_allclose(rows.error, com(q) - target, atol=1e-12)


# --------------------------------------------------------------- 3. the contact level
def standing_controller(robot, kd=0.0, hand_W=None, constraints=(), reach=0.05, at=None):
    tasks = standing_tasks(robot, hand_W, reach, at)
    contacts = soles(kd=kd)
    stack = wbqp.Stack(
        [tasks["com"], tasks["base"]], tasks["right_hand"], tasks["left_hand"], tasks["posture"]
    )
    ctrl = wbqp.CascadeQP(robot, stack, list(constraints), solver="daqp", contacts=contacts)
    return ctrl, contacts, tasks


def check_report(robot, ctrl, contacts, tau):
    last = ctrl.last
    assert tau.shape == (robot.nv,)
    assert np.all(tau[: robot.n_base] == 0.0)
    assert last.levels[0].name == "contacts"
    assert last.qdd.shape == (robot.nv,)
    assert set(last.forces) == {c.name for c in contacts}
    assert last.x.shape == (robot.nv + 6 * len(contacts),)
    np.testing.assert_array_equal(last.x[: robot.nv], last.qdd)
    return last


def check_motion(robot, ctrl, held, q, v, tau):
    """M qdd + h = tau + J_c^T f and J_c qdd + dJ_c v = -kd J_c v over the contacts held."""
    last = ctrl.last
    eom, acc, h = contact_residuals(robot, q, v, tau, last.qdd, last.forces, held)
    assert np.abs(eom).max() <= 1e-8 * (1.0 + np.abs(h).max())
    assert np.abs(acc).max() <= 1e-8 * (1.0 + np.abs(v).max())


def check_cones(robot, ctrl, held, q, v):
    """Each held contact's force meets its own rows (lo <= F f <= hi) and, independently, the
    wrench cone of its rectangle in its frame."""
    last = ctrl.last
    state = ModelState(robot)
    state.update(q, v)
    _, _, frames = pin_dynamics(robot, q, v, [c.frame for c in held])
    for c in held:
        f = last.forces[c.name]
        rows = c.rows(state)
        Ff = rows.F @ f
        # the cascade's contract: every hard row within 1e-6 relative to 1 + |bound| (bounds are 0)
        tol = 1e-6 * (1.0 + np.abs(f).max())
        assert np.all(Ff <= rows.hi + tol) and np.all(Ff >= rows.lo - tol), c.name
        assert cone_violation(c, frames[c.frame][0], f) <= tol, c.name


def check_contact_physics(robot, ctrl, contacts, q, v, tau):
    last = check_report(robot, ctrl, contacts, tau)
    check_motion(robot, ctrl, contacts, q, v, tau)
    check_cones(robot, ctrl, contacts, q, v)
    return last


def test_standing_at_rest_carries_the_weight_symmetrically():
    robot = humanoid()
    ctrl, contacts, _ = standing_controller(robot, reach=0.0)
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    tau = ctrl.compute(q, v)
    last = check_contact_physics(robot, ctrl, contacts, q, v, tau)
    fl, fr = last.forces["left_sole"], last.forces["right_sole"]
    mg = weight(robot)
    # at rest with the centre of mass at its target: no momentum change, so the ground
    # carries exactly the weight, and nothing horizontal
    np.testing.assert_allclose(fl[:3] + fr[:3], [0.0, 0.0, mg], atol=1e-6 * mg)
    # the humanoid and q0 are mirror-symmetric about the x-z plane: so are the wrenches
    mirror = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    np.testing.assert_allclose(fl, mirror * fr, atol=1e-6 * mg)
    assert fl[2] == pytest.approx(mg / 2, rel=1e-6)
    # and at rest the commanded motion is rest
    assert np.abs(last.qdd).max() <= 1e-8


@settings(max_examples=40, deadline=None)
@given(seed=SEEDS, kd=st.sampled_from([0.0, 20.0]), limits=st.booleans())
def test_contact_level_holds_near_standing(seed, kd, limits):
    """Random small perturbations of the standing state (moving feet included; the task
    targets at the perturbed pose, the posture's at q0): the equation of motion with the
    contact forces, the rigid-contact rows (with velocity feedback kd) and the friction cones
    hold; torque limits do not change that."""
    robot = humanoid()
    rng = np.random.default_rng(seed)
    constraints = [wbqp.TorqueLimits(robot)] if limits else []
    q, v = near_q0(robot, rng, dq=0.01, dv=0.05)
    ctrl, contacts, _ = standing_controller(robot, kd=kd, constraints=constraints, at=q)
    tau = ctrl.compute(q, v)
    check_contact_physics(robot, ctrl, contacts, q, v, tau)
    if limits:
        effort = robot.effort_limit[robot.n_base :]
        assert np.all(np.abs(tau[robot.n_base :]) <= effort * (1 + 1e-9))


@settings(max_examples=15, deadline=None)
@given(seed=SEEDS)
def test_contact_level_holds_where_friction_and_cop_rows_bind(seed):
    """Larger perturbations (3 cm / 0.03 rad and 0.2 rad/s per coordinate) with the targets
    at q0: the right hand's small rotational inertia asks for large accelerations, so cone
    rows often bind (the QP path).  The equation of motion and the contact rows are the top
    level's equalities: they must hold there too."""
    robot = humanoid()
    rng = np.random.default_rng(seed)
    ctrl, contacts, _ = standing_controller(robot)
    q, v = near_q0(robot, rng, dq=0.03, dv=0.2)
    tau = ctrl.compute(q, v)
    check_contact_physics(robot, ctrl, contacts, q, v, tau)


# ----------------------------------------------------------------- 4. laws.prioritized
def _random_rows(rng, m, n, kind, above):
    """m x n rows: full, of low rank, or partly in the span of the rows above."""
    if kind == "low_rank" and m > 1:
        r = int(rng.integers(1, m))
        return rng.standard_normal((m, r)) @ rng.standard_normal((r, n))
    if kind == "overlap" and above is not None:
        J = rng.standard_normal((m, n))
        J[: max(1, m // 2 + 1)] = rng.standard_normal((max(1, m // 2 + 1), above.shape[0])) @ above
        return J
    return rng.standard_normal((m, n))


def _lstsq(A, b, ref):
    """Least squares with singular values below 1e-10 * ref dropped (ref: the unprojected
    rows' norm, so that a product that vanishes up to round-off counts as zero)."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > 1e-10 * ref
    return Vt[keep].T @ ((U[:, keep].T @ b) / s[keep])


def _close(a, b, tol):
    scale = max(1.0, float(np.linalg.norm(a)), float(np.linalg.norm(b)))
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b))) <= tol * scale


@settings(max_examples=80, deadline=None)
@given(
    seed=SEEDS,
    n=st.integers(3, 10),
    m1=st.integers(1, 5),
    m2=st.integers(1, 6),
    kind1=st.sampled_from(["full", "low_rank"]),
    kind2=st.sampled_from(["full", "low_rank", "overlap"]),
    with_beta=st.booleans(),
    with_W=st.booleans(),
)
def test_prioritized_two_levels_is_eq15(seed, n, m1, m2, kind1, kind2, with_beta, with_W):
    rng = np.random.default_rng(seed)
    m1 = min(m1, n - 1)
    J1 = _random_rows(rng, m1, n, kind1, None)
    J2 = _random_rows(rng, m2, n, kind2, J1)
    a1, a2 = rng.standard_normal(m1), rng.standard_normal(m2)
    W = random_spd(rng, m2, 30.0) if with_W else None
    beta = rng.standard_normal(n) if with_beta else None
    x = laws.prioritized([(J1, a1), (J2, a2) if W is None else (J2, a2, W)], beta)
    ref = laws.dual_priority_acceleration(J1, J2, a1, a2, W=W, beta=beta)
    assert x.shape == (n,)
    assert _close(x, ref, 1e-9)


@settings(max_examples=60, deadline=None)
@given(
    seed=SEEDS,
    n=st.integers(5, 12),
    dims=st.lists(st.integers(1, 5), min_size=3, max_size=4),
    kinds=st.lists(st.sampled_from(["full", "low_rank", "overlap"]), min_size=4, max_size=4),
    weighted=st.lists(st.booleans(), min_size=4, max_size=4),
    with_beta=st.booleans(),
)
def test_prioritized_each_level_optimal_below_the_levels_above(
    seed, n, dims, kinds, weighted, with_beta
):
    """Each level's weighted task value is the least-squares optimum over the null space of
    the levels above (numpy lstsq on the reduced problem), and what is left free at the end
    takes beta's projection (or nothing)."""
    rng = np.random.default_rng(seed)
    levels, above = [], None
    for m, kind, w in zip(dims, kinds[: len(dims)], weighted[: len(dims)], strict=True):
        J = _random_rows(rng, m, n, kind, above)
        a = rng.standard_normal(m)
        levels.append((J, a, random_spd(rng, m, 20.0)) if w else (J, a))
        above = J if above is None else np.vstack([above, J])
    beta = rng.standard_normal(n) if with_beta else None
    x = laws.prioritized(levels, beta)
    stacked = np.zeros((0, n))
    checked = 0
    for level in levels:
        J, a = level[0], level[1]
        L = np.linalg.cholesky(level[2]) if len(level) == 3 else np.eye(len(a))
        N = np.eye(n) if stacked.shape[0] == 0 else null_space(stacked, rcond=1e-10)
        if N.shape[1]:
            A = L.T @ J @ N
            z = _lstsq(A, L.T @ (a - J @ x), np.linalg.norm(L.T @ J))
            best = L.T @ J @ (x + N @ z)
            # the level's weighted value is unique at the optimum: x must attain it
            assert _close(L.T @ J @ x, best, 1e-8)
            checked += 1
        stacked = np.vstack([stacked, J])
    assert checked >= 1
    N = null_space(stacked, rcond=1e-10)
    free = N.T @ x
    expected = np.zeros(N.shape[1]) if beta is None else N.T @ beta
    assert _close(free, expected, 1e-8)


# -------------------------------------------------- 5. the cascade is Eq. 15 on contacts
def independent_levels(robot, q, v, contacts, levels_tasks, state):
    """The cascade's problem built from pinocchio and the tasks' own rows: x = (qdd, f_L,
    f_R); the contact level (base rows of M qdd + h = S^T tau + J_c^T f, and J_c qdd + dJ_c v
    = -kd J_c v), then each level's rows padded with zero force columns."""
    nv = robot.nv
    nf = 6 * len(contacts)
    M, h, frames = pin_dynamics(robot, q, v, [c.frame for c in contacts])
    Jc = np.vstack([frames[c.frame][1] for c in contacts])
    rhs_c = np.concatenate([-frames[c.frame][2] - c.kd * frames[c.frame][1] @ v for c in contacts])
    top = np.zeros((6 + nf, nv + nf))
    top[:6, :nv] = M[:6]
    top[:6, nv:] = -Jc[:, :6].T
    top[6:, :nv] = Jc
    levels = [(top, np.concatenate([-h[:6], rhs_c]))]
    for tasks in levels_tasks:
        parts = [t.rows(state, {}) for t in tasks]
        J = np.vstack([np.hstack([p.J, np.zeros((p.J.shape[0], nf))]) for p in parts])
        a = np.concatenate([p.a for p in parts])
        W = np.zeros((len(a), len(a)))
        i = 0
        for p in parts:
            k = len(p.a)
            W[i : i + k, i : i + k] = p.W
            i += k
        levels.append((J, a, W))
    return levels, M, h, Jc


@settings(max_examples=40, deadline=None)
@given(
    seed=SEEDS,
    hand_W=st.sampled_from([None, "passive"]),
    with_com=st.booleans(),
    at_q0=st.booleans(),
)
def test_cascade_equals_prioritized_on_standing_humanoid(seed, hand_W, with_com, at_q0):
    """The issue's check: with no inequality active, the cascade is laws.prioritized over
    x = (qdd, f_L, f_R), levels built independently.  States near q0 with the task targets
    at the state (the posture's at q0) and slow motion, so that no friction row binds."""
    robot = humanoid()
    rng = np.random.default_rng(seed)
    q, v = (robot.q0.copy(), np.zeros(robot.nv)) if at_q0 else near_q0(robot, rng, 0.02, 0.003)
    tasks = standing_tasks(robot, hand_W, at=q)
    contacts = soles(kd=float(rng.choice([0.0, 10.0])))
    order = [[tasks["right_hand"]], [tasks["left_hand"]], [tasks["posture"]]]
    if with_com:
        order.insert(0, [tasks["com"], tasks["base"]])
    stack = wbqp.Stack(*order)
    ctrl = wbqp.CascadeQP(robot, stack, [], solver="daqp", contacts=contacts)
    tau = ctrl.compute(q, v)
    # the law holds where no inequality is active (rarely, a sole's centre-of-pressure row
    # binds at these states: that draw says nothing about the law)
    assume(ctrl.last.active == [])
    state = ModelState(robot)
    state.update(q, v)
    levels, M, h, Jc = independent_levels(robot, q, v, contacts, order, state)
    x = laws.prioritized(levels)
    nv = robot.nv
    qdd, f = x[:nv], x[nv:]
    tau_ref = M @ qdd + h - Jc.T @ f
    scale = 1.0 + np.abs(tau_ref).max()
    assert np.abs(tau_ref[:6]).max() <= 1e-8 * scale  # the base is unactuated
    assert np.abs(tau - tau_ref).max() <= 1e-6 * scale
    mg = weight(robot)
    for i, c in enumerate(contacts):
        np.testing.assert_allclose(ctrl.last.forces[c.name], f[6 * i : 6 * i + 6], atol=1e-6 * mg)
    np.testing.assert_allclose(ctrl.last.qdd, qdd, atol=1e-6 * (1.0 + np.abs(qdd).max()))


# ------------------------------------------------------------------ 6. contact ramps
@pytest.mark.parametrize("com_over_left", [False, True])
def test_contact_ramp_moves_the_load_without_jumps(com_over_left):
    """At a fixed standing state (q0, at rest): deactivate(ramp_ticks=200) brings the right
    normal force down to 0 (under the ramp's bound, no step above 1.5 times the ramp's rate),
    then the right foot carries nothing; activate(ramp_ticks=100) brings the same force back.

    With the CoM target over the left foot, at this state the CoM must first accelerate to
    the left, which the right foot pushes for (it carries the whole weight before the ramp)."""
    robot = humanoid()
    ctrl, (left, right), tasks = standing_controller(robot)
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    if com_over_left:
        model, data = robot.model, robot.model.createData()
        pin.framesForwardKinematics(model, data, q)
        p = data.oMf[model.getFrameId("left_sole")].translation
        c0 = pin.centerOfMass(model, data, q)
        tasks["com"].set_target([p[0], p[1], c0[2]])
    mg = weight(robot)
    ctrl.compute(q, v)
    before = {k: f.copy() for k, f in ctrl.last.forces.items()}
    f0 = before["right_sole"][2]
    assert f0 > 0.2 * mg  # the right foot carries a real share before the ramp
    right.deactivate(ramp_ticks=200)
    fz = [f0]
    for k in range(1, 201):
        tau = ctrl.compute(q, v)
        f = ctrl.last.forces["right_sole"]
        fz.append(f[2])
        if k < 200:
            assert right.active
            assert f[2] <= f0 * (1 - k / 200) + 1e-6 * mg
            if k % 50 == 0:
                check_cones(robot, ctrl, [left, right], q, v)
    assert np.abs(np.diff(fz)).max() <= 1.5 * f0 / 200 + 1e-6 * mg
    assert not right.active
    assert np.all(ctrl.last.forces["right_sole"] == 0.0)
    tau = ctrl.compute(q, v)
    assert np.all(ctrl.last.forces["right_sole"] == 0.0)
    # only the left foot holds: the equation of motion without the right foot's force
    check_report(robot, ctrl, [left, right], tau)
    check_motion(robot, ctrl, [left], q, v, tau)
    check_cones(robot, ctrl, [left], q, v)
    assert ctrl.last.forces["left_sole"][2] >= 0.0
    right.activate(ramp_ticks=100)
    fz = [0.0]
    for k in range(1, 101):
        ctrl.compute(q, v)
        fz.append(ctrl.last.forces["right_sole"][2])
        assert fz[-1] <= mg * k / 100 + 1e-6 * mg  # the bound rises to the weight
    assert np.abs(np.diff(fz)).max() <= 1.5 * mg / 100 + 1e-6 * mg
    ctrl.compute(q, v)
    assert right.active and not right.ramping
    for name, f in before.items():
        np.testing.assert_allclose(ctrl.last.forces[name], f, atol=1e-6 * mg)


# ------------------------------------------------------------------- 7. the scenario
@pytest.mark.slow  # (a 2 s humanoid closed loop)
def test_humanoid_scenario_balances_holds_and_reaches():
    """2.5 s of wbqp.scenarios.humanoid: the 20 N push on the right hand at 1.0-1.5 s and the
    left hand's reach from 0.5 s."""
    sc = wbqp.scenarios.humanoid(duration=2.5)
    robot = sc.robot
    model, data = robot.model, robot.model.createData()
    t0, t1, push = sc.push
    assert (t0, t1) == (1.0, 1.5) and np.linalg.norm(push) == pytest.approx(20.0)
    forces = []
    sc_contacts = {c.name: c for c in sc.contacts}

    def observer(t, q):
        forces.append({k: f.copy() for k, f in sc.controller.last.forces.items()})

    log = sc.run(observer=observer)
    t = log.t
    assert len(forces) == len(t)
    # the controller's contact forces are inside their cones at every tick
    worst = 0.0
    for q, fs in zip(log.q, forces, strict=True):
        pin.framesForwardKinematics(model, data, q)
        for name, f in fs.items():
            R = data.oMf[model.getFrameId(sc_contacts[name].frame)].rotation
            worst = max(worst, cone_violation(sc_contacts[name], R, f) / (1.0 + np.abs(f).max()))
    assert worst <= 1e-7
    # the soles stay put (the ground is compliant: a little sinking is allowed)
    for s in SOLES:
        p = log.positions[s]
        assert np.abs(p - p[0]).max() < 0.005, s
    # the centre of mass stays well inside the support polygon of the two soles
    pin.framesForwardKinematics(model, data, log.q[0])
    corners = np.array(
        [
            data.oMf[model.getFrameId(f"{s}_{c}")].translation[:2]
            for s in SOLES
            for c in ("front_left", "front_right", "back_left", "back_right")
        ]
    )
    hull = ConvexHull(corners)
    com = np.array([pin.centerOfMass(model, data, q).copy() for q in log.q])
    depth = -(com[:, :2] @ hull.equations[:, :2].T + hull.equations[:, 2]).max(axis=1)
    assert depth.min() > 0.05  # m inside every edge
    # the right hand: K = 1000 N/m against 20 N is 2 cm, with some overshoot < 3 cm
    rh = log.positions["right_hand"]
    dev = np.linalg.norm(rh - rh[0], axis=1)
    during = (t >= t0) & (t < t1)
    assert dev[t < t0].max() < 1e-3
    assert 0.01 < dev[during].max() < 0.03
    assert dev[t >= 2.0].max() < 0.005  # back within 5 mm after the push
    # the centre of mass has priority and 3x the stiffness (3000 N/m: 20 N is 6.7 mm): its
    # error is a fraction of the hand's
    c_err = np.linalg.norm(com - com[0], axis=1)
    assert c_err.max() < 0.5 * dev.max()
    assert c_err.max() < 1.25 * 20.0 / 3000.0
    # the left hand reaches its goal (its reference: the start + HUMANOID_REACH, from 0.5 s)
    lh = log.positions["left_hand"]
    goal = lh[0] + np.array(wbqp.scenarios.HUMANOID_REACH)
    assert np.linalg.norm(lh[-1] - goal) < 0.01
    assert np.linalg.norm(lh[int(np.searchsorted(t, 0.5))] - goal) > 0.1  # it did move


# ------------------------------------------------------------------ 8. bad inputs
def _stack(robot):
    return wbqp.Stack(wbqp.JointImpedance(K=1.0, B=1.0, target=robot.q0))


def test_bad_contacts_are_refused_naming_the_argument():
    robot = humanoid()
    L = wbqp.SurfaceContact("left_sole", HALF_LENGTH, HALF_WIDTH)
    cases = [
        ([wbqp.CenterOfMass(K=1.0, B=1.0)], wbqp.InvalidTaskError, "contacts"),
        (["left_sole"], wbqp.InvalidTaskError, "contacts"),
        (L, wbqp.InvalidTaskError, "contacts"),
        ([L, wbqp.SurfaceContact("left_sole", 0.1, 0.05)], wbqp.InvalidTaskError, "left_sole"),
        ([L, L], wbqp.InvalidTaskError, "contacts"),
        (
            [L, wbqp.PointContact("right_hand", name="left_sole")],
            wbqp.InvalidTaskError,
            "left_sole",
        ),
        ([wbqp.SurfaceContact("no_such_sole", 0.1, 0.05)], wbqp.UnknownFrameError, "no_such_sole"),
        ([wbqp.PointContact("no_such_point")], wbqp.UnknownFrameError, "no_such_point"),
    ]
    for contacts, error, word in cases:
        with pytest.raises(error, match=word) as info:
            wbqp.CascadeQP(robot, _stack(robot), [], contacts=contacts)
        assert isinstance(info.value, wbqp.WBQPError)


@pytest.mark.parametrize(
    "make, word",
    [
        (lambda: wbqp.SurfaceContact("left_sole", 0.1, 0.05, mu=0.0), "mu"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.1, 0.05, mu=-0.5), "mu"),
        (lambda: wbqp.PointContact("left_sole", mu=0.0), "mu"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.1, 0.05, mu=float("nan")), "mu"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.1, 0.05, f_min=10.0, f_max=5.0), "f_max"),
        (lambda: wbqp.PointContact("left_sole", f_min=10.0, f_max=10.0), "f_max"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.1, 0.05, f_min=-1.0), "f_min"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.0, 0.05), "half_length"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.1, -0.05), "half_width"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.1, 0.05, kd=-1.0), "kd"),
        (lambda: wbqp.PointContact("left_sole", normal=(0, 0, 0)), "normal"),
    ],
)
def test_bad_contact_parameters_are_refused(make, word):
    with pytest.raises(wbqp.InvalidTaskError, match=word):
        make()


def test_wrench_at_a_contact_frame_is_refused():
    robot = humanoid()
    ctrl, _, _ = standing_controller(robot)
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    ctrl.compute(q, v)
    good = ctrl.compute(q, v, {"right_hand": np.zeros(6)})
    for frame in SOLES:
        with pytest.raises(wbqp.InvalidStateError, match=frame) as info:
            ctrl.compute(q, v, {frame: np.r_[0.0, 0.0, 100.0, 0.0, 0.0, 0.0]})
        assert isinstance(info.value, wbqp.WBQPError)
    # nothing moved on: the next tick is the same as before
    np.testing.assert_allclose(ctrl.compute(q, v), good, atol=1e-9)


# ------------------------------------------------------------ fixes from the review
def test_contacts_that_cannot_be_held_are_an_infeasible_error_not_a_compromise():
    """A 500 N push at the hand with every joint's acceleration capped at 0.5 rad/s^2: no motion
    keeps both soles still and the base dynamics (checked independently by an LP) - the
    cascade must say so instead of returning a torque that breaks the equation of motion."""
    robot = humanoid()
    ctrl, _, _ = standing_controller(
        robot,
        constraints=[wbqp.TorqueLimits(robot), wbqp.JointAccelerationLimits(robot, 0.5)],
    )
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    push = {"right_hand": np.array([500.0, 0, 0, 0, 0, 0])}
    # the LP: the contact level's rows as equalities, the hard rows as inequalities
    ctrl.compute(q, v)  # (a feasible tick fills the rows' shapes)
    with pytest.raises(wbqp.InfeasibleError):
        ctrl.compute(q, v, push)
    B, c, breaks, tau_ext = ctrl._rows
    C, lb, ub, _ = ctrl._build.inequalities(ctrl.constraints, tau_ext)
    r1 = int(breaks[1])
    n = B.shape[1]
    finite_ub, finite_lb = ub < 1e200, lb > -1e200
    res = linprog(
        np.zeros(n),
        A_ub=np.vstack([C[finite_ub], -C[finite_lb]]),
        b_ub=np.concatenate([ub[finite_ub], -lb[finite_lb]]),
        A_eq=B[:r1],
        b_eq=c[:r1],
        bounds=[(None, None)] * n,
    )
    assert res.status == 2  # infeasible: the error was right


@pytest.mark.parametrize("damping", [(1e-3, 1e-3), (0.1, 0.05)])
def test_damping_never_touches_the_contact_level(damping):
    robot = humanoid()
    rng = np.random.default_rng(3)
    tasks = standing_tasks(robot)
    contacts = soles()
    stack = wbqp.Stack(
        [tasks["com"], tasks["base"]], tasks["right_hand"], tasks["left_hand"], tasks["posture"]
    )
    ctrl = wbqp.CascadeQP(robot, stack, solver="daqp", contacts=contacts, damping=damping)
    q, v = near_q0(robot, rng, 0.01, 0.1)
    tau = ctrl.compute(q, v)
    assert ctrl.last.levels[0].near_singular is False  # (its rows are scaled to m/s^2)
    check_motion(robot, ctrl, contacts, q, v, tau)


def test_relax_keeps_the_contacts_friction_rows():
    """With ``on_infeasible="relax"`` joint rows may give way, a contact's friction or
    unilateral rows may not (they are physics).

    - The left elbow 1 cm from its upper limit at 3 rad/s: its position row asks for a
      100 rad/s^2 deceleration, its acceleration row allows 10: the joint rows conflict,
      they give way (the elbow's only), and the torque holds both soles in their cones.
    - A hip joint moving at 1 rad/s with every acceleration capped at 1e-3 rad/s^2: no
      motion keeps the soles still; the tick must not break a contact (an InfeasibleError,
      or a torque that holds them)."""
    robot = humanoid()
    tasks = standing_tasks(robot)
    contacts = soles()
    stack = wbqp.Stack([tasks["com"], tasks["base"]], tasks["posture"])
    j = robot.dof_names.index("left_elbow")
    jq = robot.model.joints[robot.model.getJointId("left_elbow")].idx_q
    limits = [
        wbqp.TorqueLimits(robot),
        wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=100.0),
        wbqp.JointAccelerationLimits(robot, 10.0),
    ]
    ctrl = wbqp.CascadeQP(
        robot, stack, limits, solver="daqp", contacts=contacts, on_infeasible="relax"
    )
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    q[jq] = robot.upper_position_limit[j] - 0.01
    v[j] = 3.0
    tau = ctrl.compute(q, v)
    relaxed = ctrl.last.relaxed
    assert "InfeasibleError" in ctrl.last.error
    assert set(relaxed) <= {
        "JointPositionLimits[left_elbow]",
        "JointAccelerationLimits[left_elbow]",
    }
    assert relaxed and all(room > 0.0 for room in relaxed.values()), relaxed
    check_motion(robot, ctrl, contacts, q, v, tau)
    check_cones(robot, ctrl, contacts, q, v)

    limits = [wbqp.TorqueLimits(robot), wbqp.JointAccelerationLimits(robot, 1e-3)]
    ctrl = wbqp.CascadeQP(
        robot, stack, limits, solver="daqp", contacts=soles(), on_infeasible="relax"
    )
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    v[8] = 1.0  # a hip joint moving: it cannot be stopped at 1e-3 rad/s^2 with v = 0 elsewhere
    try:
        tau = ctrl.compute(q, v)
    except wbqp.InfeasibleError as exc:
        assert "contacts cannot be held" in str(exc)  # an error, never a broken contact
    else:
        assert not any(k.startswith(("left_sole", "right_sole")) for k in ctrl.last.relaxed)
        check_motion(robot, ctrl, ctrl.contacts, q, v, tau)
        check_cones(robot, ctrl, ctrl.contacts, q, v)


def test_contact_ramps_start_where_they_are_and_move_once_per_tick_in_a_switch():
    robot = humanoid()
    q, v = robot.q0.copy(), np.zeros(robot.nv)
    ctrl, contacts, _ = standing_controller(robot)
    right = contacts[1]
    ctrl.compute(q, v)
    f0 = ctrl.last.forces["right_sole"][2]
    right.activate(5)  # already in contact: nothing happens
    ctrl.compute(q, v)
    assert ctrl.last.forces["right_sole"][2] == pytest.approx(f0, rel=1e-9)
    # a release before any tick of a fresh controller starts from the weight's share
    fresh, fresh_contacts, _ = standing_controller(robot)
    fresh_contacts[1].deactivate(10)
    fresh.compute(q, v)
    first = fresh.last.forces["right_sole"][2]
    assert first == pytest.approx(0.9 * weight(robot) / 2, rel=1e-6)
    # f_min > 0: the ramp may pass below it (no infeasible tick)
    low = wbqp.SurfaceContact("right_sole", 0.11, 0.06, f_min=20.0)
    c2 = wbqp.CascadeQP(robot, ctrl.stack, solver="daqp", contacts=[contacts[0], low])
    c2.compute(q, v)
    low.deactivate(20)
    for _ in range(20):
        c2.compute(q, v)
    assert not low.active
    # shared by two controllers in a Switch: the ramp advances once per tick
    a, ca, _ = standing_controller(robot)
    stack_b = wbqp.Stack(*[lvl.tasks for lvl in a.stack.levels])
    b = wbqp.CascadeQP(robot, stack_b, solver="daqp", contacts=ca)
    sw = wbqp.Switch(a)
    sw.compute(q, v)
    f_start = sw.last.forces["right_sole"][2]
    sw.switch_to(b, 10)
    ca[1].deactivate(10)
    for _ in range(5):
        sw.compute(q, v)
    # half way after 5 of 10 ticks (advanced twice per tick, it would be done)
    assert ca[1].active and ca[1].normal_upper() == pytest.approx(0.5 * f_start, rel=1e-6)
    for _ in range(5):
        sw.compute(q, v)
    assert not ca[1].active


@pytest.mark.slow
def test_the_humanoid_stays_balanced_for_the_demo_s_whole_run():
    """``wbqp demo humanoid`` runs 10 s.  With the soles' contact velocity gain at 0 the
    stance drifted on the compliant ground into an oscillation that grew until, 4.3 s in,
    the contacts could not be held; ``scenarios.SOLE_KD`` damps it.  Over the last 2 s: the
    joints and the base nearly still, the soles within 1 cm of where they started, the
    centre of mass over the middle of the feet."""
    sc = wbqp.scenarios.humanoid(duration=10.0)
    log = sc.run()
    robot = sc.robot
    assert len(log.q) >= 10_000
    V = np.asarray(log.v)[-2000:]
    assert np.abs(V[:, robot.actuated]).max() < 0.5  # rad/s
    assert np.abs(V[:, :6]).max() < 0.05
    model, data = robot.model, robot.model.createData()
    q_end, q_start = np.asarray(log.q[-1]), np.asarray(log.q[0])
    for q in (q_start, q_end):
        pin.framesForwardKinematics(model, data, q)
        if q is q_start:
            soles0 = [data.oMf[model.getFrameId(f)].translation.copy() for f in SOLES]
        else:
            soles1 = [data.oMf[model.getFrameId(f)].translation.copy() for f in SOLES]
    for a, b in zip(soles0, soles1, strict=True):
        # (the simulated friction is regularised: under the push and the reach the soles
        # creep, 6.7 and 2.9 mm over the 10 s when written)
        assert np.linalg.norm(a - b) < 1e-2  # m
    com = pin.centerOfMass(model, data, q_end)
    middle = 0.5 * (soles1[0] + soles1[1])
    assert np.linalg.norm(com[:2] - middle[:2]) < 0.05
