"""Cues from metric camera positions: GPS in the photos' EXIF, or the poses of a phone capture app.

Both align the SfM camera centres (sfm frame) to metric positions of the same cameras by a 3D
similarity (Umeyama: scale, rotation, shift, least squares), with the worst positions set aside while
they lie beyond ``outlier_sigmas`` of the rest. The scale is the cue. Its error, for positions off by
sigma metres each (sigma from the residuals), is sigma / sqrt(sum |s a_i|^2) with a_i the centred
camera centres; GPS errors drift slowly rather than jump from photo to photo, so about
``gps_correlated_frames`` consecutive photos count as one independent position.

GPS (EXIF GPSLatitude / GPSLongitude / GPSAltitude) is turned into local east-north-up metres about
the first photo with a position (WGS84, through earth-centred coordinates); the fit also gives the
georeference of the reconstruction. A capture app's ``transforms.json`` (nerfstudio's format, as
Polycam, Record3D or an ARKit export writes it) gives camera-to-world matrices in metres; only their
positions are used, matched to the frames by file stem.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.camera import View
from .cues import ScaleCue, chi2_quantile

_A = 6378137.0  # WGS84 semi-major axis, metres
_E2 = 6.69437999014e-3  # WGS84 first eccentricity squared


@dataclass(frozen=True)
class SimilarityFit:
    """``dst ~ scale * rotation @ src + translation`` and how well it holds."""

    scale: float
    rotation: np.ndarray
    translation: np.ndarray
    residual_m: float
    """Root-mean-square 3D residual of the positions kept, metres (dst units), dof-corrected."""
    kept: np.ndarray
    """(n,) bool: the positions the fit used."""
    relative_uncertainty: float
    """Standard error of ``scale`` relative to it, for independent position errors."""


def similarity_3d(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares ``dst ~ s R src + t`` (Umeyama) for (n, 3) paired points; (s, R (3, 3), t (3,))."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - ms, dst - md
    u, sig, vt = np.linalg.svd(b.T @ a / len(src))
    d = np.diag([1.0, 1.0, math.copysign(1.0, np.linalg.det(u @ vt))])
    R = u @ d @ vt
    var = float((a ** 2).sum() / len(src))
    s = float(np.trace(np.diag(sig) @ d) / var)
    return s, R, md - s * R @ ms


def robust_similarity(src: np.ndarray, dst: np.ndarray, outlier_sigmas: float = 3.0) -> SimilarityFit | None:
    """``similarity_3d`` with the worst pair set aside while its 3D residual is beyond ``outlier_sigmas``
    (as a normal tail) of the others' spread; None with fewer than 4 pairs or no spread."""
    # A 3D residual of a position with independent errors of sigma per axis is chi with 3 degrees of
    # freedom: "k sigmas" is the chi-square quantile of the two-sided normal tail of k.
    limit = math.sqrt(chi2_quantile(math.erf(outlier_sigmas / math.sqrt(2.0)), 3))
    keep = np.ones(len(src), bool)
    while keep.sum() >= 4:
        s, R, t = similarity_3d(src[keep], dst[keep])
        res = np.linalg.norm(dst - (s * src @ R.T + t), axis=1)
        dof = max(3 * int(keep.sum()) - 7, 1)
        rms = math.sqrt(float((res[keep] ** 2).sum()) / dof)
        worst = int(np.argmax(np.where(keep, res, -1.0)))
        others = keep.copy()
        others[worst] = False
        rms_others = math.sqrt(float((res[others] ** 2).sum()) / max(3 * int(others.sum()) - 7, 1))
        if keep.sum() > 4 and res[worst] > limit * max(rms_others, 1e-12):
            keep = others
            continue
        spread = float(np.sum(np.linalg.norm(s * (src[keep] - src[keep].mean(axis=0)), axis=1) ** 2))
        if spread <= 0:
            return None
        return SimilarityFit(s, R, t, rms, keep, rms / math.sqrt(spread))
    return None


