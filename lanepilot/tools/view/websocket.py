"""The little of RFC 6455 the web view needs, on a socket the stdlib HTTP server hands over.

The server only pushes binary messages and answers ping and close; browsers' messages to it are read
just to notice a close. No extensions, no fragmentation on send.
"""

from __future__ import annotations

import base64
import hashlib
import socket
import struct

GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"
OP_TEXT, OP_BINARY, OP_CLOSE, OP_PING, OP_PONG = 0x1, 0x2, 0x8, 0x9, 0xA


def accept_key(client_key: str) -> str:
    return base64.b64encode(hashlib.sha1((client_key + GUID).encode()).digest()).decode()


def frame(opcode: int, payload: bytes, mask: bytes | None = None) -> bytes:
    """One final frame; ``mask`` (4 bytes) for a client's frames, as the RFC requires of clients."""
    head = bytearray([0x80 | opcode])
    mask_bit = 0x80 if mask else 0
    n = len(payload)
    if n < 126:
        head.append(mask_bit | n)
    elif n < 1 << 16:
        head.append(mask_bit | 126)
        head += struct.pack(">H", n)
    else:
        head.append(mask_bit | 127)
        head += struct.pack(">Q", n)
    if mask:
        head += mask
        payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
    return bytes(head) + payload


def _read_exact(sock: socket.socket, n: int) -> bytes:
    data = bytearray()
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise ConnectionError("websocket closed")
        data += chunk
    return bytes(data)


def read_frame(sock: socket.socket) -> tuple[int, bytes]:
    """(opcode, payload) of the next frame, unmasked."""
    _fin, opcode, payload = read_frame_fin(sock)
    return opcode, payload


def read_message(sock: socket.socket) -> tuple[int, bytes]:
    """(opcode, payload) of the next whole message, continuation frames joined."""
    fin, opcode, payload = read_frame_fin(sock)
    while not fin:
        fin, _, more = read_frame_fin(sock)
        payload += more
    return opcode, payload


def read_frame_fin(sock: socket.socket) -> tuple[bool, int, bytes]:
    """(final, opcode, payload) of the next frame, unmasked."""
    first, second = _read_exact(sock, 2)
    n = second & 0x7F
    if n == 126:
        n = struct.unpack(">H", _read_exact(sock, 2))[0]
    elif n == 127:
        n = struct.unpack(">Q", _read_exact(sock, 8))[0]
    mask = _read_exact(sock, 4) if second & 0x80 else None
    payload = _read_exact(sock, n)
    if mask:
        payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
    return bool(first & 0x80), first & 0x0F, payload
