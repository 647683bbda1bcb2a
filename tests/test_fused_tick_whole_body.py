"""The whole body's fused tick (``wbqp._fused_tick.WholeBodyTick``) against the general numpy path
(``compiled=False``, the reference), and the null-space-basis kernel against an SVD cascade
written here in numpy.

The general path builds its rows from the tasks' and contacts' ``rows()`` methods and
checks the constraints' ``inequalities()``; the fused tick computes the same quantities in
one compiled call.  Every comparison below runs both on the same state.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_spd
from hypothesis import given, settings
from hypothesis import strategies as st

import wbqp
from wbqp._kernels import lexicographic_ls_basis

SEEDS = st.integers(0, 2**32 - 1)
SOLES = ("left_sole", "right_sole")


@functools.cache
def humanoid() -> wbqp.Robot:
    return wbqp.robots.load("humanoid")


def targets(robot: wbqp.Robot) -> dict:
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.q0)
    pose = {f: data.oMf[model.getFrameId(f)].copy() for f in ("right_hand", "left_hand", "pelvis")}
    return {"pose": pose, "com": pin.centerOfMass(model, data, robot.q0).copy()}


def build(variant: str, robot: wbqp.Robot, rng_seed: int, tau_max=None, posture_W=None, **kw):
    """A fresh controller of one stack variant (every object new: the two paths share
    nothing).  ``kw`` goes to CascadeQP."""
    rng = np.random.default_rng(rng_seed)
    t = targets(robot)
    hand_W = "passive" if variant == "passive" else None
    com_inertia = random_spd(rng, 3, 5.0) * 60.0 if variant == "passive" else "passive"
    posture_inertia = "passive" if variant == "passive" else None
    levels = [
        [
            wbqp.CenterOfMass(K=3000.0, B=800.0, target=t["com"], inertia=com_inertia),
            wbqp.BaseOrientation(K=300.0, B=60.0, target=t["pose"]["pelvis"].rotation),
        ],
        [
            wbqp.CartesianImpedance(
                "right_hand",
                K=[1000.0] * 3 + [5.0] * 3,
                B=[80.0] * 3 + [0.2] * 3,
                W=hand_W,
                target=t["pose"]["right_hand"],
            )
        ],
        [
            wbqp.CartesianImpedance(
                "left_hand",
                K=100.0,
                B=20.0,
                axes="position",
                target=t["pose"]["left_hand"].translation + np.array([0.05, -0.02, 0.03]),
            )
        ],
        [wbqp.JointImpedance(K=10.0, B=2.0, target=robot.q0, inertia=posture_inertia, W=posture_W)],
    ]
    if variant == "points":
        # (one corner per foot: more points on one rigid foot over-determine its
        # acceleration whenever the foot turns, the centripetal terms not being rigid)
        corners = ("left_sole_front_left", "right_sole_back_right")
        contacts = [wbqp.PointContact(f, mu=0.8, kd=5.0) for f in corners]
    else:
        kd = 10.0 if variant == "kd" else 0.0
        # (damped levels miss their targets, and the soles' rows would bind: wide soles and
        # high friction keep the damped ticks on the fused path, which is what is compared)
        X, Y, mu = (0.4, 0.3, 2.0) if variant == "damping" else (0.11, 0.06, 0.9)
        contacts = [wbqp.SurfaceContact(f, X, Y, mu=mu, kd=kd) for f in SOLES]
    constraints = (
        []
        if variant in ("points", "bare")
        else [
            wbqp.TorqueLimits(robot, tau_max=tau_max),
            wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=100.0),
        ]
    )
    if variant == "three":
        levels = levels[:3]
    if variant == "released":  # a released hand contact: its force is zero
        contacts.append(wbqp.PointContact("right_hand", mu=0.5))
        contacts[-1].deactivate()
    damping = (0.02, 0.005) if variant == "damping" else None  # (damps the hand level)
    stack = wbqp.Stack(*levels)
    return wbqp.CascadeQP(robot, stack, constraints, contacts=contacts, damping=damping, **kw)


VARIANTS = ["plain", "three", "passive", "points", "kd", "released", "damping", "bare"]


def near_q0(robot, rng, dq=0.03, dv=0.3):
    q = pin.integrate(robot.model, robot.q0, rng.uniform(-dq, dq, robot.nv))
    return q, rng.uniform(-dv, dv, robot.nv)


def assert_same_tick(fast: wbqp.CascadeQP, ref: wbqp.CascadeQP, tau_f, tau_r, tol=1e-9):
    scale = 1.0 + np.abs(tau_r).max()
    assert np.abs(tau_f - tau_r).max() <= tol * scale
    lf, lr = fast.last, ref.last
    assert np.abs(lf.qdd - lr.qdd).max() <= tol * (1.0 + np.abs(lr.qdd).max())
    assert lf.forces.keys() == lr.forces.keys()
    for name in lr.forces:
        np.testing.assert_allclose(lf.forces[name], lr.forces[name], atol=tol * scale, rtol=0)
    assert [r.rank for r in lf.levels] == [r.rank for r in lr.levels]
    assert [r.freedom for r in lf.levels] == [r.freedom for r in lr.levels]
    assert [r.name for r in lf.levels] == [r.name for r in lr.levels]
    for a, b in zip(lf.levels, lr.levels, strict=True):
        assert abs(a.residual - b.residual) <= max(1e-7, tol) * (1.0 + b.residual)
        assert abs(a.sigma_ratio - b.sigma_ratio) <= 1e-6
    if tol <= 1e-9:  # (after QPs, rows at a bound within their tolerance may tie)
        assert lf.active == lr.active
    else:
        assert bool(lf.active) == bool(lr.active)
    if np.isfinite(lr.max_violation):
        assert abs(lf.max_violation - lr.max_violation) <= max(tol, 1e-9)
    else:
        assert lf.max_violation == lr.max_violation


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("variant", VARIANTS)
def test_fused_whole_body_tick_equals_the_general_path(variant, seed):
    """(Seeds, not hypothesis: a tick on which a row binds costs milliseconds of QPs, and
    shrinking a failure would take minutes.)"""
    robot = humanoid()
    fast, ref = build(variant, robot, seed), build(variant, robot, seed, compiled=False)
    assert fast._wb is not None and ref._wb is None
    rng = np.random.default_rng(seed)
    fast_ticks = 0
    for _ in range(4):
        q, v = near_q0(robot, rng, dq=0.02, dv=0.05)
        tau_r = ref.compute(q, v)
        tau_f = fast.compute(q, v)
        if not ref.last.active:
            fast_ticks += 1
            assert fast._lazy  # nothing binds: the fused tick answered alone
            assert_same_tick(fast, ref, tau_f, tau_r)
        elif ref.last.path == fast.last.path:  # a row binds: the exact active set, on the
            # fused tick's rows (built in the kernel) and on the general path's
            assert fast._lazy and fast.last.path.endswith("active set")
            assert_same_tick(fast, ref, tau_f, tau_r, tol=1e-8)
            BINDING_COMPARED[variant] = BINDING_COMPARED.get(variant, 0) + 1
        else:  # the QPs on one path (their backends' tolerance)
            assert np.abs(tau_f - tau_r).max() <= 1e-6 * (1.0 + np.abs(tau_r).max())
    assert fast_ticks  # (near q0 no limit binds: the fused tick is what these compare)


#: binding ticks the exact active set answered on both paths, per variant (a floor below)
BINDING_COMPARED: dict[str, int] = {}


@pytest.mark.parametrize("seed", range(3))
def test_a_whole_body_stack_without_the_centre_of_mass_forms_drifts_from_dJ(seed):
    """No centre-of-mass task: the whole body's fused tick forms every frame's drift (the
    soles' and the tasks') from data.dJ, free-flyer columns included; it equals the general
    path, which takes the drifts from pinocchio's classical accelerations."""
    robot = humanoid()
    t = targets(robot)

    def make(**kw):
        stack = wbqp.Stack(
            wbqp.CartesianImpedance("pelvis", K=300.0, B=60.0, target=t["pose"]["pelvis"]),
            wbqp.CartesianImpedance(
                "right_hand", K=100.0, B=20.0, axes="position", target=t["pose"]["right_hand"]
            ),
            wbqp.JointImpedance(K=10.0, B=2.0, target=robot.q0),
        )
        # (without the centre of mass held, wide soles and high friction keep the
        # perturbed ticks inside the contact rows: the fused tick is what is compared)
        contacts = [wbqp.SurfaceContact(f, 0.4, 0.3, mu=2.0) for f in SOLES]
        return wbqp.CascadeQP(robot, stack, [wbqp.TorqueLimits(robot)], contacts=contacts, **kw)

    fast, ref = make(), make(compiled=False)
    assert fast._wb is not None and fast._wb.drift_from_dJ and ref._wb is None
    rng = np.random.default_rng(seed)
    compared = 0
    model, data = robot.model, robot.model.createData()
    for _ in range(4):
        q, v = near_q0(robot, rng, dq=0.02, dv=0.3)
        # (the soles kept still, as standing: else their rows leave the friction cones)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        Js = np.vstack(
            [pin.getFrameJacobian(model, data, model.getFrameId(f), pin.LOCAL) for f in SOLES]
        )
        v = v - np.linalg.pinv(Js) @ (Js @ v)
        tau_r = ref.compute(q, v)
        tau_f = fast.compute(q, v)
        if not ref.last.active:
            assert fast._lazy
            assert_same_tick(fast, ref, tau_f, tau_r)
            compared += 1
        else:  # (a row binds: the QPs on both paths' rows, to their tolerance)
            assert np.abs(tau_f - tau_r).max() <= 1e-6 * (1.0 + np.abs(tau_r).max())
    assert compared >= 1


