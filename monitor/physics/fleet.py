"""Scenarios for several simulated screens, from command-line options or a TOML fleet file.

A fleet file gives defaults and one table per screen; keys are the
:class:`~monitor.physics.scenario.Scenario` fields, plus ``fault = "B:0.65"`` and
``degrade = "10:50"`` as on the command line::

    [defaults]
    duration_s = 120
    load_drift = 0.1

    [[screen]]
    screen_id = "s1"
    fault = "B:0.65"
    onset_s = 30

    [[screen]]
    screen_id = "s2"

>>> [s.fault_group for s in parse_fleet('[[screen]]\\nscreen_id="a"\\nfault="C:0.5"\\n[[screen]]\\nscreen_id="b"')]
['C', None]
"""

from __future__ import annotations

import tomllib
from dataclasses import fields
from typing import Any, Mapping

from ..constants import MONITOR_ID, valid_screen_id
from ..errors import ScenarioError
from .scenario import Scenario

__all__ = ["parse_fault", "parse_span", "scenario_from", "parse_fleet"]

_FIELDS = {f.name for f in fields(Scenario)} - {"fault_group", "fault_health", "degrade", "accel"}


def parse_fault(text: str) -> tuple[str, float]:
    """``"B:0.65"`` → ("B", 0.65)."""
    if not isinstance(text, str):
        raise ScenarioError(f"fault must be text like \"B:0.65\", got {text!r}")
    group, sep, health = text.partition(":")
    try:
        return group.strip().upper(), float(health)
    except ValueError:
        raise ScenarioError(f"fault must look like B:0.65, got {text!r}") from None


def parse_span(text: str) -> tuple[float, float]:
    """``"10:50"`` → (10.0, 50.0)."""
    a, sep, b = text.partition(":")
    try:
        return float(a), float(b)
    except ValueError:
        raise ScenarioError(f"a time span must look like 10:50, got {text!r}") from None


def scenario_from(values: Mapping[str, Any]) -> Scenario:
    """A Scenario from fleet-file or option values (``fault``, ``degrade`` as text)."""
    values = dict(values)
    kw: dict[str, Any] = {}
    if (fault := values.pop("fault", None)) is not None:
        kw["fault_group"], kw["fault_health"] = parse_fault(fault)
    if (span := values.pop("degrade", None)) is not None:
        if not isinstance(span, (str, list)) or (isinstance(span, list) and len(span) != 2):
            raise ScenarioError(f"degrade must look like \"10:50\", got {span!r}")
        kw["degrade"] = parse_span(span) if isinstance(span, str) else tuple(span)
    if "accel" in values:
        raise ScenarioError("accel is not a scenario key: a layout is given with --accel LAYOUT, for every screen")
    unknown = sorted(set(values) - _FIELDS)
    if unknown:
        raise ScenarioError(f"unknown scenario key(s): {', '.join(unknown)}")
    kw.update(values)
    sid = kw.get("screen_id", "s1")
    if not valid_screen_id(sid) or sid == MONITOR_ID:
        raise ScenarioError(f"invalid screen id {sid!r}: 1-64 of A-Z a-z 0-9 _ -, not {MONITOR_ID}")
    return Scenario(**kw)


def parse_fleet(text: str, source: str = "fleet file") -> list[Scenario]:
    """Scenarios of a fleet TOML document; each screen gets its own seed unless it sets one.

    Errors name ``source`` (the file) and the table or key at fault.
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: bad TOML: {exc}") from None
    unknown = sorted(set(doc) - {"defaults", "screen"})
    if unknown:
        raise ScenarioError(f"{source}: unknown table(s) {', '.join(unknown)} (expected [defaults] and [[screen]])")
    defaults = doc.get("defaults", {})
    screens = doc.get("screen", [])
    if not isinstance(defaults, dict):
        raise ScenarioError(f"{source}: defaults must be a table [defaults]")
    if not isinstance(screens, list) or not all(isinstance(s, dict) for s in screens):
        raise ScenarioError(f"{source}: screen must be an array of tables [[screen]]")
    if not screens:
        raise ScenarioError(f"{source}: a fleet file needs at least one [[screen]] table")
    out = []
    for i, s in enumerate(screens):
        merged = {**defaults, **s}
        try:
            if "seed" not in s:  # each screen its own seed
                base = defaults.get("seed", 0)
                merged["seed"] = base + i if isinstance(base, int) and not isinstance(base, bool) else base
            out.append(scenario_from(merged))
        except (ScenarioError, TypeError, ValueError) as exc:
            raise ScenarioError(f"{source}: [[screen]] {i + 1}: {exc}") from None
    if len({s.screen_id for s in out}) != len(out):
        raise ScenarioError(f"{source}: screen ids in a fleet must be unique")
    return out
