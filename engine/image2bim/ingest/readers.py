"""Point cloud files read in chunks: E57 (pye57), LAS/LAZ (laspy with lazrs), PLY, PCD and XYZ (open3d).

``open_source(path)`` gives a ``Source``: ``count`` (points in the file, when the format says),
``stations`` (scanner positions in the file's frame: an E57's scan poses, else empty), ``has_labels``
and ``chunks(size)``, which yields ``Chunk`` objects of at most ``size`` points in the file's
frame and units. A file a reader cannot open, or one whose format is not listed, is an
``InputError`` naming it; a missing optional library is one too, naming the extra to install.

Labels: a PLY or LAS ``label`` field holds class ids (``labels.py``); E57 has no such field.
Colours become uint8 (LAS and E57 may store 16 bits); intensity is carried, and the
cloud stage draws a cloud without colours by it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from ..artifacts.cloud import ply_header
from ..errors import InputError

#: File suffix -> reader kind.
FORMATS = {".e57": "e57", ".las": "las", ".laz": "las", ".ply": "ply", ".pcd": "open3d", ".xyz": "open3d",
           ".xyzn": "open3d", ".xyzrgb": "open3d", ".pts": "open3d"}


@dataclass
class Chunk:
    """points (n, 3) float64; colors (n, 3) uint8 or None; labels (n,) uint8 or None;
    confidence (n,) float32 or None; intensity (n,) float32 or None."""

    points: np.ndarray
    colors: np.ndarray | None = None
    labels: np.ndarray | None = None
    confidence: np.ndarray | None = None
    intensity: np.ndarray | None = None


@dataclass
class Source:
    path: Path
    kind: str
    count: int | None
    has_labels: bool
    has_colors: bool
    chunks: Callable[[int], Iterator[Chunk]]
    stations: list = field(default_factory=list)
    """Scanner positions (3,) in the file's frame and units."""


def open_source(path) -> Source:
    path = Path(path).expanduser().resolve()
    if not path.is_file():
        raise InputError(f"{path}: no such point cloud file")
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise InputError(f"{path}: unknown point cloud format {path.suffix!r} "
                         f"(E57, LAS, LAZ, PLY, PCD or XYZ)")
    return {"e57": _e57, "las": _las, "ply": _ply, "open3d": _open3d}[kind](path)


def _u8(values: np.ndarray, wide: bool) -> np.ndarray:
    """Colour channels as uint8: 16-bit values (LAS, some E57) are scaled down."""
    v = np.asarray(values)
    if v.dtype.kind == "f":
        return np.clip(v * (255.0 if v.max(initial=0.0) <= 1.0 else 1.0) + 0.5, 0, 255).astype(np.uint8)
    if wide:
        return (v.astype(np.uint32) >> 8).astype(np.uint8)
    return np.clip(v, 0, 255).astype(np.uint8)


# --- PLY ------------------------------------------------------------------------------------------

def _ply(path: Path) -> Source:
    head = ply_header(path)
    fmt, count, props, offset, names = head.fmt, head.count, head.props, head.offset, head.names
    has_colors = all(c in names for c in ("red", "green", "blue"))

    def chunk_of(data) -> Chunk:
        pts = np.stack([data["x"], data["y"], data["z"]], axis=1).astype(np.float64)
        cols = None
        if has_colors:
            cols = _u8(np.stack([data["red"], data["green"], data["blue"]], axis=1),
                       np.asarray(data["red"]).dtype.itemsize > 1)
        labels = np.asarray(data["label"]).astype(np.int64) if "label" in names else None
        conf = np.asarray(data["confidence"], dtype=np.float32) if "confidence" in names else None
        inten = np.asarray(data["intensity"], dtype=np.float32) if "intensity" in names else None
        return Chunk(pts, cols, labels, conf, inten)

    def chunks(size: int):
        if count == 0:
            return
        if fmt == "ascii":
            try:
                arr = np.loadtxt(path, skiprows=head.lines, max_rows=count, ndmin=2)
            except ValueError as exc:
                raise InputError(f"{path}: cannot read the PLY's ASCII vertices ({exc})") from exc
            if arr.shape[0] < count or arr.shape[1] < len(props):
                raise InputError(f"{path}: the PLY has fewer vertices or values than its header says")
            for s in range(0, count, size):
                yield chunk_of({n: arr[s:s + size, i] for i, n in enumerate(names)})
            return
        dt = head.dtype()
        if path.stat().st_size < offset + dt.itemsize * count:
            raise InputError(f"{path}: the file is shorter than its PLY header says (truncated?)")
        data = np.memmap(path, dtype=dt, mode="r", offset=offset, shape=(count,))
        for s in range(0, count, size):
            yield chunk_of(data[s:s + size])
        del data

    return Source(path, "ply", count, "label" in names, has_colors, chunks)


# --- LAS / LAZ ------------------------------------------------------------------------------------