def tight_torque_limits(robot: wbqp.Robot) -> np.ndarray:
    """Torque limits at 70 % of the standing torques above 20 N m (the knees and hips):
    they bind at q0."""
    probe = build("plain", robot, 0, compiled=False)
    probe.compute(robot.q0, np.zeros(robot.nv))
    need = np.abs(probe.last.tau[robot.actuated])
    return np.maximum(np.where(need > 20.0, 0.7 * need, robot.effort_limit[robot.actuated]), 1)


def test_binding_ticks_take_the_exact_active_set_on_the_fused_rows():
    """Torque limits that bind at q0 (70 % of the standing knee and hip torques): the fused
    tick answers with the exact active set on the rows its kernel built, equal to the
    general path's answer."""
    robot = humanoid()
    tau_max = tight_torque_limits(robot)
    fast = build("plain", robot, 0, tau_max=tau_max)
    ref = build("plain", robot, 0, tau_max=tau_max, compiled=False)
    rng = np.random.default_rng(3)
    bound = 0
    for _ in range(5):
        q, v = near_q0(robot, rng, dq=0.01, dv=0.05)
        tau_r = ref.compute(q, v)
        tau_f = fast.compute(q, v)
        assert ref.last.active, "the torque limits should bind"
        bound += 1
        assert fast._lazy and fast.last.path == ref.last.path == "exact active set"
        assert_same_tick(fast, ref, tau_f, tau_r, tol=1e-8)
        assert np.all(np.abs(tau_f[robot.actuated]) <= tau_max * (1 + 1e-6))
    assert bound == 5


