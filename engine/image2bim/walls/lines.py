"""Wall faces from the masks' floor and ceiling lines: the views' pieces (``boundaries.py``) combined.

``boundary_walls`` turns the straight pieces of every view into wall faces:

1. plan directions: the given ones (the point-based faces'), and the pieces' own square frame where
   no given one lies within ``snap_angle_deg`` (their normals' angles folded modulo 90 degrees, the
   peak of the weighted histogram refined by a circular mean over the pieces within
   ``snap_angle_deg``); a piece within ``snap_angle_deg`` of a direction
   is turned onto it and its offset refitted (weighted by each contact's plan error); pieces off every
   direction are dropped (a mask error, or a wall too oblique to tell from a kink);
2. pieces on one direction with their cameras on the same side are one face when their offsets chain
   within ``boundary_merge_m``; a face is split where its pieces leave a gap longer than ``boundary_max_gap_m``;
3. per face: each view's offset (its pieces' weighted mean), views more than ``boundary_merge_m`` off
   the weighted median set aside; the face's offset is the views' weighted mean and its standard
   error the spread of the views' offsets over the square root of their number (a view's pose error
   moves all its contacts alike, so the contacts of one view are one observation), at least the
   scatter within the views and ``boundary_min_se_m``; the extent spans the kept pieces;
4. the head: every ceiling contact's ray meets the first face ahead of it (within its extent); the
   heights where they meet give that face's top (median, "ceiling_line"); their median over all faces
   is the ceiling plane, onto which the ceiling pieces are then lifted as plan lines too, so a wall
   whose foot is hidden along its whole length is still found from its head. Where no face has a
   clean ceiling contact, or one face none, the contacts across closed seams (``boundaries``) stand
   in for the heights, never for plan lines. A face without ceiling
   contacts takes the ceiling plane (the cloud's ceiling points when no line gave it, "ceiling"), else
   the highest wall pixels seen on it (the image's top row: a lower bound, "wall_top").

Faces seen in fewer than ``boundary_min_views`` views are dropped with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..artifacts.walls import Wall
from ..geometry.camera import View, pixel_rays
from ..geometry.robust import weighted_median
from ..options import WallOptions
from .boundaries import Piece, fit_piece, lift
from .layout import direction_gap, mean_axis


@dataclass
class Face:
    """Pieces of one wall face: normal ``n`` (toward the cameras), offset ``rho`` and its error, metres."""

    n: np.ndarray
    rho: float
    se: float
    lo: float
    hi: float
    pieces: list[Piece]

    @property
    def u(self) -> np.ndarray:
        return np.array([self.n[1], -self.n[0]])

    @property
    def views(self) -> set[int]:
        return {p.view for p in self.pieces}

    @property
    def count(self) -> int:
        return int(sum(len(p.xy) for p in self.pieces))


def plan_directions(pieces: list[Piece], options: WallOptions) -> list[float]:
    """The two square directions (degrees modulo 180) the pieces' normals gather on."""
    ang = np.array([p.angle_deg for p in pieces])
    w = np.array([len(p.xy) for p in pieces], float)
    folded = np.radians(4.0 * ang)  # period 90 degrees becomes 360
    hist, edges = np.histogram(np.angle(np.exp(1j * folded)), bins=180, range=(-math.pi, math.pi), weights=w)
    smooth = sum(k * np.roll(hist, s) for k, s in zip((1.0, 2.0, 3.0, 2.0, 1.0), range(-2, 3)))
    peak = 0.5 * (edges[np.argmax(smooth)] + edges[np.argmax(smooth) + 1])
    near = np.abs(np.angle(np.exp(1j * (folded - peak)))) <= math.radians(4.0 * options.snap_angle_deg)
    theta = math.degrees(np.angle((w[near] * np.exp(1j * folded[near])).sum())) / 4.0 if near.any() else 0.0
    return [theta % 180.0, (theta + 90.0) % 180.0]


