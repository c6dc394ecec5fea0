"""The job store: every job is a folder under the service workspace, its state in ``state.json``.

Layout::

    WORKSPACE/jobs/ID/
      state.json      the JobState (``models.JobState``), rewritten atomically on every change
      input/          an uploaded zip's images/ (and masks/), extracted (JSON jobs read in place)
      work/           the pipeline's workspace (``image2bim.workspace``): bim.json, plan.png, ...
      cancel          exists once the job was cancelled; the worker's Progress checks it
      traceback.txt   only when the pipeline failed with an unexpected (non-image2bim) error

A job folder is built under ``jobs/.incoming/`` and renamed into place, so a listed job always has
its state and input. Who writes ``state.json``: the web process at creation and when it cancels a
queued job; after that the worker process that runs it. Both write whole files (write, then rename).

A restarted service (``recover``) lists the old jobs and keeps every finished one with its result.
Queued jobs go back on the queue (they never started). A job that was *running* when the service
stopped is marked failed ("interrupted ..."): rerunning it silently could repeat whatever stopped the
service (a crash, running out of memory); posting it again resumes from the stages already done only
when it is given the same workspace, so the error text says to submit it again.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import stat
import time
import zipfile
from datetime import datetime, timezone
from pathlib import Path, PurePosixPath

from ..atomic import write_json
from ..errors import InputError
from .models import FINAL_STATES, SERVED_FILES, JobState

_JOB_ID = re.compile(r"^[0-9]{8}-[0-9]{6}-[0-9a-f]{6}$")
#: Messages kept in state.json (oldest dropped first).
MAX_MESSAGES = 200
#: Tries at replacing state.json while a reader holds it open (Windows), 50 ms apart.
WRITE_RETRIES = 20
INTERRUPTED = ("interrupted: the service stopped while this job was running; "
               "submit it again to rerun it")


def now_iso() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def new_job_id() -> str:
    return time.strftime("%Y%m%d-%H%M%S", time.gmtime()) + "-" + secrets.token_hex(3)


def valid_job_id(job_id: str) -> bool:
    return bool(_JOB_ID.match(job_id or ""))


class JobStore:
    """Jobs on disk under ``root/jobs``. Safe to use from several processes (see module docstring)."""

    def __init__(self, root):
        self.root = Path(root).expanduser().resolve()
        self.jobs_dir = self.root / "jobs"
        self.incoming = self.jobs_dir / ".incoming"

    def create_dirs(self) -> "JobStore":
        self.incoming.mkdir(parents=True, exist_ok=True)
        return self

    # ---------------------------------------------------------------------------------- paths
    def job_dir(self, job_id: str) -> Path:
        if not valid_job_id(job_id):
            raise KeyError(job_id)
        return self.jobs_dir / job_id

    def state_path(self, job_id: str) -> Path:
        return self.job_dir(job_id) / "state.json"

    def work_dir(self, job_id: str) -> Path:
        return self.job_dir(job_id) / "work"

    def cancel_flag(self, job_id: str) -> Path:
        return self.job_dir(job_id) / "cancel"

    def file_path(self, job_id: str, name: str) -> Path:
        """A servable workspace file (``models.SERVED_FILES``) or ``bim.json``; KeyError otherwise."""
        if name not in SERVED_FILES and name != "bim.json":
            raise KeyError(name)
        return self.work_dir(job_id) / name

    # ---------------------------------------------------------------------------------- states
    def create(self, images: str | None, masks: str | None, options: dict, upload=None) -> JobState:
        """Make a queued job. ``upload``: a callable ``(input_dir) -> (images, masks)`` that fills the
        job's ``input/`` (an uploaded zip); any error it raises leaves no job behind."""
        self.create_dirs()
        job_id = new_job_id()
        staging = self.incoming / job_id
        staging.mkdir()
        try:
            if upload is not None:
                images, masks = upload(staging / "input")
                # Paths as the job will see them once renamed into place.
                final = self.jobs_dir / job_id
                images = str(final / Path(images).relative_to(staging))
                masks = str(final / Path(masks).relative_to(staging)) if masks else None
            state = JobState(id=job_id, state="queued", created=now_iso(), images=str(images),
                             masks=masks, options=options, upload=upload is not None,
                             messages=["queued"])
            write_json(staging / "state.json", state.model_dump())
            os.replace(staging, self.jobs_dir / job_id)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
        return state

    def read(self, job_id: str) -> JobState:
        """The job's state; KeyError when there is no such job."""
        path = self.state_path(job_id)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise KeyError(job_id) from None
        state = JobState.model_validate(data)
        state.files = [n for n in SERVED_FILES if (self.work_dir(job_id) / n).is_file()]
        return state

    def write(self, state: JobState) -> None:
        data = state.model_dump()
        data["messages"] = data["messages"][-MAX_MESSAGES:]
        data["files"] = []
        for attempt in range(WRITE_RETRIES):
            try:
                write_json(self.state_path(state.id), data)
                return
            except PermissionError:
                # Windows refuses to rename over a file another process has open (a GET reading it).
                if attempt == WRITE_RETRIES - 1:
                    raise
                time.sleep(0.05)

    def list(self) -> list[JobState]:
        """Every job, oldest first."""
        if not self.jobs_dir.is_dir():
            return []
        out = []
        for entry in sorted(self.jobs_dir.iterdir()):
            if entry.is_dir() and valid_job_id(entry.name):
                try:
                    out.append(self.read(entry.name))
                except (KeyError, ValueError):
                    continue  # a folder without a readable state is not a job
        return out

    def cancel(self, job_id: str) -> JobState:
        """Ask a queued or running job to stop. The flag comes first: a worker that starts the job
        at the same moment sees it at its next progress check. A queued job is cancelled at once."""
        state = self.read(job_id)
        if state.state in FINAL_STATES:
            return state
        self.cancel_flag(job_id).touch()
        if state.state == "queued":
            state.state = "cancelled"
            state.finished = now_iso()
            state.messages.append("cancelled before it started")
            self.write(state)
        return state

    def is_cancelled(self, job_id: str) -> bool:
        return self.cancel_flag(job_id).exists()

    def recover(self) -> list[str]:
        """After a restart: running jobs become failed (interrupted); returns the queued ids to requeue."""
        requeue = []
        for state in self.list():
            if state.state == "running":
                state.state = "failed"
                state.error = INTERRUPTED
                state.finished = now_iso()
                state.messages.append(INTERRUPTED)
                self.write(state)
            elif state.state == "queued":
                requeue.append(state.id)
        return requeue

    def fail(self, job_id: str, error: str) -> None:
        """Mark a job failed from outside its worker (the worker process died)."""
        state = self.read(job_id)
        if state.state in FINAL_STATES:
            return
        state.state, state.error, state.finished = "failed", error, now_iso()
        state.messages.append(error)
        self.write(state)


