"""The OPC UA address space of the monitor: one object per screen under ``Objects/Screens``.

Namespace ``urn:vibscreen-monitor`` (index 2 on a fresh server). Per screen an object
whose browse name is the screen id, with five typed variables; node ids are strings,
``ns=2;s=<id>.<Variable>``, so a client can read one without browsing:

========================  ========  ==================================================
variable                  type      value
========================  ========  ==================================================
``State``                 String    ``healthy``, ``faulty`` or ``unknown`` (last hop)
``Location``              String    weakened group ``A``..``D``, or empty
``Health``                Double    model-based health of that group, 0..1 (NaN: none)
``AlertLevel``            String    highest active alert level, or ``none``
``LastDataTime``          DateTime  end of the last accepted block (sensor time, UTC), every 5 s
========================  ========  ==================================================

Alerts are events of ``VibscreenAlertEventType`` (a BaseEventType with the fields
``ScreenId``, ``Kind``, ``Level``, ``Location``, ``Health``, ``Active``) emitted by the
``Server`` object, with ``SourceNode`` the screen's object and ``SourceName`` its id.
"""

from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Any

from asyncua import Node, Server, ua

from ..records import Alert

_UNSET = object()

__all__ = ["NAMESPACE", "VARIABLES", "EVENT_TYPE", "Space", "severity"]

NAMESPACE = "urn:vibscreen-monitor"
EVENT_TYPE = "VibscreenAlertEventType"
VARIABLES: dict[str, ua.VariantType] = {
    "State": ua.VariantType.String, "Location": ua.VariantType.String, "Health": ua.VariantType.Double,
    "AlertLevel": ua.VariantType.String, "LastDataTime": ua.VariantType.DateTime,
}
_INITIAL: dict[str, Any] = {"State": "unknown", "Location": "", "Health": math.nan, "AlertLevel": "none",
                            "LastDataTime": datetime(1970, 1, 1, tzinfo=timezone.utc)}
_EVENT_FIELDS = [("ScreenId", ua.VariantType.String), ("Kind", ua.VariantType.String),
                 ("Level", ua.VariantType.String), ("Location", ua.VariantType.String),
                 ("Health", ua.VariantType.Double), ("Active", ua.VariantType.Boolean)]


def severity(alert: Alert) -> int:
    """OPC UA event severity (1..1000): warning 400, alarm 700, critical 900; a clear 100.

    >>> from monitor.records import Alert
    >>> severity(Alert("s1", 0.0, "spring_fault", "alarm", True, "B", "feed", 0.6, ""))
    700
    """
    return {"warning": 400, "alarm": 700, "critical": 900}[alert.level] if alert.active else 100


def utc(t: float) -> datetime:
    """UNIX seconds as an aware UTC datetime (OPC UA DateTime)."""
    return datetime.fromtimestamp(t, timezone.utc)


class Space:
    """The namespace, the ``Screens`` folder, the screens' objects and the alert event generator."""

    def __init__(self, server: Server):
        self.server = server
        self.idx = 0
        self.folder: Node | None = None
        self.screens: dict[str, dict[str, Node]] = {}
        self._objects: dict[str, Node] = {}
        self._events: Any = None
        self._written: dict[str, dict[str, Any]] = {}  # per screen: the values last written

    async def build(self) -> None:
        """Register the namespace, add the folder and the event type (before the server starts)."""
        self.idx = await self.server.register_namespace(NAMESPACE)
        self.folder = await self.server.nodes.objects.add_folder(f"ns={self.idx};s=Screens", f"{self.idx}:Screens")
        etype = await self.server.create_custom_event_type(self.idx, EVENT_TYPE, ua.ObjectIds.BaseEventType,
                                                           _EVENT_FIELDS)
        self._events = await self.server.get_event_generator(etype)  # emitted by the Server object

    async def screen(self, sid: str) -> dict[str, Node]:
        """The variables of screen ``sid`` (its object made on first use)."""
        nodes = self.screens.get(sid)
        if nodes is None:
            assert self.folder is not None
            obj = await self.folder.add_object(f"ns={self.idx};s={sid}", f"{self.idx}:{sid}")
            nodes = {}
            for name, vtype in VARIABLES.items():
                nodes[name] = await obj.add_variable(f"ns={self.idx};s={sid}.{name}", f"{self.idx}:{name}",
                                                     ua.Variant(_INITIAL[name], vtype))
            self._objects[sid] = obj
            self.screens[sid] = nodes
        return nodes

    async def write(self, sid: str, values: dict[str, Any]) -> None:
        """Write the latest values of one screen (one write per variable that changed)."""
        nodes = await self.screen(sid)
        written = self._written.setdefault(sid, {})
        for name, value in values.items():
            if written.get(name, _UNSET) != value:  # a healthy screen's state, group and health stay put
                # the server's own write: past the client-service stack (a third of the cost), subscriptions told
                await self.server.write_attribute_value(nodes[name].nodeid, ua.DataValue(ua.Variant(value, VARIABLES[name])))
                written[name] = value

    async def alert(self, a: Alert) -> None:
        """One alert as an event of ``VibscreenAlertEventType`` from the Server object."""
        await self.screen(a.screen_id)
        ev = self._events.event
        ev.SourceNode, ev.SourceName, ev.Severity = self._objects[a.screen_id].nodeid, a.screen_id, severity(a)
        ev.ScreenId, ev.Kind, ev.Level, ev.Active = a.screen_id, str(a.kind), str(a.level), a.active
        ev.Location, ev.Health = a.location or "", math.nan if a.health is None else a.health
        await self._events.trigger(time_attr=utc(a.time), message=a.message)

