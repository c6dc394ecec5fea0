"""Options of the stages that read the capture: frames, segment, poses."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FramesOptions:
    video_frames: int = 60
    """Frames taken evenly from a video input (paper: about 300, Nerfstudio's default, up to 550; fewer
    keep CPU pycolmap short, raise it when too few frames register)."""
    label_format: str = "ids"
    """How masks encode classes: ``ids``, ``paper-exterior``, ``paper-interior`` or a PALETTE.json path."""
    palette_tolerance: float = 60.0
    """Largest RGB distance (0..441) from a palette colour that still counts as that class."""
    max_image_pixels: int = 100_000_000
    """Largest image (or video frame), pixels: one whose header declares more is refused, naming the
    file, before it is decoded (a 30000x30000 PNG of 0.9 MB decodes to 2.7 GB). 100 MP is above any
    phone or drone camera; Pillow refuses headers over about 179 MP whatever this says."""
    damaged_input: str = "stop"
    """A truncated JPEG, or a video that ends before the frame count its header gives: ``stop`` (an
    error naming the file) or ``skip`` (leave the image out / use the frames that decode, and warn)."""
    max_frames: int = 0
    """Most frames taken from the input (0: no limit). A folder with more images keeps this many,
    evenly spaced in name order; a video gives at most min(video_frames, max_frames)."""
    video_candidates: int = 8
    """Video frames scored (sharpness, motion) per frame kept: each kept frame is the sharpest of
    about this many neighbours, so a blurred frame is passed over when a sharper one is near."""
    video_min_sharpness: float = 0.35
    """Candidates blurrier than this share of the video's median sharpness (variance of the Laplacian)
    are taken only when their stretch of the video has nothing sharper."""


@dataclass(frozen=True)
class SegmentOptions:
    detector: str | None = None
    """YOLO-World ONNX model path; None: $IMAGE2BIM_DETECTOR, else the models config file."""
    sam_encoder: str | None = None
    """SAM 2.1 encoder ONNX model path; None: $IMAGE2BIM_SAM_ENCODER, else the models config file."""
    sam_decoder: str | None = None
    """SAM 2.1 decoder ONNX model path; None: $IMAGE2BIM_SAM_DECODER, else the models config file."""
    models_config: str | None = None
    """JSON file {"detector", "sam_encoder", "sam_decoder"}; None: $IMAGE2BIM_MODELS_CONFIG, else
    ``~/.config/image2bim/models.json`` (``$XDG_CONFIG_HOME`` honoured) when it exists."""
    sam_size: str | None = None
    """SAM 2.1 size taken from the models config's ``sam_sizes`` (``tiny``, ``small``, ``base_plus``,
    ``large``; ``image2bim models export --sam-size`` writes them); None: the config's default pair.
    An explicit ``sam_encoder``/``sam_decoder`` still wins. The encoder pass dominates the stage:
    README (Segmentation from raw photos) gives each size's measured cost per frame."""
    provider: str = "auto"
    """onnxruntime provider: ``auto`` (CUDA when installed and a GPU is present, else CPU), ``cpu``, ``cuda``."""
    wall_confidence: float = 0.10
    """Detection threshold for walls: low, to raise recall (paper: lower for walls, value not given)."""
    opening_confidence: float = 0.30
    """Detection threshold for windows and doors: higher, for precision (paper: higher, value not given)."""
    merge_iou: float = 0.5
    """Boxes of one class with IoU above this are merged into one (paper: 0.5)."""
    merge_box: str = "weighted"
    """How a merged group becomes one box: ``weighted`` (confidence-weighted mean corners) or ``union``."""
    max_candidates: int = 1000
    """Most-confident raw detections kept per class before merging (bounds the IoU matrix's memory)."""
    class_names: tuple[str, ...] | None = None
    """Detector class names in output order when the model has no ``names`` metadata, e.g. wall, window, door."""
    sam_resize: str = "stretch"
    """SAM input: ``stretch`` to 1024x1024 (SAM 2.1's own SAM2Transforms and the common ONNX export) or
    ``pad`` (longest side to 1024, zero pad right and bottom, the SAM 1 convention)."""
    mask_threshold: float = 0.0
    """SAM logit threshold for a mask pixel (SAM's own: 0.0)."""
    preview_palette: str | None = None
    """Also write ``segment/NAME.png`` in this ``labels.PALETTES`` palette (e.g. paper-exterior); None: no."""


