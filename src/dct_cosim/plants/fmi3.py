"""The FMI 3.0 description of a model, from its FMI 2.0 one: one source for both versions.

The kernel, the value references and the ModelStructure are the same; FMI 3.0 types its
variables by element (Float64, Int32, Boolean), refers to variables by value reference rather
than by index, declares the independent variable (time, read only, after the state
derivatives' value references) and lists the sources in sources/buildDescription.xml.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
COPIED = ("name", "valueReference", "description", "causality", "variability", "initial")
TYPE_ATTRIBUTES = ("unit", "min", "max", "start", "nominal")


def _child(element: ElementTree.Element, path: str) -> ElementTree.Element:
    found = element.find(path)
    if found is None:
        raise ValueError(f"FMI 2.0 model description: no {path} in <{element.tag}>")
    return found


def _attribute(element: ElementTree.Element, key: str) -> str:
    value = element.get(key)
    if value is None:
        raise ValueError(f"FMI 2.0 model description: <{element.tag}> has no {key}")
    return value


def description_from_fmi2(fmi2_xml: str, time_reference: int) -> str:
    """modelDescription.xml text for FMI 3.0 of the same model and binaries."""
    source = ElementTree.fromstring(fmi2_xml)
    variables = _child(source, "ModelVariables").findall("ScalarVariable")
    reference_of = {index: _attribute(v, "valueReference") for index, v in enumerate(variables, start=1)}

    root = ElementTree.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": _attribute(source, "modelName"),
        "instantiationToken": _attribute(source, "guid"),
        "description": source.get("description", ""), "generationTool": source.get("generationTool", ""),
        "variableNamingConvention": source.get("variableNamingConvention", "flat")})
    identifier = _attribute(_child(source, "CoSimulation"), "modelIdentifier")
    common = {"modelIdentifier": identifier, "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
              "providesDirectionalDerivatives": "false"}
    ElementTree.SubElement(root, "ModelExchange", {**common, "needsCompletedIntegratorStep": "false"})
    ElementTree.SubElement(root, "CoSimulation", {
        **common, "canHandleVariableCommunicationStepSize": "true", "hasEventMode": "false",
        "providesIntermediateUpdate": "false", "canReturnEarlyAfterIntermediateUpdate": "false"})
    for name in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        element = source.find(name)
        if element is not None:
            root.append(element)

    model_variables = ElementTree.SubElement(root, "ModelVariables")
    ElementTree.SubElement(model_variables, "Float64", {
        "name": "time", "valueReference": str(time_reference), "causality": "independent",
        "variability": "continuous", "description": "Simulation time"})
    for variable in variables:
        typed = next(child for child in variable if child.tag in TYPES)
        attributes = {key: value for key in COPIED if (value := variable.get(key)) is not None}
        attributes.update({key: value for key in TYPE_ATTRIBUTES if (value := typed.get(key)) is not None})
        if typed.tag != "Real":
            attributes.pop("unit", None)
        derivative = typed.get("derivative")
        if derivative is not None:
            attributes["derivative"] = reference_of[int(derivative)]
        ElementTree.SubElement(model_variables, TYPES[typed.tag], attributes)

    structure = ElementTree.SubElement(root, "ModelStructure")
    old = _child(source, "ModelStructure")
    for section, tag in (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative"),
                         ("InitialUnknowns", "InitialUnknown")):
        for unknown in old.findall(f"{section}/Unknown"):
            attributes = {"valueReference": reference_of[int(_attribute(unknown, "index"))]}
            dependencies = unknown.get("dependencies")
            if dependencies is not None:
                attributes["dependencies"] = " ".join(reference_of[int(i)] for i in dependencies.split())
            ElementTree.SubElement(structure, tag, attributes)
    ElementTree.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="unicode") + "\n"


def build_description(identifier: str, sources: list[str]) -> str:
    """sources/buildDescription.xml: the C sources that make the FMU's library, no extra defines."""
    root = ElementTree.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = ElementTree.SubElement(root, "BuildConfiguration", {"modelIdentifier": identifier})
    files = ElementTree.SubElement(configuration, "SourceFileSet", {"language": "C99"})
    for name in sources:
        ElementTree.SubElement(files, "SourceFile", {"name": name})
    ElementTree.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="unicode") + "\n"
