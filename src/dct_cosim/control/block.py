"""The controller as one input/output block: the transmission controller (TCU) and the engine
controller (ECU) between the driver's pedals and the plant.

    driver (pedals, road grade) --+
                                   +--> ControllerBlock --> PlantInputs --> plant
    plant  (Measurements) --------+

In: the plant's `Measurements` and the driver's `DriverOutputs`; out: `PlantInputs`, the whole
row the plant needs for the next step (the grade passed through from the road). The same block
runs in dct-cosim's own loop and, exported, as an FMU in any FMI importer (`dct_cosim.export`).
"""

from __future__ import annotations

from dct_cosim.contract import Measurements, PlantInputs
from dct_cosim.control.driver import DriverOutputs
from dct_cosim.control.engine import EngineController
from dct_cosim.control.phase import NO_TORQUE_LIMIT
from dct_cosim.control.tcu import TransmissionController


class ControllerBlock:
    """TCU and ECU stepped together, one sample a communication step."""

    def __init__(self, tcu: TransmissionController) -> None:
        self.tcu = tcu
        self.ecu: EngineController | None = None

    def start(self, driver: DriverOutputs) -> PlantInputs:
        """The commands the plant starts on, before the first sample: the TCU's initial clutches and
        gear selections, no torque intervention, the pedal straight to the throttle (the engine
        controller starts at the driver's pedal: a moving start is settled)."""
        view = self.tcu.view
        self.ecu = EngineController(view.cal, view.step, throttle=driver.accelerator_pedal)
        return PlantInputs(driver.accelerator_pedal, view.capacity["odd"], view.capacity["even"],
                           view.commands.gear_odd, view.commands.gear_even, driver.grade, driver.driver_brake_torque,
                           NO_TORQUE_LIMIT, -NO_TORQUE_LIMIT)

    def step(self, t: float, m: Measurements, driver: DriverOutputs) -> PlantInputs:
        """One sample at time `t`: the plant's measurements and the driver's pedals -> the plant's
        inputs until the next sample."""
        if self.ecu is None:
            raise RuntimeError("ControllerBlock.step before start")
        command = self.tcu.update(t, m, driver.accelerator_pedal, driver.driver_brake_torque, driver.grade)
        engine = self.ecu.update(driver.accelerator_pedal, m, self.tcu.view)
        return PlantInputs(engine.throttle, command.clutch1, command.clutch2, command.gear_odd, command.gear_even,
                           driver.grade, max(driver.driver_brake_torque, command.hold_brake),
                           min(command.engine_torque_max, engine.torque_max), command.engine_torque_min)
