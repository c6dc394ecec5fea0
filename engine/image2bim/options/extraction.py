"""Options of the stages that turn the labelled cloud into a building: orient, walls, openings."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class OrientOptions:
    door_height_m: float | None = None
    """Known height of the doors, metres: scale = door_height_m / median measured door height."""
    scale: float | None = None
    """Known metres per reconstruction unit (``--scale``): exact, overrides every other cue."""
    ceiling_height_m: float | None = None
    """Known floor-to-ceiling height, metres (``--ceiling-height``): a scale cue."""
    ceiling_min_points: int = 200
    """Fewer floor or ceiling points than this: no ceiling-height cue."""
    ceiling_flatness_m: float = 0.005
    """How far a real floor or ceiling departs from its plane (skirting, fixtures, a rug), metres:
    each level's error is at least this, however many points it has."""
    marker_size_m: float | None = None
    """Edge of the printed square markers, metres (``--marker-size``): a scale cue."""
    marker_dictionary: str = "DICT_4X4_50"
    """OpenCV aruco dictionary of the markers (``--marker-dict``), e.g. DICT_APRILTAG_36h11."""
    marker_min_views: int = 2
    """A marker needs this many views to be triangulated."""
    marker_size_sigma_m: float = 0.0002
    """How well the user knows the printed marker's edge, metres (a ruler on paper)."""
    marker_min_corner_px: float = 0.05
    """The corners' reprojection error is taken as at least this, pixels (sub-pixel corner fits on
    synthetic images can be near exact; their error is not)."""
    use_gps: bool = True
    """Use the photos' EXIF GPS positions as a scale cue (and georeference) when enough carry one."""
    gps_min_frames: int = 5
    """Fewer registered photos with a GPS position than this: no GPS cue."""
    gps_outlier_sigmas: float = 3.0
    """Camera positions farther off the similarity fit than this many RMS residuals are set aside."""
    gps_correlated_frames: int = 5
    """GPS errors drift slowly: about this many consecutive photos share one error, so the scale's
    error is widened by its square root."""
    metric_poses: str | None = None
    """A capture app's transforms.json with metric camera poses (``--metric-poses``): a scale cue."""
    known_lengths: tuple = ()
    """``(wall_id, metres)`` pairs (``--known-length W3=4.30``): measured after the walls stage, so
    applied by ``image2bim rescale`` (and by ``run``, which rescales at its end)."""
    known_distances: tuple = ()
    """``(wall_id, wall_id, metres)`` triples (``--known-distance W1,W3=5.60``), between two parallel faces."""
    known_sigma_m: float = 0.005
    """How well a length measured by hand is known, metres (a tape measure)."""
    known_end_sigma_m: float = 0.01
    """How well a wall's end is placed by the walls stage, metres (a known length has two)."""
    known_face_sigma_m: float = 0.003
    """How well a wall's face line is placed across it, metres (a known distance has two)."""
    scale_outlier_alpha: float = 0.01
    """Cues whose disagreement has a chi-square probability below this are not all right: the worst
    is dropped, and named."""
    min_scale_uncertainty: float = 0.001
    """The fused scale's reported relative error is never below this."""
    prior_camera_height_m: float = 1.5
    """Unscaled: a hand-held camera's height above the floor, metres; with the door prior below it
    sets the units the metre thresholds of later stages are read in (never the output's scale)."""
    prior_door_height_m: float = 2.05
    """Unscaled, without a floor: the doors' usual height, metres, for the same purpose."""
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
    up_min_normal_scatter_deg: float = 0.1
    """Refining up, each normal counts by the inverse of its family's (walls; floor and ceiling) mean
    squared scatter about the previous estimate, that scatter taken as at least this, degrees (a
    family that fits exactly would otherwise take all the weight). A family's weight is thus its
    count over its scatter."""
    up_from_planes: bool = True
    """Refine up on whole planes, the floor's, the ceiling's and each wall's (``orient/up_planes.py``; not
    in the paper): local normals leave it a few hundredths of a degree off, 2-3 cm across a facade."""
    plan_axes_from_planes: bool = True
    """Refine the plan axes on the walls' whole planes too (``orient/up_planes.py``; not in the paper)."""
    up_planes_min_points: int = 200
    """A floor, ceiling or wall plane refining up needs this many points (a count: no scale yet)."""
    up_planes_max_per_family: int = 8
    """At most this many wall planes facing each plan axis refine up."""
    up_planes_max_deg: float = 1.0
    """A refinement that would turn up by more than this is not taken, degrees (the planes found are
    then not the scene's walls and floor)."""
    degenerate_eigen_gap: float = 0.05
    """Walls alone fix up only when their normal spread's two smallest eigenvalues differ by this
    (unit normals); below it (all walls face one way) the cameras' upright axis picks up."""
    plan_axis_window_deg: float = 7.5
    """Wall normals within this of the folded (modulo 90) histogram peak refine the plan axes, degrees."""
    plan_up_from_first_view: bool = True
    """Which of the four quarter turns of the plan axes is taken (not in the paper): plan +y (up in
    plan.png, the project's north in Revit) is the wall direction the first registered photo faces,
    so the model does not turn when photos are added after it or SfM starts from another pair. Off,
    or for a user's point cloud: the smallest turn from the sfm (or the file's own) frame."""
    plan_up_corner_split_deg: float = 22.5
    """A first photo turned up to this far to the right of square-on to a wall faces that wall; turned
    further, it faces the next wall to its right, degrees. People aim square-on at a wall or into a
    corner (45 degrees); the split sits halfway between, so neither aim is near it and a tenth of a
    degree more or less cannot turn the model by a quarter (with the split at 45 degrees, a photo into a
    corner turned it)."""
    floor_percentile: float = 0.5
    """Without floor points, and without the walls' foot in the masks, z = 0 is this percentile of
    the wall points' heights, percent."""
    ground_from_masks: bool = True
    """Without floor points, put z = 0 where the masks show the walls' foot (wall pixels over
    background or floor, ``orient/ground.py``), not at the wall points' lowest (not in the paper)."""
    ground_min_views: int = 3
    """Fewer views showing the walls' foot than this: z = 0 from the wall points."""
    ground_min_pixels: int = 20
    """Straight runs of fewer foot contacts are not used."""
    ground_min_points: int = 10
    """A run needs this many front-most wall points above it for its wall's plane."""
    ground_clear_px: int = 2
    """A foot contact counts only when no pixel of a third label lies within this, pixels (as
    ``WallOptions.boundary_clear_px``)."""
    ground_max_tilt_deg: float = 30.0
    """The wall pixel lies above the background pixel within this of the image's up, degrees."""
    ground_split_px: float = 2.0
    """A run of contacts is split where it leaves its chord by more than this, pixels (the corners)."""
    ground_band_px_fraction: float = 0.15
    """The wall points projected up to this share of the image height above a run give its plane."""
    ground_strip_px: float = 16.0
    """Along a run, the front-most wall points are chosen in strips of this width, pixels."""
    ground_depth_tolerance: float = 0.05
    """A point is front-most when within this share of its strip's nearest depth."""
    ground_outlier_mads: float = 3.0
    """Points farther from the fitted plane than this many scaled MADs are set aside."""
    ground_low_percentile: float = 25.0
    """The views' lowest feet: this percentile of them is the ground's first guess, percent."""
    ground_mask_bias_px: float = 0.5
    """A mask's edge may sit this far off in every view alike, pixels (as ``door_mask_bias_px``): the
    ground's error is at least this of a pixel's height at the feet."""
    ground_bootstrap: int = 200
    """The ground's error also counts how much it moves when the views are resampled (this many times,
    seeded): which views' feet fall in the lowest band can change with one view, and the views' spread
    alone then understated it (0.1 m reported, 0.43 m between two seeds' runs on the Sceaux photos)."""
    ground_points_per_run: int = 10
    """Foot points kept per run (evenly along it) for the ground's slope."""
    level_from_ground: bool = True
    """Without floor points, level the frame on the plane the walls' feet stand on (``ground.level_of``:
    flat ground is a floor), where they span the plan; else up is the walls' alone (not in the paper)."""
    level_min_points: int = 20
    """Fewer foot points than this: no slope from them."""
    level_min_span_ratio: float = 0.2
    """The feet fix the slope along a plan direction only where they span at least this share of their
    widest spread (one facade's feet are a line: the slope across it is left to the walls)."""
    level_max_deg: float = 0.5
    """The feet only refine the walls' up: a plane of feet farther than this from it, degrees, is not
    level ground under plumb walls (a forecourt laid to fall, 1-2 % for drainage, or mask edges that
    are not the feet: 3-4 degrees on the Sceaux photos with rough masks), and the walls keep their up.
    The corrections on the rendered scenes were 0.01-0.17 degrees."""
    ground_band_fraction: float = 0.03
    """A view's feet within this share of the walls' height (p2..p98) of that guess are on the
    ground; higher ones are occluders in front of the wall or walls standing on a roof."""
    door_cluster_eps_fraction: float = 0.25
    """Doors are grouped in plan by DBSCAN with radius = this fraction of all door points' vertical
    extent (p2..p98), since metres are not known yet (0.25 of a 2.1 m door: about 0.5 m)."""
    door_core_points: int = 5
    """DBSCAN core size for grouping door points."""
    door_min_points: int = 15
    """Door groups with fewer points are not measured from their points."""
    door_min_points_masked: int = 5
    """A smaller door group (down to this) is still measured when the masks read its top edge: its
    points only place it then (a facade's doors, far from a drone, hold a few points each)."""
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
    door_from_openings: bool = True
    """With ``door_height_m``: once the openings stage has lifted the doors onto the walls, measure
    their heights there (``orient.lifted``) and run orient, walls and openings again with that cue in
    place of the door cue measured here (``rescale.lifted_doors``). Through open doorways the masks
    call the next room "door", which spread this stage's door points metres wide: on unseen
    apartments its cue was 1.3-25.7 % off, the lifted doors' within 0.5 % (such groups are now set
    aside, ``door_through_wall_share``)."""
    door_lifted_disagreement_sd: float = 2.0
    """The lifted doors' cue takes the place of this stage's door cue where the scales the two give
    differ by more than this many of their errors combined (in quadrature; ``rescale.lifted_replaces``).
    At one error of its own alone, a difference of about one combined error flipped the run from one
    cue to the other: on the scale bench's door cues of seeds 119-151 (89 runs) the scale a door-only
    run ends on was 2.6 % rms off (17.9 % at most, a noisy plain room whose lifted door's top was read
    on the image's border), at two combined errors 0.7 % (2.7 %)."""
    door_lifted_precision_ratio: float = 0.5
    """The lifted doors' cue also takes the place of this stage's door cue where the two agree but the
    scale it gives has at most this share of the run's error (a door the orient stage read through an
    open doorway said 47 % where the lifted doors said 0.3 %), or where it rests on more doors and
    has at most 1 / this of the run's error (``rescale.lifted_replaces``). Where both rest on as
    many doors and are about as precise, the rerun is skipped: on 49 rendered runs neither was the
    closer one more often (25 to 24)."""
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
    door_rough_trim_pct: float = 2.0
    """A door group's rough height lies between this and 100 minus this percentile of its points'
    heights (the grouping radius and the range the masks are searched in), percent."""
    door_span_trim_pct: float = 10.0
    """A door's span along its wall: this and 100 minus this percentile of its points along the
    wall, percent (its ends are ragged)."""
    door_face_search_fraction: float = 0.3
    """Wall points beside a door within this fraction of its rough height across the wall give the
    face the masks' top edge is read on."""
    door_face_min_points: int = 10
    """Fewer such wall points: the face is where the masks show the wall meeting the floor beside the
    door (at least this many such contacts, ``door_masks.MaskViews.faces_from_floor_line``), else the
    top edge is read on the leaf's plane."""
    door_wall_line_ratio: float = 0.15
    """A door's frame turns to the wall points beside it (``doors.DoorFrame.on_wall``) only when they
    lie along one line: their second principal spread at most this share of their first (a straight
    wall 3.7 units long gave 0.018; two walls of a corner, far more)."""
    door_mask_lines: int = 5
    """Vertical lines across a door's middle that are projected into every mask."""
    door_mask_line_inset: float = 0.2
    """Those lines start this share of the door's span in from each side (the jambs are no edge)."""
    door_mask_line_steps: int = 400
    """Samples per rough door height along each line (about 5 mm on a 2.1 m door)."""
    door_mask_bias_px: float = 0.5
    """A door edge read off the masks may be off by this many pixels in every view alike (how the
    outline's anti-aliased pixels were thresholded): averaging views does not remove it, so it is
    added to the door cue's error as a systematic part (not in the paper)."""
    door_outlier_ratio: float = 0.2
    """Doors whose height differs from the median by more than this fraction are not used (a door
    seen only in part, or two stacked doors grouped together)."""
    door_through_band_fraction: float = 0.1
    """A door is an opening in its wall: the box its points span (inside the trimmed span, between
    their low and high heights, within this fraction of its rough height across its plane) holds no
    wall (``doors.seen_through``). Not in the paper."""
    door_through_wall_share: float = 0.85
    """A door group whose box holds more than this share of wall points (of its wall and door points
    there) is a farther surface seen through an open doorway, which the masks call "door", and is not
    measured: an unseen apartment's cue was 24 % off that way, saying 6 %. On 103 rendered runs (seeds
    115-141; id, palette and noisy masks) the 21 groups set aside held 0.89-0.99 wall there and were
    8-36 % off a door's height; none of the 164 groups within 3 % of it held more than 0.81 (a real
    door under mask noise 0.2, its leaf's points called wall). A real door set aside costs little:
    the doors lifted onto the walls measure it again (``door_from_openings``). Not in the paper."""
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
    across each corner; 0.05 m is several times the noise of a rendered scene's sparse SfM cloud).
    A noisier cloud widens it: see ``face_band_sigmas``."""
    face_band_sigmas: float = 2.0
    """The face band is at least this many times the cloud's measured face thickness (the median RMS
    distance of ``ransac_neighbors`` nearest wall points to their own plane, ``geometry.planes.
    face_thickness``), not only ``face_distance_m``. Real photos of a facade give SfM points about
    10 cm off their face: a 5 cm band cut each face into two or three parallel slabs, and which of
    them most RANSAC runs kept changed with the seed (another wall set on the Sceaux photos). A
    rendered scene's 1-2 cm keeps the 5 cm band. 0: ``face_distance_m`` alone."""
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
    shared_ceiling_min_walls: int = 2
    """A wall whose top came from its points or is a lower bound is raised to its storey's ceiling
    where at least this many walls of the storey had their tops from the masks' ceiling lines and
    agree within ``level_snap_m`` (``measure.shared_ceiling``; 0: off). Not in the paper."""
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
    corner_on_line_m: float = 0.05
    """Beyond ``corner_extend_m``, a wall end goes on to a corner when the other wall's free end lies
    this close to its line, metres (an L corner a sparse scan left open 2.5 m: the evidence is the end
    on the line, not the distance). About a face band: an end farther off is another wall's."""
    snap_angle_deg: float = 5.0
    """A face within this of one of the plan's directions (0 and 90 degrees after orient, or a kept
    oblique one) is turned onto it, degrees (0: off)."""
    oblique_min_points: int = 250
    """Faces off the Manhattan directions are kept, as an oblique direction, only when they hold this
    many points together; else dropped (a plane through clutter, or across two walls)."""
    min_thickness_m: float = 0.05
    """Two parallel faces seen from opposite sides at least this far apart ..."""
    max_thickness_m: float = 0.60
    """... and at most this, overlapping along most of the shorter, are the two faces of one wall, metres."""
    default_thickness_m: float | None = None
    """Thickness given to walls seen from one side only (``--wall-thickness``); None: none (Revit's type)."""
    snap_min_angle_deg: float = 30.0
    """Walls meeting at less than this angle are treated as parallel and never snapped, degrees."""
    ransac_neighbors: int = 20
    """Each RANSAC hypothesis is the plane of a drawn point's this many nearest neighbours (not in
    the paper, which draws three points: a small wall is then found by every run, not by some)."""
    ransac_runs: int = 5
    """Independent RANSAC runs whose planes are merged (not in the paper, whose one run's planes
    hinge on which sample came first; see ``geometry/planes.py``)."""
    consensus: float = 0.5
    """A plane is a wall only when at least this share (0..1) of the runs found it: a plane fitted
    to clutter or leftovers is a different plane in each run."""
    same_plane_angle_deg: float = 2.0
    """Planes of two runs within this angle ..."""
    same_plane_offset_m: float = 0.05
    """... and this offset of each other are one plane, metres."""
    seed: int = 0
    """Seed of the RANSAC runs (numpy's generator: the same planes on every machine and thread count)."""
    boundaries: bool = True
    """Also measure walls from where the label masks meet the floor and the ceiling (``walls/boundaries.py``):
    blank walls give SfM no points, but every view shows their foot (issue 14)."""
    boundary_clear_px: int = 2
    """A wall-floor (wall-ceiling) contact counts only when no pixel of another label (furniture,
    background, a door) lies within this of it, pixels: such an edge is an occlusion, not a contact."""
    boundary_seam_share: float = 0.01
    """A view with no ceiling contact: a seam of background pixels between its ceiling and walls no
    wider than this share of the image's smaller side is split between them, and the contacts across
    it give the walls' heads their heights where no clean contact does (``walls/boundaries.py``; 0
    turns it off). Separate detectors' masks rarely tile the image: a plain room whose few ceiling
    views had such seams under mask noise 0.2 lost every wall-ceiling contact, and its walls' tops fell
    back to the highest wall pixels seen (0.30 m short; 2 cm with the seams read)."""
    boundary_max_tilt_deg: float = 30.0
    """The wall pixel must lie above the floor pixel (the ceiling above the wall) within this of the
    image's up direction (world z projected at that pixel), degrees."""
    boundary_split_px: float = 2.0
    """A run of contacts in one image is split where it leaves its chord by more than this, pixels (a
    line on the floor is a line in the image: the kinks are the corners)."""
    boundary_min_pixels: int = 20
    """Straight pieces of fewer contacts are not used."""
    boundary_pixel_sigma_px: float = 0.5
    """A mask edge's error, pixels: each contact's plan error is this across its ray's foot."""
    boundary_max_range_m: float = 12.0
    """Contacts farther than this from the camera in plan are not used, metres (a pixel there spans
    decimetres on a grazing floor)."""
    boundary_merge_m: float = 0.1
    """Pieces of different views on one plan direction and side whose offsets lie within this of each
    other are one wall face, metres (the paper's duplicate distance)."""
    boundary_max_gap_m: float = 2.5
    """Collinear floor-line pieces further apart along the wall than this are separate walls, metres (a
    door, a cupboard and the clearance beside them interrupt a wall's foot, not the wall)."""
    boundary_min_views: int = 2
    """A wall seen only in the masks needs this many views (a one-view line is a mask error)."""
    boundary_oblique_min_views: int = 3
    """Floor lines off the plan's directions give a direction of their own (an angled wall whose
    points are too few for ``oblique_min_points``) only when this many views see them along it
    (``lines.oblique_directions``): seed 0's angled room's slanted wall was seen in 9, the runs
    rounding a house's corners in one or two each."""
    boundary_min_se_m: float = 0.003
    """A boundary wall's offset error is taken as at least this, metres (poses err alike in every view)."""
    sky_tops: bool = True
    """Raise a wall whose top came from its points (no ceiling beside it: an exterior wall) to its top
    edge against the background in the masks (``walls/lines.sky_tops``): SfM points thin out toward a
    wall's head, so their highest one falls 1-7 cm short, and by a different amount in every run."""
    sky_min_views: int = 3
    """... when that edge is seen in at least this many views, each with ``boundary_min_pixels`` contacts."""
    sky_lower_min_views: int = 10
    """A wall whose points reach above that edge is lowered to it only when at least this many views
    see it (in fewer, a lower edge may be a tree or a sign in front of the wall)."""
    camera_height_m: float = 1.5
    """Without floor points, the floor lies this far below the cameras' median height, metres (a
    hand-held capture)."""
    fusion_sigmas: float = 3.0
    """A wall measured by the points and by the masks: offsets within this many combined standard errors
    are averaged (inverse variance); farther apart, the one with the smaller error is kept and
    report.json says why."""


