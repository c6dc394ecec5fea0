"""Every option of every stage, with its default, in one place (this package).

Each field's docstring gives its unit and, where the value comes from the paper
(``../shared/reference/image-to-bim-paper.txt``, section 3), the paper's value. Where our default
differs from the paper's, the docstring says why. Stages never modify the options they are given.

``capture.py`` (frames, segment, poses), ``reconstruction.py`` (cloud, NeRF), ``extraction.py``
(orient, walls, openings), ``evaluate.py``; here ``RunOptions`` groups them for one run, the named
``PRESETS`` are plain instances, and ``RunOptions.from_values`` builds one from the plain values the
command line, the service and the bench hand in, checking each before any work starts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, replace

from ..errors import InputError
from .capture import FramesOptions, PosesOptions, SegmentOptions
from .evaluate import EvaluateOptions
from .extraction import LayoutOptions, OpeningOptions, OrientOptions, WallOptions
from .ingest import UNITS, IngestOptions
from .reconstruction import NERF_PRESETS, CloudOptions, NerfOptions

#: SegmentOptions fields that ``RunOptions.from_values(segment=...)`` accepts.
SEGMENT_VALUES = ("detector", "sam_encoder", "sam_decoder", "models_config", "sam_size", "provider",
                  "wall_confidence", "opening_confidence", "preview_palette")
SAM_SIZES = ("tiny", "small", "base_plus", "large")
"""The SAM 2.1 sizes (``SegmentOptions.sam_size``)."""


def parse_camera(text: str | None) -> tuple[float, float, float, float] | None:
    """``"fx,fy,cx,cy"`` (pixels) to ``PosesOptions.camera``; None passes through."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) and 0 < v <= LIMITS["camera"] for v in values):
        raise InputError(f"--camera: expected four positive numbers fx,fy,cx,cy in pixels (at most "
                         f"{LIMITS['camera']:g}), got {text!r}")
    return values


def in_world_units(options, metres_per_unit: float):
    """A copy of a stage's options with every ``*_m`` length (metres) in world units of
    ``metres_per_unit`` metres each: the same options when the world is in metres (1.0)."""
    if metres_per_unit == 1.0:
        return options
    changes = {f.name: getattr(options, f.name) / metres_per_unit for f in dataclasses.fields(options)
               if f.name.endswith("_m") and isinstance(getattr(options, f.name), (int, float))
               and not isinstance(getattr(options, f.name), bool)}
    return replace(options, **changes)


def parse_known_length(text: str) -> tuple[str, float]:
    """``"W3=4.30"`` -> ``("w3", 4.3)``; ValueError with the reason otherwise."""
    wall, _, value = text.partition("=")
    try:
        metres = float(value)
    except ValueError:
        metres = math.nan
    if not wall.strip() or not math.isfinite(metres) or metres <= 0:
        raise ValueError(f"expected WALL=METRES with a positive length, got {text!r}")
    return wall.strip().lower(), metres


def parse_known_distance(text: str) -> tuple[str, str, float]:
    """``"W1,W3=5.60"`` -> ``("w1", "w3", 5.6)``; ValueError with the reason otherwise."""
    pair, _, value = text.partition("=")
    a, _, b = pair.partition(",")
    try:
        metres = float(value)
    except ValueError:
        metres = math.nan
    if not a.strip() or not b.strip() or not math.isfinite(metres) or metres <= 0:
        raise ValueError(f"expected WALL,WALL=METRES with a positive distance, got {text!r}")
    return a.strip().lower(), b.strip().lower(), metres


def _positive(name: str, value, integer: bool = False, minimum: float = 0.0, inclusive: bool = False,
              maximum: float | None = None):
    """``value`` when it is a finite number above (or at, ``inclusive``) ``minimum`` and at most
    ``maximum``; else InputError."""
    if value is None:
        return None
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= minimum if inclusive else value > minimum)
    ok = ok and (maximum is None or value <= maximum)
    if integer:
        ok = ok and float(value).is_integer()
    if not ok:
        kind = "an integer" if integer else "a finite number"
        bound = f"at least {minimum:g}" if inclusive else f"above {minimum:g}"
        if maximum is not None:
            bound += f" and at most {int(maximum)}" if integer else f" and at most {maximum:g}"
        raise InputError(f"--{name.replace('_', '-')} must be {kind} {bound}, got {value!r}")
    return int(value) if integer else float(value)