def test_contact_release_and_touch_down_ramps_match_the_general_path():
    """A release over 20 ticks (its scale: the force the sole carries, which the fused
    kernel reports), then a touch-down over 10: the same forces on every tick."""
    robot = humanoid()
    fast, ref = build("plain", robot, 1), build("plain", robot, 1, compiled=False)
    q, v = robot.q0, np.zeros(robot.nv)
    bound = 0
    for tick in range(45):
        if tick == 2:
            for c in (fast, ref):
                c.contacts[1].deactivate(ramp_ticks=20)
        if tick == 30:
            for c in (fast, ref):
                c.contacts[1].activate(ramp_ticks=10)
        tau_r = ref.compute(q, v)
        tau_f = fast.compute(q, v)
        binds = bool(ref.last.active)  # (the ramping normal-force bound binds on some)
        assert fast._lazy  # (a binding tick: the exact active set on the kernel's rows)
        same = fast.last.path == ref.last.path
        assert_same_tick(fast, ref, tau_f, tau_r, tol=1e-8 if same else 1e-3)
        bound += binds
        if tick == 25:  # released: no force on the right sole
            assert not fast.contacts[1].active
            assert np.abs(fast.last.forces["right_sole"]).max() == 0.0
    assert bound >= 1  # (the ramp's bound binds on some of them)


def test_wrenches_take_the_general_path_for_that_tick():
    robot = humanoid()
    fast, ref = build("plain", robot, 2), build("plain", robot, 2, compiled=False)
    q, v = near_q0(robot, np.random.default_rng(2), dq=0.02, dv=0.05)
    load = {"right_hand": np.array([5.0, -3.0, 2.0, 0.1, 0.0, -0.2])}
    tau_f, tau_r = fast.compute(q, v, load), ref.compute(q, v, load)
    assert not fast._lazy
    assert_same_tick(fast, ref, tau_f, tau_r)
    fast.compute(q, v)
    assert fast._lazy  # the next tick without loads is fused again


@pytest.mark.parametrize("what", ["contact forces task", "velocity limits", "task subclass"])
def test_stacks_without_a_fused_form_run_on_the_general_path(what):
    robot = humanoid()
    contacts = [wbqp.SurfaceContact(f, 0.11, 0.06) for f in SOLES]

    class Hand(wbqp.CartesianImpedance):
        pass

    tasks: list = [wbqp.CenterOfMass(K=100.0, B=20.0)]
    constraints: list = [wbqp.TorqueLimits(robot)]
    if what == "contact forces task":
        tasks.append(wbqp.ContactForces(contacts))
    elif what == "velocity limits":
        constraints.append(wbqp.JointVelocityLimits(robot))
    else:
        tasks.append(Hand("right_hand", K=10.0, B=5.0))
    c = wbqp.CascadeQP(robot, wbqp.Stack(tasks), constraints, contacts=contacts)
    assert c._wb is None
    tau = c.compute(robot.q0, np.zeros(robot.nv))
    assert np.all(np.isfinite(tau)) and not c._lazy


# ------------------------------------------------------------------- the basis kernel


def svd_cascade(B, c, breaks, rtol, deps=0.0, dlam=0.0, first_damped=1):
    """The lexicographic least-squares cascade by SVD on a null-space basis (numpy): each
    level's minimum-norm step in the space the levels above leave."""
    n = B.shape[1]
    x, Z = np.zeros(n), np.eye(n)
    ranks, freedoms = [], []
    for k in range(len(breaks) - 1):
        Bk, ck = B[breaks[k] : breaks[k + 1]], c[breaks[k] : breaks[k + 1]]
        freedoms.append(Z.shape[1])
        if Z.shape[1] == 0 or Bk.shape[0] == 0:
            ranks.append(0)
            continue
        U, s, Vt = np.linalg.svd(Bk @ Z)
        ref = np.linalg.norm(Bk)
        scale = max(s[0], ref)
        r = int(np.sum(s > rtol * scale))
        ranks.append(r)
        gain = 1.0 / s[:r]
        if deps > 0 and k >= first_damped:
            small = s[:r] < deps * scale
            qq = s[:r] / (deps * scale)
            damped = s[:r] / (s[:r] ** 2 + (dlam * scale) ** 2 * (1 - qq**2))
            gain = np.where(small, damped, gain)
        x = x + Z @ (Vt[:r].T @ (gain * (U[:, :r].T @ (ck - Bk @ x))))
        Z = Z @ Vt[r:].T
    return x, ranks, freedoms, Z.shape[1]


