"""The cascade against the closed-form laws, hard constraints, reports and failures."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import SOLVERS, paper_stack, random_robot, random_se3, random_spd, random_state
from hypothesis import given
from hypothesis import strategies as st

import wbqp
from wbqp import laws
from wbqp.cascade.tolerances import WIDEN

REL = 1e-6


def rel_err(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12)


def arm_state(arm, seed, spread=0.3, speed=1.0):
    rng = np.random.default_rng(seed)
    return arm.q0 + rng.uniform(-spread, spread, arm.nv), rng.uniform(-speed, speed, arm.nv), rng


def wide_limits(robot, dt=1e-3, scale=1.0):
    """Limits of every kind, wide enough to stay inactive (the tests check that they are)."""
    return [
        wbqp.TorqueLimits(robot, tau_max=1e4 * scale),
        wbqp.JointVelocityLimits(robot, dt=dt, v_max=50.0 * scale),
        wbqp.JointPositionLimits(robot, dt=dt, max_deceleration=1e4 * scale),
        wbqp.JointAccelerationLimits(robot, a_max=1e5 * scale),
    ]


@pytest.mark.parametrize("solver", SOLVERS)
@given(
    seed=st.integers(0, 2**31),
    W2=st.sampled_from([None, "passive", "spd"]),
    desired_inertia=st.booleans(),
    loads=st.booleans(),
    posture=st.booleans(),
)
def test_cascade_equals_platt(arm, solver, seed, W2, desired_inertia, loads, posture):
    """No inequality active: CascadeQP == ClosedForm('platt') (Eq. 18) to 1e-6 relative."""
    q, v, rng = arm_state(arm, seed)
    W = random_spd(rng, 3, 10.0) if W2 == "spd" else W2
    inertia1 = np.diag(rng.uniform(0.5, 3.0, 6)) if desired_inertia else "passive"
    inertia2 = random_spd(rng, 3, 5.0) if desired_inertia else "passive"
    stack = paper_stack(W2=W, posture=posture, inertia1=inertia1, inertia2=inertia2)
    cascade = wbqp.CascadeQP(arm, stack, constraints=wide_limits(arm), solver=solver)
    ref = wbqp.ClosedForm(arm, stack, law="platt")
    wrenches = (
        {
            "por1": rng.uniform(-5, 5, 6),
            "por2": rng.uniform(-5, 5, 3),
            "elbow": rng.uniform(-5, 5, 6),
        }
        if loads
        else None
    )
    tau = cascade.compute(q, v, wrenches)
    assert not any(lv.active for lv in cascade.last.levels)  # precondition: none active
    assert rel_err(tau, ref.compute(q, v, wrenches)) < REL


@pytest.mark.parametrize("solver", SOLVERS)
@given(seed=st.integers(0, 2**31), W2=st.sampled_from([None, "passive"]))
def test_cascade_equals_zero_force_law(arm, solver, seed, W2):
    """Passive inertias, no wrenches: CascadeQP == ClosedForm('platt_zero_force') (Eq. 26)."""
    q, v, _ = arm_state(arm, seed)
    stack = paper_stack(W2=W2)
    cascade = wbqp.CascadeQP(arm, stack, constraints=wide_limits(arm), solver=solver)
    tau = cascade.compute(q, v)
    assert not any(lv.active for lv in cascade.last.levels)
    ref = wbqp.ClosedForm(arm, stack, law="platt_zero_force")
    assert rel_err(tau, ref.compute(q, v)) < REL


@pytest.mark.parametrize("solver", SOLVERS)
def test_no_posture_gives_minimum_norm_eq15(arm, solver):
    """Fact 6: without a posture level the cascade gives Eq. 15 with beta = 0."""
    stack = paper_stack(posture=False)
    cascade = wbqp.CascadeQP(arm, stack, solver=solver)
    for seed in range(5):
        q, v, _ = arm_state(arm, seed)
        tau = cascade.compute(q, v)
        s = cascade.state
        J1, J2 = s.frame("por1").J_world, s.frame("por2").J_world[:3]
        rows = cascade.level_rows({})
        qdd = laws.dual_priority_acceleration(J1, J2, rows[0].a, rows[1].a)
        assert rel_err(tau, s.M @ qdd + s.eta) < REL
        assert rel_err(cascade.last.qdd, qdd) < REL


@pytest.mark.parametrize("solver", SOLVERS)
@given(seed=st.integers(0, 2**31), n=st.integers(5, 14))
def test_random_robots_cascade_equals_platt(solver, seed, n):
    """Robots the suite does not otherwise contain: random trees with random joint axes."""
    robot = random_robot(seed, n_joints=n, n_branches=2)
    rng = np.random.default_rng(seed)
    q, v = random_state(robot, rng)
    t1 = wbqp.CartesianImpedance(
        "tip0", K=30.0, B=8.0, axes="position", target=rng.uniform(-0.5, 0.5, 3)
    )
    t2 = wbqp.CartesianImpedance(
        "tip1",
        K=rng.uniform(1, 40, 6),
        B=5.0,
        axes="pose",
        W="passive",
        target=random_se3(rng),
    )
    stack = wbqp.Stack(t1, t2, wbqp.JointImpedance(K=2.0, B=1.0, target=q + 0.1))
    cascade = wbqp.CascadeQP(robot, stack, solver=solver)
    ref = wbqp.ClosedForm(robot, stack, law="platt")
    assert rel_err(cascade.compute(q, v), ref.compute(q, v)) < REL


def hierarchical_lstsq(levels, n, rtol=1e-9):
    """Independent reference: exact lexicographic least squares by null-space projection.

    Ranks follow the documented rule: a singular value of the projected level counts as
    zero below ``rtol`` times the (Frobenius) norm of the unprojected weighted rows.
    """
    x = np.zeros(n)
    Z = np.eye(n)
    for J, a, W in levels:
        if Z.shape[1] == 0:
            break
        S = np.linalg.cholesky(W).T
        A = S @ J @ Z
        U, s, Vt = np.linalg.svd(A)
        r = int(np.sum(s > rtol * max(s[0], np.linalg.norm(S @ J))))
        A_pinv = Vt[:r].T @ np.diag(1.0 / s[:r]) @ U[:, :r].T
        x = x + Z @ (A_pinv @ (S @ (a - J @ x)))
        Z = Z @ Vt[r:].T
    return x


LEVELS = [
    ("por1", "position", [0.9, 0.9, 0.0]),
    [("por2", "position", [0.96, 1.0, 0.02]), ("palm", "orientation", np.eye(3))],
    ("por1", "orientation", np.eye(3)),
    ("forearm", "position", [1.0, 0.6, 0.3]),
]


def make_levels(spec, rng):
    def task(frame, axes, target):
        return wbqp.CartesianImpedance(
            frame,
            K=rng.uniform(1, 30),
            B=rng.uniform(0.5, 5),
            axes=axes,
            W=rng.uniform(0.5, 2.0),
            target=target,
        )

    out = []
    for lvl in spec:
        out.append([task(*t) for t in lvl] if isinstance(lvl, list) else task(*lvl))
    out.append(wbqp.JointImpedance(K=1.0, B=1.0, W=random_spd(rng, 10, 5.0)))
    return out


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("with_limits", [False, True])
def test_any_number_of_levels_matches_lexicographic_least_squares(arm, solver, with_limits):
    """Five levels, two tasks in one of them: each level optimal under the ones above."""
    rng = np.random.default_rng(5)
    stack = wbqp.Stack(*make_levels(LEVELS, rng))
    constraints = wide_limits(arm, scale=100.0) if with_limits else []
    cascade = wbqp.CascadeQP(arm, stack, constraints, solver=solver)
    for seed in range(3):
        q, v, _ = arm_state(arm, seed)
        cascade.compute(q, v)
        assert not cascade.last.active
        rows = cascade.level_rows({})
        ref = hierarchical_lstsq([(r.J, r.a, r.W) for r in rows], arm.nv)
        assert rel_err(cascade.last.qdd, ref) < REL
        assert len(cascade.last.levels) == 5


def test_a_task_repeating_a_higher_one_gets_no_rank(arm):
    """Two levels asking for the same direction: the lower one has rank 0, nothing blows up."""
    rng = np.random.default_rng(0)
    spec = [("por1", "position", [0.9, 0.9, 0.0]), ("por1", "position", [0.5, 0.5, 0.5])]
    cascade = wbqp.CascadeQP(arm, wbqp.Stack(*make_levels(spec, rng)), [wbqp.TorqueLimits(arm)])
    q, v, _ = arm_state(arm, 1)
    tau = cascade.compute(q, v)
    assert cascade.last.levels[1].rank == 0
    assert np.all(np.isfinite(tau))
    without = wbqp.CascadeQP(
        arm,
        wbqp.Stack(*[make_levels(spec, np.random.default_rng(0))[i] for i in (0, 2)]),
        [wbqp.TorqueLimits(arm)],
    )
    assert rel_err(tau, without.compute(q, v)) < REL


def test_reports_show_the_arm_kinematics(arm):
    """Level freedoms follow the arm: 10 joints, POR 1 takes 6, POR 2 gets rank 2 of 3 (a plane)."""
    cascade = wbqp.CascadeQP(arm, paper_stack(), constraints=[wbqp.TorqueLimits(arm)])
    cascade.compute(arm.q0, np.zeros(arm.nv))
    lv = cascade.last.levels
    assert [(r.freedom, r.rank) for r in lv] == [(10, 6), (4, 2), (2, 2)]
    assert all(r.status == "solved" for r in lv)
    assert lv[0].residual < 1e-8
    assert lv[1].residual > 1e-3  # POR 2 cannot follow its reference out of the plane
    assert cascade.last.max_violation < 0


def test_solver_objects_persist_across_ticks(arm):
    cascade = wbqp.CascadeQP(arm, paper_stack(), constraints=[wbqp.TorqueLimits(arm)])
    cascade.compute(arm.q0, np.zeros(arm.nv))
    first = [s._qp for s in cascade._qp.solvers]
    for seed in range(3):
        q, v, _ = arm_state(arm, seed, 0.01, 0.1)
        cascade.compute(q, v)
    assert [s._qp for s in cascade._qp.solvers] == first


@pytest.mark.parametrize("solver", SOLVERS)
def test_torque_limit_kept_where_closed_form_exceeds_it(arm, solver):
    """ClosedForm exceeds a torque limit; the cascade keeps it and still meets level 1."""
    q, v, _ = arm_state(arm, 11, 0.05, 0.5)
    stack = paper_stack(target2=(1.1, 1.2, -0.1))
    tau_ref = wbqp.ClosedForm(arm, stack, law="platt").compute(q, v)
    # the joint that levels 2 and 3 push hardest against, relative to level 1 alone
    tau_1 = wbqp.CascadeQP(arm, wbqp.Stack(stack[0].tasks[0])).compute(q, v)
    j = int(np.argmax(np.abs(tau_ref - tau_1)))
    tau_max = np.full(arm.nv, 500.0)
    tau_max[j] = 0.5 * abs(tau_ref[j]) + 0.5 * abs(tau_1[j])
    assert abs(tau_ref[j]) > tau_max[j]  # the closed form violates it
    cascade = wbqp.CascadeQP(
        arm, stack, [wbqp.TorqueLimits(arm, tau_max=tau_max)], solver=solver, active_set=False
    )
    tau = cascade.compute(q, v)
    assert np.all(np.abs(tau) <= tau_max * (1 + 1e-6))
    assert any(f"[{arm.dof_names[j]}]" in a for a in cascade.last.active)
    s = cascade.state
    rows = cascade.level_rows({})
    qdd = np.linalg.solve(s.M, tau - s.eta)
    assert rel_err(rows[0].J @ qdd, rows[0].a) < 1e-5  # level 1 still met
    assert cascade.last.levels[0].residual < 1e-5 * np.linalg.norm(rows[0].a)


def simulate(robot, controller, q, v, steps, dt=1e-3):
    model, data = robot.model, robot.model.createData()
    qs, vs = [q.copy()], [v.copy()]
    for _ in range(steps):
        tau = controller.compute(q, v)
        a = pin.aba(model, data, q, v, tau)
        v = v + dt * a
        q = pin.integrate(model, q, dt * v)
        qs.append(q.copy())
        vs.append(v.copy())
    return np.array(qs), np.array(vs)


def test_joint_position_limits_stop_the_joint_before_its_limit(arm):
    """A posture that pulls a joint past its limit: with the constraint it stops inside."""
    j = arm.dof_names.index("finger2_joint2")
    q0 = arm.q0.copy()
    upper = arm.upper_position_limit[j]
    q_ref = q0.copy()
    q_ref[j] = upper + 1.0
    stack = wbqp.Stack(wbqp.JointImpedance(K=400.0, B=5.0, target=q_ref))
    free = wbqp.CascadeQP(arm, stack)
    qs, _ = simulate(arm, free, q0, np.zeros(arm.nv), 400)
    assert qs[:, j].max() > upper  # without the constraint the joint goes through its limit
    limited = wbqp.CascadeQP(
        arm, stack, [wbqp.JointPositionLimits(arm, dt=1e-3, max_deceleration=200.0)]
    )
    qs, vs = simulate(arm, limited, q0, np.zeros(arm.nv), 800)
    assert qs[:, j].max() <= upper + 1e-9  # exact for the semi-implicit Euler step it predicts
    assert qs[-1, j] > upper - 0.05  # it does get close: the bound is not just a wall far inside
    assert abs(vs[-1, j]) < 0.05


@pytest.mark.filterwarnings("ignore::wbqp.errors.WBQPWarning")  # it starts above v_max
def test_joint_velocity_limits_hold_in_closed_loop(arm):
    stack = wbqp.Stack(wbqp.JointImpedance(K=200.0, B=1.0, target=arm.q0 + 0.8))
    v_max = 0.5
    c = wbqp.CascadeQP(arm, stack, [wbqp.JointVelocityLimits(arm, dt=1e-3, v_max=v_max)])
    _, vs = simulate(arm, c, arm.q0, np.zeros(arm.nv), 300)
    assert np.abs(vs).max() <= v_max + 1e-6
    free = wbqp.CascadeQP(arm, stack)
    _, vs_free = simulate(arm, free, arm.q0, np.zeros(arm.nv), 300)
    assert np.abs(vs_free).max() > v_max


def test_joint_acceleration_limits(arm):
    stack = paper_stack()
    c = wbqp.CascadeQP(arm, stack, [wbqp.JointAccelerationLimits(arm, a_max=0.5)])
    q, v, _ = arm_state(arm, 3)
    c.compute(q, v)
    assert np.abs(c.last.qdd).max() <= 0.5 + 1e-7
    assert c.last.active


def test_infeasible_constraints_raise_and_name_the_rows(arm):
    """Gravity cannot be held with 1 N m at the shoulder while qdd is boxed near zero."""
    tau_max = np.full(arm.nv, 200.0)
    tau_max[arm.dof_names.index("shoulder_pitch")] = 1.0
    c = wbqp.CascadeQP(
        arm,
        paper_stack(),
        [wbqp.TorqueLimits(arm, tau_max=tau_max), wbqp.JointAccelerationLimits(arm, a_max=1e-3)],
    )
    with pytest.raises(wbqp.InfeasibleError) as info:
        c.compute(arm.q0, np.zeros(arm.nv))
    err = info.value
    assert err.level == 1
    assert any("TorqueLimits[shoulder_pitch]" in name for name in err.conflicts)
    assert "TorqueLimits[shoulder_pitch]" in str(err)
    assert err.violation > 1.0


class _Broken(wbqp.solvers.QPSolver):
    """A backend that never converges and returns garbage."""

    name = "broken"

    def solve(self, H, g, C, lb, ub):
        from wbqp.solvers.base import QPResult

        return QPResult(np.full(H.shape[0], np.nan), "max_iter", "broken", 1, 0.0)


def test_unconverged_solver_is_an_error_not_an_answer(arm):
    """A backend that fails where a limit is active: no torque, an error that says why.
    (Where no limit is active the unconstrained optimum is feasible and certified, whatever
    the backend says: that is checked too.)"""
    q, v, _ = arm_state(arm, 1)
    c = wbqp.CascadeQP(arm, paper_stack(), [wbqp.TorqueLimits(arm)])
    c._qp.solvers = [_Broken() for _ in c._qp.solvers]
    reference = wbqp.ClosedForm(arm, paper_stack(), "platt")
    assert rel_err(c.compute(q, v), reference.compute(q, v)) < 1e-9
    # one level, and a limit that binds its least-squares solution: it needs the backend
    stack1 = wbqp.Stack(paper_stack()[0].tasks[0])
    level1 = wbqp.CascadeQP(arm, stack1)
    tau_1 = level1.compute(q, v)
    j = int(np.argmax(np.abs(tau_1 - level1.state.eta)))
    tau_max = np.full(arm.nv, 200.0)
    tau_max[j] = abs(tau_1[j]) - 0.1 * abs(tau_1[j] - level1.state.eta[j])
    limits = [wbqp.TorqueLimits(arm, tau_max=tau_max)]
    # the DAQP fallback solves the level the broken backend failed
    c = wbqp.CascadeQP(arm, stack1, limits, active_set=False)
    c._qp.solvers = [_Broken() for _ in c._qp.solvers]
    tau = c.compute(q, v)
    assert "daqp fallback" in c.last.levels[0].backend_status
    good = wbqp.CascadeQP(arm, stack1, limits, solver="daqp", active_set=False)
    assert rel_err(tau, good.compute(q, v)) < 1e-9
    # ... and when that fails too, no torque
    c = wbqp.CascadeQP(arm, stack1, limits, active_set=False)
    c._qp.solvers = [_Broken() for _ in c._qp.solvers]
    c._qp.daqp_solvers = [_Broken() for _ in c._qp.solvers]
    with pytest.raises(wbqp.SolverError) as info:
        c.compute(q, v)
    assert info.value.status == "max_iter"
    assert "level 1" in str(info.value)


@pytest.mark.parametrize(
    "posture, seed, second",
    [(True, 1, None), (False, 1, None), (False, 4, 0.9)],
    ids=["posture", "minimum-norm", "minimum-norm-ldp"],
)
def test_a_failed_lower_level_keeps_the_levels_above_and_says_so(arm, posture, seed, second):
    """Safe degradation.  Level 2 (POR 2) needs its backend (a torque limit it pushes
    against, which level 1's answer leaves slack, so no vertex certificate applies), and every
    backend below level 1 fails, its DAQP fallback too: level 2 keeps level 1's solution, is
    reported ``"unsolved"`` (``last.degraded``), and hands its directions on.  The levels
    below then decide them: the answer is the lexicographic optimum of the stack without
    level 2 (the posture; or without a posture, the final minimum-norm level's exact
    least-distance point), which the oracle (``tests/oracle.py``) checks on the tick's rows;
    level 1 keeps the exact cascade's residual; the torque is finite and within its limits.
    With ``second``, a second joint's limit at that fraction of level 1's torque binds level
    1 too: the minimum-norm point of level 1's optimal set then violates it, the final
    level's backend fails, and its exact least-distance point (Lawson-Hanson) answers."""
    from oracle import kkt_residuals, level_optima, lexicographic_optimum

    q, v, _ = arm_state(arm, seed)
    stack = paper_stack(posture=posture)
    tau_all = wbqp.ClosedForm(arm, paper_stack(), law="platt").compute(q, v)
    tau_1 = wbqp.CascadeQP(arm, wbqp.Stack(stack[0].tasks[0])).compute(q, v)
    # the joint that levels 2 and 3 push hardest beyond level 1's torque: its limit lies
    # between the two, slack at level 1's answer, binding for level 2
    j = int(np.argmax(np.abs(tau_all) - np.abs(tau_1)))
    tau_max = np.full(arm.nv, 500.0)
    tau_max[j] = 0.5 * (abs(tau_all[j]) + abs(tau_1[j]))
    assert abs(tau_1[j]) < tau_max[j] - 0.1
    if second is not None:
        k = int(np.argmax(np.where(np.arange(arm.nv) == j, 0.0, np.abs(tau_1))))
        tau_max[k] = second * abs(tau_1[k])
    limits = [wbqp.TorqueLimits(arm, tau_max=tau_max)]
    c = wbqp.CascadeQP(arm, paper_stack(posture=posture), limits, active_set=False)
    c._qp.solvers = [c._qp.solvers[0]] + [_Broken() for _ in c._qp.solvers[1:]]
    c._qp.daqp_solvers = [_Broken() for _ in c._qp.solvers]
    exact = wbqp.CascadeQP(arm, paper_stack(posture=posture), limits, "daqp", active_set=False)
    exact.compute(q, v)
    assert exact.last.active and not exact.last.degraded
    tau = c.compute(q, v)
    last = c.last
    assert last.degraded
    levels = last.levels
    assert levels[0].status == "solved"
    assert levels[1].name == "por2:position" and levels[1].status.startswith("unsolved")
    assert all(r.status == "solved" for r in levels[2:]), [r.status for r in levels]
    if not posture:
        assert levels[-1].name == "minimum norm"
    # (with the second limit the minimum-norm level's backend answer was needed, and failed)
    ldp = "exact least-distance point" in levels[-1].backend_status
    assert ldp == (second is not None), levels[-1].backend_status
    # the levels above keep their residual
    assert levels[0].residual == pytest.approx(exact.last.levels[0].residual, abs=1e-6)
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= tau_max)
    # the levels below decided the failed level's directions: the optimum without level 2
    h = c.problem()
    x = last.qdd
    # (lower levels may exceed a bound by WIDEN, relative, the backends' room; plus the
    # round-off of the row's value)
    assert h.violation(x).max() <= WIDEN + 1e-13
    keep = [0, *range(2, len(h.level_names))]
    B = np.vstack([h.level(k)[0] for k in keep])
    cc = np.concatenate([h.level(k)[1] for k in keep])
    breaks = np.cumsum([0] + [h.level(k)[0].shape[0] for k in keep])
    seq = lexicographic_optimum(B, cc, breaks, h.C, h.lb, h.ub)
    assert seq.ok, seq.message
    levels_kept = [h.level(k) for k in keep] + [(np.eye(h.nx), np.zeros(h.nx))]
    bracket = level_optima(B, cc, breaks, h.C, h.lb, h.ub, x)
    for (Bk, ck), (lower, upper) in zip(levels_kept, bracket, strict=True):
        got = float(np.linalg.norm(Bk @ x - ck))
        tol = 1e-6 * (1.0 + float(np.linalg.norm(ck)) + float(np.linalg.norm(Bk @ x)))
        assert lower - tol <= got <= upper + tol, (got, lower, upper)
    assert abs(np.linalg.norm(levels_kept[0][0] @ x - levels_kept[0][1]) - seq.values[0]) <= 1e-6
    assert max(kkt_residuals(B, cc, breaks, h.C, h.lb, h.ub, x)) <= 1e-6
    # ... so the torque is bounded by that optimum's: no direction kept a failed solve's value
    assert np.linalg.norm(x) <= np.linalg.norm(seq.x) + 1e-6 * (1.0 + np.linalg.norm(seq.x))


