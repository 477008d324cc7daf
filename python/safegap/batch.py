"""Batch runs: independent SUMO runs executed through a ``concurrent.futures``-style executor.

Each :class:`RunSpec` is one task (scenario, controller, seed, overrides). Tasks run in a local
process pool by default — workers running their tasks one after another, one libsumo session
per task — or on a Dask distributed cluster. Results are written atomically under
``out/<experiment>/runs/``; a task whose summary already exists is skipped, so an interrupted
batch restarted with the same arguments continues where it stopped.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["BatchResult", "RunSpec", "execute", "open_executor", "run_batch"]


@dataclass(frozen=True)
class RunSpec:
    """One run of a batch: a scenario under a controller with a seed and overrides.

    ``label`` distinguishes configurations of the same controller (e.g. ``"k2=1.2"``).
    ``runner`` selects what runs it (:data:`RUNNERS`): ``"platoon"`` a bundled scenario's
    platoon (:class:`~safegap.sumo.PlatoonRun`), ``"bottleneck"`` the merge bottleneck with a
    share of connected vehicles (:func:`safegap.bottleneck.execute_spec`).
    """

    experiment: str
    scenario: str
    controller: str
    seed: int
    overrides: tuple[tuple[str, Any], ...] = ()
    label: str = ""
    runner: str = "platoon"

    def __post_init__(self) -> None:
        if self.runner not in RUNNERS:
            raise ValueError(
                f"runner = {self.runner!r} is invalid: expected one of {', '.join(RUNNERS)}"
            )

    @property
    def run_id(self) -> str:
        """A stable file-name-safe identifier (configuration hash included)."""
        digest = hashlib.sha1(json.dumps(sorted(self.overrides), default=str).encode()).hexdigest()[
            :8
        ]
        # The default runner is left out, so that the platoon runs keep their ids.
        runner = "" if self.runner == "platoon" else self.runner
        parts = [runner, self.scenario, self.controller, self.label, f"seed{self.seed}", digest]
        return re.sub(r"[^A-Za-z0-9_.=-]+", "_", "-".join(p for p in parts if p))

    def config(self) -> dict[str, Any]:
        """The configuration columns this run contributes to aggregated tables."""
        return {
            "experiment": self.experiment,
            "scenario": self.scenario,
            "controller": self.controller,
            "label": self.label or self.controller,
            "seed": self.seed,
            "run_id": self.run_id,
        }


@dataclass
class BatchResult:
    """The summaries of a batch, in spec order, and how many runs were skipped."""

    summaries: list[dict[str, Any]]
    skipped: int
    executed: int
    failures: list[dict[str, Any]] = field(default_factory=list)


#: The run kinds a :class:`RunSpec` can select.
RUNNERS = ("platoon", "bottleneck")


def run_dir(out: Path, spec: RunSpec) -> Path:
    """Where ``spec``'s files are written."""
    return Path(out) / spec.experiment / "runs"


def summary_path(out: Path, spec: RunSpec) -> Path:
    """The summary JSON whose presence marks ``spec`` as done."""
    return run_dir(out, spec) / f"{spec.run_id}.summary.json"


def finished_summaries(
    out: Path, specs: Iterable[RunSpec]
) -> Iterator[tuple[RunSpec, dict[str, Any]]]:
    """``(spec, summary)`` for every spec of ``specs`` whose run is done (its
    :func:`summary_path` exists), in the order of ``specs``."""
    for spec in specs:
        path = summary_path(out, spec)
        if path.is_file():
            yield spec, json.loads(path.read_text())


def execute(spec: RunSpec, out: str) -> dict[str, Any]:
    """Runs one spec in this process and writes its files; returns its summary (with the
    configuration columns). Runs in a worker: imports SUMO lazily."""
    if spec.runner == "bottleneck":
        from safegap.bottleneck import execute_spec

        return execute_spec(spec, out)
    from safegap.sumo import PlatoonRun

    with PlatoonRun(
        spec.scenario, controller=spec.controller, seed=spec.seed, overrides=dict(spec.overrides)
    ) as run:
        result = run.run()
    result.write(run_dir(Path(out), spec), spec.run_id)
    return {**result.summary, **spec.config()}


