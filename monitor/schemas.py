"""JSON schemas of the recorded channels (MCAP ``jsonschema`` encoding, Foxglove-readable)."""

from __future__ import annotations

_ARRAY = {"type": "array", "items": {"type": "number"}}
_NULLABLE_NUMBER = {"type": ["number", "null"]}
_NULLABLE_STRING = {"type": ["string", "null"]}

CENTROID_BLOCK = {
    "title": "vibscreen.CentroidBlock",
    "description": "Samples of the six centroid DOF; sample i at t0 + i/fs. m and rad.",
    "type": "object",
    "properties": {
        "screen_id": {"type": "string"},
        "seq": {"type": "integer"},
        "t0": {"type": "number"},
        "fs": {"type": "number"},
        **{ch: _ARRAY for ch in ("x", "y", "z", "theta_x", "theta_y", "theta_z")},
    },
    "required": ["screen_id", "seq", "t0", "fs", "x", "y", "z", "theta_x", "theta_y", "theta_z"],
}

ALERT = {
    "title": "vibscreen.Alert",
    "type": "object",
    "properties": {
        "screen_id": {"type": "string"},
        "time": {"type": "number"},
        "kind": {"type": "string"},
        "level": {"type": "string", "enum": ["warning", "alarm", "critical"]},
        "active": {"type": "boolean"},
        "location": _NULLABLE_STRING,
        "side": _NULLABLE_STRING,
        "health": _NULLABLE_NUMBER,
        "message": {"type": "string"},
    },
    "required": ["screen_id", "time", "kind", "level", "active", "location", "side", "health", "message"],
}

FEATURES = {
    "title": "vibscreen.Features",
    "description": "One analysis hop of one screen (see README, 'Feature fields').",
    "type": "object",
    "properties": {
        "screen_id": {"type": "string"},
        "time": {"type": "number"},
        "state": {"type": "string", "enum": ["healthy", "faulty", "unknown"]},
        "frequency_hz": _NULLABLE_NUMBER,
        "pp": {"type": "object", "additionalProperties": {"type": "number"}},
        "delta_theta_z_pp": _NULLABLE_NUMBER,
        "slope_theta_x_theta_z": _NULLABLE_NUMBER,
        "slope_theta_y_theta_z": _NULLABLE_NUMBER,
        "location": _NULLABLE_STRING,
        "side": _NULLABLE_STRING,
        "health": _NULLABLE_NUMBER,
        "health_sigma": _NULLABLE_NUMBER,
        "health_paper": _NULLABLE_NUMBER,
        "location_paper": _NULLABLE_STRING,
        "reason": {"type": "string"},
        "phasor": {"type": "object", "additionalProperties": _ARRAY},
        "mass_factor": _NULLABLE_NUMBER,
        "mass_factor_sigma": _NULLABLE_NUMBER,
        "force_scale": _NULLABLE_NUMBER,
        "force_scale_sigma": _NULLABLE_NUMBER,
        "evidence": _NULLABLE_NUMBER,
        "location_margin": _NULLABLE_NUMBER,
        "noise_rms": {"type": "object", "additionalProperties": {"type": "number"}},
        "baseline": {"type": "string"},
    },
    "required": ["screen_id", "time", "state"],
}

FOXGLOVE_LOG = {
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

BY_LEAF = {
    "centroid": ("vibscreen.CentroidBlock", CENTROID_BLOCK),
    "features": ("vibscreen.Features", FEATURES),
    "alerts": ("vibscreen.Alert", ALERT),
    "log": ("foxglove.Log", FOXGLOVE_LOG),
}