class _Hasty(wbqp.solvers.QPSolver):
    """DAQP's answer, perturbed by 1e-6 and reported unconverged (with its multipliers)."""

    name = "hasty"

    def __init__(self):
        super().__init__()
        self.exact = wbqp.solvers.make_solver("daqp")

    def solve(self, H, g, C, lb, ub):
        from wbqp.solvers.base import QPResult

        r = self.exact.solve(H, g, C, lb, ub)
        x = r.x + 1e-6 * np.random.default_rng(0).standard_normal(r.x.shape)
        return QPResult(x, "max_iter", "hasty", 1, 0.0, r.dual)


def test_an_unconverged_answer_is_used_only_when_certified(arm):
    """An unconverged answer whose active set is right is polished into the exact KKT point:
    the torque equals the exact active-set solver's, and nothing is flagged."""
    q, v, _ = arm_state(arm, 4)
    free = wbqp.CascadeQP(arm, paper_stack()).compute(q, v)
    tight = np.where(np.abs(free) > np.median(np.abs(free)), 0.5 * np.abs(free), 500.0)
    limits = [wbqp.TorqueLimits(arm, tau_max=tight)]
    hasty = wbqp.CascadeQP(arm, paper_stack(), limits, active_set=False)
    hasty._qp.solvers = [_Hasty() for _ in hasty._qp.solvers]
    exact = wbqp.CascadeQP(arm, paper_stack(), limits, solver="daqp", active_set=False)
    tau = hasty.compute(q, v)
    assert hasty.last.active and not hasty.last.degraded
    assert rel_err(tau, exact.compute(q, v)) < 1e-9


