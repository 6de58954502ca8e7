"""Tests that can fail: each mended test against the mutation of the code it guards.

For every entry of MUTATIONS, a scratch copy of the source tree gets one deliberate fault (a text
replacement in one file) and the test that must catch it is run against the copy (pure Python,
`PYTHONPATH` at the copy's `src`); the entry passes when the test fails. A test that stays green
on its broken feature is reported as MISSED and the script exits 1.

    python benchmarks/mended_tests.py            # every entry
    python benchmarks/mended_tests.py 3 5        # entries 3 and 5
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREE = ("src", "tests", "scenarios", "modelica", "fmu/target", "fmu/runtime", "benchmarks", "docs", "pyproject.toml",
        "mkdocs.yml")


@dataclass(frozen=True)
class Mutation:
    """One fault: in `path`, `old` (found exactly once) becomes `new`; `test` must then fail."""

    key: str
    what: str
    path: str
    old: str
    new: str
    test: str


MUTATIONS = [
    Mutation("1", "the check after a scenario's name raises TypeError", "src/dct_cosim/inputs/scenario.py",
             '    description = root.get("description"',
             '    if root.data.get("mode") == "drive":\n        raise TypeError("mutant")\n'
             '    description = root.get("description"',
             "tests/test_faults.py::test_random_scenario_documents_never_give_a_traceback"),
    Mutation("2", "compare() raises ZeroDivisionError", "src/dct_cosim/analysis/compare.py",
             '    """Per-signal errors of `second` against `first` and a pass/fail verdict."""\n',
             '    """Per-signal errors of `second` against `first` and a pass/fail verdict."""\n'
             '    if len(second.time) > 3:\n        raise ZeroDivisionError("mutant")\n',
             "tests/test_faults.py::test_random_csv_logs_never_give_a_traceback"),
    Mutation("3", "a CLI that refuses every --out (exit 2, writes nothing)", "src/dct_cosim/cli.py",
             "    args = parser.parse_args(argv)\n",
             "    args = parser.parse_args(argv)\n    if getattr(args, 'out', None):\n        return 2\n",
             "tests/test_out_paths.py"),
    Mutation("4", "the speed follower's pedal law replaced by full brake", "src/dct_cosim/control/driver.py",
             "        if demand >= 0.0:\n", "        if False:\n",
             "tests/test_driver.py::test_the_speed_follower_reads_its_trace_as_one_lookup_a_step_would"),
    Mutation("5a", "the reference plant's car 3 % heavier", "src/dct_cosim/plants/reference/plant.py",
             '        self.mass = p["vehicle.m"] + p["vehicle.m_extra"]',
             '        self.mass = 1.03 * p["vehicle.m"] + p["vehicle.m_extra"]',
             "tests/test_reference.py::test_fmu_agrees_with_the_reference_model"),
    Mutation("5b", "the reference plant's engine inertia 10 % larger", "src/dct_cosim/plants/reference/plant.py",
             '        self.Ie, self.I1, self.I2, self.I3 = p["Ie"], p["I1"], p["I2"], p["I3"]',
             '        self.Ie, self.I1, self.I2, self.I3 = 1.1 * p["Ie"], p["I1"], p["I2"], p["I3"]',
             "tests/test_reference.py::test_fmu_agrees_with_the_reference_model"),
    Mutation("6", "a car's fuel figures drift (the model's mpg 10 % lower)", "src/dct_cosim/analysis/metrics.py",
             '"error": model / value - 1.0}', '"error": 0.9 * model / value - 1.0}',
             "tests/test_epa_cars.py::test_the_known_misses_have_not_moved"),
    Mutation("7", "the failed random drives are not kept", "src/dct_cosim/cli.py",
             "            write_drive(outcome.document, out / f\"{outcome.document['name']}.toml\")",
             "            pass",
             "tests/test_random_drives.py::test_the_cli_runs_random_drives_and_keeps_the_failures"),
    Mutation("8a", "a road-test car 10 % heavier than its record", "scenarios/vehicles/focus_2012_dps6.toml",
             '"vehicle.m" = 1473.9', '"vehicle.m" = 1621.3',
             "tests/test_performance.py::test_the_road_test_scenarios_through_the_cli"),
    Mutation("8b", "the FMU's integrator of first order (its trapezoidal stage made backward Euler)",
             "fmu/runtime/solver.c", "#define TRBDF2_D 0.29289321881345243", "#define TRBDF2_D 0.58578643762690485",
             "tests/test_benchmark.py"),
    Mutation("9", "the random drives' shift jerk limit loosened to 30 m/s3", "src/dct_cosim/studies/random_drives.py",
             "SHIFT_JERK = 15.0 ", "SHIFT_JERK = 30.0 ",
             "tests/test_battery.py::test_the_random_drives_judge_no_more_leniently_than_the_battery"),
    Mutation("11", "a signal raises wherever it lands, inside a step too", "src/dct_cosim/cosim/master.py",
             "    raising = (signal.default_int_handler, raise_interrupted)", "    raising = ()",
             "tests/test_faults.py::test_a_signal_at_any_moment_stops_the_run_between_two_steps"),
    Mutation("4b", "a closed plant leaves its extracted FMU behind", "src/dct_cosim/plants/plant.py",
             "            shutil.rmtree(self._unzip_dir, ignore_errors=True)", "            pass",
             "tests/test_faults.py::test_a_sweep_cleans_up_its_workers_extracted_fmus"),
    Mutation("13", "a block refuses a wrong step without saying why", "src/dct_cosim/export/slaves.py",
             'self.log(f"communication step {step_size!r} s: this block samples at the scenario\'s step "',
             'self.log(f"step {step_size!r} refused; "',
             "tests/test_closed_loop.py::test_a_block_refuses_a_step_other_than_its_scenarios"),
]


def _scratch(work: Path) -> Path:
    tree = work / "tree"
    for name in TREE:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, tree / name, ignore=shutil.ignore_patterns("__pycache__", "*.so", "compiled.json",
                                                                                 "build"))
        else:
            (tree / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(source, tree / name)
    return tree


def _pytest(test: str, tree: Path, cache: Path) -> tuple[int, float, str]:
    """Run a test against the tree: (exit code, seconds, its last line)."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "DCT_COSIM_PURE_PYTHON": "1", "DCT_COSIM_CACHE": str(cache),
           "PYTHONDONTWRITEBYTECODE": "1"}
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *test.split()],
                          cwd=tree, env=env, capture_output=True, text=True, timeout=1800)
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    return done.returncode, time.perf_counter() - start, lines[-1] if lines else done.stderr[-200:]


