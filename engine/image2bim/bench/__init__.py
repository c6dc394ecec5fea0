"""Scenes rendered, run and evaluated: the shared core of ``image2bim demo`` and ``image2bim bench``.

The bench measures what unit tests must not: wall time per stage, the share spent inside pycolmap,
and peak memory. Each scene's pipeline runs in a child process so that its peak resident memory
(``wait4``'s ``ru_maxrss``, through ``bench.peak``) belongs to that scene alone.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import StageError


@dataclass
class SceneRun:
    kind: str
    scene_dir: Path
    run_dir: Path
    run: object  # pipeline.RunResult (in-process) or None (child process)
    metrics: object  # evaluate result
    stage_seconds: dict = field(default_factory=dict)
    colmap_seconds: float = 0.0
    peak_rss_mb: float | None = None
    render_seconds: float = 0.0
    stage_counts: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "scene": str(self.scene_dir), "run": str(self.run_dir),
                "metrics": self.metrics.to_dict(), "stage_seconds": self.stage_seconds,
                "colmap_seconds": self.colmap_seconds, "peak_rss_mb": self.peak_rss_mb,
                "render_seconds": self.render_seconds}


def render_if_needed(kind: str, scene_dir: Path, seed: int, images: int | None, size=(640, 480),
                     mask_format: str = "ids") -> dict:
    """Render the scene unless the folder already holds the same one; returns scene.json."""
    from ..synth import render_scene

    scene_json = scene_dir / "scene.json"
    if scene_json.exists():
        scene = json.loads(scene_json.read_text(encoding="utf-8"))
        same = (scene.get("kind") == kind and scene.get("seed") == seed
                and (images is None or scene.get("images", scene.get("image_count")) == images))
        if same and (scene_dir / "gt_bim.json").exists():
            return scene
    render_scene(kind, scene_dir, seed=seed, images=images, size=size, mask_format=mask_format)
    return json.loads(scene_json.read_text(encoding="utf-8"))


def run_args(scene: dict, scene_dir: Path, run_dir: Path, extra=(), masks=None) -> list[str]:
    """``image2bim run`` arguments for a rendered scene: its true masks (or ``masks``), camera, door height."""
    return [str(scene_dir / "images"), "--out", str(run_dir), "--masks", str(masks or scene_dir / "masks"),
            "--camera", scene["camera_arg"], "--door-height", str(scene["door_height_m"]), *extra]


STAGE_ORDER = ["frames", "segment", "poses", "cloud", "nerf", "orient", "walls", "openings", "doors_lifted", "layout",
               "export"]


def stage_records(run_dir: Path) -> tuple[dict, float, dict]:
    """Per-stage seconds from the workspace's stage records, the pycolmap seconds, and the counts."""
    from ..stages import read_record
    from ..workspace import Workspace

    ws = Workspace(run_dir)
    seconds, colmap, counts = {}, 0.0, {}
    names = sorted((p.stem for p in ws.stages_dir.glob("*.json")),
                   key=lambda n: STAGE_ORDER.index(n) if n in STAGE_ORDER else len(STAGE_ORDER))
    for name in names:
        rec = read_record(ws, name) or {}
        seconds[name] = rec.get("seconds", 0.0)
        counts[name] = rec.get("counts", {})
        colmap += float(counts[name].get("colmap_seconds", 0.0))
    return seconds, colmap, counts


def feature_seconds(counts: dict) -> float:
    """Seconds of feature extraction outside pycolmap (OpenCV SIFT, which took the place of pycolmap's
    own SIFT; with ``--features pycolmap`` they are in the pycolmap seconds already), from the
    stage counts ``stage_records`` gives."""
    poses = counts.get("poses", {})
    return float(poses.get("seconds_extraction", 0.0)) if poses.get("features") == "opencv" else 0.0


@dataclass(frozen=True)
class ChildRun:
    """What one child run used: wall seconds, CPU seconds (user and system) and peak resident MB."""

    seconds: float
    cpu_seconds: float
    peak_mb: float