def oblique_directions(pieces: list[Piece], directions: list[float], options: WallOptions) -> list[float]:
    """Directions (degrees modulo 180) of the pieces off every one of ``directions`` by more than
    ``snap_angle_deg``: clusters within that of the piece with the most contacts, each its pieces'
    mean weighted by their contacts, where they come from ``boundary_oblique_min_views`` views or
    more and one of them is at least twice ``corner_snap_m`` long: a shorter slanted run lies within a corner's reach at both
    ends. The floor lines rounding a house's corners gave such runs, 0.5-0.9 m, 5-16 degrees off,
    one or two views to an angle.
    The points' oblique faces need ``oblique_min_points``; an angled room's slanted wall, its points
    too few on seed 0 (under 250), was dropped, and the masks' floor lines along it in 9 views went
    unread for want of its direction: the room open, IoU 0."""
    tol = options.snap_angle_deg
    off = [p for p in pieces if all(direction_gap(p.angle_deg, d) > tol for d in directions)]
    off.sort(key=lambda p: -len(p.xy))
    found: list[float] = []
    while off:
        seed = off[0].angle_deg
        near = [p for p in off if direction_gap(p.angle_deg, seed) <= tol]
        off = [p for p in off if direction_gap(p.angle_deg, seed) > tol]
        longest = max(hi - lo for lo, hi in (p.extent() for p in near))
        if len({p.view for p in near}) < options.boundary_oblique_min_views or longest < 2.0 * options.corner_snap_m:
            continue
        mean = mean_axis([p.angle_deg for p in near], [len(p.xy) for p in near])
        if all(direction_gap(mean, d) > tol for d in directions + found):
            found.append(mean)
    return found


def snapped(p: Piece, direction_deg: float) -> Piece:
    """The piece turned onto a plan direction, its offset the weighted mean along the fixed normal."""
    n = np.array([math.cos(math.radians(direction_deg)), math.sin(math.radians(direction_deg))])
    n = n if n @ p.n >= 0 else -n
    w = p.weights
    return Piece(p.view, p.kind, p.xy, p.sigma, n, float(w @ (p.xy @ n) / w.sum()), p.camera_xy)


def group_faces(pieces: list[Piece], directions: list[float], options: WallOptions) -> tuple[list[Face], list[dict]]:
    """Steps 1-3 of the module docstring: faces from the pieces on ``directions``, and what was dropped."""
    dropped = []
    on: dict[tuple[int, int], list[Piece]] = {}
    for p in pieces:
        k = min(range(len(directions)), key=lambda i: direction_gap(p.angle_deg, directions[i]))
        if direction_gap(p.angle_deg, directions[k]) > options.snap_angle_deg:
            continue
        s = snapped(p, directions[k])
        ref = np.array([math.cos(math.radians(directions[k])), math.sin(math.radians(directions[k]))])
        on.setdefault((k, int(np.sign(ref @ s.n))), []).append(s)
    faces = []
    for group in on.values():
        group.sort(key=lambda p: p.rho)
        chains, cur = [], [group[0]]
        for p in group[1:]:
            if p.rho - cur[-1].rho <= options.boundary_merge_m:
                cur.append(p)
            else:
                chains.append(cur)
                cur = [p]
        chains.append(cur)
        for chain in chains:
            for part in _split_along(chain, options.boundary_max_gap_m):
                face = _face(part, options)
                if face is None:
                    continue
                if len(face.views) < options.boundary_min_views:
                    a, b = face.n * face.rho + face.lo * face.u, face.n * face.rho + face.hi * face.u
                    dropped.append({"start": [round(float(v), 4) for v in a], "end": [round(float(v), 4) for v in b],
                                    "reason": f"floor or ceiling line seen in {len(face.views)} view(s), fewer than "
                                              f"boundary_min_views ({options.boundary_min_views})"})
                    continue
                faces.append(face)
    return faces, dropped


def _split_along(chain: list[Piece], max_gap: float) -> list[list[Piece]]:
    u = chain[0].u
    spans = sorted(((*p.extent(u), i) for i, p in enumerate(chain)))
    parts, cur, reach = [], [], -math.inf
    for lo, hi, i in spans:
        if cur and lo - reach > max_gap:
            parts.append(cur)
            cur = []
        cur.append(chain[i])
        reach = max(reach, hi)
    return parts + [cur]


