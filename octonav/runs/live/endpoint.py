"""`udp://HOST:PORT` addresses and the UDP sockets bound or connected to them."""

from __future__ import annotations

import contextlib
import errno
import socket
from collections.abc import Iterator
from dataclasses import dataclass
from urllib.parse import urlsplit

from octonav.runs.live.errors import EndpointError, PortInUseError

VELODYNE_PORT = 2368
RECEIVE_BUFFER_BYTES = 4 * 1024 * 1024


@dataclass(frozen=True)
class Endpoint:
    """A UDP host and port."""

    host: str
    port: int

    @property
    def url(self) -> str:
        """The address as `udp://HOST:PORT`."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"udp://{host}:{self.port}"

    @property
    def family(self) -> socket.AddressFamily:
        """AF_INET6 for an IPv6 literal, else AF_INET."""
        return socket.AF_INET6 if ":" in self.host else socket.AF_INET


def parse_endpoint(url: str, *, default_port: int = VELODYNE_PORT) -> Endpoint:
    """Parse `udp://HOST:PORT` (port defaults to the Velodyne data port 2368)."""
    parts = urlsplit(url if "://" in url else f"udp://{url}")
    if parts.scheme != "udp":
        raise EndpointError(f"{url!r}: expected udp://HOST:PORT, not a {parts.scheme}:// address")
    try:
        port = parts.port if parts.port is not None else default_port
    except ValueError:
        raise EndpointError(f"{url!r}: the port must be a number in 0..65535") from None
    if parts.path not in ("", "/") or parts.query or parts.fragment:
        raise EndpointError(f"{url!r}: expected udp://HOST:PORT with nothing after the port")
    return Endpoint(parts.hostname or "0.0.0.0", port)


@contextlib.contextmanager
def bound_socket(endpoint: Endpoint, *, timeout_s: float = 0.05) -> Iterator[socket.socket]:
    """A UDP socket bound to `endpoint` (no SO_REUSEADDR: a busy port is an error)."""
    sock = socket.socket(endpoint.family, socket.SOCK_DGRAM)
    try:
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        try:
            sock.bind((endpoint.host, endpoint.port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise PortInUseError(
                    f"{endpoint.url}: port {endpoint.port} is already in use (another "
                    "`octonav live` or a Velodyne driver?); stop it or choose another port"
                ) from None
            raise EndpointError(f"{endpoint.url}: cannot listen here: {exc.strerror}") from None
        sock.settimeout(timeout_s)
        yield sock
    finally:
        sock.close()


@contextlib.contextmanager
def sending_socket(endpoint: Endpoint) -> Iterator[socket.socket]:
    """A UDP socket that sends to `endpoint` (broadcast allowed)."""
    sock = socket.socket(endpoint.family, socket.SOCK_DGRAM)
    try:
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        try:
            sock.connect((endpoint.host, endpoint.port))
        except OSError as exc:
            raise EndpointError(f"{endpoint.url}: cannot send there: {exc.strerror}") from None
        yield sock
    finally:
        sock.close()


def bound_port(sock: socket.socket) -> int:
    """The port a socket is bound to (the chosen one after binding port 0)."""
    return int(sock.getsockname()[1])
