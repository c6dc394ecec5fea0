"""Every option of every stage, with its default, in one place.

Each field's docstring gives its unit and, where the value comes from the paper
(``../shared/reference/image-to-bim-paper.txt``, section 3), the paper's value. Where our default
differs from the paper's, the docstring says why. Stages never modify the options they are given.
Named presets are plain instances in ``PRESETS``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace


@dataclass(frozen=True)
class FramesOptions:
    video_frames: int = 60
    """Frames taken evenly from a video input (paper: about 300, Nerfstudio's default, up to 550; fewer
    keep CPU pycolmap short, raise it when too few frames register)."""
    label_format: str = "ids"
    """How masks encode classes: ``ids``, ``paper-exterior``, ``paper-interior`` or a PALETTE.json path."""
    palette_tolerance: float = 60.0
    """Largest RGB distance (0..441) from a palette colour that still counts as that class."""


@dataclass(frozen=True)
class PosesOptions:
    camera: tuple[float, float, float, float] | None = None
    """Known pinhole intrinsics fx, fy, cx, cy in pixels; None: a prior from the image size."""
    prior_focal_factor: float = 1.2
    """Without known intrinsics, focal length prior = factor x max(width, height), pixels."""
    matcher: str = "auto"
    """``sequential`` (ordered frames), ``exhaustive`` (small sets) or ``auto`` (exhaustive up to exhaustive_max)."""
    exhaustive_max: int = 40
    """``auto`` matches every pair up to this many images, sequentially above."""
    sequential_overlap: int = 10
    """Sequential matching: each frame is matched with this many following frames (plus 2, 4, 8, ... on)."""
    retrieval_neighbors: int = 10
    """Sequential matching also pairs each frame with this many most similar frames (bag of SIFT words),
    which links passes at other heights and a walk's loop; 0: off."""
    retrieval_words: int = 256
    """Visual words of that retrieval's vocabulary, clustered from the frames' own descriptors."""
    max_num_features: int = 8192
    """SIFT features per image."""
    min_registered_fraction: float = 0.5
    """Fewer registered images than this share of the input fails the stage."""
    min_registered: int = 3
    """Fewer registered images than this fails the stage."""
    num_threads: int = 1
    """pycolmap mapping threads; 1 with a fixed seed makes a run repeat exactly."""
    feature_threads: int = -1
    """SIFT extraction and matching threads (-1: every core); seeded RANSAC keeps results within a
    millimetre of a one-thread run (1: bit-identical runs)."""
    seed: int = 0
    """Random seed for pycolmap's RANSAC and mapping."""
    verbose: bool = False
    """Let pycolmap print its INFO log lines to stderr (not part of the stage fingerprint)."""


@dataclass(frozen=True)
class CloudOptions:
    min_track_length: int = 2
    """SfM points seen in fewer images are dropped (2: keep every triangulated point)."""
    max_reprojection_error_px: float = 4.0
    """SfM points with a larger mean reprojection error are dropped, pixels (COLMAP's own filter: 4)."""


