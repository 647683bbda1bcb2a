"""Hardening: states outside the limits, infeasibility policies, gains against the period."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import paper_stack, random_spd
from hypothesis import given
from hypothesis import strategies as st

import wbqp
from wbqp.sim import Simulator


@pytest.mark.parametrize("compiled", [True, False], ids=["fused", "numpy"])
def test_a_start_past_a_position_limit_is_brought_back_with_one_warning(arm, compiled):
    q0 = arm.q0.copy()
    j = 3  # the elbow: limits [-0.1, 2.8]
    q0[j] = arm.upper_position_limit[j] + 0.05
    A = 20.0
    limits = [wbqp.JointPositionLimits(arm, dt=1e-3, max_deceleration=A), wbqp.TorqueLimits(arm)]
    c = wbqp.CascadeQP(arm, paper_stack(), limits, compiled=compiled)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = Simulator(arm, c, log_frames=[]).run(1.5, q0=q0)
    ours = [w for w in caught if issubclass(w.category, wbqp.WBQPWarning)]
    assert len(ours) == 1 and "elbow" in str(ours[0].message)
    q = log.q[:, j]
    qmax = arm.upper_position_limit[j]
    back = np.flatnonzero(q <= qmax + 1e-9)
    # back inside within the time a return at A takes (about 2 sqrt(D / A) = 0.1 s), to stay
    assert back.size and back[0] * 1e-3 <= 0.2 and np.all(q[back[0] :] <= qmax + 1e-9)
    # the limit never asks for more than A: its bound on qdd is at least -A on every tick
    assert_bounds_ask_at_most(limits[0], arm, log, A)


def assert_bounds_ask_at_most(constraint, arm, log, A):
    state = wbqp.model_state.ModelState(arm)
    for q, v in zip(log.q, log.v, strict=True):
        state.update(q, v)
        rows = constraint.inequalities(state, np.zeros(arm.nv))
        assert rows.ub.min() >= -A * (1 + 1e-9) and rows.lb.max() <= A * (1 + 1e-9)


@pytest.mark.parametrize("compiled", [True, False], ids=["fused", "numpy"])
def test_a_start_faster_than_v_max_is_slowed_at_the_allowed_rate(arm, compiled):
    v0 = np.zeros(arm.nv)
    j = 4
    v_max = 1.0
    v0[j] = 2.0
    A = 40.0
    limits = [wbqp.JointVelocityLimits(arm, dt=1e-3, v_max=v_max, max_deceleration=A)]
    c = wbqp.CascadeQP(arm, paper_stack(), limits, compiled=compiled)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = Simulator(arm, c, log_frames=[]).run(0.1, v0=v0)
    ours = [w for w in caught if issubclass(w.category, wbqp.WBQPWarning)]
    assert len(ours) == 1 and "wrist_pitch" in str(ours[0].message)
    v = log.v[:, j]
    assert_bounds_ask_at_most(limits[0], arm, log, A)  # never asks more than A
    first = int(np.argmax(np.abs(v) <= v_max + 1e-9))
    assert 0 < first <= int(np.ceil((2.0 - v_max) / A / 1e-3)) + 2  # as fast as allowed
    assert np.all(np.abs(v[first:]) <= v_max + 1e-9)


def infeasible_limits(arm):
    """Torque limits too weak to hold the arm up, and acceleration limits too tight to let it
    fall: no qdd meets both at q0."""
    import pinocchio as pin

    g = np.abs(pin.computeGeneralizedGravity(arm.model, arm.model.createData(), arm.q0))
    return [
        wbqp.TorqueLimits(arm, tau_max=0.3 * g + 0.01),
        wbqp.JointAccelerationLimits(arm, a_max=0.5),
    ]


@pytest.mark.parametrize("compiled", [True, False], ids=["fused", "numpy"])
def test_infeasible_limits_raise_by_default_and_name_the_rows(arm, compiled):
    c = wbqp.CascadeQP(arm, paper_stack(), infeasible_limits(arm), compiled=compiled)
    with pytest.raises(wbqp.InfeasibleError) as info:
        c.compute(arm.q0, np.zeros(arm.nv))
    assert info.value.level == 1 and info.value.conflicts
    assert all(
        r.startswith(("TorqueLimits[", "JointAccelerationLimits[")) for r in info.value.conflicts
    )


@pytest.mark.parametrize("compiled", [True, False], ids=["fused", "numpy"])
def test_relax_lets_the_joint_rows_give_way_first_and_keeps_the_torque_limits(arm, compiled):
    limits = infeasible_limits(arm)
    c = wbqp.CascadeQP(arm, paper_stack(), limits, on_infeasible="relax", compiled=compiled)
    tau = c.compute(arm.q0, np.zeros(arm.nv))
    last = c.last
    assert np.all(np.isfinite(tau)) and last.relaxed and "InfeasibleError" in last.error
    assert all(k.startswith("JointAccelerationLimits[") for k in last.relaxed)
    tau_max = limits[0].tau_max
    assert np.all(np.abs(tau) <= tau_max * (1 + 1e-7) + 1e-9)  # the torque rows held
    # the acceleration rows moved by what was reported, no more (1e-6 relative)
    qdd = last.qdd
    for i, name in enumerate(arm.dof_names):
        over = max(abs(qdd[i]) - 0.5, 0.0)
        given = last.relaxed.get(f"JointAccelerationLimits[{name}]", 0.0)
        assert over <= given + 1e-6 * (1 + 0.5)
    # a feasible tick afterwards is a plain tick again
    ok = wbqp.CascadeQP(arm, paper_stack(), [limits[0]], on_infeasible="relax")
    ok.compute(arm.q0, np.zeros(arm.nv))
    assert ok.last.relaxed == {} and ok.last.error is None


def torque_rows_alone_feasible(c: wbqp.CascadeQP) -> bool:
    """Whether the torque rows alone (``tau_min <= M qdd + eta <= tau_max`` of every
    TorqueLimits of ``c``, at its last state) have a common point: SciPy's LP, no wbqp code."""
    from scipy.optimize import linprog

    s = c.state
    rows = [
        (con.tau_min, con.tau_max) for con in c.constraints if isinstance(con, wbqp.TorqueLimits)
    ]
    A = np.vstack([np.vstack([s.M, -s.M]) for _ in rows])
    b = np.concatenate([np.r_[hi - s.eta, -(lo - s.eta)] for lo, hi in rows])
    res = linprog(np.zeros(len(s.eta)), A_ub=A, b_ub=b, bounds=[(None, None)] * len(s.eta))
    assert res.status in (0, 2), res.message
    return res.status == 0


