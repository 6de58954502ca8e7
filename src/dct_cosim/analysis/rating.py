"""Driveability grades: a rating model (per event class, feature -> grade transfer functions; the
lowest grade limits the event) read from a rating file, and the grades of a run's events
(`rate_events`). The events and their features are found and measured in driveability.py; what
a rating file may name is declared here. The model's assumptions are in docs/driveability.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dct_cosim.control.calibration import SHIFT_KINDS

if TYPE_CHECKING:  # (only the event's type is read here)
    from dct_cosim.analysis.driveability import Event

# what a rating file may name: the event classes (and kinds) find_events gives, and the features
# event_features measures (docs/driveability.md)
EVENT_CLASSES = ("launch", "tip_in", "tip_out", "stop", "creep", "shift", "kick_down", "change_of_mind", *SHIFT_KINDS)
FEATURES = ("peak_jerk_mps3", "rms_jerk_mps3", "vdv", "duration_s", "response_delay_s", "kick_mps2",
            "torque_hole_mps2", "torque_hole_s", "shuffle_mps2", "shuffle_decay", "engine_flare_rpm", "tie_up_Nm")



@dataclass(frozen=True)
class TransferFunction:
    """A feature's grade: piecewise linear through (value, grade) points, flat beyond the ends."""

    values: tuple[float, ...]
    grades: tuple[float, ...]
    source: str = ""

    def grade(self, value: float) -> float:
        return float(np.clip(np.interp(value, self.values, self.grades), 1.0, 10.0))


@dataclass(frozen=True)
class RatingModel:
    """Event class -> feature -> transfer function, and where each comes from. An event whose
    class the model does not cover is left unrated."""

    classes: Mapping[str, Mapping[str, TransferFunction]]
    source: str = ""

    def rate(self, event: Event) -> None:
        """Give `event` its grade: the lowest of its features' grades, and the feature that gave it."""
        functions = self.classes.get(event.event_class) or self.classes.get(event.kind)
        if not functions:
            return
        grades = {name: f.grade(event.features[name]) for name, f in functions.items() if name in event.features}
        if grades:
            event.limited_by = min(grades, key=lambda name: grades[name])
            event.grade = round(grades[event.limited_by], 2)


NO_RATING = RatingModel({}, "none: no published study that maps these features to a 1-10 grade was found "
                            "(docs/driveability.md); give a rating file")


def load_rating_model(path: Path | str) -> RatingModel:
    """A rating model from a TOML file: `source` (where its transfer functions come from), and per
    event class (`[events.<class>.<feature>]`) a feature's `points = [[value, grade], ...]` and
    optionally its own `source`."""
    from dct_cosim.files import ScenarioError, Table, read_with_overrides

    path = Path(path)
    root = Table(read_with_overrides(path), path)
    source = root.get("source", "string", expected="where the transfer functions come from (a study, a jury)")
    events = root.get("events", "table", expected="a table: event class -> feature -> transfer function")
    classes: dict[str, dict[str, TransferFunction]] = {}
    for event_class in events.data:
        if event_class not in EVENT_CLASSES:
            raise ScenarioError(f"{path}: key 'events.{event_class}': expected an event class, one of "
                                f"{', '.join(EVENT_CLASSES)}")
        features = events.get(event_class, "table", expected="a table: feature -> {points, source}")
        functions = {}
        for name in features.data:
            if name not in FEATURES:
                raise ScenarioError(f"{path}: key 'events.{event_class}.{name}': expected a feature, one of "
                                    f"{', '.join(FEATURES)}")
            table = features.get(name, "table", expected="a table: points, source")
            points = table.get("points", "pairs", expected="[[value, grade], ...]")
            if len(points) < 2 or any(not 1.0 <= grade <= 10.0 for _, grade in points):
                raise ScenarioError(f"{path}: key 'events.{event_class}.{name}.points': expected at least two "
                                    f"[value, grade] pairs with grades in 1..10, found {points}")
            functions[name] = TransferFunction(tuple(v for v, _ in points), tuple(g for _, g in points),
                                               table.get("source", "string", default=source))
            table.finish()
        classes[event_class] = functions
    root.finish()
    return RatingModel(classes, source)


def rate_events(events: list[Event], model: RatingModel = NO_RATING) -> dict:
    """Grade each event by `model`; per event class: count, worst and mean grade (None unrated),
    the worst event's start and the feature that limits it."""
    for event in events:
        model.rate(event)
    summary: dict[str, dict] = {}
    for event in events:
        entry = summary.setdefault(event.event_class, {"count": 0, "rated": 0, "worst": None, "mean": None,
                                                       "worst_start_s": None, "limited_by": None})
        entry["count"] += 1
        if event.grade is None:
            continue
        entry["rated"] += 1
        entry["mean"] = (event.grade if entry["mean"] is None else entry["mean"]) if entry["rated"] == 1 \
            else entry["mean"] + (event.grade - entry["mean"]) / entry["rated"]
        if entry["worst"] is None or event.grade < entry["worst"]:
            entry.update(worst=event.grade, worst_start_s=event.start_s, limited_by=event.limited_by)
    return {"model": model.source, "classes": summary}
