"""Golden traces for regression, in the FMI cross-check layout.

For each case, `tests/golden/` holds `<case>_in.csv` (the FMU inputs a closed-loop run
applied, one row per communication step), `<case>_ref.csv` (FMU outputs of that run),
`<case>_start.json` (the states of its settled start, as FMU start values) and
`tolerances.toml` (bands per signal, fractions of the signal's range). The regression test
replays the inputs open loop into the FMU with fmpy's `simulate_fmu` and compares.

The traces are made by this project's own code, so they are a regression check (did a change move
the FMU's numbers?), not a validation: what validates the plant is its agreement with the
independent reference plant (the paper's equations, tests/test_reference.py), the analytic cases
and the energy account. Regenerate on purpose, after a deliberate change of the model or its
integrator:

    python -m dct_cosim.analysis.golden --update
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from dct_cosim.contract import INPUTS
from dct_cosim.cosim.master import run
from dct_cosim.files import write_atomic
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR

GOLDEN_DIR = Path(__file__).resolve().parents[3] / "tests" / "golden"
CASES = ("upshift_1_2", "downshift_5_4")
SIGNALS = ["engine_speed", "clutch_input_speed", "solid_shaft_speed", "hollow_shaft_speed", "output_shaft_speed",
           "vehicle_speed", "clutch1_torque", "clutch2_torque", "output_shaft_torque"]
REFERENCE_EVERY = 10  # reference rows every 10 communication steps


def _csv(header: list[str], table: np.ndarray, fmt: str = "%.12g") -> bytes:
    lines = [",".join(header)] + [",".join(fmt % v for v in row) for row in table]
    return ("\n".join(lines) + "\n").encode()


def update(cases: tuple[str, ...] = CASES, folder: Path = GOLDEN_DIR) -> list[Path]:
    """Run each case closed loop and write its input and reference files."""
    written = []
    for case in cases:
        result = run(load_scenario(SCENARIO_DIR / f"{case}.toml"), progress=False)
        if result.status != "ok":
            raise RuntimeError(f"{case}: {result.error}")
        inputs = np.column_stack([result.time, result.inputs])
        write_atomic(folder / f"{case}_in.csv", _csv(["time", *INPUTS], inputs, "%.17g"))
        rows = slice(0, None, REFERENCE_EVERY)
        reference = np.column_stack([result.time[rows]] + [result.signal(s)[rows] for s in SIGNALS])
        write_atomic(folder / f"{case}_ref.csv", _csv(["time"] + SIGNALS, reference))
        # the settled start the run began from (states as FMU start values), for the replay
        write_atomic(folder / f"{case}_start.json", (json.dumps(result.start_values, indent=1) + "\n").encode())
        written += [folder / f"{case}_in.csv", folder / f"{case}_ref.csv", folder / f"{case}_start.json"]
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--update", action="store_true", help="rewrite the golden traces from the current model")
    args = parser.parse_args(argv)
    if not args.update:
        parser.print_help()
        return 2
    for path in update():
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
