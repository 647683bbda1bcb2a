"""PlaCo peer for the regrasp benchmark: one ``placo.DynamicsSolver`` step on wbqp's scenario.

Checked against PlaCo 0.10.2 (PyPI ``placo``, which pins ``pin==3.8.0``).

The PlaCo problem (one QP over ``qdd`` (16,), no contacts):

* robot: ``placo.RobotWrapper(urdf, Flags.ignore_collisions)``; PlaCo always adds a free-flyer
  root, so ``nq = 17``, ``nv = 16``; the floating base is held at identity with zero velocity.
* ``mask_fbase(True)``: adds the hard constraint ``qdd[0:6] == 0`` and *drops*
  ``tau[0:6] == 0``, so the base wrench is free and the arm behaves as fixed-base (the
  actuated block of ``M`` and of ``g`` equals ``pinocchio.buildModelFromUrdf``'s).
* ``tau = M(q) qdd + h(q, v)`` (``nonLinearEffects``; ``solver.damping = 0``).
* POR 1 frame task, **hard** (6 equalities), target its pose at ``q0``: position ``kp = 45``,
  orientation ``kp = 10``.
* POR 2 position task, **soft**, weight 1, target ``target2``, ``kp = 20``.
* joints (posture) task, **soft**, weight 1e-3, target ``q0``, ``kp = 1``.
* damping: PlaCo's critical damping on every task (``kd < 0``, the default:
  ``kd = 2 sqrt(kp)`` i.e. 13.4, 6.3, 8.9 and 2).  PlaCo's gains are acceleration-level
  (``a_des = kp e + kd de``), not wbqp's force-level impedances, so the numbers are
  "comparable", not identical, to wbqp's ``K``/``B``.
* torque limits ``|tau[6:]| <= model.effortLimit[6:]``, i.e. the URDF ``effort`` values,
  read by ``enable_torque_limits(True)``.
* PlaCo's built-in torque regularisation: ``tau[6:] == 0`` soft with ``torque_cost = 1e-3``
  (its default, left unchanged).

Per control tick (:meth:`PlacoPeer.step`): ``robot.update_kinematics()`` (forward kinematics,
joint Jacobians and their time variation from ``state.q``/``state.qd``; the solver itself
recomputes ``M`` and ``h`` but NOT the frame placements/Jacobians), then
``solver.solve(False)``.  ``solve(True)`` would also integrate ``state`` by ``dt``; this peer
never does, so repeated steps are from the same state and the timing is one step from the
state given by :meth:`PlacoPeer.set_state`.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
import placo


def without_meshes(urdf_path: str) -> str:
    """A copy of the URDF without its ``<visual>`` and ``<collision>`` elements (PlaCo cannot
    resolve ``package://`` meshes; the dynamics need neither): the copy's path."""
    text = Path(urdf_path).read_text()
    text = re.sub(r"<(visual|collision)\b.*?</\1>", "", text, flags=re.S)
    out = Path(tempfile.gettempdir()) / f"wbqp-placo-{Path(urdf_path).stem}.urdf"
    out.write_text(text)
    return str(out)


#: Actuated joints in wbqp's (pinocchio's fixed-base) order.
JOINTS: tuple[str, ...] = (
    "shoulder_yaw",
    "shoulder_pitch",
    "shoulder_roll",
    "elbow",
    "wrist_pitch",
    "wrist_yaw",
    "finger1_joint1",
    "finger1_joint2",
    "finger2_joint1",
    "finger2_joint2",
)


class PlacoPeer:
    """PlaCo's ``DynamicsSolver`` set up as wbqp's regrasp scenario (see the module docstring)."""

    def __init__(
        self,
        urdf_path: str,
        q0: np.ndarray,
        target2: tuple[float, float, float] = (0.96, 1.016, 0.0),
        dt: float = 1e-3,
        torque_limits: bool = True,
    ) -> None:
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (len(JOINTS),):
            raise ValueError(f"q0 must have shape ({len(JOINTS)},), got {q0.shape}")
        self.robot = placo.RobotWrapper(urdf_path, placo.Flags.ignore_collisions)
        if tuple(self.robot.joint_names()) != JOINTS:
            raise ValueError(f"unexpected joints {self.robot.joint_names()}")
        # Index maps into PlaCo's state vectors (free-flyer first: 7 in q, 6 in v).
        self._iq = np.array([self.robot.get_joint_offset(j) for j in JOINTS])
        self._iv = np.array([self.robot.get_joint_v_offset(j) for j in JOINTS])
        self._q = np.zeros(self.robot.model.nq)
        self._q[6] = 1.0  # identity quaternion (x, y, z, w)
        self._v = np.zeros(self.robot.model.nv)

        self.solver = placo.DynamicsSolver(self.robot)
        self.solver.mask_fbase(True)
        self.solver.enable_torque_limits(torque_limits)
        self.solver.dt = dt

        self.set_state(q0, np.zeros(len(JOINTS)))
        self.robot.update_kinematics()
        self.por1 = self.solver.add_frame_task("por1", self.robot.get_T_world_frame("por1"))
        self.por1.configure("por1", "hard", 1.0, 1.0)
        self.por1.position().kp = 45.0
        self.por1.orientation().kp = 10.0
        self.por2 = self.solver.add_position_task("por2", np.asarray(target2, dtype=float))
        self.por2.configure("por2", "soft", 1.0)
        self.por2.kp = 20.0
        self.posture = self.solver.add_joints_task()
        self.posture.set_joints({j: float(v) for j, v in zip(JOINTS, q0, strict=True)})
        self.posture.configure("posture", "soft", 1e-3)
        self.posture.kp = 1.0
        # kd stays at PlaCo's default (< 0): critical damping 2 sqrt(kp) on every task.

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Write joint positions/velocities (10,) into PlaCo's state (base: identity, at rest)."""
        self._q[self._iq] = q
        self._v[self._iv] = v
        self.robot.state.q = self._q
        self.robot.state.qd = self._v

    def step(self) -> np.ndarray:
        """One control step from the current state; returns the 10 joint torques (wbqp order)."""
        self.robot.update_kinematics()
        result = self.solver.solve(False)  # False: do not integrate the state
        if not result.success:
            raise RuntimeError("PlaCo DynamicsSolver: QP failed")
        return np.asarray(result.tau)[self._iv]


class PlacoHumanoidPeer:
    """PlaCo's ``DynamicsSolver`` on wbqp's humanoid standing scenario: one QP over ``qdd``,
    the contact wrenches and ``tau``.

    * robot: the same URDF; PlaCo's free flyer and joint order equal wbqp's model's, so
      wbqp's ``q`` and ``v`` are PlaCo's state as they are.
    * contacts: a planar (6D) contact under each sole (``length`` x ``width`` of the sole,
      friction ``mu``), each on a hard frame task holding the sole where it is.
    * hard: the centre of mass (a CoM task) and the pelvis orientation, the first level of
      wbqp's stack.
    * soft (weights, not priorities: PlaCo has two levels): the right hand's pose (weight 1),
      the left hand's position (0.1), the posture (1e-3).
    * torque limits on the joints (the URDF's efforts), PlaCo's torque regularisation.

    PlaCo's gains are acceleration-level (``a = kp e + kd de``, critical damping by default),
    not wbqp's impedances: the problem is the same size and shape, not the same law.
    """

    def __init__(
        self,
        urdf_path: str,
        q0: np.ndarray,
        soles: tuple[str, str] = ("left_sole", "right_sole"),
        sole_size: tuple[float, float] = (0.22, 0.12),
        mu: float = 0.9,
        dt: float = 1e-3,
        base: str = "pelvis",
        hands: tuple[str, str] = ("left_hand", "right_hand"),
        reach: tuple[float, float, float] = (0.06, -0.08, 0.12),
    ) -> None:
        self.robot = placo.RobotWrapper(urdf_path, placo.Flags.ignore_collisions)
        self.robot.state.q = np.asarray(q0, dtype=float).copy()
        self.robot.state.qd = np.zeros(self.robot.model.nv)
        self.robot.update_kinematics()
        self.solver = placo.DynamicsSolver(self.robot)
        self.solver.enable_torque_limits(True)
        self.solver.dt = dt
        self.contacts = []
        for sole in soles:
            task = self.solver.add_frame_task(sole, self.robot.get_T_world_frame(sole))
            task.configure(sole, "hard", 1.0, 1.0)
            contact = self.solver.add_planar_contact(task)
            contact.length, contact.width = sole_size
            contact.mu = mu
            self.contacts.append(contact)
        self.com = self.solver.add_com_task(self.robot.com_world())
        self.com.configure("com", "hard", 1.0)
        self.com.kp = 50.0
        pelvis = self.robot.get_T_world_frame(base)[:3, :3]
        self.base = self.solver.add_orientation_task(base, pelvis)
        self.base.configure("pelvis", "hard", 1.0)
        self.base.kp = 50.0
        left_hand, right_hand = hands
        self.right = self.solver.add_frame_task(
            right_hand, self.robot.get_T_world_frame(right_hand)
        )
        self.right.configure("right_hand", "soft", 1.0, 1.0)
        self.right.position().kp = 100.0
        self.right.orientation().kp = 25.0
        goal = self.robot.get_T_world_frame(left_hand)[:3, 3] + np.array(reach)
        self.left = self.solver.add_position_task(left_hand, goal)
        self.left.configure("left_hand", "soft", 0.1)
        self.left.kp = 25.0
        self.posture = self.solver.add_joints_task()
        names = list(self.robot.joint_names())
        self.posture.set_joints({n: float(q0[self.robot.get_joint_offset(n)]) for n in names})
        self.posture.configure("posture", "soft", 1e-3)
        self.posture.kp = 1.0

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """wbqp's state as PlaCo's (the same coordinates)."""
        self.robot.state.q = q
        self.robot.state.qd = v

    def step(self) -> np.ndarray:
        """One control step from the current state: the torques (nv, base rows zero)."""
        self.robot.update_kinematics()
        result = self.solver.solve(False)
        if not result.success:
            raise RuntimeError("PlaCo DynamicsSolver: QP failed")
        return np.asarray(result.tau)


class PlacoPandaPeer:
    """PlaCo's ``DynamicsSolver`` on wbqp's Panda scenario (``wbqp.scenarios.panda``).

    * robot: the full URDF (9 joints; PlaCo's free flyer masked, as :class:`PlacoPeer`);
      the fingers, which wbqp's scenario locks, held by a **hard** joints task at their
      locked opening (so ``qdd`` of the fingers is zero at rest, as wbqp's rigid hand).
    * the hand's frame task (wbqp's level 1), position ``kp = 400``, orientation ``kp = 40``,
      **soft** with weight 1e3: PlaCo has no levels below "hard", and a hard task is an
      equality.  When a target jumps, that equality asks for more than the halved torques
      (or the joint limits) allow and the QP has no solution: as a hard task it failed on
      591 of the 1,501 ticks of the quick run (182 with the torque limits off), from the
      first jump on.  wbqp's level 1 minimises its residual under the limits instead; a
      soft task weighted 1e3 over the elbow is PlaCo's nearest equivalent (0 failures);
    * soft: the elbow (``panda_link4``) position, weight 1, ``kp = 50`` (level 2); the arm's
      posture, weight 1e-3, ``kp = 25`` (level 3);
    * torque limits at ``torque_fraction`` of the URDF's efforts (``set_torque_limit``),
      joint position and velocity limits (PlaCo's own formulations), torque regularisation;
      the braking its position limits count on (``qdd_safe``, 1 rad/s^2 by default) set to
      wbqp's (``max_deceleration``, ``wbqp.scenarios.PANDA_DECELERATION``).  PlaCo's velocity
      rows (``|v + dt qdd| <= v_max``) have no cap on the correction of a joint already too
      fast; wbqp's recorded states stay within ``v_max``, so they need none.

    Acceleration-level gains with PlaCo's critical damping, as the other peers.
    """

    ARM = tuple(f"panda_joint{i}" for i in range(1, 8))
    FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

    def __init__(
        self,
        urdf_path: str,
        q0: np.ndarray,
        fingers: float = 0.02,
        torque_fraction: float = 0.5,
        dt: float = 1e-3,
        max_deceleration: float = 5.0,
    ) -> None:
        self.robot = placo.RobotWrapper(without_meshes(urdf_path), placo.Flags.ignore_collisions)
        self._iq = np.array([self.robot.get_joint_offset(j) for j in self.ARM])
        self._iv = np.array([self.robot.get_joint_v_offset(j) for j in self.ARM])
        self._q = np.zeros(self.robot.model.nq)
        self._q[6] = 1.0
        for j in self.FINGERS:
            self._q[self.robot.get_joint_offset(j)] = fingers
        self._v = np.zeros(self.robot.model.nv)
        for j in self.ARM + self.FINGERS:
            eff = float(self.robot.model.effortLimit[self.robot.get_joint_v_offset(j)])
            self.robot.set_torque_limit(j, torque_fraction * eff)
        self.solver = placo.DynamicsSolver(self.robot)
        self.solver.mask_fbase(True)
        self.solver.enable_torque_limits(True)
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(True)
        for j in self.ARM:
            self.solver.set_qdd_safe(j, max_deceleration)
        self.solver.dt = dt
        self.set_state(q0, np.zeros(len(self.ARM)))
        self.robot.update_kinematics()
        self.hand = self.solver.add_frame_task(
            "panda_hand", self.robot.get_T_world_frame("panda_hand")
        )
        self.hand.configure("hand", "soft", 1e3, 1e3)
        self.hand.position().kp = 400.0
        self.hand.orientation().kp = 40.0
        elbow0 = self.robot.get_T_world_frame("panda_link4")[:3, 3].copy()
        self.elbow = self.solver.add_position_task("panda_link4", elbow0)
        self.elbow.configure("elbow", "soft", 1.0)
        self.elbow.kp = 50.0
        self.hold = self.solver.add_joints_task()
        self.hold.set_joints({j: fingers for j in self.FINGERS})
        self.hold.configure("fingers", "hard", 1.0)
        self.posture = self.solver.add_joints_task()
        self.posture.set_joints({j: float(x) for j, x in zip(self.ARM, q0, strict=True)})
        self.posture.configure("posture", "soft", 1e-3)
        self.posture.kp = 25.0

    def set_target(self, T: np.ndarray) -> None:
        """The hand's target (4x4 world pose)."""
        self.hand.T_world_frame = T

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """wbqp's arm state (7,) into PlaCo's (fingers at their opening, at rest)."""
        self._q[self._iq] = q
        self._v[self._iv] = v
        self.robot.state.q = self._q
        self.robot.state.qd = self._v

    failures = 0  # ticks whose QP failed (counted, not raised: the bench reports them)

    def step(self) -> np.ndarray:
        """One control step from the current state: the 7 arm torques."""
        self.robot.update_kinematics()
        result = self.solver.solve(False)
        if not result.success:
            self.failures += 1
            return np.zeros(len(self._iv))
        return np.asarray(result.tau)[self._iv]


class PlacoTalosPeer(PlacoHumanoidPeer):
    """PlaCo's ``DynamicsSolver`` on wbqp's Talos scenario (``wbqp.scenarios.talos``): the
    humanoid peer's problem (:class:`PlacoHumanoidPeer`) on Talos's URDF, its soles
    (``left_sole_link``, ``right_sole_link``, wbqp's sole rectangle), its hands
    (``gripper_*_base_link``) and pelvis (``base_link``), plus joint position limits; the
    grippers, which wbqp's scenario locks, held by a hard joints task at their opening.
    The position limits' braking (PlaCo's ``qdd_safe``) is wbqp's (``max_deceleration``,
    30 rad/s^2 in ``wbqp.scenarios.talos``).  wbqp's state (grippers removed) is mapped into
    PlaCo's full one.
    """

    GRIPPERS = ("gripper_left_joint", "gripper_right_joint")

    def __init__(
        self,
        urdf_path: str,
        q0_full: np.ndarray,
        wbqp_joints: list[str],
        gripper: float = -0.5,
        sole_size: tuple[float, float] = (0.2, 0.12),
        dt: float = 1e-3,
        reach: tuple[float, float, float] = (0.0, -0.25, 0.0),
        max_deceleration: float = 30.0,
    ) -> None:
        super().__init__(
            without_meshes(urdf_path),
            q0_full,
            soles=("left_sole_link", "right_sole_link"),
            sole_size=sole_size,
            mu=0.7,
            dt=dt,
            base="base_link",
            hands=("gripper_left_base_link", "gripper_right_base_link"),
            reach=reach,
        )
        self.solver.enable_joint_limits(True)
        for j in wbqp_joints:
            self.solver.set_qdd_safe(j, max_deceleration)
        self.hold = self.solver.add_joints_task()
        self.hold.set_joints({j: gripper for j in self.GRIPPERS})
        self.hold.configure("grippers", "hard", 1.0)
        self._q = np.asarray(q0_full, dtype=float).copy()
        self._v = np.zeros(self.robot.model.nv)
        iq = [0, 1, 2, 3, 4, 5, 6]
        iv = [0, 1, 2, 3, 4, 5]
        for j in wbqp_joints:
            iq.append(self.robot.get_joint_offset(j))
            iv.append(self.robot.get_joint_v_offset(j))
        self._iq, self._iv = np.array(iq), np.array(iv)

    failures = 0  # ticks whose QP failed (counted, not raised: the bench reports them)

    def step(self) -> np.ndarray:
        """One control step from the current state: the torques (nv, base rows zero)."""
        self.robot.update_kinematics()
        result = self.solver.solve(False)
        if not result.success:
            self.failures += 1
            return np.zeros(self.robot.model.nv)
        return np.asarray(result.tau)

    def set_left_target(self, p: np.ndarray) -> None:
        """The left hand's target (world position, m)."""
        self.left.target_world = p

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """wbqp's state (grippers locked) into PlaCo's (grippers at their opening, at rest)."""
        self._q[self._iq] = q
        self._v[self._iv] = v
        self.robot.state.q = self._q
        self.robot.state.qd = self._v


if __name__ == "__main__":
    import gc
    import time
    from importlib.metadata import version
    from pathlib import Path

    import pinocchio as pin

    urdf = str(Path(__file__).resolve().parents[1] / "robots" / "bifurcated" / "bifurcated.urdf")
    q0 = np.array([0.214, 1.705, 0.648, 1.548, -0.332, 0.65, 0.5, -0.9, -0.5, 0.9])
    peer = PlacoPeer(urdf, q0)
    peer.set_state(q0, np.zeros(10))
    tau0 = peer.step()

    n = 2000
    times = np.empty(n)
    gc.disable()
    try:
        for k in range(n):
            t = time.perf_counter()
            peer.step()
            times[k] = time.perf_counter() - t
    finally:
        gc.enable()
    us = times * 1e6
    print(
        f"placo {version('placo')} (pinocchio {pin.__version__}): {n} steps, "
        f"median {np.median(us):.1f} us, p99 {np.percentile(us, 99):.1f} us"
    )

    model = pin.buildModelFromUrdf(urdf)
    g = pin.computeGeneralizedGravity(model, model.createData(), q0)
    print(f"{'joint':16s} {'placo tau':>10s} {'gravity g':>10s}")
    for name, a, b in zip(JOINTS, tau0, g, strict=True):
        print(f"{name:16s} {a:10.3f} {b:10.3f}")
    print(f"max |tau - g| = {np.max(np.abs(tau0 - g)):.3f} N m")
