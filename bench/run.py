"""The wbqp benchmark: per-tick ``compute`` time along real trajectories, side by side.

    python bench/run.py            # full run (a few minutes), writes bench/results.md
    python bench/run.py --quick    # fewer ticks, for a smoke test

Every row replays the same recorded states (a closed-loop run of the scenario with the
paper's law), so each controller is timed on identical inputs: warm-up first, then
``--ticks`` calls with garbage collection disabled; the table gives the median and the
99th percentile and the worst tick.  Rows:

- wbqp: ``ClosedForm`` platt; ``CascadeQP`` with 2 levels, 3 levels (posture), and 3 levels
  plus torque, joint position and velocity limits, for each native solver; the last once
  more with the active sets off (``active_set=False``: the QPs on every tick where a limit
  binds); the humanoid (contacts, 3 or 4 levels, limits) along its scenario, and on the
  binding ticks of a run under a 30 N backward push (as shipped, regularised; unregularised;
  QPs only);
- the peer: PlaCo's ``DynamicsSolver`` on the same robot and targets (``bench/peer_placo.py``;
  skipped with a note when placo is not installed: ``pip install placo``);
- a naive cascade: ``qpsolvers.solve_qp`` per level in the full ``qdd`` space, with fresh
  matrices every tick and the earlier levels as equality constraints;
- the floor: pinocchio's ``computeAllTerms`` plus one warm-started dense ProxQP solve of the
  size of the 3-level problem with limits.

The machine is shared and noisy: compare ratios from one run, not numbers across runs.
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import proxsuite
import qpsolvers

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))


import wbqp  # noqa: E402
from wbqp._timing import time_calls  # noqa: E402
from wbqp.sim import Simulator  # noqa: E402

Row = dict[str, object]
#: per trajectory: (ticks with a binding row, who answered them, ticks)
ACTIVITY: dict[str, tuple[int, dict[str, int], int]] = {}
#: further lines for the results' header
NOTES: list[str] = []


def stack_for(robot: wbqp.Robot, levels: int, target2: np.ndarray) -> wbqp.Stack:
    t1 = wbqp.CartesianImpedance("por1", K=[45] * 3 + [10] * 3, B=[25] * 3 + [5] * 3)
    t2 = wbqp.CartesianImpedance("por2", K=20, B=25, axes="position", W="passive", target=target2)
    tasks = [t1, t2] + ([wbqp.JointImpedance(K=1.0, B=2.0, target=robot.q0)] if levels == 3 else [])
    return wbqp.Stack(*tasks)


def limits(robot: wbqp.Robot, tau_max: np.ndarray | None = None) -> list[wbqp.Constraint]:
    return [
        wbqp.TorqueLimits(robot, tau_max=tau_max),
        wbqp.JointPositionLimits(robot, dt=1e-3, max_deceleration=50.0),
        wbqp.JointVelocityLimits(robot, dt=1e-3),
    ]


def trajectory(
    robot: wbqp.Robot, target2: np.ndarray, ticks: int, tau_max: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """States of a closed-loop run: the paper's law (Eq. 18), or with ``tau_max`` the cascade
    under those torque limits (a run where the limits bind)."""
    stack = stack_for(robot, 3, target2)
    if tau_max is None:
        ctrl: wbqp.Controller = wbqp.ClosedForm(robot, stack, "platt")
    else:
        ctrl = wbqp.CascadeQP(robot, stack, limits(robot, tau_max), "daqp")
    log = Simulator(robot, ctrl, log_frames=[]).run((ticks - 1) * 1e-3)
    return log.q, log.v


def count_binding(
    label: str,
    robot: wbqp.Robot,
    stack: wbqp.Stack,
    constraints: list[wbqp.Constraint],
    Q: np.ndarray,
    V: np.ndarray,
) -> np.ndarray:
    """How often a limit binds along a trajectory, and which path answered those ticks (the
    compiled active set, the exact active set, or the QPs).  Returns the binding ticks."""
    return probe_binding(label, wbqp.CascadeQP(robot, stack, constraints), Q, V)


def answered_by(last: wbqp.CascadeReport) -> str:
    """Which path answered a binding tick: its first level's backend status, without detail."""
    return last.levels[0].backend_status.split(" (")[0]


