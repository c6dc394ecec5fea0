"""Stage "frames": the input images (or a video's frames) and their label masks.

``prepare_frames(ws, images, masks)`` takes

* IMAGES: a folder of images (``.jpg .jpeg .png .bmp .tif .tiff``, in natural sort order, so
  ``img2`` comes before ``img10``), read in place and never copied; or a video file, from which
  ``FramesOptions.video_frames`` frames are taken evenly over its length and written to
  ``ws.frames`` as JPEG (``frame_00000.jpg`` ...).
* MASKS (optional): a folder with one PNG per image with the same stem. They are converted to the
  canonical label-id masks ``ws.mask_path(stem)`` (uint8 class ids 0..5, ``labels.py``) according to
  ``FramesOptions.label_format``:

  - ``ids``: pixel values are already class ids; a value above 5 is refused, naming the file.
  - ``paper-exterior`` / ``paper-interior``: the paper's colour palettes (``labels.PALETTES``).
  - a path to ``PALETTE.json``: ``{"wall": [r, g, b], "window": [...], ...}`` (class names of
    ``labels.CLASS_IDS``).

  With a palette, each pixel takes the class of the nearest palette colour if it lies within
  ``palette_tolerance`` (RGB distance), else background: JPEG and resampling shift colours.

It writes ``ws.frames_json``::

    {"source": "/abs/input", "kind": "folder" | "video", "masks": "/abs/masks" | null,
     "label_format": "ids", "frames": [{"name": stem, "path": "/abs/file", "width": w, "height": h}]}

Bad input raises ``InputError`` naming the file: a missing or empty folder, no images in it, an
unreadable image or video, masks missing for some images (the first few are listed), a mask whose
size differs from its image, an empty masks folder, mask values that are not class ids.
A second run with the same inputs and options does nothing (``stages.is_fresh``).
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import atomic_path, write_json
from .errors import InputError, StageError
from .labels import CLASS_IDS, CLASS_NAMES, PALETTES
from .options import FramesOptions
from .progress import Progress
from .stages import file_signature, is_fresh, options_dict, record_stage
from .workspace import Workspace

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")
VIDEO_SUFFIXES = (".mp4", ".mov", ".avi", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".wmv")
MAX_CLASS_ID = max(CLASS_NAMES)
STAGE = "frames"


@dataclass(frozen=True)
class Frame:
    """One input frame: ``name`` is the file's stem, ``path`` the absolute image path, size in pixels."""

    name: str
    path: Path
    width: int
    height: int

    def to_dict(self) -> dict:
        return {"name": self.name, "path": str(self.path), "width": self.width, "height": self.height}

    @staticmethod
    def from_dict(d: dict) -> "Frame":
        return Frame(str(d["name"]), Path(d["path"]), int(d["width"]), int(d["height"]))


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
    palette = _palette(options.label_format) if masks_dir is not None else None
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

    if kind == "folder":
        frames = _read_folder(image_files, progress)
    else:
        frames = _extract_video(ws, source, options.video_frames, progress)

    written = 0
    if masks_dir is not None:
        _check_masks_present(frames, mask_files, masks_dir)
        for i, frame in enumerate(frames):
            ids = _convert_mask(mask_files[frame.name], frame, options.label_format, palette,
                                options.palette_tolerance)
            _write_png(ws.mask_path(frame.name), ids)
            written += 1
            progress.update(i + 1, len(frames), "masks")

    write_json(ws.frames_json, {
        "source": str(source), "kind": kind,
        "masks": str(masks_dir) if masks_dir is not None else None,
        "label_format": options.label_format if masks_dir is not None else None,
        "frames": [f.to_dict() for f in frames],
    })
    seconds = time.perf_counter() - t0
    record_stage(ws, STAGE, fingerprint, [ws.frames_json], seconds,
                 {"frames": len(frames), "masks": written})
    return FramesResult(frames, kind, source, written, False, seconds)


def load_frames(ws: Workspace) -> list[Frame]:
    """The frames listed in ``ws.frames_json`` by a previous ``prepare_frames``."""
    if not ws.frames_json.exists():
        raise StageError(STAGE, f"{ws.frames_json} does not exist; run the frames stage first")
    try:
        doc = json.loads(ws.frames_json.read_text(encoding="utf-8"))
        return [Frame.from_dict(d) for d in doc["frames"]]
    except (ValueError, KeyError, TypeError) as exc:
        raise StageError(STAGE, f"{ws.frames_json} is not a valid frame list ({exc})") from exc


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


def _read_folder(files: list[Path], progress: Progress) -> list[Frame]:
    import cv2

    frames = []
    for i, path in enumerate(files):
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None or img.size == 0:
            raise InputError(f"{path}: cannot read this image (corrupt or not an image)")
        frames.append(Frame(path.stem, path, int(img.shape[1]), int(img.shape[0])))
        progress.update(i + 1, len(files), "images")
    return frames