class _Outside(wbqp.solvers.QPSolver):
    """DAQP's answer, moved ``delta`` (relative to its bound, in the level's unit rows) outside
    the row it holds nearest its bound, and reported solved."""

    name = "outside"

    def __init__(self, delta):
        super().__init__()
        self.exact = wbqp.solvers.make_solver("daqp")
        self.delta = delta
        self.moved = 0

    def solve(self, H, g, C, lb, ub):
        from wbqp.solvers.base import QPResult

        r = self.exact.solve(H, g, C, lb, ub)
        x = r.x.copy()
        if C.shape[0]:
            Cx = C @ x
            gap = np.minimum(ub - Cx, Cx - lb) / (1.0 + np.minimum(np.abs(ub), np.abs(lb)))
            i = int(np.argmin(gap))
            if gap[i] < 1e-9:  # a row at its bound: step out through it
                side = 1.0 if ub[i] - Cx[i] <= Cx[i] - lb[i] else -1.0
                bound = ub[i] if side > 0 else lb[i]
                x += side * self.delta * (1.0 + abs(bound)) * C[i] / float(C[i] @ C[i])
                self.moved += 1
        return QPResult(x, "solved", "outside", 1, 0.0, r.dual)


def test_an_answer_just_outside_a_row_is_moved_onto_it_and_reported(arm, monkeypatch):
    """``last.restored``: a backend whose answers lie just outside the torque row they hold
    (by ~1e-5 relative, once the levels are combined: beyond the QP path's 1e-6 tolerance)
    gives a torque that meets every row, moved there by the smallest change, and says so.
    (The level certificates would correct such an answer from its active set, and the
    levels accept an uncertified answer only within 1e-8 of the rows: both are switched off
    here, so the answer reaches the end of the cascade as the backend left it.)"""
    import wbqp.cascade.qp_levels as cascade

    monkeypatch.setattr(cascade, "_polish", lambda y, d, y0, C, lo, hi, held=None: (y, C @ y, 0))
    monkeypatch.setattr(cascade, "_exact_level", lambda y, *a, **k: (y, False))
    monkeypatch.setattr(cascade, "_vertex", lambda y0, C, *a, **k: (y0, False))
    monkeypatch.setattr(wbqp.cascade.certify, "_FEASIBLE_TOL", 1e-6)
    q, v, _ = arm_state(arm, 1)
    free = wbqp.CascadeQP(arm, paper_stack()).compute(q, v)
    tight = np.where(np.abs(free) > np.median(np.abs(free)), 0.5 * np.abs(free), 500.0)
    limits = [wbqp.TorqueLimits(arm, tau_max=tight)]

    def outside():
        c = wbqp.CascadeQP(arm, paper_stack(), limits, "daqp", active_set=False, prox_iterations=1)
        c._qp.solvers = [_Outside(3e-9) for _ in c._qp.solvers]
        return c

    # without the restoration the tick fails: the levels end just outside a torque row
    with monkeypatch.context() as m:
        from wbqp.solvers.base import QPResult

        unsolved = QPResult(np.zeros(0), "max iterations", "stub", 0, 0.0)
        m.setattr(wbqp.cascade.controller, "nearest_feasible", lambda *a: (unsolved, None))
        with pytest.raises(wbqp.SolverError) as info:
            outside().compute(q, v)
    assert info.value.status == "constraint violated" and "TorqueLimits[" in str(info.value)
    import re

    before = float(re.search(r"relative violation ([0-9.e+-]+)", str(info.value)).group(1))
    assert 1e-6 < before < 1e-4, before
    c = outside()
    tau = c.compute(q, v)
    assert sum(s.moved for s in c._qp.solvers) > 0
    last = c.last
    assert last.restored > 0.0
    h = c.problem()
    assert h.violation(last.qdd).max() <= 0.0  # every row holds after the move
    assert np.all(np.abs(tau) <= tight)
    s = c.state
    np.testing.assert_allclose(tau, s.M @ last.qdd + s.eta, rtol=0, atol=1e-9 * np.abs(tau).max())
    # the move is small (within the documented 1e-4 of the answer's size), and the answer is
    # the unperturbed backend's (the same cascade with delta = 0) up to such a change
    assert last.restored <= 1e-4 * (1.0 + np.linalg.norm(last.qdd))
    plain = outside()
    for solver in plain._qp.solvers:
        solver.delta = 0.0
    plain.compute(q, v)
    assert plain.last.restored == 0.0
    gap = np.linalg.norm(last.qdd - plain.last.qdd)
    assert gap <= 1e-4 * (1.0 + np.linalg.norm(plain.last.qdd)), gap
    print(f"\nrelative violation before {before:.2g}; restored {last.restored:.3g}; gap {gap:.3g}")


