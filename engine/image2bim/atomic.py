"""Write-then-rename helpers: a killed run never leaves a half-written file in place."""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(final: str | os.PathLike):
    """Yield a temporary path beside ``final``; rename it into place only if the block succeeds.

    The temporary name keeps the final suffix (``plan.tmp.png``) so libraries that pick a format
    from the extension (OpenCV, open3d, PIL) still do.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=final.stem + ".", suffix=".tmp" + final.suffix, dir=final.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_json(path: str | os.PathLike, data, indent: int = 2) -> None:
    """Write ``data`` as JSON atomically. NaN and infinities are refused (they are not JSON)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=indent, allow_nan=False)
            f.write("\n")


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)


def write_png(path: str | os.PathLike, image, params=()) -> None:
    """Write an image array (uint8, grey or BGR, as OpenCV takes it) as a PNG atomically.

    ``params``: OpenCV's imwrite flags (``artifacts.masks.write_mask`` passes those of a label mask).
    Raises ``OSError`` naming the file when OpenCV cannot encode or write it.
    """
    import cv2

    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), image, list(params)):
            raise OSError(f"{path}: OpenCV could not write this image")
