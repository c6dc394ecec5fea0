"""Where the label masks meet the floor and the ceiling: straight pieces of wall foot and head per view.

Blank walls give SfM no points, but every view shows where a wall meets the floor (and the ceiling).
``view_pieces`` reads each registered view's label mask and finds its *contacts*: pairs of
neighbouring pixels, a wall pixel above a floor pixel (a ceiling pixel above a wall pixel), "above"
meaning along the image's up direction at that pixel (world z projected, so a rolled camera works),
within ``boundary_max_tilt_deg``. A contact with any other label within ``boundary_clear_px`` (a
box, a door, background) is an occlusion edge, not a contact, and is left out, as is one at the
image border. The contact lies on the edge between the two pixel centres (pixel centres at +0.5).
A view with no ceiling contact may have its ceiling and walls apart by a seam of background no wider
than ``boundary_seam_share`` of the image (detectors' masks leave such gaps): the contacts across it,
once it is split between them (``geometry.contacts.close_seams``), give the heads' heights when no
clean contact does (``_seam_contacts``).

A line on the floor is a line in the image, so each connected run of contacts is split where it
leaves its chord by more than ``boundary_split_px`` (Douglas-Peucker): the kinks are the room's
corners. Each straight piece of at least ``boundary_min_pixels`` contacts is back-projected onto
the floor plane (ceiling plane) in the world frame and fitted as a plan line, each contact weighted
by its plan error: a pixel's error ``boundary_pixel_sigma_px`` grows along the ray as
``(D^2 + h^2) / (h f)`` for a plan range D and a height h above (below) the camera.

``Piece``: one view's straight piece, its plan points (metres, world frame, z up), their errors, the
fitted normal (toward the camera), offset and extent. The heads of the walls are read on the fitted
walls' planes (``lines.py``). The contacts and their runs are ``geometry/contacts.py``'s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..artifacts.masks import read_view_masks
from ..geometry.camera import View, level_hits
from ..geometry.contacts import LabelEdges, close_seams, contact_pixels, runs
from ..labels import BACKGROUND, CEILING, FLOOR, WALL
from ..options import WallOptions

#: Kinds of contact: (label above, label below) along the image's up direction.
KINDS = {"floor": (WALL, FLOOR), "ceiling": (CEILING, WALL), "wall_top": (None, WALL), "sky": (BACKGROUND, WALL)}
#: Which way the ray to a contact must go for it to be that contact: a wall's foot is seen from above
#: it (down), its head under a ceiling from below (up). A drone over a flat roof sees the roof meet
#: the parapet's inner face from above: no wall head, and no wall there (it made a false wall 19 cm
#: inside the facade of the synthetic house and raised every wall's top by 7-18 cm).
LOOKING = {"floor": -1, "ceiling": 1, "wall_top": 0, "sky": 0}


@dataclass(frozen=True)
class Piece:
    """One straight run of contacts in one view, back-projected onto a level plane.

    ``xy`` (n, 2) plan points, metres, world frame; ``sigma`` (n,) their plan errors, metres;
    ``n`` (2,) unit normal of the fitted line toward the camera; ``rho`` its offset (n . xy = rho);
    ``lo``/``hi`` the extent along ``u`` = (n_y, -n_x) (so n is on the left of u).
    """

    view: int
    kind: str
    xy: np.ndarray
    sigma: np.ndarray
    n: np.ndarray
    rho: float
    camera_xy: np.ndarray

    @property
    def u(self) -> np.ndarray:
        return np.array([self.n[1], -self.n[0]])

    @property
    def weights(self) -> np.ndarray:
        return 1.0 / self.sigma ** 2

    def extent(self, u: np.ndarray | None = None) -> tuple[float, float]:
        s = self.xy @ (self.u if u is None else u)
        return float(s.min()), float(s.max())

    @property
    def angle_deg(self) -> float:
        """Direction of the normal modulo 180 degrees."""
        return float(np.degrees(np.arctan2(self.n[1], self.n[0])) % 180.0)


def lift(view: View, pixels: np.ndarray, z: float, options: WallOptions) -> tuple[np.ndarray, np.ndarray]:
    """Contacts (n, 2 pixels) onto the level plane at height ``z``: plan points (m, 2) and their errors
    (m,), metres; contacts whose ray misses the plane ahead, or lands beyond ``boundary_max_range_m``,
    are left out."""
    hits, t = level_hits(view.intrinsics, view.pose, pixels, z)
    dh = np.full(len(t), z - float(view.pose.center[2]))
    ok = np.isfinite(t) & (t > 0) & (np.abs(dh) > 1e-9)
    xy = hits[ok]
    rng = np.linalg.norm(xy - view.pose.center[:2], axis=1)
    near = rng <= options.boundary_max_range_m
    f = 0.5 * (view.intrinsics.fx + view.intrinsics.fy)
    sigma = (rng ** 2 + dh[ok] ** 2) / (np.abs(dh[ok]) * f) * options.boundary_pixel_sigma_px
    return xy[near], np.maximum(sigma[near], 1e-6)


def fit_piece(view_index: int, view: View, kind: str, xy: np.ndarray, sigma: np.ndarray) -> Piece | None:
    """The weighted total-least-squares plan line of one piece's points, normal toward the camera."""
    if len(xy) < 2:
        return None
    w = 1.0 / sigma ** 2
    mean = (w[:, None] * xy).sum(axis=0) / w.sum()
    c = xy - mean
    cov = (w[:, None, None] * c[:, :, None] * c[:, None, :]).sum(axis=0) / w.sum()
    evals, evecs = np.linalg.eigh(cov)
    n = evecs[:, 0]
    cam = view.pose.center[:2]
    if (cam - mean) @ n < 0:
        n = -n
    return Piece(view_index, kind, xy, sigma, n, float(n @ mean), cam)


