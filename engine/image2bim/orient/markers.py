"""The marker cue: printed square fiducials (ArUco / AprilTag) of a known edge length.

A printed marker is the photogrammetrist's scale bar. In every registered view OpenCV's aruco module
finds the markers of the chosen dictionary; their four corners are where lines fitted to the four
outer edges meet (``refine_corners``: OpenCV's own sub-pixel corners lie inside the square). Each
corner seen in at least two views is triangulated with the SfM poses (sfm frame): a linear solve,
then Gauss-Newton on the reprojection error; its covariance is the Gauss-Newton one scaled by the
reprojection residuals of all corners pooled. A marker's four edges give its size in sfm units, with
an error propagated from its corners' covariances; the cue is the markers' inverse-variance
combination of ``marker_size_m`` over that size, with the size the user measured known to
``marker_size_sigma_m``.

OpenCV puts pixel centres at integer coordinates; the SfM intrinsics (COLMAP's) put them at +0.5,
so detected corners are shifted by half a pixel before triangulation.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.camera import View
from ..options import OrientOptions
from .cues import ScaleCue

PROFILE_REACH_CELLS = 0.7
"""How far each profile across a marker edge reaches to each side, in cells. The black border and
the white margin are a cell wide; a blurred edge's ramp is about a pixel each way, so at half a cell
(1.6 px on a 20 px marker) a profile's ends still lay on it, and its levels read each other's
(corners 0.20 -> 0.13 px rms on rendered rooms, 0.088 -> 0.048 px on antialiased test markers);
short of a whole cell, the profile stays off the margin's outer edge and the bits inside."""
PROFILE_SPAN = (0.1, 0.9)
"""The part of each side, between its corners, that profiles are laid across: clear of the corners,
where OpenCV's first estimate can be most of a cell off."""
PROFILES_PER_PX = 2.0
"""Profiles laid across an edge for each pixel of its length."""


def detect(gray: np.ndarray, dictionary: str) -> dict[int, np.ndarray]:
    """Marker id -> (4, 2) corners in COLMAP pixel coordinates (centres at +0.5), in marker order."""
    import cv2

    aruco = cv2.aruco
    if not hasattr(aruco, dictionary):
        raise ValueError(f"unknown marker dictionary {dictionary!r} (e.g. DICT_4X4_50, DICT_APRILTAG_36h11)")
    params = aruco.DetectorParameters()
    params.cornerRefinementMethod = aruco.CORNER_REFINE_SUBPIX
    detector = aruco.ArucoDetector(aruco.getPredefinedDictionary(getattr(aruco, dictionary)), params)
    corners, ids, _ = detector.detectMarkers(gray)
    if ids is None:
        return {}
    cells = detector.getDictionary().markerSize + 2
    out = {}
    for c, i in zip(corners, ids.ravel()):
        if int(i) in out:  # the same id twice in one image: ambiguous, use neither
            out[int(i)] = None
        else:
            out[int(i)] = refine_corners(gray, c.reshape(4, 2).astype(float) + 0.5, cells)
    return {k: v for k, v in out.items() if v is not None}


def refine_corners(gray: np.ndarray, corners: np.ndarray, cells: int, passes: int = 3) -> np.ndarray | None:
    """(4, 2) corners (COLMAP pixels) from lines fitted to the marker's four outer edges, or None.

    OpenCV's sub-pixel corner search pulls each corner about 0.3 px into the black square (measured
    on rendered markers), which biases the scale by a percent at 25 px per edge. Instead, along
    the middle 80 % of each side (``PROFILE_SPAN``), two a pixel, the grey profile across the edge
    (``PROFILE_REACH_CELLS`` of a cell each way: white margin outside, black border inside) gives
    where it crosses halfway between its dark and its light level; a line through those crossings
    is the edge, and adjacent edges meet at a corner.
    The profiles are then laid again across the edges found, ``passes`` times in all: laid across
    OpenCV's inward corners, a profile's light end still lies on a blurred edge's ramp, so its
    light level reads low and the edge comes out inside (half a percent of the size at 16 px per
    edge on antialiased renders); centred on the edge, the two ends' errors cancel.
    ``cells``: the marker's width in cells, its black border included.
    """
    img = gray.astype(np.float64)
    refined = np.asarray(corners, dtype=float)
    # OpenCV's corners can be most of a cell inside (2 px at 18 px per edge, seen on perspective
    # renders); a corner further than that from them has run off onto another edge.
    side = float(np.mean(np.linalg.norm(refined - np.roll(refined, 1, axis=0), axis=1)))
    reach = max(2.0, side / cells)
    for _ in range(passes):
        lines = [_edge_line(img, refined, k, cells) for k in range(4)]
        if any(line is None for line in lines):
            return None
        meets = []
        for k in range(4):  # corner k is where side k-1 and side k meet
            (p, d), (q, e) = lines[k - 1], lines[k]
            cross = d[0] * e[1] - d[1] * e[0]
            if abs(cross) < 1e-6:
                return None
            r = q - p
            meets.append(p + (r[0] * e[1] - r[1] * e[0]) / cross * d)
        refined = np.array(meets)
        if np.max(np.linalg.norm(refined - corners, axis=1)) >= reach:
            return None
    return refined


