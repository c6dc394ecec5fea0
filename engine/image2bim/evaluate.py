"""The paper's metrics of a predicted bim.json against the true one (section 3.4.2, Tables 2, 4, 6).

``evaluate(pred, gt)`` takes two bim.json documents (dicts, metres, z up) and returns an
``EvaluationResult``; ``evaluate_files`` reads them first; ``format_table`` prints the paper-like
table; ``check_targets`` lists the issue's targets a result misses. The command is
``image2bim evaluate PRED GT [--json] [--targets interior|exterior]``.

How it measures:

1. **Rigid plan fit.** The prediction lives in its own frame, so it is moved onto the truth by a
   rotation about z and a shift in the plan, never a scale (a scale error must count). Starting
   rotations: the 4 that align the dominant wall directions and the 2 that align the principal axes
   of the walls (plus none); from each, ICP between points sampled along the face lines (paired
   only where the wall normals agree; point-to-line steps) refines the motion. The start whose result
   has the smallest symmetric wall distance plus opening-centre distance wins (the openings break
   the symmetry of a rectangular room). Heights: the base levels are aligned, the z offset is the
   true median ``base_z`` minus the predicted one.
2. **Footprint** (spatial fidelity): the area enclosed by the face lines
   (``image2bim.geometry.plan.footprint``: interior rooms give the floor area inside the inner
   faces, exterior blocks the area inside the outer faces). Predicted, true and shared area, with
   precision = shared / predicted, recall = shared / true, F1 and IoU = shared / union. The shared
   area is counted on a 1 cm grid of cell centres; the two areas are exact polygon areas.
3. **Perimeter** (geometric precision): the length of the footprint's outline; error = predicted
   minus true, accuracy = 100 * (1 - |error| / true) (the paper: 100.38 vs 100.32 m is 99.94 %).
4. **Windows and doors** (semantic accuracy): a predicted opening matches a true one of the same
   kind only when its host wall corresponds to the true host (same direction and side, within
   0.3 m, overlapping along the wall) and its centre is within 0.5 m; pairs are chosen by the
   Hungarian method on centre distance. Found, missed and false per kind. For each match: the
   centre error in the true host wall's frame (along the wall, vertical, and perpendicular to it,
   reported apart since only the first two place the opening in Revit) and the width and height
   errors (predicted minus true).
5. **Walls**: matched one to one by overlap; height error mean and max of |predicted - true|.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
import math

import numpy as np

from .errors import InputError
from .geometry import plan
from .options import EvaluateOptions

KINDS = ("windows", "doors")


# --- results ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Fit:
    """Rigid plan motion taking the prediction onto the truth: ``x_true = R @ x_pred + shift``."""

    angle_deg: float
    """Rotation about z, degrees, counter-clockwise seen from above."""
    shift_m: tuple[float, float]
    """Plan shift applied after the rotation, metres."""
    z_offset_m: float
    """Added to predicted heights: true median base_z minus predicted median base_z, metres."""
    wall_distance_m: float | None
    """Mean symmetric distance between the fitted face lines' sample points, metres (None: no walls)."""

    @property
    def rotation(self) -> np.ndarray:
        return plan.rotation_2d(math.radians(self.angle_deg))

    def apply(self, xy: np.ndarray) -> np.ndarray:
        """(n, 2) predicted plan points, metres -> true frame."""
        return np.asarray(xy, float).reshape(-1, 2) @ self.rotation.T + np.asarray(self.shift_m)


@dataclass(frozen=True)
class AreaMetrics:
    """Table 6: footprint areas (m^2) and overlap ratios; ratios are None without a true footprint."""

    predicted_m2: float
    true_m2: float
    shared_m2: float
    precision: float | None
    recall: float | None
    f1: float | None
    iou: float | None
    predicted_closed: bool
    """False when the predicted face lines enclose nothing."""


@dataclass(frozen=True)
class PerimeterMetrics:
    """Table 4: outline lengths, metres; error = predicted - true."""

    predicted_m: float
    true_m: float
    error_m: float
    accuracy_pct: float | None
    """100 * (1 - |error| / true)."""


@dataclass(frozen=True)
class OpeningCounts:
    """Table 2 for one kind (``windows`` or ``doors``)."""

    kind: str
    predicted: int
    true: int
    found: int
    missed: int
    false: int
    missed_ids: list = field(default_factory=list)
    """True openings with no match."""
    false_ids: list = field(default_factory=list)
    """Predicted openings with no match."""