@pytest.mark.parametrize("compiled", [True, False], ids=["fused", "numpy"])
def test_relax_lets_torque_rows_give_way_only_when_the_joint_rows_cannot(arm, compiled):
    """The order of ``on_infeasible="relax"``: the joint rows give way first; the torque rows
    only when no relaxation of the joint rows can make room, i.e. when the torque rows alone
    have no common point (checked here by an LP).

    - A torque range above gravity on every joint (``tau_min = g + 1``) with ``qdd`` boxed
      at 1e-6: infeasible, but the torque rows alone are not, so only acceleration rows give
      way, and the torque meets every torque limit exactly.
    - A second torque range on the elbow, 2-3 N m above the first's top: the torque rows
      conflict among themselves, so the elbow's torque rows give way (no other joint's), by
      what is reported."""
    import pinocchio as pin

    g = pin.computeGeneralizedGravity(arm.model, arm.model.createData(), arm.q0)
    top = np.abs(g) + 50.0
    above = wbqp.TorqueLimits(arm, tau_max=top, tau_min=np.minimum(g + 1.0, top - 1.0))
    box = wbqp.JointAccelerationLimits(arm, a_max=1e-6)
    c = wbqp.CascadeQP(arm, paper_stack(), [above, box], on_infeasible="relax", compiled=compiled)
    tau = c.compute(arm.q0, np.zeros(arm.nv))
    assert torque_rows_alone_feasible(c)
    relaxed = c.last.relaxed
    assert relaxed and "InfeasibleError" in c.last.error
    assert c.last.path == "relaxed"
    assert all(k.startswith("JointAccelerationLimits[") for k in relaxed), relaxed
    assert np.all(tau <= above.tau_max) and np.all(tau >= above.tau_min)  # held, exactly
    qdd = c.last.qdd
    for i, name in enumerate(arm.dof_names):  # the boxes moved by what was reported
        over = max(abs(qdd[i]) - 1e-6, 0.0)
        assert over <= relaxed.get(f"JointAccelerationLimits[{name}]", 0.0) + 1e-9

    j = arm.dof_names.index("elbow")
    lo2, hi2 = -top - 100.0, top + 100.0
    lo2[j], hi2[j] = top[j] + 2.0, top[j] + 3.0  # above the first range's top: disjoint
    second = wbqp.TorqueLimits(arm, tau_max=hi2, tau_min=lo2)
    wide = wbqp.TorqueLimits(arm, tau_max=top)
    c = wbqp.CascadeQP(
        arm, paper_stack(), [wide, second, box], on_infeasible="relax", compiled=compiled
    )
    tau = c.compute(arm.q0, np.zeros(arm.nv))
    assert not torque_rows_alone_feasible(c)
    relaxed = c.last.relaxed
    torque_rows = [k for k in relaxed if k.startswith("TorqueLimits[")]
    assert torque_rows == ["TorqueLimits[elbow]"], relaxed
    others = np.arange(arm.nv) != j  # every other joint's torque rows held, exactly
    assert np.all(tau[others] <= np.minimum(top, hi2)[others])
    assert np.all(tau[others] >= np.maximum(-top, lo2)[others])
    # each of the elbow's rows moved by at most the room reported (both constraints label
    # their rows "TorqueLimits[elbow]")
    room = relaxed["TorqueLimits[elbow]"]
    assert room > 0.0
    assert tau[j] - top[j] <= room + 1e-6 and lo2[j] - tau[j] <= room + 1e-6