@st.composite
def cascades(draw):
    seed = draw(SEEDS)
    rng = np.random.default_rng(seed)
    n = draw(st.integers(2, 40))
    nlev = draw(st.integers(1, 5))
    blocks = []
    for _ in range(nlev):
        m = draw(st.integers(1, 30))
        kind = draw(st.sampled_from(["full", "deficient", "nearly", "scaled"]))
        A = rng.standard_normal((m, n))
        if kind == "deficient":  # rank below min(m, n)
            r = draw(st.integers(0, max(0, min(m, n) - 1)))
            A = rng.standard_normal((m, r)) @ rng.standard_normal((r, n))
        elif kind == "nearly":  # one direction 1e-12 of the others (below the cut-off)
            U, s, Vt = np.linalg.svd(A, full_matrices=False)
            s[-1] = 1e-12 * s[0]
            A = (U * s) @ Vt
        elif kind == "scaled":  # rows of very different sizes
            A = A * np.geomspace(1e-3, 1e3, m)[:, None]
        blocks.append(A)
    B = np.vstack(blocks)
    c = rng.standard_normal(B.shape[0])
    breaks = np.concatenate([[0], np.cumsum([b.shape[0] for b in blocks])]).astype(np.int64)
    damped = draw(st.booleans())
    return B, c, breaks, damped


@settings(max_examples=300, deadline=None)
@given(case=cascades())
def test_basis_kernel_equals_an_svd_cascade(case):
    """QR steps where a level is certified well conditioned, the SVD elsewhere: the same
    ranks, freedoms and answer as the SVD cascade at every level."""
    B, c, breaks, damped = case
    nlev = len(breaks) - 1
    x = np.zeros(B.shape[1])
    rank = np.zeros(nlev, dtype=np.int64)
    freedom = np.zeros(nlev, dtype=np.int64)
    deps, dlam = (0.1, 0.05) if damped else (0.0, 0.0)
    free = lexicographic_ls_basis(B, c, breaks, 1e-9, x, rank, freedom, deps, dlam, 1)
    x_ref, r_ref, f_ref, free_ref = svd_cascade(B, c, breaks, 1e-9, deps, dlam)
    assert list(rank) == r_ref and list(freedom) == f_ref and free == free_ref
    assert np.abs(x - x_ref).max() <= 1e-8 * (1.0 + np.abs(x_ref).max())


def test_velocity_limits_of_a_floating_base_cover_its_joints():
    """On a floating base the default velocity limits are the joints' (the base has none):
    one row per actuated coordinate, ``|v + dt qdd| <= v_max`` after the tick."""
    robot = humanoid()
    limits = wbqp.JointVelocityLimits(robot, dt=1e-3)
    assert len(limits.v_max) == len(robot.actuated)
    np.testing.assert_array_equal(limits.v_max, robot.velocity_limit[robot.actuated])
    contacts = [wbqp.SurfaceContact(f, 0.11, 0.06) for f in SOLES]
    stack = wbqp.Stack([wbqp.CenterOfMass(K=100.0, B=20.0)], [wbqp.JointImpedance(K=1.0, B=2.0)])
    c = wbqp.CascadeQP(robot, stack, [limits], contacts=contacts)
    v = np.zeros(robot.nv)
    j = int(robot.actuated[3])
    v[j] = robot.velocity_limit[j] * 0.9999  # one joint at its limit: it must not speed up
    c.compute(robot.q0, v)
    labels = c._build.inequalities(c.constraints, c.tau_ext)[3]
    rows = [lab for lab in labels if lab.startswith("JointVelocityLimits")]
    assert len(rows) == len(robot.actuated)
    assert not any("root_joint" in lab for lab in rows)
    v_next = v + 1e-3 * c.last.qdd
    assert np.all(np.abs(v_next[robot.actuated]) <= limits.v_max * (1 + 1e-6))


# ------------------------------------------------ review findings (each failed before its fix)


def test_a_load_does_not_outlive_its_tick_on_a_binding_tick():
    """A tick with a measured load runs the general path; the next tick without one, on
    which a row binds, must not see the old load in its torque rows."""
    robot = humanoid()
    fast, ref = build("plain", robot, 0), build("plain", robot, 0, compiled=False)
    w = {"right_hand": np.array([0.0, 0.0, -40.0, 0.0, 0.0, 0.0])}
    q1, v1 = near_q0(robot, np.random.default_rng(0), 0.03, 0.05)
    q2, v2 = near_q0(robot, np.random.default_rng(1), 0.03, 0.05)
    fast.compute(q1, v1, w)
    ref.compute(q1, v1, w)
    tau_f, tau_r = fast.compute(q2, v2), ref.compute(q2, v2)
    assert ref.last.active  # (a binding tick: the QPs use tau_ext)
    assert np.abs(fast.tau_ext).max() == 0.0
    assert np.abs(tau_f - tau_r).max() <= 1e-3 * (1.0 + np.abs(tau_r).max())


