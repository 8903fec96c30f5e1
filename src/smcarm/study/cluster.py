"""Where a study runs: a local Dask cluster on the loopback interface, or an existing one.

* No address: a `distributed.LocalCluster` of W worker processes (default: the
  machine's cores), one thread each, its scheduler, nannies and workers listening on
  127.0.0.1 only, speaking TLS with credentials generated for the run (so no other
  process can connect), and no dashboard (the scheduler's health-check HTTP server on a
  free loopback port). Each worker's compiled kernels run single-threaded
  (``NUMBA_NUM_THREADS=1``): the parallelism is the workers'.
* ``tcp://HOST:PORT``: an existing scheduler, allowed on a loopback address only, and
  there only when asked for (``--plain-tcp``): plain TCP is neither encrypted nor
  authenticated, so any process of the machine could use that scheduler.
* ``tls://HOST:PORT``: an existing scheduler over TLS, with Dask's `Security` built from
  a TLS file (``--tls-config``: TOML with ``ca_file``, ``cert``, ``key``, paths relative
  to the file) or, without one, from Dask's configuration (``distributed.comm.tls``).

Workers of an external cluster must import this smcarm (same version on their
``PYTHONPATH``); start them with ``--nthreads 1`` and one worker per core, or with
several threads and ``NUMBA_NUM_THREADS`` set: one process runs one compiled batch at
a time.
"""

from __future__ import annotations

import contextlib
import ipaddress
import logging
import os
import re
import tomllib
from pathlib import Path

from smcarm.scenario.schema import ScenarioError

_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9.\-]+):(\d{1,5})$")


class ClusterError(ScenarioError):
    """A cluster address or TLS file that cannot be used; one line for the user."""