def test_hold_returns_the_last_valid_torque_for_n_ticks_then_raises(arm):
    good = [wbqp.TorqueLimits(arm)]
    c = wbqp.CascadeQP(arm, paper_stack(), good, on_infeasible="hold", hold_ticks=3)
    q, v = arm.q0, np.zeros(arm.nv)
    with pytest.raises(wbqp.InfeasibleError):  # nothing valid to hold yet
        wbqp.CascadeQP(arm, paper_stack(), infeasible_limits(arm), on_infeasible="hold").compute(
            q, v
        )
    tau0 = c.compute(q, v)
    c.constraints[:] = infeasible_limits(arm)  # the limits tighten (e.g. a contact switch)
    c._fused = None  # the fused workspace packed the old limits; use the general path
    c.state.M, c.state.eta = np.zeros((arm.nv, arm.nv)), np.zeros(arm.nv)
    for k in (1, 2, 3):
        tau = c.compute(q, v)
        assert np.array_equal(tau, tau0) and c.last.held == k and "Infeasible" in c.last.error
        assert c.last.path == "held"
    with pytest.raises(wbqp.InfeasibleError):
        c.compute(q, v)


def test_bad_policies_are_refused(arm):
    with pytest.raises(wbqp.InvalidOptionError, match="raise', 'relax' or 'hold"):
        wbqp.CascadeQP(arm, paper_stack(), on_infeasible="ignore")
    with pytest.raises(wbqp.InvalidOptionError, match="hold_ticks"):
        wbqp.CascadeQP(arm, paper_stack(), on_infeasible="hold", hold_ticks=0)


def discrete_response_grows(k: float, b: float, dt: float) -> bool:
    """Step x'' = -k x - b x' with semi-implicit Euler for 2000 periods: does it blow up?"""
    x, v = 1.0, 0.0
    for _ in range(2000):
        v += dt * (-k * x - b * v)
        x += dt * v
    return abs(x) + abs(v) * dt > 10.0


@pytest.mark.parametrize("k, b", [(4e6, 10.0), (1e3, 2.1e3), (1e5, 900.0), (100.0, 20.0)])
def test_the_gain_check_agrees_with_a_stepped_spring_damper(arm, k, b):
    """A joint task with unit inertia is exactly k = K, b = B: the check's verdict is the
    stepped system's."""
    posture = wbqp.JointImpedance(K=k, B=b, inertia=None)
    msgs = wbqp.check_gains(arm, wbqp.Stack(posture), dt=1e-3, warn=False)
    assert bool(msgs) == discrete_response_grows(k, b, 1e-3)


