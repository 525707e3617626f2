"""JSON schemas of the recorded channels (MCAP ``jsonschema`` encoding, Foxglove-readable).

The Features and Alert schemas are derived from the dataclasses of
:mod:`monitor.records`, so a field added there is in the schema too.

>>> FEATURES["properties"]["state"]
{'type': 'string', 'enum': ['healthy', 'faulty', 'unknown']}
>>> ALERT["properties"]["health"]
{'type': ['number', 'null']}
"""

from __future__ import annotations

import dataclasses
import enum
import types
import typing
from typing import Any

from ..constants import CHANNELS
from ..records import Alert, Features

__all__ = ["CENTROID_BLOCK", "ALERT", "FEATURES", "FOXGLOVE_LOG", "BY_LEAF", "schema_of", "dataclass_schema"]

_SCALARS: dict[Any, str] = {str: "string", int: "integer", float: "number", bool: "boolean"}


def schema_of(tp: Any) -> dict[str, Any]:
    """The JSON schema of a type annotation (str, int, float, bool, StrEnum, X | None, dict, list)."""
    args = typing.get_args(tp)
    if isinstance(tp, types.UnionType) and type(None) in args:
        (inner,) = [a for a in args if a is not type(None)]
        s = schema_of(inner)
        s["type"] = [s["type"], "null"]
        if "enum" in s:
            s["enum"] = [*s["enum"], None]
        return s
    origin = typing.get_origin(tp)
    if origin is dict:
        return {"type": "object", "additionalProperties": schema_of(args[1])}
    if origin is list:
        return {"type": "array", "items": schema_of(args[0])}
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return {"type": "string", "enum": [m.value for m in tp]}
    return {"type": _SCALARS[tp]}


def dataclass_schema(cls: type, title: str, required: list[str] | None = None,
                     description: str | None = None) -> dict[str, Any]:
    """An object schema with one property per dataclass field (all required unless told)."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    out: dict[str, Any] = {"title": title}
    if description:
        out["description"] = description
    out.update(type="object", properties={n: schema_of(hints[n]) for n in names},
               required=names if required is None else required)
    return out


_ARRAY = {"type": "array", "items": {"type": "number"}}

CENTROID_BLOCK: dict[str, Any] = {
    "title": "vibscreen.CentroidBlock",
    "description": "Samples of the six centroid DOF; sample i at t0 + i/fs. m and rad.",
    "type": "object",
    "properties": {
        "screen_id": {"type": "string"},
        "seq": {"type": "integer"},
        "t0": {"type": "number"},
        "fs": {"type": "number"},
        **{ch: _ARRAY for ch in CHANNELS},
    },
    "required": ["screen_id", "seq", "t0", "fs", *CHANNELS],
}

_AXES = {"ax": _ARRAY, "ay": _ARRAY, "az": _ARRAY}
ACCEL_BLOCK: dict[str, Any] = {
    "title": "vibscreen.AccelBlock",
    "description": "Triaxial accelerometers as mounted; sample i at t0 + i/fs. Positions m, accelerations m/s².",
    "type": "object",
    "properties": {
        "screen_id": {"type": "string"},
        "seq": {"type": "integer"},
        "t0": {"type": "number"},
        "fs": {"type": "number"},
        "sensors": {"type": "array", "items": {
            "type": "object",
            "properties": {"name": {"type": "string"}, "position": {**_ARRAY, "minItems": 3, "maxItems": 3}, **_AXES},
            "required": ["name", "position", *_AXES]}},
    },
    "required": ["screen_id", "seq", "t0", "fs", "sensors"],
}

ALERT = dataclass_schema(Alert, "vibscreen.Alert")
FEATURES = dataclass_schema(Features, "vibscreen.Features", required=["screen_id", "time", "state"],
                            description="One analysis hop of one screen (see README, 'Feature fields').")

FOXGLOVE_LOG: dict[str, Any] = {
    "title": "foxglove.Log",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
        },
        "level": {"type": "integer"},
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer"},
    },
}

BY_LEAF: dict[str, tuple[str, dict[str, Any]]] = {
    "centroid": ("vibscreen.CentroidBlock", CENTROID_BLOCK),
    "rejected": ("vibscreen.CentroidBlock", CENTROID_BLOCK),  # refused blocks that count toward a resync
    "accel": ("vibscreen.AccelBlock", ACCEL_BLOCK),
    "rejected_accel": ("vibscreen.AccelBlock", ACCEL_BLOCK),
    "fused": ("vibscreen.CentroidBlock", CENTROID_BLOCK),  # an AccelBlock's fusion (m, rad at the design speed)
    "features": ("vibscreen.Features", FEATURES),
    "alerts": ("vibscreen.Alert", ALERT),
    "log": ("foxglove.Log", FOXGLOVE_LOG),
}
