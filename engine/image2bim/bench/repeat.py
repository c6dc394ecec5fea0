"""The repeatability bench (``image2bim bench --repeat N``): the same input, run again.

For each bench scene (rendered as ``image2bim bench`` renders it) and each photo set, ``repeats``
full runs from scratch in fresh workspaces with the default options, then one more with another seed
and thread count (``--seed 1 --threads 1``). Each run is a child process (``bench.run_child``). The
report says, per input, whether the default runs' bim.json files are byte-identical, whether every
run has the same walls, windows and doors, and the largest shift of a wall or an opening between
runs (``compare.compare_models``): raw for the default runs (they must be identical), raw and after a
plan similarity for the varied run (another seed reconstructs another frame and scale; the fitted
scale is printed too).

A photo set is a folder with ``images/`` (or a video), ``masks/`` and optionally ``args.txt``: more
``image2bim run`` arguments on one line, e.g. ``--camera 2905.88,2905.88,1416,1064 --scale 5``.
"""

from __future__ import annotations

import json
import shlex
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, StageError

VARIED = ("--seed", "1", "--threads", "1")
"""Arguments of the one run that differs from the defaults."""


@dataclass(frozen=True)
class RepeatInput:
    """One input to repeat: its name, the ``image2bim run`` arguments but ``--out``, and its truth."""

    name: str
    args: tuple[str, ...]
    truth: Path | None = None
    """gt_bim.json of a rendered scene (None for photos)."""
    targets: str = "interior"


def photo_set(folder) -> RepeatInput:
    """A photo set folder (see the module docstring) as a ``RepeatInput``; InputError when malformed."""
    folder = Path(folder)
    images = folder / "images"
    masks = folder / "masks"
    for path in (images, masks):
        if not path.exists():
            raise InputError(f"{folder}: a photo set needs {path.name}/ (images and label masks)")
    extra = []
    args_file = folder / "args.txt"
    if args_file.exists():
        extra = shlex.split(args_file.read_text(encoding="utf-8"))
    return RepeatInput(folder.name, (str(images), "--masks", str(masks), *extra))


def scene_input(kind: str, scene_dir: Path, seed: int = 0, images: int | None = None) -> RepeatInput:
    """A rendered bench scene (rendered now unless cached) as a ``RepeatInput``."""
    from . import _targets_for, render_if_needed, run_args

    scene = render_if_needed(kind, scene_dir, seed, images)
    args = run_args(scene, scene_dir, Path("OUT"))
    out = args.index("--out")
    return RepeatInput(kind, tuple(args[:out] + args[out + 2:]), scene_dir / "gt_bim.json",
                       _targets_for(kind))


def repeat_input(item: RepeatInput, out: Path, repeats: int = 3) -> dict:
    """Run ``item`` ``repeats`` times with the defaults and once with ``VARIED``; compare the results."""
    from ..compare import compare_models
    from ..evaluate import crossing_walls

    runs, docs = [], []
    plans = [(f"run{k + 1}", ()) for k in range(repeats)] + [("varied", VARIED)]
    for name, extra in plans:
        run_dir = out / item.name / name
        if run_dir.exists():  # from scratch: nothing of an earlier bench is reused
            shutil.rmtree(run_dir)
        t0 = time.perf_counter()
        entry = {"name": name, "args": list(extra), "dir": str(run_dir)}
        try:
            entry["peak_rss_mb"] = _run(item, run_dir, extra)
            entry["seconds"] = round(time.perf_counter() - t0, 1)
            doc = json.loads((run_dir / "bim.json").read_text(encoding="utf-8"))
        except StageError as exc:
            entry["error"] = str(exc)[-300:]
            runs.append(entry)
            docs.append(None)
            continue
        entry.update({k: len(doc[k]) for k in ("walls", "windows", "doors")})
        entry["crossings"] = len(crossing_walls(doc))
        runs.append(entry)
        docs.append(doc)
    report = {"name": item.name, "runs": runs, "repeats": repeats}
    first = docs[0]
    if first is None:
        return report
    default = [d for d in docs[1:repeats] if d is not None]
    bytes_ = [(Path(r["dir"]) / "bim.json").read_bytes() for r, d in zip(runs[:repeats], docs) if d is not None]
    report["identical"] = len(bytes_) == repeats and all(b == bytes_[0] for b in bytes_)
    if not report["identical"]:
        report["first_difference"] = first_difference([Path(r["dir"]) for r in runs[:repeats] if "error" not in r])
    diffs = [compare_models(first, d) for d in default]
    report["repeat"] = _worst(diffs)
    if docs[-1] is not None:
        report["varied"] = compare_models(first, docs[-1]).to_dict()
        report["varied_aligned"] = compare_models(first, docs[-1], aligned=True).to_dict()
    if item.truth is not None:
        from . import metrics_row
        from ..evaluate import evaluate
        from ..schema import load_bim

        truth = load_bim(item.truth)
        report["metrics"] = [metrics_row(evaluate(d, truth)) if d is not None else None for d in docs]
    return report


ARTIFACTS = ("frames.json", "poses.json", "cloud.ply", "alignment.json", "walls.json", "openings.json",
             "layout.json", "bim.json")
