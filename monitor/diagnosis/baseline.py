"""The healthy baseline of a screen: the model's, or learned while commissioning.

The model baseline is the nominal Table 1 screen: its θz_pp is the paper's side
rule's reference and the nominal model is the estimator's. A learned baseline
(:mod:`monitor.diagnosis.commissioning`) carries this screen's own calibration
(:class:`~monitor.diagnosis.calibration.Calibration`), its healthy θz_pp, how far
it is from nominal and what the calibration left unexplained. Saving and loading
baselines is the caller's (:mod:`monitor.io.baseline_store`); nothing here
touches files.

>>> b = Baseline(BaselineSource.MODEL, 2.69e-4)
>>> Baseline.from_json(b.to_json()) == b
True
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..constants import BaselineSource
from .calibration import Calibration

__all__ = ["Baseline"]

_VECTORS = ("h0", "v", "w")


@dataclass(frozen=True, eq=False)
class Baseline:
    source: BaselineSource
    theta_z_pp: float  # rad, healthy θz peak-to-peak
    learned_from_s: float = 0.0  # seconds of steady healthy running learned from
    learned_at: float | None = None  # UNIX time (sample time) commissioning finished
    calibration: Calibration | None = None  # this screen's healthy motion (learned baselines)
    deviation: float | None = None  # how far the screen is from nominal: |H − G| / |G|
    chi2_per_dof: float | None = None  # what the calibration left on its own windows (median)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Baseline) and self.to_dict() == other.to_dict()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (complex numbers as [re, im])."""
        d: dict[str, Any] = {"source": str(self.source), "theta_z_pp": self.theta_z_pp,
                             "learned_from_s": self.learned_from_s, "learned_at": self.learned_at,
                             "deviation": self.deviation, "chi2_per_dof": self.chi2_per_dof, "calibration": None}
        c = self.calibration
        if c is not None:
            d["calibration"] = {**{k: [[float(x.real), float(x.imag)] for x in getattr(c, k)] for k in _VECTORS},
                                "omega_ref": c.omega_ref, "mu_ref": c.mu_ref, "mu_range": list(c.mu_range),
                                "m_material": None if c.m_material is None else c.m_material.tolist()}
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> "Baseline":
        """Parse :meth:`to_json`'s text; ValueError, KeyError or TypeError when it is not one."""
        d = json.loads(text)
        return cls(BaselineSource(str(d["source"])), float(d["theta_z_pp"]), float(d.get("learned_from_s", 0.0)),
                   d.get("learned_at"), _calibration(d.get("calibration")), d.get("deviation"),
                   d.get("chi2_per_dof"))


def _calibration(c: dict[str, Any] | None) -> Calibration | None:
    if not c:
        return None
    vec = {k: np.array([complex(float(re), float(im)) for re, im in c[k]]) for k in _VECTORS}
    if any(v.shape != (6,) or not np.all(np.isfinite(v)) for v in vec.values()):
        raise ValueError("calibration vectors must be 6 finite complex numbers")
    mm = None if c.get("m_material") is None else np.array(c["m_material"], float)
    if mm is not None and (mm.shape != (6, 6) or not np.all(np.isfinite(mm))):
        raise ValueError("m_material must be a finite 6x6 matrix")
    lo, hi = (float(v) for v in c["mu_range"])
    return Calibration(vec["h0"], vec["v"], vec["w"], float(c["omega_ref"]), float(c["mu_ref"]), (lo, hi), mm)