def ecef(lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = _A / math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
    return np.array([(n + alt_m) * math.cos(lat) * math.cos(lon), (n + alt_m) * math.cos(lat) * math.sin(lon),
                     (n * (1.0 - _E2) + alt_m) * math.sin(lat)])


def enu(points: list[tuple[float, float, float]], origin: tuple[float, float, float]) -> np.ndarray:
    """(n, 3) east-north-up metres of (lat, lon, alt) positions about ``origin`` (lat, lon, alt)."""
    lat0, lon0 = math.radians(origin[0]), math.radians(origin[1])
    o = ecef(*origin)
    R = np.array([[-math.sin(lon0), math.cos(lon0), 0.0],
                  [-math.sin(lat0) * math.cos(lon0), -math.sin(lat0) * math.sin(lon0), math.cos(lat0)],
                  [math.cos(lat0) * math.cos(lon0), math.cos(lat0) * math.sin(lon0), math.sin(lat0)]])
    return np.array([R @ (ecef(*p) - o) for p in points])


def read_gps(path) -> tuple[float, float, float] | None:
    """(lat, lon, alt) in degrees and metres from an image's EXIF, or None without a GPS position."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            gps = im.getexif().get_ifd(0x8825)
    except (OSError, ValueError):
        return None
    if not gps or 2 not in gps or 4 not in gps:
        return None

    def degrees(dms, ref) -> float:
        d, m, s = (float(v) for v in dms)
        value = d + m / 60.0 + s / 3600.0
        return -value if ref in ("S", "W") else value

    try:
        lat = degrees(gps[2], gps.get(1, "N"))
        lon = degrees(gps[4], gps.get(3, "E"))
        alt = float(gps.get(6, 0.0)) * (-1.0 if gps.get(5, 0) in (1, b"\x01") else 1.0)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    return lat, lon, alt


def gps_cue(views: list[View], images: dict[str, object], options) -> tuple[ScaleCue | None, str, dict | None]:
    """The GPS cue, the georeference ``{"origin": {lat, lon, alt}, "enu_from_sfm": 4x4}``, or None and why."""
    names, positions = [], []
    for v in views:
        path = images.get(v.name)
        pos = read_gps(path) if path is not None else None
        if pos is not None:
            names.append(v.name)
            positions.append(pos)
    if len(positions) < options.gps_min_frames:
        return None, (f"gps: {len(positions)} of {len(views)} registered photos carry a GPS position, "
                      f"need {options.gps_min_frames}"), None
    origin = positions[0]
    dst = enu(positions, origin)
    centres = {v.name: v.pose.center for v in views}
    src = np.array([centres[n] for n in names])
    fit = robust_similarity(src, dst, options.gps_outlier_sigmas)
    if fit is None:
        return None, "gps: the photos' positions do not spread enough to fix a scale", None
    rel = fit.relative_uncertainty * math.sqrt(max(1, options.gps_correlated_frames))
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = fit.scale * fit.rotation, fit.translation
    georef = {"origin": {"lat": origin[0], "lon": origin[1], "alt": origin[2]}, "enu_from_sfm": m.tolist()}
    detail = {"photos": len(names), "used": int(fit.kept.sum()), "residual_m": round(fit.residual_m, 4)}
    return ScaleCue("gps", fit.scale, rel, detail), "", georef


def metric_poses_cue(views: list[View], transforms_path, options) -> tuple[ScaleCue | None, str]:
    """The cue from a capture app's ``transforms.json``, or None and why; a bad file is an InputError."""
    path = Path(transforms_path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        frames = {Path(f["file_path"]).stem: np.asarray(f["transform_matrix"], float) for f in doc["frames"]}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a transforms.json with frames[].file_path and transform_matrix ({exc})") from exc
    pairs = [(v.pose.center, frames[v.name][:3, 3]) for v in views
             if v.name in frames and frames[v.name].shape == (4, 4) and np.all(np.isfinite(frames[v.name]))]
    if len(pairs) < 4:
        return None, f"metric poses: {len(pairs)} of {len(views)} registered frames are in {path.name}, need 4"
    src, dst = np.array([p for p, _ in pairs]), np.array([q for _, q in pairs])
    fit = robust_similarity(src, dst, options.gps_outlier_sigmas)
    if fit is None:
        return None, f"metric poses: the cameras in {path.name} do not spread enough to fix a scale"
    detail = {"frames": len(pairs), "used": int(fit.kept.sum()), "residual_m": round(fit.residual_m, 4)}
    return ScaleCue("metric_poses", fit.scale, fit.relative_uncertainty, detail), ""