@dataclass(frozen=True)
class OrientOptions:
    door_height_m: float | None = None
    """Known height of the doors, metres: scale = door_height_m / median measured door height."""
    scale: float | None = None
    """Known metres per reconstruction unit (``--scale``)."""
    normal_neighbors: int = 20
    """Points in each local plane fit for the wall/floor normals (a count: the cloud has no scale yet)."""
    max_surface_variation: float = 0.05
    """A point's normal is used only where its neighbourhood is flat: smallest eigenvalue / sum at most this."""
    max_normal_points: int = 50000
    """Normals are estimated at most at this many points per class (a fixed-seed sample), bounding time."""
    min_surface_points: int = 50
    """Fewer flat wall (or floor and ceiling) normals than this: that cue is not used for up."""
    upright_tolerance_deg: float = 25.0
    """Refining up, wall normals more than this off horizontal and floor normals more than this off
    vertical are ignored, degrees."""
    up_iterations: int = 4
    """Rounds of the up estimate, each dropping the normals that disagree with the previous one."""
    degenerate_eigen_gap: float = 0.05
    """Walls alone fix up only when their normal spread's two smallest eigenvalues differ by this
    (unit normals); below it (all walls face one way) the cameras' upright axis picks up."""
    plan_axis_window_deg: float = 7.5
    """Wall normals within this of the folded (modulo 90) histogram peak refine the plan axes, degrees."""
    floor_percentile: float = 0.5
    """Without floor points z = 0 is this percentile of the wall points' heights, percent."""
    door_cluster_eps_fraction: float = 0.25
    """Doors are grouped in plan by DBSCAN with radius = this fraction of all door points' vertical
    extent (p2..p98), since metres are not known yet (0.25 of a 2.1 m door: about 0.5 m)."""
    door_core_points: int = 5
    """DBSCAN core size for grouping door points."""
    door_min_points: int = 15
    """Door groups with fewer points are not measured."""
    door_extent_percentile: float = 1.0
    """Without a wall above (floor below) a door, its top (bottom) is this (100 minus this) percentile
    of its points' heights moved out by p/(1 - 2p) of their spread, exact for evenly spread points, percent."""
    door_neighbour_fraction: float = 0.15
    """Wall points over a door and floor points in front of it count when within this fraction of
    the door's rough height (0.15 of 2.1 m: about 0.3 m) of it; they mark its top and bottom."""
    door_edge_rank: int = 2
    """A door's top edge is midway between its k-th highest point and the k-th lowest wall point
    over it (k = this: one stray label cannot move it)."""
    door_min_neighbours: int = 3
    """Fewer wall points over a door (floor points before it) than this: the door's own points
    give its top (bottom)."""
    door_from_masks: bool = True
    """Read each door's top edge off the label masks (lines on its wall face projected into every
    view) where they show it; the bottom is the floor in front (the masks' lower edge only without
    floor points); else both from the points alone."""
    door_mask_min_edges: int = 5
    """Fewer mask lines showing a door's edge than this: that edge comes from the points."""
    door_mask_outlier_mads: float = 3.0
    """A view whose door edge (read off its mask) lies farther than this many scaled median absolute
    deviations from the median of the views is not used: a false blob joined to the door, or a
    door mask cut short (not in the paper, which reads no mask edges)."""
    door_mask_min_spread_px: float = 0.5
    """The views' spread of a door edge is taken as at least this, pixels, before outliers are set
    aside: a mask edge is only known to the pixel (not in the paper)."""
    door_top_agreement_sigmas: float = 3.0
    """A door top read off the masks and one read off the points that differ by no more than this
    many combined standard errors are averaged; farther apart, the masks' is kept with the gap
    added to its error (not in the paper)."""
    door_outlier_ratio: float = 0.2
    """Doors whose height differs from the median by more than this fraction are not used (a door
    seen only in part, or two stacked doors grouped together)."""
    seed: int = 0
    """Seed of the normal-point sample."""


@dataclass(frozen=True)
class WallOptions:
    outlier_neighbors: int = 20
    """Statistical outlier removal: neighbours considered (paper: 20)."""
    outlier_std_ratio: float = 3.0
    """Statistical outlier removal: standard-deviation ratio (paper: 3.0)."""
    voxel_size_m: float = 0.01
    """Voxel down-sampling size, metres (paper: 0.01)."""
    ransac_distance_m: float = 0.3
    """Inlier distance for wall planes, metres (paper: 0.3)."""
    ransac_iterations: int = 1000
    """RANSAC iterations per plane (paper: 1000)."""
    max_walls: int = 200
    """Largest number of wall planes to extract (paper: a predefined maximum)."""
    min_points: int = 100
    """Stop when fewer wall points remain (paper: 100)."""
    max_normal_z: float = 0.2
    """Only near-vertical planes are walls: |normal z| at most this (about 11.5 degrees off vertical)."""
    face_distance_m: float = 0.05
    """A wall's points are those within this of its refitted vertical face, metres (not in the paper:
    its 0.3 m band is far too coarse for a face measured to 1 cm and eats the ends of the walls
    across each corner; 0.05 m is several times the noise of a sparse SfM cloud)."""
    max_gap_m: float = 1.0
    """Points of one plane separated along it by a gap wider than this are separate walls, metres
    (wider than a sparse cloud's textureless patches; doors and windows leave wall above them)."""
    min_wall_points: int = 30
    """Pieces of a plane with fewer points are not walls."""
    min_wall_length_m: float = 0.3
    """Pieces of a plane shorter than this along it are not walls, metres."""
    min_wall_height_m: float = 1.0
    """Faces lower than this are not walls (a parapet's inner face, a kerb, a sill), metres."""
    merge_angle_deg: float = 5.0
    """Faces within this angle ... (paper's duplicate filter: 5 degrees)."""
    merge_distance_m: float = 0.1
    """... and this distance of each other's line, overlapping along it, are one wall, metres
    (paper's duplicate filter: 0.1)."""
    shadow_ratio: float = 0.1
    """A face within ransac_distance_m behind or before a parallel face with 1 / this times its
    points (and mostly beside it) is part of that wall's RANSAC band and dropped."""
    end_percentile: float = 0.0
    """Face line ends at this and 100 minus this percentile of the points along it, percent
    (paper: 0, the extreme projections)."""
    end_extend_step_m: float = 0.25
    """Wall points on the face that the outlier filter dropped still extend a wall's ends while each
    is within this of the next, metres (sparse points thin out toward corners; 0: off)."""
    height_percentile: float = 0.0
    """base_z and the top at this and 100 minus this percentile of the points' z, percent
    (paper: 0, the minimum and maximum z)."""
    level_snap_m: float = 0.3
    """A wall's base (top) within this of the floor (ceiling) next to it moves there, metres (not in
    the paper, which takes min/max z: sparse points rarely reach a wall's foot or head; 0: off)."""
    level_search_m: float = 1.0
    """Floor and ceiling points within this of a wall's face line in plan give its levels, metres."""
    level_min_points: int = 10
    """Fewer floor (ceiling) points near a wall: the floor is z = 0 (the ceiling all ceiling points)."""
    full_support_points: int = 200
    """A wall with this many points has full support: confidence = min(1, n / this) x mean label confidence."""
    corner_snap_m: float = 0.4
    """A wall end may overshoot a corner by this much and still end there; an end this close to a
    non-parallel wall's line (and that wall this close to the meeting point) moves onto it, metres."""
    corner_extend_m: float = 2.0
    """Two wall ends whose lines meet at most this far ahead of each become a corner there, metres
    (sparse clouds leave a metre or more of a corner without points: little texture, grazing views)."""
    snap_min_angle_deg: float = 30.0
    """Walls meeting at less than this angle are treated as parallel and never snapped, degrees."""
    seed: int = 0
    """Seed of open3d's RANSAC, so a run repeats exactly."""