@contextmanager
def open_executor(
    kind: str = "local",
    *,
    workers: int = 2,
    scheduler: str | None = None,
    fresh_process_per_task: bool = False,
) -> Iterator[Executor]:
    """A ``concurrent.futures`` executor: ``"local"`` (a process pool of spawned workers) or
    ``"dask"`` (a Dask distributed client's executor, at ``scheduler`` or on a new local cluster
    when ``scheduler`` is None).

    A local worker runs its tasks one after another, each in its own libsumo session (opened
    and closed by :class:`~safegap.sumo.PlatoonRun`), as Dask's workers do. With
    ``fresh_process_per_task`` every task gets a new process instead, which pays the ≈ 0.8 s
    import of pandas, libsumo and the extension per run: that dominates short runs
    (docs/performance.md). Replacing workers after some other number of tasks is not offered:
    Python 3.11's ``ProcessPoolExecutor`` with ``max_tasks_per_child`` > 1 stopped spawning
    replacements once both workers had retired (a 205-run batch hung at run 100 with 50 per
    worker).
    """
    from safegap.errors import InvalidParameterError

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidParameterError(
            f"workers = {workers!r} is invalid: expected an integer >= 1",
            "workers",
            repr(workers),
            ">= 1",
        )
    if scheduler is not None and kind != "dask":
        raise InvalidParameterError(
            f"scheduler = {scheduler!r} is given with executor {kind!r}: a scheduler is "
            "Dask's; use the 'dask' executor (--executor dask) or drop it",
            "scheduler",
            repr(scheduler),
            "None unless the executor is 'dask'",
        )
    if kind == "local":
        ctx = multiprocessing.get_context("spawn")
        per_child = 1 if fresh_process_per_task else None
        with ProcessPoolExecutor(workers, mp_context=ctx, max_tasks_per_child=per_child) as pool:
            yield pool
    elif kind == "dask":
        from distributed import Client, LocalCluster

        if scheduler is None:
            # One thread per worker process: libsumo allows one simulation per process.
            with (
                LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
                ) as cluster,
                Client(cluster) as client,
            ):
                yield client.get_executor()
        else:
            with Client(scheduler) as client:
                yield client.get_executor()
    else:
        raise ValueError(f"executor = {kind!r} is invalid: expected 'local' or 'dask'")


def run_batch(
    specs: Sequence[RunSpec],
    out: str | Path,
    *,
    executor: Executor | None = None,
    progress: Any = None,
) -> BatchResult:
    """Runs every spec not already written under ``out`` and returns all summaries.

    ``executor`` is any ``concurrent.futures.Executor`` (None: run in this process, for tests
    and tiny batches). ``progress``, if given, is a tqdm-like object with ``update(n)``.
    """
    out = Path(out)
    summaries: dict[str, dict[str, Any]] = {}
    todo: list[RunSpec] = []
    for spec in specs:
        path = summary_path(out, spec)
        if path.is_file():
            summaries[spec.run_id] = {**json.loads(path.read_text()), **spec.config()}
        else:
            todo.append(spec)
    skipped = len(specs) - len(todo)
    if progress is not None and skipped:
        progress.update(skipped)
    failures: list[dict[str, Any]] = []
    if executor is None:
        for spec in todo:
            summaries[spec.run_id] = _guarded(spec, out, failures)
            if progress is not None:
                progress.update(1)
    else:
        futures: dict[Future[dict[str, Any]], RunSpec] = {
            executor.submit(execute, spec, str(out)): spec for spec in todo
        }
        for fut in as_completed(futures):
            spec = futures[fut]
            try:
                summaries[spec.run_id] = fut.result()
            except Exception as exc:  # a failed task is recorded, the batch goes on
                failures.append({**spec.config(), "error": f"{type(exc).__name__}: {exc}"})
            if progress is not None:
                progress.update(1)
    ordered = [summaries[s.run_id] for s in specs if s.run_id in summaries]
    return BatchResult(ordered, skipped=skipped, executed=len(todo), failures=failures)


def _guarded(spec: RunSpec, out: Path, failures: list[dict[str, Any]]) -> dict[str, Any]:
    try:
        return execute(spec, str(out))
    except Exception as exc:
        failures.append({**spec.config(), "error": f"{type(exc).__name__}: {exc}"})
        return {**spec.config(), "end_reason": f"failed: {exc}", "completed": False}


def replicate(
    experiment: str,
    scenario: str,
    configs: Iterable[tuple[str, str, Mapping[str, Any]]],
    seeds: int,
) -> list[RunSpec]:
    """Specs for every ``(controller, label, overrides)`` configuration × seeds 0..seeds-1."""
    return [
        RunSpec(experiment, scenario, controller, seed, tuple(sorted(ov.items())), label)
        for controller, label, ov in configs
        for seed in range(seeds)
    ]
