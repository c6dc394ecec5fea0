"""Typed request and response bodies of the service, and the one mapping from a request to RunOptions.

A job's options are the flags of ``image2bim run`` under the same names (``--door-height`` is
``door_height``, ``--openings`` is ``openings``); ``run_options`` turns them into ``RunOptions``
through ``RunOptions.from_values``, as the command line does, so the two cannot drift.
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator

#: Job states; the last three are final.
STATES = ("queued", "running", "done", "failed", "cancelled")
FINAL_STATES = ("done", "failed", "cancelled")
JobStateName = Literal["queued", "running", "done", "failed", "cancelled"]

#: Files of a job's workspace that ``GET /jobs/{id}/files/{name}`` serves; nothing else is reachable.
SERVED_FILES = {"report.json": "application/json", "plan.png": "image/png",
                "cloud.ply": "application/octet-stream"}


class JobOptions(BaseModel):
    """How to run the pipeline: the options of ``image2bim run`` (see ``image2bim run --help``)."""

    # NaN, Infinity and 1e400 (which JSON parsers read as infinity) are not numbers of any option.
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    preset: str = Field("default", description="named option set: default, indoor-walk, drone-survey")
    labels: str = Field("ids", description="mask encoding: ids, paper-exterior, paper-interior")
    camera: Optional[str] = Field(None, description="known pinhole intrinsics 'fx,fy,cx,cy', pixels")
    scale: Optional[float] = Field(None, gt=0, description="metres per reconstruction unit")
    door_height: Optional[float] = Field(None, gt=0, description="the doors are this tall, metres")
    openings: Optional[Literal["lift", "dbscan"]] = Field(None, description="how windows and doors are found")
    backend: Optional[Literal["sparse", "nerf", "auto"]] = Field(None, description="labelled reconstruction")
    video_frames: Optional[int] = Field(None, ge=2, description="frames taken from a video input")
    seed: Optional[int] = Field(None, ge=0, description="seed of every random choice (default 0)")
    threads: Optional[int] = Field(None, ge=1, description="feature extraction and matching threads")
    detector: Optional[str] = Field(None, description="YOLO-World ONNX path on the engine's machine")
    sam_encoder: Optional[str] = Field(None, description="SAM 2.1 encoder ONNX path")
    sam_decoder: Optional[str] = Field(None, description="SAM 2.1 decoder ONNX path")
    models_config: Optional[str] = Field(None, description="JSON file naming the three models")
    sam_size: Optional[Literal["tiny", "small", "base_plus", "large"]] = Field(
        None, description="SAM 2.1 size from the models config's sam_sizes")
    onnx_provider: Optional[Literal["auto", "cpu", "cuda"]] = None
    mask_walls: Optional[bool] = Field(None, description="false: walls from the labelled points alone, not also "
                                       "from where the masks' walls meet the floor and the ceiling")
    sloping_ground: Optional[bool] = Field(None, description="true: the ground under the walls slopes; without "
                                           "floor points, up from the walls alone, not from the walls' feet")
    wall_confidence: Optional[float] = Field(None, ge=0, le=1, description="detector threshold for walls")
    opening_confidence: Optional[float] = Field(None, ge=0, le=1, description="detector threshold for openings")

    @model_validator(mode="after")
    def _one_scale(self):
        if self.scale is not None and self.door_height is not None:
            raise ValueError("give scale or door_height, not both")
        return self


class JobRequest(JobOptions):
    """``POST /jobs`` with a JSON body: folders on the engine's machine, plus options."""

    images: str = Field(..., description="folder of images, or a video file, on the engine's machine")
    masks: Optional[str] = Field(None, description="folder of label masks (one PNG per image, same stem)")

    def options(self) -> JobOptions:
        return JobOptions(**self.model_dump(exclude={"images", "masks"}, exclude_unset=True))


class JobState(BaseModel):
    """What ``GET /jobs/{id}`` answers; the same as the job's ``state.json``."""

    id: str
    state: JobStateName
    stage: str = Field("", description="the stage running now (or the last one)")
    progress: float = Field(0.0, ge=0, le=1, description="whole job, 0..1")
    messages: list[str] = Field(default_factory=list, description="stage log, oldest first")
    error: Optional[str] = Field(None, description="the pipeline's error text when state is failed")
    created: str = ""
    started: Optional[str] = None
    finished: Optional[str] = None
    images: str = Field("", description="images folder the job reads (an upload's extracted copy)")
    masks: Optional[str] = None
    options: dict = Field(default_factory=dict, description="the options it runs with (JobOptions fields)")
    upload: bool = False
    files: list[str] = Field(default_factory=list, description="names servable at /jobs/{id}/files/NAME now")
    summary: Optional[dict] = Field(None, description="when done: the counts, the scale, the seconds and the "
                                                      "run's warning lines")
    worker_pid: Optional[int] = Field(None, description="process id of the worker running the job")


class JobList(BaseModel):
    jobs: list[JobState]


class Health(BaseModel):
    name: str = "image2bim"
    version: str
    schema_version: str
    token_required: bool
    workers: int


def run_options(options: JobOptions):
    """``RunOptions`` for ``options``, exactly as ``image2bim run`` builds them from its flags.

    Raises ``InputError`` (bad preset, camera text, ...), which the routes answer with 400.
    """
    from ..options import RunOptions

    o = options
    return RunOptions.from_values(
        preset=o.preset, labels=o.labels, camera=o.camera, scale=o.scale, door_height=o.door_height,
        openings=o.openings, backend=o.backend, video_frames=o.video_frames, seed=o.seed, threads=o.threads,
        mask_walls=o.mask_walls, sloping_ground=o.sloping_ground,
        segment={"detector": o.detector, "sam_encoder": o.sam_encoder, "sam_decoder": o.sam_decoder,
                 "models_config": o.models_config, "sam_size": o.sam_size, "provider": o.onnx_provider,
                 "wall_confidence": o.wall_confidence, "opening_confidence": o.opening_confidence})
