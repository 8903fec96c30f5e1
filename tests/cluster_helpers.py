"""External Dask clusters for the tests of every folder (pytest puts ``tests/`` on
sys.path, beside ``conftest.py``)."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def external_cluster(home):
    """A ``dask scheduler`` and one ``dask worker`` started as separate processes with
    ``home`` as their working directory (plain tcp on the loopback, as a user starts
    them); yields the scheduler's address once the worker is there."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, NUMBA_NUM_THREADS="1",
               PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen(dask + ["scheduler", "--host", "127.0.0.1", "--port", str(port),
                                      "--no-dashboard"], env=env, cwd=home,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen(
            dask + ["worker", address, "--nthreads", "1", "--nworkers", "1", "--host",
                    "127.0.0.1", "--no-dashboard"], env=env, cwd=home,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        end = time.monotonic() + 60
        while socket.socket().connect_ex(("127.0.0.1", port)) != 0:
            assert time.monotonic() < end, "the scheduler did not start"
            time.sleep(0.1)
        from distributed import Client
        with Client(address, timeout="30s") as probe:  # the worker is there before use
            probe.wait_for_workers(1, timeout=120)
        yield address
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
