"""Which webhook targets the server may call (server-side request forgery defence).

A subscription makes this server send POSTs wherever an admin points it, so the target is
checked twice: at registration (the URL and the addresses its host resolves to) and at every
delivery, on the address actually connected to (:class:`GuardedBackend`), so a name that
resolved to a public address at registration and to 127.0.0.1 later (DNS rebinding) is refused.

Always refused: user-info in the URL, cloud metadata names and addresses, unspecified (0.0.0.0,
::) and multicast addresses, legacy numeric host forms (``2130706433``, ``0x7f.1``). Refused
unless inside ``SHIMCAST_WEBHOOK_ALLOWED_NETWORKS``: loopback, link-local, private (RFC 1918,
ULA) and every other non-public range. A plant's receiver usually sits on a private network:
allow its network there (e.g. ``10.20.0.0/16``).
"""

import ipaddress
import socket
from collections.abc import Sequence
from urllib.parse import urlsplit

import httpcore
import httpx
from httpcore._backends.sync import SyncBackend

Address = ipaddress.IPv4Address | ipaddress.IPv6Address
Network = ipaddress.IPv4Network | ipaddress.IPv6Network

METADATA_HOSTS = frozenset(
    {
        "metadata",
        "metadata.google.internal",
        "metadata.goog",
        "metadata.azure.com",
        "instance-data",
        "instance-data.ec2.internal",
    }
)
METADATA_ADDRESSES = frozenset(
    ipaddress.ip_address(a)
    for a in (
        "169.254.169.254",  # AWS, GCP, Azure, OpenStack
        "169.254.170.2",  # AWS ECS task metadata
        "fd00:ec2::254",  # AWS over IPv6
        "100.100.100.200",  # Alibaba Cloud
        "192.0.0.192",  # Oracle Cloud
    )
)
REFUSED = "target address refused"
"""Start of the error a refused delivery records (no address or port is echoed)."""


class TargetRefused(ValueError):
    pass


def address_problem(address: Address, allowed: Sequence[Network]) -> str | None:
    """Why the server must not connect to ``address``, or None."""
    if isinstance(address, ipaddress.IPv6Address) and address.ipv4_mapped is not None:
        address = address.ipv4_mapped
    if address in METADATA_ADDRESSES:
        return "a cloud metadata address"
    if address.is_unspecified:
        return "an unspecified address"
    if address.is_multicast:
        return "a multicast address"
    if any(address.version == net.version and address in net for net in allowed):
        return None
    if address.is_loopback:
        return "a loopback address"
    if address.is_link_local:
        return "a link-local address"
    if address.is_private:
        return "a private address outside SHIMCAST_WEBHOOK_ALLOWED_NETWORKS"
    if not address.is_global:
        return "an address outside the public internet"
    return None


def _legacy_numeric(host: str) -> bool:
    """True for IPv4 written as one number, hex or octal parts, or fewer than four parts."""
    try:
        ipaddress.ip_address(host)
        return False
    except ValueError:
        pass
    try:
        socket.inet_aton(host)
        return True
    except OSError:
        return False


def url_problem(url: str, allowed: Sequence[Network]) -> str | None:
    """Static checks of a target URL (no DNS): scheme, user-info, host form, metadata names."""
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https"):
        return "must be an http or https URL"
    if "@" in parts.netloc:
        return "must not carry user-info (user:password@)"
    host = (parts.hostname or "").rstrip(".").lower()
    if not host:
        return "must name a host"
    if host in METADATA_HOSTS:
        return "is a cloud metadata host"
    if _legacy_numeric(host):
        return "writes its address in a numeric form other than dotted quads"
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        return None
    problem = address_problem(address, allowed)
    return f"points at {problem}" if problem else None


def resolve(host: str, port: int) -> list[Address]:
    infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    return [ipaddress.ip_address(info[4][0].split("%", 1)[0]) for info in infos]


def check_target(url: str, allowed: Sequence[Network]) -> None:
    """Registration: the URL and every address its host resolves to now (a name that does not
    resolve yet is left to the check at delivery). Raises TargetRefused."""
    problem = url_problem(url, allowed)
    if problem:
        raise TargetRefused(problem)
    parts = urlsplit(url)
    port = parts.port or (443 if parts.scheme == "https" else 80)
    try:
        addresses = resolve(parts.hostname, port)
    except OSError:
        return  # not resolvable (yet): every delivery resolves and checks it before connecting
    for address in addresses:
        problem = address_problem(address, allowed)
        if problem:
            raise TargetRefused(f"resolves to {problem}")


class GuardedBackend(SyncBackend):
    """httpcore's network backend, resolving the host itself and connecting only to an address
    the policy allows: the check and the connection use the same address."""

    def __init__(self, allowed: Sequence[Network]):
        self.allowed = tuple(allowed)

    def connect_tcp(self, host, port, timeout=None, local_address=None, socket_options=None):
        try:
            addresses = resolve(host, port)
        except OSError:
            raise httpcore.ConnectError("host does not resolve") from None
        if not addresses or any(address_problem(a, self.allowed) for a in addresses):
            raise httpcore.ConnectError(REFUSED)
        return super().connect_tcp(str(addresses[0]), port, timeout, local_address, socket_options)


def guarded_client(allowed: Sequence[Network], limits: httpx.Limits) -> httpx.Client:
    """An httpx client that follows no redirects, ignores proxy variables (a proxy would
    connect for us, unchecked) and connects through :class:`GuardedBackend`."""
    transport = httpx.HTTPTransport(limits=limits, trust_env=False)
    # httpx has no public hook for the network backend; its pool is rebuilt with ours.
    transport._pool = httpcore.ConnectionPool(
        ssl_context=httpx.create_ssl_context(trust_env=False),
        max_connections=limits.max_connections,
        max_keepalive_connections=limits.max_keepalive_connections,
        keepalive_expiry=limits.keepalive_expiry,
        network_backend=GuardedBackend(allowed),
    )
    return httpx.Client(transport=transport, follow_redirects=False, trust_env=False)


def failure_text(error: Exception) -> str:
    """What a failed delivery records: the kind of failure, never transport detail (a refused
    connection and a protocol error would otherwise tell open ports from closed ones)."""
    if isinstance(error, httpx.TimeoutException):
        return "timeout"
    if str(error).startswith(REFUSED):
        return REFUSED
    return "connection failed"