def test_a_failed_tick_keeps_the_last_normal_forces_for_the_ramps():
    """A tick that raises leaves the contacts' last normal forces (a release ramp's scale)
    at the last good tick's, as on the general path."""
    robot = humanoid()
    fast, ref = build("plain", robot, 0), build("plain", robot, 0, compiled=False)
    q, v = near_q0(robot, np.random.default_rng(11), 0.01, 0.0)
    fast.compute(q, v)
    ref.compute(q, v)
    q2, v2 = near_q0(robot, np.random.default_rng(12), 0.02, 0.5)
    for c in (fast, ref):
        c.contacts[0].f_min = c.contacts[1].f_min = 20000.0  # cannot be carried
        with pytest.raises(wbqp.WBQPError):
            c.compute(q2, v2)
        c.contacts[0].f_min = c.contacts[1].f_min = 0.0
        c.contacts[0].deactivate(3)
    np.testing.assert_allclose(fast._build.normal, ref._build.normal, rtol=1e-9)
    tau_f, tau_r = fast.compute(q, v), ref.compute(q, v)
    assert fast.contacts[0].normal_upper() == pytest.approx(ref.contacts[0].normal_upper())
    assert np.abs(tau_f - tau_r).max() <= 1e-3 * (1.0 + np.abs(tau_r).max())


def test_closed_form_refuses_a_floating_base():
    """The closed-form laws assume every coordinate is actuated: on a floating base their
    torque pushes on the base's six unactuated coordinates (611 N on the humanoid's, found by
    a review), so ClosedForm refuses it and names the way (CascadeQP with contacts)."""
    robot = humanoid()
    for law in wbqp.LAWS:
        for levels in (2, 3):
            tasks = [
                [wbqp.CartesianImpedance("right_hand", K=100.0, B=20.0, axes="position")],
                [wbqp.CartesianImpedance("left_hand", K=100.0, B=20.0, axes="position")],
                [wbqp.JointImpedance(K=10.0, B=2.0)],
            ][:levels]
            with pytest.raises(wbqp.InvalidStackError, match="floating base"):
                wbqp.ClosedForm(robot, wbqp.Stack(*tasks), law=law)


def test_an_overflowing_contact_row_is_an_error_not_a_nan_torque():
    robot = humanoid()
    c = build("plain", robot, 0)
    c.contacts[0].kd = 1e308
    q, _ = near_q0(robot, np.random.default_rng(11), 0.01, 0.0)
    v = np.zeros(robot.nv)
    v[0] = 2.0  # the feet sliding at 2 m/s: kd J v overflows
    with pytest.raises(wbqp.SolverError):
        c.compute(q, v)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda r: wbqp.TorqueLimits(r), "tau_max"),
        (lambda r: wbqp.TorqueLimits(r), "tau_min"),
        (lambda r: wbqp.JointPositionLimits(r), "q_max"),
        (lambda r: wbqp.JointVelocityLimits(r), "v_max"),
        (lambda r: wbqp.JointAccelerationLimits(r, 10.0), "a_max"),
    ],
)
def test_constraint_limits_are_fixed_at_construction(make, field):
    """The fused kernels pack the limits once: a limit changed later (in place or by
    assignment) would be seen by the numpy path only, so neither is possible."""
    constraint = make(humanoid())
    with pytest.raises(ValueError, match="read-only"):
        getattr(constraint, field)[0] = 1.0
    with pytest.raises(AttributeError):
        setattr(constraint, field, getattr(constraint, field) * 0.5)


def test_a_constraint_does_not_freeze_the_callers_array():
    """A constraint keeps a read-only copy of the limits it is given: the caller's array
    stays writable, and writing it later changes neither the constraint nor its rows."""
    robot = humanoid()
    tau_max = np.full(len(robot.actuated), 50.0)
    tau_min = -tau_max
    limits = wbqp.TorqueLimits(robot, tau_max=tau_max, tau_min=tau_min)
    assert tau_max.flags.writeable and tau_min.flags.writeable
    tau_max[0] = 10.0  # still the caller's to change
    tau_min[1] = -5.0
    assert limits.tau_max[0] == 50.0 and limits.tau_min[1] == -50.0
    assert not limits.tau_max.flags.writeable and not limits.tau_min.flags.writeable
    state = wbqp.model_state.ModelState(robot)
    state.update(robot.q0, np.zeros(robot.nv))
    rows = limits.inequalities(state, np.zeros(robot.nv))
    # the rows bound M qdd + eta - tau_ext on the actuated joints by the constraint's limits
    h = state.eta[robot.actuated]
    np.testing.assert_allclose(rows.ub, 50.0 - h, rtol=0, atol=1e-12 * (1 + np.abs(h).max()))
    np.testing.assert_allclose(rows.lb, -50.0 - h, rtol=0, atol=1e-12 * (1 + np.abs(h).max()))