def _seam_contacts(mask: np.ndarray, view: View, options: WallOptions) -> list[np.ndarray]:
    """The view's ceiling pieces (pixel arrays) once its thin background seams between ceiling and wall
    are closed (``close_seams``); [] when it has none.

    A fallback, for the head's height only (``lines.boundary_walls``): a seam's contact sits in its
    middle, and the true edge may lie anywhere in it. Closing the wall-floor seams as well moved a
    plain room's floor lines under mask noise 0.2 (IoU 0.998 -> 0.987), even with their contacts'
    error grown by half the seam's width: the noise shrinks the wall's mask, so the true edge lay on
    one side of every seam; using the head's seams beside its clean contacts moved the rooms' walls
    and tops the same way (IoU 1.000 -> 0.998 on three rooms). A wall's foot shows in many views,
    enough of them with a clean edge; a room's ceiling in few, and without its contacts the wall's top
    falls back to a lower bound (up to 0.30 m short)."""
    width = options.boundary_seam_share * min(mask.shape)
    closed, widths = close_seams(mask, width, BACKGROUND, ((CEILING, WALL),))
    if not widths.any():
        return []
    pixels, marks = contact_pixels(closed, view, CEILING, WALL, options.boundary_clear_px,
                                   options.boundary_max_tilt_deg, LOOKING["ceiling"])
    return [pixels[i] for i in runs(pixels, marks, view, options.boundary_split_px)
            if len(i) >= options.boundary_min_pixels]


def view_pieces(ws, views: list[View], floor_z: float, options: WallOptions,
                sky: bool = True, foot: int = FLOOR) -> tuple[list[Piece], dict]:
    """Every view's straight floor-contact pieces (``Piece``, on the plane z = ``floor_z``), and per
    view index the ceiling contacts and the top-row wall pixels (pixel arrays) for ``lines.py``.

    Returns ``(pieces, heads)`` with ``heads[vi] = {"ceiling": [pixel arrays per piece],
    "ceiling_seams": [the same across closed seams, when the view has no ceiling piece], "wall_top":
    [pixels], "sky": [pixels]}`` (sky: wall pixels under background, the top edge of an exterior
    wall; not looked for with ``sky`` False); views without a mask are skipped.
    """
    pieces, heads = [], {}
    kinds = {k: v for k, v in KINDS.items() if sky or k != "sky"}
    kinds["floor"] = (WALL, foot)
    for vi, (view, mask) in enumerate(zip(views, read_view_masks(ws, views))):
        if mask is None:
            continue
        heads[vi] = {}
        edges = LabelEdges(mask)
        for kind, (upper, lower) in kinds.items():
            pixels, marks = contact_pixels(mask, view, upper, lower, options.boundary_clear_px,
                                           options.boundary_max_tilt_deg, LOOKING[kind], edges)
            if kind in ("wall_top", "sky"):
                heads[vi][kind] = [pixels] if len(pixels) else []
                continue
            parts = [pixels[i] for i in runs(pixels, marks, view, options.boundary_split_px)
                     if len(i) >= options.boundary_min_pixels]
            if kind == "ceiling":
                heads[vi][kind] = parts
                heads[vi]["ceiling_seams"] = [] if parts else _seam_contacts(mask, view, options)
                continue
            for part in parts:
                xy, sigma = lift(view, part, floor_z, options)
                if len(xy) >= options.boundary_min_pixels:
                    piece = fit_piece(vi, view, kind, xy, sigma)
                    if piece is not None:
                        pieces.append(piece)
    return pieces, heads
