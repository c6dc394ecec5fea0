"""Rescale a finished workspace: new scale cues in, exact walls out, in seconds, poses untouched.

``rescale(ws, changes)`` is what ``image2bim rescale OUT --known-length W3=4.30`` runs (and what
``image2bim run`` runs at its end when it was given known lengths or distances, which can only be
measured on walls). It

1. reads the options the run used from its stage records (``stages/orient.json``, ...), so nothing
   but the changes differs;
2. measures the known lengths and distances on the run's walls (``orient.known``), in sfm units;
3. reruns the orient stage with the changed options and those cues (``extra_cues``: fused with the
   cues the run had), then walls, openings, layout and export, whose fingerprints see the new alignment.

The cloud, the poses and the masks are not touched, so it costs what those four stages cost.

``lifted_doors`` is the same idea for the door height, and ``image2bim run`` runs it after the
openings stage whenever a door height is given and the openings are lifted from the masks
(``measures_lifted``): the doors lifted onto the walls are measured
(``orient.lifted``) and orient, walls and openings run again with that cue in place of the orient
stage's own door cue. Its record (stage ``doors_lifted``) keeps the cue with what it was measured
from, so that a resumed run hands it to the orient stage (``lifted_memo``) and every stage skips.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, replace

from . import export, layout, openings, orient, walls
from .artifacts.alignment import load_alignment
from .artifacts.walls import load_walls
from .errors import InputError
from .options import LayoutOptions, OpeningOptions, OrientOptions, WallOptions
from .orient.cues import ScaleCue
from .orient.known import known_distance_cue, known_length_cue
from .progress import Progress
from .stages import read_record
from .workspace import Workspace


@dataclass
class RescaleResult:
    before: float
    """Metres per sfm unit before (1.0 when it was unscaled)."""
    after: float
    method: str
    relative_uncertainty: float
    messages: list[str]
    seconds: float


def recorded_options(ws: Workspace, stage: str, cls):
    """The options ``stage`` last ran with (from its stage record), as ``cls``; defaults without a record."""
    rec = read_record(ws, stage)
    values = ((rec or {}).get("fingerprint") or {}).get("options")
    if not isinstance(values, dict):
        return cls()
    names = {f.name: f for f in dataclasses.fields(cls)}
    kept = {}
    for k, v in values.items():
        if k in names:
            kept[k] = tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v
    return cls(**kept)


def known_cues(ws: Workspace, options: OrientOptions) -> tuple[list[ScaleCue], list[str]]:
    """The known-length and known-distance cues of ``options`` measured on ``ws``'s walls."""
    if not options.known_lengths and not options.known_distances:
        return [], []
    alignment = load_alignment(ws)
    wall_list = load_walls(ws)
    cues, messages = [], []
    for fn, known in ((known_length_cue, options.known_lengths), (known_distance_cue, options.known_distances)):
        if known:
            cue, lines = fn(wall_list, tuple(known), alignment.scale_factor, options)
            cues += [cue] if cue is not None else []
            messages += lines
    return cues, messages


def rescale(ws: Workspace, changes: dict, progress: Progress | None = None,
            walls_options: WallOptions | None = None, openings_options: OpeningOptions | None = None) -> RescaleResult:
    """Rescale ``ws`` with ``changes`` to its orient options (``OrientOptions`` field -> value).

    Raises ``InputError`` when ``ws`` holds no finished run (no walls) or a change is no orient option.
    """
    t0 = time.perf_counter()
    progress = progress or Progress()
    if not ws.walls_json.exists() or not ws.alignment_json.exists():
        raise InputError(f"{ws.root}: no finished run to rescale (no walls.json); run image2bim run first")
    names = {f.name for f in dataclasses.fields(OrientOptions)}
    unknown = sorted(set(changes) - names)
    if unknown:
        raise InputError(f"rescale: {', '.join(unknown)} are not scale options")
    before = load_alignment(ws)
    opts = replace(recorded_options(ws, "orient", OrientOptions), **changes)
    if changes.get("scale") is not None:
        opts = replace(opts, door_height_m=None)
    elif changes.get("door_height_m") is not None:
        opts = replace(opts, scale=None)
    extra, messages = known_cues(ws, opts)
    wall_opts = walls_options or recorded_options(ws, "walls", WallOptions)
    opening_opts = openings_options or recorded_options(ws, "openings", OpeningOptions)
    memo, measured = lifted_memo(ws, opts, wall_opts, opening_opts)
    progress.start_stage("orient")
    orient.orient_and_scale(ws, opts, progress, tuple(extra) + memo)
    progress.end_stage()
    for name, fn, o in (("walls", walls.extract_walls, wall_opts), ("openings", openings.extract_openings, opening_opts)):
        progress.start_stage(name)
        fn(ws, o, progress)
        progress.end_stage()
    if measures_lifted(opts, opening_opts) and not measured:  # a new door height, or none measured there yet
        progress.start_stage("door-height")
        lifted_doors(ws, opts, wall_opts, opening_opts, progress, tuple(extra))
        progress.end_stage()
    for name, fn, o in (("layout", layout.arrange_layout, recorded_options(ws, "layout", LayoutOptions)),):
        progress.start_stage(name)
        fn(ws, o, progress)
        progress.end_stage()
    progress.start_stage("export")
    export.export_bim(ws, {"rescaled": True}, progress)
    progress.end_stage()
    a = load_alignment(ws)
    return RescaleResult(before.scale_factor if before.scaled else 1.0, a.scale_factor, a.scale_method,
                         a.relative_uncertainty, messages + list(a.messages), time.perf_counter() - t0)