#: Upper bounds of the numeric options: far past any real value, but small enough that nothing
#: overflows or runs forever later (a scale of 1e300 made infinite coordinates after poses had run;
#: a seed over 2**31 - 1 is refused by pycolmap only when poses start).
LIMITS = {"scale": 1e6, "door_height": 50.0, "ceiling_height": 500.0, "marker_size": 10.0,
          "video_frames": 100_000, "nerf_steps": 10_000_000, "seed": 2**31 - 1, "threads": 1024,
          "camera": 1e6}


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
    layout: LayoutOptions = field(default_factory=LayoutOptions)
    """Storeys from the rows of windows, rooms enclosed by the walls."""
    ingest: IngestOptions = field(default_factory=IngestOptions)
    """A cloud the user brings (``--cloud``): its units, voxels and labels by geometry."""
    backend: str = "sparse"
    """Labelled reconstruction: ``sparse`` (SfM points), ``nerf`` or ``auto`` (nerf with a CUDA GPU)."""

    @staticmethod
    def from_values(preset: str = "default", labels: str = "ids", camera: str | None = None,
                    scale: float | None = None, door_height: float | None = None, openings: str | None = None,
                    backend: str | None = None, nerf_preset: str | None = None, nerf_steps: int | None = None,
                    video_frames: int | None = None, seed: int | None = None, threads: int | None = None,
                    segment: dict | None = None, ceiling_height: float | None = None,
                    marker_size: float | None = None, marker_dict: str | None = None,
                    metric_poses: str | None = None, known_lengths=(), known_distances=(),
                    gps: bool | None = None, units: str | None = None,
                    mask_walls: bool | None = None, sloping_ground: bool | None = None) -> "RunOptions":
        """The options of one run from plain values (``image2bim run``'s flags, the service's job).

        None leaves the preset's value. Every value is checked here, before any work: a bad one is
        an ``InputError`` naming its flag.
        """
        if preset not in PRESETS:
            raise InputError(f"--preset: unknown preset {preset!r} (one of {', '.join(PRESETS)})")
        opts = PRESETS[preset]
        scale = _positive("scale", scale, maximum=LIMITS["scale"])
        door_height = _positive("door_height", door_height, maximum=LIMITS["door_height"])
        if scale is not None and door_height is not None:
            raise InputError("give either --scale or --door-height, not both")
        if openings is not None and openings not in ("lift", "dbscan", "holes"):
            raise InputError(f"--openings: unknown method {openings!r} (lift, dbscan or holes)")
        if units is not None and units not in UNITS:
            raise InputError(f"--units: unknown unit {units!r} (one of {', '.join(UNITS)})")
        if backend is not None and backend not in ("sparse", "nerf", "auto"):
            raise InputError(f"--backend: unknown backend {backend!r} (sparse, nerf or auto)")
        video_frames = _positive("video_frames", video_frames, integer=True, minimum=2, inclusive=True,
                                 maximum=LIMITS["video_frames"])
        nerf_steps = _positive("nerf_steps", nerf_steps, integer=True, maximum=LIMITS["nerf_steps"])
        seed = _positive("seed", seed, integer=True, inclusive=True, maximum=LIMITS["seed"])
        threads = _positive("threads", threads, integer=True, maximum=LIMITS["threads"])
        ceiling_height = _positive("ceiling_height", ceiling_height, maximum=LIMITS["ceiling_height"])
        marker_size = _positive("marker_size", marker_size, maximum=LIMITS["marker_size"])
        lengths, distances = _known(known_lengths, known_distances)

        frames = replace(opts.frames, label_format=labels)
        if video_frames is not None:
            frames = replace(frames, video_frames=video_frames)
        poses = replace(opts.poses, camera=parse_camera(camera))
        orient = replace(opts.orient, scale=scale, door_height_m=door_height, ceiling_height_m=ceiling_height,
                         marker_size_m=marker_size, metric_poses=metric_poses, known_lengths=lengths,
                         known_distances=distances)
        if marker_dict:
            orient = replace(orient, marker_dictionary=marker_dict)
        if gps is not None:
            orient = replace(orient, use_gps=bool(gps))
        if sloping_ground:  # the walls' feet are not level: up from the walls alone (ground.level_of)
            orient = replace(orient, level_from_ground=False)
        walls = opts.walls if mask_walls is None else replace(opts.walls, boundaries=bool(mask_walls))
        if seed is not None:
            poses, orient, walls = replace(poses, seed=seed), replace(orient, seed=seed), replace(walls, seed=seed)
        if threads is not None:
            poses = replace(poses, feature_threads=threads, match_processes=threads)
        nerf = NerfOptions.preset(nerf_preset) if nerf_preset else opts.nerf
        if nerf_steps is not None:
            nerf = replace(nerf, steps=nerf_steps)
        ingest = replace(opts.ingest, label_format=labels, scale=scale, **({"units": units} if units else {}))
        return replace(opts, frames=frames, poses=poses, orient=orient, walls=walls, nerf=nerf, ingest=ingest,
                       segment=_segment(opts.segment, segment or {}),
                       openings=replace(opts.openings, method=openings) if openings else opts.openings,
                       backend=backend or opts.backend)


