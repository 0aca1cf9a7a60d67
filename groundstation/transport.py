"""Byte transports for the ground station, named the way MAVProxy and QGroundControl name them.

    udpin:HOST:PORT    listen on HOST:PORT; answer the address the vehicle sends from
                       (default udpin:127.0.0.1:14550, where the autopilot sends telemetry)
    udpout:HOST:PORT   send to HOST:PORT from a free local port; the vehicle answers there
    tcp:HOST:PORT      connect to a TCP server (ArduPilot SITL's tcp:127.0.0.1:5760)

A transport moves bytes only; MAVLink parsing is the client's. Datagram
transports hand over whole datagrams (a fresh parser each, so a truncated
packet cannot corrupt the next); the TCP transport hands over stream chunks.
"""

from __future__ import annotations

import dataclasses
import re
import select
import socket

__all__ = ["Transport", "TransportError", "open_transport", "parse_connection", "DEFAULT_CONNECTION"]

DEFAULT_CONNECTION = "udpin:127.0.0.1:14550"
_FORMS = "udpin:HOST:PORT, udpout:HOST:PORT or tcp:HOST:PORT"


class TransportError(ValueError):
    """A connection string that cannot be used, or a link that cannot be opened; the text says which."""


@dataclasses.dataclass(frozen=True, slots=True)
class Connection:
    kind: str
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_connection(text: str) -> Connection:
    found = re.fullmatch(r"(udpin|udpout|udp|tcp):([\w.\-]+):(\d{1,5})", text.strip())
    if not found or int(found[3]) > 65535:
        raise TransportError(f"{text!r} is not a connection: use {_FORMS}")
    kind = "udpin" if found[1] == "udp" else found[1]  # MAVProxy's udp: means udpin
    return Connection(kind, found[2], int(found[3]))


class Transport:
    """One link. `peer` is where datagrams go (None for udpin until the vehicle is heard)."""

    def __init__(
        self, connection: Connection, sock: socket.socket, *, stream: bool, peer: tuple[str, int] | None
    ) -> None:
        self.connection = connection
        self.sock = sock
        self.stream = stream
        self.peer = peer

    @property
    def local_address(self) -> tuple[str, int]:
        address = self.sock.getsockname()
        return address[0], address[1]

    def describe(self) -> str:
        if self.connection.kind == "udpin":
            host, port = self.local_address
            return f"udpin:{host}:{port}"
        return str(self.connection)

    def send(self, data: bytes) -> bool:
        """False when there is nobody to send to yet, or the peer is unreachable."""
        try:
            if self.stream:
                self.sock.sendall(data)
            elif self.peer is not None:
                self.sock.sendto(data, self.peer)
            else:
                return False
        except OSError:
            return False
        return True

    def receive(self, timeout_s: float) -> list[tuple[bytes, tuple[str, int] | None]]:
        """What arrived within timeout_s: (bytes, source address) per datagram or stream chunk."""
        readable, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s))
        if not readable:
            return []
        received: list[tuple[bytes, tuple[str, int] | None]] = []
        for _ in range(256):
            try:
                if self.stream:
                    data = self.sock.recv(65536)
                    if not data:
                        raise TransportError(f"{self.connection}: the vehicle closed the connection")
                    received.append((data, None))
                else:
                    data, address = self.sock.recvfrom(65535)
                    received.append((data, (address[0], address[1])))
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionResetError:
                if self.stream:
                    raise TransportError(f"{self.connection}: connection reset by the vehicle") from None
                break  # ICMP port unreachable from a UDP peer that went away
        return received

    def close(self) -> None:
        self.sock.close()


def open_transport(connection: Connection | str, *, timeout_s: float = 5.0) -> Transport:
    if isinstance(connection, str):
        connection = parse_connection(connection)
    address = (connection.host, connection.port)
    try:
        if connection.kind == "tcp":
            sock = socket.create_connection(address, timeout=timeout_s)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setblocking(False)
            return Transport(connection, sock, stream=True, peer=address)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        if connection.kind == "udpin":
            sock.bind(address)
            sock.setblocking(False)
            return Transport(connection, sock, stream=False, peer=None)
        loopback = connection.host in ("127.0.0.1", "localhost")
        sock.bind(("127.0.0.1" if loopback else "", 0))
        sock.setblocking(False)
        return Transport(connection, sock, stream=False, peer=(socket.gethostbyname(connection.host), connection.port))
    except OSError as err:
        raise TransportError(f"cannot open {connection}: {err.strerror or err}") from None
