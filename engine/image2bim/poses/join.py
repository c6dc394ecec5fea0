"""Joining the models that mapping leaves apart: each smaller one moved onto the largest through the
points they share, then triangulated and adjusted as one.

COLMAP's incremental mapper grows a model from a seed pair and starts another when no frame left will
register into it. A walk through a doorway does this: the few points seen from both rooms do not place
the next room's first frame (30 inliers), so the first pass ends with two models (an unseen apartment,
seed 31: 63 and 29 of 90 frames, two photos in both), each right on its own (camera centres within
3 mm of the truth after a similarity each), and only the largest was kept. The second pass, with its
weak-view settings, then placed the other room's frames turned 82 degrees (``poses.consistency``).

``join_models`` finds the points two models share: a photo of each whose verified matches tie a
keypoint with a 3D point in one model to a keypoint with a 3D point in the other, and a photo both
hold, whose keypoint has a point in each. The similarity between the models comes from those pairs
of points (pycolmap's LO-RANSAC, ``estimate_sim3d_robust``, then a fit to the pairs it keeps); it is
used when ``join_min_inliers`` of them, and ``join_min_inlier_ratio`` of all, land within
``join_max_reproj_px`` of their keypoint in the larger model's photo. The smaller model's photos are added (one that both hold keeps the larger
model's pose), every point is triangulated again from the database's matches with the poses fixed,
so tracks now run through the doorway, and a bundle adjustment with a robust (Cauchy) loss refines
all of it, ``join_rounds`` times. Models are in pycolmap's own frame and units (the sfm frame).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SharedPoints:
    """Pairs of 3D points, one in each model, that one keypoint's matches tie together.

    ``small``, ``big`` (n, 3): the point in the smaller and the larger model (each model's frame);
    ``image`` (n,) the id of a photo of the larger model that sees the big point at ``xy`` (n, 2),
    pixels (COLMAP's: the image corner at 0, pixel centres at +0.5).
    """

    small: np.ndarray
    big: np.ndarray
    image: np.ndarray
    xy: np.ndarray


@dataclass(frozen=True)
class Join:
    """One model joined onto the kept one: its photos added and the shared points that agreed."""

    images: int
    shared_points: int
    agreeing: int

    def as_dict(self) -> dict:
        return {"images": self.images, "shared_points": self.shared_points, "agreeing": self.agreeing}


def _point_ids(image) -> np.ndarray:
    """Each keypoint's 3D point id in its model, -1 where it has none."""
    return np.array([p.point3D_id if p.has_point3D() else -1 for p in image.points2D], np.int64)


def shared_points(database, big, small) -> SharedPoints:
    """The pairs of points ``big`` and ``small`` (pycolmap Reconstructions of one database) share
    (module docstring), each pair once."""
    import pycolmap

    in_big = {i: big.image(i) for i in big.reg_image_ids()}
    in_small = {i: small.image(i) for i in small.reg_image_ids()}
    ids: dict = {}

    def point_ids(rec_images, i):
        key = (id(rec_images), i)
        if key not in ids:
            ids[key] = _point_ids(rec_images[i])
        return ids[key]

    found = []  # (big point ids, small point ids, big image id, big keypoint indices)
    db = pycolmap.Database.open(str(database))
    try:
        pair_ids, _ = db.read_two_view_geometry_num_inliers()
        for pair_id in pair_ids:
            a, b = pycolmap.pair_id_to_image_pair(int(pair_id))
            ways = [(x, y, col) for x, y, col in ((a, b, 0), (b, a, 1)) if x in in_big and y in in_small
                    and not (x in in_small and y in in_big)]
            if not ways:
                continue
            matches = np.asarray(db.read_two_view_geometry(a, b).inlier_matches, np.int64).reshape(-1, 2)
            for x, y, col in ways:
                kx, ky = matches[:, col], matches[:, 1 - col]
                found.append((point_ids(in_big, x)[kx], point_ids(in_small, y)[ky], x, kx))
    finally:
        db.close()
    for c in sorted(set(in_big) & set(in_small)):
        k = np.arange(len(in_big[c].points2D))
        found.append((point_ids(in_big, c), point_ids(in_small, c), c, k))
    if not found:
        return SharedPoints(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros((0, 2)))
    pb = np.concatenate([f[0] for f in found])
    ps = np.concatenate([f[1] for f in found])
    image = np.concatenate([np.full(len(f[0]), f[2], np.int64) for f in found])
    kp = np.concatenate([f[3] for f in found])
    both = (pb >= 0) & (ps >= 0)
    pb, ps, image, kp = pb[both], ps[both], image[both], kp[both]
    _, first = np.unique(np.stack([pb, ps], axis=1), axis=0, return_index=True)
    first = np.sort(first)
    pb, ps, image, kp = pb[first], ps[first], image[first], kp[first]
    return SharedPoints(np.array([small.point3D(int(i)).xyz for i in ps]).reshape(-1, 3),
                        np.array([big.point3D(int(i)).xyz for i in pb]).reshape(-1, 3), image,
                        np.array([in_big[int(i)].points2D[int(k)].xy for i, k in zip(image, kp)]).reshape(-1, 2))


def reprojection_px(big, shared: SharedPoints, big_from_small) -> np.ndarray:
    """How far (pixels) each small point, moved by ``big_from_small`` (a pycolmap Sim3d), lands from
    its keypoint in the larger model's photo; inf behind the camera."""
    moved = _apply(big_from_small, shared.small)
    out = np.full(len(moved), np.inf)
    for i in np.unique(shared.image):
        sel = np.nonzero(shared.image == i)[0]
        image = big.image(int(i))
        pose = image.cam_from_world()
        R, t = np.asarray(pose.rotation.matrix()), np.asarray(pose.translation)
        cam = moved[sel] @ R.T + t
        ahead = cam[:, 2] > 1e-9
        if not ahead.any():
            continue
        uv = np.asarray(big.camera(image.camera_id).img_from_cam(cam[ahead]), float).reshape(-1, 2)
        out[sel[ahead]] = np.linalg.norm(uv - shared.xy[sel[ahead]], axis=1)
    return out


def _apply(sim, xyz: np.ndarray) -> np.ndarray:
    return float(sim.scale) * np.asarray(xyz, float) @ np.asarray(sim.rotation.matrix()).T + np.asarray(sim.translation)


def similarity(big, shared: SharedPoints, options):
    """(big_from_small Sim3d, agreeing count) when enough shared points agree (module docstring), else
    (None, agreeing count)."""
    import pycolmap

    if len(shared.big) < max(3, options.join_min_inliers):
        return None, 0
    spread = float(np.median(np.linalg.norm(shared.big - np.median(shared.big, axis=0), axis=1)))
    if not spread > 0:  # most shared points coincide: no similarity to find
        return None, 0
    ransac = pycolmap.RANSACOptions()
    ransac.max_error = options.join_ransac_spread_fraction * spread
    ransac.random_seed = int(options.seed)
    found = pycolmap.estimate_sim3d_robust(shared.small, shared.big, ransac)
    if not found or found.get("tgt_from_src") is None:
        return None, 0
    sim = found["tgt_from_src"]
    for _ in range(2):  # fit to the points that agree, and count again
        agree = reprojection_px(big, shared, sim) <= options.join_max_reproj_px
        if agree.sum() < max(3, options.join_min_inliers):
            return None, int(agree.sum())
        refit = pycolmap.estimate_sim3d(shared.small[agree], shared.big[agree])
        if refit is None:
            break
        sim = refit
    n = int((reprojection_px(big, shared, sim) <= options.join_max_reproj_px).sum())
    return (sim, n) if n >= agreeing_needed(len(shared.big), options) else (None, n)


def agreeing_needed(shared: int, options) -> int:
    """Shared points that must agree for a join: ``join_min_inliers``, and ``join_min_inlier_ratio`` of
    the ``shared``."""
    return max(options.join_min_inliers, int(math.ceil(options.join_min_inlier_ratio * shared)))


def _data_lines(path: str) -> list[str]:
    with open(path, encoding="utf-8") as f:
        return [line for line in f if not line.startswith("#")]


def merged(big, small, workdir: str):
    """One Reconstruction of ``big``'s photos and ``small``'s (already moved into ``big``'s frame)
    that ``big`` lacks, without 3D points (its keypoints kept), through COLMAP's text format."""
    import pycolmap

    folders = [os.path.join(workdir, name) for name in ("big", "small", "merged")]
    for folder in folders:
        os.makedirs(folder, exist_ok=True)
    big.write_text(folders[0])
    small.write_text(folders[1])
    out = folders[2]

    def rows(name, keep=None, step=1):
        """``name``'s data rows of both models (``step`` lines a row), the larger's first; ``keep``:
        the ids each model's rows may have (registered frames and images only; a row both models
        have is the larger's)."""
        lines = []
        for folder, wanted in zip(folders[:2], keep or (None, None)):
            rows_here = _data_lines(os.path.join(folder, name))
            for i in range(0, len(rows_here), step):
                key = int(rows_here[i].split()[0])
                if wanted is None or key in wanted:
                    lines += rows_here[i:i + step]
        seen, unique = set(), []
        for i in range(0, len(lines), step):
            key = int(lines[i].split()[0])
            if key not in seen:
                seen.add(key)
                unique += lines[i:i + step]
        return unique

    frames_big, images_big = set(big.reg_frame_ids()), set(big.reg_image_ids())
    for name in ("cameras.txt", "rigs.txt"):
        with open(os.path.join(out, name), "w", encoding="utf-8") as f:
            f.writelines(rows(name))
    with open(os.path.join(out, "frames.txt"), "w", encoding="utf-8") as f:
        f.writelines(rows("frames.txt", (frames_big, set(small.reg_frame_ids()) - frames_big)))
    images = rows("images.txt", (images_big, set(small.reg_image_ids()) - images_big), step=2)
    for i in range(1, len(images), 2):  # keypoints kept, their points dropped: triangulated again
        values = images[i].split()
        values[2::3] = ["-1"] * len(values[2::3])
        images[i] = " ".join(values) + "\n"
    with open(os.path.join(out, "images.txt"), "w", encoding="utf-8") as f:
        f.writelines(images)
    with open(os.path.join(out, "points3D.txt"), "w", encoding="utf-8") as f:
        f.write("")
    return pycolmap.Reconstruction(out)


def refine(rec, database, image_dir, pipeline, options, workdir: str, token=None):
    """``join_rounds`` of triangulating every point again with the poses fixed, then a robust bundle
    adjustment of poses and points (intrinsics refined as the mapper's ``pipeline`` options say).
    ``token``: a pycolmap CancellationToken; once it is cancelled no further round starts."""
    import pycolmap

    adjust = pycolmap.BundleAdjustmentOptions()
    adjust.refine_focal_length = pipeline.ba_refine_focal_length
    adjust.refine_extra_params = pipeline.ba_refine_extra_params
    adjust.refine_principal_point = pipeline.ba_refine_principal_point
    adjust.print_summary = False
    adjust.ceres.loss_function_type = pycolmap.LossFunctionType.CAUCHY
    adjust.ceres.solver_options.num_threads = max(1, int(options.num_threads))
    for r in range(options.join_rounds):
        out = os.path.join(workdir, f"round-{r}")
        os.makedirs(out, exist_ok=True)
        rec = pycolmap.triangulate_points(rec, str(database), str(image_dir), out, clear_points=True,
                                          options=pipeline, cancellation_token=token)
        pycolmap.bundle_adjustment(rec, adjust, cancellation_token=token)
        if token is not None and token.is_cancelled:
            raise InterruptedError("poses: cancelled while joining the models")
    return rec


def join_models(best, others, database, image_dir, pipeline, options, workdir: str, check=None, token=None):
    """``best`` with each of ``others`` that can be joined onto it (largest first): the joined model,
    the ``Join`` of each, and what was set aside (``{"images": n, "reason": ...}``).

    ``check(model)``: the strongly matched pairs a model contradicts (``poses.consistency``); a join
    that makes the model contradict pairs the model before it did not is set aside. ``token``: a
    pycolmap CancellationToken the triangulation and the bundle adjustment watch (a cancel raises
    ``InterruptedError``, as pycolmap's own interrupted calls do)."""
    from .mapping import keep_first_pass

    joins, set_aside = [], []
    contradicted = check(best) if check is not None else None  # of the model joined so far
    for k, other in enumerate(sorted(others, key=lambda r: (-r.num_reg_images(), -r.num_points3D()))):
        extra = len(set(other.reg_image_ids()) - set(best.reg_image_ids()))
        if extra == 0:
            continue
        shared = shared_points(database, best, other)
        sim, agreeing = similarity(best, shared, options)
        if sim is None:
            set_aside.append({"images": extra, "reason": f"{agreeing} of {len(shared.big)} shared points agree "
                                                         f"(need {agreeing_needed(len(shared.big), options)})"})
            continue
        moved = type(other)(other)
        moved.transform(sim)
        here = os.path.join(workdir, f"join-{k}")
        joined = refine(merged(best, moved, here), database, image_dir, pipeline, options, here, token)
        after = check(joined) if check is not None else None
        introduced = keep_first_pass(contradicted, after) if check is not None else None
        if introduced:
            set_aside.append({"images": extra, "reason": f"joined, it contradicts {len(introduced)} strongly "
                                                         "matched pair(s)"})
            continue
        joins.append(Join(joined.num_reg_images() - best.num_reg_images(), len(shared.big), agreeing))
        best, contradicted = joined, after
    return best, joins, set_aside
