"""Molds, cores and their verification for the casting processes of thesis 3.3.

Each process module provides ``make(actuator, features=None, *, segments=48) -> MoldSet``. The
registry maps a process name to its module, the morphologies it can make and a summary; the CLI
lists from it. A process whose module is not installed yet is listed as unavailable.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass

from fabkit.errors import ValidationError
from fabkit.suggest import did_you_mean

from .base import MoldPart, MoldSet, OpenFace, Pour, Step
from .features import MoldFeatures

#: ``accepts`` value of a process that can make any morphology with a cavity.
ANY = "*"


@dataclass(frozen=True)
class Process:
    """A registered casting process."""

    name: str
    section: str
    module: str
    accepts: tuple[str, ...]
    summary: str

    @property
    def module_path(self) -> str:
        return f"{__name__}.{self.module}"

    @property
    def available(self) -> bool:
        """Whether the process module exists in this installation."""
        return importlib.util.find_spec(self.module_path) is not None

    def can_make(self, morphology: str) -> bool:
        return ANY in self.accepts or morphology in self.accepts

    def make(self, actuator, features: MoldFeatures | None = None, **kwargs) -> MoldSet:
        """The (unverified) mold set of ``actuator``; refuses morphologies it cannot make."""
        if not self.can_make(actuator.morphology):
            raise _cannot_make(self, actuator.morphology)
        if not self.available:
            raise ValidationError(
                f"process '{self.name}' is not implemented in this version of fabkit",
                parameter="process",
                value=self.name,
                hint=f"available: {', '.join(p.name for p in REGISTRY.values() if p.available)}",
            )
        return importlib.import_module(self.module_path).make(actuator, features, **kwargs)


REGISTRY: dict[str, Process] = {
    "lamination": Process(
        "lamination",
        "3.3.1 (Process 3.1)",
        "lamination",
        ("ribbed",),
        "layered designs: channel layers laminated onto an embedded constraint layer",
    ),
    "retractable-pin": Process(
        "retractable-pin",
        "3.3.2 (Process 3.2)",
        "retractable_pin",
        ("cylindrical",),
        "straight cylindrical channels formed by pins; two pours with a centre sleeve",
    ),
    "lost-wax": Process(
        "lost-wax",
        "3.3.3 (Process 3.3)",
        "lost_wax",
        (ANY,),
        "any chamber with a port: a wax core on a support rod, melted out through the port",
    ),
}


def get_process(name: str) -> Process:
    """Look up a process by name; unknown names raise a ValidationError with a suggestion."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValidationError(
            f"unknown process '{name}'{did_you_mean(name, REGISTRY)}; known: {', '.join(REGISTRY)}",
            parameter="process",
            value=name,
        ) from None


def processes_for(morphology: str) -> list[str]:
    """Names of the registered processes that can make ``morphology``."""
    return [p.name for p in REGISTRY.values() if p.can_make(morphology)]


def check_morphology(process: str, morphology: str) -> None:
    """Raise a ValidationError naming the processes that can make ``morphology`` unless
    ``process`` can."""
    proc = get_process(process)
    if not proc.can_make(morphology):
        raise _cannot_make(proc, morphology)


def process_hint(names: list[str]) -> str | None:
    """How to choose one of the processes ``names``, where each command takes it."""
    if not names:
        return None
    choice = " or ".join(repr(n) for n in names)
    return f"choose process {choice}: [design] process in a spec, --process on mold export"


def _cannot_make(proc: Process, morphology: str) -> ValidationError:
    capable = processes_for(morphology)
    return ValidationError(
        f"process '{proc.name}' cannot make a {morphology} design (it makes "
        f"{', '.join(proc.accepts)} designs: {proc.summary}); processes that can: "
        f"{', '.join(capable)}",
        parameter="process",
        value=proc.name,
        hint=process_hint(capable),
    )


__all__ = [
    "ANY",
    "REGISTRY",
    "MoldFeatures",
    "MoldPart",
    "MoldSet",
    "OpenFace",
    "Pour",
    "Process",
    "Step",
    "check_morphology",
    "get_process",
    "process_hint",
    "processes_for",
]