def _sample(img: np.ndarray, xy: np.ndarray) -> np.ndarray | None:
    """Bilinear grey values at COLMAP pixel coordinates (centres at +0.5); None off the image."""
    h, w = img.shape
    x, y = xy[..., 0] - 0.5, xy[..., 1] - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    if x0.min() < 0 or y0.min() < 0 or x0.max() >= w - 1 or y0.max() >= h - 1:
        return None
    fx, fy = x - x0, y - y0
    return (img[y0, x0] * (1 - fx) * (1 - fy) + img[y0, x0 + 1] * fx * (1 - fy)
            + img[y0 + 1, x0] * (1 - fx) * fy + img[y0 + 1, x0 + 1] * fx * fy)


def _edge_line(img: np.ndarray, corners: np.ndarray, k: int, cells: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The outer edge near side ``k`` (corner k to k + 1) of a marker's (4, 2) ``corners``: a point
    on it and its unit direction (pixels), from the half-level crossings of profiles across it;
    None when fewer than three profiles cross an edge."""
    a, b = corners[k], corners[(k + 1) % 4]
    side = np.linalg.norm(b - a)
    along = (b - a) / side
    out = np.array([along[1], -along[0]])
    if (0.5 * (a + b) - corners.mean(axis=0)) @ out < 0:
        out = -out
    # The reach across this edge, pixels, in cells across it: the black border and the white margin
    # are a cell wide across it, which on a foreshortened marker is far less than a cell along it.
    across = 0.5 * abs((corners[(k + 2) % 4] - b) @ out) + 0.5 * abs((corners[k - 1] - a) @ out)
    half = max(PROFILE_REACH_CELLS * across / cells, 1.0)
    lo, hi = PROFILE_SPAN
    ts = np.linspace(lo, hi, max(5, int(PROFILES_PER_PX * (hi - lo) * side)))
    offsets = np.linspace(-half, half, max(7, int(8 * half)))
    pts = (a[None, None, :] + (b - a)[None, None, :] * ts[:, None, None]
           + out[None, None, :] * offsets[None, :, None])
    profile = _sample(img, pts)
    if profile is None:
        return None
    crossings = []
    for t, prof in zip(ts, profile):
        dark, light = prof[: len(prof) // 3].mean(), prof[-(len(prof) // 3):].mean()
        if light - dark < 20.0:  # no edge here (glare, occlusion)
            continue
        level = 0.5 * (dark + light)
        above = np.nonzero(prof >= level)[0]
        if not len(above) or above[0] == 0:
            continue
        i = above[0]
        f = (level - prof[i - 1]) / max(prof[i] - prof[i - 1], 1e-9)
        crossings.append(a + (b - a) * t + out * (offsets[i - 1] + f * (offsets[i] - offsets[i - 1])))
    if len(crossings) < 3:
        return None
    c = np.array(crossings)
    m = c.mean(axis=0)
    _, _, vt = np.linalg.svd(c - m)
    return m, vt[0]


def _projection(view: View) -> np.ndarray:
    k = view.intrinsics
    K = np.array([[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]])
    return K @ np.hstack([view.pose.R, view.pose.t[:, None]])


def triangulate(observations: list[tuple[View, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 3D point (sfm frame) from >= 2 (view, pixel (2,)) observations: the point, (2n,) residuals
    in pixels and the (3, 3) normal matrix J^T J of the reprojection at the point (pixels / unit)."""
    rows = []
    for view, uv in observations:
        P = _projection(view)
        rows += [uv[0] * P[2] - P[0], uv[1] * P[2] - P[1]]
    _, _, vt = np.linalg.svd(np.array(rows))
    x = vt[-1, :3] / vt[-1, 3]
    for _ in range(10):  # Gauss-Newton on the reprojection error
        res, jac = [], []
        for view, uv in observations:
            k, pose = view.intrinsics, view.pose
            pc = pose.R @ x + pose.t
            u = k.fx * pc[0] / pc[2] + k.cx
            v = k.fy * pc[1] / pc[2] + k.cy
            res += [u - uv[0], v - uv[1]]
            d_pc = np.array([[k.fx / pc[2], 0.0, -k.fx * pc[0] / pc[2] ** 2],
                             [0.0, k.fy / pc[2], -k.fy * pc[1] / pc[2] ** 2]])
            jac.append(d_pc @ pose.R)
        res, jac = np.array(res), np.vstack(jac)
        step = np.linalg.lstsq(jac, -res, rcond=None)[0]
        x = x + step
        if np.linalg.norm(step) < 1e-12 * max(1.0, np.linalg.norm(x)):
            break
    return x, res, jac.T @ jac


def undistort(uv: np.ndarray, view: View, distortion: dict | None) -> np.ndarray:
    """(n, 2) pixels of a radially distorted camera (COLMAP's SIMPLE_RADIAL or RADIAL) to the
    pinhole pixels the SfM views project to; unchanged without a distortion."""
    if not distortion or distortion.get("model") not in ("SIMPLE_RADIAL", "RADIAL"):
        return uv
    params = list(distortion.get("params", [])) + [0.0, 0.0]
    k1, k2 = params[0], params[1] if distortion["model"] == "RADIAL" else 0.0
    k = view.intrinsics
    xd = np.column_stack([(uv[:, 0] - k.cx) / k.fx, (uv[:, 1] - k.cy) / k.fy])
    xu = xd.copy()
    for _ in range(20):  # fixed point of xu = xd / (1 + k1 r^2 + k2 r^4)
        r2 = (xu ** 2).sum(axis=1, keepdims=True)
        xu = xd / (1.0 + k1 * r2 + k2 * r2 ** 2)
    return np.column_stack([xu[:, 0] * k.fx + k.cx, xu[:, 1] * k.fy + k.cy])


def marker_cue(views: list[View], images: dict[str, object], marker_size_m: float, options: OrientOptions,
               distortion: dict[str, dict] | None = None) -> tuple[ScaleCue | None, str]:
    """The cue from the markers seen in ``images`` (view name -> image path), or None and why not.

    ``distortion``: view name -> the poses file's distortion entry, to undistort the corners.
    """
    import cv2

    distortion = distortion or {}
    seen: dict[int, list[tuple[View, np.ndarray]]] = {}
    for view in views:
        path = images.get(view.name)
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path is not None else None
        if gray is None:
            continue
        for mid, corners in detect(gray, options.marker_dictionary).items():
            seen.setdefault(mid, []).append((view, undistort(corners, view, distortion.get(view.name))))
    usable = {mid: obs for mid, obs in seen.items() if len(obs) >= options.marker_min_views}
    if not usable:
        what = f"{len(seen)} marker(s) seen, none in {options.marker_min_views} or more views" if seen \
            else f"no {options.marker_dictionary} marker found in {len(views)} views"
        return None, f"marker: {what}"
    corners3d, residuals = {}, []
    for mid, obs in usable.items():
        pts = []
        for c in range(4):
            x, res, normal = triangulate([(view, corners[c]) for view, corners in obs])
            pts.append((x, normal))
            residuals.append(res)
        corners3d[mid] = pts
    res = np.concatenate(residuals)
    dof = max(len(res) - 3 * len(residuals), 1)
    sigma_px = max(math.sqrt(float(res @ res) / dof), options.marker_min_corner_px)
    sizes, variances, detail = [], [], []
    for mid, pts in sorted(corners3d.items()):
        covs = [sigma_px ** 2 * np.linalg.inv(n) for _, n in pts]
        edges, edge_vars = [], []
        for a in range(4):
            b = (a + 1) % 4
            d = pts[b][0] - pts[a][0]
            length = float(np.linalg.norm(d))
            u = d / length
            edges.append(length)
            edge_vars.append(float(u @ (covs[a] + covs[b]) @ u))
        size = float(np.mean(edges))
        # Each corner sits on two edges, so the four edges' errors are not independent: twice the
        # variance of a mean of independent edges bounds it.
        var = 2.0 * float(np.sum(edge_vars)) / 16.0
        sizes.append(size)
        variances.append(var)
        detail.append({"id": int(mid), "views": len(usable[mid]), "edge_sfm": round(size, 9),
                       "edge_se_sfm": round(math.sqrt(var), 9)})
    w = 1.0 / np.array(variances)
    size = float(np.sum(w * np.array(sizes)) / np.sum(w))
    rel_measure = math.sqrt(1.0 / float(np.sum(w))) / size
    rel_print = options.marker_size_sigma_m / marker_size_m
    factor = marker_size_m / size
    return ScaleCue("marker", factor, math.sqrt(rel_measure ** 2 + rel_print ** 2),
                    {"markers": detail, "corner_sigma_px": round(sigma_px, 4),
                     "dictionary": options.marker_dictionary}), ""