def _known(lengths, distances) -> tuple[tuple, tuple]:
    """``("W3=4.30", ...)`` and ``("W1,W3=5.60", ...)`` (or parsed tuples) as OrientOptions values."""
    out_l, out_d = [], []
    for text in lengths or ():
        try:
            out_l.append(parse_known_length(text) if isinstance(text, str) else (str(text[0]).lower(), float(text[1])))
        except (ValueError, IndexError, TypeError) as exc:
            raise InputError(f"--known-length: {exc}") from None
    for text in distances or ():
        try:
            out_d.append(parse_known_distance(text) if isinstance(text, str)
                         else (str(text[0]).lower(), str(text[1]).lower(), float(text[2])))
        except (ValueError, IndexError, TypeError) as exc:
            raise InputError(f"--known-distance: {exc}") from None
    return tuple(out_l), tuple(out_d)


def _segment(base: SegmentOptions, values: dict) -> SegmentOptions:
    unknown = sorted(set(values) - set(SEGMENT_VALUES))
    if unknown:
        raise InputError(f"segmentation: unknown option(s) {', '.join(unknown)}")
    changes = {k: v for k, v in values.items() if v is not None and v != ""}
    for name in ("wall_confidence", "opening_confidence"):
        if name in changes:
            value = changes[name]
            if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
                raise InputError(f"--{name.replace('_', '-')}: expected a score in 0..1, got {value}")
    if changes.get("sam_size") not in (None, *SAM_SIZES):
        raise InputError(f"--sam-size: unknown SAM 2.1 size {changes['sam_size']!r} ({', '.join(SAM_SIZES)})")
    if changes.get("provider") not in (None, "auto", "cpu", "cuda"):
        raise InputError(f"--onnx-provider: unknown provider {changes['provider']!r} (auto, cpu or cuda)")
    return replace(base, **changes)


#: Named starting points; tweak with ``dataclasses.replace``.
PRESETS: dict[str, RunOptions] = {
    "default": RunOptions(),
    "indoor-walk": RunOptions(poses=PosesOptions(matcher="sequential")),
    "drone-survey": RunOptions(poses=PosesOptions(matcher="sequential", sequential_overlap=15)),
}

__all__ = ["FramesOptions", "SegmentOptions", "PosesOptions", "CloudOptions", "NerfOptions", "NERF_PRESETS",
           "OrientOptions", "WallOptions", "OpeningOptions", "LayoutOptions", "IngestOptions", "EvaluateOptions", "RunOptions", "PRESETS",
           "SEGMENT_VALUES", "in_world_units", "parse_camera", "parse_known_distance", "parse_known_length",
           "replace"]
