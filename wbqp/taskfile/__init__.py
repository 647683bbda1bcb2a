"""Task-stack files: a robot, priority levels of tasks, hard constraints and run settings in TOML.

Read with the standard library's ``tomllib``: the file is data only (no code runs, nothing is
imported or unpickled).  The format, by example (``tasks/regrasp.toml`` is the paper's
scenario)::

    name = "regrasp"

    [robot]
    name = "bifurcated"            # a shipped model, or: urdf = "my_arm.urdf" (relative path)
                                   # floating_base = true: a free-flyer root (URDF robots;
                                   # the shipped ones know theirs)

    [settings]
    dt = 0.001                     # control and integration period (s)
    duration = 10.0                # simulated time (s)
    solver = "proxqp"              # the cascade's QP backend
    integrator = "semi-implicit"   # or "rk4"
    substeps = 1                   # integration steps per control period

    [initial]                      # optional; default: the robot's q0, at rest
    q = [0.0, 0.4, ...]
    v = [0.0, ...]
    base_offset = [0, 0, -0.002]   # floating base: added to q's base position (m)

    [[contacts]]                   # rigid contacts of the cascade (force variables)
    type = "surface"               # or "point" (normal = [0, 0, 1])
    frame = "left_sole"            # name (default: the frame), mu, f_min, f_max, kd
    half_length = 0.11
    half_width = 0.06

    [[levels]]                     # level 1 (highest priority)
    name = "hold POR 1"
    [[levels.tasks]]
    type = "cartesian"             # or "joint", "com", "base_orientation", "contact_forces"
    frame = "por1"
    axes = "pose"                  # "pose", "position" or "orientation"
    K = [45, 45, 45, 10, 10, 10]   # scalar, vector (diagonal) or matrix (list of rows)
    B = [25, 25, 25, 5, 5, 5]
    inertia = "passive"            # or an SPD matrix / vector (desired inertia)
    W = "passive"                  # absent: identity; or an SPD matrix / vector
    target = { position = [0.9, 1.0, 0.0], rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]] }
                                   # absent: hold the pose of the first tick; a 3-vector for
                                   # position tasks, a 3x3 matrix for orientation tasks

    [[constraints]]
    type = "torque"                # tau_max (absent: the URDF's efforts), tau_min
    [[constraints]]
    type = "joint_position"        # dt (absent: settings.dt), max_deceleration, margin
    [[constraints]]
    type = "joint_velocity"        # dt, v_max (absent: the URDF's limits)
    [[constraints]]
    type = "joint_acceleration"    # a_max

    [[events]]                     # timed target changes
    t = 0.5
    task = "por2:position"         # a task's name
    target = [0.9, 1.05, 0.0]
    ramp_ticks = 0                 # > 0: the target moves there over that many ticks

    [[sim.ground]]                 # the simulated world: compliant planes under frames
    frames = ["left_sole_front_left", ...]   # or frame = "..."
    point = [0, 0, 0]
    normal = [0, 0, 1]
    stiffness = 4e4                # N/m; damping (N s/m), friction, slip_speed (m/s)
    [[sim.push]]                   # an unmeasured force (world, N) on a frame
    frame = "right_hand"
    force = [0, -20, 0]
    t_start = 1.0                  # s; t_end (absent: to the end)

:func:`load_stack` returns a :class:`StackFile` (data only); :func:`dump_stack` writes a
Python stack and :func:`dump_stackfile` a loaded file back; :func:`rebuild_stack` builds a
loaded file again with new task objects.  A file that cannot be loaded raises
:class:`wbqp.TaskFileError` naming the file, the key, the line (found in the text when the
parser does not give it) and what was expected; nothing is half-loaded.

The package's modules:

- :mod:`~wbqp.taskfile.schema`: the tables and their keys, the registry of the task,
  constraint and contact types by the names files use, :class:`StackFile`,
  :class:`TargetEvent`, :class:`Push`, and the value checks.
- :mod:`~wbqp.taskfile.reader`: :func:`load_stack`, :func:`loads_stack`,
  :func:`rebuild_stack`, :func:`available`.
- :mod:`~wbqp.taskfile.writer`: :func:`dump_stack`, :func:`dump_stackfile` (``tomli-w``).

The format is data and imports no controller and no simulator: a file's controller and its
simulation are built by :mod:`wbqp.sim_from_file` (``build_controller(sf)``, ``run(sf)``).
"""

from .reader import available, load_stack, loads_stack, rebuild_stack
from .schema import (
    CONSTRAINT_TYPES,
    CONTACT_TYPES,
    INTEGRATORS,
    TASK_TYPES,
    Push,
    StackFile,
    TargetEvent,
)
from .writer import dump_stack, dump_stackfile

__all__ = [
    "CONSTRAINT_TYPES",
    "CONTACT_TYPES",
    "INTEGRATORS",
    "TASK_TYPES",
    "Push",
    "StackFile",
    "TargetEvent",
    "available",
    "dump_stack",
    "dump_stackfile",
    "load_stack",
    "loads_stack",
    "rebuild_stack",
]
