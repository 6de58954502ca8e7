"""The co-simulation master: the plant FMU stepped at a fixed communication step, with the
driver and the transmission controller acting between steps."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import sys
import threading
import time as clock
import weakref
from collections.abc import Container, Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from dct_cosim.contract import INPUTS, OUTPUTS, Measurements, Plant, PlantInputs, read_contract
from dct_cosim.control.block import ControllerBlock
from dct_cosim.control.drive_off import LAUNCH_GEARS
from dct_cosim.control.driver import Driver, DriverBlock, SpeedFollower
from dct_cosim.control.monitor import InvariantViolation, Monitor
from dct_cosim.control.tables import Table1D, Table2D
from dct_cosim.control.tcu import TransmissionController
from dct_cosim.cosim import recording
from dct_cosim.cosim.master_loop import Interrupted, StepLoop
from dct_cosim.cosim.recording import Samples, SampleTimes
from dct_cosim.cosim.result import RunResult
from dct_cosim.gearbox import GEARBOXES, shaft_of, sync_name
from dct_cosim.inputs.cycles import KMH
from dct_cosim.inputs.scenario import Scenario
from dct_cosim.internals import (
    CHARGES,
    CLUTCH,
    CLUTCH_INPUT_SPEED,
    ENGINE_SPEED,
    HALF_SHAFT_TWIST,
    INPUT_SHAFT_TWIST,
    OUTPUT_SHAFT_SPEED,
    PART_LOAD_MAP,
    SHAFT_SPEED,
    THERMAL_STARTS,
    VEHICLE_SPEED,
    bristle,
    dog,
    output_side_inertia,
    wheel_side_inertia,
)
from dct_cosim.plants.build import DEFAULT_MODEL, build_fmu
from dct_cosim.plants.plant import FmuPlant, PlantError
from dct_cosim.road import road_load_of

# bytes a kept sample costs over a run and the writing of its results (the arrays, the CSV and NPZ
# buffers, the metrics' copies of signals), per signal
BYTES_PER_VALUE = 8 * 4


class MemoryBudgetError(ValueError):
    """A run whose kept samples would not fit in this machine's free memory: refused before it starts."""


def available_memory() -> int | None:
    """Bytes of memory a run can have now: Linux's MemAvailable (free memory and the page cache it
    can drop), else the free pages, None where the system says neither."""
    try:
        with open("/proc/meminfo") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(scenario: Scenario, rows: int) -> None:
    """Refuse a run whose `rows` kept samples of every signal would not fit: in free memory the
    samples kept there (a long run keeps at most `recording.IN_MEMORY_ROWS`), on the disk of the
    temporary directory the rest; with the figures and the way out."""
    signals = len(OUTPUTS) + len(INPUTS)
    need = min(rows, recording.IN_MEMORY_ROWS) * signals * BYTES_PER_VALUE
    free = available_memory()
    if free is not None and need > free:
        every = need / free * (scenario.record_step_s or scenario.step_s)
        raise MemoryBudgetError(
            f"{scenario.path}: {rows} kept samples of {signals} signals need about "
            f"{need / 2**30:.1f} GiB with the result files, {free / 2**30:.1f} GiB are free: keep fewer "
            f"samples (record_step_s of {every:.2g} s or more) or make the run shorter (duration_s)")
    if rows > recording.IN_MEMORY_ROWS:
        disk = rows * signals * 16  # the spilled samples and the NPZ written from them
        root = recording.spill_root()
        room = shutil.disk_usage(root).free
        if disk > room:
            raise MemoryBudgetError(
                f"{scenario.path}: {rows} kept samples of {signals} signals need about {disk / 2**30:.1f} GiB "
                f"on the disk of {root} while the run goes, {room / 2**30:.1f} GiB are free: keep fewer "
                f"samples (record_step_s of {disk / room * (scenario.record_step_s or scenario.step_s):.2g} s "
                "or more), make the run shorter, or point TMPDIR at a larger disk")


