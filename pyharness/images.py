"""Image files through OpenImageIO, written atomically.

fixed.png holds the model's codes: 8-bit PNG for 8-bit output, 16-bit PNG otherwise (10- and
12-bit codes widened to 16 bits by bit replication, the unorm convention); for 10 and 12 bits a
TIFF with exactly that many bits per sample (fixed.tif) holds the codes unchanged. The reference
is a float EXR. The error map is a false-colour PNG on the fixed scale ERROR_LEGEND.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from .outset import file_mode

# |error| in output LSB (max over channels) -> colour; documented in docs/metrics.md.
ERROR_LEGEND = [
    ("0 LSB (exact)", 0, 0, (0, 0, 0)),
    ("1 LSB", 1, 1, (40, 60, 200)),
    ("2 LSB", 2, 2, (30, 170, 60)),
    ("3-4 LSB", 3, 4, (230, 220, 40)),
    ("5-8 LSB", 5, 8, (245, 140, 20)),
    ("9-16 LSB", 9, 16, (220, 30, 30)),
    ("> 16 LSB", 17, 1 << 62, (255, 255, 255)),
]
COVERAGE_MISMATCH_COLOR = (255, 0, 255)
BACKGROUND_COLOR = (48, 48, 48)


def _write(path: Path, pixels: np.ndarray, fmt, attrs: dict | None = None) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        out = oiio.ImageOutput.create(tmp)
        if out is None:
            raise OSError(f"{path}: OpenImageIO cannot write this format: {oiio.geterror()}")
        h, w = pixels.shape[:2]
        c = 1 if pixels.ndim == 2 else pixels.shape[2]
        spec = oiio.ImageSpec(w, h, c, fmt)
        for k, v in (attrs or {}).items():
            spec.attribute(k, v)
        if not out.open(tmp, spec) or not out.write_image(np.ascontiguousarray(pixels)):
            raise OSError(f"{path}: {out.geterror()}")
        out.close()
        os.chmod(tmp, file_mode())  # the mode the umask gives, not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def widen16(codes: np.ndarray, out_bits: int) -> np.ndarray:
    """n-bit unorm codes (8 < n <= 16) as 16-bit unorm by bit replication: exact inverse of
    rounding back to n bits."""
    c = codes.astype(np.uint32)
    if out_bits == 16:
        return c.astype(np.uint16)
    return ((c << (16 - out_bits)) | (c >> (2 * out_bits - 16))).astype(np.uint16)


def write_codes(path: Path, codes: np.ndarray, out_bits: int) -> None:
    """Writes output codes (H, W, 3 uint16) to a PNG at 8 or 16 bits."""
    if out_bits == 8:
        _write(path, codes.astype(np.uint8), oiio.UINT8)
    else:
        _write(path, widen16(codes, out_bits), oiio.UINT16)


def write_codes_tiff(path: Path, codes: np.ndarray, out_bits: int) -> None:
    """A TIFF with out_bits per sample holding the codes unchanged (OpenImageIO rounds the
    16-bit buffer back to out_bits, which undoes widen16 exactly)."""
    _write(path, widen16(codes, out_bits), oiio.UINT16, {"oiio:BitsPerSample": out_bits})


def write_exr(path: Path, rgb: np.ndarray) -> None:
    _write(path, rgb.astype(np.float32), oiio.FLOAT)


def read_image(path: Path) -> np.ndarray:
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise OSError(f"{path}: {oiio.geterror()}")
    try:
        return inp.read_image()
    finally:
        inp.close()


def error_map_rgb(err_lsb: np.ndarray) -> np.ndarray:
    """False colours for metrics.error_lsb_map's output."""
    out = np.empty(err_lsb.shape + (3,), np.uint8)
    out[...] = BACKGROUND_COLOR
    for _, lo, hi, col in ERROR_LEGEND:
        out[(err_lsb >= lo) & (err_lsb <= hi)] = col
    out[err_lsb == -1] = COVERAGE_MISMATCH_COLOR
    return out


def write_error_map(path: Path, err_lsb: np.ndarray) -> None:
    _write(path, error_map_rgb(err_lsb), oiio.UINT8)


def legend() -> dict:
    d = {label: list(col) for label, _, _, col in ERROR_LEGEND}
    d["covered by model or reference only"] = list(COVERAGE_MISMATCH_COLOR)
    d["covered by neither"] = list(BACKGROUND_COLOR)
    return d
