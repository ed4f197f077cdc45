"""Results on disk: a CSV streamed row by row in fmpy's format, and a summary JSON.

The CSV has ``time`` first, then ``instance.variable`` columns, quoted names in the header, one row per
recorded step, floats in their shortest exact form (:func:`.csv_writer.csv_lines`), booleans as 0/1 (the FMI
cross-check rules), so ``fmpy.util.read_csv`` reads it back exactly. Each row is handed to the operating system as soon as it is
written, so a crash or Ctrl-C leaves every completed step on disk.
"""
from __future__ import annotations

import itertools
import json
import math
import os
import struct
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..files import write_atomically
from .csv_writer import csv_block, csv_lines


class CsvStream:
    """Write a CSV row by row; use as a context manager, or call :meth:`close`."""

    def __init__(self, path: str | Path, columns: Sequence[str]):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.columns = ["time", *columns]
        self.rows = 0
        self._file = open(self.path, "wb")
        self._file.write((",".join(f'"{c}"' for c in self.columns) + "\n").encode("utf-8"))
        self._file.flush()

    def write(self, row: Sequence[float]) -> None:
        """One row: the time, then one value per column (floats, ints or bools)."""
        self.write_rows([row])

    def write_rows(self, rows: Sequence[Sequence[float]], integer_columns: Sequence[int] = ()) -> None:
        """Rows like :meth:`write`'s, at once; the values at ``integer_columns`` (indices in a row) as integers."""
        self._file.write(csv_lines(rows, integer_columns))
        self._file.flush()
        self.rows += len(rows)

    def write_block(self, block: np.ndarray, integer_columns: Sequence[int] = ()) -> None:
        """The rows of a 2-D float64 array (:func:`.csv_writer.csv_block`), at once."""
        self._file.write(csv_block(block, integer_columns))
        self._file.flush()
        self.rows += len(block)

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()

    def __enter__(self) -> CsvStream:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class CsvPipe:
    """Like :class:`CsvStream`, but the text is written by a child process (:mod:`.csv_writer`) on another
    core; each row is handed to the operating system (the pipe) as soon as it is written.

    The child starts when the object is made, so that its start-up (an interpreter, numpy, orjson) overlaps
    whatever the master does before its first row; :meth:`open` names the columns and their ``kinds``, one
    letter per column: ``r`` for reals, ``i`` for integers and booleans. Given ``columns`` and ``kinds``, the
    object is made open. A pipe that was never opened is closed with :meth:`cancel` (nothing is written).
    """

    def __init__(self, path: str | Path, columns: Sequence[str] | None = None, kinds: str | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.columns: list[str] = []
        self.rows = 0
        self._opened = False
        wake, self._wake = os.pipe()  # closed by close(): the child's idle pause ends at once (csv_writer)
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "auv_cosim.simulation.csv_writer", str(self.path), str(wake)],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, pass_fds=(wake,),
            )
        except BaseException:
            os.close(self._wake)
            raise
        finally:
            os.close(wake)
        self._fd = self._proc.stdin.fileno()
        try:  # a larger pipe buffer (Linux): the master never waits for the writer in a normal run
            import fcntl

            fcntl.fcntl(self._fd, getattr(fcntl, "F_SETPIPE_SZ", 1031), 1 << 20)
        except (ImportError, OSError):
            pass
        if columns is not None:
            self.open(columns, kinds if kinds is not None else "r" * len(columns))

    def open(self, columns: Sequence[str], kinds: str) -> int:
        """Name the columns after ``time`` and their kinds; return the pipe's file descriptor (:attr:`fd`)."""
        if len(kinds) != len(columns):
            raise ValueError(f"{len(columns)} columns but {len(kinds)} kinds")
        self.columns = ["time", *columns]
        self._pack = struct.Struct(f"={len(self.columns)}d").pack
        self._send((kinds + "\n" + ",".join(f'"{c}"' for c in self.columns) + "\n").encode("utf-8"))
        self._opened = True
        return self._fd

    @property
    def opened(self) -> bool:
        return self._opened

    def cancel(self) -> None:
        """End the child without a file (for a pipe never opened: the run failed before its first row)."""
        if self._proc.stdin and not self._proc.stdin.closed:
            self._proc.stdin.close()
            os.close(self._wake)
            self._proc.stderr.read()
            self._proc.wait()

    def _send(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            view = view[os.write(self._fd, view):]

    def write(self, row: Sequence[float]) -> None:
        self._send(self._pack(*row))
        self.rows += 1

    @property
    def fd(self) -> int:
        """The pipe's file descriptor: rows written there directly (native doubles, one after the other)
        count as written; :attr:`rows` counts only those given to :meth:`write`."""
        return self._fd

    def close(self) -> None:
        """Close the pipe and wait until the child has written every row."""
        if self._proc.stdin and not self._proc.stdin.closed:
            self._proc.stdin.close()
            os.close(self._wake)
            err = self._proc.stderr.read().decode("utf-8", "replace")
            code = self._proc.wait()
            if code != 0:
                raise RuntimeError(f"the CSV writer for {self.path} failed with exit code {code}: {err[-2000:]}")

    def __enter__(self) -> CsvPipe:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def read_results(path: str | Path, columns: Sequence[str] | None = None) -> np.ndarray:
    """Read a results CSV into a structured array (``time`` first); only ``columns`` if given.

    A last line cut short by a crash is ignored, so a killed run's file reads back to its last whole row.
    """
    chunks = list(iter_results(path, columns))
    return np.concatenate(chunks) if len(chunks) > 1 else chunks[0]


def iter_results(path: str | Path, columns: Sequence[str] | None = None, chunk_rows: int = 50_000):
    """Yield a results CSV as structured arrays of at most ``chunk_rows`` rows (at least one, maybe empty),
    so a long run can be processed in constant memory. Stops at a line cut short by a crash."""
    path = Path(path)
    with open(path, encoding="utf-8") as f:
        header = [h.strip('"') for h in f.readline().rstrip("\n").split(",")]
        wanted = header if columns is None else ["time", *[c for c in columns if c != "time"]]
        missing = [c for c in wanted if c not in header]
        if missing:
            raise KeyError(f"{path.name} has no columns {missing}; it has {len(header)} columns")
        idx = [header.index(c) for c in wanted]
        dtype = [(c, np.float64) for c in wanted]
        width = len(header)
        yielded = False
        while True:
            lines = list(itertools.islice(f, chunk_rows))
            whole = len(lines)
            for i, line in enumerate(lines):
                if not line.endswith("\n") or line.count(",") != width - 1:
                    whole = i  # a partial line: the end of what the run completed
                    break
            if whole:
                try:
                    block = np.loadtxt(lines[:whole], delimiter=",", usecols=idx, ndmin=2)
                except ValueError:  # booleans written as True/False by other tools
                    block = np.loadtxt(lines[:whole], delimiter=",", usecols=idx, ndmin=2, converters=_number)
                out = np.zeros(whole, dtype=dtype)
                for j, c in enumerate(wanted):
                    out[c] = block[:, j]
                yielded = True
                yield out
            if whole < len(lines) or len(lines) < chunk_rows:
                break
        if not yielded:
            yield np.zeros(0, dtype=dtype)


def _number(text: str) -> float:
    if text == "True":
        return 1.0
    if text == "False":
        return 0.0
    return float(text)


def write_json(path: str | Path, data: dict[str, Any]) -> Path:
    """Write ``data`` as indented JSON (non-finite floats become null: JSON has no NaN)."""
    return write_atomically(path, json.dumps(_clean(data), indent=2) + "\n")


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value
