"""Where the starts of a stage run: in this process, a local process pool, or Dask.

A stage's starts are cut into chunks of a fixed size (never tied to the number of workers);
each chunk is one :func:`~mmm_toolkit.identify.optimize.minimize` call on a worker and the
chunks' results are joined in start order. The numba kernel and numpy may round a start's
cost differently in batches of different sizes, so fixing the chunks is what makes a stage's
result the same bit for bit on every engine and for any number of workers.

Workers are separate processes started by a fork server (or spawned), never forked from the
caller: numba's GNU OpenMP threading layer aborts a fork-based pool once the parent has run
the parallel kernel. They run BLAS and numba on one thread each: the default threading
oversubscribes the cores and made one small fit 50x slower. Pools pay off across participants
(:func:`map_participants`) and across the chunks of a stage, not within one chunk.

With a checkpoint folder every finished chunk is saved as it completes (see
:mod:`mmm_toolkit.identify.checkpoint`); a rerun with the same inputs loads those chunks
instead of computing them again, and gives the same result as a run never interrupted.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Literal, Protocol, TypeVar

import numba
import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from mmm_toolkit import __version__
from mmm_toolkit.compile.model import FloatArray
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.identify.checkpoint import StageCheckpoints, fingerprint
from mmm_toolkit.identify.optimize import Optimizer, Settings, StartResults, minimize
from mmm_toolkit.identify.residuals import FreeParameters, Residuals
from mmm_toolkit.identify.strategies import Budget

if TYPE_CHECKING:
    from distributed import Client, LocalCluster

EngineName = Literal["serial", "processes", "dask"]
ENGINES: tuple[EngineName, ...] = ("serial", "processes", "dask")

#: Starts per chunk: small enough to spread a 100-start stage over workers and to lose
#: little when interrupted, large enough that one lockstep batch amortizes its kernel calls.
CHUNK_STARTS = 25

#: Read by BLAS and OpenMP libraries that a worker's own child processes load.
_ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

Item = TypeVar("Item")
Result = TypeVar("Result")


def choose_engine(workers: int | None, scheduler: str | None) -> EngineName:
    """The engine that `--workers N` / `--scheduler ADDRESS` ask for."""
    if scheduler is not None:
        return "dask"
    return "processes" if workers is not None and workers > 1 else "serial"


# --- workers -------------------------------------------------------------------------------


def pin_threads() -> None:
    """One BLAS, OpenMP and numba thread in this process (numba's setting is per thread)."""
    for variable in _ONE_THREAD:
        os.environ[variable] = "1"
    numba.set_num_threads(1)  # first: it may load the OpenMP library that the limits cover
    threadpool_limits(limits=1)


def _start_process_worker() -> None:
    # Ctrl-C reaches the whole process group: the parent alone handles it and stops the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    pin_threads()


def _pinned_call(function: Callable[[Item], Result], item: Item) -> Result:
    """Run on a Dask worker thread, which may not be the thread that ran the last task."""
    pin_threads()
    return function(item)


class Workers(Protocol):
    """Runs one function over items, yielding (item number, result) as each finishes."""

    def completed(
        self, function: Callable[[Item], Result], items: Sequence[Item]
    ) -> Iterator[tuple[int, Result]]: ...

    def close(self) -> None: ...


class SerialWorkers:
    """Every item in this process, in order."""

    def completed(
        self, function: Callable[[Item], Result], items: Sequence[Item]
    ) -> Iterator[tuple[int, Result]]:
        for number, item in enumerate(items):
            yield number, function(item)

    def close(self) -> None:
        pass


def _start_method() -> multiprocessing.context.BaseContext:
    """forkserver where there is one: its server imports the toolkit once and forks every
    worker from that clean state (it never runs a kernel); spawn elsewhere."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([__name__])
    return context


class ProcessWorkers:
    """A local pool of worker processes, started on first use and kept until closed."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._executor: ProcessPoolExecutor | None = None

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=_start_method(),
                initializer=_start_process_worker,
            )
        return self._executor

    def completed(
        self, function: Callable[[Item], Result], items: Sequence[Item]
    ) -> Iterator[tuple[int, Result]]:
        pool = self._pool()
        futures = {pool.submit(function, item): number for number, item in enumerate(items)}
        yield from _as_finished(futures, as_completed(futures))

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None


