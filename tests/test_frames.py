"""Stage "frames": image folders and videos in, frame list and label-id masks out."""

import json

import cv2
import numpy as np
import pytest

from image2bim.errors import InputError
from image2bim.artifacts.frames import load_frames
from image2bim.frames import natural_key, prepare_frames
from image2bim.labels import DOOR, PALETTES, WALL, WINDOW
from image2bim.options import FramesOptions
from image2bim.stages import read_record
from image2bim.workspace import Workspace

W, H = 160, 120


def _image(seed):
    return np.random.default_rng(seed).integers(0, 255, (H, W, 3), dtype=np.uint8)


def _ids_mask():
    """Left third wall, a window block and a door block, background elsewhere."""
    m = np.zeros((H, W), np.uint8)
    m[:, : W // 3] = WALL
    m[20:60, 70:110] = WINDOW
    m[60:120, 120:150] = DOOR
    return m


def _folder(tmp_path, names=("img1", "img2", "img10"), masks=True):
    img_dir, mask_dir = tmp_path / "images", tmp_path / "masks"
    img_dir.mkdir()
    mask_dir.mkdir()
    for i, n in enumerate(names):
        cv2.imwrite(str(img_dir / f"{n}.jpg"), _image(i))
        if masks:
            cv2.imwrite(str(mask_dir / f"{n}.png"), _ids_mask())
    return img_dir, mask_dir


def test_natural_sort_order():
    assert sorted(["img10", "img2", "img1"], key=natural_key) == ["img1", "img2", "img10"]


def test_folder_is_listed_in_natural_order_and_read_in_place(tmp_path):
    img_dir, mask_dir = _folder(tmp_path)
    ws = Workspace(tmp_path / "out").create()
    res = prepare_frames(ws, img_dir, mask_dir)
    assert [f.name for f in res.frames] == ["img1", "img2", "img10"]
    assert res.kind == "folder" and res.masks_written == 3 and not res.skipped
    doc = json.loads(ws.frames_json.read_text())
    assert doc["kind"] == "folder" and doc["source"] == str(img_dir.resolve())
    assert doc["frames"][2] == {"name": "img10", "path": str((img_dir / "img10.jpg").resolve()),
                                "width": W, "height": H}
    assert not ws.frames.exists()  # folder input is not copied
    ids = cv2.imread(str(ws.mask_path("img2")), cv2.IMREAD_UNCHANGED)
    assert ids.dtype == np.uint8 and np.array_equal(ids, _ids_mask())
    assert load_frames(ws) == res.frames


def _png_row_filters(path):
    """The filter byte of each row of an 8-bit grey PNG (0: none)."""
    import struct
    import zlib

    data, idat, width, height = path.read_bytes(), b"", None, None
    at = 8
    while at < len(data):
        length, kind = struct.unpack(">I4s", data[at:at + 8])
        body = data[at + 8:at + 8 + length]
        if kind == b"IHDR":
            width, height = struct.unpack(">II", body[:8])
        elif kind == b"IDAT":
            idat += body
        at += 12 + length
    raw = zlib.decompress(idat)
    return [raw[r * (width + 1)] for r in range(height)]


def test_workspace_masks_are_the_users_ids_in_a_png_without_row_filters(tmp_path):
    """A filtered PNG of 12 MP decodes in 62 ms, an unfiltered one in 11 ms; the stages from cloud to
    openings each decode every mask again."""
    if not hasattr(cv2, "IMWRITE_PNG_FILTER"):
        pytest.skip("this OpenCV writes PNG row filters only as it chooses")
    img_dir, mask_dir = _folder(tmp_path, names=[f"f{i}" for i in range(7)])
    ws = Workspace(tmp_path / "out").create()
    assert prepare_frames(ws, img_dir, mask_dir).masks_written == 7
    for i in range(7):
        path = ws.mask_path(f"f{i}")
        assert np.array_equal(cv2.imread(str(path), cv2.IMREAD_UNCHANGED), _ids_mask())
        assert set(_png_row_filters(path)) == {0}
    # The user's own file, written with OpenCV's defaults, filters its rows.
    assert set(_png_row_filters(mask_dir / "f0.png")) != {0}


def test_of_several_bad_masks_the_first_in_frame_order_is_named(tmp_path):
    """The masks are converted on several threads; the error is still the first bad frame's."""
    img_dir, mask_dir = _folder(tmp_path, names=[f"f{i}" for i in range(12)])
    for i in (9, 4, 7):
        bad = _ids_mask()
        bad[0, 0] = 200 + i
        cv2.imwrite(str(mask_dir / f"f{i}.png"), bad)
    ws = Workspace(tmp_path / "out").create()
    with pytest.raises(InputError, match=r"f4\.png: mask values must be class ids 0\.\.5, found 204$"):
        prepare_frames(ws, img_dir, mask_dir)
    assert not ws.frames_json.exists()


def test_second_run_skips_and_changed_option_reruns(tmp_path):
    img_dir, mask_dir = _folder(tmp_path)
    ws = Workspace(tmp_path / "out").create()
    prepare_frames(ws, img_dir, mask_dir)
    finished = read_record(ws, "frames")["finished_at"]
    mtime = ws.mask_path("img1").stat().st_mtime_ns
    again = prepare_frames(ws, img_dir, mask_dir)
    assert again.skipped and again.masks_written == 0 and len(again.frames) == 3
    assert ws.mask_path("img1").stat().st_mtime_ns == mtime
    assert read_record(ws, "frames")["finished_at"] == finished
    changed = prepare_frames(ws, img_dir, mask_dir, FramesOptions(palette_tolerance=30.0))
    assert not changed.skipped and changed.masks_written == 3
    ws.mask_path("img2").unlink()  # an output deleted by hand is made again
    redone = prepare_frames(ws, img_dir, mask_dir, FramesOptions(palette_tolerance=30.0))
    assert not redone.skipped and ws.mask_path("img2").exists()


@pytest.mark.parametrize("file_name, codec", [("walk.avi", "MJPG"), ("walk.mp4", "mp4v")])
def test_video_frames_are_taken_evenly(tmp_path, file_name, codec):
    video = tmp_path / file_name
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*codec), 10, (W, H))
    for i in range(30):
        img = np.full((H, W, 3), i * 8, np.uint8)  # brightness encodes the frame index
        writer.write(img)
    writer.release()
    ws = Workspace(tmp_path / "out").create()
    res = prepare_frames(ws, video, options=FramesOptions(video_frames=4))
    assert res.kind == "video"
    assert [f.name for f in res.frames] == ["frame_00000", "frame_00001", "frame_00002", "frame_00003"]
    brightness = [cv2.imread(str(f.path)).mean() for f in res.frames]
    # Frames 0, 10, 19, 29 of 0..29 (evenly spread, JPEG keeps the grey level within a few units).
    assert np.allclose(brightness, [0, 80, 152, 232], atol=4)
    assert all(f.path.parent == ws.frames and (f.width, f.height) == (W, H) for f in res.frames)


