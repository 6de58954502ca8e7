"""dct-cosim: dual clutch transmission co-simulation with an acausal Modelica plant FMU."""

from dct_cosim import compilation  # first: it chooses compiled or Python source for what follows
from dct_cosim.plants.build import BuildError, build_fmu

__all__ = ["BuildError", "build_fmu", "compilation"]
__version__ = "0.1.0"
