"""The fused compiled tick (wbqp._tick) against the reference numpy path and pinocchio.

The fused kernel re-implements the tasks' rows, the weights, the constraint check and
Eq. 15; here each piece is held to its reference: the tasks' ``rows`` (numpy), the
constraints' ``inequalities``, ``wbqp.laws`` and ``pin.log3`` / ``pin.getFrameJacobian``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import paper_stack, random_robot, random_spd, random_state
from hypothesis import given
from hypothesis import strategies as st

import wbqp
from wbqp import _kernels, laws

# random states are often outside the joint limits: the warning is expected there
pytestmark = pytest.mark.filterwarnings("ignore::wbqp.errors.WBQPWarning")


def rel_err(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / (1.0 + np.abs(b).max()))


def random_stack(robot: wbqp.Robot, rng: np.random.Generator, frames: list[str]) -> wbqp.Stack:
    """Two or three levels of random Cartesian tasks (any axes, inertia, weight) and a posture."""

    def cart(frame: str) -> wbqp.CartesianImpedance:
        axes = rng.choice(["pose", "position", "orientation"])
        m = 6 if axes == "pose" else 3
        inertia = "passive" if rng.uniform() < 0.5 else random_spd(rng, m, 5.0)
        W = [None, "passive", random_spd(rng, m, 20.0)][rng.integers(3)]
        K = random_spd(rng, m, 10.0) * rng.uniform(1, 50)
        B = rng.uniform(0.1, 20.0, m)
        return wbqp.CartesianImpedance(frame, K, B, axes=axes, inertia=inertia, W=W)

    levels: list = [cart(frames[0])]
    if len(frames) > 1:
        second = [cart(frames[1])]
        if rng.uniform() < 0.3:
            second.append(cart(frames[0]))  # two tasks in one level, one frame shared
        levels.append(second)
    if rng.uniform() < 0.8:
        nv = robot.nv
        inertia = [None, "passive", random_spd(rng, nv, 5.0)][rng.integers(3)]
        W = None if rng.uniform() < 0.6 else random_spd(rng, nv, 10.0)
        levels.append(
            wbqp.JointImpedance(K=rng.uniform(0, 5.0), B=rng.uniform(0, 3.0), inertia=inertia, W=W)
        )
    return wbqp.Stack(*levels)


def twin(robot, make_stack, constraints=(), **kw):
    """The same stack (fresh task objects) under the fused and the general path."""
    fused = wbqp.CascadeQP(robot, make_stack(), constraints, **kw)
    general = wbqp.CascadeQP(robot, make_stack(), constraints, compiled=False, **kw)
    assert fused._fused is not None and general._fused is None
    return fused, general


@given(seed=st.integers(0, 2**31), n=st.integers(3, 14))
def test_fused_rows_equal_the_tasks_rows(seed, n):
    """J and a of every task, and the weighted rows' Gram matrices F^T F = W, on random trees."""
    rng = np.random.default_rng(seed)
    robot = random_robot(seed, n_joints=n, n_branches=2, frames=2)
    frames = [f for f in ("tip0", "tip1") if f in robot.frames]
    stack = random_stack(robot, rng, frames)
    c = wbqp.CascadeQP(robot, stack)
    q, v = random_state(robot, rng)
    wrenches = {frames[0]: rng.standard_normal(6)} if rng.uniform() < 0.5 else None
    c.compute(*random_state(robot, rng))  # latch targets elsewhere
    c.compute(q, v, wrenches)
    f = c._fused
    w6 = {} if wrenches is None else {k: np.asarray(w) for k, w in wrenches.items()}
    rows = c.level_rows(w6)  # the reference: the tasks' numpy rows at the same state
    J = np.vstack([r.J for r in rows])
    a = np.concatenate([r.a for r in rows])
    assert rel_err(f.J, J) < 1e-10
    assert rel_err(f.a, a) < 1e-9
    for k, r in enumerate(rows):
        r0, r1 = f.breaks[k], f.breaks[k + 1]
        Bk, ck = f.Bw[r0:r1], f.cw[r0:r1]
        # round-off scales with the weight's size (a passive W near a singularity is huge)
        scale = np.linalg.norm(r.J, 2) * np.linalg.norm(r.W, 2)
        assert np.abs(Bk.T @ Bk - r.J.T @ r.W @ r.J).max() <= 1e-11 * scale * (
            1 + np.linalg.norm(r.J, 2)
        )
        assert np.abs(Bk.T @ ck - r.J.T @ r.W @ r.a).max() <= 1e-9 * scale * (
            1 + np.linalg.norm(r.a)
        )