def test_unknown_solver_lists_installed():
    with pytest.raises(wbqp.UnknownSolverError) as info:
        wbqp.CascadeQP(wbqp.robots.load("bifurcated"), paper_stack(), solver="nope")
    for name in wbqp.available_solvers():
        assert name in str(info.value)


def tight_limits_case(arm, solver, seed, speed) -> str:
    """One state under the URDF's torque limits and joint limits: returns ``"binding"`` or
    ``"free"`` after checking the torque (finite, meeting every hard constraint, checked here
    independently), or ``"raised"`` when ``compute`` raised a WBQPError."""
    q, v, _ = arm_state(arm, seed, 0.4, speed)
    constraints = [
        wbqp.TorqueLimits(arm),
        wbqp.JointVelocityLimits(arm, dt=1e-3, v_max=10.0),
        wbqp.JointPositionLimits(arm, dt=1e-3, max_deceleration=50.0),
    ]
    cascade = wbqp.CascadeQP(arm, paper_stack(), constraints, solver=solver, active_set=False)
    try:
        tau = cascade.compute(q, v)
    except wbqp.WBQPError:
        return "raised"
    assert np.all(np.isfinite(tau))
    assert np.all(np.abs(tau) <= arm.effort_limit)  # exactly: the returned torque itself
    s = cascade.state
    qdd = np.linalg.solve(s.M, tau - s.eta)
    assert np.all(np.abs(v + 1e-3 * qdd) <= 10.0 + 1e-6)
    np.testing.assert_allclose(qdd, cascade.last.qdd, rtol=1e-6, atol=1e-6)
    return "binding" if cascade.last.active else "free"