@dataclass(frozen=True)
class OpeningMatch:
    """One matched opening; errors are predicted minus true, metres, in the true host wall's frame."""

    kind: str
    pred_id: str
    true_id: str
    center_error_m: float
    """3D distance between the centres after the fit."""
    along_m: float
    """Along the true host wall (its start to end direction)."""
    vertical_m: float
    perpendicular_m: float
    """Along the true host wall's normal (toward the cameras' side)."""
    in_plane_m: float
    """hypot(along, vertical): what places the opening in the wall."""
    width_error_m: float
    height_error_m: float


@dataclass(frozen=True)
class WallMetrics:
    """Walls matched one to one (by overlap after the fit) and their height errors, metres."""

    predicted: int
    true: int
    matched: int
    height_error_mean_m: float | None
    """Mean |predicted height - true height| over matched walls."""
    height_error_max_m: float | None
    pairs: list = field(default_factory=list)
    """[pred_id, true_id, height error m] per matched wall."""


@dataclass(frozen=True)
class EvaluationResult:
    fit: Fit
    area: AreaMetrics
    perimeter: PerimeterMetrics
    windows: OpeningCounts
    doors: OpeningCounts
    walls: WallMetrics
    openings: list = field(default_factory=list)
    """OpeningMatch per matched window and door."""
    pred_name: str = "PRED"
    gt_name: str = "GT"

    def _errors(self, attr):
        return [abs(getattr(m, attr)) for m in self.openings]

    @property
    def center_error_max_m(self) -> float | None:
        """Largest in-plane centre error of the matched openings, metres."""
        e = self._errors("in_plane_m")
        return max(e) if e else None

    def summary(self) -> dict:
        """Means and maxima of the matched openings' absolute errors, metres (None if no match)."""
        out = {}
        for attr in ("in_plane_m", "along_m", "vertical_m", "perpendicular_m", "width_error_m",
                     "height_error_m"):
            e = self._errors(attr)
            out[attr] = {"mean": float(np.mean(e)) if e else None, "max": max(e) if e else None}
        return out

    def to_dict(self) -> dict:
        """Everything, JSON-ready (the ``--json`` output)."""
        d = {"pred": self.pred_name, "gt": self.gt_name}
        for f in fields(self):
            if f.name in ("pred_name", "gt_name"):
                continue
            v = getattr(self, f.name)
            d[f.name] = [asdict(m) for m in v] if isinstance(v, list) else asdict(v)
        d["fit"]["shift_m"] = list(self.fit.shift_m)
        d["opening_errors"] = self.summary()
        return d


# --- reading documents -----------------------------------------------------------------------


@dataclass(frozen=True)
class _Walls:
    ids: list
    starts: np.ndarray
    ends: np.ndarray
    normals: np.ndarray
    base_z: np.ndarray
    heights: np.ndarray

    @property
    def lengths(self) -> np.ndarray:
        return np.linalg.norm(self.ends - self.starts, axis=1)

    @property
    def directions(self) -> np.ndarray:
        return (self.ends - self.starts) / np.maximum(self.lengths, 1e-12)[:, None]


def _read_walls(doc: dict, name: str) -> _Walls:
    try:
        walls = doc["walls"]
        ids = [str(w["id"]) for w in walls]
        arr = lambda key, n: np.array([w[key] for w in walls], float).reshape(-1, n)  # noqa: E731
        out = _Walls(ids, arr("start", 2), arr("end", 2), arr("normal", 2),
                     arr("base_z", 1)[:, 0], arr("height", 1)[:, 0])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{name}: walls are not bim.json walls ({type(exc).__name__}: {exc})") from exc
    if not np.all(np.isfinite(np.hstack([out.starts, out.ends, out.normals]))):
        raise InputError(f"{name}: a wall has a coordinate that is not a finite number")
    if len(out.ids) and out.lengths.min() <= 0:
        raise InputError(f"{name}: wall {out.ids[int(out.lengths.argmin())]} has zero length")
    return out


def _read_openings(doc: dict, kind: str, name: str) -> list[dict]:
    try:
        return [{"id": str(o["id"]), "host": str(o["host_wall_id"]),
                 "center": np.array(o["center"], float).reshape(3),
                 "width": float(o["width"]), "height": float(o["height"])} for o in doc[kind]]
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{name}: {kind} are not bim.json openings ({type(exc).__name__}: {exc})") from exc


