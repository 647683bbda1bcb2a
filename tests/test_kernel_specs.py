"""The kernel specs (``wbqp.kernel_specs``): which types the fused tick runs, looked up by
exact type, and what the packing reads of them (public attributes only).

The references here are the objects' own public attributes and a registry changed in the
test: the fused tick must follow the registry, and what it packs must be what the objects
show."""

from __future__ import annotations

import numpy as np
import pytest

import wbqp
from wbqp import _kernels as k
from wbqp import kernel_specs
from wbqp._fused_tick import supported

pytestmark = pytest.mark.filterwarnings("ignore::wbqp.errors.WBQPWarning")

SOLES = ("left_sole", "right_sole")

#: The shipped types with a fused form: (type, its kind, fixed base, whole body).
SHIPPED = [
    (wbqp.CartesianImpedance, "cartesian", True, True),
    (wbqp.JointImpedance, "joint", True, True),
    (wbqp.CenterOfMass, "center_of_mass", False, True),
    (wbqp.BaseOrientation, "cartesian", False, True),
    (wbqp.TorqueLimits, "torque_limits", True, True),
    (wbqp.JointPositionLimits, "position_box", True, True),
    (wbqp.JointVelocityLimits, "velocity_box", True, False),
    (wbqp.JointAccelerationLimits, "acceleration_box", True, False),
    (wbqp.SurfaceContact, "surface", False, True),
    (wbqp.PointContact, "point", False, True),
]


@pytest.fixture(scope="module")
def humanoid() -> wbqp.Robot:
    return wbqp.robots.load("humanoid")


def instances(arm: wbqp.Robot, humanoid: wbqp.Robot) -> list:
    """One bound object of every shipped type with a spec."""
    objs = [
        wbqp.CartesianImpedance("por1", K=10.0, B=2.0, axes="orientation"),
        wbqp.JointImpedance(K=1.0, B=0.5, inertia="passive"),
        wbqp.CenterOfMass(K=10.0, B=2.0),
        wbqp.BaseOrientation(K=10.0, B=2.0),
        wbqp.TorqueLimits(arm, tau_max=50.0),
        wbqp.JointPositionLimits(arm),
        wbqp.JointVelocityLimits(arm, v_max=2.0),
        wbqp.JointAccelerationLimits(arm, a_max=20.0),
        wbqp.SurfaceContact(SOLES[0], 0.1, 0.05),
        wbqp.PointContact(SOLES[1]),
    ]
    for o in objs:
        o.bind(humanoid if isinstance(o, (wbqp.BaseOrientation, wbqp.RigidContact)) else arm)
    return objs


def test_every_shipped_type_has_a_spec_and_a_subclass_has_none(arm, humanoid):
    assert {cls for cls, *_ in SHIPPED} == set(kernel_specs.kernel_types())
    for cls, kind, fixed_base, whole_body in SHIPPED:
        spec = wbqp.kernel_spec(cls)
        assert spec == wbqp.KernelSpec(kind, fixed_base=fixed_base, whole_body=whole_body)
        sub = type("Sub", (cls,), {})  # (may redefine its rows: it must declare its own)
        assert wbqp.kernel_spec(sub) is None
    assert wbqp.kernel_spec(wbqp.ContactForces) is None  # (no fused form: the numpy path)
    for obj in instances(arm, humanoid):
        spec = wbqp.kernel_spec(obj)
        assert spec is not None and spec.role in kernel_specs.ROLES
        assert spec.reads and not any(name.startswith("_") for name in spec.reads)
        assert set(spec.read(obj)) == set(spec.reads)  # every attribute the kind reads exists
        with pytest.raises(AttributeError):
            spec.kind = "joint"  # type: ignore[misc]  # (frozen)