@pytest.mark.parametrize("solver", SOLVERS)
@given(seed=st.integers(0, 2**31), speed=st.sampled_from([0.5, 2.0, 5.0]))
def test_tight_limits_torque_within_limits_or_clear_error(arm, solver, seed, speed):
    """Random states under the URDF's torque limits and joint limits: a finite torque that
    meets every hard constraint (checked here, independently), or a WBQPError.  (How many
    such draws really return a torque, and bind: the seeded sweep below.)"""
    tight_limits_case(arm, solver, seed, speed)


@pytest.mark.parametrize("solver", SOLVERS)
def test_tight_limits_sweep_checks_enough_binding_torques(arm, solver):
    """The property above on a fixed, seeded sweep (30 states x 3 speeds), with a floor on the
    torques really checked, and on those where a limit bound."""
    counts = {"binding": 0, "free": 0, "raised": 0}
    for seed in range(30):
        for speed in (0.5, 2.0, 5.0):
            counts[tight_limits_case(arm, solver, 1000 * seed + 7, speed)] += 1
    print(f"\n{solver}: {counts}")
    # (90 torques, 47 binding, none raised when written)
    assert counts["binding"] + counts["free"] >= 80, counts
    assert counts["binding"] >= 30, counts


@pytest.mark.parametrize("solver", [s for s in SOLVERS if s != "daqp"])
def test_backends_agree_when_limits_are_active(arm, solver):
    """Active torque limits: every backend gives DAQP's (exact active-set) answer."""
    agree = 0
    for seed in range(12):
        q, v, _ = arm_state(arm, seed)
        stack = paper_stack(posture=bool(seed % 2))
        ref = wbqp.CascadeQP(arm, stack, [wbqp.TorqueLimits(arm)], solver="daqp", active_set=False)
        other = wbqp.CascadeQP(
            arm, stack, [wbqp.TorqueLimits(arm)], solver=solver, active_set=False
        )
        tau_ref, tau = ref.compute(q, v), other.compute(q, v)
        if ref.last.active:
            agree += 1
            assert rel_err(tau, tau_ref) < 1e-6, seed
    assert agree >= 2  # the comparison did cover active cases


