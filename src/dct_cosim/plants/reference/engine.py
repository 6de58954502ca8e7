"""The paper's engine as the reference plant has it (Fig. 3, with the data of the vehicle file): a
full-load curve, a closed-throttle drag, an idle governor and a pedal map, and the lags between
the throttle and the torque (the manifold's filling, the induction, the spark and the air paths of
the torque intervention), as DCT.Sources.Engine has them."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from dct_cosim.plants.plant import PlantError


def _array(parameters: Mapping[str, float], name: str) -> list[float]:
    """The values of an array parameter held as scalars 'name[1]', 'name[2]', ..."""
    values: list[float] = []
    while f"{name}[{len(values) + 1}]" in parameters:
        values.append(parameters[f"{name}[{len(values) + 1}]"])
    if not values:
        raise PlantError(f"reference plant: no values for the array parameter {name!r}")
    return values


class PaperEngine:
    """The engine's data, read from the plant's parameters, and its torque at a speed and pedal."""

    def __init__(self, p: Mapping[str, float]) -> None:
        self.map_w = _array(p, "engine.fullLoad.knots")
        self.map_t = _array(p, "engine.fullLoad.values")
        self.pedal_w = _array(p, "engine.partLoad.knots_1")
        self.pedal_p = _array(p, "engine.partLoad.knots_2")
        self.pedal_map = np.array([[p[f"engine.partLoad.values[{i},{j}]"] for j in range(1, len(self.pedal_p) + 1)]
                                   for i in range(1, len(self.pedal_w) + 1)])
        self.drag0, self.drag_slope = p["engine.T_drag_0"], p["engine.T_drag_slope"]
        self.t_spark, self.t_air = p["engine.t_spark"], p["engine.t_air"]
        # manifold filling and induction lags, as DCT.Sources.Engine has them
        self.filling = 4.0 * math.pi * p["engine.V_manifold"] / (
            p["engine.eta_volumetric"] * p["engine.V_displacement"])
        self.phi_induction = p["engine.phi_induction"]
        self.w_filling_min = p["engine.w_filling_min"]
        self.w_idle, self.k_idle, self.t_idle_max = p["engine.w_idle"], p["engine.k_idle"], p["engine.T_idle_max"]

    def torque(self, w: float, throttle: float) -> float:
        """Te(w, throttle): full-load curve, closed-throttle drag and idle governor (Fig. 3)."""
        return self.torques(w, throttle)[0]

    def pedal_fraction(self, w: float, throttle: float) -> float:
        """The pedal map: the fraction of the way from drag to full load the throttle asks for,
        bilinear in (speed, pedal), held at the edges, as DCT.Tables.Table2D."""
        throttle = min(max(throttle, 0.0), 1.0)
        by_speed = [float(np.interp(w, self.pedal_w, column)) for column in self.pedal_map.T]
        return float(np.interp(throttle, self.pedal_p, by_speed))

    def torques(self, w: float, throttle: float, charge: float | None = None) -> tuple[float, float, float]:
        """(demand, full load, closed throttle) at speed w with the cylinders' `charge` (a pedal
        map fraction; None: the one the pedal `throttle` asks for, without the manifold's lag)."""
        full = float(np.interp(w, self.map_w, self.map_t))
        closed = -(self.drag0 + self.drag_slope * abs(w))
        fraction = self.pedal_fraction(w, throttle) if charge is None else charge
        idle = min(max(self.k_idle * (self.w_idle - w), 0.0), self.t_idle_max)
        return min(closed + fraction * (full - closed) + idle, full), full, closed