LIFTED = "doors_lifted"
"""The stage record holding the door cue measured on the walls, and what it was measured from."""


def _lifted_stamp(ws: Workspace, orient_options: OrientOptions, walls_options: WallOptions,
                  openings_options: OpeningOptions) -> dict:
    """What the lifted doors depend on: the options of the stages that made them and their inputs
    (the cloud, the poses, the frames and the masks, which the openings stage lifts)."""
    from .stages import file_signature, options_dict

    inputs = [p for p in (ws.cloud, ws.poses_json, ws.frames_json) if p.exists()]
    inputs += sorted(ws.masks.glob("*.png")) if ws.masks.is_dir() else []
    return {"orient": options_dict(orient_options), "walls": options_dict(walls_options),
            "openings": options_dict(openings_options), "inputs": [file_signature(p) for p in inputs]}


def measures_lifted(orient_options: OrientOptions, openings_options: OpeningOptions) -> bool:
    """A door height is given and the openings stage lifts the masks' doors onto the walls (its
    ``dbscan`` and ``holes`` methods read them off the points, as the orient stage did)."""
    return (orient_options.door_height_m is not None and orient_options.door_from_openings
            and openings_options.method == "lift")


def lifted_memo(ws: Workspace, orient_options: OrientOptions, walls_options: WallOptions,
                openings_options: OpeningOptions) -> tuple[tuple[ScaleCue, ...], bool]:
    """What an earlier run's ``lifted_doors`` did, when nothing it came from has changed: the cue
    to hand the orient stage (none when it was not applied), and whether it ran at all. Given that
    cue, the stages it reran are up to date and skip."""
    if not measures_lifted(orient_options, openings_options):
        return (), False
    rec = read_record(ws, LIFTED)
    if not rec or rec.get("fingerprint") != _lifted_stamp(ws, orient_options, walls_options, openings_options):
        return (), False
    counts = rec.get("counts") or {}
    cue = counts.get("cue")
    return ((ScaleCue.from_dict(cue),) if cue and counts.get("applied") else ()), True


def lifted_replaces(change: float, after_rel: float, before_rel: float, options: OrientOptions,
                    more_doors: bool = False) -> bool:
    """Whether the lifted doors' cue takes the orient stage's door cue's place (orient, walls and
    openings rerun). With r = ``door_lifted_precision_ratio`` and k = ``door_lifted_disagreement_sd``:
    where the scale it gives moves the run's (relative ``change``) by more than k times the two
    runs' errors together (``after_rel`` and ``before_rel`` in quadrature): they disagree, and one
    door cue is wrong; or is known much better than the run's, at most r of it (a door read through
    an open doorway said 47 % where the lifted doors said 0.3 %); or rests on ``more_doors`` than the
    orient stage's cue used and is not much worse, at most 1 / r of it (one door's cue has no spread
    over doors in its error: seed 115's noisy apartment's one door was 1.0 % off saying 0.5 %, its
    three lifted doors 0.4 %).
    An unscaled run (change infinite) always takes it."""
    ratio = options.door_lifted_precision_ratio
    apart = options.door_lifted_disagreement_sd * math.hypot(after_rel, before_rel)
    return (not abs(change) <= apart or after_rel <= ratio * before_rel
            or (more_doors and ratio > 0 and after_rel <= before_rel / ratio))


