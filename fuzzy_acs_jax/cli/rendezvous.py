"""The processes of a multi-process study meet before ``jax.distributed.initialize``.

XLA's coordination service ends a process whose coordinator or peers never come by aborting it
(SIGABRT and a C++ stack trace), not with an error Python can catch. So the processes first meet
over a plain TCP socket on the coordinator's own HOST:PORT: process 0 listens there, every other
process connects and says hello with its id, and once all have come process 0 answers each "go",
closes the socket and starts the coordination service on the same port (the others' clients retry
until it is up). Either side that waits past ``--coordinator-timeout`` ends with one line.
"""
from __future__ import annotations

import socket
import time

from .parser import _UsageError

__all__ = ["gather_peers", "meet_coordinator", "split_address"]

_HELLO = b"fuzzy-acs hello "
_GO = b"go\n"


def split_address(address: str) -> tuple[str, int]:
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise _UsageError(f"--coordinator must be HOST:PORT, got {address!r}")
    return host, int(port)


def _read_line(conn: socket.socket, deadline: float) -> bytes:
    data = b""
    while not data.endswith(b"\n"):
        conn.settimeout(max(deadline - time.monotonic(), 0.01))
        chunk = conn.recv(64)
        if not chunk:
            break
        data += chunk
    return data


def gather_peers(address: str, num_processes: int, timeout_s: float) -> None:
    """Process 0: waits until processes 1 .. num_processes - 1 have said hello on HOST:PORT, then
    answers them "go" and frees the port. A _UsageError names the processes that did not come."""
    _, port = split_address(address)
    waiting = set(range(1, num_processes))
    deadline = time.monotonic() + timeout_s
    conns = []
    try:
        srv = socket.create_server(("", port), reuse_port=hasattr(socket, "SO_REUSEPORT"))
    except OSError as err:
        raise _UsageError(f"--coordinator {address}: cannot listen on port {port} ({err.strerror or err})") from None
    with srv:
        while waiting:
            srv.settimeout(max(deadline - time.monotonic(), 0.01))
            try:
                conn, _ = srv.accept()
                line = _read_line(conn, min(deadline, time.monotonic() + 5.0))
            except OSError:  # socket.timeout included
                if time.monotonic() >= deadline:
                    break
                continue
            if line.startswith(_HELLO) and line[len(_HELLO):].strip().isdigit():
                waiting.discard(int(line[len(_HELLO):]))
                conns.append(conn)
            else:
                conn.close()
        for conn in conns:
            with conn:
                if not waiting:
                    try:
                        conn.sendall(_GO)
                    except OSError:
                        pass
    if waiting:
        missing = ", ".join(str(i) for i in sorted(waiting))
        raise _UsageError(f"process(es) {missing} of {num_processes} did not come to {address} within {timeout_s:g} s; "
                          "start every process with the same --coordinator and --num-processes, or raise "
                          "--coordinator-timeout")


def meet_coordinator(address: str, process_id: int, timeout_s: float) -> None:
    """A process other than 0: says hello to process 0 on HOST:PORT (retrying until it listens)
    and waits for its "go". A _UsageError when no process 0 answers within ``timeout_s``."""
    host, port = split_address(address)
    deadline = time.monotonic() + timeout_s
    last = "nothing listens there"
    while time.monotonic() < deadline:
        try:
            with socket.create_connection((host, port), timeout=1.0) as conn:
                conn.sendall(_HELLO + f"{process_id}\n".encode())
                if _read_line(conn, deadline) == _GO:
                    return
                last = "process 0 closed the connection (it gave up waiting for another process)"
        except OSError as err:
            last = err.strerror or str(err)
        time.sleep(0.2)
    raise _UsageError(f"no coordinator answered at {address} within {timeout_s:g} s ({last}); start process 0, "
                      "check HOST:PORT, or raise --coordinator-timeout")
