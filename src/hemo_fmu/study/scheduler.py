"""A running Dask cluster for ``hemo-fmu study --scheduler``: which addresses are accepted,
how to secure the connection, and a bounded first contact.

The cluster runs code for us and we unpickle what its workers return, so whoever can talk
to the scheduler can run code in this process: the cluster must be trusted.  Therefore

* ``tls://host:port`` with certificates (``Security``: a CA file that signs the
  scheduler's certificate, and this client's certificate and key) is the way to reach a
  cluster on a network;
* plain ``tcp://`` is accepted only on the loopback interface (the cluster is on this
  machine), or anywhere with ``insecure=True`` (``--insecure``: a network the user
  trusts as a whole);
* the first contact (connect, then the scheduler's identity) ends within Dask's connect
  timeout (``distributed.comm.timeouts.connect``, 30 s by default; e.g.
  DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=5s): a server that is no Dask scheduler (it
  accepts the connection and never answers) is an error line, not a hang.
"""
from __future__ import annotations

import asyncio
import ipaddress
from urllib.parse import urlsplit

from ..errors import HemoError
from ..filetypes import check_input_file

SCHEMES = ("tcp", "tls")


class SchedulerError(HemoError):
    """An address, certificate or server that is not a usable Dask scheduler: bad input, found
    before any sample runs (exit code 2)."""
    bad_input = True

    def __init__(self, address, problem, fix):
        super().__init__(f"--scheduler {address}: {problem}. Fix: {fix}")


def _host_port(address):
    """(scheme, host, port) of ``scheme://host:port`` (Dask's default scheme is tcp)."""
    text = address if "://" in address else f"tcp://{address}"
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError as exc:
        raise SchedulerError(address, f"is not an address ({exc})", "write tls://host:port") from None
    if parts.scheme not in SCHEMES:
        raise SchedulerError(address, f"the scheme {parts.scheme!r} is not supported",
                             "write tls://host:port (or tcp://127.0.0.1:port on this machine)")
    if not parts.hostname or port is None or parts.path not in ("", "/") or parts.query:
        raise SchedulerError(address, "is not of the form scheme://host:port", "write tls://host:port")
    return parts.scheme, parts.hostname, port


def is_loopback(host) -> bool:
    """127.0.0.0/8, ::1 or "localhost" (no name is resolved: a name could point anywhere)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def connect_timeout() -> float:
    """Dask's connect timeout [s]: for the connection and the scheduler's answer together."""
    import dask
    from dask.utils import parse_timedelta
    return float(parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), default="s"))


def security_for(address, tls_ca_file=None, tls_cert=None, tls_key=None, insecure=False):
    """The ``distributed.Security`` of a checked address (None for plain tcp), or a
    SchedulerError: a bad address, certificates for a tcp:// address, a tls:// address
    without them, a tcp:// address off this machine without ``insecure``."""
    scheme, host, _ = _host_port(address)
    files = {"--tls-ca-file": tls_ca_file, "--tls-cert": tls_cert, "--tls-key": tls_key}
    if scheme == "tcp":
        given = [k for k, v in files.items() if v]
        if given:
            raise SchedulerError(address, f"{given[0]} is given but tcp:// is not encrypted",
                                 "write the address as tls://host:port")
        if not is_loopback(host) and not insecure:
            raise SchedulerError(address, "plain tcp:// to another machine: anyone who can reach "
                                 "that scheduler can run code in this process", "use tls://host:port "
                                 "with --tls-ca-file, --tls-cert and --tls-key, or give --insecure "
                                 "if every machine on that network is trusted")
        return None
    for option, path in files.items():
        if path:
            check_input_file(path, f"a PEM file for {option}", source=f"--scheduler {address}",
                             field=option)
    from distributed.security import Security
    # unset files fall back to Dask's configuration (distributed.comm.tls.*)
    security = Security(tls_ca_file=tls_ca_file or None, tls_client_cert=tls_cert or None,
                        tls_client_key=tls_key or None, require_encryption=True)
    if not security.tls_ca_file or not security.tls_client_cert:
        missing = "--tls-ca-file" if not security.tls_ca_file else "--tls-cert"
        raise SchedulerError(address, f"tls:// needs {missing}", "give --tls-ca-file (the CA that "
                             "signed the scheduler's certificate), --tls-cert and --tls-key (this "
                             "client's), or set them in Dask's configuration (distributed.comm.tls)")
    return security


async def _identity(address, security, timeout):
    from distributed.comm import connect
    args = security.get_connection_args("client") if security is not None else {}
    comm = await connect(address, timeout=timeout, **args)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def probe_scheduler(address, security=None, timeout=None):
    """Ask the scheduler at ``address`` who it is, within ``timeout`` seconds in all: a
    SchedulerError when nothing listens, the TLS handshake fails, or the server does not
    answer as a Dask scheduler (distributed's own connect would wait on such a server)."""
    timeout = connect_timeout() if timeout is None else timeout
    try:
        info = asyncio.run(asyncio.wait_for(_identity(address, security, timeout), timeout))
    except (asyncio.TimeoutError, TimeoutError):
        raise SchedulerError(address, f"no answer from a Dask scheduler within {timeout:g} s (is it "
                             "a Dask scheduler? a TLS one needs tls://)", "check the address and "
                             "that `dask scheduler` runs there") from None
    except Exception as exc:  # OSError, SSL errors, a server speaking another protocol
        raise SchedulerError(address, f"cannot reach a Dask scheduler there ({type(exc).__name__}: "
                             f"{exc})", "check the address and that `dask scheduler` runs there, "
                             "or omit --scheduler to start a local cluster") from None
    if not isinstance(info, dict) or info.get("type") != "Scheduler":
        kind = info.get("type") if isinstance(info, dict) else type(info).__name__
        raise SchedulerError(address, f"the server there is no Dask scheduler (it says {kind!r})",
                             "give the scheduler's address, not a worker's")
    return info
