"""Reading the images of a folder for stage "frames": each one checked, measured, made upright.

Why its own module: every image passes the same guards in the same order, and they are easiest to
trust read together. The header's pixel count is checked against ``FramesOptions.max_image_pixels``
before anything is decoded (``read_header``: Pillow's bomb guard still gives the count); a JPEG is
checked for truncation by a 1/8-scale decode (libjpeg reads every byte of it, at a fraction of the
full decode's cost; the JPEGs on several threads first) and its size taken from the header; a
HEIC/HEIF photo (pillow-heif) or a photo
whose EXIF orientation turns it becomes an upright JPEG copy in ``ws.frames`` (EXIF kept,
orientation 1), so every later reader sees the photo as it is shown; anything else is decoded once
by OpenCV. The EXIF focal length becomes ``Frame.focal_px`` (``_focal_px``). A damaged image stops
the stage or, with ``damaged_input="skip"``, is left out with a warning (``_damaged``).
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

from ..artifacts.frames import Frame
from ..atomic import atomic_path
from ..cpus import cores
from ..errors import InputError
from ..options import FramesOptions
from ..progress import Progress
from ..workspace import Workspace

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".heic", ".heif")
HEIF_SUFFIXES = (".heic", ".heif")
_DIAGONAL_35MM = math.hypot(36.0, 24.0)
"""The diagonal of a 35 mm frame, mm: the 35 mm equivalent focal length is defined on it."""


def _read_folder(ws: Workspace, files: list[Path], options: FramesOptions, damaged: list[str],
                 progress: Progress) -> list[Frame]:
    import cv2

    frames = []
    cut = _truncation_checks(files, options.max_image_pixels)
    for i, path in enumerate(files):
        heif = path.suffix.lower() in HEIF_SUFFIXES
        if heif:
            _register_heif(path)
        header = read_header(path)
        if header is not None:
            _check_pixels(path, header, options.max_image_pixels)
        if header is not None and cut[i]:
            _damaged(f"{path}: truncated JPEG (the file ends inside the image data)", options, damaged)
            continue
        exif = _exif(path) if header is not None else {}
        if heif or exif.get("orientation", 1) not in (1, None):
            frames.append(_upright_copy(ws, path, exif))
        elif header is not None and header.size is not None and _is_jpeg(path):
            # The 1/8-scale decode of _is_truncated_jpeg read all of it; the size is the header's.
            frames.append(Frame(path.stem, path, header.size[0], header.size[1],
                                _focal_px(exif, *header.size)))
        else:
            img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if img is None or img.size == 0:
                raise InputError(f"{path}: cannot read this image (corrupt or not an image)")
            w, h = int(img.shape[1]), int(img.shape[0])
            frames.append(Frame(path.stem, path, w, h, _focal_px(exif, w, h)))
        progress.update(i + 1, len(files), "images")
    if not frames:
        raise InputError(f"{files[0].parent}: none of its {len(files)} images could be used")
    return frames


def _register_heif(path: Path) -> None:
    try:
        import pillow_heif
    except ImportError:
        raise InputError(f"{path}: a HEIC/HEIF photo, and pillow-heif is not installed to read it "
                         "(pip install 'image2bim[heif]', or convert the photos to JPEG)") from None
    pillow_heif.register_heif_opener()


def _is_jpeg(path: Path) -> bool:
    return path.suffix.lower() in (".jpg", ".jpeg")


def _exif(path: Path) -> dict:
    """Orientation and the focal length tags of an image's EXIF (empty when it has none)."""
    from PIL import Image

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Image.open(path) as im:
                exif = im.getexif()
                sub = exif.get_ifd(0x8769)
    except (OSError, ValueError, SyntaxError):
        return {}
    out = {"orientation": exif.get(0x0112)}
    for key, tag in (("f35", 0xA405), ("f_mm", 0x920A), ("plane_x", 0xA20E), ("plane_unit", 0xA210),
                     ("exif_width", 0xA002), ("exif_height", 0xA003)):
        value = sub.get(tag)
        try:
            out[key] = float(value) if value is not None else None
        except (TypeError, ValueError, ZeroDivisionError):
            out[key] = None
    return out


def _focal_px(exif: dict, width: int, height: int) -> float | None:
    """The EXIF focal length in pixels of a ``width`` x ``height`` image, or None.

    ``FocalLengthIn35mmFilm`` is defined on the diagonal (CIPA DC-008): f_px = f35 x diagonal_px /
    43.27 mm (on 11 photos of a Kodak Z612, 35 mm gives 2,866 px against the calibrated 2,906:
    1.4 %). Else ``FocalLength`` x ``FocalPlaneXResolution``, the latter scaled to this image when
    it was resized from ``ExifImageWidth``. A value outside 0.3 .. 5 x the long side is ignored.
    """
    f = None
    if exif.get("f35"):
        f = exif["f35"] * math.hypot(width, height) / _DIAGONAL_35MM
    elif exif.get("f_mm") and exif.get("plane_x"):
        per_unit = {2: 25.4, 3: 10.0, 4: 1.0}.get(int(exif.get("plane_unit") or 2))
        if per_unit:
            f = exif["f_mm"] * exif["plane_x"] / per_unit
            sensor_w = exif.get("exif_width")
            if sensor_w and exif.get("exif_height"):
                # The resolution is that of the sensor image: scale to this one (either orientation).
                long_exif = max(sensor_w, exif["exif_height"])
                f *= max(width, height) / long_exif
    if f is None or not 0.3 * max(width, height) <= f <= 5.0 * max(width, height):
        return None
    return round(float(f), 3)