@dataclass(frozen=True)
class OpeningOptions:
    method: str = "lift"
    """``dbscan`` (the paper: clusters of window and door points) or ``lift`` (masks lifted onto walls)."""
    window_eps_m: float = 0.32
    """DBSCAN radius for window points, metres (paper: 0.32)."""
    window_min_points: int = 10
    """DBSCAN core size for window points, counting the point itself (paper: 60, for a NeRF cloud of
    thousands of points per window; a sparse SfM cloud has tens, so 60 would find none)."""
    door_eps_m: float = 0.85
    """DBSCAN radius for door points, metres (paper: 0.85)."""
    door_min_points: int = 10
    """DBSCAN core size for door points, counting the point itself (paper: 25; lower for the same
    reason as ``window_min_points``)."""
    dbscan_range_correction: bool = True
    """``dbscan``: widen each cluster's extent by (n + 1) / (n - 1), the unbiased range of n scattered
    points, because sparse points stop short of the edges (the paper: plain bounding box)."""
    min_depth_m: float = 0.02
    """A recess shallower than this behind the wall face is reported without depth, metres."""
    depth_percentile: float = 10.0
    """Depth = minus this percentile of the opening points' signed distances to the face (robust to
    stray points; the paper: the bounding box's extent)."""
    lift_depth_from_cloud: bool = True
    """``lift``: measure each opening's depth from the labelled cloud's points of its class inside it."""
    min_depth_points: int = 10
    """``lift``: fewer labelled points than this inside an opening leave its depth unmeasured."""
    max_host_distance_m: float = 0.5
    """An opening farther than this from every wall plane gets no host and is dropped, metres."""
    wall_extent_margin_m: float = 0.25
    """A point is within a wall's extent up to this far past its ends, top and bottom, metres (walls
    from a sparse cloud end short of the corners)."""
    min_views: int = 2
    """``lift``: an opening must be seen in at least this many views (a one-view blob is noise)."""
    min_view_fraction: float = 0.25
    """``lift``: an opening must also be seen in at least this share (0..1) of the views that should
    have seen it (its centre in the image, unoccluded; the confidence). A false blob in an imperfect
    mask sits at a random place in each view, so the few that line up on a wall are seen by a
    handful of the dozens of views that look there; a real opening is missed only now and then
    (not in the paper, which keeps every cluster; 0 turns the rule off)."""
    min_component_px: int = 30
    """``lift``: mask components smaller than this, pixels, are ignored as noise."""
    group_overlap: float = 0.5
    """``lift``: rectangles on one wall whose intersection covers this share of the smaller one are
    the same opening."""
    group_margin_m: float = 0.1
    """``lift``: rectangles grow by this before their overlap is measured, metres (slivers seen at a
    grazing angle land a few centimetres off)."""
    border_px: int = 1
    """``lift``: mask pixels this close to the image border, pixels, mark a partial (cut) view."""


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
class NerfOptions:
    """The semantic NeRF backend (``image2bim.nerf``): defaults for one workstation GPU.

    Lengths are in reconstruction ("sfm") units unless a name says otherwise: the cloud has no metric
    scale before the orient stage. ``NerfOptions.preset("cpu-test")`` is a tiny model for tests.
    """

    steps: int = 3000
    """Training iterations (nerfacto: 30000; a few thousand give a usable cloud with an occupancy grid)."""
    rays_per_batch: int = 4096
    """Training rays per step (nerfacto: 4096)."""
    samples_per_ray: int = 128
    """Stratified samples along each ray inside the scene box, before the occupancy grid drops empty ones."""
    learning_rate: float = 1e-2
    """Adam learning rate of the field (nerfacto: 1e-2), decayed exponentially to lr_final_factor x it."""
    lr_final_factor: float = 0.1
    """Learning rate at the last step as a share of ``learning_rate``."""
    hash_levels: int = 16
    """Hash-grid resolution levels (nerfacto / instant-NGP: 16)."""
    hash_features: int = 2
    """Features per hash-grid level (instant-NGP: 2)."""
    hash_log2_size: int = 19
    """log2 of each level's hash-table size (instant-NGP: 19)."""
    hash_base_resolution: int = 16
    """Coarsest grid resolution, cells per box side (instant-NGP: 16)."""
    hash_max_resolution: int = 2048
    """Finest grid resolution, cells per box side (nerfacto: 2048)."""
    hidden_dim: int = 64
    """Width of the density, colour and semantic MLPs (nerfacto: 64)."""
    geo_features: int = 15
    """Geometry features passed from the density MLP to the colour and semantic heads (nerfacto: 15)."""
    sh_degree: int = 4
    """Spherical-harmonics degree of the view-direction encoding (nerfacto: 4, 16 coefficients)."""
    semantic_weight: float = 1.0
    """Weight of the semantic cross-entropy against the colour MSE (nerfstudio semantic-nerfw: 1.0)."""
    distortion_weight: float = 0.002
    """Weight of the distortion loss on the sample weights, distances in box sizes (nerfacto: 0.002)."""
    depth_weight: float = 1.0
    """Weight of the L1 loss between rendered depth and the SfM points' distances along their keypoints'
    rays, in box sizes (DS-NeRF's depth prior; nerfacto has none; 0: off). Measured on a 30-view room:
    0.1 leaves depth a metre off after a few hundred steps, 1.0 brings it to about 6 cm."""
    depth_ray_fraction: float = 0.125
    """Extra depth-supervised rays per step, as a share of ``rays_per_batch``."""
    ignore_background: bool = False
    """Leave mask pixels of class 0 out of the cross-entropy. Off: background is a class of its own
    (sky, furniture), so such surfaces are not painted wall; on for masks where 0 means "unknown"."""
    occupancy_resolution: int = 128
    """Occupancy grid cells per box side (nerfacc / instant-NGP: 128)."""
    occupancy_threshold: float = 0.01
    """A cell is occupied while its density x the sample spacing exceeds this (nerfacc: 0.01)."""
    occupancy_update_every: int = 16
    """Steps between occupancy-grid updates (nerfacc: 16)."""
    occupancy_warmup_steps: int = 256
    """Steps before the grid first drops cells (until then every cell counts as occupied)."""
    occupancy_decay: float = 0.95
    """Each update multiplies the stored densities by this before taking the max with new ones (nerfacc: 0.95)."""
    box_percentile: float = 1.0
    """Scene box = the SfM points' percentile p and 100 - p on each axis, percent (robust to stray points)."""
    box_margin: float = 0.1
    """... grown by this share of its size on every side."""
    near: float = 0.05
    """Samples start this far from the camera centre, reconstruction units."""
    background_colour: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Colour (RGB 0..1) seen through empty space (rays leaving the box)."""
    pose_refinement: bool = True
    """Learn a small SE(3) correction per training view (nerfacto: SO3xR3 camera optimiser)."""
    pose_learning_rate: float = 6e-4
    """Adam learning rate of the pose corrections (nerfacto: 6e-4)."""
    holdout_every: int = 8
    """Every k-th frame is held out of training and scores PSNR/SSIM (LLFF convention: 8); 0: none."""
    checkpoint_every: int = 500
    """Steps between checkpoints in ``ws.nerf`` (a killed run resumes from the last one)."""
    export_points: int = 1_000_000
    """Rays rendered for the exported cloud, spread over the training views (ns-export: 1000000)."""
    export_min_opacity: float = 0.5
    """Export keeps rays whose accumulated opacity exceeds this (nerfstudio's exporter: 0.5)."""
    outlier_neighbors: int = 20
    """Statistical outlier removal of the export: neighbours (ns-export: 20)."""
    outlier_std_ratio: float = 2.0
    """Statistical outlier removal of the export: standard-deviation ratio (ns-export: 2.0)."""
    chunk_rays: int = 8192
    """Rays rendered at once when evaluating or exporting (bounds memory)."""
    device: str = "auto"
    """``auto`` (CUDA when available), ``cuda`` or ``cpu``."""
    seed: int = 0
    """Seed of the ray sampling and the initial weights."""

    @staticmethod
    def preset(name: str) -> "NerfOptions":
        """``gpu`` (the defaults) or ``cpu-test`` (a tiny model that trains in seconds on a CPU)."""
        if name not in NERF_PRESETS:
            raise ValueError(f"unknown NeRF preset {name!r}; choose one of {', '.join(NERF_PRESETS)}")
        return NERF_PRESETS[name]


NERF_PRESETS: dict[str, NerfOptions] = {
    "gpu": NerfOptions(),
    "cpu-test": NerfOptions(steps=200, rays_per_batch=256, samples_per_ray=32, learning_rate=2e-2,
                            hash_levels=6, hash_log2_size=12, hash_base_resolution=8,
                            hash_max_resolution=64, hidden_dim=32, geo_features=7, sh_degree=2,
                            occupancy_resolution=32, occupancy_warmup_steps=64, occupancy_update_every=8,
                            pose_refinement=False, checkpoint_every=100, export_points=8000,
                            chunk_rays=4096, device="cpu"),
}


@dataclass(frozen=True)
class EvaluateOptions:
    """``image2bim evaluate``: the paper's metrics (section 3.4.2) of a bim.json against the truth."""

    fit_sample_spacing_m: float = 0.05
    """Spacing of the points sampled along face lines for the rigid plan fit, metres."""
    fit_iterations: int = 40
    """ICP iterations per starting rotation."""
    fit_max_distance_m: float = 0.5
    """ICP pairs farther apart than this are dropped in the later iterations, metres."""
    fit_normal_weight_m: float = 0.5
    """Wall normals count as this many metres when ICP pairs points, so opposite faces do not pair."""
    footprint_cell_m: float = 0.01
    """Grid cell for tracing the footprint and for the shared area, metres (grows past footprint_max_cells)."""
    footprint_max_cells: int = 20_000_000
    """Largest footprint grid, cells (bounds memory: about 1 byte per cell)."""
    footprint_extension_m: float = 0.10
    """Face lines are extended by this at both ends so gaps at corners up to it still close, metres."""
    footprint_min_area_m2: float = 0.25
    """Enclosed regions smaller than this are slivers of crossing lines and not footprint, m^2."""
    wall_match_angle_deg: float = 10.0
    """A predicted wall matches a true one only within this angle, degrees."""
    wall_match_distance_m: float = 0.3
    """... and within this perpendicular distance of its face line, metres."""
    wall_match_min_overlap: float = 0.5
    """... and overlapping it along the wall by this share of the shorter of the two."""
    opening_match_distance_m: float = 0.5
    """Largest centre distance (3D, after the fit) at which a predicted opening matches a true one, metres."""


@dataclass(frozen=True)
class RunOptions:
    """Everything one ``image2bim run`` needs, grouped by stage."""

    frames: FramesOptions = field(default_factory=FramesOptions)
    segment: SegmentOptions = field(default_factory=SegmentOptions)
    poses: PosesOptions = field(default_factory=PosesOptions)
    cloud: CloudOptions = field(default_factory=CloudOptions)
    nerf: NerfOptions = field(default_factory=NerfOptions)
    orient: OrientOptions = field(default_factory=OrientOptions)
    walls: WallOptions = field(default_factory=WallOptions)
    openings: OpeningOptions = field(default_factory=OpeningOptions)
    backend: str = "sparse"
    """Labelled reconstruction: ``sparse`` (SfM points), ``nerf`` or ``auto`` (nerf with a CUDA GPU)."""


#: Named starting points; tweak with ``dataclasses.replace``.
PRESETS: dict[str, RunOptions] = {
    "default": RunOptions(),
    "indoor-walk": RunOptions(poses=PosesOptions(matcher="sequential")),
    "drone-survey": RunOptions(poses=PosesOptions(matcher="sequential", sequential_overlap=15)),
}

__all__ = [name for name in dir() if name.endswith("Options")] + ["PRESETS", "replace"]
