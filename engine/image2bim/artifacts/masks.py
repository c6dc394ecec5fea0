"""``masks/NAME.png``: one frame's label-id mask, (h, w) uint8 class ids (``labels.py``), the frame's
size; written by stage "frames" (from the user's masks) or "segment" (from the models) through
``write_mask``, in a PNG that decodes fast.

Unlike the other workspace files, a mask that cannot be read is an ``InputError`` naming it (exit
2), as the stages reading masks have always reported it: a mask is the user's data carried in.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..errors import InputError
from ..workspace import Workspace


def _mask_png_params() -> list[int]:
    """OpenCV's imwrite flags for a label mask that decodes fast (``write_mask``)."""
    import cv2

    params = [cv2.IMWRITE_PNG_COMPRESSION, 1]
    if hasattr(cv2, "IMWRITE_PNG_FILTER"):  # an OpenCV without the flag chooses the filters itself
        params += [cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE]
    return params


def write_mask(ws: Workspace, name: str, ids: np.ndarray) -> None:
    """Write frame ``name``'s (h, w) uint8 label-id mask into the workspace, atomically.

    Without PNG's row filters and at zlib level 1: each stage from cloud to openings decodes every
    view's mask again, and a 12 MP mask written so decodes in 11 ms against 62 ms with OpenCV's
    defaults (145 kB against 68 kB), the same pixels. ``OSError`` naming the file when it cannot be
    written."""
    from ..atomic import write_png

    write_png(ws.mask_path(name), np.asarray(ids, dtype=np.uint8), _mask_png_params())


def read_mask(ws: Workspace, name: str, size: tuple[int, int] | None = None) -> np.ndarray | None:
    """The mask of frame ``name`` (its stem); None when the frame has none.

    ``size`` (width, height), pixels: the camera's, which the mask must match. A file that is not a
    single-channel image (of that size) is an ``InputError`` naming it.
    """
    import cv2

    path = ws.mask_path(name)
    if not path.exists():
        return None
    mask = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if mask is None or mask.ndim != 2:
        raise InputError(f"{path}: not a single-channel label-id mask")
    if size is not None and mask.shape != (size[1], size[0]):
        raise InputError(f"{path}: mask is {mask.shape[1]}x{mask.shape[0]} but the camera of {name} "
                         f"is {size[0]}x{size[1]}")
    return mask


def read_masks(ws: Workspace, wanted: Iterable[tuple[str, tuple[int, int] | None]]) -> Iterator[np.ndarray | None]:
    """``read_mask`` for each (name, size) of ``wanted``, in order, the next one decoding in a thread
    while the caller works on this one (OpenCV's decoder lets go of the GIL). A 12 MP mask takes
    60 ms to decode, and the cloud, walls and openings stages each read every view's mask in turn.

    At most three masks are held at once: the one the caller works on, the next (decoded) and the
    one after it (decoding). An unreadable mask raises where ``read_mask`` would have,
    after the masks before it were yielded.
    """
    wanted = iter(wanted)
    with ThreadPoolExecutor(max_workers=1) as pool:
        nxt = next(wanted, None)
        pending = None if nxt is None else pool.submit(read_mask, ws, *nxt)
        while pending is not None:
            nxt = next(wanted, None)
            current, pending = pending, (None if nxt is None else pool.submit(read_mask, ws, *nxt))
            try:
                yield current.result()
            except BaseException:
                if pending is not None:
                    pending.cancel()
                raise


def read_view_masks(ws: Workspace, views) -> Iterator[np.ndarray | None]:
    """``read_masks`` of ``views`` (``geometry.camera.View``), each checked against its camera's size."""
    return read_masks(ws, ((v.name, (v.intrinsics.width, v.intrinsics.height)) for v in views))