def measured_child(args: list[str], name: str) -> ChildRun:
    """``image2bim run ARGS --json`` in a child process, measured (``ChildRun``).

    The child is started through ``bench.peak``, so that its peak memory is its own and not the
    bench's (see there). A failed run raises ``StageError("bench", "NAME: run failed (exit N):
    <the end of its stderr>")``.
    """
    import tempfile

    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err, \
            tempfile.TemporaryDirectory() as tmp:
        usage_path = os.path.join(tmp, "usage.json")
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "image2bim.bench.peak", usage_path,
                                 sys.executable, "-m", "image2bim", "run", *args, "--json"], stdout=out, stderr=err)
        code = proc.wait()
        seconds = time.perf_counter() - t0
        if code != 0:
            err.seek(0)
            text = err.read().decode(errors="replace").strip()[-800:]
            raise StageError("bench", f"{name}: run failed (exit {code}): {text}")
        with open(usage_path, encoding="utf-8") as f:
            usage = json.load(f)
    # Linux gives ru_maxrss in KiB.
    return ChildRun(seconds, usage["user_s"] + usage["system_s"], usage["maxrss_kib"] / 1024.0)


def run_child(args: list[str], name: str) -> float:
    """``image2bim run ARGS --json`` in a child process; its peak resident memory, MB (``measured_child``)."""
    return measured_child(args, name).peak_mb


def run_scene(kind: str, scene_dir, run_dir, seed: int = 0, images: int | None = None,
              extra_args=(), child_process: bool = False, progress_bars: bool = False,
              masks=None) -> SceneRun:
    """Render (if needed), run the pipeline with the true masks (or ``masks``), evaluate against the truth.

    ``extra_args``: more ``image2bim run`` flags; only in a child process (in-process runs take the
    scene's own camera and door height with the default options).
    """
    from ..evaluate import evaluate
    from ..schema import load_bim

    scene_dir, run_dir = Path(scene_dir), Path(run_dir)
    t0 = time.perf_counter()
    scene = render_if_needed(kind, scene_dir, seed, images)
    render_seconds = time.perf_counter() - t0
    peak, run = None, None
    if child_process:
        peak = run_child(run_args(scene, scene_dir, run_dir, extra_args, masks), kind)
    else:
        if extra_args:
            raise ValueError("run_scene: extra_args need child_process=True")
        from ..options import RunOptions
        from ..pipeline import run_pipeline
        from ..progress import TerminalProgress

        options = RunOptions.from_values(camera=scene["camera_arg"], door_height=float(scene["door_height_m"]))
        run = run_pipeline(scene_dir / "images", run_dir, masks=masks or scene_dir / "masks", options=options,
                           progress=TerminalProgress() if progress_bars else None)
    metrics = evaluate(load_bim(run_dir / "bim.json"), load_bim(scene_dir / "gt_bim.json"))
    seconds, colmap, counts = stage_records(run_dir)
    return SceneRun(kind, scene_dir, run_dir, run, metrics, seconds, colmap, peak, render_seconds, counts)


def _targets_for(kind: str) -> str:
    from ..synth.buildings import EXTERIORS

    return "exterior" if kind in EXTERIORS else "interior"


