"""The reference pages: one per task and constraint, linked from the README, covering every
option; their TOML examples load."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest
import tomllib

import wbqp

ROOT = Path(__file__).resolve().parents[1]
PAGES = {
    wbqp.CartesianImpedance: "cartesian_impedance.md",
    wbqp.JointImpedance: "joint_impedance.md",
    wbqp.TorqueLimits: "torque_limits.md",
    wbqp.JointPositionLimits: "joint_position_limits.md",
    wbqp.JointVelocityLimits: "joint_velocity_limits.md",
    wbqp.JointAccelerationLimits: "joint_acceleration_limits.md",
    wbqp.CascadeQP: "controllers.md",
    wbqp.ClosedForm: "controllers.md",
    wbqp.Switch: "controllers.md",
    wbqp.SurfaceContact: "contacts.md",
    wbqp.PointContact: "contacts.md",
    wbqp.CenterOfMass: "contacts.md",
    wbqp.BaseOrientation: "contacts.md",
    wbqp.ContactForces: "contacts.md",
}


@pytest.mark.parametrize("cls", list(PAGES), ids=lambda c: c.__name__)
def test_each_public_task_and_constraint_has_a_page_with_every_option(cls):
    page = ROOT / "docs" / "reference" / PAGES[cls]
    text = page.read_text()
    readme = (ROOT / "README.md").read_text()
    assert f"docs/reference/{PAGES[cls]}" in readme
    for name in inspect.signature(cls.__init__).parameters:
        if name in ("self", "stack"):
            continue
        assert f"`{name}`" in text, f"{page.name} does not document {name!r}"


def test_the_pages_toml_snippets_parse_and_the_full_file_loads():
    for page in (ROOT / "docs" / "reference").glob("*.md"):
        for block in re.findall(r"```toml\n(.*?)```", page.read_text(), flags=re.S):
            tomllib.loads(block)  # valid TOML
    full = re.findall(
        r"```toml\n(.*?)```", (ROOT / "docs/reference/task_files.md").read_text(), flags=re.S
    )[-1]
    sf = wbqp.loads_stack(full)
    shipped = wbqp.load_stack("regrasp")
    assert [t.name for t in sf.stack.tasks] == [t.name for t in shipped.stack.tasks]