"""Each stage's main output in pipeline order: the first that differs between two runs names the stage
where they parted (stage records hold timings and never match)."""


def first_difference(run_dirs: list[Path]) -> str | None:
    """The first of ``ARTIFACTS`` whose bytes differ between any run and the first; None if none does."""
    for name in ARTIFACTS:
        seen = {(d / name).read_bytes() if (d / name).exists() else None for d in run_dirs}
        if len(seen) > 1:
            return name
    return None


def _run(item: RepeatInput, run_dir: Path, extra) -> float:
    from . import run_child

    return run_child([item.args[0], "--out", str(run_dir), *item.args[1:], *extra], item.name)


def _worst(diffs) -> dict | None:
    if not diffs:
        return None
    worst = {"identical": all(d.identical for d in diffs), "same_layout": all(d.same_layout for d in diffs)}
    for key in ("wall_shift_m", "opening_shift_m"):
        values = [getattr(d, key) for d in diffs if getattr(d, key) is not None]
        worst[key] = max(values) if values else None
    return worst


def repeatability(out, scenes=(), photos=(), repeats: int = 3, seed: int = 0, images: int | None = None) -> dict:
    """The repeatability report of every scene kind in ``scenes`` and photo set folder in ``photos``."""
    out = Path(out)
    sets = [photo_set(folder) for folder in photos]  # a malformed set is refused before any rendering
    items = [scene_input(kind, out / kind / "scene", seed, images) for kind in scenes] + sets
    return {"repeats": repeats, "varied_args": list(VARIED),
            "inputs": [repeat_input(item, out / "repeat", repeats) for item in items]}


def _largest(*values):
    return max((v for v in values if v is not None), default=None)


def _cm(v) -> str:
    return "-" if v is None else f"{100.0 * v:.1f}"


def format_repeatability(report: dict) -> str:
    """A table that fits a terminal: one row per input."""
    n = report["repeats"]
    # A photo set's folder name may be longer than a scene kind's: the first column fits the longest.
    w = max([12] + [len(e["name"]) + 1 for e in report["inputs"]])
    lines = [f"repeatability: {n} runs from scratch with the defaults, and one with {' '.join(report['varied_args'])}",
             "", f"{'input':<{w}}{'IoU':>7}{'identical':>10}{'walls':>10}{'openings':>12}{'shift cm':>9}"
                 f"{'varied':>10}{'shift cm':>9}{'aligned':>8}{'scale':>7}{'ids':>5}{'cross':>6}",
             "-" * (93 + w)]
    for e in report["inputs"]:
        failed = [r for r in e["runs"] if "error" in r]
        if "identical" not in e or failed:
            why = (failed[0]["error"] if failed else "first run failed")[-60:]
            lines.append(f"{e['name']:<{w}}  failed: {why}")
            continue
        ok = [r for r in e["runs"] if "error" not in r]
        walls = "=".join(str(r["walls"]) for r in ok[:n])
        openings = "=".join(str(r["windows"] + r["doors"]) for r in ok[:n])
        rep = e.get("repeat") or {}
        var, al = e.get("varied"), e.get("varied_aligned")
        if var is None:
            tail = f"{'failed':>10}"
        else:
            layout = "same" if var["same_layout"] else (
                f"{var['counts']['walls'][1]}w {var['counts']['windows'][1] + var['counts']['doors'][1]}o")
            tail = (f"{layout:>10}{_cm(_largest(var['wall_shift_m'], var['opening_shift_m'])):>9}"
                    f"{_cm(_largest(al['wall_shift_m'], al['opening_shift_m'])):>8}{al['scale_ratio']:>7.4f}"
                    f"{al.get('renamed', 0) or 'same':>5}")
        shift = _largest(rep.get("wall_shift_m"), rep.get("opening_shift_m"))
        metrics = (e.get("metrics") or [None])[0]
        iou = "-" if not metrics or metrics.get("iou") is None else f"{metrics['iou']:.4f}"
        cross = max(r.get("crossings", 0) for r in ok)
        lines.append(f"{e['name']:<{w}}{iou:>7}{'yes' if e['identical'] else 'NO':>10}{walls:>10}{openings:>12}"
                     f"{_cm(shift):>9}" + tail + f"{cross:>6}")
        if not e["identical"]:
            lines.append(f"{'':<{w}}  the runs part at {e.get('first_difference') or '?'}")
        if var is not None and (var.get("depth_flips") or (var.get("depth_change_m") or 0.0) >= 0.0005):
            lines.append(f"{'':<{w}}  varied: recess depth in one run only for {var.get('depth_flips', 0)} "
                         f"openings; largest depth change {_cm(var.get('depth_change_m'))} cm")
    lines += ["", "IoU: the first run's footprint IoU against the truth (rendered scenes only)",
              "shift: the largest move of a wall end, base or top, or of an opening's outline on its wall's",
              "face, between runs (the recess depth is compared on its own)",
              "varied: the run with another seed and thread count against the first; aligned: after a plan",
              "similarity (its scale beside it), since another seed reconstructs another frame and scale",
              "ids: the varied run's walls, windows and doors that match the first's under another id (or",
              "host wall id); same: none",
              "cross: the most pairs of walls crossing away from their ends in any run (a coherent plan: 0)"]
    return "\n".join(lines)