def test_unstable_gains_warn_once_when_simulated(arm):
    stiff = wbqp.CartesianImpedance("por1", K=5e7, B=10.0)  # passive inertia: rates ~ K / m
    c = wbqp.ClosedForm(
        arm, wbqp.Stack(stiff, wbqp.CartesianImpedance("por2", K=20, B=25, axes="position"))
    )
    with pytest.warns(wbqp.WBQPWarning, match="por1:pose: K and B cannot be stable"):
        Simulator(arm, c, log_frames=[]).run(0.002)
    ok = wbqp.check_gains(arm, paper_stack(), dt=1e-3, warn=False)
    assert ok == []  # the paper's gains are fine at 1 kHz
    with pytest.raises(wbqp.InvalidTaskError, match="dt"):
        wbqp.check_gains(arm, paper_stack(), dt=0.0)


@given(
    eps=st.floats(1e-3, 0.5),
    lam=st.floats(1e-4, 0.5),
    s_max=st.floats(1e-3, 1e3),
    seed=st.integers(0, 2**31),
)
def test_the_damped_inverse_is_exact_above_its_threshold_and_bounded_below(eps, lam, s_max, seed):
    from wbqp._linalg import damped_inverse

    rng = np.random.default_rng(seed)
    s = s_max * np.concatenate([10 ** rng.uniform(-12, 0, 200), [eps * (1 - 1e-12), eps]])
    inv = damped_inverse(s, s_max, (eps, lam))
    above = s >= eps * s_max
    assert np.allclose(inv[above], 1.0 / s[above], rtol=1e-14)
    assert np.all(inv <= 1.0 / s * (1 + 1e-12))  # damping never amplifies
    bound = max(np.sqrt(2) / eps, 1 / (np.sqrt(2) * lam)) / s_max
    assert np.all(inv <= bound * (1 + 1e-12))
    assert abs(inv[-2] - inv[-1]) <= 1e-6 * inv[-1]  # continuous at the threshold


def test_damped_laws_stay_bounded_where_the_plain_ones_blow_up():
    """A nearly singular J1 (one singular value 1e-8): Eq. 18's accelerations grow like
    1 / sigma; with damping they stay bounded, and away from singularity nothing changes."""
    rng = np.random.default_rng(3)
    n = 7
    M = random_spd(rng, n, 10.0)
    U, _, Vt = np.linalg.svd(rng.standard_normal((3, n)), full_matrices=False)
    J1 = U @ np.diag([1.0, 0.5, 1e-8]) @ Vt
    J2 = rng.standard_normal((2, n))
    a1, a2 = rng.standard_normal(3), rng.standard_normal(2)
    plain = wbqp.laws.platt_dual_priority(M, J1, J2, a1, a2)
    damped = wbqp.laws.platt_dual_priority(M, J1, J2, a1, a2, damping=(0.05, 0.02))
    assert np.abs(plain).max() > 1e6
    assert np.abs(damped).max() < 1e3
    J1_ok = U @ np.diag([1.0, 0.5, 0.2]) @ Vt
    assert np.allclose(
        wbqp.laws.platt_dual_priority(M, J1_ok, J2, a1, a2, damping=(0.05, 0.02)),
        wbqp.laws.platt_dual_priority(M, J1_ok, J2, a1, a2),
        rtol=1e-12,
        atol=1e-12,
    )


