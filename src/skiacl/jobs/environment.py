"""What every workflow job shares: thread limits, log redirection, the log stamp, JSON and CSV I/O.

The scripts in ``workflow/scripts/`` import :func:`job_environment` from here first and the
job's module (e.g. :mod:`skiacl.jobs.montecarlo`) inside it, so this module imports nothing
heavy: numpy, scipy and casadi must load after the thread limits are set.
"""
from __future__ import annotations

import contextlib
import json
import os
import sys
import time
import traceback
from pathlib import Path
from typing import Any, Callable, Iterator

from ..fileio import write_json_atomic, write_text_atomic

__all__ = ["THREAD_VARIABLES", "Log", "limit_threads", "stamp", "job_environment", "read_json", "write_json",
           "write_csv"]

Log = Callable[[str], None]

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "GOTO_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


def limit_threads(n: int = 1) -> None:
    """Set the OpenMP/BLAS thread variables to ``n``. Takes effect only for libraries loaded
    afterwards: call it before numpy, scipy or casadi are imported."""
    for var in THREAD_VARIABLES:
        os.environ[var] = str(int(n))


def stamp(msg: str) -> None:
    """The jobs' default log: ``msg`` on stdout after a time stamp."""
    print(f"[{time.strftime('%Y-%m-%d %H:%M:%S')}] {msg}", flush=True)


@contextlib.contextmanager
def job_environment(log_path: str | os.PathLike | None, threads: int = 1) -> Iterator[Log]:
    """Run a workflow job: limit threads to ``threads``, send stdout and stderr (of Python and of
    C libraries such as IPOPT: file descriptors 1 and 2) to ``log_path``, yield a time-stamped
    log function. An exception is written to the log with its traceback and re-raised, so the job
    fails and Snakemake shows the log."""
    preloaded = [m for m in ("numpy", "scipy", "casadi") if m in sys.modules]
    limit_threads(threads)
    if log_path is None:
        yield stamp
        return
    Path(log_path).parent.mkdir(parents=True, exist_ok=True)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    old = (sys.stdout, sys.stderr)
    with open(log_path, "w", buffering=1, encoding="utf-8") as fh:
        os.dup2(fh.fileno(), 1)
        os.dup2(fh.fileno(), 2)
        sys.stdout = sys.stderr = fh
        try:
            stamp(f"job started, pid {os.getpid()}, {threads} thread(s) "
                  f"({', '.join(f'{v}={os.environ[v]}' for v in THREAD_VARIABLES[:2])})"
                  + (f"; GLIBC_TUNABLES={os.environ['GLIBC_TUNABLES']}" if os.environ.get("GLIBC_TUNABLES") else ""))
            if preloaded:
                stamp(f"warning: {preloaded} were imported before the thread limits were set")
            t0 = time.perf_counter()
            yield stamp
            stamp(f"job finished in {time.perf_counter() - t0:.1f} s")
        except BaseException:
            traceback.print_exc(file=fh)
            fh.flush()
            raise
        finally:
            fh.flush()
            sys.stdout, sys.stderr = old
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def write_json(path: str | os.PathLike, obj: Any) -> None:
    """Atomic, human-readable JSON (sorted keys, NaN written as null; :mod:`skiacl.fileio`)."""
    write_json_atomic(path, obj, nan_as_null=True)


def read_json(path: str | os.PathLike) -> dict:
    """A JSON file written by a job (UTF-8)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


def write_csv(frame, out_csv: str | os.PathLike) -> None:
    """Write a DataFrame as CSV at full float precision, atomically (:mod:`skiacl.fileio`)."""
    write_text_atomic(out_csv, frame.to_csv(index=False, float_format="%.17g"))