def test_the_new_public_attributes_are_read_only(arm, humanoid):
    objs = {type(o): o for o in instances(arm, humanoid)}
    for cls, name in [
        (wbqp.CartesianImpedance, "omega_inv"),  # (None when passive: a desired inertia here)
        (wbqp.JointImpedance, "coordinates"),
        (wbqp.JointPositionLimits, "dofs"),
        (wbqp.JointPositionLimits, "q_indices"),
        (wbqp.PointContact, "force_rows"),
    ]:
        obj = objs[cls]
        if cls is wbqp.CartesianImpedance:
            obj = wbqp.CartesianImpedance("por1", K=1.0, B=1.0, inertia=np.eye(6))
        if cls is wbqp.JointImpedance:  # (all of them on a fixed base: a floating base's)
            obj = wbqp.JointImpedance()
            obj.bind(humanoid)
        value = getattr(obj, name)
        assert isinstance(value, np.ndarray) and not value.flags.writeable, (cls, name)
        with pytest.raises(ValueError, match="read-only"):
            value[0] = 0
    for cls, names in {
        wbqp.CartesianImpedance: ("axis_rows", "omega_inv", "version"),
        wbqp.JointImpedance: ("omega_inv", "coordinates", "passive", "version"),
        wbqp.TorqueLimits: ("labels",),
        wbqp.JointPositionLimits: ("dofs", "q_indices", "labels"),
        wbqp.PointContact: ("force_rows",),
        wbqp.SurfaceContact: ("force_rows",),
    }.items():
        for name in names:
            with pytest.raises(AttributeError):
                setattr(objs[cls], name, None)


def test_a_spec_names_a_known_kind_and_a_path():
    """Bad specs and declarations are ``InvalidOptionError``s, and a type that declares a
    kind whose parameters it lacks is an ``InvalidTaskError`` naming them (a review found
    raw ``AttributeError``s and ``ValueError``s)."""
    with pytest.raises(wbqp.InvalidOptionError, match="unknown kernel kind"):
        wbqp.KernelSpec("spline")
    with pytest.raises(wbqp.InvalidOptionError, match="fixed base, the whole body"):
        wbqp.KernelSpec("joint", fixed_base=False, whole_body=False)
    with pytest.raises(wbqp.InvalidOptionError, match="fixed_base must be True or False"):
        wbqp.KernelSpec("joint", fixed_base="x")  # type: ignore[arg-type]
    with pytest.raises(wbqp.InvalidOptionError, match="already has a kernel spec"):
        kernel_specs.declare_kernel(wbqp.KernelSpec("joint"))(wbqp.JointImpedance)
    with pytest.raises(wbqp.InvalidOptionError, match="takes a KernelSpec"):
        kernel_specs.declare_kernel(1)  # type: ignore[arg-type]

    class NoFrame:  # (declares the Cartesian kind without the Cartesian parameters)
        dim = 3

    with pytest.raises(wbqp.InvalidTaskError, match="it has no frame, axis_rows"):
        wbqp.KernelSpec("cartesian").read(NoFrame())


def test_the_registry_drives_supported(arm, monkeypatch):
    """supported() and the controllers follow the registry: a type removed from it runs on
    the numpy path, a subclass registered in it runs in the kernel."""

    class Plain(wbqp.CartesianImpedance):  # (the same rows as its parent)
        pass

    def stack(cls=wbqp.CartesianImpedance):
        return wbqp.Stack(cls("por1", K=45.0, B=25.0), wbqp.JointImpedance(K=1.0, B=1.0))

    limits = [wbqp.JointVelocityLimits(arm, v_max=2.0)]
    assert supported(stack(), limits, arm)
    assert not supported(stack(Plain), limits, arm)
    # a path the spec does not run on: the centre of mass on a fixed base
    assert not supported(wbqp.Stack(wbqp.CenterOfMass(K=1.0, B=1.0)), (), arm)
    # at most one set of torque limits
    torque = [wbqp.TorqueLimits(arm, tau_max=50.0), wbqp.TorqueLimits(arm, tau_max=60.0)]
    assert supported(stack(), torque[:1], arm) and not supported(stack(), torque, arm)
    # a task without a spec: its own rows() in the fixed base's fused tick, if allowed
    assert supported(stack(Plain), limits, arm, python_rows=True)
    robot = wbqp.robots.load("humanoid")
    assert not supported(wbqp.Stack(Plain("left_hand", K=1.0, B=1.0)), (), robot, (), True)

    q, v = arm.q0 + 0.1, np.full(arm.nv, 0.2)
    ref = wbqp.CascadeQP(arm, stack(), limits, compiled=False)
    ref.compute(q, v)
    monkeypatch.setitem(kernel_specs._REGISTRY, Plain, wbqp.KernelSpec("cartesian"))
    assert supported(stack(Plain), limits, arm)
    c = wbqp.CascadeQP(arm, stack(Plain), limits)
    tau = c.compute(q, v)
    assert c.last.path in ("compiled kernel", "compiled active set")
    assert np.abs(tau - ref.last.tau).max() < 1e-9 * (1.0 + np.abs(ref.last.tau).max())

    monkeypatch.delitem(kernel_specs._REGISTRY, wbqp.JointVelocityLimits)
    assert not supported(stack(), limits, arm)
    c = wbqp.CascadeQP(arm, stack(), limits)
    c.compute(q, v)
    assert c._fused is None and c.last.path == "numpy"


