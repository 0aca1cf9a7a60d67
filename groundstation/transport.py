"""Byte transports for the ground station, named the way MAVProxy and QGroundControl name them.

    udpin:HOST:PORT    listen on HOST:PORT; answer the address the vehicle sends from
                       (default udpin:127.0.0.1:14550, where the autopilot sends telemetry)
    udpout:HOST:PORT   send to HOST:PORT from a free local port; the vehicle answers there
    tcp:HOST:PORT      connect to a TCP server (ArduPilot SITL's tcp:127.0.0.1:5760)
    serial:DEVICE[:BAUD], or DEVICE[,BAUD] as MAVProxy writes it (/dev/ttyUSB0,57600; COM3):
                       a telemetry radio or a USB autopilot (default 57600 baud; needs pyserial:
                       pip install 'sailsitl[serial]')

A transport moves bytes only; MAVLink parsing is the client's. Datagram
transports hand over whole datagrams (a fresh parser each, so a truncated
packet cannot corrupt the next); the TCP transport hands over stream chunks.
"""

from __future__ import annotations

import dataclasses
import re
import select
import socket
from typing import Any

from sailcommon.gcslink import GCS_PORT

__all__ = ["Transport", "TransportError", "open_transport", "parse_connection", "DEFAULT_CONNECTION"]

DEFAULT_CONNECTION = f"udpin:127.0.0.1:{GCS_PORT}"
_FORMS = "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE[:BAUD]"
DEFAULT_BAUD = 57600  # SiK telemetry radios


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
    serial = re.fullmatch(r"serial:([^:,]+)(?::(\d{1,7}))?|(/dev/[^,\s]+|COM\d{1,3})(?:,(\d{1,7}))?", text.strip())
    if serial:
        device = serial[1] or serial[3]
        baud = int(serial[2] or serial[4] or DEFAULT_BAUD)
        if not 50 <= baud <= 4_000_000:
            raise TransportError(f"{text!r}: baud rate {baud} is outside 50..4000000")
        return Connection("serial", device, baud)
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


class SerialTransport(Transport):
    """A serial port (pyserial): a byte stream like TCP."""

    def __init__(self, connection: Connection, port: Any) -> None:
        self.connection = connection
        self.port = port
        self.stream = True
        self.peer = (connection.host, connection.port)

    @property
    def local_address(self) -> tuple[str, int]:
        return self.connection.host, self.connection.port

    def send(self, data: bytes) -> bool:
        try:
            self.port.write(data)
        except (OSError, ValueError):
            return False
        return True

    def receive(self, timeout_s: float) -> list[tuple[bytes, tuple[str, int] | None]]:
        try:
            readable, _, _ = select.select([self.port.fileno()], [], [], max(0.0, timeout_s))
            if not readable:
                return []
            data = self.port.read(self.port.in_waiting or 1)
        except (OSError, ValueError) as err:
            raise TransportError(f"{self.connection}: the serial link failed: {err}") from None
        return [(bytes(data), None)] if data else []

    def close(self) -> None:
        self.port.close()


def _open_serial(connection: Connection) -> Transport:
    try:
        import serial  # pyserial: optional, only for radios and USB autopilots
    except ImportError:
        raise TransportError(f"{connection}: serial links need pyserial: pip install 'sailsitl[serial]'") from None
    try:
        port = serial.Serial(connection.host, baudrate=connection.port, timeout=0, write_timeout=1.0)
    except (OSError, ValueError, serial.SerialException) as err:
        raise TransportError(f"cannot open {connection}: {err}") from None
    return SerialTransport(connection, port)


def open_transport(connection: Connection | str, *, timeout_s: float = 5.0) -> Transport:
    if isinstance(connection, str):
        connection = parse_connection(connection)
    if connection.kind == "serial":
        return _open_serial(connection)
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
