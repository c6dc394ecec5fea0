"""The scale-cue bench (``image2bim bench --scale-cues``): each cue's estimate against the true scale.

For each scene kind, rendered with printed markers (and GPS EXIF on the facade's drone frames) at a
seed the tests and tuning do not use, one full run with every cue the scene offers (door height,
ceiling height inside, markers, the capture app's metric poses, GPS outside), then reruns from the
cloud stage (poses kept) with the masks as the paper's palette and degraded at noise 0.1 and 0.2.
Each of those is run again with the door height alone (poses kept), as most users run: its scale
is the row ``door_only``, whichever door cue that run ended on (the orient stage's, or the doors
lifted onto its walls where they took over).

The true scale of a run is the similarity that takes its SfM camera centres onto the scene's true
centres (many cameras, exact truth: its own error is far below any cue's). Each cue's true error is
its factor over that minus one; a cue is calibrated in a run when the true error is within twice its
reported standard error. The summary gives, per cue, the share of calibrated runs and the largest
true error.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np

VARIANTS = ("ids", "palette", "noise-0.1", "noise-0.2")
MARKERS = 3


def true_factor(run_dir: Path, scene_dir: Path) -> float:
    """Metres per sfm unit of a run, from its camera centres and the scene's true ones."""
    from ..geometry.camera import views_from_json
    from ..orient.geo import similarity_3d

    est = {v.name: v.pose.center for v in views_from_json(json.loads((run_dir / "poses.json").read_text()))}
    tru = {v.name: v.pose.center for v in views_from_json(json.loads((scene_dir / "poses.json").read_text()))}
    names = sorted(set(est) & set(tru))
    s, _, _ = similarity_3d(np.array([est[n] for n in names]), np.array([tru[n] for n in names]))
    return s


def _palette_masks(scene_dir: Path, out: Path, palette: str) -> Path:
    """The scene's id masks written in one of the paper's palettes (what a user of the paper hands in)."""
    import cv2

    from ..labels import PALETTES

    if out.exists():
        return out
    tmp = out.with_name(out.name + ".tmp")
    tmp.mkdir(parents=True, exist_ok=True)
    for path in sorted((scene_dir / "masks").glob("*.png")):
        ids = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        rgb = np.zeros((*ids.shape, 3), np.uint8)
        for cid, colour in PALETTES[palette].items():
            rgb[ids == cid] = colour
        cv2.imwrite(str(tmp / path.name), rgb[..., ::-1])
    tmp.rename(out)
    return out


def _noisy_masks(scene_dir: Path, out: Path, level: float, seed: int) -> Path:
    from ..segment.noise import degrade_mask_folder

    if not out.exists():
        tmp = out.with_name(out.name + ".tmp")
        degrade_mask_folder(scene_dir / "masks", tmp, level, seed=seed)
        tmp.rename(out)
    return out