def raise_interrupted(signum: int, frame: object) -> None:
    """A signal handler (the CLI's for SIGTERM): the signal stops the run, as Ctrl-C does."""
    raise Interrupted(signal.Signals(signum).name)


@contextlib.contextmanager
def stops_between_steps(requests: list[str]) -> Iterator[None]:
    """While the steps run, Ctrl-C (Python's own SIGINT handler) and a signal whose handler is
    `raise_interrupted` ask the loop to stop after its step (their name is appended to `requests`)
    rather than raise wherever the interpreter happens to be: the controller, the plant and the
    kept samples are never left half way through a step. A signal handled otherwise (ignored, a
    worker's exit) stays as it is. In the main thread only, where Python runs signal handlers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = {signal.SIGINT: "SIGINT (Ctrl-C)", signal.SIGTERM: "SIGTERM"}

    def ask(signum: int, frame: object) -> None:
        requests.append(names.get(signal.Signals(signum), str(signum)))

    raising = (signal.default_int_handler, raise_interrupted)
    previous = {signum: signal.getsignal(signum) for signum in names}
    taken = [signum for signum, handler in previous.items() if handler in raising]
    for signum in taken:
        signal.signal(signum, ask)
    try:
        yield
    finally:
        for signum in taken:
            signal.signal(signum, previous[signum])


def idle_gear_at_start(scenario: Scenario) -> int:
    """The gear preselected on the idle shaft of a run that starts moving in gear: the next one up
    (the one down from the top gear)."""
    gear, top = scenario.start_gear, scenario.calibration.top_gear
    return 0 if gear < 1 else gear + 1 if gear < top else gear - 1


def delivered_capacity(scenario: Scenario, model_defaults: Mapping[str, float], row: Sequence[float],
                       outputs: Sequence[float] | np.ndarray) -> float:
    """Torque capacity (N.m) the clutch of the start gear delivers under the inputs `row`, at the
    friction coefficient the plant reports in `outputs` (the command is at the reference one)."""
    clutch = CLUTCH[shaft_of(scenario.start_gear)]
    p = {**model_defaults, **scenario.parameters}
    command = min(max(float(row[INPUTS.index(f"{clutch}_capacity")]), 0.0), scenario.calibration.clutch.max_capacity)
    return command * float(outputs[OUTPUTS.index(f"{clutch}_friction_coefficient")]) / p[f"{clutch}.mu_ref"]


def thermal_start_states(parameters: Mapping[str, float], settable: Container[str]) -> dict[str, float]:
    """The start temperatures of the plant's heat capacitors from the parameters that give them
    (`THERMAL_STARTS`), for the capacitors the plant has (`settable`: its states)."""
    return {state: parameters[name] for name, states in THERMAL_STARTS.items() if name in parameters
            for state in states if state in settable}


def start_states(scenario: Scenario, model_defaults: Mapping[str, float] | None = None,
                 engine_torque: float | None = None, clutch_capacity: float | None = None,
                 throttle: float = 0.0) -> dict[str, float]:
    """A settled start for a scenario that begins moving in gear: speeds consistent with the gear,
    the idle shaft turning with its preselected gear (dog teeth in), and the shafts, the clutch
    and the synchronizer pre-twisted to the torques they carry as the driveline accelerates as
    one body under `engine_torque` against the road load of the start speed and grade (None:
    steady, the road load alone), its clutch holding that torque with `clutch_capacity` (None: the
    actuator limit), the engine's manifold and cylinders filled as `throttle` holds them. Without
    it the run starts with a jolt that is no part of the manoeuvre. `model_defaults` are the
    plant's own parameter values for what the vehicle file leaves out."""
    if scenario.start_speed_kmh <= 0.0:
        return {}
    cal = scenario.calibration
    p = {**(model_defaults or {}), **scenario.parameters}
    gear = scenario.start_gear
    direction = -1.0 if gear < 0 else 1.0
    speed = direction * scenario.start_speed_kmh * KMH
    wheel = speed / cal.tire_radius
    ratio = cal.overall_ratio(gear)
    engine = wheel * ratio
    on_shaft, idle = shaft_of(gear), idle_gear_at_start(scenario)
    shaft_inertia = {"odd": p["I3"], "even": p["I2"]}
    states = {VEHICLE_SPEED: wheel, OUTPUT_SHAFT_SPEED: wheel, ENGINE_SPEED: engine, CLUTCH_INPUT_SPEED: engine}
    if f"{PART_LOAD_MAP}.knots_1[1]" in p:
        charge = Table2D.from_parameters(p, PART_LOAD_MAP)(engine, min(max(throttle, 0.0), 1.0))
        states.update(dict.fromkeys(CHARGES, charge))
    states[SHAFT_SPEED[on_shaft]] = engine
    idle_inertia = 0.0
    if idle:
        states[SHAFT_SPEED[shaft_of(idle)]] = wheel * cal.overall_ratio(idle)
        states[dog(idle)] = 1.0
        idle_inertia = shaft_inertia[shaft_of(idle)] * cal.overall_ratio(idle) ** 2
    load = road_load_of(p, speed, scenario.grade[0][1])          # N.m at the wheels
    vehicle_inertia = wheel_side_inertia(p)
    output_inertia = output_side_inertia(p)
    engine_inertia, input_inertia = p["Ie"], p["I1"]
    wheel_acceleration = 0.0
    if engine_torque is not None:  # the whole driveline as one rigid body, at the wheel
        inertia = ((engine_inertia + input_inertia + shaft_inertia[on_shaft]) * ratio ** 2 + idle_inertia
                   + output_inertia + vehicle_inertia)
        wheel_acceleration = (engine_torque * ratio - load) / inertia
    engine_acceleration = wheel_acceleration * ratio
    half_shafts = load + vehicle_inertia * wheel_acceleration
    driving = load / ratio if engine_torque is None else engine_torque
    input_shaft = driving - engine_inertia * engine_acceleration
    clutch_torque = input_shaft - input_inertia * engine_acceleration
    sync_torque = (clutch_torque - shaft_inertia[on_shaft] * engine_acceleration) * cal.gear_ratios[gear]
    states.update({
        dog(gear): 1.0,
        HALF_SHAFT_TWIST: half_shafts / p["ko"],
        INPUT_SHAFT_TWIST: input_shaft / p["ki"],
        bristle(CLUTCH[on_shaft]): max(-1.0, min(1.0, clutch_torque / (clutch_capacity or cal.clutch.max_capacity))),
        bristle(sync_name(gear)): sync_torque / p[f"{sync_name(gear)}.tau_dog"],
    })
    return states


