"""Consistent Overhead Byte Stuffing (Cheshire and Baker, 1999).

:func:`encode` turns any bytes into bytes without 0x00, so a 0x00 can end every frame
on the wire; :func:`decode` inverts it. The encoding is at most ``1 + len // 254`` bytes
longer than the data. The delimiter is not part of either function.
"""

from __future__ import annotations

__all__ = ["encode", "decode", "CobsError"]


class CobsError(ValueError):
    """Bytes that no :func:`encode` output can be (a zero byte, a code past the end)."""


def encode(data: bytes) -> bytes:
    out = bytearray()
    block = bytearray()
    for b in data:
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(b)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def decode(data: bytes) -> bytes:
    out = bytearray()
    i, n = 0, len(data)
    if n == 0:
        raise CobsError("empty COBS block")
    while i < n:
        code = data[i]
        if code == 0:
            raise CobsError(f"zero byte at offset {i}")
        end = i + code
        if end > n:
            raise CobsError(f"code {code} at offset {i} runs past the end ({n} bytes)")
        chunk = data[i + 1:end]
        if 0 in chunk:
            raise CobsError(f"zero byte inside block at offset {i}")
        out += chunk
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)
