"""auv-cosim: build, wire and run the AUV plant, controller and ocean-current FMUs."""
import os as _os

__version__ = "0.1.0"

# The models do 6x6 algebra at most, where BLAS threads only cost: OpenBLAS starts one worker per core and
# keeps them spinning for a while after every call, which on a 2-core machine takes the core the CSV writer
# (and a second study worker) runs on. One BLAS thread, unless the user chose otherwise; this works only if
# it is set before numpy is first imported, as it is for the auv-cosim command.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
