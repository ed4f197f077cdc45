"""The thin pythonfmu layer shared by our FMUs: units, vectors, a true ModelStructure, failure as status.

Only the ``fmu_slave`` modules of the cores import this package; the cores themselves never do.
"""
from .slave import C, I, Slave, V

__all__ = ["C", "I", "Slave", "V"]
