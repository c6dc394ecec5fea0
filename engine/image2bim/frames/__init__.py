"""Stage "frames": the input images (or a video's frames) and their label masks.

``prepare_frames(ws, images, masks)`` takes

* IMAGES: a folder of images (``.jpg .jpeg .png .bmp .tif .tiff .heic .heif``, in natural sort
  order, so ``img2`` comes before ``img10``), read in place and never copied, except a HEIC/HEIF
  photo (read with pillow-heif, ``pip install 'image2bim[heif]'``) and a photo whose EXIF
  orientation turns it: those get an upright JPEG copy in ``ws.frames`` (EXIF kept, orientation 1),
  so every later reader sees the photo as it is shown. With ``FramesOptions.max_frames`` a larger
  folder keeps that many images, evenly spaced in name order.
  Or a video file, from which ``FramesOptions.video_frames`` frames are chosen (``video._choose``): spread
  evenly over the camera's motion (the median optical flow between scored frames), each the
  sharpest (variance of the Laplacian) of its stretch, so a pause gives no run of near-identical
  frames and a blurred frame is passed over for a sharp neighbour; they are written to
  ``ws.frames`` as JPEG (``frame_00000.jpg`` ...).

The EXIF focal length of a photo (``FocalLengthIn35mmFilm`` on the diagonal, else ``FocalLength``
with the focal plane resolution) becomes ``Frame.focal_px``: the poses stage's focal prior when no
``--camera`` is given. Frames are decoded one at a time; a JPEG is checked by a 1/8-scale decode
(libjpeg reads every byte of it) and not decoded in full here.
* MASKS (optional): a folder with one PNG per image with the same stem. They are converted to the
  canonical label-id masks ``ws.mask_path(stem)`` (uint8 class ids 0..5, ``labels.py``) according to
  ``FramesOptions.label_format``:

  - ``ids``: pixel values are already class ids; a value above 5 is refused, naming the file.
  - ``paper-exterior`` / ``paper-interior``: the paper's colour palettes (``labels.PALETTES``).
  - a path to ``PALETTE.json``: ``{"wall": [r, g, b], "window": [...], ...}`` (class names of
    ``labels.CLASS_IDS``).

  With a palette, each pixel takes the class of the nearest palette colour if it lies within
  ``palette_tolerance`` (RGB distance), else background: JPEG and resampling shift colours.

It writes ``ws.frames_json`` (``artifacts.frames``: the frame list, each frame's name, path and size).

Bad input raises ``InputError`` naming the file: a missing or empty folder, no images in it, an
unreadable image or video, an image (or video) whose header declares more than
``FramesOptions.max_image_pixels`` pixels (refused before anything is decoded), masks missing for
some images (the first few are listed), a mask whose size differs from its image, an empty masks
folder, mask values that are not class ids. A truncated JPEG (libjpeg would only print a warning
and pad it with grey) and a video that ends before the frame count its header gives are refused too,
or, with ``FramesOptions.damaged_input="skip"``, left out (the image) or used as far as it decodes
(the video), with a warning naming the file.
A second run with the same inputs and options does nothing (``stages.is_fresh``).

The package, one job a module, so that each reader can be checked against its own failures alone:
``decode.py`` reads the images of a folder (HEIC, EXIF orientation and focal length, the header's
pixel count checked before anything is decoded, truncated JPEGs); ``video.py`` chooses a video's
frames (sharpness and motion) and writes them; ``masks.py`` turns the user's masks into label-id
masks. This module lists the input, decides whether the stage is fresh and writes the frame list.
"""

from __future__ import annotations

import re
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..artifacts.frames import Frame, FrameList, load_frames, write_frames
from ..artifacts.masks import write_mask
from ..cpus import cores
from ..errors import InputError, StageError
from ..labels import palette_for
from ..options import FramesOptions
from ..progress import Progress
from ..stages import file_signature, is_fresh, options_dict, record_stage
from ..workspace import Workspace
from .decode import HEIF_SUFFIXES, IMAGE_SUFFIXES, Header, _read_folder, read_header
from .masks import MAX_CLASS_ID, _check_masks_present, _convert_mask, _list_masks
from .video import VIDEO_SUFFIXES, VideoScores, _extract_video

STAGE = "frames"
MASK_WORKERS = 4
"""Threads converting the user's masks, at most one per core (``cpus.cores``). A palette mask of
12 MP peaked at 185 MB while it was converted (2.1 s; an id mask needs little beyond its 12 MB)."""


@dataclass
class FramesResult:
    frames: list[Frame]
    kind: str
    """``folder`` or ``video``."""
    source: Path
    masks_written: int
    """Label-id masks in ``ws.masks`` made by this stage (0 when no masks were given)."""
    skipped: bool
    """True when the stage found its outputs up to date and did no work."""
    seconds: float
    damaged: list[str] = field(default_factory=list)
    """What ``damaged_input="skip"`` left out or cut short, one line per file (also warned)."""