def _upright_copy(ws: Workspace, path: Path, exif: dict) -> Frame:
    """An upright JPEG copy of ``path`` in ``ws.frames`` (HEIC, or EXIF orientation applied), EXIF
    kept with orientation 1, so every later reader sees what the photo shows."""
    from PIL import Image, ImageOps

    out = ws.frames / f"{path.stem}.jpg"
    try:
        with Image.open(path) as im:
            upright = ImageOps.exif_transpose(im)  # pillow-heif applies HEIF's own rotation already
            info_exif = upright.getexif()
            info_exif[0x0112] = 1
            rgb = upright.convert("RGB") if upright.mode != "RGB" else upright
            ws.frames.mkdir(parents=True, exist_ok=True)
            with atomic_path(out) as tmp:
                rgb.save(tmp, format="JPEG", quality=95, exif=info_exif.tobytes())
            w, h = rgb.size
    except (OSError, ValueError, SyntaxError) as exc:
        raise InputError(f"{path}: cannot read this image ({exc})") from None
    return Frame(path.stem, out, int(w), int(h), _focal_px(exif, int(w), int(h)))


@dataclass(frozen=True)
class Header:
    """What an image file's header declares."""

    pixels: int
    size: tuple[int, int] | None
    """(width, height); None when Pillow's bomb guard refused to go on and gave only the count."""

    def text(self) -> str:
        return f"{self.size[0]}x{self.size[1]} pixels" if self.size else f"{self.pixels} pixels"


def read_header(path: Path) -> Header | None:
    """The declared size of an image file, nothing decoded; None when Pillow does not know the format
    (OpenCV then decides)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                width, height = int(im.size[0]), int(im.size[1])
                return Header(width * height, (width, height))
    except Image.DecompressionBombError as exc:
        count = re.search(r"\((\d+) pixels\)", str(exc))
        return Header(int(count.group(1)) if count else 2 * (Image.MAX_IMAGE_PIXELS or 0) + 1, None)
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError):
        return None


def _check_pixels(path: Path, header: Header, limit: int) -> None:
    if header.pixels > limit:
        raise InputError(f"{path}: {header.text()} ({header.pixels / 1e6:.3g} MP) is over the limit of "
                         f"{limit / 1e6:g} MP (--max-image-pixels, FramesOptions.max_image_pixels); refused before decoding")


CHECK_WORKERS = 4
"""Threads decoding the JPEGs at 1/8 scale for ``_is_truncated_jpeg``, at most one per core
(``cpus.cores``): 27 ms a 12 MP photo, 2.7 s for 100 on one (Pillow decodes without the GIL)."""


def _truncation_checks(files: list[Path], max_pixels: int) -> list[bool]:
    """``_is_truncated_jpeg`` of each file, the decodes on ``CHECK_WORKERS`` threads; False, without
    decoding, for a file that is no JPEG or whose header is missing or over ``max_pixels``
    (``_read_folder`` refuses those before anything is decoded, in the files' order). The headers
    are read here, on this thread: Pillow's bomb warning is silenced through the warnings filters,
    which threads share."""
    from concurrent.futures import ThreadPoolExecutor

    cut = [False] * len(files)
    todo = []
    for i, path in enumerate(files):
        if path.suffix.lower() in (".jpg", ".jpeg"):
            header = read_header(path)
            if header is not None and header.pixels <= max_pixels:
                todo.append(i)
    with ThreadPoolExecutor(max_workers=max(1, min(CHECK_WORKERS, cores(), len(todo)))) as pool:
        found = list(pool.map(_is_truncated_jpeg, [files[i] for i in todo]))
    for i, f in zip(todo, found):
        cut[i] = f
    return cut


def _is_truncated_jpeg(path: Path) -> bool:
    """True when the JPEG's data ends early. Decoding at 1/8 scale (libjpeg's DCT scaling) still reads
    every entropy-coded byte, at a fraction of the full decode's cost."""
    if path.suffix.lower() not in (".jpg", ".jpeg"):
        return False
    from PIL import Image

    with Image.open(path) as im:
        if im.format != "JPEG":
            return False
        im.draft("L", (max(1, im.size[0] // 8), max(1, im.size[1] // 8)))
        try:
            im.load()
        except OSError as exc:
            return "truncated" in str(exc)
    return False


def _damaged(what: str, options: FramesOptions, damaged: list[str]) -> None:
    """Stop (``damaged_input="stop"``) or go on with a warning naming the file."""
    if options.damaged_input != "skip":
        raise InputError(f"{what}; replace it, or leave it out with --damaged-input skip (FramesOptions.damaged_input='skip')")
    warnings.warn(f"frames: {what}; left out", stacklevel=3)
    damaged.append(what)
