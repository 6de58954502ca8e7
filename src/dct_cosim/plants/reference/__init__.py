"""Independent reference plant written from the paper's causal equations of motion."""

from dct_cosim.plants.reference.plant import ReferencePlant

__all__ = ["ReferencePlant"]