def scale_bench(out, kinds, seed: int = 31, images: int | None = None, variants=VARIANTS) -> dict:
    """Run every scene and variant (see the module docstring); the JSON-ready report."""
    from ..synth import render_scene
    from . import run_child

    out = Path(out)
    rows = []
    for k, kind in enumerate(kinds):
        scene_dir = out / "scale" / kind / "scene"
        scene_seed = seed + k
        if not (scene_dir / "scene.json").exists() or json.loads((scene_dir / "scene.json").read_text()).get(
                "seed") != scene_seed:
            render_scene(kind, scene_dir, seed=scene_seed, images=images, markers=MARKERS)
        scene = json.loads((scene_dir / "scene.json").read_text())
        interior = scene["interior"]
        cue_args = ["--door-height", str(scene["door_height_m"]),
                    "--metric-poses", str(scene_dir / scene["metric_poses"])]
        if scene.get("markers"):
            cue_args += ["--marker-size", str(scene["markers"][0]["size_m"])]
        if interior and scene.get("ceiling_height_m"):
            cue_args += ["--ceiling-height", str(scene["ceiling_height_m"])]
        base = out / "scale" / kind / "ids"
        for variant in variants:
            run_dir = out / "scale" / kind / variant
            labels, masks = "ids", scene_dir / "masks"
            if variant == "palette":
                labels = "paper-interior" if interior else "paper-exterior"
                masks = _palette_masks(scene_dir, out / "scale" / kind / f"masks-{labels}", labels)
            elif variant.startswith("noise-"):
                level = float(variant.split("-", 1)[1])
                masks = _noisy_masks(scene_dir, out / "scale" / kind / f"masks-{variant}", level, scene_seed)
            if variant != "ids":
                _reuse_poses(base, run_dir)
            row = {"kind": kind, "seed": scene_seed, "variant": variant}
            run_args = [str(scene_dir / "images"), "--masks", str(masks), "--labels", labels, "--camera", scene["camera_arg"]]
            try:
                run_child([*run_args, "--out", str(run_dir), *cue_args], f"{kind} {variant}")
            except Exception as exc:  # a failed run is a row of the table too
                row["error"] = str(exc)[-200:]
                rows.append(row)
                continue
            door_dir = out / "scale" / kind / f"{variant}-door"
            _reuse_poses(base, door_dir)
            try:
                run_child([*run_args, "--out", str(door_dir), "--door-height", str(scene["door_height_m"])],
                          f"{kind} {variant} door height alone")
            except Exception as exc:  # so is a run with the door height alone that fails
                row["door_only_error"] = str(exc)[-200:]
            truth = true_factor(run_dir, scene_dir)
            alignment = json.loads((run_dir / "alignment.json").read_text())
            lifted_path = run_dir / "stages" / "doors_lifted.json"
            lifted = json.loads(lifted_path.read_text()).get("counts") if lifted_path.exists() else None
            row["true_factor"] = truth
            row["cues"] = cue_rows(alignment, lifted, truth)
            s = alignment["scale"]
            row["fused"] = {"name": s["method"], "factor": s["factor"], "relative_uncertainty": s["relative_uncertainty"],
                            "true_error": s["factor"] / truth - 1.0}
            if "door_only_error" not in row:
                row["cues"].append(door_only_row(door_dir, true_factor(door_dir, scene_dir)))
            row["messages"] = alignment.get("messages", [])
            rows.append(row)
    return {"rows": rows, "summary": _summary(rows)}


def _reuse_poses(base: Path, run_dir: Path) -> None:
    """Seed ``run_dir`` with the ids run's workspace, its frames and poses stages kept (what reads the
    masks or the cues reruns); only from an ids run that got its poses (a failed one is a row of its own)."""
    if not (base / "stages" / "poses.json").exists() or run_dir.exists():
        return
    shutil.copytree(base, run_dir, ignore=shutil.ignore_patterns("*.tmp*", "masks", "stages"))
    (run_dir / "stages").mkdir()
    for name in ("frames", "poses"):
        shutil.copy(base / "stages" / f"{name}.json", run_dir / "stages" / f"{name}.json")


def door_only_row(run_dir: Path, truth: float) -> dict:
    """The scale a run given only the door height ended on, as the cue row ``door_only``."""
    s = json.loads((run_dir / "alignment.json").read_text())["scale"]
    return {"name": "door_only", "factor": s["factor"], "relative_uncertainty": s["relative_uncertainty"],
            "used": True, "true_error": s["factor"] / truth - 1.0}


