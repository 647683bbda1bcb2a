"""Fuzzing: random robots, stacks, gains, weights, limits, states and loads.

``compute`` either returns a finite torque that meets every hard constraint (checked here,
after the solve, from the constraints' own rows) or raises a ``wbqp.WBQPError``; never NaN,
never another exception.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_robot, random_se3, random_spd
from hypothesis import given, settings
from hypothesis import strategies as st

import wbqp

# random states are often outside the joint limits: the warning is expected there
pytestmark = pytest.mark.filterwarnings("ignore::wbqp.errors.WBQPWarning")


def random_setup(seed: int, n: int, branches: int):
    rng = np.random.default_rng(seed)
    robot = random_robot(seed, n_joints=n, n_branches=branches, frames=3)
    frames = [f for f in ("tip0", "tip1", "tip2") if f in robot.frames]

    def cart(frame):
        axes = ["pose", "position", "orientation"][rng.integers(3)]
        m = 6 if axes == "pose" else 3
        gain = [rng.uniform(0, 300), rng.uniform(0, 300, m), random_spd(rng, m, 100.0)]
        return wbqp.CartesianImpedance(
            frame,
            K=gain[rng.integers(3)],
            B=rng.uniform(0, 50, m),
            axes=axes,
            inertia="passive" if rng.uniform() < 0.6 else random_spd(rng, m, 20.0),
            W=[None, "passive", random_spd(rng, m, 1e3)][rng.integers(3)],
            target=None if rng.uniform() < 0.5 else random_se3(rng),
        )

    levels: list = []
    for _ in range(rng.integers(1, 4)):
        k = rng.integers(1, 3)
        levels.append([cart(frames[rng.integers(len(frames))]) for _ in range(k)])
    if rng.uniform() < 0.7:
        levels.append(
            wbqp.JointImpedance(
                K=rng.uniform(0, 20),
                B=rng.uniform(0, 10),
                inertia=[None, "passive"][rng.integers(2)],
                target=rng.uniform(-2, 2, robot.nq),
            )
        )
    # a task may appear once: rebuild duplicates-free levels
    stack = wbqp.Stack(*levels)
    constraints: list = []
    if rng.uniform() < 0.7:
        constraints.append(wbqp.TorqueLimits(robot, tau_max=rng.uniform(1, 300, robot.nv)))
    if rng.uniform() < 0.5:
        constraints.append(
            wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=rng.uniform(1, 100))
        )
    if rng.uniform() < 0.5:
        constraints.append(wbqp.JointVelocityLimits(robot, dt=1e-3, v_max=rng.uniform(0.5, 5)))
    if rng.uniform() < 0.3:
        constraints.append(wbqp.JointAccelerationLimits(robot, a_max=rng.uniform(1, 500)))
    q = rng.uniform(-3, 3, robot.nq)  # may be outside the joint limits
    v = rng.uniform(-4, 4, robot.nv)
    wrenches = {frames[0]: rng.normal(0, 20, 6)} if rng.uniform() < 0.4 else None
    return robot, stack, constraints, q, v, wrenches


def check_answer(c: wbqp.CascadeQP, tau: np.ndarray) -> None:
    """The torque is finite, is ``M qdd + eta - tau_ext`` at the reported ``qdd`` (up to the
    reported ``last.clipped``, the change that put it exactly inside its limits), meets every
    torque limit exactly, and ``qdd`` meets every hard row to 1e-6 (relative)."""
    assert np.all(np.isfinite(tau))
    last = c.last
    assert last is not None and np.all(np.isfinite(last.qdd))
    st_ = c.state
    gap = np.abs(tau - (st_.M @ last.qdd + st_.eta - c.tau_ext))
    assert gap.max() <= last.clipped + 1e-9 * (1 + np.abs(tau).max()), (gap.max(), last.clipped)
    for con in c.constraints:
        if isinstance(con, wbqp.TorqueLimits):
            t = tau[con.dofs]
            assert np.all(t <= con.tau_max) and np.all(t >= con.tau_min)
    C, lb, ub, _ = c._build.inequalities(c.constraints, c.tau_ext)
    if C.shape[0]:
        Cq = C @ last.qdd
        viol = np.maximum((Cq - ub) / (1 + np.abs(ub)), (lb - Cq) / (1 + np.abs(lb)))
        assert viol.max() <= 1e-6


def assert_infeasible(c: wbqp.CascadeQP, exc: wbqp.InfeasibleError) -> None:
    """An InfeasibleError is right: the tick's hard rows have no common point (SciPy's LP on
    ``c.problem()``'s rows, no wbqp code), unless the error says the infeasibility is marginal
    (a least violation below the LP's tolerance)."""
    from scipy.optimize import linprog

    h = c.problem()
    up, low = h.ub < 1e299, h.lb > -1e299
    res = linprog(
        np.zeros(h.nx),
        A_ub=np.vstack([h.C[up], -h.C[low]]),
        b_ub=np.concatenate([h.ub[up], -h.lb[low]]),
        bounds=[(None, None)] * h.nx,
    )
    assert res.status == 2 or "marginally" in str(exc), (res.status, str(exc))


#: the statuses of a binding tick answered by an active set (the compiled one, the whole
#: body's, the exact one); any other status is a QP backend's
ACTIVE_SETS = ("compiled active set", "active set,", "exact active set", "regularised active set")


def fuzz_ticks(
    seed: int, n: int, branches: int, compiled: bool, solver: str = "daqp", ticks: int = 2
) -> list[tuple[str, float, float]]:
    """One random setup, ``ticks`` ticks at its state (the second runs warm: targets latched,
    active set reused).  Each tick's torque is checked (:func:`check_answer`), each
    InfeasibleError too (:func:`assert_infeasible`); any other exception than a WBQPError
    fails.  Returns per tick ``(outcome, last.restored, last.clipped)``, the outcome
    ``"torque"`` (``"torque, binding"`` when a row bound and an active set answered,
    ``"torque, QPs"`` when the QP backends did) or the error's class name."""
    robot, stack, constraints, q, v, wrenches = random_setup(seed, n, branches)
    c = wbqp.CascadeQP(robot, stack, constraints, solver=solver, compiled=compiled)
    out = []
    for _ in range(ticks):
        try:
            tau = c.compute(q, v, wrenches)
        except wbqp.InfeasibleError as exc:
            assert_infeasible(c, exc)
            out.append(("InfeasibleError", 0.0, 0.0))
            continue
        except wbqp.WBQPError as exc:
            out.append((type(exc).__name__, 0.0, 0.0))
            continue
        check_answer(c, tau)
        last = c.last
        outcome = "torque"
        if last.active:
            status = last.levels[0].backend_status
            outcome = "torque, binding" if status.startswith(ACTIVE_SETS) else "torque, QPs"
        out.append((outcome, last.restored, last.clipped))
    return out


def census_case(k: int) -> tuple[int, int, int, bool]:
    """The ``k``-th case of a seeded sweep: ``(seed, n, branches, compiled)``, drawn from a
    Generator seeded with ``k`` (bench/fuzz_census.py uses the same cases)."""
    rng = np.random.default_rng(k)
    n, branches, compiled = int(rng.integers(3, 31)), int(rng.integers(1, 4)), bool(rng.integers(2))
    return 10_000 + k, n, branches, compiled


@settings(max_examples=150)
@given(
    seed=st.integers(0, 2**31),
    n=st.integers(3, 30),
    branches=st.integers(1, 3),
    compiled=st.booleans(),
)
def test_compute_returns_a_valid_torque_or_a_wbqp_error(seed, n, branches, compiled):
    """(How many such draws really return a torque: the seeded sweep below.)"""
    fuzz_ticks(seed, n, branches, compiled)


def test_a_seeded_fuzz_sweep_checks_enough_torques():
    """The property above on 300 fixed cases (600 ticks), with floors on the torques really
    checked and on those where a hard row bound; every InfeasibleError is confirmed by an LP,
    and no SolverError occurs (the README's census: 0)."""
    counts: dict[str, int] = {}
    for k in range(300):
        for outcome, _, _ in fuzz_ticks(*census_case(k)):
            counts[outcome] = counts.get(outcome, 0) + 1
    print(f"\n{counts}")
    torques = sum(counts.get(k, 0) for k in ("torque", "torque, binding", "torque, QPs"))
    # every binding tick is answered by the active sets (the QPs are the fallback of a level
    # that exhausts its working-set changes: none here)
    assert counts.get("torque, QPs", 0) == 0, counts
    # (520 torques, 462 of them binding, 80 InfeasibleError when written)
    assert torques >= 450, counts
    assert counts.get("torque, binding", 0) >= 400, counts
    assert counts.get("SolverError", 0) == 0, counts
    assert torques + counts.get("InfeasibleError", 0) == 600, counts


def closed_forms_case(seed: int, n: int) -> tuple[int, int]:
    """Every law on one random tree with two tips: ``(torques checked, WBQPErrors)``."""
    rng = np.random.default_rng(seed)
    robot = random_robot(seed, n_joints=n, n_branches=2, frames=2)
    frames = [f for f in ("tip0", "tip1") if f in robot.frames]
    assert len(frames) == 2, (seed, n)  # (two branches: two tips, from 2 joints on)
    t1 = wbqp.CartesianImpedance(frames[0], K=rng.uniform(0, 100), B=rng.uniform(0, 30))
    t2 = wbqp.CartesianImpedance(
        frames[1], K=rng.uniform(0, 100), B=rng.uniform(0, 30), axes="position", W="passive"
    )
    q, v = rng.uniform(-3, 3, robot.nq), rng.uniform(-3, 3, robot.nv)
    checked = raised = 0
    for law in wbqp.LAWS:
        cf = wbqp.ClosedForm(
            robot,
            wbqp.Stack(
                wbqp.CartesianImpedance(frames[0], K=t1.K, B=t1.B),
                wbqp.CartesianImpedance(frames[1], K=t2.K, B=t2.B, axes="position", W="passive"),
                wbqp.JointImpedance(K=1.0, B=1.0),
            ),
            law,
        )
        try:
            tau = cf.compute(q, v, {frames[0]: rng.normal(0, 5, 6)})
        except wbqp.WBQPError:
            raised += 1
            continue
        assert np.all(np.isfinite(tau))
        checked += 1
    return checked, raised


@settings(max_examples=60)
@given(seed=st.integers(0, 2**31), n=st.integers(3, 20))
def test_closed_forms_return_finite_torques_or_a_wbqp_error(seed, n):
    closed_forms_case(seed, n)


def test_a_seeded_closed_form_sweep_checks_enough_torques():
    """The property above on 100 fixed trees (400 law evaluations), with a floor."""
    checked = raised = 0
    for k in range(100):
        rng = np.random.default_rng(k)
        a, b = closed_forms_case(20_000 + k, int(rng.integers(3, 21)))
        checked, raised = checked + a, raised + b
    print(f"\n{checked} finite torques, {raised} WBQPErrors")
    assert checked >= 360, (checked, raised)  # (400 of 400 when written)


@pytest.mark.parametrize(
    "k, scale, options",
    [
        (467, 1.0, {"on_infeasible": "relax", "solver": "osqp", "active_set": False}),
        (418, 0.01, {"on_infeasible": "relax"}),
    ],
)
def test_relaxed_ticks_keep_every_torque_limit_they_did_not_relax(k, scale, options):
    """After ``on_infeasible="relax"`` the torque meets every torque limit that
    ``last.relaxed`` does not name, exactly: rows are checked relative to their own bound
    (``tau_max - eta``), which with a large gravity torque left 1e-5 to 1e-4 N m outside
    (two cases found by an adversarial review)."""
    rng = np.random.default_rng(k)
    n, branches = int(rng.integers(3, 20)), int(rng.integers(1, 4))
    robot, stack, constraints, q, v, wrenches = random_setup(50_000 + k, n, branches)
    constraints = [
        wbqp.TorqueLimits(robot, tau_max=x.tau_max * scale)
        if isinstance(x, wbqp.TorqueLimits)
        else x
        for x in constraints
    ]
    if not any(isinstance(x, wbqp.TorqueLimits) for x in constraints):
        constraints.append(wbqp.TorqueLimits(robot, tau_max=rng.uniform(1, 300, robot.nv) * scale))
    c = wbqp.CascadeQP(robot, stack, constraints, **options)
    tau = c.compute(q, v, wrenches)
    assert c.last.path == "relaxed"
    names = robot.dof_names
    checked = 0
    for con in c.constraints:
        if isinstance(con, wbqp.TorqueLimits):
            for i, d in enumerate(con.dofs):
                if f"TorqueLimits[{names[d]}]" not in c.last.relaxed:
                    assert con.tau_min[i] <= tau[d] <= con.tau_max[i], names[d]
                    checked += 1
    assert checked >= 3
