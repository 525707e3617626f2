"""Layer 3, diagnosis: the paper's method, the model-based estimator, the decision, baselines, alerts."""

from ..lazy import exports

# each name, and the module it is imported from when first used
_WHERE = {"AlertSettings": ".alerts", "SpringFaultTracker": ".alerts", "Baseline": ".baseline",
          "Calibration": ".calibration", "Commissioning": ".commissioning", "Decision": ".decision",
          "DecisionSettings": ".decision", "decide": ".decision", "steady_reason": ".decision",
          "Estimate": ".estimator", "GroupFit": ".estimator", "ModelEstimator": ".estimator",
          "eq13": ".paper_method", "locate": ".paper_method"}
__all__ = list(_WHERE)
__getattr__ = exports(__name__, _WHERE)
