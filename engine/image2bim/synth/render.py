"""Ray-cast a procedural building into images, label masks and depth, and write a scene folder.

Rendering uses open3d's ``RaycastingScene`` on the CPU: one ray per pixel centre, the hit
triangle gives the label (``Mesh.labels``), the hit point the solid-texture albedo, and the
triangle normal a two-sided Lambertian shade under a fixed light plus ambient. Misses are sky
(label 0). Ray directions have camera-frame z = 1, so the hit distance is the z-depth.

Output folder (``render_scene``)::

    images/frame_0000.jpg   RGB, JPEG quality 92
    masks/frame_0000.png    uint8 class ids (``labels.py``), or the paper's palette as RGB
    depth/frame_0000.npy    float32 z-depth in the camera frame, metres, inf where nothing is hit
    poses.json              true poses, ``views_to_json(views, frame="world")``
    gt_bim.json             the true bim.json (schema 1.0)
    scene.json              kind, seed, images, width, height, intrinsics, camera_arg "fx,fy,cx,cy",
                            door_height_m, ceiling_height_m, markers, gps, counts, mask_format,
                            ground_label; the facade's flight heights
    metric_transforms.json  the true poses as a capture app writes them (noisy; ``extras.py``)
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import labels as L
from ..atomic import atomic_path, write_bytes, write_json
from ..errors import InputError
from ..geometry.camera import Intrinsics, Pose, View, views_to_json
from .buildings import DEFAULT_IMAGES, KINDS, Building, build_building
from .extras import GPS_ORIGIN, GPS_SIGMA_M, MARKER_DICTIONARY, gps_exif, metric_transforms, place_markers
from .texture import albedo

JPEG_QUALITY = 92
FOCAL_FACTOR = 0.8
"""fx = fy = this x image width, pixels (about a 64 degree horizontal field of view)."""
LIGHT_DIRECTION = (0.35, 0.55, 0.76)
"""Direction toward the light, world frame (normalised before use)."""
AMBIENT = 0.4
"""Share of the light that reaches every surface regardless of its normal."""
MASK_FORMATS = ("ids", "paper-interior", "paper-exterior")


def intrinsics_for(size: tuple[int, int]) -> Intrinsics:
    """The synthetic camera for a ``(width, height)`` image: fx = fy = 0.8 width, centred."""
    w, h = size
    f = round(FOCAL_FACTOR * w, 9)  # 76.8, not 76.80000000000001: camera_arg round-trips exactly
    return Intrinsics(f, f, w / 2.0, h / 2.0, int(w), int(h))


@dataclass
class Frame:
    """One rendered view: rgb (h, w, 3) uint8, labels (h, w) uint8, depth (h, w) float32 metres."""

    rgb: np.ndarray
    labels: np.ndarray
    depth: np.ndarray


class Renderer:
    """A building's mesh loaded once into a ray-casting scene."""

    def __init__(self, building: Building, decals: tuple = ()):
        import open3d as o3d

        self.building = building
        self.decals = tuple(decals)
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor(building.mesh.vertices.astype(np.float32)),
                                  o3d.core.Tensor(building.mesh.triangles.astype(np.uint32)))
        self._o3d = o3d
        self._dirs_cache: dict = {}
        self._portals = None
        if building.portals:  # label-only quads: what a view sees through an open doorway is "door"
            verts = np.concatenate([c for c, _ in building.portals]).astype(np.float32)
            tris = np.array([[4 * i, 4 * i + 1, 4 * i + 2] for i in range(len(building.portals))]
                            + [[4 * i, 4 * i + 2, 4 * i + 3] for i in range(len(building.portals))], np.uint32)
            self._portal_labels = np.array([lab for _, lab in building.portals] * 2, np.uint8)
            self._portals = o3d.t.geometry.RaycastingScene()
            self._portals.add_triangles(o3d.core.Tensor(verts), o3d.core.Tensor(tris))

    def _camera_dirs(self, K: Intrinsics) -> np.ndarray:
        key = (K.fx, K.fy, K.cx, K.cy, K.width, K.height)
        if key not in self._dirs_cache:
            jj, ii = np.meshgrid(np.arange(K.width) + 0.5, np.arange(K.height) + 0.5)
            self._dirs_cache[key] = np.stack([(jj - K.cx) / K.fx, (ii - K.cy) / K.fy, np.ones_like(jj)],
                                             axis=-1).reshape(-1, 3).astype(np.float32)
        return self._dirs_cache[key]

    def render(self, K: Intrinsics, pose: Pose) -> Frame:
        d = self._camera_dirs(K) @ pose.R.astype(np.float32)  # world directions, camera z = 1
        rays = np.empty((len(d), 6), dtype=np.float32)
        rays[:, :3] = pose.center
        rays[:, 3:] = d
        ans = self._scene.cast_rays(self._o3d.core.Tensor(rays))
        t = ans["t_hit"].numpy()  # z-depth, because camera-frame z of every direction is 1
        hit = np.isfinite(t)
        mesh = self.building.mesh
        labels = np.zeros(len(t), dtype=np.uint8)
        inv_len = 1.0 / np.sqrt(np.einsum("ij,ij->i", d, d))
        rgb = np.empty((len(t), 3), dtype=np.float32)
        if not hit.all():  # sky, brighter toward the horizon
            miss = np.flatnonzero(~hit)
            elev = np.clip(d[miss, 2] * inv_len[miss], 0.0, 1.0)[:, None]
            rgb[miss] = (1 - elev) * np.array([0.78, 0.86, 0.95], np.float32) + elev * np.array(
                [0.36, 0.55, 0.85], np.float32)
        if hit.any():
            # Interiors hit everywhere: plain slices then, integer indices (faster than masks) else.
            sel = slice(None) if hit.all() else np.flatnonzero(hit)
            prim = ans["primitive_ids"].numpy()[sel].astype(np.int64)
            labels[sel] = mesh.labels[prim]
            th, dh = t[sel], d[sel]
            nh = ans["primitive_normals"].numpy()[sel]
            points = pose.center.astype(np.float32) + th[:, None] * dh
            cos_view = np.einsum("ij,ij->i", nh, dh) * inv_len[sel]
            # A pixel on a slanted surface is long one way only; the geometric mean of its two sides
            # keeps grazing floors and ground detailed (features with parallax) yet unaliased.
            slant = np.sqrt(np.maximum(np.abs(cos_view), 0.05))
            footprint = th / np.float32(K.fx) / slant  # one pixel on the surface, metres
            light = (np.asarray(LIGHT_DIRECTION) / np.linalg.norm(LIGHT_DIRECTION)).astype(np.float32)
            # Two-sided: the side the camera sees faces against the ray.
            n_dot_l = np.where(cos_view > 0, -1.0, 1.0) * (nh @ light)
            shade = AMBIENT + (1 - AMBIENT) * np.clip(n_dot_l, 0.0, 1.0)
            colour = albedo(points, mesh.materials[prim], footprint) * shade[:, None]
            for decal in self.decals:  # printed markers on the walls
                decal.paint(points, colour, shade, K, pose)
            rgb[sel] = colour
        if self._portals is not None:
            pans = self._portals.cast_rays(self._o3d.core.Tensor(rays))
            pt = pans["t_hit"].numpy()
            through = np.isfinite(pt) & (pt < np.where(hit, t, np.inf) - 1e-4)
            labels[through] = self._portal_labels[pans["primitive_ids"].numpy()[through].astype(np.int64)]
        depth = np.where(hit, t, np.inf).astype(np.float32)
        shape = (K.height, K.width)
        return Frame((np.clip(rgb, 0, 1) * 255 + 0.5).astype(np.uint8).reshape(*shape, 3),
                     labels.reshape(shape), depth.reshape(shape))


