"""Scenes rendered, run and evaluated: the shared core of ``image2bim demo`` and ``image2bim bench``.

The bench measures what unit tests must not: wall time per stage, the share spent inside pycolmap,
and peak memory. Each scene's pipeline runs in a child process so that its peak resident memory
(``os.wait4``'s ``ru_maxrss``) belongs to that scene alone.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import StageError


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

    def to_dict(self) -> dict:
        return {"kind": self.kind, "scene": str(self.scene_dir), "run": str(self.run_dir),
                "metrics": self.metrics.to_dict(), "stage_seconds": self.stage_seconds,
                "colmap_seconds": self.colmap_seconds, "peak_rss_mb": self.peak_rss_mb,
                "render_seconds": self.render_seconds}


def render_if_needed(kind: str, scene_dir: Path, seed: int, images: int | None, size=(640, 480),
                     mask_format: str = "ids") -> dict:
    """Render the scene unless the folder already holds the same one; returns scene.json."""
    from .synth import render_scene

    scene_json = scene_dir / "scene.json"
    if scene_json.exists():
        scene = json.loads(scene_json.read_text(encoding="utf-8"))
        same = (scene.get("kind") == kind and scene.get("seed") == seed
                and (images is None or scene.get("images", scene.get("image_count")) == images))
        if same and (scene_dir / "gt_bim.json").exists():
            return scene
    render_scene(kind, scene_dir, seed=seed, images=images, size=size, mask_format=mask_format)
    return json.loads(scene_json.read_text(encoding="utf-8"))


def run_args(scene: dict, scene_dir: Path, run_dir: Path, extra=()) -> list[str]:
    return [str(scene_dir / "images"), "--out", str(run_dir), "--masks", str(scene_dir / "masks"),
            "--camera", scene["camera_arg"], "--door-height", str(scene["door_height_m"]), *extra]


def stage_records(run_dir: Path) -> tuple[dict, float]:
    """Per-stage seconds from the workspace's stage records, and the pycolmap seconds."""
    from .stages import read_record
    from .workspace import Workspace

    ws = Workspace(run_dir)
    seconds, colmap = {}, 0.0
    for path in sorted(ws.stages_dir.glob("*.json")):
        rec = read_record(ws, path.stem) or {}
        seconds[path.stem] = rec.get("seconds", 0.0)
        colmap += float(rec.get("counts", {}).get("colmap_seconds", 0.0))
    return seconds, colmap


def run_scene(kind: str, scene_dir, run_dir, seed: int = 0, images: int | None = None,
              extra_args=(), child_process: bool = False, progress_bars: bool = False) -> SceneRun:
    """Render (if needed), run the pipeline with the true masks, evaluate against the truth."""
    from .evaluate import evaluate
    from .schema import load_bim

    scene_dir, run_dir = Path(scene_dir), Path(run_dir)
    t0 = time.perf_counter()
    scene = render_if_needed(kind, scene_dir, seed, images)
    render_seconds = time.perf_counter() - t0
    args = run_args(scene, scene_dir, run_dir, extra_args)
    peak, run = None, None
    if child_process:
        import tempfile

        with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
            proc = subprocess.Popen([sys.executable, "-m", "image2bim", "run", *args, "--json"],
                                    stdout=out, stderr=err)
            # wait4 gives this child's own peak resident set (kilobytes on Linux).
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            peak = usage.ru_maxrss / 1024.0
            if proc.returncode != 0:
                err.seek(0)
                text = err.read().decode(errors="replace").strip()[-800:]
                raise StageError("bench", f"{kind}: run failed (exit {proc.returncode}): {text}")
    else:
        from .cli.run import options_from_args, register
        import argparse

        parser = argparse.ArgumentParser()
        register(parser.add_subparsers())
        ns = parser.parse_args(["run", *args])
        from .pipeline import run_pipeline
        from .progress import TerminalProgress

        run = run_pipeline(ns.images, ns.out, masks=ns.masks, options=options_from_args(ns),
                           progress=TerminalProgress() if progress_bars else None)
    metrics = evaluate(load_bim(run_dir / "bim.json"), load_bim(scene_dir / "gt_bim.json"))
    seconds, colmap = stage_records(run_dir)
    return SceneRun(kind, scene_dir, run_dir, run, metrics, seconds, colmap, peak, render_seconds)
