"""Joining the models a mapping leaves apart (``poses.join``).

The small room's model (20 frames) is cut into two, as a walk through a doorway leaves them: frames
0-11 in one, 9-19 (or 12-19, none in common) in the other, moved by a similarity (turned 40 degrees,
2.5 times the size, shifted) so that only their shared points can bring them together. Joined, every
frame is back where the whole model put it.
"""

from dataclasses import replace

import numpy as np
import pytest


def _centres(rec) -> dict:
    return {rec.image(i).name: np.asarray(rec.image(i).projection_center()) for i in rec.reg_image_ids()}


def _aligned_error(got: dict, truth: dict) -> float:
    """The largest camera-centre distance after the best similarity, over the truth's camera spread."""
    from image2bim.orient.geo import similarity_3d

    names = sorted(truth)
    a, b = np.array([got[n] for n in names]), np.array([truth[n] for n in names])
    s, R, t = similarity_3d(a, b)
    spread = np.median(np.linalg.norm(b - b.mean(axis=0), axis=1))
    return float(np.linalg.norm(s * a @ R.T + t - b, axis=1).max() / spread)


def _part(rec, keep: set, moved=False):
    import pycolmap

    part = pycolmap.Reconstruction(rec)
    for i in list(part.reg_image_ids()):
        if part.image(i).name not in keep:
            part.deregister_frame(part.image(i).frame_id)
    if moved:
        turn = pycolmap.Rotation3d(np.array([0.0, np.sin(np.radians(20)), 0.0, np.cos(np.radians(20))]))
        part.transform(pycolmap.Sim3d(2.5, turn, np.array([3.0, -1.0, 7.0])))
    return part


def _names(rec, frames) -> set:
    order = sorted(rec.image(i).name for i in rec.reg_image_ids())
    return {order[k] for k in frames}


@pytest.mark.slow
@pytest.mark.parametrize("second", [range(9, 20), range(12, 20)], ids=["three-in-common", "none-in-common"])
def test_two_parts_of_a_model_join_back_into_it(small_room_sfm, tmp_path, second):
    import pycolmap

    from image2bim.poses.join import join_models
    from image2bim.poses.mapping import mapping_options

    ws, options = small_room_sfm.ws, small_room_sfm.options
    whole = pycolmap.Reconstruction(str(ws.sfm / "0"))
    big = _part(whole, _names(whole, range(0, 12)))
    small = _part(whole, _names(whole, second), moved=True)
    assert _aligned_error(_centres(big), {n: c for n, c in _centres(whole).items() if n in _centres(big)}) < 1e-6
    image_dir = small_room_sfm.frames.frames[0].path.parent
    # A run's cancel token, not cancelled: the join watches it between its rounds.
    joined, joins, set_aside = join_models(big, [small], ws.sfm / "database.db", image_dir,
                                           mapping_options(options), options, str(tmp_path),
                                           token=pycolmap.CancellationToken())
    assert joined.num_reg_images() == 20 and not set_aside
    assert joins[0].images == 20 - 12 and joins[0].agreeing >= options.join_min_inliers
    assert _aligned_error(_centres(joined), _centres(whole)) < 0.01
    assert joined.num_points3D() > 0.8 * whole.num_points3D()


@pytest.mark.slow
@pytest.mark.parametrize("second", [range(9, 20), range(12, 20)], ids=["three-in-common", "none-in-common"])
def test_the_shared_points_give_the_similarity_that_undoes_the_move(small_room_sfm, second):
    import pycolmap

    from image2bim.poses.join import shared_points, similarity

    ws, options = small_room_sfm.ws, small_room_sfm.options
    whole = pycolmap.Reconstruction(str(ws.sfm / "0"))
    big, small = _part(whole, _names(whole, range(0, 12))), _part(whole, _names(whole, second), True)
    shared = shared_points(ws.sfm / "database.db", big, small)
    sim, agreeing = similarity(big, shared, options)
    assert len(shared.big) > 200 and agreeing >= 0.9 * len(shared.big)
    assert float(sim.scale) == pytest.approx(1 / 2.5, rel=2e-3)
    angle = np.degrees(2 * np.arccos(min(1.0, abs(float(np.asarray(sim.rotation.quat)[3])))))
    assert angle == pytest.approx(40.0, abs=0.2)


