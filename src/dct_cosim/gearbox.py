"""The gearboxes the Modelica library offers, declared once: each Driveline class's forward gears,
which input shaft (clutch) each gear sits on, which final drive it reaches the output through, and
the names of its gears' synchronizers. A vehicle file names its driveline; everything that depends
on the gear count or layout (the FMU built, the TCU's schedule and shafts, the settled starts, the
metrics) reads it from here."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

Shaft = Literal["odd", "even"]  # the solid shaft (CL1, odd gears and reverse), the hollow shaft (CL2, even)
SHAFTS: tuple[Shaft, ...] = get_args(Shaft)


@dataclass(frozen=True)
class Gearbox:
    """A Driveline class of the Modelica library and its gear layout."""

    model: str                            # the Modelica class, e.g. DCT.Driveline
    forward_gears: tuple[int, ...]        # 1 .. top gear
    second_final_drive: tuple[int, ...]   # gears (-1 reverse) that reach the output through ia2; the rest ia1
    description: str

    @property
    def top_gear(self) -> int:
        return self.forward_gears[-1]

    @property
    def gears(self) -> tuple[int, ...]:
        """Every gear: the forward ones and reverse (-1)."""
        return (*self.forward_gears, -1)

    @property
    def ratio_parameters(self) -> tuple[str, ...]:
        """The FMU parameters of the gear ratios: i1 .. iN and iR."""
        return (*(f"i{gear}" for gear in self.forward_gears), "iR")

    def __reduce__(self) -> tuple[type, tuple[str, tuple[int, ...], tuple[int, ...], str]]:
        # copied and pickled by its fields (a compiled frozen class has no settable attributes)
        return Gearbox, (self.model, self.forward_gears, self.second_final_drive, self.description)

    def final_drive_parameter(self, gear: int) -> str:
        """ia1 or ia2: the final drive a gear reaches the output through."""
        return "ia2" if gear in self.second_final_drive else "ia1"


def shaft_of(gear: int) -> Shaft:
    """The input shaft a gear sits on: even gears on the hollow shaft (CL2), odd gears and reverse
    on the solid shaft (CL1), in every gearbox of the library."""
    return "even" if gear > 0 and gear % 2 == 0 else "odd"


def other_shaft(shaft: Shaft) -> Shaft:
    """The input shaft that is not `shaft`."""
    return "even" if shaft == "odd" else "odd"


def sync_name(gear: int) -> str:
    """The Modelica name of a gear's synchronizer (sync1 .., syncR)."""
    return "syncR" if gear == -1 else f"sync{gear}"


SIX_SPEED = Gearbox("DCT.Driveline", (1, 2, 3, 4, 5, 6), (3, 4),
                    "six speeds after Liu et al. (2009): transfer shaft 1 gears 1, 2, 5, 6, R; shaft 2 gears 3, 4")
SEVEN_SPEED = Gearbox("DCT.Driveline7", (1, 2, 3, 4, 5, 6, 7), (3, 6, 7, -1),
                      "seven speeds in Hyundai-Kia's 7DCT layout: transfer shaft 1 gears 1, 2, 4, 5; "
                      "shaft 2 gears 3, 6, 7, R")
GEARBOXES = {gearbox.model: gearbox for gearbox in (SIX_SPEED, SEVEN_SPEED)}
DEFAULT = SIX_SPEED
MAX_FORWARD_GEARS = max(gearbox.top_gear for gearbox in GEARBOXES.values())
