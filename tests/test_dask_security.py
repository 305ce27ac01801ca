"""The local Dask cluster a campaign starts accepts only the campaign's own client.

Invariants checked: every listener (scheduler and workers) speaks TLS with the
cluster's own temporary certificate; a client without credentials, over plain
TCP, or with another cluster's valid certificate is refused before it can
submit anything; the HTTP servers Dask starts publish nothing (every route 404).
"""

from __future__ import annotations

import urllib.error
import urllib.request

import pytest

pytest.importorskip("distributed")
pytest.importorskip("cryptography")

from distributed import Client  # noqa: E402
from distributed.security import Security  # noqa: E402

from workbench.campaign.dask_local import local_cluster  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    cl, client = local_cluster(1)
    yield cl, client
    client.close()
    cl.close()


def _http_port(server) -> int:
    return next(iter(server._sockets.values())).getsockname()[1]


def test_the_campaign_client_works_over_tls(cluster):
    cl, client = cluster
    assert cl.scheduler_address.startswith("tls://127.0.0.1:")
    workers = list(client.scheduler_info()["workers"])
    assert workers and all(w.startswith("tls://127.0.0.1:") for w in workers)
    assert client.submit(pow, 3, 4).result() == 81


def _targets(cl, client):
    workers = list(client.scheduler_info()["workers"])
    return [cl.scheduler_address, workers[0]]


@pytest.mark.parametrize("how", ["no credentials", "plain tcp", "another cluster's certificate"])
@pytest.mark.parametrize("target", ["scheduler", "worker"])
def test_a_client_without_the_cluster_credentials_cannot_connect(cluster, how, target):
    cl, client = cluster
    address = dict(zip(["scheduler", "worker"], _targets(cl, client), strict=True))[target]
    kwargs = {}
    if how == "plain tcp":
        address = address.replace("tls://", "tcp://")
    elif how == "another cluster's certificate":
        kwargs["security"] = Security.temporary()
    with pytest.raises((OSError, TypeError, TimeoutError)):
        intruder = Client(address, timeout="3s", **kwargs)
        intruder.close()  # pragma: no cover - only reached if the cluster let it in


@pytest.mark.parametrize("route", ["/health", "/info/main/workers.html", "/json/identity.json",
                                   "/metrics", "/status", "/individual-plots.json"])
def test_no_http_route_publishes_anything(cluster, route):
    cl, client = cluster
    ports = [_http_port(cl.scheduler.http_server)]
    ports += list(client.run(lambda dask_worker: _http_port(dask_worker.http_server)).values())
    for port in ports:
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f"http://127.0.0.1:{port}{route}", timeout=5)
        assert err.value.code == 404
