"""Fast RGB PNG encoder for "one background + small pasted objects" images.

The image is SUB-filtered (PNG filter 1) and deflated in independent bands of
``band_rows`` rows, each closed with a zlib full flush (byte-aligned, fresh
dictionary), so a band's compressed bytes depend only on its pixels. Bands no
pasted object touched are taken from a cache of the background's bands. The
result is an ordinary PNG whose bytes depend only on the pixels (cached or not).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Hashable, Sequence

import numpy as np

__all__ = ["BandPNG"]

_SIG = b"\x89PNG\r\n\x1a\n"


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)


def _sub_filter(rgb: np.ndarray) -> np.ndarray:
    """``(H, W, 3)`` uint8 → ``(H, 1 + 3W)`` PNG scanlines with filter type 1 (SUB)."""
    h, w, _ = rgb.shape
    r = rgb.reshape(h, w * 3)
    f = np.empty((h, w * 3 + 1), np.uint8)
    f[:, 0] = 1
    f[:, 1:4] = r[:, :3]
    np.subtract(r[:, 3:], r[:, :-3], out=f[:, 4:])
    return f


class BandPNG:
    """Banded PNG encoder with a per-background band cache.

    Args:
        level: zlib level 0–9.
        huffman: Huffman-only strategy (fast on noisy photos) instead of the default.
        band_rows: rows per independently deflated band.
    """

    def __init__(self, level: int = 1, huffman: bool = True, band_rows: int = 8) -> None:
        self.level, self.band_rows = int(level), int(band_rows)
        self.strategy = zlib.Z_HUFFMAN_ONLY if huffman else zlib.Z_DEFAULT_STRATEGY
        self._cache: dict[tuple[Hashable, int], bytes] = {}
        self._end = zlib.compressobj(self.level, zlib.DEFLATED, -15).flush()  # empty final block

    def _band(self, rows: np.ndarray) -> bytes:
        c = zlib.compressobj(self.level, zlib.DEFLATED, -15, 9, self.strategy)
        return c.compress(rows.tobytes()) + c.flush(zlib.Z_FULL_FLUSH)

    def encode(self, rgb: np.ndarray, key: Hashable | None = None,
               dirty_rows: Sequence[tuple[int, int]] = ()) -> bytes:
        """PNG bytes of ``(H, W, 3)`` uint8 RGB.

        Args:
            rgb: the image.
            key: identifies the base image (e.g. background index and flips). With a key,
                bands outside ``dirty_rows`` must equal that base image's bands; they are
                cached on first use. None: every band is compressed.
            dirty_rows: ``[(y0, y1)]`` half-open row ranges that differ from the base image.
        """
        h, w = rgb.shape[:2]
        f = _sub_filter(np.ascontiguousarray(rgb))
        nb = -(-h // self.band_rows)
        dirty = np.zeros(nb, bool) if key is not None else np.ones(nb, bool)
        for y0, y1 in dirty_rows:
            if y1 > y0:
                dirty[max(0, y0) // self.band_rows: (min(h, y1) - 1) // self.band_rows + 1] = True
        parts = []
        for b in range(nb):
            rows = f[b * self.band_rows:(b + 1) * self.band_rows]
            if dirty[b]:
                parts.append(self._band(rows))
            else:
                data = self._cache.get((key, b))
                if data is None:
                    data = self._cache[(key, b)] = self._band(rows)
                parts.append(data)
        z = b"\x78\x01" + b"".join(parts) + self._end + struct.pack(">I", zlib.adler32(f.tobytes()) & 0xFFFFFFFF)
        ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
        return _SIG + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", z) + _chunk(b"IEND", b"")