# --- the fit ---------------------------------------------------------------------------------


def _nearest(a, b, cap):
    """Mean of min(distance to nearest b, cap) over a; 0 for an empty a, cap for an empty b."""
    from scipy.spatial import cKDTree

    if not len(a):
        return 0.0
    if not len(b):
        return cap
    d, _ = cKDTree(b).query(a)
    return float(np.minimum(d, cap).mean())


def fit_plan(pred: _Walls, gt: _Walls, pred_open: dict, gt_open: dict,
             options: EvaluateOptions) -> Fit:
    """The rigid plan motion of the prediction onto the truth (module docstring, step 1)."""
    z_offset = float(np.median(gt.base_z) - np.median(pred.base_z)) if len(pred.ids) else 0.0
    if not len(pred.ids) or not len(gt.ids):
        return Fit(0.0, (0.0, 0.0), z_offset, None)
    ps, pi = plan.sample_segments(pred.starts, pred.ends, options.fit_sample_spacing_m)
    gs, gi = plan.sample_segments(gt.starts, gt.ends, options.fit_sample_spacing_m)
    w = options.fit_normal_weight_m
    pf, gf = pred.normals[pi] * w, gt.normals[gi] * w
    dp = plan.dominant_angle(pred.directions, pred.lengths)
    dg = plan.dominant_angle(gt.directions, gt.lengths)
    starts = [0.0] + [dg - dp + k * math.pi / 2 for k in range(4)]
    if len(ps) > 2 and len(gs) > 2:
        ap, ag = plan.principal_angle(ps), plan.principal_angle(gs)
        starts += [ag - ap, ag - ap + math.pi]
    unique = []
    for a in starts:
        if all(abs((a - b + math.pi) % (2 * math.pi) - math.pi) > math.radians(1.0) for b in unique):
            unique.append(a)
    cap = 1.0  # metres: a far outlier should not outweigh a good fit elsewhere
    best = None
    for a in unique:
        r0 = plan.rotation_2d(a)
        t0 = gs.mean(axis=0) - r0 @ ps.mean(axis=0)
        r, t, _ = plan.icp_2d(ps, gs, r0, t0, options.fit_iterations, options.fit_max_distance_m,
                              0.9, pf, gf, dst_normals=gt.normals[gi])
        moved = np.hstack([ps @ r.T + t, pf @ r.T])
        target = np.hstack([gs, gf])
        wall_cost = 0.5 * (_nearest(moved, target, cap) + _nearest(target, moved, cap))
        open_cost = 0.0
        for kind in KINDS:
            pc = np.array([o["center"] for o in pred_open[kind]]).reshape(-1, 3)
            gc = np.array([o["center"] for o in gt_open[kind]]).reshape(-1, 3)
            pc = np.hstack([pc[:, :2] @ r.T + t, pc[:, 2:] + z_offset])
            if len(pc) or len(gc):
                open_cost += 0.5 * (_nearest(pc, gc, cap) + _nearest(gc, pc, cap))
        cost = wall_cost + open_cost
        if best is None or cost < best[0] - 1e-9:
            best = (cost, r, t, wall_cost)
    _, r, t, wall_cost = best
    angle = math.degrees(math.atan2(r[1, 0], r[0, 0]))
    # + 0.0 turns -0.0 into 0.0 so an identity fit does not print as "-0.000".
    return Fit(angle + 0.0, (float(t[0]) + 0.0, float(t[1]) + 0.0), z_offset, wall_cost)


def _moved(walls: _Walls, fit: Fit) -> _Walls:
    r = fit.rotation
    return _Walls(walls.ids, fit.apply(walls.starts), fit.apply(walls.ends), walls.normals @ r.T,
                  walls.base_z + fit.z_offset_m, walls.heights)


# --- matching --------------------------------------------------------------------------------