def metrics_row(metrics) -> dict:
    """The few figures a bench table shows for one run."""
    s = metrics.summary()
    return {
        "windows": f"{metrics.windows.found}/{metrics.windows.true} (+{metrics.windows.false})",
        "doors": f"{metrics.doors.found}/{metrics.doors.true} (+{metrics.doors.false})",
        "iou": metrics.area.iou,
        "perimeter_error_pct": None if metrics.perimeter.accuracy_pct is None
        else 100.0 - metrics.perimeter.accuracy_pct,
        "center_error_max_cm": None if s["in_plane_m"]["max"] is None else 100.0 * s["in_plane_m"]["max"],
        "height_error_max_cm": None if metrics.walls.height_error_max_m is None
        else 100.0 * metrics.walls.height_error_max_m,
        "walls": f"{metrics.walls.matched}/{metrics.walls.true} ({metrics.walls.predicted})",
        "crossings": len(metrics.crossing_walls),
        "thickness_error_max_cm": None if metrics.thickness is None or metrics.thickness.error_max_m is None
        else 100.0 * metrics.thickness.error_max_m,
        "thickness_measured": None if metrics.thickness is None
        else f"{metrics.thickness.measured}/{metrics.thickness.measured + metrics.thickness.unmeasured}",
        **({} if metrics.rooms is None else {
            "rooms": f"{metrics.rooms.matched}/{metrics.rooms.true} ({metrics.rooms.predicted})",
            "room_iou": metrics.rooms.union_iou, "room_area_error_pct": metrics.rooms.area_error_max_pct}),
    }


def _copy_upstream(src: Path, dst: Path) -> None:
    """Seed ``dst`` with ``src``'s workspace so that a variant run resumes after the shared stages."""
    import shutil

    if dst.exists():
        return
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("*.tmp*"))


def _machine() -> dict:
    import platform

    import numpy

    info = {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform(),
            "numpy": numpy.__version__}
    for mod in ("pycolmap", "open3d"):
        try:
            info[mod] = __import__(mod).__version__
        except Exception as exc:  # a missing optional library is reported, not fatal
            info[mod] = f"unavailable ({type(exc).__name__})"
    return info


def _backend_figures(sr: SceneRun) -> dict:
    """What the reconstruction produced: points in the cloud and, for the NeRF, its quality and memory."""
    cloud = sr.stage_counts.get("nerf") or sr.stage_counts.get("cloud") or {}
    keys = ("points", "psnr_db", "ssim", "train_seconds", "device", "peak_gpu_bytes", "steps")
    return {k: cloud[k] for k in keys if k in cloud}


def bench(out, scenes, seed=0, images=None, openings=("lift", "dbscan"), mask_noise=(),
          backends=("sparse",), nerf_preset=None) -> dict:
    """Run every scene and variant; returns the JSON-ready report that ``format_bench`` prints."""
    from ..evaluate import check_targets

    out = Path(out)
    report = {"machine": _machine(), "seed": seed, "scenes": []}
    for kind in scenes:
        scene_dir = out / kind / "scene"
        for backend in backends:
            main_method = openings[0]
            run_dir = out / kind / f"run-{backend}-{main_method}"
            backend_args = ["--backend", backend]
            if backend == "nerf" and nerf_preset:
                backend_args += ["--nerf-preset", nerf_preset]
            try:
                sr = run_scene(kind, scene_dir, run_dir, seed=seed, images=images, child_process=True,
                               extra_args=["--openings", main_method, *backend_args])
            except StageError as exc:
                # A backend that fails on a scene is a result too (the sparse path on blank walls).
                seconds, colmap, _ = stage_records(run_dir)
                report["scenes"].append({
                    "kind": kind, "backend": backend, "openings": main_method, "metrics": None,
                    "targets_missed": [str(exc).split(": ", 2)[-1][-300:]], "stage_seconds": seconds,
                    "total_seconds": sum(seconds.values()), "colmap_seconds": colmap,
                    "own_seconds": sum(seconds.values()) - colmap, "peak_rss_mb": None,
                    "reconstruction": {}, "variants": []})
                continue
            total = sum(sr.stage_seconds.values())
            entry = {
                "kind": kind, "backend": backend, "openings": main_method,
                "metrics": metrics_row(sr.metrics), "targets_missed": check_targets(sr.metrics, _targets_for(kind)),
                "stage_seconds": sr.stage_seconds, "total_seconds": total,
                "colmap_seconds": sr.colmap_seconds, "own_seconds": total - sr.colmap_seconds,
                "feature_seconds": feature_seconds(sr.stage_counts),
                "peak_rss_mb": sr.peak_rss_mb, "render_seconds": sr.render_seconds,
                "reconstruction": _backend_figures(sr), "variants": [],
            }
            for method in openings[1:]:
                alt_dir = out / kind / f"run-{backend}-{method}"
                _copy_upstream(run_dir, alt_dir)
                alt = run_scene(kind, scene_dir, alt_dir, seed=seed, images=images, child_process=True,
                                extra_args=["--openings", method, *backend_args])
                entry["variants"].append({"variant": f"openings={method}", "metrics": metrics_row(alt.metrics),
                                          "targets_missed": check_targets(alt.metrics, _targets_for(kind))})
            for level in mask_noise:
                entry["variants"].append(_noise_variant(kind, scene_dir, run_dir, out, level, seed, images,
                                                        main_method, backend_args))
            report["scenes"].append(entry)
    return report