def natural_key(name: str) -> list:
    """Sort key that orders embedded numbers by value: ``img2`` before ``img10``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name.lower())]


def prepare_frames(ws: Workspace, images, masks=None, options: FramesOptions = FramesOptions(),
                   progress: Progress | None = None) -> FramesResult:
    """List (or extract) the frames of ``images`` and convert ``masks`` to label-id masks in ``ws``."""
    t0 = time.perf_counter()
    progress = progress or Progress()
    source = Path(images).expanduser().resolve()
    masks_dir = Path(masks).expanduser().resolve() if masks is not None else None
    if not source.exists():
        raise InputError(f"{source}: no such folder or video file")
    kind = "folder" if source.is_dir() else "video"
    if kind == "video" and source.suffix.lower() not in VIDEO_SUFFIXES:
        raise InputError(f"{source}: not a folder of images nor a video file "
                         f"(video suffixes: {' '.join(VIDEO_SUFFIXES)})")
    palette = palette_for(options.label_format) if masks_dir is not None else None
    image_files = _list_images(source) if kind == "folder" else []
    mask_files = _list_masks(masks_dir) if masks_dir is not None else {}

    fingerprint = {
        "options": options_dict(options),
        "source": str(source), "kind": kind,
        "inputs": [file_signature(p) for p in image_files] if kind == "folder" else [file_signature(source)],
        "masks": [file_signature(p) for _, p in sorted(mask_files.items())],
        "palette": {str(k): list(v) for k, v in palette.items()} if palette else None,
    }
    if is_fresh(ws, STAGE, fingerprint, [ws.frames_json]):
        frames = load_frames(ws)
        # Extracted frames or converted masks deleted by hand make the stage run again.
        if all(f.path.exists() and (masks_dir is None or ws.mask_path(f.name).exists()) for f in frames):
            return FramesResult(frames, kind, source, 0, True, time.perf_counter() - t0)

    damaged: list[str] = []
    extra: dict = {}
    if kind == "folder":
        if options.max_frames < 0:
            raise InputError(f"max_frames must be 0 (no limit) or more, got {options.max_frames}")
        if options.max_frames and len(image_files) > options.max_frames:
            keep = np.unique(np.round(np.linspace(0, len(image_files) - 1, options.max_frames)).astype(int))
            extra["left_out_by_max_frames"] = len(image_files) - len(keep)
            image_files = [image_files[i] for i in keep]
        frames = _read_folder(ws, image_files, options, damaged, progress)
        extra["upright_copies"] = sum(1 for f in frames if f.path.parent == ws.frames)
    else:
        frames = _extract_video(ws, source, options, damaged, progress, extra)
    extra["exif_focal"] = sum(1 for f in frames if f.focal_px is not None)

    written = 0
    if masks_dir is not None:
        _check_masks_present(frames, mask_files, masks_dir)
        written = _convert_masks(ws, frames, mask_files, palette, options, progress)

    write_frames(ws, FrameList(frames, str(source), kind, str(masks_dir) if masks_dir is not None else None,
                               options.label_format if masks_dir is not None else None))
    seconds = time.perf_counter() - t0
    record_stage(ws, STAGE, fingerprint, [ws.frames_json], seconds,
                 {"frames": len(frames), "masks": written, "damaged": damaged, **extra})
    return FramesResult(frames, kind, source, written, False, seconds, damaged)


def _convert_masks(ws: Workspace, frames, mask_files: dict, palette, options: FramesOptions,
                   progress: Progress) -> int:
    """Each frame's user mask as a label-id mask in ``ws`` (``_convert_mask``, ``write_mask``), on
    ``MASK_WORKERS`` threads (OpenCV decodes and encodes without the GIL: the frames stage of 100
    photos of 12 MP took 10.4 s with one, 5.6 s with two); the first bad mask in frame order is
    raised. Returns how many were written."""
    def one(frame):
        ids = _convert_mask(mask_files[frame.name], frame, options.label_format, palette, options.palette_tolerance)
        try:
            write_mask(ws, frame.name, ids)
        except OSError as exc:
            raise StageError(STAGE, str(exc)) from exc

    workers = max(1, min(MASK_WORKERS, cores()))
    written = 0

    def finish(future) -> None:
        nonlocal written
        future.result()
        written += 1
        progress.update(written, len(frames), "masks")

    with ThreadPoolExecutor(max_workers=workers) as pool:
        # A bounded window keeps only a few masks in flight (12 MB each at 12 MP).
        pending = deque()
        for frame in frames:
            pending.append(pool.submit(one, frame))
            if len(pending) > 2 * workers:
                finish(pending.popleft())
        while pending:
            finish(pending.popleft())
    return written


def _list_images(folder: Path) -> list[Path]:
    files = [p for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")]
    if not files:
        raise InputError(f"{folder}: the images folder is empty")
    images = sorted((p for p in files if p.suffix.lower() in IMAGE_SUFFIXES), key=lambda p: natural_key(p.name))
    if not images:
        raise InputError(f"{folder}: no images ({' '.join(IMAGE_SUFFIXES)}) among its {len(files)} files")
    seen: dict[str, Path] = {}
    for p in images:
        if p.stem in seen:
            raise InputError(f"{folder}: two images share the name {p.stem!r} ({seen[p.stem].name}, {p.name}); "
                             "frames are named by stem")
        seen[p.stem] = p
    return images


__all__ = ["FramesResult", "prepare_frames", "natural_key", "read_header", "Header", "VideoScores",
           "IMAGE_SUFFIXES", "HEIF_SUFFIXES", "VIDEO_SUFFIXES", "MAX_CLASS_ID", "STAGE"]
