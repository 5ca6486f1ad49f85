"""The package's one process pool: independent jobs on this machine's processes or on Ray,
with a progress bar on stderr.

Every sweep (``envelope``, ``timing-sweep``, ``campaign``), the paper figures and the benchmark's
sweep-throughput figure get their worker processes from :func:`process_pool`:

- processes are *spawned*, not forked (no state inherited from the parent, in particular no
  BLAS threads of a process that already ran NumPy), so a script that uses a pool must guard its
  top level with ``if __name__ == "__main__":``;
- an optional ``initializer(*initargs)`` runs once in every worker (the benchmark loads the
  robot model there, before its clock starts).

:func:`run_jobs` is ``[function(job) for job in jobs]`` in job order, on one of
:data:`EXECUTORS`: "local" (this process with 1 worker, else a :func:`process_pool`) or "ray".
Results never depend on the executor or the number of workers.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, TextIO

from ..errors import InvalidInputError, UnknownNameError

EXECUTORS = ("local", "ray")


class Progress:
    """A progress bar on stderr: done/total jobs, elapsed time and an estimate of what is left.

    On a terminal it redraws one line; otherwise it prints one line per finished job.
    """

    def __init__(self, label: str, total: int, stream: TextIO | None = None, enabled: bool = True):
        self.label = label
        self.total = total
        self.done = 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.start = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def advance(self, note: str = "") -> None:
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        left = elapsed / self.done * (self.total - self.done) if self.done else 0.0
        width = 24
        filled = round(width * self.done / max(self.total, 1))
        bar = "#" * filled + "-" * (width - filled)
        line = (
            f"{self.label} [{bar}] {self.done}/{self.total} "
            f"elapsed {elapsed:5.0f} s, left ~{left:5.0f} s {note}"
        )
        if self.tty:
            end = "\n" if self.done >= self.total else ""
            self.stream.write("\r" + line + end)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def check_workers(workers: int) -> int:
    """``workers`` if it is an integer >= 1."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInputError(f"workers must be an integer >= 1, got {workers!r}")
    return workers


@contextmanager
def process_pool(
    workers: int,
    initializer: Callable[..., Any] | None = None,
    initargs: tuple[Any, ...] = (),
) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``workers`` spawned processes; on leaving (normally or not) pending jobs are
    cancelled and the workers are joined."""
    import multiprocessing

    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=check_workers(workers),
        mp_context=context,
        initializer=initializer,
        initargs=initargs,
    )
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def run_jobs(
    function: Callable[[Any], Any],
    jobs: Sequence[Any],
    workers: int = 1,
    executor: str = "local",
    progress: Progress | None = None,
    describe: Callable[[Any], str] = lambda job: "",
) -> list[Any]:
    """``[function(job) for job in jobs]``, in job order, on the chosen executor.

    "local" with 1 worker: in this process; with more: a :func:`process_pool`. "ray": one Ray
    task per job on the cluster ``ray.init()`` connects to (``RAY_ADDRESS``, else a local one
    with ``workers`` CPUs); an already initialised Ray (e.g. local mode in the tests) is used as
    it is. ``function`` must be a module-level function (it is pickled).
    """
    if executor not in EXECUTORS:
        raise UnknownNameError("executor", executor, EXECUTORS)
    results: list[Any] = [None] * len(jobs)
    done = [False] * len(jobs)

    def finished(index: int, result: Any) -> None:
        results[index] = result
        done[index] = True
        if progress is not None:
            progress.advance(describe(jobs[index]))

    if executor == "ray":
        ray = import_ray()
        if not ray.is_initialized():
            if os.environ.get("RAY_ADDRESS"):
                ray.init(address=os.environ["RAY_ADDRESS"])
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        remote = ray.remote(function)
        refs = [remote.remote(job) for job in jobs]
        index_of = {ref: i for i, ref in enumerate(refs)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                finished(index_of[ref], ray.get(ref))
    elif workers <= 1 or len(jobs) <= 1:
        for i, job in enumerate(jobs):
            finished(i, function(job))
    else:
        with process_pool(min(workers, len(jobs))) as pool:
            futures = {pool.submit(function, job): i for i, job in enumerate(jobs)}
            for future in as_completed(futures):
                finished(futures[future], future.result())
    assert all(done)
    return results


def import_ray() -> Any:
    """The ``ray`` module, or a clear error naming the optional extra."""
    try:
        import ray
    except ImportError:
        raise InvalidInputError(
            "--executor ray needs Ray, which is not installed; "
            "install the optional extra: pip install 'reactive-stepping[ray]'"
        ) from None
    return ray
