"""``image2bim bench --scan``: synthetic terrestrial scans of the bench buildings, run alone.

Each scene is scanned (``synth.scan``, cached in OUT/KIND/scan-LABELS), run by ``image2bim run
--cloud FILE --ifc`` in a child process (its peak resident memory and CPU seconds are its own), and
evaluated against the truth; the IFC file is validated and read back. Unlabelled scans go through
labels by geometry and openings by holes; labelled ones are also moved into an arbitrary similarity
frame (rotated, shifted and scaled by ``SIMILARITY_SCALE``) and run with ``--scale``, as a labelled
export from another tool would come.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from pathlib import Path

import numpy as np


SIMILARITY_SCALE = 0.37
"""Units per metre of the similarity frame a labelled scan is moved into."""


def _similar(src: Path, dst: Path, seed: int) -> None:
    """The labelled PLY ``src`` rotated (about all axes), shifted and scaled into ``dst``."""
    from scipy.spatial.transform import Rotation

    from ..artifacts.cloud import read_cloud, write_cloud

    cloud = read_cloud(src)
    rot = Rotation.random(random_state=seed).as_matrix()
    m = np.eye(4)
    m[:3, :3] = SIMILARITY_SCALE * rot
    m[:3, 3] = [12.5, -40.0, 3.0]
    write_cloud(dst, cloud.transformed(m))


def scan_bench(out, scenes, points: int = 10_000_000, seed: int = 0, labelled=(False, True)) -> dict:
    from ..evaluate import evaluate
    from . import measured_child
    from ..ifc import read_ifc, round_trip_error, validate_ifc
    from ..schema import load_bim
    from ..synth.scan import scan_scene

    out = Path(out)
    report = {"points": points, "seed": seed, "cpus": os.cpu_count(), "runs": []}
    for kind in scenes:
        for lab in labelled:
            scene_dir = out / kind / f"scan-{'labelled' if lab else 'unlabelled'}"
            info_path = scene_dir / "scan.json"
            info = json.loads(info_path.read_text()) if info_path.exists() else None
            sim = scene_dir / "similar.ply"
            if not info or info.get("points_requested") != points or info.get("seed") != seed:
                sim.unlink(missing_ok=True)  # moved from the scan it replaces
                t0 = time.perf_counter()
                info = scan_scene(kind, scene_dir, seed=seed, points=points, fmt="ply" if lab else "e57",
                                  labelled=lab)
                info["points_requested"] = points
                info["scan_seconds"] = round(time.perf_counter() - t0, 1)
                info_path.write_text(json.dumps(info, indent=2))
            cloud = scene_dir / info["file"]
            variants = [("metric", cloud, [])]
            if lab:
                if not sim.exists():
                    _similar(cloud, sim, seed)
                variants.append(("similarity", sim, ["--scale", f"{1 / SIMILARITY_SCALE:.12g}"]))
            for frame, path, extra in variants:
                run_dir = out / kind / f"run-{'labelled' if lab else 'unlabelled'}-{frame}"
                shutil.rmtree(run_dir, ignore_errors=True)  # a fresh run: a resumed one would time nothing
                used = measured_child(["--cloud", str(path), "--out", str(run_dir), "--ifc", *extra],
                                      f"{kind} {frame}")
                gt = load_bim(scene_dir / "gt_bim.json")
                pred = load_bim(run_dir / "bim.json")
                m = evaluate(pred, gt)
                s = m.summary()
                ifc = run_dir / "bim.ifc"
                report["runs"].append({
                    "scene": kind, "labelled": lab, "frame": frame, "format": path.suffix[1:],
                    "points": info["points"], "iou": m.area.iou,
                    "windows": f"{m.windows.found}/{m.windows.true} (+{m.windows.false})",
                    "doors": f"{m.doors.found}/{m.doors.true} (+{m.doors.false})",
                    "centre_error_max_cm": None if s["in_plane_m"]["max"] is None else 100 * s["in_plane_m"]["max"],
                    "seconds": round(used.seconds, 1), "cpu_seconds": round(used.cpu_seconds, 1),
                    "peak_mb": round(used.peak_mb),
                    "ifc_errors": len(validate_ifc(ifc)),
                    "ifc_round_trip_mm": round(1000 * round_trip_error(json.loads((run_dir / "bim.json").read_text()),
                                                                      read_ifc(ifc)), 4),
                    "command": f"image2bim run --cloud {path} --out {run_dir} --ifc {' '.join(extra)}".strip()})
    return report


def format_scan_bench(report: dict) -> str:
    head = (f"{'scene':<8}{'labels':<11}{'frame':<11}{'points':>11}{'IoU':>8}{'windows':>13}{'doors':>10}"
            f"{'ctr max cm':>11}{'s':>7}{'cpu s':>7}{'peak MB':>8}{'ifc err':>8}{'rt mm':>7}")
    rows = [head]
    for r in report["runs"]:
        ctr = "-" if r["centre_error_max_cm"] is None else f"{r['centre_error_max_cm']:.1f}"
        iou = "-" if r["iou"] is None or (isinstance(r["iou"], float) and math.isnan(r["iou"])) else f"{r['iou']:.4f}"
        rows.append(f"{r['scene']:<8}{'yes' if r['labelled'] else 'no':<11}{r['frame']:<11}{r['points']:>11,}{iou:>8}"
                    f"{r['windows']:>13}{r['doors']:>10}{ctr:>11}{r['seconds']:>7.1f}{r['cpu_seconds']:>7.1f}"
                    f"{r['peak_mb']:>8}{r['ifc_errors']:>8}{r['ifc_round_trip_mm']:>7.3f}")
    return "\n".join(rows)