def _extract_video(ws: Workspace, video: Path, count: int, progress: Progress) -> list[Frame]:
    import cv2

    if count < 1:
        raise InputError(f"{video}: video_frames must be at least 1, got {count}")
    cap = cv2.VideoCapture(str(video))
    try:
        if not cap.isOpened():
            raise InputError(f"{video}: OpenCV cannot open this video")
        total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        if total <= 0:  # some containers do not store a frame count: count by decoding
            while cap.grab():
                total += 1
            cap.release()
            cap = cv2.VideoCapture(str(video))
        if total <= 0:
            raise InputError(f"{video}: the video has no readable frames")
        wanted = np.unique(np.round(np.linspace(0, total - 1, min(count, total))).astype(int))
        frames: list[Frame] = []
        index, k = 0, 0
        # Grab every frame in order instead of seeking: seeking is inexact in many codecs.
        while k < len(wanted) and cap.grab():
            if index == wanted[k]:
                ok, img = cap.retrieve()
                if ok and img is not None:
                    name = f"frame_{len(frames):05d}"
                    path = ws.frames / f"{name}.jpg"
                    with atomic_path(path) as tmp:
                        if not cv2.imwrite(str(tmp), img, [cv2.IMWRITE_JPEG_QUALITY, 95]):
                            raise StageError(STAGE, f"cannot write {path}")
                    frames.append(Frame(name, path, int(img.shape[1]), int(img.shape[0])))
                k += 1
                progress.update(k, len(wanted), "video")
            index += 1
    finally:
        cap.release()
    if not frames:
        raise InputError(f"{video}: no frame could be decoded")
    return frames


def _list_masks(folder: Path) -> dict[str, Path]:
    if not folder.is_dir():
        raise InputError(f"{folder}: masks folder does not exist")
    masks = {p.stem: p for p in folder.iterdir() if p.is_file() and p.suffix.lower() == ".png"}
    if not masks:
        raise InputError(f"{folder}: the masks folder has no PNG masks")
    return masks


def _check_masks_present(frames: list[Frame], masks: dict[str, Path], folder: Path) -> None:
    missing = [f.name for f in frames if f.name not in masks]
    if missing:
        shown = ", ".join(f"{m}.png" for m in missing[:5]) + (", ..." if len(missing) > 5 else "")
        raise InputError(f"{folder}: masks missing for {len(missing)} of {len(frames)} images: {shown}")


def _palette(label_format: str) -> dict[int, tuple[int, int, int]] | None:
    """Class id -> RGB for a palette format; None for ``ids``."""
    if label_format == "ids":
        return None
    if label_format in PALETTES:
        return dict(PALETTES[label_format])
    path = Path(label_format).expanduser()
    if path.suffix.lower() != ".json":
        raise InputError(f"--labels: {label_format!r} is not ids, {', '.join(PALETTES)} or a PALETTE.json path")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: cannot read palette ({exc})") from exc
    if not isinstance(doc, dict) or not doc:
        raise InputError(f"{path}: a palette is a JSON object of class name -> [r, g, b]")
    palette = {}
    for name, rgb in doc.items():
        if name not in CLASS_IDS:
            raise InputError(f"{path}: unknown class {name!r} (classes: {', '.join(CLASS_IDS)})")
        if (not isinstance(rgb, list) or len(rgb) != 3
                or not all(isinstance(c, int) and 0 <= c <= 255 for c in rgb)):
            raise InputError(f"{path}: colour of {name!r} must be [r, g, b] with integers 0..255, got {rgb!r}")
        palette[CLASS_IDS[name]] = tuple(rgb)
    return palette


def _convert_mask(path: Path, frame: Frame, label_format: str, palette, tolerance: float) -> np.ndarray:
    """(h, w) uint8 class ids from one user mask."""
    import cv2

    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise InputError(f"{path}: cannot read this mask")
    if raw.shape[:2] != (frame.height, frame.width):
        raise InputError(f"{path}: mask is {raw.shape[1]}x{raw.shape[0]} but its image {frame.path.name} "
                         f"is {frame.width}x{frame.height}")
    if palette is None:
        if raw.ndim == 3:
            # A grey mask saved as RGB(A) is fine; real colours mean the wrong --labels.
            if np.any(raw[..., :3] != raw[..., :1]):
                raise InputError(f"{path}: colour mask but --labels ids expects single-channel class ids "
                                 f"(use --labels {' or '.join(PALETTES)} or a PALETTE.json)")
            raw = raw[..., 0]
        top = int(raw.max())
        if top > MAX_CLASS_ID:
            bad = np.unique(raw[raw > MAX_CLASS_ID])
            raise InputError(f"{path}: mask values must be class ids 0..{MAX_CLASS_ID}, found "
                             f"{', '.join(str(int(v)) for v in bad[:8])}" + (" ..." if len(bad) > 8 else ""))
        return raw.astype(np.uint8)
    if raw.ndim != 3 or raw.shape[2] < 3:
        raise InputError(f"{path}: single-channel mask but --labels {label_format} expects colour masks")
    scale = 1.0 / 257.0 if raw.dtype == np.uint16 else 1.0
    ids = np.array(list(palette), dtype=np.uint8)
    colors = np.array([palette[c] for c in palette], dtype=np.float32)
    out = np.zeros(raw.shape[:2], np.uint8)
    rows = max(1, 2 ** 20 // raw.shape[1])  # about a million pixels at a time bounds the memory
    for r in range(0, raw.shape[0], rows):
        rgb = raw[r:r + rows, :, 2::-1].astype(np.float32) * scale  # OpenCV reads BGR(A)
        dist = np.linalg.norm(rgb[:, :, None, :] - colors[None, None, :, :], axis=-1)
        nearest = np.argmin(dist, axis=-1)
        within = np.take_along_axis(dist, nearest[..., None], axis=-1)[..., 0] <= tolerance
        out[r:r + rows] = np.where(within, ids[nearest], 0)
    return out


def _write_png(path: Path, ids: np.ndarray) -> None:
    import cv2

    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), ids):
            raise StageError(STAGE, f"cannot write {path}")