@pytest.mark.slow
def test_a_part_that_too_few_shared_points_agree_with_is_set_aside(small_room_sfm, tmp_path):
    import pycolmap
    from dataclasses import replace

    from image2bim.poses.join import join_models
    from image2bim.poses.mapping import mapping_options

    ws = small_room_sfm.ws
    options = replace(small_room_sfm.options, join_min_inliers=1_000_000)
    whole = pycolmap.Reconstruction(str(ws.sfm / "0"))
    big, small = _part(whole, _names(whole, range(0, 12))), _part(whole, _names(whole, range(12, 20)), True)
    joined, joins, set_aside = join_models(big, [small], ws.sfm / "database.db",
                                           small_room_sfm.frames.frames[0].path.parent, mapping_options(options),
                                           options, str(tmp_path))
    assert joined is big and joins == []
    assert set_aside[0]["images"] == 8 and "need 1000000" in set_aside[0]["reason"]


@pytest.mark.slow
def test_a_join_that_contradicts_strongly_matched_pairs_is_set_aside(small_room_sfm, tmp_path):
    import pycolmap

    from image2bim.poses.join import join_models
    from image2bim.poses.mapping import mapping_options

    ws, options = small_room_sfm.ws, small_room_sfm.options
    whole = pycolmap.Reconstruction(str(ws.sfm / "0"))
    big, small = _part(whole, _names(whole, range(0, 12))), _part(whole, _names(whole, range(9, 20)), True)

    def check(model):  # the joined model (20 frames) contradicts a pair; the part alone does not
        return [{"frames": ["a", "b"]}] if model.num_reg_images() == 20 else []

    joined, joins, set_aside = join_models(big, [small], ws.sfm / "database.db",
                                           small_room_sfm.frames.frames[0].path.parent, mapping_options(options),
                                           options, str(tmp_path), check)
    assert joined is big and joins == []
    assert "contradicts 1 strongly matched pair" in set_aside[0]["reason"]


def test_the_run_names_a_model_it_could_not_join(tmp_path):
    from image2bim.pipeline import pose_warnings
    from image2bim.stages import record_stage
    from image2bim.workspace import Workspace

    ws = Workspace(tmp_path / "ws").create()
    aside = [{"images": 27, "reason": "9 of 34 shared points agree (need 17)"}]
    left_out = [f"frame_{i:04d}" for i in range(63, 90)]
    record_stage(ws, "poses", {}, [], 1.0, {"join_set_aside": aside, "unregistered": left_out})
    assert pose_warnings(ws).endswith("WARNING: 27 frame(s) mapped as a model of their own could not be joined to "
                                      "the rest: 9 of 34 shared points agree (need 17) (take more photos where the "
                                      "walk passes between them)\n")
    # The second pass placed them after all: nothing was left out, nothing to warn of.
    record_stage(ws, "poses", {}, [], 1.0, {"join_set_aside": aside, "unregistered": []})
    assert pose_warnings(ws) == ""


@pytest.mark.slow
def test_a_cancelled_run_stops_the_join(small_room_sfm, tmp_path):
    import pycolmap

    from image2bim.poses.join import join_models
    from image2bim.poses.mapping import mapping_options

    ws, options = small_room_sfm.ws, small_room_sfm.options
    whole = pycolmap.Reconstruction(str(ws.sfm / "0"))
    big = _part(whole, _names(whole, range(0, 12)))
    small = _part(whole, _names(whole, range(9, 20)), moved=True)
    token = pycolmap.CancellationToken()
    token.cancel()
    with pytest.raises(InterruptedError):
        join_models(big, [small], ws.sfm / "database.db", small_room_sfm.frames.frames[0].path.parent,
                    mapping_options(options), options, str(tmp_path), token=token)


def test_a_cancel_during_a_round_stops_before_the_next_and_reaches_the_bundle_adjustment(small_room_sfm, tmp_path,
                                                                                       monkeypatch):
    """The cancel comes after the first round's bundle adjustment: the bundle adjustment was given the
    token, and no second round starts (a token cancelled before the join is stopped by pycolmap's own
    triangulation, which the test above shows)."""
    import pycolmap

    from image2bim.poses import join
    from image2bim.poses.mapping import mapping_options

    ws, options = small_room_sfm.ws, small_room_sfm.options
    whole = pycolmap.Reconstruction(str(ws.sfm / "0"))
    token = pycolmap.CancellationToken()
    given = []
    real = pycolmap.bundle_adjustment

    def adjust_then_cancel(rec, adjust, cancellation_token=None):
        given.append(cancellation_token)
        real(rec, adjust, cancellation_token=cancellation_token)
        token.cancel()

    monkeypatch.setattr(pycolmap, "bundle_adjustment", adjust_then_cancel)
    with pytest.raises(InterruptedError, match="cancelled while joining"):
        join.refine(whole, ws.sfm / "database.db", small_room_sfm.frames.frames[0].path.parent,
                    mapping_options(options), replace(options, join_rounds=3), str(tmp_path), token=token)
    assert given == [token]
    assert (tmp_path / "round-0").is_dir() and not (tmp_path / "round-1").exists()