@given(seed=st.integers(0, 2**31), n=st.integers(3, 14))
def test_fused_cascade_equals_the_general_path_on_random_robots(seed, n):
    rng = np.random.default_rng(seed)
    robot = random_robot(seed, n_joints=n, n_branches=2, frames=2)
    frames = [f for f in ("tip0", "tip1") if f in robot.frames]
    spec_seed = int(rng.integers(2**31))

    def make():
        return random_stack(robot, np.random.default_rng(spec_seed), frames)

    fused, general = twin(robot, make)
    for _ in range(3):
        q, v = random_state(robot, rng)
        assert rel_err(fused.compute(q, v), general.compute(q, v)) < 1e-6
    f = fused._fused
    for k, (a_rep, b_rep) in enumerate(zip(fused.last.levels, general.last.levels, strict=True)):
        assert (a_rep.rank, a_rep.freedom) == (b_rep.rank, b_rep.freedom)
        if k < len(f.breaks) - 1 and np.any(
            np.abs(f.J[f.breaks[k] : f.breaks[k + 1]]).max(axis=1) == 0
        ):
            continue  # a task that cannot move (zero Jacobian, "passive" W infinite): no scale
        # residuals agree to round-off of the level's own scale
        c_k = f.cw[f.breaks[k] : f.breaks[k + 1]] if k < len(f.breaks) - 1 else f.qdd
        scale = 1.0 + b_rep.residual + np.linalg.norm(c_k)
        assert abs(a_rep.residual - b_rep.residual) <= 1e-6 * scale


def tight_limits(arm, margin):
    g = np.abs(pin.computeGeneralizedGravity(arm.model, arm.model.createData(), arm.q0))
    return [
        wbqp.TorqueLimits(arm, tau_max=g + margin),
        wbqp.JointPositionLimits(arm, dt=1e-3, max_deceleration=50.0),
        wbqp.JointVelocityLimits(arm, dt=1e-3),
    ]


@given(seed=st.integers(0, 2**31), margin=st.sampled_from([2.0, 8.0, 40.0]))
def test_fused_cascade_equals_the_general_path_with_active_limits(arm, seed, margin):
    """Through the QP path too: the fused tick hands its rows to the same constrained cascade."""
    rng = np.random.default_rng(seed)
    fused, general = twin(arm, paper_stack, tight_limits(arm, margin), solver="daqp")
    for _ in range(3):
        q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
        v = rng.standard_normal(arm.nv)
        out = []
        for c in (fused, general):
            try:
                out.append(c.compute(q, v))
            except wbqp.WBQPError as exc:  # a state the limits cannot serve: the same error
                out.append(type(exc))
        if isinstance(out[0], type) and isinstance(out[1], type):
            assert out[0] is out[1]
            continue
        if isinstance(out[0], type) or isinstance(out[1], type):
            # a state at the edge: one path ends 1e-6 outside a bound (and raises), the other
            # just inside; the one that returned must itself be marginal (issue 6)
            ok = general if isinstance(out[0], type) else fused
            assert ok.last.max_violation > 1e-8
            continue
        ta, tb = out
        # both within the constraints' tolerance, which lets the two paths' rounding trade a
        # 1e-7 bend of a bound for a 1e-6 better lower level: torques agree to 1e-5
        assert rel_err(ta, tb) < 1e-5
        assert fused.last.max_violation <= 1e-6 and general.last.max_violation <= 1e-6
        # a row one path reports active is at (or within round-off of) its bound in the other
        C, lb, ub, labels = general._inequalities(general.tau_ext)
        for c, other in ((fused, general), (general, fused)):
            Cq = C @ other.last.qdd
            gap = np.minimum((ub - Cq) / (1 + np.abs(ub)), (Cq - lb) / (1 + np.abs(lb)))
            for row in c.last.active:
                assert gap[labels.index(row.rsplit(" ", 1)[0])] < 1e-5, row


