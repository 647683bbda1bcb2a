"""The robot models that ship with wbqp.

They live in ``robots/`` in the source tree and in ``wbqp/_robots`` inside a wheel.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .errors import ModelError
from .robot import Robot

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


def available() -> list[str]:
    """Names of the shipped robot models."""
    return sorted(_dirs())


def path(name: str) -> Path:
    """The folder of a shipped model."""
    dirs = _dirs()
    if not isinstance(name, str) or name not in dirs:
        raise ModelError(
            f"unknown robot {name!r}; shipped robots: {', '.join(sorted(dirs)) or 'none'}"
        )
    return dirs[name]


def load(name: str) -> Robot:
    """Load a shipped robot by name, with its initial configuration as ``robot.q0``.

    Raises:
        ModelError: no such robot, or its files are broken.
    """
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
