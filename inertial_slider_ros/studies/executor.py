"""One interface for running many independent simulations: here, in processes, or on Dask.

Sweeps, fits and :func:`~inertial_slider_ros.physics.run.run_many` hand a function and a
list of items to :meth:`Executor.map` and get the results back in the order of the items;
where they ran does not change a single bit of them (every run is deterministic). The
default is local processes; :func:`make_executor` with a scheduler address (``tcp://...``,
or ``local`` for a throw-away cluster on this machine) sends the same work to a
``dask.distributed`` cluster without any other change.

Items are sent in chunks (a few per worker) so that short runs do not drown in
scheduling overhead; a pool is kept open across calls (a fit maps many times, and each
new worker process loads the compiled kernel once).
"""

import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

from ..physics.config import ConfigError
from ..physics.run import Progress


#: Thread counts of the linear-algebra libraries in worker processes. The plant matrices
#: are tiny; a BLAS thread pool per worker only fights the other workers for the cores
#: (measured: 10 ms a run with one thread, 100-450 ms with the default on 2 loaded cores).
_ONE_THREAD = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                      "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")}


class _single_threaded_children:
    """Set the thread variables while child processes are started (their env is copied)."""

    def __enter__(self):
        self.saved = {k: os.environ.get(k) for k in _ONE_THREAD}
        for key, value in _ONE_THREAD.items():
            os.environ.setdefault(key, value)

    def __exit__(self, *exc):
        for key, value in self.saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        return False


class _LineProgress:
    """Progress as a line every tenth of the work (for logs, where a bar cannot redraw)."""

    def __init__(self, total, label):
        self.total, self.label, self.done, self.next = total, label, 0, 0.1
        self.start = time.perf_counter()

    def update(self, n=1):
        self.done += n
        if self.done >= self.next * self.total or self.done >= self.total:
            while self.next * self.total <= self.done:
                self.next += 0.1
            elapsed = time.perf_counter() - self.start
            sys.stderr.write(f"{self.label}: {self.done}/{self.total} in {elapsed:.1f} s\n")
            sys.stderr.flush()


def _bar(executor, total, label):
    """A progress bar on a terminal; lines in a log if the executor asks for them."""
    if label and executor.progress_lines and not sys.stderr.isatty() and total > 1:
        return _LineProgress(total, label)
    return Progress(total, label or "", enabled=None if label else False)


def _ready(_):
    return os.getpid()


def _report(on_result, chunks, index, results):
    """Call ``on_result`` with the item indices of one finished chunk."""
    if on_result is not None:
        first = sum(len(c) for c in chunks[:index])
        for k, result in enumerate(results):
            on_result(first + k, result)


def _apply_chunk(fn, chunk):
    return [fn(item) for item in chunk]