def _doors_used(detail: dict) -> int:
    """How many of a door cue's doors (its ``detail``) it used."""
    return sum(bool(d.get("used")) for d in detail.get("doors", []))


def lifted_doors(ws: Workspace, orient_options: OrientOptions, walls_options: WallOptions,
                 openings_options: OpeningOptions, progress: Progress | None = None,
                 also: tuple[ScaleCue, ...] = ()) -> ScaleCue | None:
    """After a run's openings stage: the door-height cue measured on its lifted doors
    (``orient.lifted``); where it replaces the orient stage's own (``lifted_replaces``: it moves the
    fused scale by more than the new scale's standard error, or is known much better), orient (with
    it in place of the orient stage's own door cue, and the cues ``also``), walls and openings run
    again. Returns the cue, or None: no door height, ``door_from_openings`` off, an
    openings method other than ``lift``, or no door lifted onto a wall. Recorded as stage
    ``doors_lifted`` (the cue, whether it was applied, the change, the orient stage's door cue it
    replaced) so that a resumed run skips all of it."""
    from .artifacts.openings import load_openings
    from .orient.lifted import lifted_door_cue
    from .stages import record_stage

    if not measures_lifted(orient_options, openings_options):
        return None
    progress = progress or Progress()
    t0 = time.perf_counter()
    stamp = _lifted_stamp(ws, orient_options, walls_options, openings_options)
    # A door lifted onto a wall is as far off as that wall's face, fitted to points or drawn from the
    # masks' floor line (resting on the floor plane and the camera heights). Doors on floor-line walls
    # were left out after one came out 0.57 % tall, 2.2 of its errors. On the plain rooms of seeds
    # 105, 106, 112 and 116 (id masks) they came 0.08-0.15 % off, and with noise 0.2 on seed 116
    # 1.7 % (saying 1.35 %); the orient stage's door cue, the only other cue there, was 12.9 % off
    # on seed 116 (a door whose top one photo showed) and said 3.5 %.
    hosts = {w.id for w in load_walls(ws)}
    doors = [d for d in load_openings(ws).doors if d.get("host_wall_id") in hosts]
    before = load_alignment(ws)
    cue = lifted_door_cue(doors, before.scale_factor, orient_options.door_height_m, orient_options)
    if cue is None:
        record_stage(ws, LIFTED, stamp, [ws.alignment_json], time.perf_counter() - t0,
                     {"cue": None, "applied": False, "change_pct": None})
        return None
    from .orient.cues import fuse

    others = [ScaleCue.from_dict(c) for c in before.cues if c.get("name") != "door_height"]
    others = [c for c in others if c.name not in {a.name for a in also}] + list(also)
    # The orient stage's own fusion, with this cue in place of its door cue: rerun where it replaces it.
    after = fuse([replace(c, used=True, note="") for c in others] + [cue], orient_options.scale_outlier_alpha,
                 orient_options.min_scale_uncertainty)
    change = after.factor / before.scale_factor - 1.0 if before.scaled else float("inf")
    # The run's scale errors compared, not the two door cues': where other cues hold the scale, a door
    # cue's own error says little (the houses' lifted doors said 1.2-1.5 % against the orient stage's
    # 3-4.4 %, and were the farther off: taking them cost IoU 0.999 -> 0.989 beside the GPS).
    own = next((c for c in before.cues if c.get("name") == "door_height"), None)
    applied = lifted_replaces(change, after.relative_uncertainty, before.relative_uncertainty, orient_options,
                              _doors_used(cue.detail) > _doors_used((own or {}).get("detail", {})))
    if applied:
        orient.orient_and_scale(ws, orient_options, progress, tuple(also) + (cue,))
        walls.extract_walls(ws, walls_options, progress)
        openings.extract_openings(ws, openings_options, progress)
    record_stage(ws, LIFTED, stamp, [ws.alignment_json], time.perf_counter() - t0,
                 {"cue": cue.to_dict(), "applied": applied,
                  "change_pct": round(100 * change, 4) if math.isfinite(change) else None,
                  **({"replaced": own} if applied and own else {})})
    return cue