def _face(pieces: list[Piece], options: WallOptions) -> Face | None:
    n = pieces[0].n
    per_view: dict[int, list[Piece]] = {}
    for p in pieces:
        per_view.setdefault(p.view, []).append(p)
    offs, wts, scatter = [], [], []
    for ps in per_view.values():
        d = np.concatenate([p.xy @ n for p in ps])
        w = np.concatenate([p.weights for p in ps])
        o = float(w @ d / w.sum())
        offs.append(o)
        wts.append(float(len(d)))
        scatter.append(math.sqrt(float(w @ (d - o) ** 2 / w.sum()) / max(len(d) - 1, 1)))
    offs, wts, scatter = np.array(offs), np.array(wts), np.array(scatter)
    median = weighted_median(offs, wts)
    keep = np.abs(offs - median) <= options.boundary_merge_m
    views = [v for v, k in zip(per_view, keep) if k]
    if not views:
        return None
    o, w = offs[keep], wts[keep]
    rho = float(w @ o / w.sum())
    m = len(o)
    spread = math.sqrt(float(w @ (o - rho) ** 2 / w.sum()) / (m - 1)) if m > 1 else 0.0
    se = max(spread, float(np.sqrt(np.mean(scatter[keep] ** 2) / m)), options.boundary_min_se_m)
    kept = [p for v in views for p in per_view[v]]
    u = np.array([n[1], -n[0]])
    lo = min(p.extent(u)[0] for p in kept)
    hi = max(p.extent(u)[1] for p in kept)
    return Face(n, rho, se, lo, hi, kept)


def face_hits(faces: list[Face], views: list[View], pixels_of: dict[int, list[np.ndarray]],
              margin: float) -> list[list[tuple[int, np.ndarray]]]:
    """Per face, ``(view index, z (k,))`` where the rays of each view's pixels first meet it (within its
    extent plus ``margin``), metres."""
    out: list[list] = [[] for _ in faces]
    for vi, parts in pixels_of.items():
        if not parts or not faces:
            continue
        px = np.concatenate(parts)
        o, d = pixel_rays(views[vi].intrinsics, views[vi].pose, px)
        # A ray meets the nearest face within its extent; only a ray that meets none takes the nearest
        # within the margin. Else a ray that passes a free end (a reentrant corner of an L-shaped
        # room) into the space beyond was counted on that face, low: an L-room's inner wall took its
        # head from the far wall's ceiling line, 0.70 m below its own.
        best_t = np.full(len(px), np.inf)
        best_f = np.full(len(px), -1)
        near_t = np.full(len(px), np.inf)
        near_f = np.full(len(px), -1)
        for fi, f in enumerate(faces):
            den = d[:, :2] @ f.n
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (f.rho - o[:, :2] @ f.n) / den
            s = (o[:, :2] + t[:, None] * d[:, :2]) @ f.u
            ahead = np.isfinite(t) & (t > 0) & (den < 0)
            within = ahead & (s >= f.lo) & (s <= f.hi) & (t < best_t)
            best_t[within], best_f[within] = t[within], fi
            beside = ahead & (s >= f.lo - margin) & (s <= f.hi + margin) & (t < near_t)
            near_t[beside], near_f[beside] = t[beside], fi
        none = best_f < 0
        best_t[none], best_f[none] = near_t[none], near_f[none]
        for fi in np.unique(best_f[best_f >= 0]):
            sel = best_f == fi
            out[int(fi)].append((vi, o[sel, 2] + best_t[sel] * d[sel, 2]))
    return out


