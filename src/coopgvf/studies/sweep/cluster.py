"""The Dask client of a sweep: a local cluster, or a running scheduler's, checked and closed."""

from __future__ import annotations

import contextlib
import os
from contextlib import contextmanager

from coopgvf.studies.sweep.errors import SweepError


def _worker_version() -> str:
    import coopgvf

    return coopgvf.__version__


def _kernel_threads_per_worker(n_workers: int) -> str:
    """``COOPGVF_THREADS`` for each of ``n_workers`` local workers (the compiled kernel's).

    The caller's ``COOPGVF_THREADS`` when set (checked by the kernel), else the cores this
    process may use divided between the workers (at least 1), so that a sweep of swarms does
    not run more threads than cores.
    """
    env = os.environ.get("COOPGVF_THREADS", "").strip()
    if env:
        return env
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return str(max(1, cores // max(1, n_workers)))


def check_scheduler_address(address: str) -> str:
    """Refuse at once a scheduler address Dask cannot connect to (one line, no timeout).

    The address is ``[scheme://]host:port`` (scheme ``tcp`` by default, as Dask reads it);
    the port must be given and lie in 1..65535.

    Examples
    --------
    >>> check_scheduler_address("tcp://127.0.0.1:8786")
    'tcp://127.0.0.1:8786'
    >>> check_scheduler_address("tcp://127.0.0.1:99999")
    Traceback (most recent call last):
    ...
    coopgvf.studies.sweep.errors.SweepError: --scheduler 'tcp://127.0.0.1:99999': port 99999 \
is not \
in 1..65535
    """
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    text = str(address)
    hint = "expected an address such as tcp://127.0.0.1:8786"
    try:
        scheme, location = parse_address(text)
        if scheme not in ("tcp", "tls", "ws", "wss"):
            return text
        host, port = parse_host_port(location)
    except ValueError as err:
        raise SweepError(f"--scheduler {text!r}: {err}; {hint}") from None
    if not host or any(ch.isspace() for ch in str(host)):
        raise SweepError(f"--scheduler {text!r}: {host!r} is not a host name; {hint}")
    if not 1 <= int(port) <= 65535:
        raise SweepError(f"--scheduler {text!r}: port {port} is not in 1..65535")
    return text


@contextmanager
def dask_client(workers: int | None, scheduler: str | None):
    """A connected :class:`distributed.Client`, closed (with its local cluster) on exit."""
    import logging

    import distributed

    from coopgvf.base.signals import count, deferred

    signals_before = count()

    class _QuietOnceStopped(logging.Filter):
        """Drop distributed's log lines once Ctrl-C or SIGTERM asked the sweep to stop (the
        workers get the signal too, and the scheduler reports each one gone)."""

        def filter(self, record: logging.LogRecord) -> bool:
            return count() == signals_before

    quiet = _QuietOnceStopped()
    handlers = [*logging.getLogger("distributed").handlers, *logging.getLogger().handlers,
                *([logging.lastResort] if logging.lastResort is not None else [])]
    for handler in handlers:
        handler.addFilter(quiet)
    # a Ctrl-C or SIGTERM while the cluster starts acts once it has started (cut short, a
    # half-started cluster swallows the signal or is reported at exit)
    starting = contextlib.ExitStack()
    starting.enter_context(deferred())
    cluster = client = None
    try:
        if scheduler:
            check_scheduler_address(scheduler)
            try:
                client = distributed.Client(scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as err:
                raise SweepError(f"cannot connect to the Dask scheduler at {scheduler!r}: "
                                 f"{err}") from err
            try:
                client.wait_for_workers(1, timeout=60)
            except TimeoutError as err:
                raise SweepError(f"the Dask scheduler at {scheduler!r} has no workers "
                                 "(waited 60 s)") from err
        else:
            n_workers = workers or 2
            cluster = distributed.LocalCluster(
                n_workers=n_workers,
                threads_per_worker=1,
                # the compiled kernel's threads: the machine's cores shared between workers
                env={"COOPGVF_THREADS": _kernel_threads_per_worker(n_workers)},
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                # no dashboard; its HTTP routes on a free loopback port (not 8787, which a
                # second cluster on the machine would find taken)
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                silence_logs=logging.ERROR,
            )
            client = distributed.Client(cluster)
        try:
            versions = client.run(_worker_version)
        except Exception as err:
            raise SweepError(f"the Dask workers cannot import coopgvf: {err}") from err
        from coopgvf import __version__

        other = sorted({v for v in versions.values() if v != __version__})
        if other:
            import warnings

            warnings.warn(f"the Dask workers run coopgvf {', '.join(other)}, this is "
                          f"{__version__}", UserWarning, stacklevel=3)
        starting.close()
        yield client
    finally:
        # shutting down (above all after Ctrl-C, which the workers receive too) makes
        # distributed log cancelled tasks and killed processes: expected here, not news
        log = logging.getLogger("distributed")
        level = log.level
        log.setLevel(logging.CRITICAL)
        try:
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
        finally:
            log.setLevel(level)
            for handler in handlers:
                handler.removeFilter(quiet)
            starting.close()  # if the start failed: the signal handlers back
