"""The robot models that ship with wbqp.

They live in ``robots/`` in the source tree and in ``wbqp/_robots`` inside a wheel.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .errors import ModelError
from .robot_model import Robot

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib


def _roots() -> list[Path]:
    here = Path(__file__).resolve().parent
    return [p for p in (here / "_robots", here.parent / "robots") if p.is_dir()]


def _dirs() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for root in _roots():
        for d in sorted(root.iterdir()):
            if (d / "robot.toml").is_file():
                found.setdefault(d.name, d)
    return found


#: Models of the optional ``example-robot-data`` package that :func:`load` knows:
#: name -> (URDF, SRDF, reference configuration, floating base), paths in its robots folder.
EXAMPLE_ROBOTS: dict[str, tuple[str, str, str, bool]] = {
    "talos": (
        "talos_data/robots/talos_reduced.urdf",
        "talos_data/srdf/talos.srdf",
        "half_sitting",
        True,
    ),
    "panda": (
        "panda_description/urdf/panda.urdf",
        "panda_description/srdf/panda.srdf",
        "default",
        False,
    ),
    "talos_full": (
        "talos_data/robots/talos_full_v2.urdf",
        "talos_data/srdf/talos.srdf",
        "half_sitting",
        True,
    ),
}


def _example_robots_dir() -> Path | None:
    """The robots folder of the ``example-robot-data`` package, if it is installed."""
    try:
        from example_robot_data.utils import getModelPath  # type: ignore[import-not-found]

        folder = Path(getModelPath(EXAMPLE_ROBOTS["talos"][0]))
    except Exception:
        # the models without the Python module (its cmeel wheel for another Python)
        import site

        for root in site.getsitepackages():
            folder = Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
            if folder.is_dir():
                return folder
        return None
    return folder if folder.is_dir() else None


def available() -> list[str]:
    """Names of the shipped robot models (and of the ``example-robot-data`` models that
    :func:`load` can build, when that package is installed)."""
    names = set(_dirs())
    if _example_robots_dir() is not None:
        names |= set(EXAMPLE_ROBOTS)
    return sorted(names)


def _load_example(name: str, folder: Path) -> Robot:
    import pinocchio as pin

    urdf_rel, srdf_rel, reference, floating = EXAMPLE_ROBOTS[name]
    urdf = folder / urdf_rel
    robot = Robot.from_urdf(urdf, name=name, floating_base=floating)
    try:
        pin.loadReferenceConfigurations(robot.model, str(folder / srdf_rel), False)
        q0 = np.array(robot.model.referenceConfigurations[reference], dtype=float)
    except (RuntimeError, ValueError, KeyError, IndexError) as exc:
        raise ModelError(
            f"example-robot-data {name!r}: no {reference!r} configuration: {exc}"
        ) from None
    robot.q0 = q0
    robot.package_dirs = [str(folder.parent.parent), str(folder.parent), str(folder)]
    return robot


def path(name: str) -> Path:
    """The folder of a shipped model."""
    dirs = _dirs()
    if not isinstance(name, str) or name not in dirs:
        hint = (
            f"; with the optional example-robot-data package (pip install 'wbqp[examples]') "
            f"also {', '.join(sorted(EXAMPLE_ROBOTS))}"
            if _example_robots_dir() is None
            else ""
        )
        raise ModelError(
            f"unknown robot {name!r}; shipped robots: {', '.join(sorted(dirs)) or 'none'}{hint}"
        )
    return dirs[name]


def load(name: str) -> Robot:
    """Load a shipped robot by name, with its initial configuration as ``robot.q0``.

    Raises:
        ModelError: no such robot, or its files are broken.
    """
    if isinstance(name, str) and name in EXAMPLE_ROBOTS and name not in _dirs():
        examples = _example_robots_dir()
        if examples is None:
            raise ModelError(
                f"robot {name!r} comes from the optional example-robot-data package, which is "
                "not installed (pip install 'wbqp[examples]')"
            )
        return _load_example(name, examples)
    folder = path(name)
    try:
        meta = tomllib.loads((folder / "robot.toml").read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ModelError(f"{folder / 'robot.toml'}: {exc}") from exc
    urdf = folder / str(meta.get("urdf", f"{name}.urdf"))
    q0 = meta.get("initial", {}).get("q")
    floating = meta.get("floating_base", False)
    if not isinstance(floating, bool):
        raise ModelError(f"{folder / 'robot.toml'}: floating_base must be true or false")
    return Robot.from_urdf(urdf, name=str(meta.get("name", name)), q0=q0, floating_base=floating)


__all__ = ["available", "load", "path"]
