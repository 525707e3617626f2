"""Layer 3, diagnosis: the paper's method, the model-based estimator, the decision, baselines, alerts."""

from .alerts import AlertSettings, SpringFaultTracker
from .baseline import Baseline
from .calibration import Calibration
from .commissioning import Commissioning
from .decision import Decision, DecisionSettings, decide, steady_reason
from .estimator import Estimate, GroupFit, ModelEstimator
from .paper_method import eq13, locate

__all__ = ["AlertSettings", "SpringFaultTracker", "Baseline", "Calibration", "Commissioning", "Decision", "DecisionSettings",
           "decide", "steady_reason", "Estimate", "GroupFit", "ModelEstimator", "eq13", "locate"]
