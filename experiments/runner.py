"""Execute a study's plan: a local process pool by default, or a Dask cluster.

Each plan row becomes a :class:`RunSpec` (device, parameters, seed); the coordinator
(this process) keeps at most one run in flight per worker slot, writes every start
and every finished run to the ledger at once, and shows a progress bar (done,
failed, ETA). A run that raises, calls ``sys.exit``, kills its own process (a
segfault, ``os._exit``), returns a non-finite response or exceeds the per-run
timeout is recorded as failed with its reason; the other runs go on.

The local pool is one spawned process per slot, each running one run at a time, so
the coordinator can stop exactly one run: a timed-out run is ended by killing its
worker (this also stops a compiled kernel, which a signal inside the process cannot)
and a fresh worker takes the slot. Workers die with the coordinator (Linux
``PR_SET_PDEATHSIG``, and a watch on the parent elsewhere), and SIGTERM to the
coordinator is handled as Ctrl-C: workers stopped, finished runs kept, lock released.

Cores: ``workers x numba_threads <= cores``. By default ``workers = cores`` and one
Numba thread per worker (``NUMBA_NUM_THREADS`` is set in every worker before numba
is imported there); ``threads`` may be raised as long as the product stays within
the cores of this machine.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from multiprocessing.connection import wait as mp_wait
from pathlib import Path
from typing import Any

import numpy as np

from doe.errors import UserError
from experiments.ledger import Ledger, input_hash, utc_now

DASK_TIMEOUT_GRACE_S = 5.0  # beyond the task's own alarm, a Dask run is given up



def run_seed(study_seed: int, run_id: int, stream: str = "plan") -> int:
    """The seed of one run: independent streams from the study seed (numpy SeedSequence).

    ``stream`` separates plan runs from confirmation runs, so confirmation never
    repeats a plan run's noise.
    """
    tag = {"plan": 0, "confirm": 1}[stream]
    state = np.random.SeedSequence(entropy=study_seed, spawn_key=(tag, run_id)).generate_state(1)
    return int(state[0])


@dataclass(frozen=True)
class RunSpec:
    """One simulation to do: ``device`` is a registry name or an entry point."""

    run_id: int
    device: str
    params: Mapping[str, Any]
    seed: int
    target: str | None = None  # package.module:function, resolved by the coordinator

    def inputs(self) -> dict:
        return {"device": self.device, "params": dict(self.params), "seed": self.seed}

    @property
    def input_hash(self) -> str:
        return input_hash(self.inputs())


@dataclass(frozen=True)
class RunOutcome:
    """What a worker sends back. ``error`` is None for a successful run."""

    run_id: int
    responses: Mapping[str, float] | None
    error: str | None
    started_at: str
    elapsed_s: float
    host: str
    pid: int | None  # None when the worker was lost with the run


@dataclass(frozen=True)
class RunSummary:
    """The end of a ``doe run``: counts, time (s) and the failed runs' messages."""

    study: str
    ledger: str
    executor: str
    workers: int
    threads_per_worker: int
    total: int
    reused: int
    executed: int
    done: int
    failed: int
    elapsed_s: float
    failures: tuple = ()

    def to_dict(self) -> dict:
        out = dict(self.__dict__)
        out["failures"] = [{"run_id": r, "error": e} for r, e in self.failures]
        return out

    def text(self) -> str:
        where = (f"on {self.executor} ({self.workers} workers x {self.threads_per_worker} Numba threads)"
                 if self.executed else "(nothing left to run)")
        lines = [
            f"study {self.study}: {self.done} of {self.total} runs done, {self.failed} failed "
            f"({self.executed} run now, {self.reused} kept from the ledger) in {self.elapsed_s:.1f} s "
            f"{where}",
        ]
        for run_id, error in self.failures:
            lines.append(f"  run {run_id} failed: {error}")
        return "\n".join(lines)


class _RunTimeout(Exception):
    pass


def _set_numba_threads(threads: int) -> None:
    if "numba" in sys.modules:  # already imported here: lower the thread count at run time
        import numba

        # numba.config fills its NUMBA_* settings from the environment at import, out of mypy's sight
        limit = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
        numba.set_num_threads(max(1, min(threads, limit)))
    else:
        os.environ["NUMBA_NUM_THREADS"] = str(threads)