class DaskWorkers:
    """A Dask cluster: the scheduler at `address`, or a local cluster of `workers` processes."""

    def __init__(self, address: str | None, workers: int) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ParameterError(
                "the dask engine needs the 'distributed' package: pip install 'mmm-toolkit[dask]'"
            ) from None
        self._cluster: LocalCluster | None = None
        if address is None:
            self._cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",  # a local cluster listens on loopback only
                dashboard_address=None,
            )
            address = str(self._cluster.scheduler_address)
        try:
            self._client: Client = Client(address, set_as_default=False, timeout="20s")
        except (OSError, TimeoutError) as error:
            self.close()
            raise ParameterError(
                f"cannot reach the Dask scheduler at {address} ({error}); "
                "check --scheduler and that the scheduler is running"
            ) from None

    def completed(
        self, function: Callable[[Item], Result], items: Sequence[Item]
    ) -> Iterator[tuple[int, Result]]:
        from distributed import as_completed as dask_completed

        futures = {
            self._client.submit(_pinned_call, function, item, pure=False): number
            for number, item in enumerate(items)
        }
        yield from _as_finished(futures, dask_completed(list(futures), loop=self._client.loop))

    def close(self) -> None:
        if getattr(self, "_client", None) is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def _as_finished(futures: dict[Any, int], finished: Iterator[Any]) -> Iterator[tuple[int, Any]]:
    """(number, result) per finished future; the ones not yet run are cancelled on exit."""
    try:
        for future in finished:
            yield futures[future], future.result()
    finally:
        for future in futures:
            future.cancel()


def open_workers(
    engine: EngineName, workers: int | None = None, scheduler: str | None = None
) -> Workers:
    """The workers of `engine`; `workers` defaults to the number of cores."""
    count = (os.cpu_count() or 1) if workers is None else workers
    if count < 1:
        raise ParameterError(f"the number of workers must be at least 1, got {count}")
    if scheduler is not None and engine != "dask":
        raise ParameterError("a scheduler address is for the dask engine (engine='dask')")
    if engine == "serial":
        return SerialWorkers()
    if engine == "processes":
        return ProcessWorkers(count)
    if engine == "dask":
        return DaskWorkers(scheduler, count)
    raise ParameterError(f"unknown engine '{engine}' (use {', '.join(ENGINES)})")


def _progress(name: str, unit: str, total: int, enabled: bool, initial: int = 0) -> tqdm[Any]:
    """A bar with ETA on stderr, only where a person watches it (a terminal)."""
    return tqdm(
        total=total,
        initial=initial,
        desc=name,
        unit=unit,
        file=sys.stderr,
        disable=not (enabled and sys.stderr.isatty()),
        dynamic_ncols=True,
    )


# --- stages --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Chunk:
    """One worker's share of a stage: consecutive starts and what to minimize."""

    residuals: Residuals
    free: FreeParameters
    starts: FloatArray
    optimizer: Optimizer
    settings: Settings


def run_chunk(chunk: Chunk) -> StartResults:
    return minimize(chunk.residuals, chunk.free, chunk.starts, chunk.optimizer, chunk.settings)


