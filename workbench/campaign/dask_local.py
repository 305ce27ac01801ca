"""A private local Dask cluster: TLS with temporary credentials, no HTTP routes.

A Dask scheduler runs whatever a connected client submits, so a cluster the
workbench starts for a campaign must accept only the campaign's own client:

- every connection (client, scheduler, workers) is TLS with mutual
  authentication, using a certificate made for this cluster alone
  (:meth:`distributed.security.Security.temporary`, which needs the
  ``cryptography`` package); a client without it cannot connect;
- the scheduler and workers listen on the loopback interface only;
- the scheduler's and workers' HTTP servers get no routes (no dashboard, no
  JSON, health or Prometheus pages that would publish the scheduler address);
- each worker process exits when the process that started the cluster dies
  (:class:`WatchParent`), so a killed campaign leaves no orphan workers.
"""

from __future__ import annotations

import logging
import os
from typing import Any

from plants.errors import InputError

try:
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover - the dask extra is not installed
    _WorkerPlugin = object  # type: ignore[assignment,misc]

__all__ = ["NO_HTTP_ROUTES", "WatchParent", "local_cluster"]

#: Dask configuration that leaves the scheduler's and workers' HTTP servers empty.
NO_HTTP_ROUTES = {"distributed.scheduler.http.routes": [],
                  "distributed.worker.http.routes": []}


class WatchParent(_WorkerPlugin):  # type: ignore[misc,valid-type]
    """Dask worker plugin: the worker process exits when process ``pid`` dies.

    Parameters
    ----------
    pid : int
        The campaign's process.
    """

    name = "workbench-watch-parent"

    def __init__(self, pid: int) -> None:
        self.pid = int(pid)

    def setup(self, worker: Any) -> None:
        """Start the watch in the worker process."""
        from workbench.campaign.guard import watch_parent

        watch_parent(self.pid)

    def teardown(self, worker: Any) -> None:
        """Nothing to undo (the watch is a daemon thread)."""


def local_cluster(workers: int) -> tuple[Any, Any]:
    """Start a private ``LocalCluster`` and a client of it.

    Parameters
    ----------
    workers : int
        Worker processes (one thread each).

    Returns
    -------
    cluster, client : distributed.LocalCluster, distributed.Client
        Close both when done.

    Raises
    ------
    InputError
        ``dask.distributed`` or ``cryptography`` (for the TLS credentials) is missing.
    """
    try:
        import dask
        from distributed import Client, LocalCluster
        from distributed.security import Security
    except ImportError as exc:  # pragma: no cover - the extra is not installed
        raise InputError(
            "executor = 'dask' needs dask.distributed: pip install 'ship-workbench[dask]'"
        ) from exc
    try:
        security = Security.temporary()
    except ImportError as exc:  # pragma: no cover - the extra is not installed
        raise InputError(
            "executor = 'dask' starts a TLS-secured local cluster, which needs the "
            "'cryptography' package: pip install 'ship-workbench[dask]'") from exc
    with dask.config.set(NO_HTTP_ROUTES):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR,
                               host="127.0.0.1", protocol="tls://", security=security,
                               # the HTTP server Dask always starts: loopback, any free
                               # port, and (NO_HTTP_ROUTES) nothing to serve
                               scheduler_kwargs={"dashboard": False,
                                                 "dashboard_address": "127.0.0.1:0"})
        try:
            client = Client(cluster, security=security)
            client.register_plugin(WatchParent(os.getpid()))
        except BaseException:
            cluster.close()
            raise
    return cluster, client
