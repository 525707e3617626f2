"""Layer 1, the physics: screen parameters, the 6-DOF model, Newmark-β, scenarios, the simulator."""

from ..lazy import exports

# each name, and the module it is imported from when first used
_WHERE = {"ScreenParams": ".params", "load_params": ".params", "ScreenModel": ".model",
          "dynamic_stiffness": ".model", "ellipse_slope": ".model", "peak_to_peak": ".model", "State": ".newmark",
          "Stepper": ".newmark", "Scenario": ".scenario", "DEFAULT_NOISE_UM": ".scenario",
          "simulate": ".simulator", "simulate_fleet": ".simulator", "parse_fleet": ".fleet",
          "scenario_from": ".fleet"}
__all__ = list(_WHERE)
__getattr__ = exports(__name__, _WHERE)
