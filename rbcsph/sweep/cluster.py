"""Where the members run: a LocalCluster sized to this machine, or an existing Dask cluster.

Local: one worker process per concurrent member (each member is a process of its own
anyway; the worker only waits for it), one task slot each, ``workers x threads <= cores``.
Remote (``--scheduler tcp://host:8786``): whatever workers joined it. If every worker
declares a ``cores`` resource (``dask worker ADDRESS --nthreads 8 --resources cores=8``), a
member asks for ``threads`` of them, so that a big worker runs ``cores / threads`` members at
once; otherwise a member takes one task slot (start such workers with ``--nthreads 1``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import signal
import threading

log = logging.getLogger("rbcsph.sweep")


@dataclasses.dataclass
class Connection:
    """A connected client and what the tasks need to know about its cluster."""

    client: object
    description: str
    resources: dict | None  # per-member task resources, or None
    environment: dict  # variables the member gets back from the client (member.environment)


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def local_size(workers: int | None, threads: int, members: int) -> tuple[int, str | None]:
    """Workers of the LocalCluster, and a warning if they oversubscribe the cores."""
    cores = available_cores()
    if workers is None:
        workers = max(1, cores // threads)
    workers = max(1, min(workers, members))
    warning = None
    if workers * threads > cores:
        warning = (f"{workers} workers x {threads} threads per run = {workers * threads} > {cores} cores: "
                   f"the members will share cores")
    return workers, warning


@contextlib.contextmanager
def _sigint_ignored():
    """Worker processes started in here ignore SIGINT (kept across exec): a Ctrl-C in the
    terminal reaches the whole process group and would kill a LocalCluster's workers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _dashboard(client) -> str:
    services = client.scheduler_info().get("services", {})
    if "dashboard" not in services:
        return "dashboard: not available (install bokeh)"
    return f"dashboard: {client.dashboard_link}"


def _local(workers: int, say) -> Connection:
    import dask
    from distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.WARNING)  # the CLI logs INFO: not the in-process scheduler's
    # One member per worker at a time: the scheduler hands a worker its next task only when it
    # is free (worker-saturation 1.1, the default, queues two per single-slot worker).
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}), _sigint_ignored():
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, memory_limit=0,
                               silence_logs=logging.ERROR)
    client = Client(cluster)
    # The nanny sets OMP_NUM_THREADS=1 and co. in its workers; a member gets the client's values
    # back, so that it runs exactly as the same command typed here would.
    names = dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {}
    environment = {name: os.environ.get(name) for name in names}
    return Connection(client, f"a LocalCluster at {cluster.scheduler_address}, {workers} worker(s)", None, environment)


def _wait_for_worker(client, address: str, cancelled, say) -> dict | None:
    """The cluster's workers, once there is one; None if ``cancelled()`` first."""
    workers = client.scheduler_info().get("workers", {})
    if not workers:
        say(f"waiting for a worker to join {address} ...")
    while not workers:
        try:
            client.wait_for_workers(1, timeout=2)
        except TimeoutError:
            if cancelled():
                return None
        workers = client.scheduler_info().get("workers", {})
    return workers


def _remote(address: str, threads: int, say, cancelled) -> Connection | None:
    from distributed import Client

    from rbcsph.sweep.spec import SweepError

    try:
        client = Client(address, timeout="30s")
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"--scheduler {address}: cannot connect ({exc})") from None
    workers = _wait_for_worker(client, address, cancelled, say)
    if workers is None:
        client.close()
        return None
    declared = all("cores" in (w.get("resources") or {}) for w in workers.values())
    resources = {"cores": threads} if declared else None
    slots = sum(w.get("nthreads", 1) for w in workers.values())
    how = f"{threads} 'cores' resource(s) per member" if declared else "one task slot per member"
    return Connection(client, f"scheduler {address}: {len(workers)} worker(s), {slots} slot(s), {how}", resources, {})


@contextlib.contextmanager
def connect(scheduler: str | None, workers: int | None, threads: int, members: int, say=print,
            cancelled=lambda: False):
    """A :class:`Connection` for the sweep, closed (and a local cluster shut down) on exit;
    None if ``cancelled()`` while waiting for a remote cluster's first worker."""
    if scheduler:
        connection = _remote(scheduler, threads, say, cancelled)
        if connection is None:
            yield None
            return
    else:
        count, warning = local_size(workers, threads, members)
        if warning:
            say(f"warning: {warning}")
        connection = _local(count, say)
    client = connection.client
    try:
        say(f"sweep on {connection.description}; {_dashboard(client)}")
        yield connection
    finally:
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None and not scheduler:
            cluster.close()