def test_unreadable_video_is_named(tmp_path):
    video = tmp_path / "clip.mp4"
    video.write_bytes(b"\x00" * 1000)
    with pytest.raises(InputError, match=r"clip\.mp4: (OpenCV cannot open|the video has no readable|no frame)"):
        prepare_frames(Workspace(tmp_path / "out").create(), video)


def test_paper_palette_with_jpeg_noise(tmp_path):
    img_dir, _ = _folder(tmp_path, names=("a",), masks=False)
    pal = PALETTES["paper-interior"]
    truth = _ids_mask()
    rgb = np.zeros((H, W, 3), np.uint8)
    for cid, colour in pal.items():
        rgb[truth == cid] = colour
    noisy = np.clip(rgb.astype(int) + np.random.default_rng(1).integers(-20, 21, rgb.shape), 0, 255)
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(noisy.astype(np.uint8), cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_JPEG_QUALITY, 80])
    # Saved as PNG (masks are PNG) but carrying JPEG and noise artefacts.
    cv2.imwrite(str(tmp_path / "masks" / "a.png"), cv2.imdecode(buf, cv2.IMREAD_COLOR))
    ws = Workspace(tmp_path / "out").create()
    prepare_frames(ws, img_dir, tmp_path / "masks", FramesOptions(label_format="paper-interior"))
    ids = cv2.imread(str(ws.mask_path("a")), cv2.IMREAD_UNCHANGED)
    assert (ids == truth).mean() > 0.97


def test_the_floor_under_the_walls_feet_is_background_in_a_palette_without_a_floor_class(tmp_path):
    from image2bim.labels import BACKGROUND, FLOOR, foot_label

    assert foot_label("ids") == foot_label(None) == FLOOR
    assert foot_label("paper-interior") == foot_label("paper-exterior") == BACKGROUND
    with_floor = tmp_path / "with_floor.json"
    with_floor.write_text('{"wall": [1, 2, 3], "floor": [4, 5, 6]}', encoding="utf-8")
    assert foot_label(str(with_floor)) == FLOOR
    assert foot_label(str(tmp_path / "gone.json")) == FLOOR  # no longer readable: as the ids


