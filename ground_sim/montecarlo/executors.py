"""Executors: where the runs execute.  ONE campaign code path; only the executor differs.

Protocol (:class:`Executor`): ``submit(fn, *args) -> future`` and ``as_completed(futures) -> iterator of futures``
(futures have ``result()`` and ``cancel()``), plus ``close()`` and ``describe()``.  Implementations:

* :class:`LocalProcessPool` (default, ``--workers W``): W spawned worker processes, one task at a time each.
  Unlike :class:`concurrent.futures.ProcessPoolExecutor` a dead worker does not break the pool: its task's
  future fails with :class:`~ground_sim.montecarlo.worker.WorkerDied` and a new worker is started; a task that
  runs past ``hard_timeout_s`` has its worker killed (``SIGKILL``) and fails with
  :class:`~ground_sim.montecarlo.worker.RunTimeout`.  Workers ignore ``SIGINT`` (Ctrl-C is the driver's).
* :class:`DaskExecutor` (``--scheduler local`` = a ``LocalCluster``, ``--scheduler tcp://host:port`` = an existing
  cluster): ``Client.submit`` / ``distributed.as_completed``.  A worker that dies is restarted by its nanny and
  the task retried (``distributed.scheduler.allowed-failures``, default 3), then fails with ``KilledWorker``.
  Dask suspects every task *processing* on a dying worker; the LocalCluster is created with
  ``worker-saturation = 1.0`` (one task per worker thread) so a crashing run takes no innocent run with it --
  set the same in the scheduler's configuration of a remote cluster.  The per-run timeout is the soft one only
  (no hard kill of a remote worker).
* :class:`SerialExecutor` (``--workers 0``): in the calling process, in submission order (debugging; Ctrl-C and
  exceptions reach the driver directly).
"""
from __future__ import annotations

import collections
import concurrent.futures as cf
import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import signal
import threading
import time
from typing import Any, Callable, Iterable, Iterator, Protocol

from ground_sim.montecarlo.worker import RunTimeout, WorkerDied

__all__ = ["Executor", "LocalProcessPool", "SerialExecutor", "DaskExecutor", "make_executor", "check_scheduler",
           "dask_available"]


class Executor(Protocol):
    workers: int

    def submit(self, fn: Callable, *args: Any) -> Any: ...

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]: ...

    def close(self) -> None: ...

    def describe(self) -> str: ...


# ---------------------------------------------------------------------------------------------- serial
class SerialExecutor:
    """Runs each task in the calling thread when :meth:`as_completed` reaches it."""
    workers = 1

    def __init__(self):
        self._pending: dict = {}

    def submit(self, fn, *args):
        f = cf.Future()
        self._pending[f] = (fn, args)
        return f

    def as_completed(self, futures):
        for f in list(futures):
            job = self._pending.pop(f, None)
            if job is not None and f.set_running_or_notify_cancel():
                fn, args = job
                try:
                    f.set_result(fn(*args))
                except Exception as exc:   # noqa: BLE001 -- KeyboardInterrupt propagates to the driver
                    f.set_exception(exc)
            if f.done():
                yield f

    def close(self):
        for f in self._pending:
            f.cancel()
        self._pending.clear()

    def describe(self) -> str:
        return "serial (in-process)"


# ---------------------------------------------------------------------------------------------- local pool
#: most local worker processes (or LocalCluster workers) one campaign may start
MAX_WORKERS = 256
_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
_ENV_LOCK = threading.Lock()


def _orphan_watchdog(parent_pid: int) -> None:
    """A worker whose driver died (SIGKILL, crash) exits even in the middle of a hung run."""
    while True:
        time.sleep(1.0)
        if os.getppid() != parent_pid:
            os._exit(3)


def _worker_main(conn, parent_pid: int | None = None) -> None:   # runs in the worker process
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if parent_pid is not None:
        threading.Thread(target=_orphan_watchdog, args=(parent_pid,), daemon=True).start()
    import ground_sim.montecarlo.worker  # noqa: F401 -- the task module, loaded before the clock of a task starts
    try:
        conn.send(("ready", os.getpid(), None))
    except (BrokenPipeError, EOFError, OSError):
        return
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        tid, fn, args = msg
        try:
            reply = (tid, True, fn(*args))
        except Exception as exc:   # noqa: BLE001
            reply = (tid, False, exc)
        except BaseException as exc:   # KeyboardInterrupt / SystemExit raised by a task: that task failed
            reply = (tid, False, RuntimeError(f"task raised {type(exc).__name__}: {exc}"))
        try:
            conn.send(reply)
        except (BrokenPipeError, EOFError, OSError):
            return
        except Exception as exc:   # noqa: BLE001 -- unpicklable result or exception
            conn.send((tid, False, RuntimeError(f"task result could not be sent back: {exc!r}")))


class _Worker:
    __slots__ = ("proc", "conn", "task", "t0", "ready")

    def __init__(self, proc, conn):
        self.proc, self.conn, self.task, self.t0, self.ready = proc, conn, None, 0.0, False