@pytest.mark.parametrize("solver", SOLVERS)
@given(seed=st.integers(0, 2**31))
def test_qp_levels_agree_with_the_unconstrained_shortcut(arm, solver, seed):
    """With no inequality active the cascade returns its unconstrained solution without a QP;
    every backend, made to solve the levels as QPs under the same inactive limits, agrees."""
    q, v, _ = arm_state(arm, seed)
    c = wbqp.CascadeQP(arm, paper_stack(), wide_limits(arm), solver=solver)
    c.compute(q, v)
    assert all("meets every constraint" in lv.backend_status for lv in c.last.levels)
    C, lb, ub, labels = c._build.inequalities(c.constraints, c.tau_ext)
    qdd_qp, reports = c._qp.solve(
        *c._build.weighted(c.level_rows({}), c.tau_ext, None), C, lb, ub, labels
    )
    assert all(r.status == "solved" for r in reports)
    assert any(r.iterations > 0 or "certified" in r.backend_status for r in reports)
    assert rel_err(qdd_qp, c.last.qdd) < REL


def test_generic_qpsolvers_fallback_gives_the_same_answer(arm):
    """The qpsolvers fallback (used for names without a native backend), exercised here through
    qpsolvers' own proxqp and osqp wrappers, on a tick with active torque limits."""
    from wbqp.solvers.generic import QpsolversSolver

    q, v, _ = arm_state(arm, 4)
    free = wbqp.CascadeQP(arm, paper_stack()).compute(q, v)
    tight = np.where(np.abs(free) > np.median(np.abs(free)), 0.5 * np.abs(free), 500.0)
    limits = [wbqp.TorqueLimits(arm, tau_max=tight)]
    exact = wbqp.CascadeQP(arm, paper_stack(), limits, solver="daqp", active_set=False)
    tau_ref = exact.compute(q, v)
    assert exact.last.active
    for name in ("proxqp", "osqp"):
        c = wbqp.CascadeQP(arm, paper_stack(), limits, active_set=False)
        c._qp.solvers = [QpsolversSolver(name) for _ in c._qp.solvers]
        assert rel_err(c.compute(q, v), tau_ref) < 1e-6, name
        assert not c.last.degraded