@given(seed=st.integers(0, 2**31))
def test_constraint_check_matches_the_inequalities(arm, seed):
    """The kernel's smallest slack is the one of the constraints' own rows at the same qdd."""
    rng = np.random.default_rng(seed)
    c = wbqp.CascadeQP(arm, paper_stack(), tight_limits(arm, 400.0), active_set=False)
    q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
    c.compute(q, 0.5 * rng.standard_normal(arm.nv))
    C, lb, ub, _ = c._inequalities(c.tau_ext)
    Cq = C @ c._fused.qdd
    slack = np.minimum((ub - Cq) / (1 + np.abs(ub)), (Cq - lb) / (1 + np.abs(lb)))
    assert abs(c._fused.out[0] - slack.min()) <= 1e-12 * (1 + abs(slack.min()))
    assert int(c._fused.out[1]) == int(np.argmin(slack))


@given(
    seed=st.integers(0, 2**31),
    W2=st.sampled_from(["identity", "passive", "spd"]),
    W1=st.booleans(),
    loads=st.booleans(),
    posture=st.booleans(),
)
def test_fused_platt_equals_the_laws_module(arm, seed, W2, W1, loads, posture):
    """The compiled Eq. 15/18 against ``wbqp.laws.platt_dual_priority`` on the tasks' numpy rows."""
    rng = np.random.default_rng(seed)
    W2m = {"identity": None, "passive": "passive", "spd": random_spd(rng, 3, 30.0)}[W2]
    W1m = random_spd(rng, 6, 30.0) if W1 else None
    t1 = wbqp.CartesianImpedance("por1", K=45, B=25, W=W1m)
    t2 = wbqp.CartesianImpedance("por2", K=20, B=25, axes="position", W=W2m, target=[0.96, 1.0, 0])
    levels = [t1, t2] + ([wbqp.JointImpedance(K=1.0, B=2.0)] if posture else [])
    cf = wbqp.ClosedForm(arm, wbqp.Stack(*levels), "platt")
    assert cf._fused is not None
    q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
    v = rng.standard_normal(arm.nv)
    wrenches = {"por1": rng.standard_normal(6), "por2": rng.standard_normal(6)} if loads else None
    cf.compute(arm.q0, np.zeros(arm.nv))  # latch POR 1's target and the posture
    tau = cf.compute(q, v, wrenches)
    w6 = {} if wrenches is None else wrenches
    l1, l2, *rest = cf.level_rows(w6)
    st_ = cf.state
    tau_ext = sum((st_.frame(f).J_world.T @ w for f, w in w6.items()), np.zeros(arm.nv))
    u = laws.platt_dual_priority(
        st_.M, l1.J, l2.J, l1.a, l2.a, W=l2.W, beta=rest[0].a if rest else None, W1=W1m
    )
    assert rel_err(tau, u - tau_ext + st_.eta) < 1e-8


def random_rotation(rng, angle=None):
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    theta = rng.uniform(0, np.pi) if angle is None else angle
    return pin.exp3(theta * axis)


@given(
    seed=st.integers(0, 2**31),
    kind=st.sampled_from(["any", "small", "near_pi", "pi", "zero"]),
)
def test_log3_matches_pinocchio(seed, kind):
    rng = np.random.default_rng(seed)
    angle = {
        "any": None,
        "small": 10 ** rng.uniform(-9, -3),
        "near_pi": np.pi - 10 ** rng.uniform(-9, -2),
        "pi": np.pi,
        "zero": 0.0,
    }[kind]
    R = random_rotation(rng, angle)
    out = np.zeros(3)
    _kernels.log3(R, out)
    ref = pin.log3(R)
    if kind in ("pi", "near_pi") and np.pi - np.linalg.norm(ref) < 1e-6:
        # at pi, w and -w are the same rotation: compare the rotations
        assert np.abs(pin.exp3(out) - R).max() < 1e-7
        assert abs(np.linalg.norm(out) - np.linalg.norm(ref)) < 1e-7
    else:
        assert np.abs(out - ref).max() < 1e-9 * (1 + np.linalg.norm(ref)) + 1e-12