def wall_overlaps(pred: _Walls, gt: _Walls, options: EvaluateOptions) -> np.ndarray:
    """(n_pred, n_true) overlap along the true wall, metres; 0 where the walls do not correspond.

    Both in the true frame. Corresponding: directions within ``wall_match_angle_deg``, normals on the
    same side, the predicted face line within ``wall_match_distance_m`` of the true one over their
    overlap, and the overlap at least ``wall_match_min_overlap`` of the shorter wall.
    """
    out = np.zeros((len(pred.ids), len(gt.ids)))
    cos_tol = math.cos(math.radians(options.wall_match_angle_deg))
    pl, gl = pred.lengths, gt.lengths
    pu, gu = pred.directions, gt.directions
    for g in range(len(gt.ids)):
        u = gu[g]
        nrm = np.array([-u[1], u[0]])
        for p in range(len(pred.ids)):
            if abs(float(pu[p] @ u)) < cos_tol or float(pred.normals[p] @ gt.normals[g]) <= 0:
                continue
            s = np.array([(pred.starts[p] - gt.starts[g]) @ u, (pred.ends[p] - gt.starts[g]) @ u])
            h = np.array([(pred.starts[p] - gt.starts[g]) @ nrm, (pred.ends[p] - gt.starts[g]) @ nrm])
            order = np.argsort(s)
            s, h = s[order], h[order]
            lo, hi = max(s[0], 0.0), min(s[1], gl[g])
            if hi <= lo or hi - lo < options.wall_match_min_overlap * min(pl[p], gl[g]):
                continue
            perp = np.interp([lo, hi], s, h) if s[1] > s[0] else h
            if np.abs(perp).max() <= options.wall_match_distance_m:
                out[p, g] = hi - lo
    return out


def _match_walls(pred: _Walls, gt: _Walls, overlaps: np.ndarray) -> WallMetrics:
    from scipy.optimize import linear_sum_assignment

    pairs = []
    if overlaps.size and overlaps.max() > 0:
        rows, cols = linear_sum_assignment(-overlaps)
        for p, g in zip(rows, cols):
            if overlaps[p, g] > 0:
                pairs.append([pred.ids[p], gt.ids[g], float(pred.heights[p] - gt.heights[g])])
    dh = [abs(x[2]) for x in pairs]
    return WallMetrics(len(pred.ids), len(gt.ids), len(pairs),
                       float(np.mean(dh)) if dh else None, max(dh) if dh else None, pairs)


def _match_openings(kind, pred_open, gt_open, pred: _Walls, gt: _Walls, overlaps, fit: Fit,
                    options: EvaluateOptions):
    from scipy.optimize import linear_sum_assignment

    p_host = {w: i for i, w in enumerate(pred.ids)}
    g_host = {w: i for i, w in enumerate(gt.ids)}
    pc = np.array([o["center"] for o in pred_open]).reshape(-1, 3)
    pc = np.hstack([fit.apply(pc[:, :2]), pc[:, 2:] + fit.z_offset_m])
    gc = np.array([o["center"] for o in gt_open]).reshape(-1, 3)
    dist = np.linalg.norm(pc[:, None, :] - gc[None, :, :], axis=2)
    valid = dist <= options.opening_match_distance_m
    for i, o in enumerate(pred_open):
        for j, q in enumerate(gt_open):
            if valid[i, j]:
                a, b = p_host.get(o["host"]), g_host.get(q["host"])
                valid[i, j] = a is not None and b is not None and overlaps[a, b] > 0
    matches = []
    if valid.any():
        rows, cols = linear_sum_assignment(np.where(valid, dist, 1e6))
        for i, j in zip(rows, cols):
            if not valid[i, j]:
                continue
            o, q = pred_open[i], gt_open[j]
            g = g_host[q["host"]]
            u = gt.directions[g]
            delta = pc[i] - gc[j]
            along = float(delta[:2] @ u)
            perp = float(delta[:2] @ gt.normals[g])
            vert = float(delta[2])
            matches.append(OpeningMatch(kind, o["id"], q["id"], float(np.linalg.norm(delta)), along,
                                        vert, perp, math.hypot(along, vert),
                                        o["width"] - q["width"], o["height"] - q["height"]))
    found_p = {m.pred_id for m in matches}
    found_g = {m.true_id for m in matches}
    counts = OpeningCounts(kind, len(pred_open), len(gt_open), len(matches),
                           len(gt_open) - len(matches), len(pred_open) - len(matches),
                           [q["id"] for q in gt_open if q["id"] not in found_g],
                           [o["id"] for o in pred_open if o["id"] not in found_p])
    return counts, matches


# --- the evaluation --------------------------------------------------------------------------


def _ratio(a, b):
    return a / b if b > 0 else None


