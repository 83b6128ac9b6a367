"""Engines of the multi-start stages: chunks, checkpoints, progress, pools and Dask."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numba
import numpy as np
import pandas as pd
import pytest
from threadpoolctl import threadpool_info

from mmm_toolkit.api import load_model
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.identify import engines
from mmm_toolkit.identify.checkpoint import StageCheckpoints, fingerprint
from mmm_toolkit.identify.dataset import build_dataset
from mmm_toolkit.identify.optimize import Settings, StartResults, draw_starts, minimize
from mmm_toolkit.identify.residuals import CostSpec, FreeParameters, Residuals
from mmm_toolkit.identify.strategies import (
    Budget,
    estimated_ids,
    perception_cost,
    run_strategy,
)

BUDGET = Budget(settings=Settings(max_iterations=30))
CHUNK = 3
N_STARTS = 8  # chunks of 3, 3 and 2 starts


def _table(rng: np.random.Generator, points: int = 24) -> pd.DataFrame:
    """Two sessions of random answers for the tiny model of conftest."""
    frame = pd.DataFrame(
        {
            "participant": "p",
            "session": np.repeat([1, 2], points // 2),
            "index": np.tile(np.arange(points // 2), 2),
            "episode": 0,
            "kind": "end",
            "time": np.arange(points, dtype=float),
            "input.x": rng.uniform(0, 5, points),
            "input.flag": rng.integers(0, 2, points),
            "belief.x": rng.uniform(-1, 1, points),
            "goal.g": rng.uniform(-1, 1, points),
            "emotion.e": rng.uniform(-1, 1, points),
        }
    )
    return frame


@pytest.fixture
def problem(write_yaml: Any, tiny_model_text: str) -> tuple[Residuals, FreeParameters, Any]:
    loaded = load_model(write_yaml(tiny_model_text))
    model = loaded.compile()
    dataset = build_dataset(model, loaded.spec, _table(np.random.default_rng(7)))
    train = dataset.targets() & (np.arange(dataset.n_points) % 3 != 0)
    residuals = Residuals(dataset, CostSpec(), {"train": train})
    free = FreeParameters.of(model, estimated_ids(model))
    return residuals, free, draw_starts(free, N_STARTS, seed=11)


def _by_hand(residuals: Residuals, free: FreeParameters, starts: Any) -> StartResults:
    """The stage as fixed chunks of CHUNK starts, each minimized on its own, joined in order."""
    return StartResults.concatenate(
        [
            minimize(residuals, free, starts[i : i + CHUNK], BUDGET.optimizer, BUDGET.settings)
            for i in range(0, len(starts), CHUNK)
        ]
    )


def _assert_identical(got: StartResults, expected: StartResults) -> None:
    for name in ("start", "z", "cost", "iterations", "evaluations"):
        assert np.array_equal(getattr(got, name), getattr(expected, name)), name


def _runner(**options: Any) -> engines.ChunkedStages:
    return engines.make_stage_runner(BUDGET, chunk_starts=CHUNK, **options)


class _Counting:
    """minimize, counted; raises KeyboardInterrupt on call number `interrupt_at` (from 1)."""

    def __init__(self, interrupt_at: int | None = None) -> None:
        self.calls = 0
        self.interrupt_at = interrupt_at

    def __call__(self, *args: Any) -> StartResults:
        self.calls += 1
        if self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        return minimize(*args)


def test_serial_stage_is_its_chunks_in_start_order(problem: Any) -> None:
    residuals, free, starts = problem
    with _runner() as run:
        got = run("joint", residuals, free, starts)
    assert np.array_equal(got.start, starts)
    _assert_identical(got, _by_hand(residuals, free, starts))


def test_an_interrupted_stage_resumes_without_repeating_finished_chunks(
    problem: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    residuals, free, starts = problem
    with _runner() as run:
        uninterrupted = run("joint", residuals, free, starts)
    interrupted = _Counting(interrupt_at=3)
    monkeypatch.setattr(engines, "minimize", interrupted)
    with _runner(checkpoint_dir=tmp_path) as run, pytest.raises(KeyboardInterrupt):
        run("joint", residuals, free, starts)
    assert sorted(p.name for p in (tmp_path / "joint").iterdir()) == ["0.npz", "1.npz"]
    resumed = _Counting()
    monkeypatch.setattr(engines, "minimize", resumed)
    with _runner(checkpoint_dir=tmp_path) as run:
        got = run("joint", residuals, free, starts)
    assert resumed.calls == 1  # only the third chunk
    _assert_identical(got, uninterrupted)
    with _runner(checkpoint_dir=tmp_path) as run:  # everything stored now
        _assert_identical(run("joint", residuals, free, starts), uninterrupted)
    assert resumed.calls == 1


def test_a_whole_strategy_resumes_from_its_stage_checkpoints(
    problem: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    residuals, _, _ = problem
    dataset = residuals.dataset
    train = {"train": residuals.dataset.targets()}

    def perception() -> Residuals:
        return Residuals(dataset, perception_cost(dataset.model, residuals.cost), train)

    budget = Budget(starts=7, perception_starts=4, joint_from_best=2, settings=BUDGET.settings)
    folder = tmp_path / "checkpoints"

    def fit() -> Any:
        runner = engines.make_stage_runner(budget, chunk_starts=CHUNK, checkpoint_dir=folder)
        with runner as run:
            return run_strategy("B", dataset, residuals, perception, budget, 5, run)

    first = fit()
    assert sorted(p.name for p in folder.iterdir()) == ["cognition", "joint", "perception"]
    counting = _Counting()
    monkeypatch.setattr(engines, "minimize", counting)
    again = fit()
    assert counting.calls == 0
    for stage, stored in zip(first.stages, again.stages, strict=True):
        _assert_identical(stored.results, stage.results)


def test_stale_or_damaged_checkpoints_are_recomputed(
    problem: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    residuals, free, starts = problem
    with _runner(checkpoint_dir=tmp_path) as run:
        run("joint", residuals, free, starts)
    counting = _Counting()
    monkeypatch.setattr(engines, "minimize", counting)
    other_data = Residuals(
        residuals.dataset, residuals.cost, {"train": residuals.dataset.targets()}
    )
    with _runner(checkpoint_dir=tmp_path) as run:
        got = run("joint", other_data, free, starts)
    assert counting.calls == 3
    _assert_identical(got, _by_hand(other_data, free, starts))
    moved = starts.copy()
    moved[4, 0] = np.nextafter(moved[4, 0], np.inf)  # one start of the second chunk
    with _runner(checkpoint_dir=tmp_path) as run:
        run("joint", other_data, free, moved)
    assert counting.calls == 4
    (tmp_path / "joint" / "0.npz").write_bytes(b"truncated")
    changed = engines.make_stage_runner(
        Budget(settings=Settings(max_iterations=5)), chunk_starts=CHUNK, checkpoint_dir=tmp_path
    )
    with changed as run:
        run("joint", other_data, free, moved)
    assert counting.calls == 7


def test_fingerprint_sees_every_value_and_its_type() -> None:
    base = fingerprint({"a": np.arange(3.0), "b": (1, "x")}, Settings())
    assert base == fingerprint({"b": (1, "x"), "a": np.arange(3.0)}, Settings())
    assert base != fingerprint({"a": np.arange(3.0), "b": (1.0, "x")}, Settings())
    assert base != fingerprint({"a": np.arange(3), "b": (1, "x")}, Settings())
    assert base != fingerprint({"a": np.arange(3.0), "b": (1, "x")}, Settings(ftol=1e-8))
    assert fingerprint(np.zeros((2, 3))) != fingerprint(np.zeros((3, 2)))


def test_checkpoint_files_are_whole(tmp_path: Path, problem: Any) -> None:
    residuals, free, starts = problem
    results = minimize(residuals, free, starts[:2])
    store = StageCheckpoints(tmp_path, "cognition / 2")
    store.save(0, "key", results)
    assert [p.name for p in store.folder.iterdir()] == ["0.npz"]  # no temporary file left
    loaded = store.load(0, "key")
    assert loaded is not None
    _assert_identical(loaded, results)
    assert store.load(0, "other key") is None
    assert store.load(1, "key") is None


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(("terminal", "enabled"), [(True, True), (True, False), (False, True)])
def test_progress_bar_per_stage_only_on_a_terminal(
    problem: Any, monkeypatch: pytest.MonkeyPatch, terminal: bool, enabled: bool
) -> None:
    residuals, free, starts = problem
    stderr = _Terminal() if terminal else io.StringIO()
    monkeypatch.setattr("sys.stderr", stderr)
    with _runner(progress=enabled) as run:
        run("perception", residuals, free, starts)
    text = stderr.getvalue()
    if terminal and enabled:
        assert "perception" in text
        assert f"{N_STARTS}/{N_STARTS}" in text
    else:
        assert text == ""


def _square_and_threads(value: int) -> tuple[int, int, int]:
    blas = max(info["num_threads"] for info in threadpool_info())
    return value * value, numba.get_num_threads(), blas


def test_processes_match_serial_for_one_and_two_workers(problem: Any, tmp_path: Path) -> None:
    residuals, free, starts = problem
    with _runner() as run:
        serial = run("joint", residuals, free, starts)
    for workers in (1, 2):
        with _runner(
            engine="processes", workers=workers, checkpoint_dir=tmp_path / f"{workers}"
        ) as run:
            _assert_identical(run("joint", residuals, free, starts), serial)
    got = engines.map_participants(
        _square_and_threads, [3, 1, 4, 1, 5], engine="processes", workers=2
    )
    assert got == [(9, 1, 1), (1, 1, 1), (16, 1, 1), (1, 1, 1), (25, 1, 1)]


def test_dask_local_cluster_matches_serial(problem: Any) -> None:
    distributed = pytest.importorskip("distributed")
    residuals, free, starts = problem
    with _runner() as run:
        serial = run("joint", residuals, free, starts)
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address
        with _runner(engine="dask", scheduler=address) as run:
            _assert_identical(run("joint", residuals, free, starts), serial)
        got = engines.map_participants(
            _square_and_threads, [2, 7, 1], engine="dask", scheduler=address
        )
    assert [value for value, *_ in got] == [4, 49, 1]
    assert all(threads == [1, 1] for _, *threads in got), got


def test_map_participants_in_order_serially() -> None:
    got = engines.map_participants(_square_and_threads, [5, 2, 3])
    assert [value for value, *_ in got] == [25, 4, 9]


def test_engine_choice_and_bad_requests() -> None:
    assert engines.choose_engine(None, None) == "serial"
    assert engines.choose_engine(1, None) == "serial"
    assert engines.choose_engine(4, None) == "processes"
    assert engines.choose_engine(4, "tcp://127.0.0.1:8786") == "dask"
    with pytest.raises(ParameterError, match="at least 1"):
        engines.open_workers("processes", 0)
    with pytest.raises(ParameterError, match="dask engine"):
        engines.open_workers("processes", 2, "tcp://127.0.0.1:8786")
    with pytest.raises(ParameterError, match="unknown engine"):
        engines.open_workers("threads", 2)  # type: ignore[arg-type]