def _death_reason(pid: int, code) -> str:
    if code is None:
        return f"worker process {pid} stopped responding"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"worker process {pid} died (killed by {name})"
    return f"worker process {pid} died (exit code {code})"


class LocalProcessPool:
    """``workers`` spawned processes; per-task hard timeout; survives worker deaths (see the module docstring)."""

    def __init__(self, workers: int | None = None, *, hard_timeout_s: float | None = None,
                 start_method: str = "spawn"):
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ValueError(f"workers: must be >= 1, got {workers}")
        self.hard_timeout_s = hard_timeout_s
        self._ctx = mp.get_context(start_method)
        self._tasks: collections.deque = collections.deque()
        self._lock = threading.Lock()
        self._wake_r, self._wake_w = self._ctx.Pipe(duplex=False)
        self._pool: list[_Worker] = []
        self._closed = False
        self._next_id = 0
        self.deaths = 0
        self._boot_failures = 0
        self._thread = threading.Thread(target=self._manage, name="montecarlo-pool", daemon=True)
        self._thread.start()

    def describe(self) -> str:
        return f"local process pool ({self.workers} worker{'s' if self.workers != 1 else ''})"

    # ------------------------------------------------------------------ client side
    def submit(self, fn, *args):
        f = cf.Future()
        with self._lock:
            if self._closed:
                raise RuntimeError("submit on a closed pool")
            self._tasks.append((f, fn, args, False))
        self._wake()
        return f

    def as_completed(self, futures):
        return cf.as_completed(list(futures))

    def close(self) -> None:
        """Cancel queued tasks, kill busy workers, stop idle ones."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            while self._tasks:
                self._tasks.popleft()[0].cancel()
        self._wake()
        self._thread.join(timeout=30)

    def _wake(self):
        try:
            self._wake_w.send_bytes(b"w")
        except OSError:
            pass

    # ------------------------------------------------------------------ manager thread
    def _spawn(self) -> _Worker:
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(target=_worker_main, args=(child, os.getpid()), name="montecarlo-worker",
                                 daemon=True)
        with _ENV_LOCK:   # one thread per worker for BLAS / OpenMP / numba (the parallelism is the pool)
            saved = {k: os.environ.get(k) for k in _THREAD_ENV}
            for k in _THREAD_ENV:
                os.environ.setdefault(k, "1")
            try:
                proc.start()
            finally:
                for k, v in saved.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
        child.close()
        w = _Worker(proc, parent)
        self._pool.append(w)
        return w

    def _retire(self, w: _Worker, kill: bool = False) -> None:
        if kill and w.proc.is_alive():
            w.proc.kill()
        w.proc.join(timeout=5)
        try:
            w.conn.close()
        except OSError:
            pass
        if w in self._pool:
            self._pool.remove(w)

    def _dispatch(self) -> None:
        while True:
            with self._lock:
                if not self._tasks:
                    return
                idle = [w for w in self._pool if w.ready and w.task is None and w.proc.is_alive()]
                if not idle:
                    # start workers up to the pool size; a task waits for a worker's "ready" (its start-up is
                    # not charged to the task's timeout)
                    starting = sum(1 for w in self._pool if not w.ready)
                    if len(self._pool) < self.workers and starting < len(self._tasks):
                        self._spawn()
                        continue
                    return
                f, fn, args, started = self._tasks.popleft()
            if not started and not f.set_running_or_notify_cancel():
                continue
            w = idle[0]
            self._next_id += 1
            try:
                w.conn.send((self._next_id, fn, args))
            except (BrokenPipeError, OSError):      # the worker is gone: not the task's fault, requeue it
                self._retire(w, kill=True)
                with self._lock:
                    self._tasks.appendleft((f, fn, args, True))
                continue
            except Exception as exc:   # noqa: BLE001 -- arguments that cannot be pickled
                f.set_exception(exc)
                continue
            w.task, w.t0 = (self._next_id, f), time.monotonic()

    def _finish(self, w: _Worker) -> None:
        try:
            tid, ok, payload = w.conn.recv()
        except (EOFError, OSError):
            return          # died mid-reply: the sentinel reports it
        if tid == "ready":
            w.ready = True
            self._boot_failures = 0
            return
        if w.task is None or w.task[0] != tid:
            return
        f = w.task[1]
        w.task = None
        if ok:
            f.set_result(payload)
        else:
            f.set_exception(payload)

    def _manage(self) -> None:
        try:
            self._loop()
        finally:
            for w in list(self._pool):
                if w.task is not None:
                    w.task[1].set_exception(RuntimeError("pool closed while the task was running"))
                    w.task = None
                    self._retire(w, kill=True)
                else:
                    try:
                        w.conn.send(None)
                    except OSError:
                        pass
                    self._retire(w, kill=False)
                    if w.proc.is_alive():
                        self._retire(w, kill=True)

    def _loop(self) -> None:
        while True:
            with self._lock:
                closed = self._closed
            if closed:
                return
            self._dispatch()
            waitables = [self._wake_r]
            for w in self._pool:
                waitables.append(w.proc.sentinel)
                if w.task is not None or not w.ready:
                    waitables.append(w.conn)
            timeout = 1.0
            if self.hard_timeout_s is not None:
                now = time.monotonic()
                for w in self._pool:
                    if w.task is not None:
                        timeout = min(timeout, max(0.0, w.t0 + self.hard_timeout_s - now))
            ready = set(mpc.wait(waitables, timeout=timeout))
            if self._wake_r in ready:
                while self._wake_r.poll():
                    self._wake_r.recv_bytes()
            for w in list(self._pool):
                if (w.task is not None or not w.ready) and (w.conn in ready
                                                            or (w.proc.sentinel in ready and w.conn.poll())):
                    self._finish(w)
                if w.proc.sentinel in ready:
                    if w.task is not None and w.conn.poll():
                        self._finish(w)
                    w.proc.join(timeout=1)
                    if not w.ready:
                        self._boot_failures += 1
                        if self._boot_failures >= 3:      # workers cannot start at all: fail, do not spin
                            reason = _death_reason(w.proc.pid, w.proc.exitcode)
                            with self._lock:
                                queued, self._tasks = list(self._tasks), collections.deque()
                            for f, _fn, _args, started in queued:
                                if started or f.set_running_or_notify_cancel():
                                    f.set_exception(WorkerDied(f"worker processes fail to start: {reason}"))
                    if w.task is not None:
                        self.deaths += 1
                        w.task[1].set_exception(WorkerDied(_death_reason(w.proc.pid, w.proc.exitcode)))
                        w.task = None
                    self._retire(w)
            if self.hard_timeout_s is not None:
                now = time.monotonic()
                for w in list(self._pool):
                    if w.task is not None and now - w.t0 > self.hard_timeout_s:
                        f = w.task[1]
                        w.task = None
                        self._retire(w, kill=True)
                        f.set_exception(RunTimeout(
                            f"timeout: run exceeded {self.hard_timeout_s:g} s without returning to Python; "
                            f"worker process {w.proc.pid} killed"))


# ---------------------------------------------------------------------------------------------- dask
def dask_available() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


class DaskExecutor:
    """Dask distributed: ``address = "local"`` starts a ``LocalCluster`` (``workers`` single-threaded workers,
    ``processes`` True = one process each); else ``tcp://host:port`` of a running scheduler."""

    def __init__(self, address: str, workers: int | None = None, *, processes: bool = True):
        if not dask_available():
            raise ValueError("--scheduler needs dask distributed: pip install 'rlv-gnc[distributed]' "
                             "(or pip install 'dask[distributed]')")
        import logging

        from distributed import Client, LocalCluster
        self._cluster = None
        if address == "local":
            n = int(workers or os.cpu_count() or 1)
            import dask
            # one task in flight per worker thread: a run that kills its worker then takes no innocent queued
            # run with it (Dask counts every task processing on a dead worker as suspicious)
            with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
                self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes,
                                             dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self._cluster)
            self.address = f"LocalCluster({n} {'process' if processes else 'thread'} workers)"
        else:
            try:
                self.client = Client(address, timeout=30)
            except OSError as exc:
                raise ValueError(f"--scheduler {address}: cannot connect ({exc})") from None
            self.address = address
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)

    def as_completed(self, futures):
        from distributed import as_completed
        return as_completed(list(futures))

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()

    def describe(self) -> str:
        return f"dask {self.address}"