def evaluate(pred: dict, gt: dict, options: EvaluateOptions | None = None,
             pred_name: str = "PRED", gt_name: str = "GT") -> EvaluationResult:
    """The paper's metrics of ``pred`` against ``gt`` (bim.json dicts, metres); see the module docstring.

    Raises InputError naming ``pred_name`` / ``gt_name`` when a document is not bim.json-shaped or
    the truth has no walls.
    """
    options = options or EvaluateOptions()
    for doc, name in ((pred, pred_name), (gt, gt_name)):
        if not isinstance(doc, dict):
            raise InputError(f"{name}: a bim.json document is a JSON object, not {type(doc).__name__}")
    pw, gw = _read_walls(pred, pred_name), _read_walls(gt, gt_name)
    if not gw.ids:
        raise InputError(f"{gt_name}: the ground truth has no walls, so there is nothing to compare with")
    po = {k: _read_openings(pred, k, pred_name) for k in KINDS}
    go = {k: _read_openings(gt, k, gt_name) for k in KINDS}

    fit = fit_plan(pw, gw, po, go, options)
    pw = _moved(pw, fit)

    fp_kwargs = dict(cell_m=options.footprint_cell_m, extension_m=options.footprint_extension_m,
                     max_cells=options.footprint_max_cells, min_area_m2=options.footprint_min_area_m2,
                     snap_angle_deg=options.wall_match_angle_deg)
    fp_pred = plan.footprint(pw.starts, pw.ends, **fp_kwargs)
    fp_true = plan.footprint(gw.starts, gw.ends, **fp_kwargs)
    n_p, n_t, n_pt, cell = plan.overlap_cells(fp_pred.polygons, fp_true.polygons,
                                              options.footprint_cell_m, options.footprint_max_cells)
    precision, recall = _ratio(n_pt, n_p), _ratio(n_pt, n_t)
    if not fp_true.closed:
        precision = recall = None
    elif precision is None:
        precision = 0.0
    f1 = None
    if precision is not None and recall is not None:
        f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    iou = _ratio(n_pt, n_p + n_t - n_pt) if fp_true.closed else None
    area = AreaMetrics(fp_pred.area_m2, fp_true.area_m2, n_pt * cell * cell, precision, recall, f1,
                       iou, fp_pred.closed)
    err = fp_pred.perimeter_m - fp_true.perimeter_m
    acc = 100.0 * (1.0 - abs(err) / fp_true.perimeter_m) if fp_true.closed else None
    perimeter = PerimeterMetrics(fp_pred.perimeter_m, fp_true.perimeter_m, err, acc)

    overlaps = wall_overlaps(pw, gw, options)
    walls = _match_walls(pw, gw, overlaps)
    counts, matches = {}, []
    for kind in KINDS:
        counts[kind], m = _match_openings(kind, po[kind], go[kind], pw, gw, overlaps, fit, options)
        matches += m
    return EvaluationResult(fit, area, perimeter, counts["windows"], counts["doors"], walls, matches,
                            pred_name, gt_name)


def evaluate_files(pred_path, gt_path, options: EvaluateOptions | None = None) -> EvaluationResult:
    """``evaluate`` on two bim.json files; InputError names the file that cannot be read."""
    from .schema import load_bim

    return evaluate(load_bim(pred_path), load_bim(gt_path), options, str(pred_path), str(gt_path))


# --- table and targets -----------------------------------------------------------------------


def _f(v, fmt="{:.3f}"):
    return "n/a" if v is None else fmt.format(v)