def test_closed_form_damping_option_and_the_near_singular_flag(arm):
    cf = wbqp.ClosedForm(arm, paper_stack(), "platt", damping=(0.05, 0.02))
    assert cf._fused is None  # the damped law runs on the numpy path
    ref = wbqp.ClosedForm(arm, paper_stack(), "platt")
    q, v = arm.q0, np.zeros(arm.nv)
    assert np.allclose(cf.compute(q, v), ref.compute(q, v), rtol=1e-6, atol=1e-8)
    with pytest.raises(wbqp.InvalidOptionError, match="damping"):
        wbqp.ClosedForm(arm, paper_stack(), damping=(0.0, 0.1))
    # the cascade's reports: the paper's stack at q0 is well conditioned ...
    c = wbqp.CascadeQP(arm, paper_stack())
    c.compute(q, v)
    assert not any(lv.near_singular for lv in c.last.levels)
    # ... while two nearly coincident frames in one level are not
    import pinocchio as pin

    model = arm.model.copy()
    f = model.frames[model.getFrameId("por1")]
    model.addFrame(
        pin.Frame(
            "por1b", f.parentJoint, f.placement * pin.SE3(np.eye(3), np.full(3, 1e-7)), pin.OP_FRAME
        )
    )
    twin = wbqp.Robot(model, name="twin", q0=arm.q0)
    level = [
        wbqp.CartesianImpedance("por1", K=10, B=5, axes="position"),
        wbqp.CartesianImpedance("por1b", K=10, B=5, axes="position", name="b"),
    ]
    c = wbqp.CascadeQP(twin, wbqp.Stack(level, wbqp.JointImpedance(K=1.0, B=1.0)))
    c.compute(arm.q0 + 0.1, np.zeros(arm.nv))
    assert c.last.levels[0].near_singular and c.last.levels[0].sigma_ratio < 1e-3


def test_a_tick_time_limit_bounds_the_qp_levels(arm):
    from test_fused_tick import tight_limits

    with pytest.raises(wbqp.InvalidOptionError, match="time_limit_s"):
        wbqp.CascadeQP(arm, paper_stack(), time_limit_s=0.0)
    # a state whose level 1 and level 2 both need the backend
    rng = np.random.default_rng(5)
    found = None
    for _ in range(40):
        q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
        v = 0.5 * rng.standard_normal(arm.nv)
        c = wbqp.CascadeQP(arm, paper_stack(), tight_limits(arm, 3.0), "daqp", active_set=False)
        try:
            c.compute(q, v)
        except wbqp.WBQPError:
            continue
        lv = c.last.levels
        if lv[0].iterations and lv[1].iterations:
            found = (q, v)
            break
    assert found is not None
    q, v = found
    # a budget spent before level 1: a SolverError that says so, and no torque
    c = wbqp.CascadeQP(
        arm, paper_stack(), tight_limits(arm, 3.0), "daqp", active_set=False, time_limit_s=1e-12
    )
    with pytest.raises(wbqp.SolverError) as info:
        c.compute(q, v)
    assert info.value.status == "time limit" and info.value.level == 1
    # a budget that ends right after level 1's solve (the deadline moved into the past when
    # level 1's backend returns): the levels below keep level 1's solution, and say so
    c = wbqp.CascadeQP(
        arm, paper_stack(), tight_limits(arm, 3.0), "daqp", active_set=False, time_limit_s=1e3
    )
    c.compute(q, v)  # fills the tick's rows
    B, cw, breaks, tau_ext = c._rows
    C, lb, ub, labels = c._build.inequalities(c.constraints, tau_ext)
    first = c._qp.solvers[0]
    solve = first.solve

    def solve_then_expire(*args):
        out = solve(*args)
        c._qp.deadline = -1.0
        return out

    first.solve = solve_then_expire
    c._qp.deadline = float("inf")
    qdd, reports = c._qp.solve(B, cw, breaks, C, lb, ub, labels)
    assert reports[0].status == "solved" and reports[0].iterations > 0
    # after the deadline no backend runs: a lower level is certified without one, or keeps
    # the levels above's solution and says so
    for r in reports[1:]:
        assert r.iterations == 0
        assert "time limit" in r.status or "certified" in r.backend_status or not r.freedom
    assert any("time limit" in r.status for r in reports[1:])  # the branch ran
    Cq = C @ qdd
    assert np.all(Cq <= ub + 1e-6 * (1 + np.abs(ub))) and np.all(Cq >= lb - 1e-6 * (1 + np.abs(lb)))


