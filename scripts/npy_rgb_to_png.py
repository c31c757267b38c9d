#!/usr/bin/env python3
"""Converts a linear-RGB float image saved as .npy (height, width, 3) to an sRGB 8-bit PNG."""
import struct
import sys
import zlib

import numpy as np


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: npy_rgb_to_png.py IN.npy OUT.png")
    rgb = np.load(sys.argv[1])
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        sys.exit(f"{sys.argv[1]}: expected (height, width, 3), got {rgb.shape}")
    linear = np.clip(np.nan_to_num(rgb.astype(np.float64)), 0.0, 1.0)
    srgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)
    pixels = (srgb * 255 + 0.5).astype(np.uint8)
    height, width, _ = pixels.shape
    raw = b"".join(b"\x00" + pixels[row].tobytes() for row in range(height))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
           chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    with open(sys.argv[2] + ".tmp", "wb") as f:
        f.write(png)
    import os
    os.replace(sys.argv[2] + ".tmp", sys.argv[2])


if __name__ == "__main__":
    main()