@pytest.mark.parametrize("solver", SOLVERS)
def test_screened_rows_give_the_all_rows_answer(arm, solver):
    """The QPs see only the rows that (nearly) bind; the answer equals the one with every row."""
    checked = 0
    for seed in range(8):
        q, v, _ = arm_state(arm, seed)
        free = wbqp.CascadeQP(arm, paper_stack()).compute(q, v)
        tight = np.where(np.abs(free) > np.median(np.abs(free)), 0.6 * np.abs(free), 500.0)
        limits = [wbqp.TorqueLimits(arm, tau_max=tight), *wide_limits(arm)[1:]]
        c = wbqp.CascadeQP(arm, paper_stack(), limits, solver=solver, active_set=False)
        c.compute(q, v)
        if not c.last.active:
            continue
        C, lb, ub, labels = c._build.inequalities(c.constraints, c.tau_ext)
        qdd_all, _ = c._qp.solve(
            *c._build.weighted(c.level_rows({}), c.tau_ext, None), C, lb, ub, labels
        )
        assert rel_err(c.last.qdd, qdd_all) < 1e-6, seed
        checked += 1
    assert checked >= 3


def test_the_report_names_the_path_each_tick_took(arm):
    """``last.path``: the compiled kernel, the numpy path, the compiled or exact active set,
    the QPs, the whole body's kernel, each where it answers (see ``CascadeReport``)."""
    from wbqp.cascade.reports import PATHS

    v = np.zeros(arm.nv)
    g = np.abs(pin.computeGeneralizedGravity(arm.model, arm.model.createData(), arm.q0))
    j = int(np.argmax(g))
    tau_max = np.full(arm.nv, 1e3)
    tau_max[j] = 0.9 * g[j]  # gravity alone exceeds it: the row binds at rest
    binding = [wbqp.TorqueLimits(arm, tau_max=tau_max)]

    def path(**kw):
        c = wbqp.CascadeQP(arm, paper_stack(), **kw)
        c.compute(arm.q0, v)
        assert c.last.path in PATHS
        return c.last.path

    assert path() == "compiled kernel"
    assert path(constraints=[wbqp.TorqueLimits(arm)]) == "compiled kernel"
    assert path(compiled=False) == "numpy"
    assert path(constraints=binding) in ("compiled active set", "exact active set")
    assert path(constraints=binding, compiled=False) == "exact active set"
    assert path(constraints=binding, active_set=False) == "qp"
    assert path(constraints=binding, regularization=0.1) == "regularised active set"
    body = wbqp.robots.load("humanoid")
    sc = wbqp.scenarios.humanoid(duration=0.0, robot=body)
    sc.controller.compute(body.q0, np.zeros(body.nv))
    assert sc.controller.last.path == "whole-body kernel"


