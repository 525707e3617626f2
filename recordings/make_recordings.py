"""Make the labelled sample recordings of this folder (deterministic: fixed seeds and start times).

    python recordings/make_recordings.py [OUT_DIR]

Each file carries one ``scenario`` metadata record per screen (the ground truth).
"""

from __future__ import annotations

import sys
from pathlib import Path

from monitor.apps.simulate import write_simulation
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario

T0 = 1765000000.0

RECORDINGS = {
    "healthy-light.mcap": [Scenario(screen_id="light", duration_s=60, mass=0.9, load_drift=0.05, seed=11, t0=T0)],
    "healthy-heavy.mcap": [Scenario(screen_id="heavy", duration_s=60, mass=1.1, load_drift=0.05, seed=12, t0=T0)],
    "paper-kb65.mcap": [Scenario(screen_id="kb65", duration_s=60, fault_group="B", fault_health=0.65, onset_s=20,
                                 seed=13, t0=T0)],
    "paper-kc85.mcap": [Scenario(screen_id="kc85", duration_s=60, fault_group="C", fault_health=0.85, onset_s=20,
                                 seed=14, t0=T0)],
    "growing-a.mcap": [Scenario(screen_id="grow", duration_s=90, fault_group="A", fault_health=0.3,
                                degrade=(15, 75), load_drift=0.05, seed=15, t0=T0)],
    "startup-d70.mcap": [Scenario(screen_id="start", duration_s=60, fault_group="D", fault_health=0.7, ramp_s=8,
                                  seed=16, t0=T0)],
    "two-screens.mcap": [Scenario(screen_id="s1", duration_s=60, load_drift=0.1, seed=17, t0=T0),
                         Scenario(screen_id="s2", duration_s=60, fault_group="C", fault_health=0.5, onset_s=30,
                                  seed=18, t0=T0)],
}


def main(out_dir: str = str(Path(__file__).parent)) -> None:
    model = ScreenModel()
    for name, scenarios in RECORDINGS.items():
        path = Path(out_dir) / name
        n = write_simulation(model, scenarios, path)
        print(f"{path}: {n} blocks, {path.stat().st_size / 1e6:.1f} MB")


if __name__ == "__main__":
    main(*sys.argv[1:])