@pytest.mark.parametrize("law", ["cascade-fused", "cascade-numpy", "platt"])
def test_a_ramped_target_change_keeps_the_torque_from_jumping(arm, law):
    """POR 2's reference moves 4 cm at t = 0.3 s: in one tick the torque jumps; ramped over
    200 ticks its change per tick stays an order of magnitude smaller, and the ramp ends on
    the new reference."""

    def run(ramp):
        stack = paper_stack(posture=True)
        if law == "platt":
            ctrl = wbqp.ClosedForm(arm, stack, "platt")
        else:
            ctrl = wbqp.CascadeQP(arm, stack, compiled=law == "cascade-fused")
        por2 = stack[1].tasks[0]
        goal = np.array([0.96, 1.016, 0.0]) + np.array([-0.03, 0.0, 0.025])
        log = Simulator(arm, ctrl, log_frames=[]).run(
            0.8, events=[(0.3, lambda: por2.set_target(goal, ramp_ticks=ramp))]
        )
        return log, por2, goal

    (jump, _, _), (smooth, task, goal) = run(0), run(200)
    i0 = int(0.29 / 1e-3)
    d_jump = np.abs(np.diff(jump.tau[i0:], axis=0)).max()
    d_smooth = np.abs(np.diff(smooth.tau[i0:], axis=0)).max()
    assert d_smooth < 0.1 * d_jump, (d_smooth, d_jump)
    assert task._ramp is None and np.allclose(task.target.translation, goal, atol=1e-12)


def test_ramp_ticks_must_be_a_whole_number(arm):
    t = wbqp.CartesianImpedance("por2", K=1, B=1, axes="position", target=[0.9, 1.0, 0.0])
    with pytest.raises(wbqp.InvalidTaskError, match="ramp_ticks"):
        t.set_target([0.9, 1.0, 0.1], ramp_ticks=-3)
    assert np.allclose(t.target.translation, [0.9, 1.0, 0.0])  # nothing applied


def test_a_joint_target_ramp_moves_a_tick_at_a_time(arm):
    posture = wbqp.JointImpedance(K=1.0, B=1.0, target=arm.q0)
    c = wbqp.CascadeQP(arm, wbqp.Stack(posture))
    q, v = arm.q0, np.zeros(arm.nv)
    c.compute(q, v)
    goal = arm.q0 + 0.2
    posture.set_target(goal, ramp_ticks=10)
    for _ in range(5):
        c.compute(q, v)
    assert np.allclose(posture.target, arm.q0 + 0.1, atol=1e-12)  # halfway after 5 of 10
    for _ in range(5):
        c.compute(q, v)
    assert np.allclose(posture.target, goal, atol=1e-12) and posture._ramp is None


def tightest_torque_scale(arm, a_max):
    """The smallest ``t`` with ``|M qdd + g| <= t |g|`` and ``|qdd| <= a_max`` at rest at q0:
    an independent linear program (SciPy's HiGHS)."""
    import pinocchio as pin
    from scipy.optimize import linprog

    data = arm.model.createData()
    g = pin.computeGeneralizedGravity(arm.model, data, arm.q0)
    M = pin.crba(arm.model, data, arm.q0)
    M = np.triu(M) + np.triu(M, 1).T
    n = arm.nv
    # variables (qdd, t): min t  s.t.  +-(M qdd + g) <= t |g|
    A = np.block([[M, -np.abs(g)[:, None]], [-M, -np.abs(g)[:, None]]])
    b = np.concatenate([-g, g])
    res = linprog(
        np.r_[np.zeros(n), 1.0], A_ub=A, b_ub=b, bounds=[(-a_max, a_max)] * n + [(0, None)]
    )
    assert res.status == 0
    return float(res.x[-1]), np.abs(g)


@pytest.mark.parametrize("solver", ["proxqp", "daqp", "osqp"])
@pytest.mark.parametrize("compiled", [True, False], ids=["fused", "numpy"])
def test_marginal_infeasibility_is_an_infeasible_error_and_marginal_feasibility_a_torque(
    arm, solver, compiled
):
    """Torque limits 1e-8 (relative) tighter than the tightest that an acceleration box allows
    are infeasible with every row giving way by far less than the 1e-6 relative tolerance:
    still an ``InfeasibleError`` naming the rows, never a ``SolverError``.  1e-6 looser, the
    cascade returns a torque inside every row."""
    t, g = tightest_torque_scale(arm, a_max=0.5)
    assert 0.05 < t < 0.999  # the box matters: below the gravity torque, not trivially
    for eps, feasible in ((-1e-8, False), (1e-6, True)):
        limits = [
            wbqp.TorqueLimits(arm, tau_max=t * (1 + eps) * g + 1e-300),
            wbqp.JointAccelerationLimits(arm, a_max=0.5),
        ]
        c = wbqp.CascadeQP(arm, paper_stack(), limits, solver=solver, compiled=compiled)
        if feasible:
            tau = c.compute(arm.q0, np.zeros(arm.nv))
            tau_max = t * (1 + eps) * g
            assert np.all(np.abs(tau) <= tau_max + 1e-6 * (1 + tau_max))
            assert np.all(np.abs(c.last.qdd) <= 0.5 * (1 + 1e-6))
        else:
            with pytest.raises(wbqp.InfeasibleError) as info:
                c.compute(arm.q0, np.zeros(arm.nv))
            assert info.value.conflicts and "marginally" in str(info.value)
            for row, slack in info.value.details.items():  # each row gives way very little
                assert slack < 1e-6 * (1 + 0.5 + g.max()), (row, slack)