def _assert_tasks_packed(f, tasks) -> int:
    """The fused tick's task parameters against each task's public attributes; returns the
    number of tasks checked."""
    fw = f.view(k.F_TASK_WEIGHT_FACTOR)
    for t, task in enumerate(tasks):
        m = task.dim
        tab = f.table[t]
        assert tab[k.T_DIM] == m
        assert np.array_equal(f.view(k.F_TASK_K)[t, :m, :m], task.K)
        assert np.array_equal(f.view(k.F_TASK_B)[t, :m, :m], task.B)
        assert tab[k.T_PASSIVE_INERTIA] == task.passive
        if not task.passive:
            assert np.array_equal(f.view(k.F_TASK_OMEGA_INV)[t, :m, :m], task.omega_inv)
        W = task.W
        if isinstance(W, str):
            assert tab[k.T_WEIGHT_KIND] == k.W_PASSIVE
        elif np.array_equal(W, np.eye(m)):
            assert tab[k.T_WEIGHT_KIND] == k.W_IDENTITY
        else:  # F^T F = W
            assert tab[k.T_WEIGHT_KIND] == k.W_FIXED
            F = fw[t, :m, :m]
            assert np.abs(F.T @ F - W).max() < 1e-12 * (1.0 + np.abs(W).max())
        if isinstance(task, wbqp.CartesianImpedance):
            assert tab[k.T_KIND] == k.KIND_CARTESIAN
            assert tab[k.T_FIRST_AXIS] == task.axis_rows.start
            target = task.target
            assert np.array_equal(f.view(k.F_TASK_TARGET_POS)[t], target.translation)
            assert np.array_equal(f.view(k.F_TASK_TARGET_ROT)[t], target.rotation)
        else:
            assert tab[k.T_KIND] == k.KIND_JOINT
            assert np.array_equal(f.view(k.F_TASK_TARGET_Q)[t], task.target)
            cols = task.coordinates
            assert tab[k.T_FIRST_COLUMN] == (0 if cols is None else cols[0])
    return len(tasks)


def test_the_packed_parameters_equal_the_public_properties(arm):
    rng = np.random.default_rng(7)
    A = rng.standard_normal((arm.nv, arm.nv))
    tasks = [
        wbqp.CartesianImpedance("por1", K=[40.0, 50.0, 60.0], B=9.0, axes="position"),
        wbqp.CartesianImpedance(
            "por2", K=30.0, B=[4.0, 5.0, 6.0], axes="orientation", inertia=np.diag([2.0, 3, 4])
        ),
        wbqp.CartesianImpedance("por1", K=20.0, B=3.0, W="passive"),
        wbqp.JointImpedance(
            K=2.0, B=1.0, W=A @ A.T + 3.0 * np.eye(arm.nv), inertia=2.0 * np.eye(arm.nv)
        ),
    ]
    constraints = [
        wbqp.TorqueLimits(arm, tau_max=80.0, tau_min=-70.0),
        wbqp.JointVelocityLimits(arm, v_max=2.5, max_deceleration=40.0),
        wbqp.JointPositionLimits(arm, max_deceleration=12.0),
        wbqp.JointAccelerationLimits(arm, a_max=np.linspace(20.0, 30.0, arm.nv)),
    ]
    stack = wbqp.Stack(tasks[0], [tasks[1], tasks[2]], tasks[3])
    c = wbqp.CascadeQP(arm, stack, constraints)
    c.compute(arm.q0 + 0.05, np.full(arm.nv, 0.1))  # (latches the targets, packs)
    f = c._fused
    assert f is not None
    assert _assert_tasks_packed(f, tasks) == 4
    # the hard rows: torque limits on their coordinates, then each constraint's box rows
    torque, vel, pos, acc = constraints
    tmin, tmax = f.view(k.F_TAU_MIN), f.view(k.F_TAU_MAX)
    assert np.array_equal(tmin[torque.dofs], torque.tau_min)
    assert np.array_equal(tmax[torque.dofs], torque.tau_max)
    bi, bp = f.ib[f.ib[k.I_BOX_ROWS] :][: 3 * len(f.box)].reshape(-1, 3), f.view(k.F_BOX_PARAMS)
    n_v, n_p, n_a = len(vel.dofs), len(pos.dofs), len(acc.a_max)
    assert bi.shape[0] == n_v + n_p + n_a and n_p > 0
    rows_v, rows_p, rows_a = slice(0, n_v), slice(n_v, n_v + n_p), slice(n_v + n_p, None)
    assert np.all(bi[rows_v, 0] == k.BOX_VELOCITY)
    assert np.array_equal(bi[rows_v, 1], vel.dofs)
    assert np.array_equal(bp[rows_v, 0], vel.v_max)
    assert np.array_equal(bp[rows_v, 1], vel.max_deceleration)
    assert np.all(bp[rows_v, 3] == vel.dt)
    assert np.all(bi[rows_p, 0] == k.BOX_POSITION)
    assert np.array_equal(bi[rows_p, 1], pos.dofs)
    assert np.array_equal(bi[rows_p, 2], pos.q_indices)
    assert np.array_equal(bp[rows_p, 0], pos.q_min)
    assert np.array_equal(bp[rows_p, 1], pos.q_max)
    assert np.array_equal(bp[rows_p, 2], pos.max_deceleration[pos.dofs])
    assert np.all(bp[rows_p, 3] == pos.dt)
    assert np.all(bi[rows_a, 0] == k.BOX_ACCELERATION)
    assert np.array_equal(bp[rows_a, 0], acc.a_max)
    assert f.labels == [*torque.labels, *vel.labels, *pos.labels, *acc.labels]
    # a changed parameter is repacked at the next tick (the version moved)
    before = tasks[0].version
    tasks[0].K = 99.0
    assert tasks[0].version > before
    c.compute(arm.q0, np.zeros(arm.nv))
    assert _assert_tasks_packed(f, tasks) == 4