def check_address(address: str, tls_config=None, plain_tcp: bool = False) -> None:
    """Refuse a malformed address, plain TCP off the loopback (and on it unless
    ``plain_tcp``: nothing authenticates its clients), or a bad TLS file (before
    anything runs)."""
    m = _ADDRESS.match(address)
    if not m:
        raise ClusterError(f"--scheduler must be tcp://HOST:PORT or tls://HOST:PORT, got "
                           f"{address!r}")
    scheme, host = m.group(1), m.group(2).strip("[]")
    if not 1 <= int(m.group(3)) <= 65535:
        raise ClusterError(f"--scheduler {address}: a port is 1-65535, got {int(m.group(3))}")
    if scheme == "tcp" and not _loopback(host):
        raise ClusterError(f"--scheduler {address}: plain tcp:// is unencrypted and "
                           f"unauthenticated, allowed on 127.0.0.1/::1/localhost only; use "
                           f"tls://{m.group(2)}:{m.group(3)} with --tls-config FILE")
    if scheme == "tcp" and not plain_tcp:
        raise ClusterError(f"--scheduler {address}: plain tcp:// authenticates nobody (any "
                           f"process on this machine can connect and run code in the workers); "
                           f"pass --plain-tcp to accept that, or use tls:// with --tls-config")
    if tls_config is not None:
        if scheme != "tls":
            raise ClusterError("--tls-config needs a tls:// scheduler address")
        security(tls_config)


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def security(tls_config=None):
    """Dask `Security` from a TLS file, or from Dask's configuration when None."""
    from distributed.security import Security

    if tls_config is None:
        sec = Security()
        if not sec.tls_ca_file:
            raise ClusterError("a tls:// scheduler needs certificates: pass --tls-config FILE "
                               "(ca_file, cert, key) or set distributed.comm.tls in Dask's "
                               "configuration")
        return sec
    path = Path(tls_config)
    try:
        raw = path.read_bytes()
        data = tomllib.loads(raw.decode("utf-8"))
    except OSError as exc:
        raise ClusterError(f"--tls-config {path}: cannot read it ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ClusterError(f"--tls-config {path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} "
                           f"at offset {exc.start}); save it as UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise ClusterError(f"--tls-config {path}: invalid TOML: {exc}") from None
    keys = {"ca_file", "cert", "key"}
    if set(data) != keys:
        raise ClusterError(f"--tls-config {path}: needs exactly the keys ca_file, cert, key "
                           f"(paths), got {', '.join(sorted(data)) or 'none'}")
    files = {}
    for key in sorted(keys):
        value = data[key]
        if not isinstance(value, str):
            raise ClusterError(f"--tls-config {path}: {key} must be a path, got {value!r}")
        file = (path.parent / value).resolve()
        if not file.is_file():
            raise ClusterError(f"--tls-config {path}: {key} file {file} does not exist")
        try:
            pem = file.read_bytes()[:1 << 20]
        except OSError as exc:
            raise ClusterError(f"--tls-config {path}: {key} file {file}: cannot read it "
                               f"({exc.strerror})") from None
        if b"-----BEGIN " not in pem:
            raise ClusterError(f"--tls-config {path}: {key} file {file} is not PEM text "
                               f"(no -----BEGIN line)")
        files[key] = str(file)
    return Security(tls_ca_file=files["ca_file"], tls_client_cert=files["cert"],
                    tls_client_key=files["key"], require_encryption=True)


def worker_env() -> dict[str, str]:
    """Environment of local workers: this smcarm importable, its kernel cache, one
    kernel thread per worker."""
    import smcarm

    src = str(Path(smcarm.__file__).resolve().parent.parent)
    path = os.environ.get("PYTHONPATH", "")
    env = {"PYTHONPATH": src + (os.pathsep + path if path else ""), "NUMBA_NUM_THREADS": "1"}
    if os.environ.get("SMCARM_CACHE_DIR"):
        env["SMCARM_CACHE_DIR"] = os.environ["SMCARM_CACHE_DIR"]
    return env


def local_cluster(workers: int | None = None):
    """A `LocalCluster` of ``workers`` processes on 127.0.0.1, no dashboard, speaking TLS
    with credentials made for this cluster alone (`distributed.security.Security.temporary`:
    a key and self-signed certificate held in this process and handed to its workers).
    Listening on the loopback keeps other machines out; the credentials keep out other
    processes of this machine (any other user's), which could otherwise connect to the
    scheduler and run code in the workers and in this process."""
    from distributed import LocalCluster
    from distributed.security import Security

    n = workers or os.cpu_count() or 1
    # the scheduler's HTTP server (health checks) on a free loopback port, no dashboard
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                        protocol="tls", security=Security.temporary(),
                        dashboard_address="127.0.0.1:0",
                        worker_dashboard_address=None, scheduler_kwargs={"dashboard": False},
                        silence_logs=logging.CRITICAL, env=worker_env())


@contextlib.contextmanager
def connect(workers: int | None = None, scheduler=None, tls_config=None):
    """Yield a `distributed.Client`: to ``scheduler`` (a Client, used as is; or an
    address) or to a new local cluster of ``workers`` processes, closed afterwards."""
    from distributed import Client

    if scheduler is not None and not isinstance(scheduler, str):
        yield scheduler  # the caller's client: theirs to close
        return
    if scheduler is not None:
        check_address(scheduler, tls_config, plain_tcp=True)  # the caller checked the flag
        sec = security(tls_config) if scheduler.startswith("tls://") else None
        try:
            client = Client(scheduler, security=sec, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        with client:
            ship_plugins(client)
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


def ship_plugins(client) -> None:
    """Send the plugin files loaded here (`smcarm.plugins.loaded`) to the workers of an
    external cluster, which may not share this file system: Dask's ``upload_file``
    makes each an importable module there, which a worker loads when the file's path
    does not exist on it (`smcarm.plugins.load_all`)."""
    from smcarm.plugins import loaded

    for spec in loaded():
        if spec.endswith(".py") and Path(spec).is_file():
            client.upload_file(spec)
