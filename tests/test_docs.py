"""The documentation's parts, without building the site (tests/test_site.py builds and opens it):
the file-format reference holds every key of every bundled file, every Modelica class is
documented, the diagrams hold what the code they are drawn from holds, the pages' markers and the
figure cache do what they say."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from dct_cosim.docsite import diagrams, gallery, house
from dct_cosim.docsite.reference import formats_page, key_readings, modelica_classes, reference_key
from dct_cosim.resources import MODELICA_DIR, SCENARIO_DIR, bundled_scenarios

REPOSITORY = Path(__file__).resolve().parents[1]  # where mkdocs.yml is


def _keys(table: dict, prefix: str = "") -> list[str]:
    keys = []
    for key, value in table.items():
        keys.append(prefix + key)
        if isinstance(value, dict):
            keys += _keys(value, f"{prefix}{key}.")
        elif isinstance(value, list) and value and all(isinstance(item, dict) for item in value):
            for item in value:
                keys += _keys(item, f"{prefix}{key}[].")
    return keys


def test_every_key_of_every_bundled_file_is_in_the_file_format_reference():
    documented = {role: {reading.key for reading in readings} for role, readings in key_readings().items()}
    files = {"scenario": bundled_scenarios(), "vehicle": sorted((SCENARIO_DIR / "vehicles").glob("*.toml")),
             "calibration": sorted((SCENARIO_DIR / "calibration").glob("*.toml")),
             "suite": sorted((SCENARIO_DIR / "suites").glob("*.toml"))}
    for role, paths in files.items():
        for path in paths:
            for key in _keys(tomllib.loads(path.read_text())):
                key = reference_key(key)
                assert key in documented[role], f"{path.name}: key {key!r} is not in the {role} file reference"
    # and each says what it expects, not only its type
    for readings in key_readings().values():
        for reading in readings:
            assert reading.expected not in ("number", "integer", "string", "boolean", "table", "numbers", "pairs"), \
                reading.key
    page = formats_page()
    assert "| `launch.pid.kp` | number | required |" in page


def test_every_modelica_class_has_its_documentation():
    classes = modelica_classes()
    files = sorted(MODELICA_DIR.rglob("*.mo"))
    assert len(classes) == len(files) and len(classes) > 40
    for name, _kind, description, info in classes:
        assert description and len(re.sub(r"<[^>]+>", "", info)) > 40, f"{name}: no Documentation(info=...)"


def test_every_key_of_the_bundled_sweep_and_problem_files_is_declared_and_documented():
    from dct_cosim.studies.calibrate import PROBLEM_KEYS
    from dct_cosim.studies.sweep import SWEEP_KEYS

    page = formats_page()
    for folder, declared in (("sweeps", SWEEP_KEYS), ("tuning", PROBLEM_KEYS)):
        for path in sorted((SCENARIO_DIR / folder).glob("*.toml")):
            for key in tomllib.loads(path.read_text()):
                assert key in declared, f"{path.name}: key {key!r} is not declared"
    for key in (*SWEEP_KEYS, *PROBLEM_KEYS):
        assert f"| `{key}` |" in page


# -- the diagrams, drawn from the code ---------------------------------------------------------------

def test_the_controller_diagram_holds_every_transition_and_every_shift_phase():
    from dct_cosim.control.shift_record import SEQUENCES
    from dct_cosim.control.tcu import AFTER_SHIFT, TRANSITIONS

    text = diagrams.controller_diagram()
    for phase, following in TRANSITIONS.items():
        for target in following:
            assert f"    {phase} --> {target}\n" in text, f"{phase} -> {target} is not drawn"
    assert f"shift --> {AFTER_SHIFT}" in text
    for kind, phases in SEQUENCES.items():
        ids = [f"{kind}_{phase}" for phase in phases]
        assert f"[*] --> {ids[0]}" in text and f"{ids[-1]} --> [*]" in text, kind
        for a, b in zip(ids, ids[1:], strict=False):
            assert f"{a} --> {b}" in text, f"{kind}: {a} -> {b} is not drawn"


def test_the_phases_table_has_a_row_per_phase_and_a_whole_first_sentence():
    from dct_cosim.control.drive_off import DRIVE_OFF_PHASES
    from dct_cosim.control.shifts import SHIFT_PHASES

    rows = diagrams.controller_phases_table().splitlines()[2:]
    assert [row.split("|")[1].strip() for row in rows] == \
        [name.replace("_", " ") for name in (*DRIVE_OFF_PHASES, *SHIFT_PHASES)]

    class Cited:
        """Follows the tables of Fig. 4 and Eq. 35, e.g. the launch's. A second sentence | not shown."""

    assert diagrams._first_sentence(Cited) == "Follows the tables of Fig. 4 and Eq. 35, e.g. the launch's."