@dataclass(frozen=True)
class OpeningOptions:
    method: str = "lift"
    """``dbscan`` (the paper: clusters of window and door points), ``lift`` (masks lifted onto walls) or
    ``holes`` (rectangular holes in each wall's occupancy raster: clouds without views, ``openings/holes.py``)."""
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
    door_foot_px: float = 3.0
    """A door whose lower edge lies at most this many of its pixels (``pixel_m``, lifted doors) above
    its wall's base, or below it, stands on the floor: its foot is set on the base, so its height is
    its top over the base (the door-height cue measured on the walls, ``orient.lifted``, reads that),
    not over its mask's lower edge, which noise and the floor's own mask eat into (seed 105's noisy
    house: doors 1.4 and 3.4 cm short, their lower edges 1.1 px above the floor). A door whose foot
    is higher (a sill above steps) keeps its own lower edge."""
    door_foot_fraction: float = 0.05
    """... or by at most this share of its height over the base (a step is more; the only rule for
    doors without ``pixel_m``). A door set back in its wall has its mask's lower edge at its recessed
    foot, which lifted onto the wall's face reads higher by the recess times the view's downward
    slope: the plain rooms and noisy rooms of seeds 149 and 150, doors 2.4-7.1 px (2.9-5.1 cm) above
    the floor, were 0.7-2.7 % short that way and 0.1-0.6 % from the base; a facade's doors, seen from
    afar, were within door_foot_px already."""
    lift_depth_from_cloud: bool = True
    """``lift``: measure each opening's depth from the labelled cloud's points of its class inside it."""
    min_depth_points: int = 10
    """``lift``: fewer labelled points than this inside an opening leave its depth unmeasured (with
    ``wall_depth_prior``: its depth is its wall's, and this many points weigh as much as that)."""
    wall_depth_prior: bool = True
    """``lift``: each opening's depth is its own points' recess and its wall's, weighed n : k for n
    points of its own and k = ``min_depth_points`` (``boxes.pooled_depths``); the wall's is the median
    recess of its openings of the kind with ``min_depth_points`` each, when at least
    ``wall_depth_min_openings`` have. Off: an opening's own points alone, when there are enough."""
    wall_depth_min_openings: int = 2
    """``lift``: openings of one kind on one wall with a measured recess that make that wall's."""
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
    hole_band_m: float = 0.04
    """``holes``: points within this of a wall's face plane occupy its raster, metres (a scanner's 3-5
    mm noise, well short of a pane's or leaf's recess)."""
    hole_cell_m: float = 0.02
    """``holes``: the raster's cell, metres (the ingest stage's voxels)."""
    hole_min_fill: float = 0.8
    """``holes``: a hole fills at least this share of its bounding box (a rectangle)."""
    hole_door_floor_m: float = 0.1
    """``holes``: a hole whose bottom is within this of the wall's base is a door, metres."""
    hole_door_min_width_m: float = 0.5
    """``holes``: narrower doors are not doors, metres."""
    hole_door_min_height_m: float = 1.5
    """``holes``: lower doors are not doors, metres."""
    hole_window_min_width_m: float = 0.4
    """``holes``: narrower windows are not windows, metres."""
    hole_window_min_height_m: float = 0.6
    """``holes``: lower windows are not windows, metres."""
    hole_max_depth_m: float = 0.6
    """``holes``: a pane or leaf is looked for up to this far behind the face, metres."""


@dataclass(frozen=True)
class LayoutOptions:
    """Storeys and rooms (stage "layout")."""

    row_gap_m: float = 0.8
    """Window centres more than this apart in height start a new row of windows, metres."""
    row_min_windows: int = 2
    """A row needs this many windows to count for the storeys."""
    row_tolerance_m: float = 0.3
    """Rows within this of an evenly spaced period make storeys (else one storey), metres."""
    room_cell_m: float = 0.02
    """Grid cell the rooms are traced on, metres."""
    room_gap_m: float = 0.1
    """Face lines are grown by this at both ends so the rooms' corners close, metres."""
    room_min_area_m2: float = 1.0
    """Enclosed regions smaller than this are not rooms (slivers, wall cavities), square metres."""
