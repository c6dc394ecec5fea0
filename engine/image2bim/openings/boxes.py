"""An opening as a box in its host wall's coordinates, and its entry in ``openings.json``."""

from __future__ import annotations

import numpy as np

from ..labels import DOOR, WINDOW
from ..options import OpeningOptions
from .wall_face import WallFace

KINDS = {WINDOW: "window", DOOR: "door"}
ID_PREFIX = {"window": "win", "door": "door"}


def box_entry(kind: str, wall: WallFace, u0: float, u1: float, z0: float, z1: float,
               depth: float | None, confidence: float, **extra) -> dict:
    centre = wall.to_world(0.5 * (u0 + u1), 0.5 * (z0 + z1), -0.5 * depth if depth else 0.0)
    entry = {"kind": kind, "host_wall_id": wall.id, "center": rounded(centre), "width": rounded(u1 - u0),
             "height": rounded(z1 - z0)}
    if depth:
        entry["depth"] = rounded(depth)
    entry.update({"confidence": rounded(min(max(confidence, 0.0), 1.0)), "u_range": rounded([u0, u1]),
                  "z_range": rounded([z0, z1]), **extra})
    return entry


def on_floor(entry: dict, wall: WallFace, options: OpeningOptions) -> dict:
    """A door ``entry`` standing on the floor with its foot on its ``wall``'s base; any other entry
    as it is. A door stands on the floor when its lower edge lies below the base or above it by at
    most ``door_foot_px`` of its pixels (``pixel_m``, when it has one) or ``door_foot_fraction`` of
    its height over the base: what the masks show of a door's foot is eaten into by noise and by
    the floor's own mask, or is its leaf's foot set back behind the face, and a modeller's door sits
    on the floor."""
    if entry.get("kind") != "door":
        return entry
    z0, z1 = entry["z_range"]
    base = wall.base_z
    reach = max(options.door_foot_px * float(entry.get("pixel_m") or 0.0), options.door_foot_fraction * (z1 - base))
    if z0 == base or z0 - base > reach or z1 <= base:
        return entry
    centre = list(entry["center"])
    centre[2] += 0.5 * (base - z0)  # world z is up: the middle moves by half the foot's move
    return {**entry, "center": rounded(centre), "height": rounded(z1 - base), "z_range": rounded([base, z1])}


def rounded(x, nd: int = 4):
    if isinstance(x, (list, tuple, np.ndarray)):
        return [round(float(v), nd) for v in x]
    return round(float(x), nd)


def recess_depth(n: np.ndarray, options: OpeningOptions) -> float | None:
    """Recess behind the face from the points' signed distances n (metres, + toward the cameras)."""
    deepest = raw_recess(n, options)
    return deepest if deepest >= options.min_depth_m else None


def raw_recess(n: np.ndarray, options: OpeningOptions) -> float:
    """Minus the ``depth_percentile`` of the signed distances ``n`` (metres): how far behind the face
    the opening's points reach, however shallow."""
    return -float(np.percentile(n, options.depth_percentile))


def pooled_depths(own: list[tuple[int, float | None]], options: OpeningOptions) -> list[float | None]:
    """The depths of one wall's openings of one kind (metres, None: unmeasured) from ``own``: per
    opening, its count of labelled points inside it and their raw recess (``raw_recess``; None with
    no point).

    The wall's recess is the median of the openings' own with ``min_depth_points`` or more, when at
    least ``wall_depth_min_openings`` have them; each opening's depth is then its own recess and the
    wall's weighed n : k (k = ``min_depth_points``), so an opening with no point of its own takes
    the wall's. A cut at ``min_depth_points`` alone measured 16 windows of a noisy facade in one
    seed's run and not the other (12 cm recesses, reported or not), and one with few points moved
    by 6 cm between them. Without such a wall recess, or with ``wall_depth_prior`` off, an opening
    with ``min_depth_points`` of its own keeps their recess and the others have none. A depth under
    ``min_depth_m`` is none (flush)."""
    k = options.min_depth_points
    enough = [d for n, d in own if n >= k and d is not None]
    prior = options.wall_depth_prior and len(enough) >= max(options.wall_depth_min_openings, 1)
    wall = float(np.median(enough)) if prior else None
    out = []
    for n, d in own:
        if prior:
            depth = (n * d + k * wall) / (n + k) if d is not None and n > 0 else wall
        else:
            depth = d if n >= k else None
        out.append(depth if depth is not None and depth >= options.min_depth_m else None)
    return out


def far_reason(dist: float, options: OpeningOptions) -> str:
    if not np.isfinite(dist):
        return "within no wall's extent"
    return f"{dist:.2f} m from the nearest wall face (max_host_distance_m {options.max_host_distance_m})"