def encode_mask(labels: np.ndarray, mask_format: str) -> np.ndarray:
    """Class ids (h, w) as written: the ids themselves, or RGB in one of the paper's palettes."""
    if mask_format == "ids":
        return labels
    rgb = np.zeros((*labels.shape, 3), dtype=np.uint8)  # colours the palette lacks are background
    for cid, colour in L.PALETTES[mask_format].items():
        rgb[labels == cid] = colour
    return rgb


@dataclass
class SceneResult:
    """What ``render_scene`` wrote: paths (absolute) and counts."""

    out_dir: Path
    images: list[Path]
    masks: list[Path]
    depths: list[Path]
    poses_json: Path
    gt_bim_json: Path
    scene_json: Path
    counts: dict = field(default_factory=dict)
    camera_arg: str = ""
    door_height_m: float = 0.0


def _png_bytes(array: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def _jpeg_bytes(array: np.ndarray, exif=None) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    # ``is not None``: an Exif holding only the GPS IFD has no top-level tags, so it is falsy, and the
    # drone frames went out without their positions.
    Image.fromarray(array).save(buf, format="JPEG", quality=JPEG_QUALITY,
                                **({"exif": exif} if exif is not None else {}))
    return buf.getvalue()


def render_scene(kind: str, out_dir, seed: int = 0, images: int | None = None, size=(640, 480),
                 mask_format: str = "ids", progress=None, markers: int = 0,
                 marker_size_m: float | None = None, gps: bool | None = None) -> SceneResult:
    """Render scene ``kind`` (one of ``KINDS``) from ``seed`` into ``out_dir``; see the module docstring.

    images : frame count (default 40 for rooms, 150 for the facade); size : (width, height) pixels.
    markers : printed ArUco markers on the walls (``extras.place_markers``), of black edge
    ``marker_size_m`` (default 0.2 m inside, 0.8 m on a facade); gps : GPS EXIF in the frames
    (default: the facade's drone frames).
    Every file is written to a temporary name and renamed, so a killed run leaves no half-file;
    ``frame_*`` files left in ``out_dir`` by an earlier render with more frames are removed.
    """
    if kind not in KINDS:
        raise InputError(f"unknown scene kind {kind!r}; choose one of {', '.join(KINDS)}")
    if mask_format not in MASK_FORMATS:
        raise InputError(f"unknown mask format {mask_format!r}; choose one of {', '.join(MASK_FORMATS)}")
    width, height = (int(v) for v in size)
    if width < 16 or height < 16 or width > 8192 or height > 8192:
        raise InputError(f"image size {width}x{height} is outside 16..8192 pixels")
    n = DEFAULT_IMAGES[kind] if images is None else int(images)
    if n < 1:
        raise InputError(f"--images must be at least 1, got {n}")
    out = Path(out_dir).expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")

    building = build_building(kind, seed)
    K = intrinsics_for((width, height))
    poses = building.camera_path(n)
    extras_rng = np.random.default_rng([int(seed), 77])
    size_m = marker_size_m or (0.2 if building.interior else 0.8)
    decals = place_markers(building.walls, building.openings, int(markers), size_m, extras_rng,
                           building.interior) if markers else []
    gps = (not building.interior) if gps is None else bool(gps)
    exifs, heading = gps_exif(poses, extras_rng) if gps else ([None] * n, None)
    renderer = Renderer(building, decals)
    if progress is not None:
        progress.start_stage("synth")
    names = [f"frame_{i:04d}" for i in range(n)]
    res = SceneResult(out, [], [], [], out / "poses.json", out / "gt_bim.json", out / "scene.json")
    for i, (name, pose) in enumerate(zip(names, poses)):
        frame = renderer.render(K, pose)
        res.images.append(out / "images" / f"{name}.jpg")
        res.masks.append(out / "masks" / f"{name}.png")
        res.depths.append(out / "depth" / f"{name}.npy")
        write_bytes(res.images[-1], _jpeg_bytes(frame.rgb, exifs[i]))
        write_bytes(res.masks[-1], _png_bytes(encode_mask(frame.labels, mask_format)))
        with atomic_path(res.depths[-1]) as tmp:
            np.save(tmp, frame.depth)
        if progress is not None:
            progress.update(i + 1, n, name)

    # A folder rendered before with more frames would mix two scenes: drop our own leftover frames.
    written = set(res.images + res.masks + res.depths)
    for sub, ext in (("images", "jpg"), ("masks", "png"), ("depth", "npy")):
        for stale in sorted((out / sub).glob(f"frame_*.{ext}")):
            if stale not in written:
                stale.unlink()
    write_json(res.poses_json, views_to_json([View(nm, K, p) for nm, p in zip(names, poses)], frame="world"))
    write_json(out / "metric_transforms.json", metric_transforms(names, poses, extras_rng))
    gt = building.gt
    gt["source"]["image_count"] = n
    gt["source"]["registered_images"] = n
    write_json(res.gt_bim_json, gt)
    res.counts = {"images": n, "walls": len(gt["walls"]), "windows": len(gt["windows"]),
                  "doors": len(gt["doors"])}
    res.camera_arg = f"{K.fx:g},{K.fy:g},{K.cx:g},{K.cy:g}"
    res.door_height_m = round(building.door_height_m, 6)
    write_json(res.scene_json, {
        "kind": kind, "seed": int(seed), "images": n, "width": width, "height": height, "intrinsics": K.to_dict(),
        "camera_arg": res.camera_arg, "door_height_m": res.door_height_m, "counts": res.counts,
        "mask_format": mask_format, "interior": building.interior,
        "labels": {str(k): v for k, v in L.CLASS_NAMES.items()},
        "ground_label": L.FLOOR if not building.interior else None,
        "ceiling_height_m": round(float(building.walls[0].height), 6) if building.interior else None,
        "markers": [{"id": d.marker_id, "size_m": round(d.marker_size_m, 6)} for d in decals],
        "marker_dictionary": MARKER_DICTIONARY if decals else None,
        "gps": {"origin": list(GPS_ORIGIN), "heading_deg": round(heading, 6), "sigma_m": list(GPS_SIGMA_M)}
        if gps else None,
        "metric_poses": "metric_transforms.json", **building.info})
    if progress is not None:
        progress.end_stage(f"{n} frames")
    return res
