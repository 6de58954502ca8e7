"""What a run produced (`RunResult`): its samples, shifts, status and what it refused, complete or
up to where it failed. The analysis (metrics, result files, MDF, comparisons) reads it without
the master, its FMU and its build."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dct_cosim.contract import INPUTS, OUTPUTS
from dct_cosim.control.shift_record import ShiftSummary
from dct_cosim.cosim.recording import Samples, SampleTimes
from dct_cosim.inputs.scenario import Scenario


@dataclass
class RunResult:
    """Everything a run produced, complete or up to the point where it failed."""

    scenario: Scenario
    times: SampleTimes          # output sample times, from 0 (initial values) to the last step
    output_samples: Samples     # len(time) rows of OUTPUTS
    input_samples: Samples      # inputs applied from time[k] to time[k+1]; last row repeats
    units: dict[str, str]
    shifts: list[ShiftSummary]
    lock_time_s: float | None
    status: str = "ok"          # ok, failed, refused (a request the TCU would not carry out), interrupted
    error: str | None = None
    refusals: list[dict] = field(default_factory=list)  # requests the TCU refused, with why
    wall_s: float = 0.0
    model_defaults: list[str] = field(default_factory=list)  # FMU parameters the scenario did not set
    start_values: dict[str, float] = field(default_factory=dict)  # the states of a settled start
    clutch_protection: list[dict] = field(default_factory=list)  # the TCU's heat warnings and protections

    @property
    def time(self) -> np.ndarray:
        """Every kept sample's time (an array of the run's length: `times.part` reads less)."""
        return self.times.array()

    @property
    def sample_s(self) -> float:
        """Time between kept samples (the step, or the scenario's record step)."""
        return self.times.at(1) - self.times.at(0) if len(self.times) > 1 else self.scenario.step_s

    def signal_part(self, name: str, start: int, stop: int) -> np.ndarray:
        """One output or input at samples start to stop (excluded): memory of that part only."""
        if name in OUTPUTS:
            return self.output_samples.column_part(OUTPUTS.index(name), start, stop)
        return self.input_samples.column_part(INPUTS.index(name), start, stop)

    @property
    def outputs(self) -> np.ndarray:
        """len(time) x len(OUTPUTS); a long run's is read from disk whole: `signal` and
        `rows` read less."""
        return self.output_samples.array()

    @property
    def inputs(self) -> np.ndarray:
        """len(time) x len(INPUTS) (see `outputs`)."""
        return self.input_samples.array()

    def signal(self, name: str) -> np.ndarray:
        """One output or input at every kept sample."""
        if name in OUTPUTS:
            return self.output_samples.column(OUTPUTS.index(name))
        return self.input_samples.column(INPUTS.index(name))

    def rows(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Samples start to stop (excluded): their times, outputs and inputs."""
        outputs, inputs = self.output_samples.block(start, stop), self.input_samples.block(start, stop)
        return self.times.part(start, stop), outputs, inputs
