"""Arrays, interpolation tables and algebraic loops through the same pipeline as the Driveline."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.interpolate import RegularGridInterpolator
from scipy.linalg import expm
from scipy.optimize import fsolve

from dct_cosim.plants.build import BuildError, build_fmu
from dct_cosim.plants.plant import FmuPlant, PlantError

# DCTTests.TableInterpolation
CURVE_KNOTS, CURVE_VALUES = [-1.0, 0.0, 0.5, 2.0, 3.5], [2.0, -1.0, 4.0, 4.5, 0.0]
MAP_KNOTS_1, MAP_KNOTS_2 = [0.0, 1.0, 3.0], [-2.0, 0.0, 1.0, 4.0]
MAP_VALUES = [[1.0, 2.0, 3.0, 4.0], [2.0, 2.0, -1.0, 0.0], [5.0, 6.0, 7.0, 9.0]]


class Slave:
    """An initialised FMU2Slave with value references by name."""

    def __init__(self, path, parameters: dict[str, float] | None = None) -> None:
        description = read_model_description(str(path))
        self.refs = {v.name: v.valueReference for v in description.modelVariables}
        self.messages: list[str] = []
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=description.coSimulation.modelIdentifier, instanceName="test")
        self.fmu.instantiate(loggingOn=False)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if parameters:
            self.set(parameters)
        self.fmu.exitInitializationMode()

    def set(self, values: dict[str, float]) -> None:
        self.fmu.setReal([self.refs[n] for n in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.refs[n] for n in names])


def _table_points(rng: np.random.Generator, n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    # the knots themselves, points outside both ends, and random points between
    u1 = np.concatenate([CURVE_KNOTS, MAP_KNOTS_1, [-5.0, 9.0], rng.uniform(-2.0, 5.0, n)])
    u2 = np.concatenate([[0.0] * len(CURVE_KNOTS), MAP_KNOTS_2[:3], [-9.0, 7.0], rng.uniform(-3.0, 6.0, n)])
    return u1, u2


def _evaluate(slave: Slave, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    out = []
    for a, b in zip(u1, u2, strict=True):
        slave.set({"u1": a, "u2": b})
        out.append(slave.get("y_curve", "y_map"))
    return np.array(out)


def _expected(u1, u2, curve_values=CURVE_VALUES, map_values=MAP_VALUES):
    curve = np.interp(u1, CURVE_KNOTS, curve_values)  # numpy holds the end values, as the table does
    grid = RegularGridInterpolator((MAP_KNOTS_1, MAP_KNOTS_2), np.array(map_values))
    points = np.column_stack([np.clip(u1, MAP_KNOTS_1[0], MAP_KNOTS_1[-1]),
                              np.clip(u2, MAP_KNOTS_2[0], MAP_KNOTS_2[-1])])
    return curve, grid(points)


def test_tables_match_numpy_and_scipy_at_knots_between_and_outside(fmu):
    u1, u2 = _table_points(np.random.default_rng(7))
    out = _evaluate(Slave(fmu("DCTTests.TableInterpolation")), u1, u2)
    curve, surface = _expected(u1, u2)
    assert np.max(np.abs(out[:, 0] - curve)) < 1e-12
    assert np.max(np.abs(out[:, 1] - surface)) < 1e-12


def test_array_parameters_are_tunable_through_the_fmu(fmu):
    path = fmu("DCTTests.TableInterpolation")
    names = {v.name: v for v in read_model_description(str(path)).modelVariables}
    assert names["map.values[2,3]"].causality == "parameter" and names["curve.knots[4]"].variability == "tunable"
    curve_values = list(CURVE_VALUES)
    curve_values[2] = 10.0
    map_values = [list(row) for row in MAP_VALUES]
    map_values[1][2] = 3.5
    slave = Slave(path, {"curve.values[3]": 10.0, "map.values[2,3]": 3.5})
    u1, u2 = _table_points(np.random.default_rng(8), 100)
    out = _evaluate(slave, u1, u2)
    curve, surface = _expected(u1, u2, curve_values, map_values)
    assert np.max(np.abs(out[:, 0] - curve)) < 1e-12
    assert np.max(np.abs(out[:, 1] - surface)) < 1e-12


def test_knots_that_do_not_increase_are_an_fmi_error_naming_the_table(fmu):
    plant = FmuPlant(fmu("DCTTests.TableInterpolation"), ["u1", "u2"], ["y_curve"])
    with pytest.raises(PlantError, match=r"'curve\.spacing\[2\]' = -1\.5 is outside"):
        plant.start({"curve.knots[3]": -1.5})  # below knot 2
    plant.close()


def test_inertia_chain_built_with_arrays_oscillates_at_its_analytic_eigenfrequencies(fmu):
    # DCTTests.InertiaChain: n = 4 inertias J = 0.01 and springs c = 1000, fixed at one end.
    # Eigenfrequencies of a fixed-free chain: w_k = 2 sqrt(c/J) sin((2k-1) pi / (2 (2n+1))).
    n, j, c = 4, 0.01, 1000.0
    stiffness = np.diag([2 * c] * (n - 1) + [c]) - np.diag([c] * (n - 1), 1) - np.diag([c] * (n - 1), -1)
    squared, shapes = np.linalg.eigh(stiffness / j)
    path = fmu("DCTTests.InertiaChain")
    for k in range(1, n + 1):
        omega = 2 * np.sqrt(c / j) * np.sin((2 * k - 1) * np.pi / (2 * (2 * n + 1)))
        assert abs(np.sqrt(squared[k - 1]) - omega) < 1e-9 * omega
        angle = 0.01 * shapes[:, k - 1] / np.max(np.abs(shapes[:, k - 1]))
        twist = -np.diff(np.concatenate([[0.0], angle]))  # spring i: angle of i-1 minus angle of i
        start = {f"spring[{i + 1}].phi_rel": twist[i] for i in range(n)}
        periods = 5 * 2 * np.pi / omega
        result = simulate_fmu(path, stop_time=periods, output_interval=periods / 2000, start_values=start,
                              relative_tolerance=1e-8)
        # released from a mode shape, every spring swings as twist_i cos(w_k t)
        for i in range(n):
            analytic = twist[i] * np.cos(omega * result["time"])
            assert np.max(np.abs(result[f"twist[{i + 1}]"] - analytic)) < 1e-3 * np.max(np.abs(twist))


def test_coupled_nonlinear_algebraic_loop_against_scipy(fmu):
    # DCTTests.AlgebraicLoop: y1 + a y2^3 = u + x, y1^3 - y2 + exp(0.1 y1 y2) = 2u, a = 2
    path = fmu("DCTTests.AlgebraicLoop")
    kernel = extract(str(path))
    with open(f"{kernel}/sources/model_kernel.c") as source:
        assert "MODEL_BLOCK_SIZE[] = { 2," in source.read()  # one coupled 2x2 block
    slave = Slave(path)
    worst = 0.0
    for k in range(200):
        u = 1.0 + 0.5 * np.sin(0.05 * k)
        slave.set({"u": u})
        slave.fmu.doStep(0.01 * k, 0.01)
        x, y1, y2 = slave.get("x", "y1", "y2")
        solution = fsolve(lambda y, u=u, x=x: [y[0] + 2 * y[1] ** 3 - u - x,
                                                y[0] ** 3 - y[1] + np.exp(0.1 * y[0] * y[1]) - 2 * u],
                          [y1, y2], xtol=1e-14)
        worst = max(worst, abs(solution[0] - y1), abs(solution[1] - y2))
    assert worst < 1e-10


def test_matrix_expressions_lower_to_the_analytic_solution(fmu):
    # DCTTests.MatrixDecay: der(x) = -A x + b, x(0) = (1, 1)
    a, b, x0 = np.array([[1.0, 2.0], [3.0, 4.0]]), np.ones(2), np.ones(2)
    result = simulate_fmu(fmu("DCTTests.MatrixDecay"), stop_time=2.0, output_interval=0.01,
                          output=["x[1]", "x[2]", "x_sum", "x_dot_b"], relative_tolerance=1e-8)
    steady = np.linalg.solve(a, b)
    analytic = np.array([steady + expm(-a * t) @ (x0 - steady) for t in result["time"]])
    assert np.max(np.abs(result["x[1]"] - analytic[:, 0])) < 1e-5
    assert np.max(np.abs(result["x[2]"] - analytic[:, 1])) < 1e-5
    # the reductions are exact functions of the states
    assert np.max(np.abs(result["x_sum"] - (result["x[1]"] + result["x[2]"]))) < 1e-14
    assert np.max(np.abs(result["x_dot_b"] - (result["x[1]"] * b[0] + result["x[2]"] * b[1]))) < 1e-14


def test_a_model_without_units_is_a_valid_fmu(fmu):
    path = fmu("DCTTests.TableInterpolation")
    assert validate_fmu(str(path)) == []
    assert read_model_description(str(path)).unitDefinitions == []


def test_unsupported_constructs_are_build_errors_naming_them(tmp_path):
    library = tmp_path / "modelica" / "Probe"
    library.mkdir(parents=True)
    (library / "package.mo").write_text("package Probe\nend Probe;\n")
    (library / "Labelled.mo").write_text(
        'within Probe;\nmodel Labelled\n  parameter String label = "a";\n  Real x(start=0);\n'
        "equation\n  der(x) = 1;\nend Labelled;\n")
    with pytest.raises(BuildError, match="value-type string of label"):
        build_fmu("Probe.Labelled", out_dir=tmp_path / "build", modelica_dir=tmp_path / "modelica")
