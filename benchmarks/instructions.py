"""Instructions, not seconds: the 1-2 upshift's closed loop against the FMU alone, counted by
valgrind (callgrind), the same on a loaded machine as on an idle one.

Three processes run under callgrind: the set-up alone (the scenario read, the plant loaded and
started), the set-up and the closed-loop run, the set-up and the run's recorded inputs replayed
into the FMU from C (`FmuPlant.replay`, the limit of this design). The differences are the
instructions of a run's steps and of the FMU's own work on them; their ratio is the closed loop
as a multiple of the FMU alone, the figure `run.py` times.

    python benchmarks/instructions.py          # needs valgrind (Debian: apt-get install valgrind)
    python benchmarks/instructions.py --json
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import sys
import numpy as np
from dct_cosim.cosim.master import make_plant, run
from dct_cosim.inputs.scenario import load_scenario
from dct_cosim.resources import SCENARIO_DIR
what, inputs = sys.argv[1], np.load(sys.argv[2])
scenario = load_scenario(SCENARIO_DIR / "upshift_1_2.toml")
plant = make_plant()
if what == "loop":
    run(scenario, plant=plant, progress=False)
else:
    plant.start(start_inputs={"gear_odd": inputs[0, 3], "gear_even": inputs[0, 4]})
    if what == "replay":
        plant.replay(inputs[:-1], scenario.step_s)
"""


def instructions(what: str, inputs: Path) -> int:
    """Instructions callgrind counts for one probe process."""
    done = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, "-c",
                           PROBE, what, str(inputs)], capture_output=True, text=True, check=False)
    found = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode != 0 or not found:
        raise RuntimeError(f"callgrind of the {what} probe failed:\n{done.stderr[-2000:]}")
    return int(found.group(1))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print JSON only")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        print("instructions.py: valgrind is not installed (Debian: apt-get install valgrind)", file=sys.stderr)
        return 1
    sys.path.insert(0, str(ROOT / "src"))
    import numpy as np

    from dct_cosim import compilation
    from dct_cosim.cosim.master import run
    from dct_cosim.inputs.scenario import load_scenario
    from dct_cosim.resources import SCENARIO_DIR

    scenario = load_scenario(SCENARIO_DIR / "upshift_1_2.toml")
    result = run(scenario, progress=False)
    steps = len(result.time) - 1
    with tempfile.TemporaryDirectory() as folder:
        inputs = Path(folder) / "inputs.npy"
        np.save(inputs, result.inputs)
        with ThreadPoolExecutor(max_workers=min(3, os.cpu_count() or 1)) as pool:
            base, loop, replay = pool.map(lambda what: instructions(what, inputs), ("start", "loop", "replay"))
    figures = {
        "steps": steps,
        "controller": compilation.MODE,
        "closed_loop_per_step": (loop - base) / steps,
        "fmu_alone_per_step": (replay - base) / steps,
        "ratio_vs_fmu_alone_from_c": (loop - base) / (replay - base),
        "python_share_vs_fmu": (loop - replay) / (replay - base),
    }
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        print(f"1-2 upshift, {steps} steps of 1 ms, instructions counted by callgrind ({compilation.MODE}):")
        print(f"  closed loop {figures['closed_loop_per_step'] / 1e3:.1f} k a step, the FMU alone from C "
              f"{figures['fmu_alone_per_step'] / 1e3:.1f} k: {figures['ratio_vs_fmu_alone_from_c']:.2f} x; what is "
              f"not the FMU's {figures['python_share_vs_fmu']:.2f} x the FMU's")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
