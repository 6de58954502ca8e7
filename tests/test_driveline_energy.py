"""Energy account of the full Driveline over a launch and a 1-2 clutch swap."""

from __future__ import annotations

import numpy as np
from conftest import DRIVELINE_INPUTS, launch_and_shift_inputs

from dct_cosim.plants.plant import FmuPlant

ACCOUNT = ["engine_work", "clutch1_loss", "clutch2_loss", "sync_loss", "damper_loss", "road_loss", "stored_energy"]
CHECKS = ["clutch1_torque", "clutch2_torque", "solid_shaft_speed", "hollow_shaft_speed", "clutch_input_speed",
          "vehicle_speed"]


def test_energy_in_equals_stored_plus_dissipated(fmu):
    time, inputs = launch_and_shift_inputs(stop=5.0)
    with FmuPlant(fmu(), DRIVELINE_INPUTS, ACCOUNT + CHECKS) as plant:
        initial = plant.start()
        history = np.array([plant.step(row, 1e-3) for row in inputs])
    final = history[-1]
    engine, cl1, cl2, sync, damper, road, stored = final[:7]
    imbalance = engine - (cl1 + cl2 + sync + damper + road) - (stored - initial[6])
    assert engine > 10e3  # a real launch: tens of kJ
    assert abs(imbalance) <= 0.005 * engine
    assert cl1 > 1e3 and cl2 > 100 and road > 100  # every loss term took part
    # the sequence did what it says: launched in 1st, shifted to 2nd (CL2 locked, CL1 open)
    values = dict(zip(ACCOUNT + CHECKS, final, strict=True))
    assert values["vehicle_speed"] > 3.0
    assert abs(values["clutch1_torque"]) < 1e-6
    assert abs(values["clutch_input_speed"] - values["hollow_shaft_speed"]) < 1e-2
    # dissipation never runs backwards, beyond the bristles' elastic energy a friction element may give
    # back as it unloads (at most 0.5 * capacity * phi_breakaway: 15 mJ measured when a dog engages)
    assert np.all(np.diff(history[:, 1:6], axis=0) >= -0.05)
