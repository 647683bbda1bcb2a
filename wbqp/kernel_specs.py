"""Which task, constraint and contact types the fused (compiled) tick runs, and what it reads.

A type runs in the fused tick (``wbqp._fused_tick``) when it declares a :class:`KernelSpec` next to
its class with :func:`declare_kernel`.  The spec names the *kernel kind*, the compiled
implementation of its rows (for example ``"cartesian"``, whose rows
:func:`wbqp._kernels.tick_rows` computes), and the paths it runs on (a fixed base, a whole
body).  Each kind reads a fixed set of public, read-only attributes of the object
(:attr:`KernelSpec.reads`), and nothing private.

The lookup :func:`kernel_spec` is by exact type: a subclass that does not declare its own
spec has none, because it may redefine its rows.  A task without a spec gives its rows
through its own ``rows()``: on a fixed base the fused tick takes them as given
(``CascadeQP.last.python_rows``), on a floating base the tick runs on the general (numpy)
path (``CascadeQP.last.path == "numpy"``), as it does for a constraint or contact without
one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, TypeVar

from .errors import InvalidOptionError, InvalidTaskError

#: The kernel kinds: kind -> (role, the public attributes its packing reads).
KERNEL_KINDS: Mapping[str, tuple[str, tuple[str, ...]]] = MappingProxyType(
    {
        # tasks (rows in wbqp._kernels.tick_rows)
        "cartesian": (
            "task",
            ("dim", "frame", "axis_rows", "K", "B", "passive", "omega_inv", "W", "target",
             "version", "latch_target"),
        ),
        "center_of_mass": (
            "task",
            ("dim", "frame", "axis_rows", "K", "B", "passive", "omega_inv", "W", "target",
             "version", "latch_target"),
        ),
        "joint": (
            "task",
            ("dim", "coordinates", "K", "B", "passive", "omega_inv", "W", "target", "version",
             "latch_target", "error"),
        ),
        # constraints (hard rows in wbqp._kernels._bounds)
        "torque_limits": ("constraint", ("dofs", "tau_min", "tau_max", "labels")),
        "velocity_box": (
            "constraint",
            ("dofs", "v_max", "max_deceleration", "dt", "labels", "warn_outside"),
        ),
        "position_box": (
            "constraint",
            ("dofs", "q_indices", "q_min", "q_max", "max_deceleration", "dt", "labels",
             "warn_outside"),
        ),
        "acceleration_box": ("constraint", ("a_max", "labels")),
        # contacts (rows in wbqp._kernels.tick_wholebody)
        "surface": (
            "contact",
            ("frame", "dim", "force_rows", "active", "kd", "f_min", "normal_upper"),
        ),
        "point": (
            "contact",
            ("frame", "dim", "force_rows", "active", "kd", "f_min", "normal_upper"),
        ),
    }
)  # fmt: skip

ROLES = ("task", "constraint", "contact")


@dataclass(frozen=True)
class KernelSpec:
    """A type's fused implementation: its kernel kind and the paths it runs on.

    Attributes:
        kind: a key of :data:`KERNEL_KINDS`.
        fixed_base: the type runs in the fixed-base fused tick (``FusedTick``).
        whole_body: the type runs in the whole-body fused tick (``WholeBodyTick``: a
            floating base or contacts).
    """

    kind: str
    fixed_base: bool = True
    whole_body: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in KERNEL_KINDS:
            raise InvalidOptionError(
                f"KernelSpec: unknown kernel kind {self.kind!r}; the kinds are "
                f"{', '.join(sorted(KERNEL_KINDS))}"
            )
        for name in ("fixed_base", "whole_body"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidOptionError(
                    f"KernelSpec: {name} must be True or False; got {getattr(self, name)!r}"
                )
        if not (self.fixed_base or self.whole_body):
            raise InvalidOptionError(
                "KernelSpec: a spec runs on the fixed base, the whole body, or both"
            )

    @property
    def role(self) -> str:
        """``"task"``, ``"constraint"`` or ``"contact"``."""
        return KERNEL_KINDS[self.kind][0]

    @property
    def reads(self) -> tuple[str, ...]:
        """The public attributes (read-only properties and methods) the packing reads."""
        return KERNEL_KINDS[self.kind][1]

    def runs_on(self, whole_body: bool) -> bool:
        """Whether the type runs on the whole-body (``True``) or fixed-base fused tick."""
        return self.whole_body if whole_body else self.fixed_base

    def read(self, obj: Any) -> dict[str, Any]:
        """The object's kernel parameters: ``{name: obj.name}`` for each name in
        :attr:`reads` (methods as bound methods).

        Raises:
            InvalidTaskError: the object lacks one of them (its type declares a kind whose
                parameters it does not have).
        """
        missing = [name for name in self.reads if not hasattr(obj, name)]
        if missing:
            raise InvalidTaskError(
                f"{type(obj).__name__} declares kernel kind {self.kind!r}, which reads "
                f"{', '.join(self.reads)}; it has no {', '.join(missing)}"
            )
        return {name: getattr(obj, name) for name in self.reads}


_REGISTRY: dict[type, KernelSpec] = {}
_T = TypeVar("_T", bound=type)


def declare_kernel(spec: KernelSpec) -> Callable[[_T], _T]:
    """Class decorator: the decorated class (that exact type, not its subclasses) runs in
    the fused tick as ``spec`` says.  Its instances must have every attribute of
    ``spec.reads``, and its rows must be exactly the kind's (the tests hold the compiled rows
    to ``rows()``).

    Raises:
        InvalidOptionError: ``spec`` is not a :class:`KernelSpec`, or the class already has
            a spec.
    """
    if not isinstance(spec, KernelSpec):
        raise InvalidOptionError(f"declare_kernel takes a KernelSpec; got {spec!r}")

    def register(cls: _T) -> _T:
        if cls in _REGISTRY:
            raise InvalidOptionError(f"declare_kernel: {cls.__name__} already has a kernel spec")
        _REGISTRY[cls] = spec
        return cls

    return register


def kernel_spec(obj: Any) -> KernelSpec | None:
    """The kernel spec of an object (or of a type): declared for its exact type, else
    ``None`` (a subclass that declares none has no compiled rows)."""
    cls = obj if isinstance(obj, type) else type(obj)
    return _REGISTRY.get(cls)


def kernel_types() -> dict[type, KernelSpec]:
    """Every type with a kernel spec (a copy of the registry)."""
    return dict(_REGISTRY)


__all__ = ["KERNEL_KINDS", "KernelSpec", "declare_kernel", "kernel_spec", "kernel_types"]