def format_table(result: EvaluationResult) -> str:
    """The metrics as a terminal table (80 columns), laid out like the paper's Tables 2, 4 and 6."""
    r = result
    lines = [f"{'':<30}{'predicted':>12}{'true':>12}{'error':>24}"]
    row = lambda name, p, t, e="": lines.append(f"{name:<30}{p:>12}{t:>12}{e:>24}".rstrip())  # noqa: E731
    for c in (r.windows, r.doors):
        row(f"{c.kind.capitalize()} (found/missed/false)", str(c.predicted), str(c.true),
            f"{c.found}/{c.missed}/{c.false}")
    pm = r.perimeter
    row("Perimeter (m)", _f(pm.predicted_m, "{:.2f}"), _f(pm.true_m, "{:.2f}"),
        f"{pm.error_m:+.2f} (acc. {_f(pm.accuracy_pct, '{:.2f}')} %)")
    a = r.area
    row("Footprint area (m2)", _f(a.predicted_m2, "{:.2f}"), _f(a.true_m2, "{:.2f}"),
        f"{a.predicted_m2 - a.true_m2:+.2f}")
    row("Shared area (m2)", _f(a.shared_m2, "{:.2f}"), "")
    lines.append(f"{'Precision / Recall / F1 / IoU':<31}"
                 f"{_f(a.precision)} / {_f(a.recall)} / {_f(a.f1)} / {_f(a.iou)}")
    s = r.summary()
    n = len(r.openings)
    mm = lambda k: f"{_f(s[k]['mean'])} / {_f(s[k]['max'])}"  # noqa: E731
    lines.append(f"Openings matched: {n}    |error| mean / max, m:")
    lines.append(f"  centre in wall plane {mm('in_plane_m'):<17}  across wall {mm('perpendicular_m')}")
    lines.append(f"  width {mm('width_error_m'):<17}  height {mm('height_error_m')}")
    w = r.walls
    lines.append(f"Walls matched {w.matched} (predicted {w.predicted}, true {w.true}); "
                 f"height |error| mean / max {_f(w.height_error_mean_m)} / {_f(w.height_error_max_m)} m")
    f = r.fit
    lines.append(f"Fit: rotation {f.angle_deg:+.2f} deg, shift ({f.shift_m[0]:+.3f}, {f.shift_m[1]:+.3f}) m, "
                 f"z {f.z_offset_m:+.3f} m (base levels)")
    if not a.predicted_closed:
        lines.append("Note: the predicted walls enclose no area (footprint not closed).")
    return "\n".join(lines)


@dataclass(frozen=True)
class Targets:
    """Pass marks from issue 3 ("Targets"); None switches a check off."""

    all_found: bool = True
    """Every true window and door matched."""
    none_false: bool = True
    """No predicted window or door without a match."""
    min_iou: float | None = 0.98
    """Footprint IoU at least this."""
    max_perimeter_error_pct: float | None = 1.0
    """|perimeter error| / true perimeter below this, percent."""
    max_center_error_m: float | None = 0.05
    """Every matched opening's in-plane centre error (along wall and vertical) within this, metres."""


#: The issue's targets: interior rooms, and the exterior block (all found, IoU at least 0.99).
TARGETS = {
    "interior": Targets(),
    "exterior": Targets(none_false=False, min_iou=0.99, max_perimeter_error_pct=None,
                        max_center_error_m=None),
}


def check_targets(result: EvaluationResult, targets: Targets | dict | str = "interior") -> list[str]:
    """The targets ``result`` misses, one line each (empty: all met).

    ``targets``: a ``Targets``, a dict of its fields, or a name in ``TARGETS``.
    """
    if isinstance(targets, str):
        if targets not in TARGETS:
            raise InputError(f"unknown targets {targets!r}; known: {', '.join(TARGETS)}")
        targets = TARGETS[targets]
    elif isinstance(targets, dict):
        targets = Targets(**targets)
    failed = []
    for c in (result.windows, result.doors):
        if targets.all_found and c.missed:
            failed.append(f"{c.kind}: {c.missed} of {c.true} missed ({', '.join(c.missed_ids[:5])})")
        if targets.none_false and c.false:
            failed.append(f"{c.kind}: {c.false} false ({', '.join(c.false_ids[:5])})")
    iou = result.area.iou
    if targets.min_iou is not None and (iou is None or iou < targets.min_iou):
        failed.append(f"footprint IoU {_f(iou)} < {targets.min_iou}")
    pm = result.perimeter
    if targets.max_perimeter_error_pct is not None:
        pct = None if pm.accuracy_pct is None else 100.0 - pm.accuracy_pct
        if pct is None or pct >= targets.max_perimeter_error_pct:
            failed.append(f"perimeter error {_f(pct, '{:.2f}')} % >= {targets.max_perimeter_error_pct} %")
    emax = result.center_error_max_m
    if targets.max_center_error_m is not None and emax is not None and emax > targets.max_center_error_m:
        worst = max(result.openings, key=lambda m: m.in_plane_m)
        failed.append(f"opening centre error {emax:.3f} m > {targets.max_center_error_m} m "
                      f"({worst.kind[:-1]} {worst.true_id})")
    return failed