def check_scheduler(scheduler: str | None, workers: int | None = None) -> None:
    """Validate ``--scheduler`` / ``--workers`` without starting anything (ValueError naming the option)."""
    if workers is not None and not 0 <= workers <= MAX_WORKERS:
        raise ValueError(f"--workers: must be in [0, {MAX_WORKERS}], got {workers}")
    if scheduler:
        if scheduler != "local" and "://" not in scheduler:
            raise ValueError(f"--scheduler: expected 'local' or an address like tcp://host:8786, got {scheduler!r}")
        if not dask_available():
            raise ValueError("--scheduler needs dask distributed: pip install 'rlv-gnc[distributed]' "
                             "(or pip install 'dask[distributed]')")
        if scheduler == "local" and workers == 0:
            raise ValueError("--workers 0 (serial) cannot be combined with --scheduler")


def make_executor(workers: int | None = None, scheduler: str | None = None, *,
                  hard_timeout_s: float | None = None, dask_processes: bool = True) -> Executor:
    """``scheduler`` None: the local pool (``workers`` = 0: serial); ``"local"`` or ``tcp://...``: Dask."""
    check_scheduler(scheduler, workers)
    if scheduler:
        return DaskExecutor(scheduler, workers, processes=dask_processes)
    if workers == 0:
        return SerialExecutor()
    return LocalProcessPool(workers, hard_timeout_s=hard_timeout_s)
