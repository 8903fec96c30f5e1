"""Helpers of the study tests (imported by name: pytest puts this folder on sys.path)."""

from __future__ import annotations

from cli_helpers import call, one_line_error  # noqa: F401  (the study tests import them here)

#: Short runs: a 1 kHz loop over 2 s.
SHORT = ["simulation.preset=hardware-1k", "simulation.t_final=2"]


def scheduler_args(client, folder) -> list:
    """``--scheduler ADDRESS --tls-config FILE`` for the session's local cluster, which
    speaks TLS with credentials made for it (`smcarm.study.cluster.local_cluster`): its
    certificate and key written to ``folder`` as a TLS file names them."""
    from pathlib import Path

    sec = client.security
    folder = Path(folder) / "tls"
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in (("ca.pem", sec.tls_ca_file), ("cert.pem", sec.tls_client_cert),
                       ("key.pem", sec.tls_client_key)):
        (folder / name).write_text(text)
    (folder / "tls.toml").write_text('ca_file = "ca.pem"\ncert = "cert.pem"\nkey = "key.pem"\n')
    return ["--scheduler", client.scheduler.address, "--tls-config", folder / "tls.toml"]