def _noise_variant(kind, scene_dir, run_dir, out, level, seed, images, method, backend_args) -> dict:
    """Rerun from the cloud stage on with the true masks degraded at ``level`` (poses are reused)."""
    from ..evaluate import check_targets
    from ..segment.noise import degrade_mask_folder

    noisy = out / kind / f"masks-noise-{level:g}"
    if not noisy.exists():
        tmp_dir = noisy.with_name(noisy.name + ".tmp")
        degrade_mask_folder(scene_dir / "masks", tmp_dir, level, seed=seed)
        os.replace(tmp_dir, noisy)  # a killed bench leaves no half-degraded folder under the final name
    alt_dir = run_dir.with_name(f"{run_dir.name}-noise-{level:g}")
    _copy_upstream(run_dir, alt_dir)
    variant = f"mask-noise={level:g}"
    try:
        alt = run_scene(kind, scene_dir, alt_dir, seed=seed, images=images, child_process=True,
                        extra_args=["--openings", method, *backend_args], masks=noisy)
    except StageError as exc:
        return {"variant": variant, "error": str(exc)[-400:]}
    return {"variant": variant, "metrics": metrics_row(alt.metrics),
            "targets_missed": check_targets(alt.metrics, _targets_for(kind))}


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def _layout_table(report: dict) -> list[str]:
    """Walls, thickness, crossings and rooms per main run (issue 13), for scenes whose truth has
    thickness or rooms."""
    rows = [e for e in report["scenes"] if e.get("metrics") and (e["metrics"].get("rooms")
                                                                 or e["metrics"].get("thickness_measured"))]
    if not rows:
        return []
    head = (f"{'scene':<12}{'walls ok/true (pred)':>22}{'cross':>6}{'thick n':>8}{'thick cm':>9}"
            f"{'rooms':>10}{'room IoU':>9}{'area %':>8}")
    lines = ["walls and rooms (thickness: |error| max over walls measured on both sides)", head, "-" * len(head)]
    for e in rows:
        m = e["metrics"]
        lines.append(f"{e['kind']:<12}{m['walls']:>22}{m['crossings']:>6}{m.get('thickness_measured') or '-':>8}"
                     f"{_fmt(m.get('thickness_error_max_cm'), '.1f'):>9}{m.get('rooms', '-'):>10}"
                     f"{_fmt(m.get('room_iou'), '.4f'):>9}{_fmt(m.get('room_area_error_pct'), '.2f'):>8}")
    return lines + [""]