def _check_responses(responses) -> dict:
    if not isinstance(responses, Mapping):
        raise TypeError(f"the device returned {type(responses).__name__}, not a dict of responses")
    out = {}
    for key, value in responses.items():
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise TypeError(f"response {key!r} = {value!r} is not a number") from None
        # kept as null: a side output may be undefined (no stalks fed -> no stalk speed);
        # the coordinator fails the run only when a study response is not finite
        out[str(key)] = number if math.isfinite(number) else None
    return out


def _missing_response(responses: Mapping[str, float | None] | None, required: Sequence[str]) -> str | None:
    responses = responses or {}
    for name in required:
        if name not in responses:
            return (f"the device returned no response {name!r} (it returns: "
                    f"{', '.join(responses) or 'nothing'}); fix the study's [[response]] names")
        if responses[name] is None:
            return f"response {name!r} is not a finite number (the simulation blew up?)"
    return None


def _timeout_message(timeout: float) -> str:
    return f"timed out after {timeout:g} s (raise --timeout)"


def _was_timeout(exc: BaseException) -> bool:
    """The alarm fired inside a compiled kernel: Numba reports a SystemError around it."""
    link: BaseException | None = exc
    seen = 0
    while link is not None and seen < 10:
        if isinstance(link, _RunTimeout):
            return True
        link, seen = link.__cause__ or link.__context__, seen + 1
    return False


def run_one(spec: RunSpec, threads: int = 1, timeout: float | None = None) -> RunOutcome:
    """Run one simulation in this process; never raises for a failing device.

    ``timeout`` arms SIGALRM (the Dask workers' only way); the local pool passes None
    and kills the worker process from outside instead, which also stops a kernel.
    """
    from experiments.devices import load_target

    _set_numba_threads(threads)
    started_at, t0 = utc_now(), time.perf_counter()
    # the alarm's limit, or None: no limit, or not the main thread (signals go there only)
    alarm = timeout if threading.current_thread() is threading.main_thread() else None
    previous = None
    try:
        if alarm is not None:
            limit = alarm

            def _alarm(signum, frame):
                raise _RunTimeout(_timeout_message(limit))

            previous = signal.signal(signal.SIGALRM, _alarm)
            signal.setitimer(signal.ITIMER_REAL, alarm)
        simulate = load_target(spec.target or spec.device)
        responses = _check_responses(simulate(dict(spec.params), spec.seed))
        error = None
    except _RunTimeout as exc:
        responses, error = None, str(exc)
    except SystemExit as exc:  # a device that ends the process fails only its run
        responses, error = None, (f"the device called sys.exit({exc.code!r}); a device returns "
                                  "its responses or raises")
    except Exception as exc:  # the run failed; the study goes on
        responses = None
        if alarm is not None and _was_timeout(exc):
            error = _timeout_message(alarm)
        else:
            where = traceback.extract_tb(exc.__traceback__)[-1]
            error = (f"{type(exc).__name__}: {exc} "
                     f"(at {Path(where.filename).name}:{where.lineno})")
    finally:
        if alarm is not None:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    return RunOutcome(run_id=spec.run_id, responses=responses, error=error, started_at=started_at,
                      elapsed_s=time.perf_counter() - t0, host=socket.gethostname(), pid=os.getpid())