def _chunks(items, workers, per_worker=4, largest=32):
    """A few chunks per worker (fewer round trips), none so large that progress stalls."""
    if not items:
        return []
    size = min(largest, max(1, -(-len(items) // (max(workers, 1) * per_worker))))
    return [items[i:i + size] for i in range(0, len(items), size)]


class Executor:
    """Runs ``fn`` over items; the interface every backend offers (and the serial one)."""

    workers = 1
    name = "serial"
    progress_lines = False    #: print progress lines when stderr is not a terminal

    def map(self, fn, items, label=None, on_result=None):
        """``[fn(item) for item in items]``, with a progress bar when ``label`` is given.

        ``on_result(index, result)`` is called as each result arrives (in any order), so
        that a long sweep can store what it has before it ends.
        """
        items = list(items)
        bar = _bar(self, len(items), label)
        out = []
        for index, item in enumerate(items):
            out.append(fn(item))
            if on_result is not None:
                on_result(index, out[-1])
            bar.update()
        return out

    def close(self):
        """Release workers (nothing to do for the serial executor)."""

    def __enter__(self):
        """Use as a context manager: closed on exit."""
        return self

    def __exit__(self, *exc):
        """Close the workers."""
        self.close()
        return False

    def describe(self) -> str:
        """One line saying where the work runs."""
        return f"{self.name} ({self.workers} worker{'s' if self.workers != 1 else ''})"


class SerialExecutor(Executor):
    """Everything in this process, one item after the other."""


class ProcessExecutor(Executor):
    """Local worker processes (:class:`concurrent.futures.ProcessPoolExecutor`)."""

    name = "local processes"

    def __init__(self, workers=None):
        """Up to ``workers`` processes (default: the number of CPUs)."""
        self.workers = int(workers or os.cpu_count() or 1)
        self._pool = None

    def map(self, fn, items, label=None, on_result=None):
        """Run the chunks in the pool; results in item order."""
        items = list(items)
        if len(items) <= 1:
            return Executor.map(self, fn, items, label, on_result)
        if self._pool is None:
            # spawned (not forked) workers, so that they start with one BLAS thread each
            with _single_threaded_children():
                self._pool = ProcessPoolExecutor(
                    max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"))
                list(self._pool.map(_ready, range(self.workers)))   # start them all now
        chunks = _chunks(items, self.workers)
        bar = _bar(self, len(items), label)
        futures = {self._pool.submit(_apply_chunk, fn, c): i for i, c in enumerate(chunks)}
        parts = [None] * len(chunks)
        for future in as_completed(futures):
            index = futures[future]
            parts[index] = future.result()
            _report(on_result, chunks, index, parts[index])
            bar.update(len(chunks[index]))
        return [r for part in parts for r in part]

    def close(self):
        """Shut the pool down."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


class DaskExecutor(Executor):
    """A ``dask.distributed`` cluster: an address, a ``Client``, or a local cluster."""

    name = "dask"

    def __init__(self, address=None, client=None, workers=None):
        """Connect to ``address`` (``local`` or None starts a LocalCluster of ``workers``)."""
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError("--scheduler needs dask.distributed: "
                              "pip install 'inertial_slider_ros[dask]'") from None
        self._own = client is None
        self._cluster = None
        if client is None:
            if address in (None, "", "local"):
                with _single_threaded_children():
                    self._cluster = LocalCluster(
                        n_workers=int(workers or os.cpu_count() or 1), threads_per_worker=1,
                        processes=True, dashboard_address=":0")
                client = Client(self._cluster)
            elif address.endswith(".json") and os.path.isfile(address):
                client = Client(scheduler_file=address, timeout="20s")   # dask-scheduler file
            else:
                try:
                    client = Client(address, timeout="20s")
                except (OSError, TimeoutError) as exc:
                    raise ConfigError(f"--scheduler: cannot reach {address} ({exc})") from None
        self.client = client
        self.address = client.scheduler.address
        self.workers = max(1, sum(w.get("nthreads", 1) for w in
                                  client.scheduler_info().get("workers", {}).values()))

    def map(self, fn, items, label=None, on_result=None):
        """Submit the chunks as tasks; gather in item order."""
        from distributed import as_completed as dask_completed
        items = list(items)
        if not items:
            return []
        chunks = _chunks(items, self.workers)
        bar = _bar(self, len(items), label)
        futures = self.client.map(_apply_chunk, [fn] * len(chunks), chunks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        parts = [None] * len(chunks)
        for future in dask_completed(futures):
            i = index[future.key]
            parts[i] = future.result()
            _report(on_result, chunks, i, parts[i])
            bar.update(len(chunks[i]))
        return [r for part in parts for r in part]

    def close(self):
        """Close the client (and the cluster this executor started)."""
        if self._own:
            self.client.close()
            if self._cluster is not None:
                self._cluster.close()

    def describe(self) -> str:
        """The scheduler and the number of worker threads."""
        return f"dask at {self.address} ({self.workers} worker threads)"


def make_executor(scheduler=None, workers=None) -> Executor:
    """The executor for a ``--scheduler`` address and ``--workers`` count.

    No scheduler: local processes (serial for one worker). A scheduler address:
    that Dask cluster; ``local``: a Dask cluster on this machine.
    """
    if scheduler:
        return DaskExecutor(scheduler, workers=workers)
    workers = int(workers or os.cpu_count() or 1)
    if workers <= 1:
        return SerialExecutor()
    return ProcessExecutor(workers)


__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor"]
