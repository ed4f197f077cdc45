"""Building what users take away: the pythonfmu FMUs (:mod:`.python_fmus`), the compiled FMUs
(:mod:`.native_fmus`), the closed loop as one container FMU (:mod:`.container`); C sources in ``native/``."""

#: The models ``auv-cosim build`` makes, each as a pythonfmu FMU and as a compiled one, in the order it writes
#: them. Named here, where importing costs nothing, so that the command line can list them without importing
#: the build machinery (0.1 to 0.2 s measured: every command parses its arguments first).
MODELS = ("AUVPlant", "OceanCurrent", "FuzzySMC")