# ------------------------------------------------------- the whole body's active set


def test_binding_ticks_are_certified_by_the_active_set_and_equal_the_qps():
    """Along a closed loop whose soles' rows bind (the scenario's centre of mass moved 3 cm
    sideways over 100 ticks), the exact active set, warm-started from the last tick's
    answer, solves the binding ticks; a twin controller with ``active_set=False`` (the QP
    cascade), fed the same states, gives the same torques."""
    runs = [wbqp.scenarios.humanoid(duration=0.5, reach=False, push=False) for _ in range(2)]
    fast, ref = runs[0].controller, runs[1].controller
    for controller in (fast, ref):
        controller.regularization = None  # the exact optimum, which the QPs also find
    ref.active_set = False
    shift = np.array([0.0, 0.03, 0.0])

    def move():
        for run in runs:
            com = run.tasks["com"]
            com.set_target(com.target.translation + shift, ramp_ticks=100)

    runs[0].events.append((0.2, move))
    compute = fast.compute
    binding, certified = 0, 0

    def twin(q, v, *args, **kw):
        nonlocal binding, certified
        tau = compute(q, v, *args, **kw)
        tau_r = ref.compute(q, v, *args, **kw)
        last = fast.last
        if last.active:
            binding += 1
            if last.path == "exact active set":
                certified += 1
                assert last.uncertified == []
            assert last.max_violation <= 1e-9
            assert np.abs(tau - tau_r).max() <= 1e-7 * (1.0 + np.abs(tau_r).max())
        return tau

    fast.compute = twin  # type: ignore[method-assign]
    runs[0].run()
    assert binding >= 20
    assert certified >= 0.9 * binding


def test_active_set_answers_are_lexicographically_optimal():
    """An independent check of the certificates: at each binding tick's answer (the whole
    body's warm-started active set, or the exact hierarchical active set), over the tick's
    raw rows (``c.problem()``: the contact level, then the stack), every hard row holds to
    1e-9, each level's value lies in the oracle's bracket of its optimum given the levels
    above (equal to it where the bracket is tight), the first level's equals the sequential
    oracle's, and every level's KKT conditions hold with multipliers of the right signs
    (``tests/oracle_check.py``; ``tests/oracle.py``, quadprog and bounded least
    squares, no wbqp code).  30 seeded states under torque limits that bind at q0."""
    from oracle_check import Tally, check

    robot = humanoid()
    tau_max = tight_torque_limits(robot)
    c = build("plain", robot, 0, tau_max=tau_max)
    rng = np.random.default_rng(3)
    tally = Tally("humanoid, plain stack, tight torque limits")
    free = 0
    for _ in range(30):
        q, v = near_q0(robot, rng, dq=0.01, dv=0.05)
        tau = c.compute(q, v)
        if not c.last.active:
            free += 1
            continue
        assert c.last.path == "exact active set"
        assert c.last.uncertified == []
        check(c, tally, tau)
    print(f"\n{tally.line()}; {free} free")
    assert tally.compared >= 20, tally.line()  # (26 of 30 when written)
    assert tally.paths.get("exact active set", 0) >= 20, tally.paths
    assert tally.conclusive >= 0.8 * (tally.conclusive + tally.inconclusive), tally.line()


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: wbqp.SurfaceContact("left_sole", 0.11, 0.06), "mu"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.11, 0.06), "half_length"),
        (lambda: wbqp.SurfaceContact("left_sole", 0.11, 0.06), "half_width"),
        (lambda: wbqp.PointContact("left_sole"), "normal"),
    ],
)
def test_contact_geometry_is_fixed_at_construction(make, field):
    """A contact's force rows are built from its friction and geometry once (both paths):
    changing them later would silently do nothing, so it is refused."""
    contact = make()
    with pytest.raises(AttributeError):
        setattr(contact, field, 0.5)
    if field == "normal":
        with pytest.raises(ValueError, match="read-only"):
            contact.normal[0] = 1.0
    contact.kd = 3.0  # (these change between ticks, on both paths)
    contact.f_min = 1.0
    assert contact.kd == 3.0 and contact.f_min == 1.0


