"""Shared fixtures: the default actuators are built once per test session."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

from fabkit.actuators import REGISTRY


@pytest.fixture(scope="session")
def default_actuators():
    """Morphology name -> Actuator built with default parameters."""
    return {name: m.build(m.params_class()) for name, m in REGISTRY.items()}


def pytest_collection_modifyitems(config, items):
    """The default run leaves out the tests marked ``slow`` (long reproductions and the
    fuzzed mold designs), to stay under 10 minutes on 2 cores; CI (``CI`` set, as ``.ci/run``
    does) runs them too, and so does any run that selects by marker (``-m slow``)."""
    if os.environ.get("CI") or config.option.markexpr:
        return
    slow = [item for item in items if "slow" in item.keywords]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if "slow" not in item.keywords]


# CI runs must land or fail on the code, not on the draw: under CI the property tests replay
# a fixed (derandomized) set of examples; locally they explore new ones every run, and
# FABKIT_GEOMETRY_EXAMPLES raises the geometry tests' budget for a stress run.
if os.environ.get("CI"):
    settings.register_profile("ci", derandomize=True, database=None)
    settings.load_profile("ci")
