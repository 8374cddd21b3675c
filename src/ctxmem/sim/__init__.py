"""The simulated household and the paper's three experiments (see ``docs/simulator.md``)."""

from __future__ import annotations

from ctxmem.sim.scenario import (
    NOISE_PRESETS,
    Event,
    Perception,
    Scenario,
    UserList,
    builtin_scenario,
    load_scenario,
    resolve_scenario,
    scenario_from_dict,
)
from ctxmem.sim.world import Truth, World

__all__ = [
    "NOISE_PRESETS",
    "Event",
    "Perception",
    "Scenario",
    "Truth",
    "UserList",
    "World",
    "builtin_scenario",
    "load_scenario",
    "resolve_scenario",
    "scenario_from_dict",
]