def _modelica_text(path: Path) -> str:
    return re.sub(r"\s+", "", path.read_text())


def test_each_driveline_diagram_holds_every_component_and_connect_equation_of_its_model():
    for model in ("DCT.Driveline", "DCT.Driveline7"):
        text = diagrams.driveline_diagram(model)
        components, connections = diagrams.model_structure(model)
        assert len(components) >= 20 and len(connections) >= 25, model
        for component in components:
            assert re.search(rf"^    {component.name}\W", text, re.M), f"{model}: {component.name} is not drawn"
        edges = re.findall(r"^    (\w+) (?:---|-\.-) (\w+)$", text, re.M)
        assert sorted(edges) == sorted((c.a, c.b) for c in connections), model
        # every connect equation of the model's own files is one of them, none missed by the reader
        files = [MODELICA_DIR / "DCT" / "PartialDriveline.mo", MODELICA_DIR / "DCT" / f"{model.split('.')[1]}.mo"]
        written = sum(_modelica_text(path).count("connect(") for path in files)
        assert written == len(connections), f"{model}: {written} connect equations, {len(connections)} read"
    six, seven = (diagrams.model_structure(m)[0] for m in ("DCT.Driveline", "DCT.Driveline7"))
    assert sum(c.cls.endswith("IdealGear") for c in seven) == sum(c.cls.endswith("IdealGear") for c in six) + 1


def test_a_connect_to_an_unknown_component_is_an_error_naming_the_model(tmp_path):
    package = tmp_path / "Toy"
    package.mkdir()
    (package / "Model.mo").write_text('model Model "a toy"\n  Components.Inertia a "one";\n'
                                      "equation\n  connect(a.flange_b, b.flange_a);\nend Model;\n")
    with pytest.raises(ValueError, match=r"Toy.Model: connect\(a.flange_b, b.flange_a\)"):
        diagrams.driveline_diagram("Toy.Model", tmp_path)


def test_the_house_diagram_has_every_floor_and_no_arrow_up():
    text = diagrams.house_diagram()
    floors = house.floors()
    assert len(re.findall(r'^    floor\d+\["', text, re.M)) == len(floors)
    arrows = [(int(a), int(b)) for a, b in re.findall(r"^    floor(\d+) -->\|\d+\| floor(\d+)$", text, re.M)]
    assert arrows, "the floors import each other somewhere"
    # layout.md lists the floors from the ground up, so an import goes to a lower number
    assert all(below < above for above, below in arrows), arrows


# -- the pages' markers and the figure cache ----------------------------------------------------------

def test_an_unknown_marker_stops_the_build_naming_the_page_and_the_marker():
    from types import SimpleNamespace

    from dct_cosim.docsite import hook

    page = SimpleNamespace(file=SimpleNamespace(src_uri="model.md"))
    with pytest.raises(hook.SiteError, match=r"docs/model.md: <!-- diagram: gearwheel --> *: no diagram 'gearwheel'"):
        hook.on_page_markdown("text\n<!-- diagram: gearwheel -->\n", page)
    assert hook.MARKER.match("<!-- figures -->").group(1) == "figures"
    assert "a comment <!-- not a marker -->" == hook.on_page_markdown("a comment <!-- not a marker -->", page)


def test_a_cached_figure_is_not_made_again_and_a_failing_one_leaves_nothing(tmp_path):
    cheap = gallery.Figure(name="toy", title="Toy", caption="A toy.", commands=(("--version",),), images=())
    folder = tmp_path / f"toy-{gallery.figure_digest(cheap, 'inputs')}"
    folder.mkdir()
    (folder / gallery.DONE_FILE).write_text("{}")
    assert gallery.make_figure(cheap, "inputs", tmp_path) == (folder, False)
    # another image named is another figure: its digest differs
    assert gallery.figure_digest(cheap, "inputs") != gallery.figure_digest(
        gallery.Figure(**{**cheap.__dict__, "images": ("a.png",)}), "inputs")

    failing = gallery.Figure(name="bad", title="Bad", caption="Fails.", commands=(("no-such-command",),), images=())
    with pytest.raises(gallery.FigureError, match=r"figure 'bad': dct-cosim no-such-command exited with 2"):
        gallery.make_figure(failing, "inputs", tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [folder.name], "a failed figure leaves no folder"