def binding_states(arm, n, margin=3.0, seed=11):
    """States at which, under tight torque limits, some QP level needs its backend."""
    from test_fused_tick import tight_limits

    rng = np.random.default_rng(seed)
    found = []
    for _ in range(200):
        q = arm.q0 + 0.3 * rng.standard_normal(arm.nv)
        v = 0.5 * rng.standard_normal(arm.nv)
        c = wbqp.CascadeQP(arm, paper_stack(), tight_limits(arm, margin), "daqp", active_set=False)
        try:
            c.compute(q, v)
        except wbqp.WBQPError:
            continue
        if any(r.iterations for r in c.last.levels):
            found.append((q, v))
            if len(found) == n:
                break
    assert len(found) == n
    return found


def test_levels_without_an_optimality_certificate_are_flagged(arm, monkeypatch):
    """With the exact active-set step and the QP certificates switched off, a level that the
    backend solved against a row is reported ``certified=False`` (and in
    ``last.uncertified``), never as a proven optimum.  (Whether certified levels are
    optimal is ``test_fused_tick.test_constrained_levels_are_lexicographically_optimal``.)"""
    from test_fused_tick import tight_limits

    import wbqp.cascade.qp_levels as cascade

    states = binding_states(arm, 4)
    monkeypatch.setattr(cascade, "_exact_level", lambda y, *a, **k: (y, False))
    monkeypatch.setattr(cascade, "_vertex", lambda y0, C, *a, **k: (y0, False))
    monkeypatch.setattr(
        cascade, "_polish", lambda y, dual, y0, C, lo, hi, held=None: (y, C @ y, False)
    )
    flagged = 0
    for q, v in states:
        c = wbqp.CascadeQP(arm, paper_stack(), tight_limits(arm, 3.0), "daqp", active_set=False)
        c.compute(q, v)
        for r in c.last.levels:
            if not r.iterations:
                continue
            near = bool(r.active)
            # an answer held against a row with no certificate is never called optimal
            if near:
                assert not r.certified and r.name in c.last.uncertified
                flagged += 1
    assert flagged


def test_level_solver_time_counts_every_screening_round(arm, monkeypatch):
    """The QPs of a tick may run several screening rounds (rows join when a round's answer
    violates them): each level's ``time_s`` and ``iterations`` add them all up."""
    from test_fused_tick import tight_limits

    import wbqp.cascade.qp_levels as cascade

    monkeypatch.setattr(cascade, "SCREEN", 1e-12)  # screen hard: more rounds
    rounds: list[list[tuple[float, int]]] = []
    original = cascade.QPLevels.solve

    def spy(self, *args):
        qdd, reports = original(self, *args)
        rounds.append([(r.time_s, r.iterations) for r in reports])
        return qdd, reports

    monkeypatch.setattr(cascade.QPLevels, "solve", spy)
    several = 0
    for q, v in binding_states(arm, 6):
        rounds.clear()
        c = wbqp.CascadeQP(arm, paper_stack(), tight_limits(arm, 3.0), "daqp", active_set=False)
        c.compute(q, v)
        n = len(c.last.levels)
        total_t = [sum(r[k][0] for r in rounds if k < len(r)) for k in range(n)]
        total_i = [sum(r[k][1] for r in rounds if k < len(r)) for k in range(n)]
        assert [r.iterations for r in c.last.levels] == total_i
        np.testing.assert_allclose([r.time_s for r in c.last.levels], total_t, rtol=1e-12)
        several += len(rounds) > 1
    assert several  # (some tick ran more than one round)