def _las(path: Path) -> Source:
    try:
        import laspy
    except ImportError:
        raise InputError(f"{path}: reading LAS/LAZ needs laspy (pip install 'image2bim[scan]')") from None
    try:
        with laspy.open(str(path)) as reader:
            header = reader.header
            count = int(header.point_count)
            dims = set(header.point_format.dimension_names)
    except Exception as exc:  # laspy raises its own LaspyException and plain OSError/ValueError
        raise InputError(f"{path}: cannot read as LAS/LAZ ({exc})") from exc
    has_colors = {"red", "green", "blue"} <= dims

    def chunks(size: int):
        try:
            with laspy.open(str(path)) as reader:
                for pts in reader.chunk_iterator(size):
                    xyz = np.stack([np.asarray(pts.x), np.asarray(pts.y), np.asarray(pts.z)], axis=1)
                    cols = None
                    if has_colors:
                        cols = _u8(np.stack([np.asarray(pts.red), np.asarray(pts.green), np.asarray(pts.blue)],
                                            axis=1), True)
                    labels = np.asarray(pts["label"]).astype(np.int64) if "label" in dims else None
                    conf = np.asarray(pts["confidence"], np.float32) if "confidence" in dims else None
                    yield Chunk(xyz.astype(np.float64), cols, labels, conf,
                                np.asarray(pts.intensity, np.float32) if "intensity" in dims else None)
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"{path}: cannot read as LAS/LAZ ({exc})") from exc

    return Source(path, "las", count, "label" in dims, has_colors, chunks)


# --- E57 ------------------------------------------------------------------------------------------

def _e57(path: Path) -> Source:
    try:
        import pye57
    except ImportError:
        raise InputError(f"{path}: reading E57 needs pye57 (pip install 'image2bim[scan]')") from None
    try:
        e57 = pye57.E57(str(path))
        headers = [e57.get_header(i) for i in range(e57.scan_count)]
        poses = [(h.rotation_matrix, h.translation) for h in headers]
        fields = [set(h.point_fields) for h in headers]
        count = int(sum(h.point_count for h in headers))
        e57.close()
    except Exception as exc:  # libE57 raises E57Exception, which is no OSError
        raise InputError(f"{path}: cannot read as E57 ({exc})") from exc
    has_colors = bool(fields) and all({"colorRed", "colorGreen", "colorBlue"} <= f for f in fields)

    def chunks(size: int):
        try:
            e57 = pye57.E57(str(path))
        except Exception as exc:
            raise InputError(f"{path}: cannot read as E57 ({exc})") from exc
        try:
            for i, (rot, trans) in enumerate(poses):
                yield from _e57_scan(e57, i, fields[i], rot, trans, has_colors, size)
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"{path}: cannot read scan data ({exc})") from exc
        finally:
            e57.close()

    stations = [np.asarray(t, dtype=float) for _, t in poses]
    return Source(path, "e57", count, False, has_colors, chunks, stations)


def _e57_scan(e57, index, fields, rot, trans, has_colors, size):
    header = e57.get_header(index)
    cart = {"cartesianX", "cartesianY", "cartesianZ"} <= fields
    sph = {"sphericalRange", "sphericalAzimuth", "sphericalElevation"} <= fields
    if not (cart or sph):
        raise InputError(f"{e57.path}: scan {index} has neither cartesian nor spherical coordinates")
    names = (["cartesianX", "cartesianY", "cartesianZ"] if cart
             else ["sphericalRange", "sphericalAzimuth", "sphericalElevation"])
    invalid = "cartesianInvalidState" if cart else "sphericalInvalidState"
    names += [invalid] if invalid in fields else []
    names += ["colorRed", "colorGreen", "colorBlue"] if has_colors else []
    names += ["intensity"] if "intensity" in fields else []
    n_total = int(header.point_count)
    if n_total == 0:
        return
    cap = max(1, min(size, n_total))
    data, buffers = e57.make_buffers(names, cap)
    reader = header.points.reader(buffers)
    wide = False
    if has_colors:
        try:
            wide = float(header["colorLimits"]["colorRedMaximum"].value()) > 255
        except Exception:
            wide = False
    try:
        while True:
            n = reader.read()
            if n == 0:
                break
            if cart:
                local = np.stack([data["cartesianX"][:n], data["cartesianY"][:n], data["cartesianZ"][:n]], axis=1)
            else:
                r, az, el = data["sphericalRange"][:n], data["sphericalAzimuth"][:n], data["sphericalElevation"][:n]
                local = np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)], axis=1)
            keep = data[invalid][:n] == 0 if invalid in data else np.ones(n, bool)
            pts = local[keep] @ np.asarray(rot).T + np.asarray(trans)
            cols = None
            if has_colors:
                cols = _u8(np.stack([data["colorRed"][:n], data["colorGreen"][:n], data["colorBlue"][:n]],
                                    axis=1)[keep], wide)
            inten = data["intensity"][:n][keep].astype(np.float32) if "intensity" in data else None
            yield Chunk(pts.astype(np.float64), cols, None, None, inten)
    finally:
        reader.close()


# --- PCD, XYZ (open3d) ----------------------------------------------------------------------------

def _open3d(path: Path) -> Source:
    import open3d as o3d

    def load():
        try:
            pcd = o3d.io.read_point_cloud(str(path))
        except Exception as exc:
            raise InputError(f"{path}: cannot read point cloud ({exc})") from exc
        return pcd

    # open3d reads the whole file; these formats come small (exports), the big scans as E57/LAS/PLY.
    # So it is read once here, where the source must say whether it has colours.
    pcd = load()

    def chunks(size: int):
        pts = np.asarray(pcd.points)
        cols = _u8(np.asarray(pcd.colors), False) if pcd.has_colors() else None
        for s in range(0, len(pts), size):
            yield Chunk(pts[s:s + size].astype(np.float64), None if cols is None else cols[s:s + size])

    return Source(path, "open3d", None, False, pcd.has_colors(), chunks)