@given(seed=st.integers(0, 2**31), n=st.integers(1, 12))
def test_frame_jacobians_from_the_joint_jacobians_equal_pinocchio(seed, n):
    rng = np.random.default_rng(seed)
    robot = random_robot(seed, n_joints=n, n_branches=2 if n > 2 else 1, frames=2)
    frames = [f for f in ("tip0", "tip1") if f in robot.frames]
    tasks = [wbqp.CartesianImpedance(f, K=1.0, B=1.0) for f in frames]
    c = wbqp.CascadeQP(robot, wbqp.Stack(*tasks))
    q, v = random_state(robot, rng)
    c.compute(q, v)
    for s, f in enumerate(frames):
        ref = pin.getFrameJacobian(
            robot.model, c.state.data, robot.frame_id(f), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).reshape(6, robot.nv)
        assert np.abs(c._fused.Jf[s] - ref).max() < 1e-12


def test_changed_targets_and_gains_reach_the_kernel(arm):
    """set_target and assigning K, B or W between ticks: the fused tick repacks them."""
    fused, general = twin(arm, paper_stack)
    q, v = arm.q0 + 0.05, np.full(arm.nv, 0.1)
    for c in (fused, general):
        c.compute(q, v)
    before = fused.compute(q, v)
    for c in (fused, general):
        t1, t2, posture = c.stack.tasks
        t2.set_target([0.9, 1.05, 0.02])
        t1.K = [60] * 3 + [12] * 3
        t1.B = 30.0
        t2.W = "passive"
        posture.K = 2.0
        posture.set_target(arm.q0 + 0.1)
    after = fused.compute(q, v)
    assert rel_err(after, general.compute(q, v)) < 1e-9
    assert rel_err(after, before) > 1e-3  # the change did reach the torque


def test_parameters_are_read_only_and_a_bad_assignment_changes_nothing(arm):
    t = wbqp.CartesianImpedance("por1", K=45, B=25)
    with pytest.raises(ValueError):
        t.K[0, 0] = 1.0  # in place: refused (would bypass validation and the kernel)
    with pytest.raises(wbqp.InvalidTaskError, match="negative"):
        t.K = -np.eye(6)
    assert np.allclose(t.K, 45 * np.eye(6))
    p = wbqp.JointImpedance(K=1.0)
    with pytest.raises(wbqp.InvalidTaskError, match="bound"):
        _ = p.K
    wbqp.CascadeQP(arm, wbqp.Stack(p))
    with pytest.raises(wbqp.InvalidTaskError):
        p.K = np.ones(3)  # wrong size
    assert np.allclose(p.K, np.eye(arm.nv))


def test_fused_path_validates_states_like_the_general_one(arm):
    c = wbqp.CascadeQP(arm, paper_stack())
    q = arm.q0.copy()
    q[3] = np.nan
    with pytest.raises(wbqp.InvalidStateError, match="indices \\[3\\]"):
        c.compute(q, np.zeros(arm.nv))
    with pytest.raises(wbqp.InvalidStateError, match="shape"):
        c.compute(arm.q0[:4], np.zeros(arm.nv))
    # lists and integer arrays are converted, as on the general path
    tau_list = c.compute(list(arm.q0), [0] * arm.nv)
    assert rel_err(tau_list, c.compute(arm.q0, np.zeros(arm.nv))) < 1e-12


def test_a_task_subclass_runs_on_the_general_path(arm):
    """A subclass may redefine its rows: the fused kernel, which knows only the shipped
    rows, must not run it."""

    class Softer(wbqp.CartesianImpedance):
        def rows(self, state, wrenches):
            r = super().rows(state, wrenches)
            r.a = 0.5 * r.a
            return r

    t1 = Softer("por1", K=45, B=25)
    c = wbqp.CascadeQP(arm, wbqp.Stack(t1))
    assert c._fused is None
    c.compute(arm.q0 + 0.1, np.ones(arm.nv))
    ref = wbqp.CascadeQP(arm, wbqp.Stack(wbqp.CartesianImpedance("por1", K=45, B=25)))
    ref.compute(arm.q0 + 0.1, np.ones(arm.nv))  # latch the same target
    q, v = arm.q0 + 0.2, np.ones(arm.nv)
    assert rel_err(c.compute(q, v), ref.compute(q, v)) > 1e-3


