"""Where a sweep's runs execute: this process, a local process pool, or a Ray cluster.

Each executor yields the rows in the order the runs finish; the sweep sorts them afterwards.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import socket
import time
from collections.abc import Iterator, Sequence

from vofabrik.errors import InvalidInputError, MissingExtraError, VofabrikError
from vofabrik.sweep.runs import execute
from vofabrik.sweep.spec import RunSpec
from vofabrik.sweep.table import INSTALL_HINT, RunRow


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def in_process(specs: Sequence[RunSpec]) -> Iterator[RunRow]:
    for spec in specs:
        yield execute(spec)


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and ends the pool


def process_pool(specs: Sequence[RunSpec], workers: int) -> Iterator[RunRow]:
    """Runs on ``workers`` fresh processes (spawned: no state forked from this one)."""
    ctx = multiprocessing.get_context("spawn")
    pool = ctx.Pool(workers, initializer=_ignore_sigint)
    try:
        yield from pool.imap_unordered(execute, specs, chunksize=1)
        pool.close()
    finally:
        pool.terminate()  # on Ctrl-C, an error or an early stop: the runs in flight are lost
        pool.join()


def require_ray():
    """The ``ray`` module, or :class:`MissingExtraError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise MissingExtraError(
            f"--ray needs Ray, which is not installed: {INSTALL_HINT}"
        ) from None
    return ray


#: How long :func:`probe_address` waits for a cluster's port to answer [s].
PROBE_TIMEOUT_S = 5.0


def probe_address(address: str, timeout: float = PROBE_TIMEOUT_S) -> None:
    """Check that something listens at a ``HOST:PORT`` or ``ray://HOST:PORT`` address.

    ``ray.init(address=...)`` waits for an absent cluster without end (Ray 2.61), so a wrong
    address is refused here first. Other forms (``auto``) are left to Ray.

    Raises:
        InvalidInputError: nothing accepts a TCP connection there within ``timeout`` [s].
    """
    hostport = address.split("://", 1)[1] if "://" in address else address
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise InvalidInputError(
            "ray_address",
            address,
            f"no Ray cluster answers there ({reason}); start one (ray start --head) or use "
            "--ray local",
        ) from None


def ray_cluster(
    specs: Sequence[RunSpec], address: str, workers: int | None = None
) -> Iterator[RunRow]:
    """Runs as Ray tasks, one CPU each.

    Connects (or starts the local instance) at once, so a failed connection raises here, before
    any row; the rows come from the returned iterator, which ends the connection it made when
    it is exhausted or closed.

    Args:
        address: A cluster's address for ``ray.init(address=...)`` (``"auto"`` finds a running
            one), or ``"local"`` for a Ray instance on this machine with ``workers`` CPUs. If Ray
            is already initialised in this process, that session is used as it is.

    Raises:
        ConnectionError: from Ray, e.g. ``"auto"`` with no cluster running.
    """
    ray = require_ray()
    started = False
    if not ray.is_initialized():
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            _connect(ray, address)
        started = True
    return _ray_rows(ray, specs, started)


#: Connection attempts to a Ray Client (``ray://``) address, and the pause between them [s].
CLIENT_ATTEMPTS = 3
CLIENT_RETRY_S = 1.0


def _connect(ray, address: str) -> None:
    """``ray.init(address=address)``; a ``ray://`` address is tried up to
    :data:`CLIENT_ATTEMPTS` times when its server fails to start the client's session.

    Ray's client server at times fails to start a client's own server process (its log says
    "SpecificServer startup failed", the process exiting at once with an empty log), mostly
    while the cluster runs other clients' tasks, and the client gets
    ``ConnectionAbortedError("Initialization failure from server ...")``. Each connection makes
    the server fork a new process, so the same address is tried again after a pause. Other
    errors, and the last attempt's, are raised as they are.
    """
    for attempt in range(1, CLIENT_ATTEMPTS + 1):
        try:
            ray.init(address=address, log_to_driver=False)
            return
        except ConnectionAbortedError as exc:
            retry = address.startswith("ray://") and "Initialization failure" in str(exc)
            if not retry or attempt == CLIENT_ATTEMPTS:
                raise
            if ray.is_initialized():
                ray.shutdown()
            time.sleep(CLIENT_RETRY_S)


def _ray_rows(ray, specs: Sequence[RunSpec], started: bool) -> Iterator[RunRow]:
    """The rows of ``specs`` as their Ray tasks finish; shuts Ray down at the end if ``started``.

    Raises:
        SceneChangedError: a task's scene file is not the one its run id was made from (any
            vofabrik error of a task is raised as itself, not as Ray's wrapper).
    """
    pending: list = []
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(execute)
        pending = [task.remote(spec) for spec in specs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayTaskError as exc:
                    if isinstance(exc.cause, VofabrikError):  # e.g. SceneChangedError
                        raise exc.cause from None  # its own message, not the task's traceback
                    raise
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