def test_palette_json(tmp_path):
    img_dir, _ = _folder(tmp_path, names=("a",), masks=False)
    palette = tmp_path / "PALETTE.json"
    palette.write_text(json.dumps({"wall": [200, 200, 200], "door": [255, 0, 0]}))
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[:, :50] = (200, 200, 200)
    rgb[:, 50:60] = (250, 5, 5)
    rgb[:, 60:] = (10, 120, 240)  # matches no class colour: background
    cv2.imwrite(str(tmp_path / "masks" / "a.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    ws = Workspace(tmp_path / "out").create()
    prepare_frames(ws, img_dir, tmp_path / "masks", FramesOptions(label_format=str(palette)))
    ids = cv2.imread(str(ws.mask_path("a")), cv2.IMREAD_UNCHANGED)
    assert set(np.unique(ids[:, :50])) == {WALL}
    assert set(np.unique(ids[:, 50:60])) == {DOOR}
    assert set(np.unique(ids[:, 60:])) == {0}


def test_palette_json_unknown_class_is_named(tmp_path):
    img_dir, mask_dir = _folder(tmp_path, names=("a",))
    palette = tmp_path / "PALETTE.json"
    palette.write_text(json.dumps({"roof": [1, 2, 3]}))
    with pytest.raises(InputError, match=r"PALETTE\.json: unknown class 'roof'"):
        prepare_frames(Workspace(tmp_path / "out").create(), img_dir, mask_dir,
                       FramesOptions(label_format=str(palette)))


@pytest.mark.parametrize("case, pattern", [
    ("missing", r"nope: no such folder"),
    ("empty", r"images: the images folder is empty"),
    ("no-images", r"images: no images"),
    ("unreadable", r"broken\.jpg: cannot read this image"),
])
def test_bad_image_input_is_named(tmp_path, case, pattern):
    img_dir = tmp_path / "images"
    if case != "missing":
        img_dir.mkdir()
    if case == "no-images":
        (img_dir / "notes.txt").write_text("hello")
    if case == "unreadable":
        cv2.imwrite(str(img_dir / "good.jpg"), _image(0))
        (img_dir / "broken.jpg").write_bytes(b"not a jpeg")
    target = tmp_path / "nope" if case == "missing" else img_dir
    ws = Workspace(tmp_path / "out").create()
    with pytest.raises(InputError, match=pattern):
        prepare_frames(ws, target)
    assert not ws.frames_json.exists()


def test_missing_masks_are_listed(tmp_path):
    img_dir, mask_dir = _folder(tmp_path, names=[f"f{i}" for i in range(8)])
    for i in (2, 3, 4, 5, 6, 7):
        (mask_dir / f"f{i}.png").unlink()
    ws = Workspace(tmp_path / "out").create()
    with pytest.raises(InputError, match=r"masks missing for 6 of 8 images: f2\.png, f3\.png, .*, \.\.\."):
        prepare_frames(ws, img_dir, mask_dir)
    assert not ws.frames_json.exists()


def test_mask_size_mismatch_is_named(tmp_path):
    img_dir, mask_dir = _folder(tmp_path, names=("a", "b"))
    cv2.imwrite(str(mask_dir / "b.png"), np.zeros((60, 80), np.uint8))
    with pytest.raises(InputError, match=r"b\.png: mask is 80x60 but its image b\.jpg is 160x120"):
        prepare_frames(Workspace(tmp_path / "out").create(), img_dir, mask_dir)


def test_mask_values_above_class_ids_are_refused(tmp_path):
    img_dir, mask_dir = _folder(tmp_path, names=("a",))
    bad = _ids_mask()
    bad[0, 0] = 255
    cv2.imwrite(str(mask_dir / "a.png"), bad)
    ws = Workspace(tmp_path / "out").create()
    with pytest.raises(InputError, match=r"a\.png: mask values must be class ids 0\.\.5, found 255"):
        prepare_frames(ws, img_dir, mask_dir)
    assert not ws.mask_path("a").exists() and not ws.frames_json.exists()


def test_empty_masks_folder_is_named(tmp_path):
    img_dir, mask_dir = _folder(tmp_path, names=("a",), masks=False)
    with pytest.raises(InputError, match=r"masks: the masks folder has no PNG masks"):
        prepare_frames(Workspace(tmp_path / "out").create(), img_dir, mask_dir)


# ------------------------------------------------------------------------- hostile and damaged input

def test_an_image_over_the_pixel_limit_is_refused_by_its_header_before_decoding(tmp_path):
    from _hostile_files import png_header

    img_dir, _ = _folder(tmp_path, names=("a",), masks=False)
    (img_dir / "bomb.png").write_bytes(png_header(100_000, 100_000))  # 10 GP declared in 67 bytes
    ws = Workspace(tmp_path / "out").create()
    with pytest.raises(InputError, match=r"bomb\.png: 10000000000 pixels \(1e\+04 MP\) is over the limit of 100 MP"):
        prepare_frames(ws, img_dir)
    (img_dir / "bomb.png").write_bytes(png_header(12_000, 10_000))  # under Pillow's own guard (179 MP)
    with pytest.raises(InputError, match=r"bomb\.png: 12000x10000 pixels \(120 MP\) is over the limit of 100 MP"):
        prepare_frames(ws, img_dir)
    (img_dir / "bomb.png").unlink()
    # The limit is an option: the 160x120 image is 0.0192 MP.
    with pytest.raises(InputError, match=r"a\.jpg: 160x120 pixels \(0\.0192 MP\) is over the limit of 0\.01 MP"):
        prepare_frames(ws, img_dir, options=FramesOptions(max_image_pixels=10_000))
    assert not ws.frames_json.exists()
    assert len(prepare_frames(ws, img_dir, options=FramesOptions(max_image_pixels=19_200)).frames) == 1


def test_a_mask_declaring_another_size_is_refused_before_decoding(tmp_path):
    from _hostile_files import png_header

    img_dir, mask_dir = _folder(tmp_path, names=("a",))
    (mask_dir / "a.png").write_bytes(png_header(4_000, 4_000))
    with pytest.raises(InputError, match=r"a\.png: mask is 4000x4000 but its image a\.jpg is 160x120"):
        prepare_frames(Workspace(tmp_path / "out").create(), img_dir, mask_dir)
    (mask_dir / "a.png").write_bytes(png_header(40_000, 40_000))
    with pytest.raises(InputError, match=r"a\.png: mask is 1600000000 pixels but its image a\.jpg is 160x120"):
        prepare_frames(Workspace(tmp_path / "out").create(), img_dir, mask_dir)


def test_a_truncated_jpeg_is_named_and_stops_or_is_left_out_with_a_warning(tmp_path):
    from _hostile_files import truncated_jpeg

    img_dir, mask_dir = _folder(tmp_path, names=("a", "b", "c"))
    (img_dir / "b.jpg").write_bytes(truncated_jpeg(1))
    ws = Workspace(tmp_path / "out").create()
    with pytest.raises(InputError, match=r"b\.jpg: truncated JPEG .*damaged_input='skip'"):
        prepare_frames(ws, img_dir, mask_dir)
    assert not ws.frames_json.exists()
    with pytest.warns(UserWarning, match=r"frames: .*b\.jpg: truncated JPEG .*; left out"):
        res = prepare_frames(ws, img_dir, mask_dir, FramesOptions(damaged_input="skip"))
    assert [f.name for f in res.frames] == ["a", "c"] and res.masks_written == 2
    assert len(res.damaged) == 1 and "b.jpg: truncated JPEG" in res.damaged[0]
    assert read_record(ws, "frames")["counts"]["damaged"] == res.damaged


def test_of_several_truncated_jpegs_the_first_is_named_and_all_are_left_out_in_order(tmp_path):
    """The JPEGs are checked on several threads; what the stage says follows the files' order."""
    from _hostile_files import truncated_jpeg

    names = [f"f{i}" for i in range(9)]
    img_dir, mask_dir = _folder(tmp_path, names=names)
    for i in (6, 2, 4):
        (img_dir / f"f{i}.jpg").write_bytes(truncated_jpeg(i))
    ws = Workspace(tmp_path / "out").create()
    with pytest.raises(InputError, match=r"f2\.jpg: truncated JPEG"):
        prepare_frames(ws, img_dir, mask_dir)
    with pytest.warns(UserWarning):
        res = prepare_frames(ws, img_dir, mask_dir, FramesOptions(damaged_input="skip"))
    assert [f.name for f in res.frames] == ["f0", "f1", "f3", "f5", "f7", "f8"]
    assert [d.split(": ")[0].rsplit("/", 1)[-1] for d in res.damaged] == ["f2.jpg", "f4.jpg", "f6.jpg"]


def test_a_video_cut_short_is_named_and_stops_or_is_used_as_far_as_it_decodes(tmp_path):
    from _hostile_files import cut_video

    video = tmp_path / "walk.avi"
    cut_video(video, frames=30)
    ws = Workspace(tmp_path / "out").create()
    with pytest.raises(InputError, match=r"walk\.avi: the video ends after 7 of the 30 frames its header gives"):
        prepare_frames(ws, video, options=FramesOptions(video_frames=10))
    with pytest.warns(UserWarning, match=r"walk\.avi: the video ends after 7 of the 30 frames .* 3 of 10 wanted"):
        res = prepare_frames(ws, video, options=FramesOptions(video_frames=10, damaged_input="skip"))
    assert len(res.frames) == 3 and len(res.damaged) == 1