class ChunkedStages:
    """A :data:`~mmm_toolkit.identify.strategies.StageRunner` over workers, with checkpoints
    and progress; a context manager that closes its workers."""

    def __init__(
        self,
        budget: Budget,
        workers: Workers,
        checkpoint_dir: Path | None = None,
        progress: bool = False,
        chunk_starts: int = CHUNK_STARTS,
    ) -> None:
        if chunk_starts < 1:
            raise ParameterError(f"a chunk needs at least 1 start, got {chunk_starts}")
        self.budget = budget
        self.workers = workers
        self.checkpoint_dir = checkpoint_dir
        self.progress = progress
        self.chunk_starts = chunk_starts

    def __call__(
        self, name: str, residuals: Residuals, free: FreeParameters, starts: FloatArray
    ) -> StartResults:
        starts = np.atleast_2d(np.asarray(starts, dtype=np.float64))
        if starts.shape[0] == 0:
            raise ParameterError(f"stage '{name}' has no start; give at least one")
        size, budget = self.chunk_starts, self.budget
        chunks = [
            Chunk(residuals, free, starts[i : i + size], budget.optimizer, budget.settings)
            for i in range(0, len(starts), size)
        ]
        stored = self._stored(name, chunks)
        results: list[StartResults | None] = [
            store.load(number, key) if store else None for number, (store, key) in enumerate(stored)
        ]
        todo = [number for number, result in enumerate(results) if result is None]
        done = sum(len(r) for r in results if r is not None)
        with _progress(name, "start", len(starts), self.progress, done) as bar:
            for position, result in self.workers.completed(run_chunk, [chunks[n] for n in todo]):
                number = todo[position]
                store, key = stored[number]
                if store is not None:
                    store.save(number, key, result)
                results[number] = result
                bar.update(len(result))
        return StartResults.concatenate([r for r in results if r is not None])

    def _stored(self, name: str, chunks: list[Chunk]) -> list[tuple[StageCheckpoints | None, str]]:
        """Per chunk: where its checkpoint lives and the fingerprint of its inputs."""
        if self.checkpoint_dir is None:
            return [(None, "")] * len(chunks)
        store = StageCheckpoints(self.checkpoint_dir, name)
        first = chunks[0]
        common = fingerprint(
            __version__,
            first.residuals.model,
            first.residuals.cost,
            first.residuals.parts,
            first.free,
            first.optimizer,
            first.settings,
        )
        return [(store, fingerprint(common, c.starts)) for c in chunks]

    def at(self, checkpoint_dir: Path | None) -> ChunkedStages:
        """The same workers, checkpoints in another folder (e.g. one per simplification step)."""
        return ChunkedStages(
            self.budget, self.workers, checkpoint_dir, self.progress, self.chunk_starts
        )

    def close(self) -> None:
        self.workers.close()

    def __enter__(self) -> ChunkedStages:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()


def make_stage_runner(
    budget: Budget,
    *,
    engine: EngineName = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    checkpoint_dir: Path | None = None,
    progress: bool = False,
    chunk_starts: int = CHUNK_STARTS,
) -> ChunkedStages:
    """A stage runner on `engine`; use it as a context manager to close its workers."""
    return ChunkedStages(
        budget, open_workers(engine, workers, scheduler), checkpoint_dir, progress, chunk_starts
    )


@contextmanager
def stage_runners(
    *,
    engine: EngineName = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    checkpoint_dir: Path | None = None,
    progress: bool = False,
) -> Iterator[Callable[[Budget], ChunkedStages]]:
    """A factory of stage runners with these settings (a fit makes one per budget it meets);
    every runner it made is closed on leaving the block."""
    made: list[ChunkedStages] = []

    def runner(budget: Budget) -> ChunkedStages:
        made.append(
            make_stage_runner(
                budget,
                engine=engine,
                workers=workers,
                scheduler=scheduler,
                checkpoint_dir=checkpoint_dir,
                progress=progress,
            )
        )
        return made[-1]

    try:
        yield runner
    finally:
        for each in made:
            each.close()


# --- cohorts -------------------------------------------------------------------------------


def map_participants(
    function: Callable[[Item], Result],
    items: Sequence[Item],
    *,
    engine: EngineName = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
    finished: Callable[[Item, Result], None] | None = None,
) -> list[Result]:
    """`function` (picklable: a module-level function) on every item, results in input order.

    finished: called in this process with each item and its result as soon as it is done.
    """
    pool = open_workers(engine, workers, scheduler)
    results: dict[int, Result] = {}
    try:
        with _progress("participants", "participant", len(items), progress) as bar:
            for number, result in pool.completed(function, items):
                results[number] = result
                bar.update(1)
                if finished is not None:
                    finished(items[number], result)
    finally:
        pool.close()
    return [results[number] for number in range(len(items))]