# -- the local pool: one process per slot, each killable on its own -------------------
def _die_with_parent(parent_pid: int) -> None:
    """End this worker when the coordinator dies (kill -9 included)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: the kernel kills us with the parent
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)

    def watch():  # elsewhere (and as a fallback): poll for the parent
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _worker_main(conn, threads: int, parent_pid: int) -> None:
    _die_with_parent(parent_pid)
    os.environ["NUMBA_NUM_THREADS"] = str(threads)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the coordinator's to handle
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        if spec is None:
            return
        conn.send("started")  # the timeout counts from here, not from the worker's start-up
        conn.send(run_one(spec, threads, None))


def _death_message(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return (f"the worker process died from {name} while running this run (a crash in compiled "
                "code, out of memory, or killed); doe run --retry-failed runs it again")
    return (f"the worker process exited with code {code} while running this run (the device "
            "called os._exit?); doe run --retry-failed runs it again")


class _Worker:
    def __init__(self, ctx, threads: int):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child, threads, os.getpid()), daemon=True)
        self.proc.start()
        child.close()
        self.spec: RunSpec | None = None
        self.since: float | None = None  # when the worker began the run

    def send(self, spec: RunSpec) -> None:
        self.spec, self.since = spec, None
        self.conn.send(spec)

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)
        self.conn.close()


class _LocalPool:
    """Spawned worker processes, one run each at a time.

    A worker that dies (segfault, ``os._exit``, out of memory) fails only its own run
    and is replaced; a run past its timeout is stopped by killing its worker, which
    works even inside a compiled kernel that never returns to Python.
    """

    name = "local process pool"

    def __init__(self, workers: int, threads: int):
        self.workers, self.threads = workers, threads
        self.ctx = multiprocessing.get_context("spawn")
        self.pool: list[_Worker] = []

    @property
    def slots(self) -> int:
        return self.workers

    def _prune(self) -> None:
        # a dead worker still holding a run stays until wait() reports that run as failed;
        # dropping it here lost the run and left the coordinator waiting for it forever
        self.pool = [w for w in self.pool if w.proc.is_alive() or w.spec is not None]

    def submit(self, spec: RunSpec, timeout: float | None):
        self._prune()
        idle = next((w for w in self.pool if w.spec is None), None)
        if idle is None:
            idle = _Worker(self.ctx, self.threads)
            self.pool.append(idle)
        idle.send(spec)
        return idle

    def wait(self, timeout: float | None, poll_s: float = 0.5) -> list[RunOutcome]:
        busy = [(w, w.spec) for w in self.pool if w.spec is not None]
        if not busy:
            return []
        mp_wait([w.conn for w, _ in busy] + [w.proc.sentinel for w, _ in busy], timeout=poll_s)
        out = []
        for w, spec in busy:
            outcome = None
            try:
                while outcome is None and w.conn.poll():
                    message = w.conn.recv()
                    if message == "started":
                        w.since = time.monotonic()
                    else:
                        outcome = message
            except (EOFError, OSError):
                outcome = None
            if outcome is not None:
                w.spec = None
                out.append(outcome)
                continue
            if not w.proc.is_alive():
                w.proc.join()
                out.append(RunOutcome(spec.run_id, None, _death_message(w.proc.exitcode),
                                      utc_now(), time.monotonic() - (w.since or time.monotonic()),
                                      socket.gethostname(), w.proc.pid))
                w.spec = None
                w.kill()
            elif timeout is not None and w.since is not None and time.monotonic() - w.since > timeout:
                w.kill()
                out.append(RunOutcome(spec.run_id, None, _timeout_message(timeout), utc_now(),
                                      timeout, socket.gethostname(), w.proc.pid))
                w.spec = None
        self._prune()
        return out

    def kill(self):
        for w in self.pool:
            w.kill()
        self.pool = []

    def close(self):
        for w in self.pool:
            try:
                w.conn.send(None)
            except OSError:
                pass
        for w in self.pool:
            w.proc.join(5)
            w.kill()
        self.pool = []


class _DaskPool:
    """Runs on a Dask distributed cluster (an address) or a LocalCluster of N workers."""

    def __init__(self, scheduler: str | None, local_workers: int | None, threads: int):
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - dask[distributed] is a dependency
            raise UserError("the Dask executor needs dask[distributed]: "
                            "pip install 'dask[distributed]'") from None
        self.threads = threads
        self.cluster = None
        self.in_flight: dict = {}
        if local_workers is not None:
            self.cluster = LocalCluster(
                n_workers=local_workers, threads_per_worker=1, processes=True,
                dashboard_address=None, env={"NUMBA_NUM_THREADS": str(threads)})
            self.client = Client(self.cluster)
            self.name = f"Dask LocalCluster ({local_workers} workers)"
        else:
            try:
                self.client = Client(scheduler, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise UserError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc}); "
                                "start it with `dask scheduler` and workers with `dask worker ADDRESS`") from None
            self.name = f"Dask cluster {scheduler}"
        info = (self.client.scheduler_info(n_workers=-1) if _accepts_n_workers(self.client)
                else self.client.scheduler_info())
        self._slots = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        self.workers = len(info.get("workers", {})) or 1

    @property
    def slots(self) -> int:
        return self._slots

    def submit(self, spec: RunSpec, timeout: float | None):
        fut = self.client.submit(run_one, spec, self.threads, timeout, pure=False,
                                 key=f"run-{spec.run_id}-{spec.input_hash[:12]}-{time.time_ns()}")
        self.in_flight[fut] = (spec, time.monotonic())
        return fut

    def wait(self, timeout: float | None) -> list[RunOutcome]:
        finished, _ = _dask_wait(list(self.in_flight))
        out = []
        for fut in finished:
            spec, _ = self.in_flight.pop(fut)
            out.append(_outcome_of(fut, spec))
        # the task's own alarm failed to stop it (a kernel that never returns): give it up;
        # a running Dask task cannot be stopped from the client
        for fut, (spec, t) in list(self.in_flight.items()):
            if timeout is not None and time.monotonic() - t > timeout + DASK_TIMEOUT_GRACE_S:
                self.in_flight.pop(fut)
                fut.cancel()
                out.append(RunOutcome(spec.run_id, None, _timeout_message(timeout), utc_now(),
                                      timeout, socket.gethostname(), None))
        return out

    def kill(self):
        self.close()

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _accepts_n_workers(client) -> bool:
    import inspect

    return "n_workers" in inspect.signature(client.scheduler_info).parameters


def plan_threads(workers: int | None, threads: int | None, cores: int | None = None) -> tuple[int, int]:
    """Workers and Numba threads per worker within the cores: ``workers x threads <= cores``."""
    cores = cores or os.cpu_count() or 1
    if workers is not None and workers < 1:
        raise UserError(f"--workers {workers}: give 1 or more")
    if threads is not None and threads < 1:
        raise UserError(f"--threads {threads}: give 1 or more")
    if workers is None:
        workers = max(1, cores // (threads or 1))
    if threads is None:
        threads = max(1, cores // workers)
    if workers * threads > cores:
        raise UserError(f"{workers} workers x {threads} Numba threads exceed the {cores} cores of this "
                        f"machine: use at most {cores} workers x threads in all (e.g. --workers {cores})")
    return workers, threads


def check_executor(workers: int | None, threads: int | None, scheduler: str | None,
                   dask_local: int | None, timeout: float | None) -> tuple[int | None, int]:
    """Validate the executor options; returns (workers, Numba threads per worker)."""
    if scheduler and dask_local:
        raise UserError("give --scheduler or --dask-local, not both")
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise UserError(f"--timeout {timeout:g}: give a time limit in seconds above 0")
    if dask_local is not None:
        return plan_threads(dask_local, threads)
    if scheduler is None:
        return plan_threads(workers, threads)
    if threads is not None and threads < 1:
        raise UserError(f"--threads {threads}: give 1 or more")
    return workers, threads or 1


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled as Ctrl-C: workers stopped, finished runs kept, lock released."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def execute(study_name: str, specs: Sequence[RunSpec], ledger: Ledger, *,
            workers: int | None = None, threads: int | None = None,
            scheduler: str | None = None, dask_local: int | None = None,
            timeout: float | None = None, retry_failed: bool = False,
            progress: bool = True, on_outcome: Callable[[RunOutcome], None] | None = None,
            kind: str = "plan", required: Sequence[str] = ()) -> RunSummary:
    """Run every spec whose ledger row is not finished; the caller holds the ledger lock."""
    t0 = time.perf_counter()
    workers, threads = check_executor(workers, threads, scheduler, dask_local, timeout)
    ledger.sync_plan([(s.run_id, s.inputs(), s.seed) for s in specs], kind=kind)
    rows = {r.run_id: r for r in ledger.runs(kind=kind)}
    todo_status = {"pending", "failed"} if retry_failed else {"pending"}
    todo = [s for s in specs if rows[s.run_id].status in todo_status]
    reused = sum(1 for s in specs if rows[s.run_id].status == "done")
    failures: list[tuple[int, str]] = []
    if not todo:
        counts = ledger.counts(kind=kind)
        failures = [(r.run_id, r.error) for r in ledger.runs(kind=kind, status="failed")]
        return RunSummary(study_name, str(ledger.path), "nothing to run", workers or 0, threads or 0,
                          len(specs), reused, 0, counts["done"], counts["failed"],
                          time.perf_counter() - t0, tuple(failures))
    main_thread = threading.current_thread() is threading.main_thread()
    previous_term = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    pool = None
    bar = _NoBar()
    pool_name, pool_workers = _LocalPool.name, workers or 1
    try:
        pool = (_DaskPool(scheduler, dask_local, threads) if (scheduler or dask_local)
                else _LocalPool(pool_workers, threads))
        pool_name, pool_workers = pool.name, pool.workers
        ledger.set_meta(executor=pool.name, workers=pool.workers, threads_per_worker=threads)
        bar = _progress(study_name, len(todo), progress)
        n_done = n_failed = 0
        queue = list(todo)
        in_flight = 0
        while queue or in_flight:
            while queue and in_flight < pool.slots:
                spec = queue.pop(0)
                ledger.mark_running(spec.run_id, host=socket.gethostname(), pid=None, kind=kind)
                pool.submit(spec, timeout)
                in_flight += 1
            outcomes = pool.wait(timeout)
            in_flight -= len(outcomes)
            for out in outcomes:
                missing = _missing_response(out.responses, required) if out.error is None else None
                if missing:
                    out = replace(out, error=missing)
                ledger.finish(out.run_id, responses=out.responses, error=out.error,
                              elapsed_s=out.elapsed_s, host=out.host, pid=out.pid,
                              started_at=out.started_at, kind=kind)
                if out.error is None:
                    n_done += 1
                else:
                    n_failed += 1
                    failures.append((out.run_id, out.error))
                    bar.write(f"run {out.run_id} failed: {out.error}")
                if on_outcome is not None:
                    on_outcome(out)
                bar.update(1)
                bar.set_postfix(done=n_done, failed=n_failed)
    except KeyboardInterrupt:
        # Ctrl-C or SIGTERM: stop the workers now; the runs in flight stay 'running' and
        # the next doe run does them again, every finished run is already in the ledger
        if pool is not None:
            pool.kill()
            pool = None
        raise
    finally:
        bar.close()
        if pool is not None:
            pool.close()
        if main_thread:
            signal.signal(signal.SIGTERM, previous_term)
    counts = ledger.counts(kind=kind)
    return RunSummary(study_name, str(ledger.path), pool_name, pool_workers, threads, len(specs),
                      reused, n_done + n_failed, counts["done"], counts["failed"],
                      time.perf_counter() - t0, tuple(failures))


def _dask_wait(futures):
    from distributed import wait as dask_wait

    try:
        result = dask_wait(futures, timeout=0.5, return_when="FIRST_COMPLETED")
        return result.done, result.not_done
    except (TimeoutError, cf.TimeoutError):
        return set(), set(futures)


def _outcome_of(fut, spec: RunSpec) -> RunOutcome:
    try:
        return fut.result()
    except Exception as exc:  # e.g. a Dask worker lost, or the run could not be sent
        return RunOutcome(spec.run_id, None, f"worker lost: {type(exc).__name__}: {exc}",
                          utc_now(), 0.0, socket.gethostname(), None)


class _NoBar:
    def update(self, n): pass
    def set_postfix(self, **kw): pass
    def write(self, text): print(text, file=sys.stderr)
    def close(self): pass


def _progress(name: str, total: int, enabled: bool):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    bar = tqdm(total=total, desc=name, unit="run", file=sys.stderr, dynamic_ncols=True, mininterval=0.5)
    bar.set_postfix(done=0, failed=0)
    return bar