def check(mutation: Mutation, tree: Path, cache: Path) -> tuple[bool, float, str]:
    """Apply the mutation, run its test, undo it: (caught, seconds, the test's last line)."""
    path = tree / mutation.path
    original = path.read_text()
    if original.count(mutation.old) != 1:
        raise SystemExit(f"mutation {mutation.key}: {mutation.path} holds its text "
                         f"{original.count(mutation.old)} times (expected once)")
    path.write_text(original.replace(mutation.old, mutation.new))
    try:
        code, seconds, last = _pytest(mutation.test, tree, cache)
    finally:
        path.write_text(original)
    return code == 1, seconds, last


def main(keys: list[str]) -> int:
    chosen = [m for m in MUTATIONS if not keys or m.key in keys]
    missed = 0
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        tree = _scratch(work)
        for test in sorted({m.test for m in chosen}):  # each test passes on the tree as it is
            code, seconds, last = _pytest(test, tree, work / "cache")
            if code != 0:
                raise SystemExit(f"{test} fails without a mutation ({last}): mend it first")
            print(f"     baseline {test}: {last}", flush=True)
        for mutation in chosen:
            caught, seconds, last = check(mutation, tree, work / "cache")
            missed += not caught
            print(f"{mutation.key:>3}  {'caught' if caught else 'MISSED'}  {seconds:6.1f} s  {mutation.what}\n"
                  f"     {mutation.test}: {last}", flush=True)
    print(f"{len(chosen) - missed} of {len(chosen)} mutations caught")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