def test_a_lightly_weighted_level_is_certified_on_its_own_scale():
    """(Review finding.)  A level's optimum does not depend on its weight's size, so the
    certificate must not either: with the posture weighted 1e-9 and a row whose limit lies
    5e-4 beyond the unconstrained answer, the exact active set, warm-started from an answer
    that held the row, drops it, and the answer equals the QP cascade's.  (A working set
    certified while holding the row was 1.5 % off in torque.)"""
    robot = humanoid()
    tau_max = tight_torque_limits(robot)
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v = near_q0(robot, rng, dq=0.01, dv=0.05)
    W = 1e-9 * np.eye(len(robot.actuated))
    probe = build("plain", robot, 0, tau_max=tau_max, posture_W=W)
    probe.compute(q, v)
    C, lb, ub, labels = probe._build.inequalities(probe.constraints, probe.tau_ext)
    j = labels.index("TorqueLimits[left_shoulder_roll]")
    k = j  # (the torque rows come first, one per actuated joint)
    Cx0 = C[j] @ probe._wb.x
    offset = -0.5 * (lb[j] + ub[j])  # the row's bounds are +-tau_max - offset
    tau_max[k] = (abs(Cx0 + offset) + 5e-4 * (1 + abs(Cx0))) / (1 - 5e-4)
    side = 1 if Cx0 > -offset else -1
    fast = build("plain", robot, 0, tau_max=tau_max, posture_W=W)
    ref = build("plain", robot, 0, tau_max=tau_max, posture_W=W, active_set=False)
    fast.compute(q, v)
    x_held = fast.last.x.copy()
    x_held[: robot.nv] += side * 1e-3 * C[j, : robot.nv] / np.linalg.norm(C[j])
    fast._exact._start = x_held  # (a start beyond the row: the answer must not depend on it)
    tau_f, tau_r = fast.compute(q, v), ref.compute(q, v)
    assert fast.last.path == "exact active set"
    assert all(r.certified for r in ref.last.levels)
    assert np.abs(tau_f - tau_r).max() <= 1e-7 * (1.0 + np.abs(tau_r).max())


FUZZ_COMPARED: list[int] = []


@pytest.mark.parametrize("seed", range(30))
def test_whole_body_fuzz_fused_and_numpy_agree_and_keep_the_physics(seed):
    """Random stacks (one of the variants, torque limits from 30 % to 150 % of the standing
    torques), random states (up to 4 cm / 0.04 rad and 0.4 rad/s per coordinate) and random
    contact events: the fused path and the numpy path either both raise a ``WBQPError`` or
    both return torques that agree; a returned torque is finite, meets the torque limits,
    and with its forces satisfies the equation of motion (pinocchio's, independently) and
    each held contact's rows."""
    from test_wholebody import pin_dynamics

    robot = humanoid()
    rng = np.random.default_rng(seed)
    variant = ["plain", "three", "passive", "points", "kd", "released"][seed % 6]
    probe = build("plain", robot, seed, compiled=False)
    probe.compute(robot.q0, np.zeros(robot.nv))
    need = np.abs(probe.last.tau[robot.actuated])
    tau_max = np.maximum(rng.uniform(0.3, 1.5) * need, 5.0)
    # (DAQP: on such hard binding ticks ProxQP's proximal steps can take seconds)
    pair = [
        build(variant, robot, seed, tau_max=tau_max, compiled=flag, solver="daqp")
        for flag in (True, False)
    ]
    compared = 0
    for tick in range(3):
        q, v = near_q0(robot, rng, dq=rng.uniform(0.0, 0.04), dv=rng.uniform(0.0, 0.4))
        if tick == 1 and rng.random() < 0.5:
            for c in pair:
                c.contacts[0].deactivate(ramp_ticks=2)
        outcomes = []
        for c in pair:
            try:
                outcomes.append(c.compute(q, v))
            except wbqp.WBQPError as exc:
                outcomes.append(exc)
        a, b = outcomes
        assert isinstance(a, Exception) == isinstance(b, Exception), (a, b)
        if isinstance(a, Exception):
            assert type(a) is type(b)
            continue
        assert np.all(np.isfinite(a))
        if not (pair[0].last.uncertified or pair[1].last.uncertified):
            # (two certified answers are the lexicographic optimum: they agree; where the
            # QPs stop without a certificate, answers from rows equal to 1e-13 differ by up
            # to a few percent, which last.uncertified reports)
            assert np.abs(a - b).max() <= 1e-6 * (1.0 + np.abs(b).max())
            compared += 1
            FUZZ_COMPARED.append(seed)
        c = pair[0]
        held = [ct for ct in c.contacts if ct.active]
        # pinocchio's equation of motion and contact accelerations (point contacts: the
        # linear rows), at the returned torque, forces and qdd
        M, h, frames = pin_dynamics(robot, q, v, [ct.frame for ct in held])
        if c.constraints:  # (the contract: each row within 1e-6 of 1 + |its bound on qdd|)
            h_a = np.abs(h[robot.actuated])
            assert np.all(np.abs(a[robot.actuated]) <= tau_max + 1e-6 * (1 + tau_max + h_a))
        last = c.last
        rhs = a.copy()
        for ct in held:
            _, J, dJv = frames[ct.frame]
            d = ct.dim
            rhs += J[:d].T @ last.forces[ct.name]
            acc = J[:d] @ last.qdd + dJv[:d] + ct.kd * (J[:d] @ v)
            assert np.abs(acc).max() <= 1e-6 * (1.0 + np.abs(dJv).max() + np.abs(v).max())
        assert np.abs(M @ last.qdd + h - rhs).max() <= 1e-6 * (1.0 + np.abs(h).max())