def test_options_assigned_after_construction_are_checked_and_take_effect(arm):
    """``c.<option> = value`` is checked as the constructor checks it (an
    ``InvalidOptionError``, the old value kept) and reaches every path; the backend, made
    at construction, cannot be swapped (a review found any value accepted)."""
    free = wbqp.CascadeQP(arm, paper_stack()).compute(arm.q0 + 0.2, np.full(arm.nv, 0.5))
    limits = [wbqp.TorqueLimits(arm, tau_max=np.maximum(0.5 * np.abs(free), 0.05))]
    q, v = arm.q0 + 0.2, np.full(arm.nv, 0.5)
    bad = {
        "regularization": [5.0, -1.0, "x"],
        "damping": [(-1.0, 2.0), "x"],
        "rank_rtol": [-1.0, 2.0],
        "on_infeasible": ["bogus"],
        "hold_ticks": [0, 2.5],
        "time_limit_s": [-1.0],
        "active_set": ["no"],
        "null_weight": [0.0],
        "prox_iterations": [0],
    }
    checked = 0
    for name, values in bad.items():
        c = wbqp.CascadeQP(arm, paper_stack(), limits)
        before = getattr(c, name)
        for value in values:
            with pytest.raises(wbqp.InvalidOptionError, match=name):
                setattr(c, name, value)
            assert getattr(c, name) == before
            checked += 1
    assert checked == 14
    for name, value in (("solver_name", "osqp"), ("solver_settings", {"max_iter": 5})):
        with pytest.raises(wbqp.InvalidOptionError, match="built"):
            setattr(wbqp.CascadeQP(arm, paper_stack(), limits), name, value)
    # a binding tick: regularised when set after construction, as when given to it
    for compiled in (True, False):
        given = wbqp.CascadeQP(arm, paper_stack(), limits, compiled=compiled, regularization=0.1)
        later = wbqp.CascadeQP(arm, paper_stack(), limits, compiled=compiled)
        later.regularization = 0.1
        tau_given, tau_later = given.compute(q, v), later.compute(q, v)
        assert later.last.path == given.last.path == "regularised active set"
        assert np.array_equal(tau_given, tau_later)
        with pytest.raises(wbqp.InvalidOptionError, match="active_set=True"):
            later.active_set = False  # (the regularization needs the active set)
