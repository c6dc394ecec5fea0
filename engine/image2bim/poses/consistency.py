"""Where the model contradicts the photos: pairs whose own geometry turns one camera against the other
differently from the model.

A verified pair with many inliers knows its relative rotation well from the two photos alone (its
essential matrix). Incremental mapping can still place a block of frames wrongly when it hangs on the
rest by a weak link (a doorway: few points seen from both sides), and the model then turns those
frames against their neighbours by tens of degrees while the pair's own geometry says otherwise. On an
unseen apartment (seed 31) the pair frame_0010/frame_0011, 719 inliers, was 82 degrees off, and the room
those frames see came out rotated (footprint IoU 0.53); on four good runs (a 100-photo facade, two
rooms, apartment seed 5; 65-178 pairs of at least 100 inliers each) no such pair was more than 1.9
degrees off, and on the 11 real Sceaux photos (43 such pairs) 4.4 degrees.
``contradicted_pairs`` lists them for the stage record and the run's last lines; it changes nothing.
"""

from __future__ import annotations

import numpy as np

_W = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def essential_rotations(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two rotations an essential matrix allows (the twisted pair; camera 2 from camera 1)."""
    U, _, Vt = np.linalg.svd(np.asarray(E, float))
    if np.linalg.det(U) < 0:
        U = -U
    if np.linalg.det(Vt) < 0:
        Vt = -Vt
    return U @ _W @ Vt, U @ _W.T @ Vt


def rotation_angle_deg(R: np.ndarray) -> float:
    """The angle of a rotation matrix, degrees."""
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


def disagreement_deg(E: np.ndarray, R1_from_world: np.ndarray, R2_from_world: np.ndarray) -> float:
    """How far (degrees) the model's rotation of camera 2 against camera 1 is from the nearer of the
    two the pair's essential matrix allows."""
    model = R2_from_world @ R1_from_world.T
    return min(rotation_angle_deg(model.T @ R) for R in essential_rotations(E))


def contradicted_pairs(database, rec, name_of: dict[str, str], min_inliers: int, max_deg: float) -> list[dict]:
    """The calibrated verified pairs of at least ``min_inliers`` inliers, both images in ``rec``, that
    the model turns more than ``max_deg`` from their own geometry, worst first:
    ``{"frames": [a, b], "inliers": n, "off_deg": d}`` (frame names through ``name_of``)."""
    import pycolmap

    images = {im.image_id: im for im in rec.images.values() if im.has_pose}
    db = pycolmap.Database.open(str(database))
    try:
        pair_ids, inliers = db.read_two_view_geometry_num_inliers()
        found = []
        for pair_id, n in zip(pair_ids, inliers):
            if int(n) < min_inliers:
                continue
            a, b = pycolmap.pair_id_to_image_pair(int(pair_id))
            if a not in images or b not in images:
                continue
            geometry = db.read_two_view_geometry(a, b)
            if geometry.config != pycolmap.TwoViewGeometryConfiguration.CALIBRATED:
                continue  # a plane or a pure turn: its essential matrix does not fix the rotation
            off = disagreement_deg(geometry.E, images[a].cam_from_world().rotation.matrix(),
                                   images[b].cam_from_world().rotation.matrix())
            if off > max_deg:
                found.append({"frames": [name_of.get(images[a].name, images[a].name),
                                         name_of.get(images[b].name, images[b].name)],
                              "inliers": int(n), "off_deg": round(off, 2)})
    finally:
        db.close()
    return sorted(found, key=lambda p: -p["off_deg"])