def cue_rows(alignment: dict, lifted: dict | None, truth: float) -> list[dict]:
    """A run's cues, each with its true error against ``truth`` (metres per sfm unit): those in its
    ``alignment.json``, and the door height measured on the lifted doors (``rescale.lifted_doors``,
    its record's counts ``lifted``) as ``door_lifted``: the door cue a run with the door height
    alone ends on wherever it replaces the orient stage's (``rescale.lifted_replaces``). Where it
    did here, it is the alignment's door cue (from "openings"), and the orient stage's own is the
    record's ``replaced``, listed as not used."""
    out = []
    for c in alignment.get("cues", []):
        name = "door_lifted" if c["name"] == "door_height" and c.get("detail", {}).get("from") == "openings" \
            else c["name"]
        out.append({"name": name, **{k: c[k] for k in ("factor", "relative_uncertainty", "used")},
                    "true_error": c["factor"] / truth - 1.0})
    replaced = (lifted or {}).get("replaced")
    if replaced and not any(c["name"] == "door_height" for c in out):
        out.insert(0, {"name": "door_height", **{k: replaced[k] for k in ("factor", "relative_uncertainty")},
                       "used": False, "replaced": True, "true_error": replaced["factor"] / truth - 1.0})
    cue = (lifted or {}).get("cue")
    if cue and not lifted.get("applied") and not any(c["name"] == "door_lifted" for c in out):
        out.append({"name": "door_lifted", "factor": cue["factor"], "relative_uncertainty": cue["relative_uncertainty"],
                    "used": False, "checked": True, "true_error": cue["factor"] / truth - 1.0})
    return out


def _summary(rows: list[dict]) -> dict:
    per: dict = {}
    for row in rows:
        for c in row.get("cues", []) + ([{**row["fused"], "name": "fused"}] if "fused" in row else []):
            e = per.setdefault(c["name"], {"runs": 0, "calibrated": 0, "max_error": 0.0, "errors": []})
            e["runs"] += 1
            e["calibrated"] += abs(c["true_error"]) <= 2.0 * c["relative_uncertainty"]
            e["max_error"] = max(e["max_error"], abs(c["true_error"]))
            e["errors"].append(c["true_error"])
        if "door_only_error" in row:  # a run that failed is a run whose error no sd covers
            per.setdefault("door_only", {"runs": 0, "calibrated": 0, "max_error": 0.0, "errors": []})["runs"] += 1
    for e in per.values():
        errors = e.pop("errors")
        e["rms_error"] = math.sqrt(float(np.mean(np.square(errors)))) if errors else math.nan
    return per


def format_scale_bench(report: dict) -> str:
    head = f"{'scene':<12}{'variant':<11}{'cue':<22}{'factor':>10}{'reported %':>11}{'true err %':>11}{'err/sd':>8}  ok"
    lines = ["scale cues against the true scale (each cue alone, then fused)", "", head, "-" * len(head)]
    for row in report["rows"]:
        if "error" in row:
            lines.append(f"{row['kind']:<12}{row['variant']:<11}failed: {row['error'][-50:]}")
            continue
        for c in row["cues"] + [{**row["fused"], "name": f"= {row['fused']['name']}", "used": True}]:
            sd = c["relative_uncertainty"]
            ratio = abs(c["true_error"]) / sd if sd > 0 else math.inf
            mark = "yes" if ratio <= 2.0 else "NO"
            name = c["name"] + ("" if c.get("used", True) else " (checked)" if c.get("checked")
                                else " (replaced)" if c.get("replaced") else " (dropped)")
            lines.append(f"{row['kind']:<12}{row['variant']:<11}{name:<22}{c['factor']:>10.6g}{100 * sd:>11.3f}"
                         f"{100 * c['true_error']:>+11.3f}{ratio:>8.2f}  {mark}")
        if "door_only_error" in row:
            lines.append(f"{row['kind']:<12}{row['variant']:<11}{'door_only':<22}failed: {row['door_only_error'][-50:]}")
    lines += ["", f"{'cue':<16}{'runs':>5}{'within 2 sd':>13}{'max |err| %':>13}{'rms err %':>11}"]
    for name, e in report["summary"].items():
        lines.append(f"{name:<16}{e['runs']:>5}{e['calibrated']:>8}/{e['runs']:<4}{100 * e['max_error']:>13.3f}"
                     f"{100 * e['rms_error']:>11.3f}")
    return "\n".join(lines)
