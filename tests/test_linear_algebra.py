"""The FMU runtime's LU factorization and solves (fmu/runtime/linear_algebra.c), compiled with a
small harness and checked against numpy on systems that need row interchanges at every step,
sparse ones like the driveline's iteration matrices, and singular ones."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from conftest import HARNESS_DIR

from dct_cosim.resources import RUNTIME_DIR


@pytest.fixture(scope="module")
def solve(tmp_path_factory):
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.fail("gcc is not installed (.ci/run installs it)")
    program = tmp_path_factory.mktemp("linear_algebra") / "check"
    subprocess.run([gcc, "-O2", "-std=c99", "-Wall", "-Werror", f"-I{RUNTIME_DIR}",
                    str(HARNESS_DIR / "linear_algebra_check.c"), str(RUNTIME_DIR / "linear_algebra.c"),
                    "-o", str(program), "-lm"], check=True, capture_output=True, text=True)

    def run(systems: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray | None, np.ndarray | None]]:
        text = "".join(f"{len(b)}\n" + " ".join(repr(float(v)) for v in a.ravel()) + "\n"
                       + " ".join(repr(float(v)) for v in b) + "\n" for a, b in systems)
        lines = subprocess.run([str(program)], input=text, capture_output=True, text=True,
                               check=True).stdout.splitlines()
        def parse(line: str) -> np.ndarray | None:
            return None if line == "singular" else np.array(line.split(), dtype=float)

        return [(parse(lines[2 * i]), parse(lines[2 * i + 1])) for i in range(len(systems))]

    return run


def _relative_residual(a: np.ndarray, x: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a @ x - b).max() / (np.abs(a).max() * np.abs(x).max() + np.abs(b).max()))


def test_dense_systems_that_interchange_rows_at_every_step(solve):
    rng = np.random.default_rng(7)
    systems = []
    for n in (2, 3, 5, 23, 45):
        # a small diagonal under larger entries forces a pivot search that moves rows L
        # already holds multipliers for
        a = rng.normal(size=(n, n)) + np.diag(np.full(n, 1e-3))
        systems.append((a, rng.normal(size=n)))
    for (a, b), (dense, nonzeros) in zip(systems, solve(systems), strict=True):
        expected = np.linalg.solve(a, b)
        assert _relative_residual(a, dense, b) < 1e-13
        np.testing.assert_allclose(dense, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
        np.testing.assert_array_equal(nonzeros, dense)


def test_sparse_iteration_matrices_solve_alike_over_their_nonzeros(solve):
    rng = np.random.default_rng(11)
    systems = []
    for n in (8, 23, 45):
        # I - dh J for a chain of inertias and stiff couplings: mostly banded, a few far entries,
        # and rows scaled so that partial pivoting reorders them
        j = np.diag(rng.normal(scale=1e4, size=n)) + np.diag(rng.normal(size=n - 1), 1) \
            + np.diag(rng.normal(scale=3e4, size=n - 1), -1)
        j[rng.integers(0, n, 4), rng.integers(0, n, 4)] = rng.normal(scale=1e3, size=4)
        a = np.eye(n) - 3e-4 * j
        b = rng.normal(size=n)
        b[rng.integers(0, n, 3)] = 0.0
        systems.append((a, b))
    for (a, b), (dense, nonzeros) in zip(systems, solve(systems), strict=True):
        assert _relative_residual(a, dense, b) < 1e-13
        np.testing.assert_array_equal(nonzeros, dense)


def test_a_singular_matrix_is_reported(solve):
    a = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]])
    assert solve([(a, np.ones(3)), (np.zeros((2, 2)), np.ones(2))]) == [(None, None), (None, None)]