class Progress:
    """A one-line progress bar on stderr for long runs."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled, self.next = total, enabled, 0

    def update(self, done: int, t: float) -> None:
        if not self.enabled or done < self.next:
            return
        self.next = done + max(self.total // 50, 1)
        width = 30
        filled = int(width * done / self.total)
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {100 * done / self.total:5.1f} %  t = {t:7.3f} s")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def parameter_starts(plant) -> dict[str, float]:
    """The plant's parameter values before any are set (the FMU's start values)."""
    values = {}
    for name, variable in plant.variables.items():
        start = getattr(variable, "start", None)
        if getattr(variable, "causality", None) == "parameter" and start is not None:
            try:
                values[name] = float(start)
            except ValueError:
                continue
    return values


_PARAMETERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def plant_parameters(plant) -> tuple[Mapping[str, float], tuple[str, ...]]:
    """The plant's parameter start values (`parameter_starts`) and its parameters' names, sorted:
    read from its variables once per plant (a sweep's worker runs every point on one plant, and
    reading some 1 200 variables was a tenth of a point's overhead). Not to be changed."""
    try:
        return _PARAMETERS[plant]
    except (KeyError, TypeError):  # (TypeError: a plant that takes no weak reference)
        pass
    names = tuple(sorted(name for name, variable in plant.variables.items()
                         if getattr(variable, "causality", None) == "parameter"))
    facts = (parameter_starts(plant), names)
    with contextlib.suppress(TypeError):
        _PARAMETERS[plant] = facts
    return facts


def make_plant(fmu_path: Path | str | None = None, tolerance: float | None = None,
               model: str = DEFAULT_MODEL) -> FmuPlant:
    """A Driveline plant with the master's inputs and outputs: the FMU at `fmu_path`, or the
    Modelica class `model` built (if it needs to be)."""
    path = fmu_path or build_fmu(model)
    read_contract(path)  # a plant that lacks a variable of the contract is refused here, naming it
    return FmuPlant(path, INPUTS, OUTPUTS, tolerance=tolerance)


def driver_for(scenario: Scenario) -> DriverBlock:
    """The scenario's driver (pedal tables or a speed follower) on its road, as a block."""
    dt = scenario.step_s
    driver: Driver | SpeedFollower
    if scenario.cycle is not None:
        driver = SpeedFollower(scenario.cycle.time, scenario.cycle.speed, dt, scenario.follower)
    else:
        driver = Driver(scenario.throttle, scenario.brake, dt)
    grade_times, grade_values = zip(*scenario.grade, strict=True)
    return DriverBlock(driver, Table1D(grade_times, grade_values, name="road.grade"))


def controller_for(scenario: Scenario) -> ControllerBlock:
    """The scenario's transmission and engine controllers, in the state its start asks for."""
    start_phase = "drive" if scenario.start_speed_kmh > 0 else None
    return ControllerBlock(TransmissionController(
        scenario.calibration, scenario.step_s, mode=scenario.mode, forced_shifts=scenario.forced_shifts,
        schedule=scenario.schedule, start_gear=scenario.start_gear, start_phase=start_phase,
        idle_gear=idle_gear_at_start(scenario) if start_phase else None))


COUPLINGS = ("gauss-seidel", "jacobi")
"""How the master passes values between the blocks in a step:

- gauss-seidel (the default): the driver and the controller act on the plant's outputs at the
  start of the step and the plant steps on their commands at once (a controller sampling at the
  step, no delay);
- jacobi: every block steps on the others' outputs of the step before, then all pass theirs on,
  as FMI masters that step their FMUs in parallel do (libcosim's fixed-step algorithm): the
  plant gets the controller's commands one step later, the controller the driver's pedals one
  step later. A closed-loop SSP of the three FMUs run in such a master gives this run."""


def run(scenario: Scenario, plant: Plant | None = None, progress: bool | None = None,
        coupling: str = "gauss-seidel") -> RunResult:
    """Run a scenario; a failure (FMU error, divergence) ends the run but keeps what was computed."""
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling: expected one of {', '.join(COUPLINGS)}, found {coupling!r}")
    jacobi = coupling == "jacobi"
    steps = int(round(scenario.duration_s / scenario.step_s))
    dt = scenario.step_s
    # outputs are kept every `every` steps (a drive cycle every 10 ms: an hour fits in memory)
    every = max(int(round((scenario.record_step_s or dt) / dt)), 1)
    check_memory(scenario, steps // every + 2)
    own_plant = plant is None
    gearbox = scenario.vehicle.gearbox
    plant = plant or make_plant(model=gearbox.model)
    plant_model = getattr(getattr(plant, "model_description", None), "modelName", gearbox.model)
    outputs, inputs = Samples(len(OUTPUTS)), Samples(len(INPUTS))
    driver = driver_for(scenario)
    controller = controller_for(scenario)
    tcu = controller.tcu
    launch_gears = LAUNCH_GEARS if scenario.start_gear in LAUNCH_GEARS or scenario.start_speed_kmh > 0 \
        else (*LAUNCH_GEARS, scenario.start_gear)  # a scenario that starts the car in a higher gear asks for it
    monitor = Monitor(scenario.calibration, launch_gears, scenario.parameters.get("engine.w_limit"))
    bar = Progress(steps, sys.stderr.isatty() if progress is None else progress)
    status, error, done = "ok", None, 0
    begin: dict[str, float] = {}
    last = np.zeros(len(OUTPUTS))
    loop: StepLoop | None = None
    wall = clock.perf_counter()
    try:
        # A first start, on the controller's initial commands, gives the outputs the first step's
        # inputs are computed from; the plant then starts again on exactly those inputs (and, moving
        # in gear, settled on the engine torque and clutch capacity of that start), so the recorded
        # inputs replayed from the start values reproduce the run in any importer. Coupled as
        # Jacobi the first step's inputs are the initial commands themselves.
        if plant_model in GEARBOXES and plant_model != gearbox.model:
            raise PlantError(f"the plant is a {plant_model} ({GEARBOXES[plant_model].description}); the vehicle "
                             f"{scenario.vehicle.path} has a {gearbox.model} ({gearbox.description})")
        pedals = driver.step(0.0)
        initial = controller.start(pedals)
        defaults = plant_parameters(plant)[0]
        thermal = thermal_start_states({**defaults, **scenario.parameters}, plant.variables)
        begin = {**thermal, **start_states(scenario, defaults, throttle=initial.throttle)}
        last = plant.start(scenario.parameters, start_inputs=dict(zip(INPUTS, initial.row(), strict=True)),
                           start_states=begin)
        m = Measurements(*last.tolist())
        commands: PlantInputs = initial if jacobi else controller.step(0.0, m, driver.step(0.0, m.vehicle_speed))
        first_row = commands.row()
        if scenario.start_speed_kmh > 0.0:
            begin = {**thermal, **start_states(scenario, defaults, engine_torque=m.engine_torque,
                                               clutch_capacity=delivered_capacity(scenario, defaults, first_row,
                                                                                  last),
                                               throttle=commands.throttle)}
        last = plant.start(scenario.parameters, start_inputs=dict(zip(INPUTS, first_row, strict=True)),
                           start_states=begin)
        outputs.append(last)
        m = Measurements(*last.tolist())
        monitor.check_energy(0.0, m)
        loop = StepLoop(plant, controller, driver, monitor, bar, inputs, outputs, dt, every, jacobi)
        with stops_between_steps(loop.stop_requests):
            loop.run(steps, commands, pedals, first_row, m)
    except (PlantError, InvariantViolation) as failure:
        status, error = "failed", str(failure)
    except (KeyboardInterrupt, Interrupted) as stop:
        # Ctrl-C or SIGTERM: keep what was computed, say so
        status = "interrupted"
        error = f"interrupted by {'SIGINT (Ctrl-C)' if isinstance(stop, KeyboardInterrupt) else stop} " \
                f"at t={done * dt:.3f} s"
    finally:
        if loop is not None and loop.done:
            done, last = loop.done, loop.last
        bar.close()
        wall = clock.perf_counter() - wall
        units = {name: plant.variables[name].unit or "1" for name in OUTPUTS + INPUTS}
        if own_plant:
            plant.close()
    kept = done // every + 1
    times = SampleTimes(kept, every, dt)
    outputs.truncate(kept)  # (an interrupt between a step's recording and its count)
    if len(outputs) == 0:  # the start failed
        outputs.append(np.full(len(OUTPUTS), np.nan))
    if done % every:  # a run that ended between two kept samples keeps its last state too
        outputs.append(last)
        times = SampleTimes(kept, every, dt, done * dt)
        kept += 1
    inputs.truncate(kept - 1)
    while len(inputs) < kept:  # the last row repeats (nothing applied after the last sample)
        inputs.append(inputs.last() if len(inputs) else np.full(len(INPUTS), np.nan))
    if status == "ok" and tcu.refusals:
        status, error = "refused", "; ".join(refusal["reason"] for refusal in tcu.refusals)
    given = scenario.parameters
    at_defaults = [name for name in plant_parameters(plant)[1] if name not in given]
    return RunResult(scenario, times, outputs.finish(), inputs.finish(), units, tcu.records(),
                     tcu.state.lock_time_s, status, error, list(tcu.refusals), wall, at_defaults, begin,
                     list(tcu.state.protection.events))