def format_bench(report: dict) -> str:
    """Terminal tables: one metrics row per run and variant, then time and memory per scene."""
    lines = [f"image2bim bench  (python {report['machine']['python']}, {report['machine']['cpus']} cpus, "
             f"pycolmap {report['machine'].get('pycolmap')}, open3d {report['machine'].get('open3d')})", ""]
    head = f"{'scene':<12}{'variant':<18}{'windows':>12}{'doors':>9}{'IoU':>7}{'perim%':>8}{'ctr cm':>8}{'h cm':>6}"
    lines += [head, "-" * len(head)]
    for e in report["scenes"]:
        rows = [(f"{e['backend']} {e['openings']}", e["metrics"], e["targets_missed"])]
        rows += [(v["variant"], v.get("metrics"), v.get("targets_missed", [v.get("error", "")]))
                 for v in e["variants"]]
        for name, m, missed in rows:
            if m is None:
                lines.append(f"{e['kind']:<12}{name:<18}  failed: {missed[0][:40]}")
                continue
            lines.append(f"{e['kind']:<12}{name:<18}{m['windows']:>12}{m['doors']:>9}{_fmt(m['iou'], '.4f'):>7}"
                         f"{_fmt(m['perimeter_error_pct'], '.2f'):>8}{_fmt(m['center_error_max_cm'], '.1f'):>8}"
                         f"{_fmt(m['height_error_max_cm'], '.1f'):>6}" + ("" if not missed else "  *"))
    missed = []
    for e in report["scenes"]:
        runs = [(f"{e['backend']} {e['openings']}", e["targets_missed"])]
        runs += [(v["variant"], v.get("targets_missed") or ([v["error"]] if v.get("error") else []))
                 for v in e["variants"]]
        for name, misses in runs:
            if misses:
                more = f" (+{len(misses) - 1} more)" if len(misses) > 1 else ""
                missed.append(f"  {e['kind']} {name}: {misses[0][:70]}{more}")
    lines += ["", "* misses a target of issue 3:" if missed else "every run meets the targets of issue 3"]
    lines += missed
    lines.append("")
    lines += _layout_table(report)
    stages = []
    for e in report["scenes"]:
        for s in e["stage_seconds"]:
            if s not in stages:
                stages.append(s)
    label = {"doors_lifted": "door h"}  # the door heights measured on the walls (rescale.lifted_doors)
    head = (f"{'scene':<19}" + "".join(f"{label.get(s, s)[:8]:>9}" for s in stages)
            + f"{'total':>8}{'colmap':>8}{'sift':>6}{'own/col':>8}{'peak MB':>9}")
    lines += ["wall time per stage, seconds (child process per scene)", head, "-" * len(head)]
    for e in report["scenes"]:
        sift = e.get("feature_seconds", 0.0)
        ratio = (e["own_seconds"] - sift) / e["colmap_seconds"] if e["colmap_seconds"] else None
        name = f"{e['kind']} {e['backend']}"
        lines.append(f"{name:<19}" + "".join(f"{_fmt(e['stage_seconds'].get(s), '.2f'):>9}" for s in stages)
                     + f"{e['total_seconds']:>8.1f}{e['colmap_seconds']:>8.1f}{sift:>6.1f}{_fmt(ratio, '.2f'):>8}"
                     f"{_fmt(e['peak_rss_mb'], '.0f'):>9}")
    lines.append("colmap: pycolmap's matching and mapping; sift: OpenCV's feature extraction, which took the place")
    lines.append("of pycolmap's; own/col: everything else over colmap (target 0.1)")
    lines.append("peak MB: the run's peak resident memory (target < 2048 on the interior scene)")
    if any(e["backend"] != "sparse" for e in report["scenes"]) or len({e["backend"] for e in report["scenes"]}) > 1:
        head = f"{'scene':<12}{'backend':<9}{'points':>9}{'PSNR dB':>9}{'SSIM':>7}{'train s':>9}{'GPU MB':>8}  device"
        lines += ["", "reconstruction backends", head, "-" * len(head)]
        for e in report["scenes"]:
            r = e.get("reconstruction", {})
            gpu = r.get("peak_gpu_bytes")
            lines.append(f"{e['kind']:<12}{e['backend']:<9}{_fmt(r.get('points'), 'd'):>9}"
                         f"{_fmt(r.get('psnr_db'), '.2f'):>9}{_fmt(r.get('ssim'), '.3f'):>7}"
                         f"{_fmt(r.get('train_seconds'), '.1f'):>9}{_fmt(gpu / 2**20 if gpu else None, '.0f'):>8}"
                         f"  {r.get('device', '-')}")
    return "\n".join(lines)