def test_the_fuzz_compared_certified_answers():
    """(After the fuzz above: enough of its ticks had two certified answers to compare.)"""
    if not FUZZ_COMPARED:  # (run alone: run the fuzz first)
        for seed in range(30):
            test_whole_body_fuzz_fused_and_numpy_agree_and_keep_the_physics(seed)
    assert len(FUZZ_COMPARED) >= 10  # (15 of the 90 ticks when written)


@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize(
    "variant, kw",
    [
        ("plain", {}),
        ("passive", {}),
        ("kd", {}),
        ("released", {}),
        ("three", {}),
        ("damping", {}),
        ("plain", {"regularization": 0.05}),
    ],
)
def test_a_binding_whole_body_tick_on_the_kernels_rows_equals_the_general_path(variant, kw, seed):
    """Under tight torque limits a row binds on every tick: the fused tick builds the hard
    rows over ``x = (qdd, f)`` in its kernel and runs the exact active set on them; the
    general path builds them from the constraints' and contacts' ``inequalities()`` and
    ``rows()``.  Same torque, forces, levels and active rows (by name)."""
    robot = humanoid()
    fast = build(variant, robot, seed, tau_max=20.0, **kw)
    ref = build(variant, robot, seed, tau_max=20.0, compiled=False, **kw)
    rng = np.random.default_rng(seed)
    compared = 0
    for _ in range(6):
        q, v = near_q0(robot, rng, dq=0.05, dv=0.3)
        tau_r = ref.compute(q, v)
        tau_f = fast.compute(q, v)
        if ref.last.active and ref.last.path == fast.last.path:
            assert fast._lazy and fast._rows is None  # (the kernel's rows, no Python rows)
            assert_same_tick(fast, ref, tau_f, tau_r, tol=1e-8)
            problem = fast.problem()  # (the tick's problem as the general path poses it)
            assert problem.C.shape[0] == fast._wb.hard_count
            compared += 1
    assert compared >= 4


@pytest.mark.parametrize("reg", [None, 0.05])
@pytest.mark.parametrize("variant", ["released", "three", "plain"])
def test_ticks_at_joint_limits_agree_with_the_general_path_or_raise_on_both(variant, reg):
    """Four joints within 1e-5..1e-2 of a position limit, moving towards it (some of these
    states leave the contact level no motion): the fused tick and the general path give the
    same tick, or both raise ``InfeasibleError``.  (A review found 3 of 864 such ticks where
    a warm start's answer had left a row and its nearest point broke the contact level on
    one path only: the warm start is now retried from the unconstrained answer.)"""
    robot = humanoid()
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    act = robot.actuated
    iq_of = {robot.model.idx_vs[j]: robot.model.idx_qs[j] for j in range(1, robot.model.njoints)}
    kw = {} if reg is None else {"regularization": reg}
    fast, ref = build(variant, robot, 16, **kw), build(variant, robot, 16, compiled=False, **kw)
    rng = np.random.default_rng(16)
    same = raised = 0
    for _ in range(40):
        q, v = robot.q0.copy(), np.zeros(robot.nv)
        for k in rng.choice(len(act), size=4, replace=False):
            d = act[k]
            side = rng.choice([-1, 1])
            gap = 10 ** rng.uniform(-5, -2)
            q[iq_of[d]] = hi[iq_of[d]] - gap if side > 0 else lo[iq_of[d]] + gap
            v[d] = side * rng.uniform(0, 0.5)
        out = []
        for c in (fast, ref):
            try:
                out.append(c.compute(q, v))
            except wbqp.InfeasibleError:
                out.append(None)
        if out[0] is None or out[1] is None:
            assert out[0] is None and out[1] is None
            raised += 1
            continue
        assert_same_tick(fast, ref, out[0], out[1], tol=1e-8)
        same += 1
    assert same >= 30 and same + raised == 40


def test_a_warm_start_that_left_a_row_is_retried_from_the_unconstrained_answer():
    """The binding tick kept in ``tests/data`` (a humanoid near four joint limits): from the
    last tick's answer the exact active set's levels ended outside a row, and the nearest
    point of the rows that replaced them was off the contact level by 1.9e-4 (the tick
    then raised ``InfeasibleError``).  The controller's solve retries from the
    unconstrained answer: the contact level holds."""
    from pathlib import Path

    d = np.load(Path(__file__).parent / "data" / "humanoid_warm_start_outside_a_row.npz")
    B, c, breaks, C, lb, ub = (d[k] for k in ("B", "c", "breaks", "C", "lb", "ub"))
    robot = humanoid()
    ctrl = build("released", robot, 0, regularization=float(d["regularization"]))
    ctrl.contacts[-1].activate()  # (the kept tick's layout: the soles and the hand in contact)
    exact = ctrl._exact
    assert B.shape[1] == ctrl._build.nx
    exact._start, exact._layout = d["x_start"].copy(), ctrl._build.layout()  # (a warm start)
    x, _ = exact.solve(B, c, breaks, C, lb, ub, d["x_u"], [f"row {i}" for i in range(len(lb))])
    contact = B[breaks[0] : breaks[1]] @ x - c[breaks[0] : breaks[1]]
    assert np.abs(contact).max() <= 1e-9 * (1.0 + np.abs(c).max())
