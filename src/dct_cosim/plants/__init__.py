"""The plants: the Driveline FMU through fmpy (`plant`), a step's FMI calls in one C call
(`stepper`), the FMU built from the Modelica library with rumoca and the project's target
(`build`, `dependencies`, `fmi3`), and the paper's equations in numpy (`reference`).
"""