def boundary_walls(pieces: list[Piece], heads: dict, views: list[View], floor_z: float,
                   ceiling_points_z: float | None, directions: list[float] | None,
                   options: WallOptions, occluders_on_foot: bool = False) -> tuple[list[Wall], list[dict], dict]:
    """Wall faces (``Wall``, normal toward the cameras, ``sources``, ``views``, ``offset_se``) from the
    floor pieces and the heads of every view, the faces dropped, and counts (module docstring).

    ``occluders_on_foot``: the masks give the floor and what stands on it one label (a palette without
    a floor class), so a box's top edge against a wall is read as a foot too; pieces behind a face
    seen in more views are then dropped first (``in_front``)."""
    counts = {"floor_pieces": len(pieces), "ceiling_pieces": 0, "faces": 0, "ceiling_z": None}
    if not pieces:
        return [], [], counts
    # The point faces' directions, and the pieces' own square frame where none of them is near: a blank
    # room whose one wall had points (by its door) left the masks' walls across it no direction, and
    # the room open (IoU 0).
    dirs = list(directions or [])
    dirs += [d for d in plan_directions(pieces, options)
             if all(direction_gap(d, g) > options.snap_angle_deg for g in dirs)]
    dirs += oblique_directions(pieces, dirs, options)
    faces, dropped = group_faces(pieces, dirs, options)
    if occluders_on_foot:
        kept = in_front(faces)
        counts["behind_walls"] = len(pieces) - len(kept)
        if len(kept) < len(pieces):
            faces, dropped = group_faces(kept, dirs, options)
    ceiling = {vi: h.get("ceiling", []) for vi, h in heads.items()}
    margin = options.corner_snap_m
    hits = face_hits(faces, views, ceiling, margin)
    seamed = {vi: h.get("ceiling_seams", []) for vi, h in heads.items()}

    def across_seams(faces):
        return face_hits(faces, views, seamed, margin) if any(seamed.values()) else [[] for _ in faces]

    seam_hits = across_seams(faces)
    all_z = _heights(hits)
    if len(all_z) < options.boundary_min_pixels:
        all_z = _heights(seam_hits)
    ceiling_z = float(np.median(all_z)) if len(all_z) >= options.boundary_min_pixels else ceiling_points_z
    if ceiling_z is not None and ceiling_z > floor_z and any(ceiling.values()):
        lifted = []
        for vi, parts in ceiling.items():
            for part in parts:
                xy, sigma = lift(views[vi], part, ceiling_z, options)
                if len(xy) >= options.boundary_min_pixels:
                    p = fit_piece(vi, views[vi], "ceiling", xy, sigma)
                    lifted += [p] if p is not None else []
        counts["ceiling_pieces"] = len(lifted)
        if lifted:
            faces, dropped = group_faces(pieces + lifted, dirs, options)
            hits = face_hits(faces, views, ceiling, margin)
            seam_hits = across_seams(faces)
    tops = face_hits(faces, views, {vi: h.get("wall_top", []) for vi, h in heads.items()}, margin)
    walls = []
    for f, fh, sh, th in zip(faces, hits, seam_hits, tops):
        z = _heights([fh])
        if len(z) < options.boundary_min_pixels:  # no clean edge under the ceiling: across its seams
            z, fh = _heights([sh]), sh
        if len(z) >= options.boundary_min_pixels:
            top, height_from = float(np.median(z)), "ceiling_line"
        elif ceiling_z is not None:
            top, height_from = ceiling_z, "ceiling"
        elif th:
            top, height_from = float(max(np.median(zz) for _, zz in th)), "wall_top"
        else:
            top, height_from = floor_z + options.min_wall_height_m, "wall_top"
        if top - floor_z < options.min_wall_height_m:
            continue
        kinds = {p.kind for p in f.pieces}
        sources = tuple(s for s, k in (("floor_line", "floor"), ("ceiling_line", "ceiling")) if k in kinds)
        if height_from == "ceiling_line" and "ceiling_line" not in sources:
            sources += ("ceiling_line",)
        seen = f.views | {vi for vi, _ in fh}
        a, b = f.n * f.rho + f.lo * f.u, f.n * f.rho + f.hi * f.u
        support = min(1.0, len(seen) / max(2 * options.boundary_min_views, 1))
        walls.append(Wall("", (float(a[0]), float(a[1])), (float(b[0]), float(b[1])),
                          (float(f.n[0]), float(f.n[1])), float(floor_z), float(top - floor_z), float(support),
                          f.count, (float(f.n[0]), float(f.n[1]), 0.0, -float(f.rho)), None, sources, len(seen),
                          float(f.se), height_from))
    counts.update(faces=len(walls), ceiling_z=None if ceiling_z is None else round(float(ceiling_z), 4))
    return walls, dropped, counts