# --------------------------------------------------------------------------------------- inputs

def check_input_path(path: str | None, field: str, folder_only: bool) -> str | None:
    """``path`` resolved, or InputError saying what is wrong with it (``field`` names the request key)."""
    if path is None:
        return None
    p = Path(path).expanduser()
    if not p.is_absolute():
        raise InputError(f"{field}: {path}: give an absolute path on the engine's machine")
    if not p.exists():
        raise InputError(f"{field}: {p}: no such file or folder")
    if p.is_dir():
        try:
            next(iter(os.scandir(p)), None)
        except OSError as exc:
            raise InputError(f"{field}: {p}: folder cannot be read ({exc.strerror or exc})") from None
        if not os.access(p, os.R_OK | os.X_OK):
            raise InputError(f"{field}: {p}: folder cannot be read (permission denied)")
    elif folder_only:
        raise InputError(f"{field}: {p}: not a folder")
    elif not os.access(p, os.R_OK):
        raise InputError(f"{field}: {p}: file cannot be read (permission denied)")
    return str(p.resolve())


def _entry_parts(name: str) -> tuple[str, ...]:
    """The path parts of a zip entry name, or InputError when it would land outside the job folder."""
    clean = name.replace("\\", "/")
    if clean.startswith("/") or re.match(r"^[A-Za-z]:", clean):
        raise InputError(f"upload: zip entry {name!r} is an absolute path")
    parts = tuple(p for p in PurePosixPath(clean).parts if p not in ("", "."))
    if ".." in parts:
        raise InputError(f"upload: zip entry {name!r} points outside the job folder (..)")
    return parts


def extract_upload(zip_path, input_dir, max_unzipped_bytes: int) -> tuple[str, str | None]:
    """Unpack an uploaded zip into ``input_dir``; returns ``(images folder, masks folder or None)``.

    The zip holds ``images/`` and optionally ``masks/``, at its root or inside one top folder.
    Refused (InputError) before anything is written: not a zip; an entry that is absolute, has a
    ``..`` part or is a symbolic link; contents larger than ``max_unzipped_bytes``; no ``images/``.
    """
    input_dir = Path(input_dir)
    try:
        archive = zipfile.ZipFile(zip_path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise InputError(f"upload: not a zip file ({exc})") from None
    with archive:
        entries, total = [], 0
        for info in archive.infolist():
            parts = _entry_parts(info.filename)
            if stat.S_ISLNK(info.external_attr >> 16):
                raise InputError(f"upload: zip entry {info.filename!r} is a symbolic link")
            total += info.file_size
            if total > max_unzipped_bytes:
                raise InputError(f"upload: the zip's contents exceed {max_unzipped_bytes // 2**20} MiB")
            if parts and not info.is_dir():
                entries.append((info, parts))
        files = [parts for _, parts in entries]
        prefix = _layout_prefix(files)
        if prefix is None:
            raise InputError("upload: the zip has no images/ folder (expected images/ and optionally masks/)")
        input_dir.mkdir(parents=True)
        root = input_dir.resolve()
        for info, parts in entries:
            target = (root.joinpath(*parts)).resolve()
            if root not in target.parents:
                raise InputError(f"upload: zip entry {info.filename!r} points outside the job folder")
            target.parent.mkdir(parents=True, exist_ok=True)
            with archive.open(info) as src, open(target, "wb") as dst:
                shutil.copyfileobj(src, dst, 1 << 20)
    base = root.joinpath(*prefix)
    masks = base / "masks"
    return str(base / "images"), (str(masks) if masks.is_dir() else None)


def _layout_prefix(files) -> tuple[str, ...] | None:
    """Where ``images/`` is: ``()`` at the root, ``(top,)`` inside a single top folder, else None."""
    if any(len(p) > 1 and p[0] == "images" for p in files):
        return ()
    tops = {p[0] for p in files}
    if len(tops) == 1:
        top = tops.pop()
        if any(len(p) > 2 and p[1] == "images" for p in files):
            return (top,)
    return None