def reference_level_value(A, b, Z, x_base, C, lb, ub, widen):
    """``min ||A x - b||`` over ``x = x_base + Z z`` under ``lb <= C x <= ub``: SciPy's SLSQP
    from the feasible ``z = 0``, in the plain reduced space (no scaled coordinates, no vertex
    shortcut, no QP backend).  With ``widen``, bounds that ``x_base`` holds are moved out by
    1e-9 relative, the room the cascade gives its lower levels.

    Returns the value of the best feasible point found (SLSQP's or ``z = 0``'s)."""
    from scipy.optimize import minimize

    AZ, r0 = A @ Z, A @ x_base - b
    CZ, Cx = C @ Z, C @ x_base
    lo, hi = lb - Cx, ub - Cx
    if widen:
        room = 1e-9 * (1 + np.abs(Cx))
        lo, hi = np.minimum(lo, -room), np.maximum(hi, room)
    res = minimize(
        lambda z: 0.5 * np.sum((AZ @ z + r0) ** 2),
        np.zeros(Z.shape[1]),
        jac=lambda z: AZ.T @ (AZ @ z + r0),
        constraints=[
            {"type": "ineq", "fun": lambda z: hi - CZ @ z, "jac": lambda z: -CZ},
            {"type": "ineq", "fun": lambda z: CZ @ z - lo, "jac": lambda z: CZ},
        ],
        method="SLSQP",
        options={"ftol": 1e-15, "maxiter": 1000},
    )
    best = float(np.linalg.norm(r0))
    z = res.x
    if np.all(np.isfinite(z)) and np.all(CZ @ z <= hi + 1e-12) and np.all(CZ @ z >= lo - 1e-12):
        best = min(best, float(np.linalg.norm(AZ @ z + r0)))
    return best


@pytest.mark.parametrize("active_set", [True, False], ids=["active-set", "qp"])
@given(seed=st.integers(0, 2**31), margin=st.sampled_from([3.0, 8.0, 40.0]))
def test_constrained_levels_are_lexicographically_optimal(arm, active_set, seed, margin):
    """With limits active, no level's residual can be lowered without raising a level above:
    each level's value equals an independent reference QP's over the optimal set above it.

    (A regression test: the vertex shortcut once certified a point whose cone was closed by a
    row with no reach into the level's space, 1e-4 above the optimum at level 3.)"""
    rng = np.random.default_rng(seed)
    c = wbqp.CascadeQP(
        arm, paper_stack(), tight_limits(arm, margin), solver="daqp", active_set=active_set
    )
    q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
    v = 0.5 * rng.standard_normal(arm.nv)
    try:
        c.compute(q, v)
    except wbqp.WBQPError:
        return  # nothing to compare (the limits cannot be met here: issue 6's ground)
    if not c.last.active:
        return
    assert ("compiled active set" in c.last.levels[0].backend_status) <= active_set
    f = c._fused
    qdd = c.last.qdd
    C, lb, ub, _ = c._inequalities(c.tau_ext)
    nv = arm.nv
    Z, base = np.eye(nv), np.zeros(nv)
    for k in range(len(c.stack)):
        A, b = f.Bw[f.breaks[k] : f.breaks[k + 1]], f.cw[f.breaks[k] : f.breaks[k + 1]]
        # exact bounds (no widening): the reference's set is inside the cascade's, so the check
        # is one-sided and fails only when the cascade is genuinely worse
        best = reference_level_value(A, b, Z, base, C, lb, ub, widen=False)
        got = float(np.linalg.norm(A @ qdd - b))
        # relative to the level's scale (the backends' tolerances are relative)
        scale = 1.0 + best + np.linalg.norm(b) + np.linalg.norm(A @ qdd)
        assert got <= best + 1e-7 * scale, (k, got, best, scale)
        # the next level lives where this level's rows keep the cascade's values
        _, s, Vt = np.linalg.svd(A @ Z)
        r = int(np.sum(s > 1e-9 * max(s.max(initial=0.0), 1.0)))
        Z = Z @ Vt[r:].T
        base = qdd
        if Z.shape[1] == 0:
            break


def test_the_kernel_cache_check_looks_where_numba_writes(tmp_path, monkeypatch):
    from wbqp import _tick

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not _tick.kernels_cached()  # an empty cache: the CLI prints its notice
    (tmp_path / "wbqp").mkdir()
    (tmp_path / "wbqp" / "_kernels.tick_cascade-700.py311.nbi").write_bytes(b"")
    assert not _tick.kernels_cached()  # the whole body's kernel is not there yet
    (tmp_path / "wbqp" / "_kernels.tick_wholebody-1400.py311.nbi").write_bytes(b"")
    assert _tick.kernels_cached()