def in_front(faces: list[Face]) -> list[Piece]:
    """The faces' pieces that no face seen in more views stands in front of: the ray from a piece's
    camera to its middle does not cross such a face within its extent before it.

    A box against a wall, read as the wall's foot because box and floor share a label, lifts onto the
    floor behind that wall (the ray over the box's top meets the floor only beyond the wall's foot):
    its view, and the few beside it, see it through the wall that every other view finds. Seed 131's
    palette plain room had 6 such faces outside its 4 walls; one chained onto the fourth wall's line
    and had it dropped for crossing another.
    """
    kept = []
    for f in faces:
        stronger = [g for g in faces if g is not f and len(g.views) > len(f.views)]
        for p in f.pieces:
            c = p.camera_xy
            d = np.average(p.xy, axis=0, weights=p.weights) - c
            if not any(_crosses(g, c, d) for g in stronger):
                kept.append(p)
    return kept


def _crosses(g: Face, c: np.ndarray, d: np.ndarray) -> bool:
    """Whether the plan segment c -> c + d crosses face ``g``'s line within its extent, short of its end."""
    across = float(g.n @ d)
    if abs(across) < 1e-12:
        return False
    t = (g.rho - float(g.n @ c)) / across
    return 0.0 < t < 1.0 and g.lo <= float(g.u @ (c + t * d)) <= g.hi and (1.0 - t) * np.linalg.norm(d) > 1e-6


def _heights(hits: list[list[tuple[int, np.ndarray]]]) -> np.ndarray:
    """All the heights of ``face_hits``' answer (or of some faces' part of it), one array."""
    return np.concatenate([z for fh in hits for _, z in fh]) if any(hits) else np.zeros(0)


def sky_tops(walls: list[Wall], views: list[View], heads: dict, options: WallOptions,
             lower_bounds: bool = False) -> list[Wall]:
    """Each wall whose top came from its points (``height_from`` "points": no ceiling beside it), and
    with ``lower_bounds`` each whose top is one ("wall_top": the highest wall pixels seen, under a
    ceiling that masks without a ceiling class call background), raised to its top edge against the
    background in the masks; the others as they are. A lower bound is raised on what one view shows,
    as a ceiling line raises it, and never lowered.

    The rays to a view's wall pixels that have background above them ("sky" contacts) meet the wall's
    face plane at its top edge; a view gives the median height of its hits on the face (its pose error
    moves them alike), the edge is the median over the views. A wall is raised to it; it is lowered to
    it only when ``sky_lower_min_views`` views see the edge: in a few views a lower edge is an
    occluder in front of the wall (a tree, a sign), but a wall's points above the edge that many
    views agree on are mislabelled (3-6 cm above the true top on the synthetic facade and house).

    Only the views that look up at the edge are used when ``sky_min_views`` of them see it: a view
    from above sees the wall's top surface too, so its edge against the background is the top's far
    side, and its ray meets the face plane higher than the top by the wall's thickness times the
    tangent of its downward angle (1-2 cm too high on the synthetic house with its 0.3 m walls).
    """
    if not options.sky_tops:
        return walls
    raised = ("points", "wall_top") if lower_bounds else ("points",)
    todo = [i for i, w in enumerate(walls) if w.height_from in raised]
    faces = []
    for i in todo:
        w = walls[i]
        n = np.array(w.normal, float)
        face = Face(n, float(n @ np.array(w.start, float)), 0.0, 0.0, 0.0, [])
        face.lo, face.hi = sorted(float(np.array(p, float) @ face.u) for p in (w.start, w.end))
        faces.append(face)
    hits = face_hits(faces, views, {vi: h.get("sky", []) for vi, h in heads.items()}, 0.0)
    out = list(walls)
    for i, fh in zip(todo, hits):
        # A ray goes up exactly when it meets the face above its camera.
        up = [(vi, z[z > views[vi].pose.center[2]]) for vi, z in fh]
        least = options.sky_min_views if walls[i].height_from == "points" else 1
        per_view = [float(np.median(z)) for _, z in up if len(z) >= options.boundary_min_pixels]
        if len(per_view) < least:
            per_view = [float(np.median(z)) for _, z in fh if len(z) >= options.boundary_min_pixels]
        if len(per_view) < least:
            continue
        edge, w = float(np.median(per_view)), walls[i]
        lowers = w.height_from == "points" and len(per_view) >= options.sky_lower_min_views
        if edge > w.base_z + w.height or (lowers and edge > w.base_z):
            out[i] = replace(w, height=edge - w.base_z, height_from="sky")
    return out
