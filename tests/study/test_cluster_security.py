"""The local cluster admits only this run: TLS with credentials generated for it.

Listening on the loopback keeps other machines out but not other processes of this
machine; without credentials any of them (another user's) could connect to the
scheduler and run code in the workers and in smcarm's own process."""

from __future__ import annotations

import pytest


def _refused(address, **kw) -> bool:
    from distributed import Client
    try:
        with Client(address, timeout="5s", **kw) as intruder:
            intruder.submit(sum, [1, 2]).result(timeout=5)
    except Exception:  # noqa: BLE001  (any failure to connect or to run is a refusal)
        return True
    return False


def test_the_local_cluster_speaks_tls_and_works(client):
    address = client.scheduler.address
    assert address.startswith("tls://127.0.0.1:")
    assert client.submit(sum, [1, 2]).result() == 3
    assert all(w.startswith("tls://127.0.0.1:") for w in client.scheduler_info()["workers"])


@pytest.mark.parametrize("how", ["plain tcp", "tls without a certificate",
                                 "tls with another run's credentials"])
def test_an_unauthenticated_client_is_refused(client, how):
    from distributed.security import Security

    address = client.scheduler.address
    if how == "plain tcp":
        assert _refused(address.replace("tls://", "tcp://"))
    elif how == "tls without a certificate":
        assert _refused(address)
    else:
        assert _refused(address, security=Security.temporary())