@dataclass(frozen=True)
class PosesOptions:
    camera: tuple[float, float, float, float] | None = None
    """Known pinhole intrinsics fx, fy, cx, cy in pixels; None: a prior from the image size."""
    prior_focal_factor: float = 1.2
    """Without known intrinsics, focal length prior = factor x max(width, height), pixels."""
    matcher: str = "auto"
    """``sequential`` (ordered frames), ``exhaustive`` (small sets) or ``auto`` (exhaustive up to exhaustive_max)."""
    exhaustive_max: int = 20
    """``auto`` matches every pair up to this many images, sequentially above: up to about the partners a
    frame gets from ``sequential_overlap`` + ``retrieval_neighbors``, every pair costs no more than the
    linear budget. At 40 frames (780 pairs, half of them failing verification) sequential plus retrieval
    match about 450: on four rooms (room, l-room, angled-room seed 7, plain-room seed 23) the run took
    0.67x the time, every frame, window and door as before, IoU at worst 0.0001 lower (the plain room's
    0.988 rose to 0.992). The limit was 40 until then."""
    sequential_overlap: int = 10
    """Sequential matching: each frame is matched with this many following frames (plus 2, 4, 8, ... on)."""
    retrieval_neighbors: int = 10
    """Sequential matching also pairs each frame with this many most similar frames (bag of SIFT words),
    which links passes at other heights and a walk's loop; 0: off."""
    retrieval_words: int = 256
    """Visual words of that retrieval's vocabulary, clustered from the frames' own descriptors."""
    features: str = "auto"
    """Feature extractor: ``opencv`` (OpenCV SIFT with RootSIFT descriptors, on parallel workers,
    imported into the COLMAP database), ``pycolmap`` (COLMAP's own SIFT), or ``auto``: COLMAP's SIFT
    when the device is ``cuda`` (it runs on the GPU there), else OpenCV's (issue 15 measured, on 11
    photos of 2832x2128 at 1600 px, 0.35 s per image against 2.4 s for COLMAP's CPU SIFT)."""
    device: str = "auto"
    """Where COLMAP's SIFT and matching run: ``cpu``, ``cuda`` (needs pycolmap's CUDA build,
    ``pip install 'image2bim[cuda]'``, and a GPU) or ``auto`` (cuda when both are there)."""
    max_image_size: int = 1600
    """Long side, pixels, at which features are extracted (larger images are downscaled for SIFT only;
    keypoints are written in full-resolution pixels, so the cameras, ``--camera``, the masks and
    everything after poses stay at full resolution). 0: the full resolution. At 1600 px the
    11 photos of 2832x2128 register as at 3200 px with the same reprojection error."""
    max_num_features: int = 0
    """SIFT features per image; 0: sized to the image, ``features_per_megapixel`` per megapixel at
    the feature resolution, within ``min_num_features`` .. 8192 (8064 at 1600x1200)."""
    features_per_megapixel: int = 4200
    """With ``max_num_features`` 0: features per megapixel of the (downscaled) image. About
    pycolmap's 8192 per photo at 1600 px: at 2100 (4039 per photo) one of the 11 Sceaux photos of
    2832x2128 (100_7110: 15 inliers with its neighbour) was left unregistered; at 8192 all 11 are,
    for about 1.6x the CPU time of the poses stage."""
    min_num_features: int = 2048
    """With ``max_num_features`` 0: the fewest features asked of a small image (640x480 would get
    645): blank walls leave few corners, and those few must all be there to match."""
    sift_contrast_threshold: float = 0.02
    """OpenCV SIFT's contrast threshold: 0.02 keeps what COLMAP's peak threshold (0.0067 per
    octave layer) keeps; OpenCV's own 0.04 drops the faint texture of painted walls."""
    min_pair_similarity: float = 0.02
    """Retrieval pairs (and the long-range sequential jumps) whose bags of words have a cosine below
    this are not matched: they share too few words to overlap. Sequential neighbours always are."""
    min_registered_fraction: float = 0.5
    """Fewer registered images than this share of the input fails the stage; above it, the frames
    that could not be placed are named in the stage record (``unregistered``) and the run goes on."""
    min_registered: int = 3
    """Fewer registered images than this fails the stage."""
    second_pass: bool = True
    """When frames are left over after mapping, register them into the kept model in a second pass
    with settings for weak views (``weak_view_min_inliers``): views of mostly blank wall that show a
    little floor, furniture or a corner."""
    weak_view_min_inliers: int = 15
    """Second pass: 2D-3D inliers that place a view (COLMAP's first pass asks for 30)."""
    join_models: bool = True
    """When mapping ends with several models (a walk through a doorway that few points link), join
    the others to the largest through their common points (``poses.join``) before the second pass."""
    join_min_inliers: int = 12
    """Points that two models share (seen in one photo of each, or a common photo) that must land
    within ``join_max_reproj_px`` once the smaller is moved onto the larger, for a join: at least this
    many, and at least ``join_min_inlier_ratio`` of those shared. Apartment 31's two models share 34
    points through its doorway, 29 of them agree. A join is also set aside when the joined model
    contradicts strongly matched pairs (``check_max_rotation_deg``)."""
    join_min_inlier_ratio: float = 0.5
    """See ``join_min_inliers``."""
    join_max_reproj_px: float = 4.0
    """A shared point agrees with the join when the larger model's photo sees it within this."""
    join_ransac_spread_fraction: float = 0.05
    """The robust similarity's 3D tolerance, as a share of the shared points' median distance from
    their median (the models' units are arbitrary); the pixels (``join_max_reproj_px``) then decide
    which agree."""
    join_rounds: int = 3
    """Rounds of triangulation and bundle adjustment (robust, Cauchy loss) of a joined model: on an
    apartment walk (seed 31) the camera centres were 22, 7 and 7 mm from the truth at most after one,
    two and three rounds (a plain loss: 35 and 26 mm, as bad matches across the join pulled)."""
    num_threads: int = 1
    """pycolmap mapping threads; 1 with a fixed seed makes a run repeat exactly."""
    ba_global_ratio: float = 1.3
    """Mapping adjusts the whole model again once its registered images and its points have grown
    by this factor since the last time (pycolmap's ``ba_global_frames_ratio`` and
    ``ba_global_points_ratio``). pycolmap's 1.1 against 1.3, on 100 photos of 12 MP (a facade, one
    machine, one after the other): mapping 150 -> 121 s, the run 7:34 -> 6:50, every photo registered,
    the same reprojection error (0.477 px) and evaluation; on six scenes of seed 112 (rooms, a house, a
    facade) every wall and opening within 0.05 cm and every metric the same; the 11 Sceaux photos:
    mapping 9.5 -> 7.6 s, 5,673 -> 5,667 points, reprojection 1.059 -> 1.062 px. COLMAP's own preset
    for video frames (``OptionManager::ModifyForVideoData``) sets 1.4."""
    ba_skip_redundant_points: bool = False
    """Mapping's global bundle adjustments leave out the 3D points that add little to what the images'
    other points already cover (pycolmap's ``mapper.ba_global_ignore_redundant_points3D``, at its
    coverage gain of 0.05); the local adjustments and the triangulation keep every point. Off by
    default: on 100 photos of 12 MP (facade seed 71, one hour) mapping took 94 -> 77 s, every photo
    registered, reprojection 0.477 -> 0.480 px, IoU 0.993 -> 0.995; but at 640x480 (2,048 features a
    frame) it saved nothing measurable, and seed 0's bench scenes lost 0.001-0.003 of IoU each (the
    door cue's scale moved within its error; 13 of 14 runs of seed 150 were unchanged, one lost 0.006)."""
    feature_threads: int = -1
    """SIFT extraction threads (-1: every core). The result does not depend on it: the images are
    numbered in frame order before extraction. Matching runs one pycolmap worker per process (its
    approximate faiss search is not repeatable with two): see ``poses.matching.MATCH_THREADS``."""
    match_processes: int = 0
    """Processes that match the pairs, each every n-th pair with its own pycolmap worker (0: one per
    core; one on a GPU). The result does not depend on it: their matches are written back in the
    pairs' order, and the database is the same row for row (``poses.matching``). Each holds its own
    feature cache (``match_cache_images``): on 100 photos of 12 MP two took 0.40 GB each, and the run's
    processes together 1.03 GB; matching took 160 -> 115-117 s on 2 cores."""
    check_min_inliers: int = 100
    """Pairs of at least this many inliers are checked against the model (``poses.consistency``); a
    second mapping pass that makes the model contradict one is set aside (``poses.mapping``)."""
    retries: int = 2
    """When the model contradicts such pairs, matching and mapping run again with up to this many other
    seeds (``seed + 1``, ...; their two-view RANSAC and the mapper's), and the model that contradicts the
    fewest is kept (``poses._retried``; 0: never). Seed 150's apartment: a block of frames turned
    107-114 degrees and IoU 0.55 with seed 0; none contradicted and IoU 0.995 with seed 1. Mapping
    again on seed 0's matches left it as it was."""
    check_max_rotation_deg: float = 15.0
    """Such a pair whose own geometry turns its cameras more than this from the model's is named in the
    stage record (``contradicted_pairs``) and the run's last lines: a mis-registered apartment's pairs
    were 74-82 degrees off; four good rendered runs' worst 1.9 degrees, and the 11 real Sceaux photos'
    (a sound model, reprojection about 1 px) 4.4 degrees: real lenses and 2,000 px put even a good
    pair's essential matrix a few degrees off."""
    match_cache_images: int = 100
    """Images whose features pycolmap's matcher holds in memory at once (about 3 MB each at 8,064
    features): its cache is as large as its block of pairs, and a pair whose image has left the cache
    loads it again. The matches do not depend on it. On 100 photos of 12 MP (1,431 pairs) a cache of 16
    images took 211 s to match, 48 took 139 s and 100 took 120 s, with byte-identical matches; the
    matching process peaked at 0.22, 0.29 and 0.47 GB. A cancel waits for one block (``MATCH_BLOCK``
    pairs at least, as many as the images up to this)."""
    seed: int = 0
    """Random seed for pycolmap's RANSAC and mapping."""
    verbose: bool = False
    """Let pycolmap print its INFO log lines to stderr (not part of the stage fingerprint)."""
