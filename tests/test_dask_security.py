"""The local Dask cluster a campaign starts accepts only the campaign's own client.

Invariants checked: every listener (scheduler and workers) speaks TLS with the
cluster's own temporary certificate; a client without credentials, over plain
TCP, or with another cluster's valid certificate is refused before it can
submit anything; the HTTP servers Dask starts publish nothing (every route 404).
"""

from __future__ import annotations

import subprocess
import sys
import urllib.error
import urllib.request

import pytest

pytest.importorskip("distributed")
pytest.importorskip("cryptography")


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


#: one intrusion attempt, in a fresh process (its own event loop: a refused
#: connection that leaves a Dask IO loop behind cannot disturb the next attempt)
INTRUDER = """
import sys
from distributed import Client
from distributed.security import Security
address, how = sys.argv[1], sys.argv[2]
kwargs = {"security": Security.temporary()} if how == "cert" else {}
try:
    client = Client(address, timeout="3s", **kwargs)
    value = client.submit(pow, 3, 4).result(timeout=5)
except Exception as exc:
    print("REFUSED", type(exc).__name__)
    sys.exit(3)
print("ADMITTED", value)
"""

HOWS = {"no credentials": "none", "plain tcp": "tcp", "another cluster's certificate": "cert"}


def test_a_client_without_the_cluster_credentials_cannot_connect(cluster):
    """Each of the three intruders, at the scheduler and at a worker, is refused:
    its process cannot open a client, let alone run ``pow(3, 4)`` in the cluster."""
    cl, client = cluster
    procs = {}
    for target, address in zip(["scheduler", "worker"], _targets(cl, client), strict=True):
        for how, code in HOWS.items():
            addr = address.replace("tls://", "tcp://") if code == "tcp" else address
            procs[(target, how)] = subprocess.Popen(
                [sys.executable, "-c", INTRUDER, addr, code], stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL, text=True)
    for (target, how), proc in procs.items():
        try:
            out, _ = proc.communicate(timeout=90)
        except subprocess.TimeoutExpired:  # pragma: no cover - a hang is a failure too
            proc.kill()
            pytest.fail(f"{how} at the {target}: the attempt did not finish")
        assert proc.returncode == 3 and out.startswith("REFUSED"), (target, how, out)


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