def test_the_whole_body_packs_the_public_properties(humanoid):
    robot = humanoid
    contacts = [wbqp.SurfaceContact(SOLES[0], 0.11, 0.06, kd=3.0), wbqp.PointContact(SOLES[1])]
    tasks = [
        wbqp.CenterOfMass(K=100.0, B=20.0, inertia=np.eye(3) * 50.0),
        wbqp.BaseOrientation(K=300.0, B=60.0, W="passive"),
        wbqp.CartesianImpedance("right_hand", K=10.0, B=5.0, axes="position"),
        wbqp.JointImpedance(K=1.0, B=2.0),
    ]
    constraints = [wbqp.TorqueLimits(robot), wbqp.JointPositionLimits(robot)]
    c = wbqp.CascadeQP(
        robot, wbqp.Stack(tasks[:2], tasks[2], tasks[3]), constraints, contacts=contacts
    )
    c.compute(robot.q0, np.zeros(robot.nv))
    wb = c._wb
    assert wb is not None
    assert _assert_tasks_packed(wb, tasks) == 4
    # joint tasks on a floating base: the actuated coordinates, their error from Python
    assert wb.table[3, k.T_FIRST_COLUMN] == robot.n_base
    for i, contact in enumerate(contacts):
        U = contact.force_rows
        slot, dim, rotate, _, nr = wb.ci[i]
        assert (slot, dim, nr) == (wb.slots[contact.frame], contact.dim, U.shape[0])
        assert rotate == isinstance(contact, wbqp.SurfaceContact)
        assert np.array_equal(wb.cU[i, :nr, :dim], U)
        assert wb.cf[i] == contact.kd
    # a surface contact's rows in its frame, turned into the world, are its rows()
    R = c.state.frame(SOLES[0]).pose.rotation
    F_world = contacts[0].force_rows @ np.kron(np.eye(2), R.T)
    assert np.abs(F_world - contacts[0].rows(c.state).F).max() < 1e-12


def test_the_reference_page_lists_the_registry():
    """docs/reference/controllers.md's table of the types that run compiled is the registry."""
    import re
    from pathlib import Path

    page = Path(__file__).resolve().parents[1] / "docs" / "reference" / "controllers.md"
    rows = re.findall(
        r"^\| `(\w+)` \| `(\w+)` \|\s*(yes)?\s*\|\s*(yes)?\s*\|$", page.read_text(), flags=re.M
    )
    table = {name: (kind, bool(fixed), bool(whole)) for name, kind, fixed, whole in rows}
    registry = {
        cls.__name__: (spec.kind, spec.fixed_base, spec.whole_body)
        for cls, spec in kernel_specs.kernel_types().items()
    }
    assert table == registry
