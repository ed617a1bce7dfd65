"""Sweeps through any ``concurrent.futures.Executor``-like object (docs/learning.md 6)."""

from __future__ import annotations

import multiprocessing
import os
import pathlib
import sys
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from . import _uosl


def run_job(path: str, index: int) -> str:
    """One job of a sweep file (its row as JSON): what each worker runs."""
    return _uosl.sweep_run_job(path, index)


class _Progress:
    """A tqdm-style progress line on stderr (tqdm itself when installed)."""

    def __init__(self, total: int, label: str, enabled: bool):
        self.total, self.done, self.label, self.enabled = total, 0, label, enabled
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, desc=label, unit="run")
            except ImportError:
                pass

    def update(self):
        self.done += 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(1)
        elif self.done == self.total or self.done % max(1, self.total // 100) == 0:
            width = 30
            filled = width * self.done // max(1, self.total)
            sys.stderr.write(
                f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total}"
            )
            if self.done == self.total:
                sys.stderr.write("\n")
            sys.stderr.flush()

    def close(self):
        if self.bar is not None:
            self.bar.close()


_GUARD = (
    "the default process pool starts its workers with the 'spawn' method, and each imports the "
    "script that called uosl.sweep: when the call is at the script's top level, put it under "
    "`if __name__ == \"__main__\":` (or pass an executor of your own)"
)


def sweep(
    path: str | os.PathLike,
    executor: Any = None,
    out: str | os.PathLike | None = None,
    progress: bool = True,
) -> pathlib.Path:
    """Runs a sweep file's jobs through ``executor`` and writes ``results.csv`` and
    ``summary.md`` into ``out`` (default ``out/sweep-NAME``, as ``uosl sweep``).

    ``executor`` is anything with ``submit(fn, *args)`` returning a future with ``result()``: a
    ``concurrent.futures`` pool, a ``dask.distributed.Client`` (or its ``get_executor()``), Ray's
    executor. Default: a local process pool on every core. Each job is one run by index, with
    the seed the sweep file gives it, so the files are byte-identical to the CLI's whatever the
    executor. On a cluster the sweep file and its scenario and vehicle files must be readable at
    the same absolute path on every worker (a shared filesystem), and the workers need this
    package installed. The default pool's workers are started with 'spawn' (a forked child of
    a process running threads may deadlock) and import the calling script, so a script calls
    this under ``if __name__ == "__main__":``; unguarded, it gets a ``RuntimeError`` saying so.
    Returns the output directory."""
    path = os.path.abspath(os.fspath(path))
    own = executor is None
    if own and sys._getframe(1).f_globals.get("__name__") == "__mp_main__":
        # A worker of the default pool importing an unguarded script: it would start a pool of
        # its own (and fail in multiprocessing's bootstrap check). Say why, before any work.
        raise RuntimeError(
            f"uosl.sweep called while a worker process imports its script: {_GUARD}"
        )
    total = _uosl.sweep_jobs(path)
    if own:
        # spawn, not fork: a forked child of a process with running threads may deadlock.
        executor = ProcessPoolExecutor(
            max_workers=os.cpu_count() or 1, mp_context=multiprocessing.get_context("spawn")
        )
    bar = _Progress(total, f"sweep {pathlib.Path(path).stem}", progress)
    try:
        futures = [executor.submit(run_job, path, i) for i in range(total)]
        rows = []
        for f in futures:
            rows.append(f.result())
            bar.update()
    except BrokenProcessPool as e:
        if not own:
            raise
        raise RuntimeError(
            "uosl.sweep: a worker process of the default pool stopped before returning its run "
            f"(its traceback is above); if it was importing your script, {_GUARD}"
        ) from e
    finally:
        bar.close()
        if own:
            executor.shutdown()
    return pathlib.Path(_uosl.sweep_write(path, rows, None if out is None else os.fspath(out)))
