"""Mutation testing: how many small faults in a module its fast unit tests catch.

mutmut 3.10.0 makes mutants of one module at a time (each a small change: an operator, a constant,
a condition), runs the tests that call the changed function against each mutant, and counts a
mutant killed when a test fails. The figures: per module the mutants, killed, survived, no tests
(no selected test calls that function), timeouts and suspicious ones, and the share killed; then
every mutant not killed, as file:line and the change.

    pip install -e '.[test]' -c constraints.txt          # mutmut is in the test extras
    nice -n 15 python benchmarks/mutation.py             # every module (a few minutes)
    nice -n 15 python benchmarks/mutation.py --modules pid,tables
    nice -n 15 python benchmarks/mutation.py --json      # the figures as JSON
    python benchmarks/mutation.py --modules pid --fail-under 0.9   # what CI runs (about 20 s)
    nice -n 15 python benchmarks/mutation.py --keep      # keep the scratch copy (mutmut browse there)

Everything happens in a scratch copy of the tree (src, tests, scenarios, modelica, fmu/target,
fmu/runtime, pyproject.toml, setup.py) in a temporary folder; this checkout is never written. The
tests run as pure Python (DCT_COSIM_PURE_PYTHON=1, and the copy has no compiled modules) on one
process, with PYTHONPATH at the copy: the editable install's `src` would otherwise be imported. That
is checked before each module's run: the module's tests must fail on a deliberately broken copy of
it. mutmut checks its own half (its "forced fail" step aborts the run unless the tests reach its
mutated copy). The FMU that some tests need is built once in the scratch cache (DCT_COSIM_CACHE).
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
import time
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREE = ("src", "tests", "scenarios", "modelica", "fmu/target", "fmu/runtime", "pyproject.toml", "setup.py")
DATA = ("scenarios", "modelica", "fmu/target", "fmu/runtime", "setup.py")  # mutmut copies src and tests itself
MUTMUT = "3.10.0"

# module -> (source, the fast unit tests that exercise it). tests/test_tables.py is not among the
# tables' tests: it tests the Modelica tables inside an FMU and never calls control/tables.py.
MODULES: dict[str, tuple[str, tuple[str, ...]]] = {
    "pid": ("src/dct_cosim/control/pid.py", ("tests/test_pid.py",)),
    "tables": ("src/dct_cosim/control/tables.py", ("tests/test_control_tables.py", "tests/test_driver.py",
                                                   "tests/test_pid.py::test_table_interpolates_and_holds_its_ends")),
    "files": ("src/dct_cosim/files.py", ("tests/test_files.py", "tests/test_scenario_files.py")),
    "contract": ("src/dct_cosim/contract.py", ("tests/test_contract.py",)),  # 2 s once the FMU is built
    "driveability": ("src/dct_cosim/analysis/driveability.py", ("tests/test_driveability_events.py",)),
    "filters": ("src/dct_cosim/analysis/filters.py", ("tests/test_filters.py", "tests/test_metrics.py",
                                            "tests/test_driveability_events.py")),
    "shifts": ("src/dct_cosim/control/shifts.py", ("tests/test_phases.py",)),
    "view": ("src/dct_cosim/control/view.py", ("tests/test_phases.py",)),
    "rating": ("src/dct_cosim/analysis/rating.py", ("tests/test_driveability_events.py",)),
    "drive_off": ("src/dct_cosim/control/drive_off.py", ("tests/test_phases.py",)),
    "schedule": ("src/dct_cosim/control/schedule.py", ("tests/test_schedule.py", "tests/test_phases.py")),
    "suite_file": ("src/dct_cosim/studies/suites/file.py", ("tests/test_suites.py",)),
    "suite_check": ("src/dct_cosim/studies/suites/check.py", ("tests/test_suites.py",)),
}
# the unit tests alone (pytest -m "not fmu"): a module's tests that run the FMU cover most of its
# functions and would make each mutant cost a run; the contract's tests read the FMU's description
NEEDS_FMU = {"contract"}
COLUMNS = ("killed", "survived", "no tests", "timeout", "suspicious")


@dataclass
class Survivor:
    """A mutant that no test killed."""

    name: str
    status: str
    line: int
    change: str


@dataclass
class Result:
    module: str
    source: str
    tests: list[str]
    counts: dict[str, int]
    seconds: float
    survivors: list[Survivor] = field(default_factory=list)

    @property
    def mutants(self) -> int:
        return sum(self.counts.values())

    @property
    def score(self) -> float:
        return self.counts["killed"] / self.mutants if self.mutants else 0.0


def say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)  # stdout is kept for the figures (--json)


def scratch_copy(work: Path) -> Path:
    tree = work / "tree"
    skip = shutil.ignore_patterns("__pycache__", "*.so", "compiled.json", "build", "*.egg-info", ".hypothesis",
                                  "mutants*")
    for name in TREE:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, tree / name, ignore=skip)
        else:
            (tree / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(source, tree / name)
    return tree


def environment(src: Path, cache: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(src), "DCT_COSIM_PURE_PYTHON": "1", "DCT_COSIM_CACHE": str(cache),
            "PYTHONDONTWRITEBYTECODE": "1"}


def pytest_arguments(module: str) -> list[str]:
    return [] if module in NEEDS_FMU else ["-m", "not fmu"]


def check_the_copy_is_tested(tree: Path, source: str, tests: list[str], cache: Path, arguments: list[str]) -> None:
    """The tests must pass on the copy and fail on a broken copy: else they test some other tree."""
    path = tree / source
    original = path.read_text()
    command = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *arguments, *tests]
    try:
        for broken in (False, True):
            path.write_text('raise RuntimeError("deliberately broken copy")\n' if broken else original)
            done = subprocess.run(command, cwd=tree, env=environment(tree / "src", cache), capture_output=True,
                                  text=True)
            if (done.returncode == 0) == broken:
                last = (done.stdout.strip().splitlines() or [done.stderr.strip()])[-1]
                raise SystemExit(f"{' '.join(tests)} {'pass on a broken' if broken else 'fail on the'} copy of "
                                 f"{source}: {last}")
    finally:
        path.write_text(original)


def configure(tree: Path, source: str, tests: list[str], mutants: str, arguments: list[str]) -> None:
    """mutmut reads setup.cfg where pyproject.toml has no [tool.mutmut] (the copy's has none)."""
    def listed(values: list[str] | tuple[str, ...]) -> str:
        return "".join(f"\n    {value}" for value in values)
    (tree / "setup.cfg").write_text(
        f"[mutmut]\nsource_paths = src\nonly_mutate = {source}\nmutants_dir = {mutants}\n"
        f"pytest_add_cli_args_test_selection ={listed(tests)}\nalso_copy ={listed(DATA)}\n"
        + (f"pytest_add_cli_args ={listed(arguments)}\n" if arguments else ""))


def mutmut(tree: Path, env: dict[str, str], *arguments: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mutmut", *arguments], cwd=tree, env=env, capture_output=True,
                          text=True)


def changes(tree: Path, env: dict[str, str], names: list[str]) -> dict[str, str]:
    """What each mutant changes, `old -> new`, from `mutmut show` (run in one process for all)."""
    if not names:
        return {}
    loop = ("import sys\nfrom mutmut.__main__ import cli\n"
            "for name in sys.argv[1:]:\n    cli.main(['show', name], standalone_mode=False)\n")
    done = subprocess.run([sys.executable, "-c", loop, *names], cwd=tree, env=env, capture_output=True, text=True,
                          check=True)
    found: dict[str, str] = {}
    for block in re.split(r"^# ", done.stdout, flags=re.MULTILINE)[1:]:
        name, _, diff = block.partition(":")
        lines = diff.splitlines()
        old = " / ".join(x[1:].strip() for x in lines if x.startswith("-") and not x.startswith("---"))
        new = " / ".join(x[1:].strip() for x in lines if x.startswith("+") and not x.startswith("+++"))
        found[name] = shorten(old, new)
    return found


def shorten(old: str, new: str, context: int = 25) -> str:
    """`old -> new` cut to what differs and a little around it."""
    same_start = len(os.path.commonprefix([old, new]))
    same_end = len(os.path.commonprefix([old[same_start:][::-1], new[same_start:][::-1]]))
    start = same_start - context if same_start > context + 10 else 0  # cut only where it saves some

    def cut(text: str) -> str:
        end = len(text) - same_end + context
        end = end if end < len(text) - 10 else len(text)
        return ("..." if start else "") + text[start:end] + ("..." if end < len(text) else "")
    return f"{cut(old)}  ->  {cut(new) if new else '(removed)'}"


def run_module(module: str, tree: Path, cache: Path) -> Result:
    source, tests = MODULES[module]
    selected = [*tests]
    mutants = f"mutants-{module}"
    start = time.perf_counter()
    arguments = pytest_arguments(module)
    check_the_copy_is_tested(tree, source, selected, cache, arguments)
    configure(tree, source, selected, mutants, arguments)
    # the folder must be there before Python starts: a PYTHONPATH entry missing at start-up is
    # remembered as missing, and the editable install's src would be imported in its place
    (tree / mutants / "src").mkdir(parents=True)
    env = environment(tree / mutants / "src", cache)
    done = mutmut(tree, env, "run", "--max-children", "1")  # one process: the machine is shared
    (tree / f"{mutants}.log").write_text(done.stdout + done.stderr)
    if done.returncode != 0:
        raise SystemExit(f"mutmut run for {module} failed (exit {done.returncode}):\n{done.stdout[-3000:]}")
    seconds = time.perf_counter() - start
    status = dict(line.strip().rsplit(": ", 1) for line in
                  mutmut(tree, env, "results", "--all=true").stdout.splitlines() if ": " in line)
    counts = {column: sum(value == column for value in status.values()) for column in COLUMNS}
    counts["other"] = len(status) - sum(counts.values())  # mutmut's rarer statuses, e.g. segfault
    if not counts["killed"]:
        raise SystemExit(f"no mutant of {source} was killed: the tests do not reach the mutated copy")
    # where each mutant is in the source: mutmut's record of the file (line, column, end line, end column)
    spans = json.loads((tree / mutants / f"{source}.meta").read_text())["source_span_by_key"]
    alive = sorted((name for name, value in status.items() if value != "killed"),
                   key=lambda name: (spans.get(name, [0])[0], name))
    text = changes(tree, env, alive)
    survivors = [Survivor(name, status[name], spans.get(name, [0])[0], text.get(name, "?")) for name in alive]
    return Result(module, source, selected, counts, seconds, survivors)


def table(results: list[Result]) -> str:
    columns = ["module", "mutants", *COLUMNS, "killed %", "time s"]
    rows = [columns] + [[r.module, str(r.mutants), *(str(r.counts[c]) for c in COLUMNS), f"{100 * r.score:.1f}",
                         f"{r.seconds:.0f}"] for r in results]
    widths = [max(len(row[i]) for row in rows) for i in range(len(columns))]
    lines = ["  ".join(x.rjust(w) for x, w in zip(row, widths, strict=True)) for row in rows]
    if any(r.counts["other"] for r in results):
        lines.append("(mutants counts also mutmut's rarer statuses, e.g. segfault)")
    return "\n".join(lines)


def report(results: list[Result]) -> str:
    parts = [table(results), ""]
    for r in results:
        parts.append(f"{r.source}: {len(r.survivors)} not killed")
        parts += [f"  {r.source}:{s.line}  [{s.status}]  {s.change}" for s in r.survivors]
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modules", default=",".join(MODULES), help=f"comma-separated, of {', '.join(MODULES)}")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--keep", action="store_true", help="keep the scratch folder (mutmut browse works there)")
    parser.add_argument("--fail-under", type=float, default=0.0, metavar="SHARE",
                        help="exit 1 if a module's share of mutants killed is below this (CI: 0.9)")
    args = parser.parse_args(argv)
    modules = [m.strip() for m in args.modules.split(",") if m.strip()]
    if unknown := [m for m in modules if m not in MODULES]:
        parser.error(f"unknown module {unknown[0]!r} (known: {', '.join(MODULES)})")
    try:
        if version("mutmut") != MUTMUT:
            say(f"mutmut {version('mutmut')} is installed; these figures were made with {MUTMUT}")
    except PackageNotFoundError:
        raise SystemExit(f"mutmut is not installed: pip install -c constraints.txt mutmut=={MUTMUT}") from None
    work = Path(tempfile.mkdtemp(prefix="dct-mutation-"))
    start = time.perf_counter()
    try:
        tree = scratch_copy(work)
        results = []
        for module in modules:
            say(f"{module}: mutating {MODULES[module][0]} ...")
            results.append(run_module(module, tree, work / "cache"))
            say(f"{module}: {results[-1].counts['killed']} of {results[-1].mutants} killed "
                f"in {results[-1].seconds:.0f} s")
    finally:
        if args.keep:
            say(f"scratch folder kept: {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)
    total = time.perf_counter() - start
    if args.json:
        print(json.dumps({"mutmut": version("mutmut"), "seconds": round(total, 1), "modules": [
            {"module": r.module, "source": r.source, "tests": r.tests, "mutants": r.mutants, **r.counts,
             "score": round(r.score, 4), "seconds": round(r.seconds, 1),
             "survivors": [{"line": s.line, "status": s.status, "change": s.change, "mutant": s.name}
                           for s in r.survivors]} for r in results]}, indent=2))
    else:
        print(report(results))
        print(f"\n{total:.0f} s in all")
    weak = [r for r in results if r.score < args.fail_under]
    for r in weak:
        say(f"{r.module}: {r.score:.1%} of its mutants killed, below {args.fail_under:.0%}")
    return 1 if weak else 0


if __name__ == "__main__":
    sys.exit(main())