def probe_binding(label: str, probe: wbqp.CascadeQP, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Run ``probe`` along the states; record (in ``ACTIVITY`` and ``NOTES``) how many ticks
    bind, who answered them, and how many ended degraded or uncertified.  Returns the binding
    ticks."""
    binding: list[int] = []
    paths: dict[str, int] = {}
    degraded = uncertified = 0
    for i, (q, v) in enumerate(zip(Q, V, strict=True)):
        probe.compute(q, v)
        last = probe.last
        if last is not None and last.active:
            binding.append(i)
            path = answered_by(last)
            paths[path] = paths.get(path, 0) + 1
            degraded += last.degraded
            uncertified += bool(last.uncertified) and not last.degraded
    ACTIVITY[label] = (len(binding), paths, len(Q))
    if binding:
        NOTES.append(
            f"{label}: of the {len(binding)} binding ticks, {degraded} end with a lower level "
            f"unsolved (`last.degraded`) and {uncertified} more with a level solved but not "
            "certified optimal (`last.uncertified`)."
        )
    print(f"  {label}: a row binds on {len(binding)} of {len(Q)} ticks; answered by {paths}")
    return np.array(binding, dtype=int)


def bench_tight(ticks: int, warmup: int, solvers: list[str]) -> list[Row]:
    """The arm under the scenario's tight torque limits (``|g(q0)| + 0.6 N m``), along a
    closed-loop run of the cascade under them: the limits bind on most ticks."""
    arm = wbqp.robots.load("bifurcated")
    target2 = np.array(wbqp.scenarios.TARGET2)
    tau_max = wbqp.scenarios.tight_torque_limits(arm)
    Q, V = trajectory(arm, target2, ticks + warmup, tau_max)
    N = len(Q)
    label = "bifurcated, tight limits"
    bind = count_binding(label, arm, stack_for(arm, 3, target2), limits(arm, tau_max), Q, V)
    rows: list[Row] = []
    # every tick of the run, then only the ticks where a limit binds (cycled in order)
    subsets = [("", np.arange(N))] + ([(", binding ticks only", bind)] if bind.size else [])
    for suffix, idx in subsets:
        for solver in [*solvers, "daqp, QPs only"]:
            c = wbqp.CascadeQP(
                arm,
                stack_for(arm, 3, target2),
                limits(arm, tau_max),
                solver.split(",")[0],
                active_set="QPs only" not in solver,
            )

            def tick(i: int, c: wbqp.CascadeQP = c, idx: np.ndarray = idx) -> None:
                j = idx[i % len(idx)]
                c.compute(Q[j], V[j])

            group = "wbqp-qp" if "QPs only" in solver else "wbqp-tight"
            label_row = f"CascadeQP 3 levels + limits [{solver}]{suffix}"
            rows.append(summarise(label, label_row, group, time_calls(tick, ticks, warmup)))
    return rows


def summarise(robot: str, label: str, group: str, ts: np.ndarray) -> Row:
    """One table row (median and p99 in microseconds), also printed as it is measured."""
    row: Row = {
        "robot": robot,
        "controller": label,
        "group": group,
        "median": float(np.median(ts)),
        "p99": float(np.percentile(ts, 99)),
        "worst": float(ts.max()),
    }
    print(
        f"  {robot:<13} {label:<44} median {row['median']:9.1f} us   p99 {row['p99']:9.1f} us"
        f"   worst {row['worst']:9.1f} us",
        flush=True,
    )
    return row


class NaiveCascade:
    """What a first attempt looks like: one ``qpsolvers.solve_qp`` per level, fresh matrices,
    the full qdd space, earlier levels as equality constraints, torque limits as rows."""

    def __init__(self, robot: wbqp.Robot, stack: wbqp.Stack, tau_max: np.ndarray) -> None:
        self.ctrl = wbqp.CascadeQP(robot, stack)  # only for its task rows and model quantities
        self.tau_max = tau_max

    def compute(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        c = self.ctrl
        c._begin(q, v, None)
        s = c.state
        n = len(v)
        G = np.vstack([s.M, -s.M])
        h = np.concatenate([self.tau_max - s.eta, self.tau_max + s.eta])
        A_eq, b_eq = np.zeros((0, n)), np.zeros(0)
        x = np.zeros(n)
        for rows in c.level_rows({}):
            P = rows.J.T @ rows.W @ rows.J + 1e-6 * np.eye(n)
            qv = -rows.J.T @ rows.W @ rows.a
            x = qpsolvers.solve_qp(
                P,
                qv,
                G,
                h,
                A_eq if len(b_eq) else None,
                b_eq if len(b_eq) else None,
                solver="proxqp",
            )
            if x is None:
                raise RuntimeError("naive cascade: no solution")
            A_eq = np.vstack([A_eq, rows.J])
            b_eq = np.concatenate([b_eq, rows.J @ x])
        return s.M @ x + s.eta


class Floor:
    """pinocchio's computeAllTerms and one warm-started dense ProxQP solve of size (n, m)."""

    def __init__(self, robot: wbqp.Robot, m: int) -> None:
        self.model, self.data = robot.model, robot.model.createData()
        n = robot.nv
        self.qp = proxsuite.proxqp.dense.QP(n, 0, m)
        rng = np.random.default_rng(0)
        self.C = rng.standard_normal((m, n))
        self.H = np.eye(n)
        self.qp.settings.initial_guess = (
            proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        )
        self.lo, self.hi = -np.ones(m), np.ones(m)
        self.qp.init(self.H, np.zeros(n), None, None, self.C, self.lo, self.hi)

    def compute(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        pin.computeAllTerms(self.model, self.data, q, v)
        g = np.array(self.data.nle)
        self.qp.update(H=self.H, g=g, C=self.C, l=self.lo, u=self.hi)
        self.qp.solve()
        return self.qp.results.x


def bench_robot(
    name: str,
    robot: wbqp.Robot,
    target2: np.ndarray,
    ticks: int,
    warmup: int,
    solvers: list[str],
    with_peers: bool,
) -> list[Row]:
    Q, V = trajectory(robot, target2, ticks + warmup)
    N = len(Q)
    rows: list[Row] = []
    count_binding(name, robot, stack_for(robot, 3, target2), limits(robot), Q, V)

    def add(label: str, ctrl: object, group: str) -> None:
        ts = time_calls(lambda i: ctrl.compute(Q[i % N], V[i % N]), ticks, warmup)  # type: ignore[attr-defined]
        rows.append(summarise(name, label, group, ts))

    add("ClosedForm platt", wbqp.ClosedForm(robot, stack_for(robot, 3, target2), "platt"), "wbqp")
    for solver in solvers:
        add(
            f"CascadeQP 2 levels [{solver}]",
            wbqp.CascadeQP(robot, stack_for(robot, 2, target2), solver=solver),
            "wbqp",
        )
        add(
            f"CascadeQP 3 levels [{solver}]",
            wbqp.CascadeQP(robot, stack_for(robot, 3, target2), solver=solver),
            "wbqp",
        )
        add(
            f"CascadeQP 3 levels + limits [{solver}]",
            wbqp.CascadeQP(robot, stack_for(robot, 3, target2), limits(robot), solver=solver),
            "wbqp-limits",
        )
    # the same stack and limits with the active-set shortcut off: every binding tick
    # solves the levels as QPs (what a tick costs when the shortcut cannot certify)
    add(
        "CascadeQP 3 levels + limits [daqp, QPs only]",
        wbqp.CascadeQP(
            robot, stack_for(robot, 3, target2), limits(robot), "daqp", active_set=False
        ),
        "wbqp-qp",
    )
    if with_peers:
        add(
            "naive cascade (qpsolvers, fresh matrices)",
            NaiveCascade(robot, stack_for(robot, 3, target2), robot.effort_limit),
            "naive",
        )
        m = 3 * robot.nv  # torque, position and velocity rows
        add("floor (computeAllTerms + 1 dense QP)", Floor(robot, m), "floor")
    return rows


#: the humanoid's binding trajectory: a 30 N push on the right hand along -x (backward) for
#: 0.5 s, at the edge of the scenario's tested envelope (its soles' rows bind for ~0.3 s)
HUMANOID_BINDING_PUSH = (1.0, 1.5, [-30.0, 0.0, 0.0])


def bench_humanoid(ticks: int, warmup: int, solvers: list[str]) -> list[Row]:
    """The humanoid standing on both feet (``wbqp.scenarios.humanoid``): contacts, then 3 or
    4 levels, torque and joint position limits, regularised on binding ticks as the scenario
    ships; timed along the scenario's own recorded trajectory (the reach and the push
    included, where no row binds), and on the binding ticks of a second run, under a 30 N
    backward push (``HUMANOID_BINDING_PUSH``)."""
    duration = (ticks + warmup) * 1e-3
    sc = wbqp.scenarios.humanoid(duration=duration)
    log = sc.run()
    Q, V = log.q, log.v
    N = len(Q)
    pushed = wbqp.scenarios.humanoid(duration=duration, push=HUMANOID_BINDING_PUSH).run()
    Qb, Vb = pushed.q, pushed.v
    rows: list[Row] = []

    def fresh(levels: int, solver: str, **kw: object) -> wbqp.CascadeQP:
        s = wbqp.scenarios.humanoid(duration=0.0, solver=solver, reach=False)
        left = s.tasks["left_hand"]
        left.set_target(sc.tasks["left_hand"].target)  # the reach's end
        stack = wbqp.Stack(*[lvl.tasks for lvl in s.stack.levels[:levels]])
        c = s.controller
        settings: dict[str, object] = {"regularization": c.regularization, **kw}
        if not settings.get("active_set", True):
            settings["regularization"] = None  # (the QPs solve the unregularised levels)
        return wbqp.CascadeQP(
            s.robot, stack, c.constraints, solver=solver, contacts=s.contacts, **settings
        )  # type: ignore[arg-type]

    probe_binding("humanoid, contacts + 4 levels + limits", fresh(4, "daqp"), Q, V)
    label = "humanoid, 30 N backward push, contacts + 4 levels + limits"
    bind = probe_binding(label, fresh(4, "daqp"), Qb, Vb)
    for solver in solvers:
        for levels in (3, 4):
            c = fresh(levels, solver)
            ts = time_calls(lambda i, c=c: c.compute(Q[i % N], V[i % N]), ticks, warmup)
            label = f"CascadeQP contacts + {levels} levels + limits [{solver}]"
            rows.append(summarise("humanoid", label, "wbqp-limits", ts))
    if bind.size:  # the binding ticks alone (up to milliseconds each: fewer calls)
        variants = [(s, {}) for s in solvers] + [
            ("daqp, unregularised", {"regularization": None}),
            ("daqp, QPs only", {"active_set": False}),
        ]
        for name, kw in variants:
            c = fresh(4, name.split(",")[0], **kw)
            c.compute(Qb[0], Vb[0])  # its targets latched where the run started, as the probe's
            ts = time_calls(
                lambda i, c=c: c.compute(Qb[bind[i % bind.size]], Vb[bind[i % bind.size]]),
                max(300, ticks // 5),
                min(warmup, 30),
            )
            label = f"CascadeQP contacts + 4 levels + limits [{name}], 30 N push, binding ticks"
            rows.append(summarise("humanoid", label, "wbqp-qp", ts))
    try:  # the peer on the same robot and trajectory (see bench/peer_placo.py)
        from peer_placo import PlacoHumanoidPeer
    except ImportError:
        pass
    else:
        peer = PlacoHumanoidPeer(str(sc.robot.urdf_path), sc.q0)

        def step(i: int) -> None:
            peer.set_state(Q[i % N], V[i % N])
            peer.step()

        label = "PlaCo DynamicsSolver (hard contacts, CoM, pelvis; soft hands, posture; torques)"
        rows.append(summarise("humanoid", label, "peer", time_calls(step, ticks, warmup)))
    m = 2 * sc.robot.nv + 34  # torque and position rows, two contact wrench cones
    floor = Floor(sc.robot, m)
    ts = time_calls(lambda i: floor.compute(Q[i % N], V[i % N]), ticks, warmup)
    rows.append(summarise("humanoid", "floor (computeAllTerms + 1 dense QP)", "floor", ts))
    return rows


def replay_times(call: object, idx: np.ndarray, n: int, warmup: int) -> np.ndarray:
    """Time ``call(j)`` (returning a prepare-then-time pair) over the recorded ticks ``idx``,
    cycled in order: ``call(j)`` sets the tick's state and targets untimed and returns the
    timed ``compute``."""

    def tick(i: int) -> None:
        timed = call(idx[i % len(idx)])  # type: ignore[operator]
        timed()

    import gc
    import time

    for i in range(warmup):
        tick(i)
    out = np.empty(n)
    gc.collect()
    gc.disable()
    try:
        for i in range(n):
            j = idx[i % len(idx)]
            timed = call(j)  # type: ignore[operator]
            t0 = time.perf_counter()
            timed()
            out[i] = time.perf_counter() - t0
    finally:
        gc.enable()
    return out * 1e6


def record(sc: object, duration: float, target: object) -> tuple[np.ndarray, np.ndarray, list]:
    """One closed-loop run of a scenario with its own cascade: the states and, per tick, the
    target of ``target`` (the task the scenario's events move) as the controller saw it."""
    targets: list = []

    def observe(t: float, q: np.ndarray) -> None:
        T = target.target  # type: ignore[attr-defined]
        targets.append(T.copy() if hasattr(T, "copy") else T)

    log = sc.run(duration, observer=observe, progress=False)  # type: ignore[attr-defined]
    return log.q, log.v, targets


def profile_summary(label: str, fn: object, top: int = 12) -> None:
    """A cProfile of ``fn()`` (its top entries by cumulative time) into ``PROFILES``."""
    import cProfile
    import io
    import pstats

    prof = cProfile.Profile()
    prof.enable()
    fn()  # type: ignore[operator]
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    lines = [ln for ln in buf.getvalue().splitlines() if ln.strip()]
    start = next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("ncalls"))
    PROFILES.append((label, lines[start : start + top + 1]))


#: (row label, cProfile lines) of the slowest rows
PROFILES: list[tuple[str, list[str]]] = []


def same_target(a: object, b: object) -> bool:
    """Whether two recorded targets (poses or points) are equal."""
    ha = a.homogeneous if isinstance(a, pin.SE3) else np.asarray(a)
    hb = b.homogeneous if isinstance(b, pin.SE3) else np.asarray(b)
    return bool(np.array_equal(ha, hb))


def bench_real(name: str, ticks: int, warmup: int, solvers: list[str], quick: bool) -> list[Row]:
    """A real robot's closed loop (``"panda"`` or ``"talos"``): record it once with the
    scenario's cascade, then time ``compute`` along the same states (and the targets the
    run's events set) for wbqp, every tick and the binding ticks only, and PlaCo."""
    rows: list[Row] = []
    if name == "panda":
        duration = 4.5 if not quick else 1.5
        sc = wbqp.scenarios.panda(duration=duration)
        task_of = lambda s: s.por1  # noqa: E731
    else:
        # (quick: past the left shoulder's stop, 0.9 s in, so that rows bind)
        duration = 3.0 if not quick else 1.2
        sc = wbqp.scenarios.talos(duration=duration)
        task_of = lambda s: s.tasks["left_hand"]  # noqa: E731
    Q, V, targets = record(sc, duration, task_of(sc))
    N = len(Q)

    def fresh(solver: str) -> tuple[wbqp.CascadeQP, object]:
        if name == "panda":
            s = wbqp.scenarios.panda(duration=0.0, solver=solver)
        else:
            s = wbqp.scenarios.talos(duration=0.0, solver=solver, push=None, reach=None)
        c = s.controller
        c.compute(Q[0], V[0])  # its targets latched where the run started
        return c, task_of(s)  # type: ignore[return-value]

    def calls(c: wbqp.CascadeQP, task: object) -> object:
        last: list[int] = []  # (the tick whose target the task has: set only when it changes,
        # as the closed loop did; a set target is repacked by the next, timed, compute)

        def call(j: int) -> object:
            if not last or not same_target(targets[last[0]], targets[j]):
                task.set_target(targets[j])  # type: ignore[attr-defined]
                last[:] = [j]
            return lambda: c.compute(Q[j], V[j])

        return call

    probe, ptask = fresh("daqp")
    binding: list[int] = []
    paths: dict[str, int] = {}
    degraded = uncertified = 0
    for j in range(N):
        calls(probe, ptask)(j)()  # type: ignore[operator]
        last = probe.last
        if last is not None and last.active:
            binding.append(j)
            path = answered_by(last)
            paths[path] = paths.get(path, 0) + 1
            degraded += last.degraded
            uncertified += bool(last.uncertified) and not last.degraded
    label = f"{name}, closed loop"
    ACTIVITY[label] = (len(binding), paths, N)
    NOTES.append(
        f"{label}: of the {len(binding)} binding ticks, {degraded} end with a lower level "
        f"unsolved (`last.degraded`) and {uncertified} more with a level solved but not "
        "certified optimal (`last.uncertified`); every one went to: "
        + (", ".join(f"{p} {k}" for p, k in paths.items()) or "none")
        + "."
    )
    print(f"  {label}: a row binds on {len(binding)} of {N} ticks; answered by {paths}")
    bind = np.array(binding, dtype=int)
    subsets = [("all ticks", np.arange(N))] + ([("binding ticks only", bind)] if bind.size else [])
    stack = "3 levels + limits" if name == "panda" else "contacts + 4 levels + limits"
    slowest: tuple[float, str, object] = (0.0, "", None)
    for suffix, idx in subsets:
        for solver in solvers:
            c, task = fresh(solver)
            n = ticks if suffix == "all ticks" else max(100, min(ticks, 3 * idx.size))
            ts = replay_times(calls(c, task), idx, n, min(warmup, len(idx)))
            row_label = f"CascadeQP {stack} [{solver}], {suffix}"
            rows.append(summarise(name, row_label, "wbqp-real", ts))
            if float(np.median(ts)) > slowest[0]:
                slowest = (float(np.median(ts)), row_label, (calls(c, task), idx))
    if slowest[2] is not None:
        call, idx = slowest[2]  # type: ignore[misc]
        profile_summary(
            f"{name}: {slowest[1]}",
            lambda: [call(j)() for j in idx[: min(len(idx), 300)]],  # type: ignore[operator]
        )
    rows += placo_real(name, sc, Q, V, targets, subsets, ticks, warmup)
    return rows


def placo_real(
    name: str,
    sc: object,
    Q: np.ndarray,
    V: np.ndarray,
    targets: list,
    subsets: list[tuple[str, np.ndarray]],
    ticks: int,
    warmup: int,
) -> list[Row]:
    """PlaCo's rows on the same recorded states and targets (``bench/peer_placo.py``)."""
    try:
        from peer_placo import PlacoPandaPeer, PlacoTalosPeer
    except ImportError:
        return []
    rows: list[Row] = []
    if name == "panda":
        full = wbqp.robots.load("panda")
        peer: object = PlacoPandaPeer(
            str(full.urdf_path),
            sc.robot.q0,  # type: ignore[attr-defined]
            max_deceleration=wbqp.scenarios.PANDA_DECELERATION,
        )

        def call(j: int) -> object:
            peer.set_target(targets[j].homogeneous)  # type: ignore[attr-defined]
            peer.set_state(Q[j], V[j])  # type: ignore[attr-defined]
            return peer.step  # type: ignore[attr-defined]

        label = "PlaCo DynamicsSolver (hand weighted 1e3, soft elbow, posture; limits)"
    else:
        full = wbqp.robots.load("talos")
        robot = sc.robot  # type: ignore[attr-defined]
        joints = [robot.model.names[j] for j in range(2, robot.model.njoints)]
        q0_full = full.q0.copy()
        for g in ("gripper_left_joint", "gripper_right_joint"):
            q0_full[full.model.joints[full.model.getJointId(g)].idx_q] = (
                wbqp.scenarios.TALOS_GRIPPERS
            )
        sole = wbqp.scenarios.TALOS_SOLE
        peer = PlacoTalosPeer(
            str(full.urdf_path),
            q0_full,
            joints,
            sole_size=(2 * sole[0], 2 * sole[1]),
            reach=wbqp.scenarios.TALOS_REACH,
        )

        def call(j: int) -> object:
            peer.set_left_target(np.asarray(targets[j].translation))  # type: ignore[attr-defined]
            peer.set_state(Q[j], V[j])  # type: ignore[attr-defined]
            return peer.step  # type: ignore[attr-defined]

        label = "PlaCo DynamicsSolver (hard contacts, CoM, pelvis; soft hands, posture; limits)"
    for suffix, idx in subsets:
        n = ticks if suffix == "all ticks" else max(100, min(ticks, 3 * idx.size))
        ts = replay_times(call, idx, n, min(warmup, len(idx)))
        rows.append(summarise(name, f"{label}, {suffix}", "peer-real", ts))
    fails = getattr(peer, "failures", 0)
    NOTES.append(f"{name}: PlaCo's QP failed (no success flag) on {fails} of the timed calls.")
    return rows


def placo_rows(ticks: int, warmup: int) -> tuple[list[Row], str]:
    try:
        from peer_placo import PlacoPeer
    except ImportError as exc:
        return [], f"PlaCo not measured: {exc} (pip install placo)"
    arm = wbqp.robots.load("bifurcated")
    Q, V = trajectory(arm, np.array(wbqp.scenarios.TARGET2), ticks + warmup)
    peer = PlacoPeer(str(arm.urdf_path), arm.q0, dt=1e-3, torque_limits=True)
    N = len(Q)

    def step(i: int) -> None:
        peer.set_state(Q[i % N], V[i % N])
        peer.step()

    label = "PlaCo DynamicsSolver (hard POR1, soft POR2, torque limits)"
    row = summarise("bifurcated", label, "peer", time_calls(step, ticks, warmup))
    from importlib.metadata import PackageNotFoundError, version

    try:
        placo_version = version("placo")
    except PackageNotFoundError:
        placo_version = "?"
    return [row], f"PlaCo {placo_version}"


def machine() -> str:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    import numpy

    return (
        f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy "
        f"{numpy.__version__}, pinocchio {pin.__version__}, proxsuite "
        f"{getattr(proxsuite, '__version__', '?')}"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ticks", type=int, default=3000, help="timed calls per row (default 3000)")
    p.add_argument("--warmup", type=int, default=300)
    p.add_argument("--quick", action="store_true", help="at most 300 ticks, the arm only")
    p.add_argument("--out", type=Path, default=HERE / "results.md")
    args = p.parse_args(argv)
    ticks = min(args.ticks, 300) if args.quick else args.ticks
    solvers = wbqp.solvers.native_solvers()
    arm = wbqp.robots.load("bifurcated")
    print(f"machine: {machine()}")
    rows = bench_robot(
        "bifurcated",
        arm,
        np.array(wbqp.scenarios.TARGET2),
        ticks,
        args.warmup,
        solvers,
        with_peers=True,
    )
    peer, peer_note = placo_rows(ticks, args.warmup)
    rows += peer
    rows += bench_tight(ticks, args.warmup, solvers)
    for name in ("panda", "talos"):
        rows += bench_real(name, ticks, args.warmup, solvers, args.quick)
    if not args.quick:
        rows += bench_humanoid(ticks, args.warmup, solvers)
    write(args.out, rows, peer_note, ticks)
    print(f"wrote {args.out}")
    return 0


def write(path: Path, rows: list[Row], peer_note: str, ticks: int) -> None:
    def find(robot: str, label: str) -> Row | None:
        return next((r for r in rows if r["robot"] == robot and r["controller"] == label), None)

    lines = [
        "# wbqp benchmark results",
        "",
        f"Machine: {machine()}. {peer_note}.",
        f"Each row: {ticks} timed `compute` calls along one recorded closed-loop trajectory of the",
        "scenario (1 ms ticks), after warm-up, garbage collection disabled. Times in microseconds.",
        "Written by `python bench/run.py`; compare ratios within this file only.",
        "",
        *[
            f"- {label}: a row binds on {b} of {n} ticks of the trajectory"
            + (
                "; answered by: " + ", ".join(f"{path} {k}" for path, k in paths.items())
                if paths
                else ""
            )
            + "."
            for label, (b, paths, n) in ACTIVITY.items()
        ],
        *[f"- {note}" for note in NOTES],
        "",
        "| robot | controller | median (us) | p99 (us) | worst (us) | p99 / median |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['robot']} | {r['controller']} | {r['median']:.1f} | {r['p99']:.1f} | "
            f"{r['worst']:.1f} | {r['p99'] / r['median']:.2f} |"
        )
    lines += ["", "## Ratios (same run)", ""]

    def peer_of(robot: str) -> Row | None:
        return next((r for r in rows if r["robot"] == robot and r["group"] == "peer"), None)

    for robot in sorted({str(r["robot"]) for r in rows}):
        naive = find(robot, "naive cascade (qpsolvers, fresh matrices)")
        floor = find(robot, "floor (computeAllTerms + 1 dense QP)")
        placo = peer_of("bifurcated" if robot.startswith("bifurcated") else robot)
        for r in rows:
            if r["robot"] != robot or r["group"] not in ("wbqp-limits", "wbqp-tight"):
                continue
            parts = [f"- {robot}, {r['controller']}:"]
            if placo is not None:
                parts.append(f"wbqp / PlaCo = {r['median'] / placo['median']:.2f}")
            if floor is not None:
                parts.append(f"wbqp / floor = {r['median'] / floor['median']:.1f}")
            if naive is not None:
                parts.append(f"naive / wbqp = {naive['median'] / r['median']:.2f}")
            lines.append(" ".join(parts))
    for r in rows:  # the real robots: wbqp beside PlaCo on the same ticks
        if r["group"] != "wbqp-real":
            continue
        suffix = str(r["controller"]).rsplit(", ", 1)[-1]
        peer = next(
            (
                p
                for p in rows
                if p["robot"] == r["robot"]
                and p["group"] == "peer-real"
                and str(p["controller"]).endswith(suffix)
            ),
            None,
        )
        if peer is not None:
            lines.append(
                f"- {r['robot']}, {r['controller']}: wbqp / PlaCo = "
                f"{r['median'] / peer['median']:.2f} (median), p99 {r['p99'] / 1000:.2f} ms"
            )
    for label, prof in PROFILES:
        lines += [
            "",
            f"## Where the time goes: {label}",
            "",
            "cProfile, top entries by own time:",
            "",
            "```",
            *prof,
            "```",
        ]
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
