"""A child process that turns packed rows into the results CSV, so the formatting runs on another core.

Formatting a float as text costs about half a microsecond in CPython, several times the cost of the model
arithmetic per value: a row of 80 values takes 40 to 60 us, as much as a whole co-simulation step. The
master therefore hands rows to this process as raw doubles through a pipe; the child writes them as text and
flushes after every batch it reads.

Crash safety: what the master has written into the pipe is in the kernel's buffer; if the master dies (even
by SIGKILL) the pipe reaches end-of-file and the child still writes every row it received. The child ignores
SIGINT, so Ctrl-C in a terminal stops the master cleanly and the child drains the pipe.

Protocol: ``python -m auv_cosim.csv_writer PATH KINDS`` where ``KINDS`` has one letter per column after
``time`` (``r`` real, ``i`` integer or boolean); the header line (quoted names, comma-separated) is the
first line on stdin, then rows of ``8 * (1 + len(KINDS))`` bytes (native doubles).
"""
from __future__ import annotations

import os
import signal
import struct
import sys
import time

#: Pause between reads while rows trickle in: the master's writes then fill the pipe's buffer without
#: waking this process for every row (at the end of a run the master waits up to this long for the last rows).
IDLE_PAUSE = 0.003


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    path, kinds = argv[0], argv[1]
    fd = sys.stdin.fileno()
    width = 1 + len(kinds)
    size = 8 * width
    formats = [repr] + [repr if k == "r" else (lambda v: str(int(v))) for k in kinds]
    unpack = struct.Struct(f"={width}d").iter_unpack
    header = b""
    while not header.endswith(b"\n"):
        chunk = os.read(fd, 1)
        if not chunk:
            return 1
        header += chunk
    with open(path, "w", encoding="utf-8", newline="\n") as out:
        out.write(header.decode("utf-8"))
        out.flush()
        pending = b""
        while True:
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                break
            if len(chunk) < 1 << 16:
                time.sleep(IDLE_PAUSE)
            pending += chunk
            n = len(pending) // size
            if n:
                body, pending = pending[: n * size], pending[n * size:]
                out.write("".join(",".join([f(v) for f, v in zip(formats, row)]) + "\n" for row in unpack(body)))
                out.flush()
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stderr.flush()
    # the file is closed and flushed: skip the interpreter's teardown, which the master would wait for
    os._exit(code)
