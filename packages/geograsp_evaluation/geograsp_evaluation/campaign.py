"""Run many trials in parallel and keep every finished one.

Local processes (default), a Dask cluster (``backend="dask"``: a local cluster of processes, or an
existing scheduler's address), or serially.

Trials are independent and deterministic in their spec, so the scheduler only matters for speed.
Each finished trial is handed to ``on_result`` at once (the CLI writes its JSON file), a progress
bar shows the rate and ETA, and Ctrl-C cancels what has not started and returns what has finished.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Callable, Iterable

from .families import TrialSpec

BACKENDS = ("process", "dask", "serial")


@functools.lru_cache(maxsize=1)
def _arm():
    from geograsp_core.arm_model import load_arm_model

    return load_arm_model()


def run_spec(spec: dict) -> dict:
    """Run one trial from its spec mapping; returns ``{"spec": ..., "result": ...}`` (JSON-ready).

    A trial that raises is reported as result ERROR with the exception, never lost.
    """
    from .trial import run_trial

    trial = TrialSpec.from_dict(spec)
    try:
        scenario, config = trial.build()
        result = dataclasses.asdict(run_trial(scenario, trial.seed, config, arm=_arm()))
    except Exception as exc:  # noqa: BLE001 - a campaign reports every failure and goes on
        result = {
            "seed": trial.seed,
            "controller": trial.controller,
            "result": "ERROR",
            "failure": repr(exc),
            "states": [],
            "transitions": [],
        }
    return {"spec": spec, "result": _json_safe(result)}


def _json_safe(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item"):
        return _json_safe(value.item())
    return value


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="trial", dynamic_ncols=True, smoothing=0.1)

    def update(self, record: dict) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(
                f"{record['spec']['family']} {record['spec']['controller']}: "
                f"{record['result']['result']}",
                refresh=False,
            )
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@dataclasses.dataclass
class CampaignRun:
    records: list[dict]
    interrupted: bool
    wall_time: float  # s
    jobs: int
    backend: str

    @property
    def trials_per_second(self) -> float:
        return len(self.records) / self.wall_time if self.wall_time > 0 else math.nan


def run_campaign(
    specs: Iterable[TrialSpec],
    jobs: int = 2,
    backend: str = "process",
    progress: bool = True,
    on_result: Callable[[dict], None] | None = None,
    scheduler: str | None = None,
) -> CampaignRun:
    """Run every spec; returns the finished records (in completion order)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    payload = [s.to_dict() for s in specs]
    records: list[dict] = []
    bar = _Progress(len(payload), progress)
    start = time.perf_counter()
    interrupted = False

    def finished(record: dict) -> None:
        # saved and kept as one step: an interrupt arriving in between would report a trial whose
        # file was never written (seen on CI), so Ctrl-C / SIGTERM wait until both are done
        with _signals_deferred():
            if on_result is not None:
                on_result(record)
            records.append(record)
        bar.update(record)

    try:
        if backend == "serial":
            for spec in payload:
                finished(run_spec(spec))
        elif backend == "process":
            interrupted = _run_processes(payload, jobs, finished)
        else:
            interrupted = _run_dask(payload, jobs, finished, scheduler)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    return CampaignRun(records, interrupted, time.perf_counter() - start, jobs, backend)


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT and SIGTERM back for the block (main thread, POSIX).

    Delivered right after it.
    """
    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "pthread_sigmask"
    ):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _run_processes(payload: list[dict], jobs: int, finished: Callable[[dict], None]) -> bool:
    import multiprocessing

    # fork would copy PyBullet's state into the workers; spawn starts them clean
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))
    try:
        pending = {pool.submit(run_spec, spec) for spec in payload}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                finished(future.result())
    except KeyboardInterrupt:
        for future in pending:
            future.cancel()
        pool.shutdown(wait=False, cancel_futures=True)
        return True
    pool.shutdown()
    return False


def _run_dask(
    payload: list[dict], jobs: int, finished: Callable[[dict], None], scheduler: str | None
) -> bool:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    else:
        client = Client(scheduler)
    futures = []
    try:
        futures = client.map(run_spec, payload, pure=False)
        for future in as_completed(futures):
            finished(future.result())
    except KeyboardInterrupt:
        client.cancel(futures)
        return True
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return False
