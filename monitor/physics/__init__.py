"""Layer 1, the physics: screen parameters, the 6-DOF model, Newmark-β, scenarios, the simulator."""

from .fleet import parse_fleet, scenario_from
from .model import ScreenModel, dynamic_stiffness, ellipse_slope, peak_to_peak
from .newmark import State, Stepper
from .params import ScreenParams, load_params
from .scenario import DEFAULT_NOISE_UM, Scenario
from .simulator import simulate, simulate_fleet

__all__ = ["ScreenParams", "load_params", "ScreenModel", "dynamic_stiffness", "ellipse_slope", "peak_to_peak",
           "State", "Stepper", "Scenario", "DEFAULT_NOISE_UM", "simulate", "simulate_fleet", "parse_fleet",
           "scenario_from"]
