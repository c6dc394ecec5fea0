"""The job store: every job is a folder under the service workspace, its state in ``state.json``.

Layout::

    WORKSPACE/jobs/ID/
      state.json      the JobState (``models.JobState``), rewritten atomically on every change
      input/          an uploaded zip's images/ (and masks/), extracted (JSON jobs read in place)
      work/           the pipeline's workspace (``image2bim.workspace``): bim.json, plan.png, ...
      cancel          exists once the job was cancelled; the worker's Progress checks it
      purge           exists once a purge was asked while the job ran: its worker removes the folder
      owner.lock      the process that may change state.json now (``ownership.JobLock``)
      traceback.txt   only when the pipeline failed with an unexpected (non-image2bim) error

A job folder is built under ``jobs/.incoming/`` and renamed into place, so a listed job always has
its state and input; a purged one is renamed into ``jobs/.trash/`` and removed there. Who writes
``state.json``: the web process at creation; after that only the holder of ``owner.lock``, the
worker that runs the job, or the web process for a moment (cancelling a queued job, failing an
interrupted one). Both write whole files (write, then rename). Files are the user's only (mode 0600,
folders 0700: ``image2bim serve`` runs with umask 077).

A restarted service (``recover``) lists the old jobs and keeps every finished one with its result.
Queued jobs go back on the queue (they never started; the lock makes a job run once even if two
services saw it queued). A job that was *running* when the service stopped, and whose owner is gone,
is marked failed ("interrupted ..."): rerunning it silently could repeat whatever stopped the service
(a crash, running out of memory); posting it again resumes from the stages already done only when it
is given the same workspace, so the error text says to submit it again. What a killed run left half
made (pycolmap's ``sfm/mapping.*`` folders and ``database.tmp.db*``, write-then-rename temporaries,
staging folders of a killed upload) is removed then too. Two services may share a workspace: when
one is killed after the other started, the survivor fails the dead one's running jobs as soon as it
is asked about them (``current``, which the routes read through).

The workspace may have a quota (``enforce_quota``): the oldest finished jobs are removed first.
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
from .inputs import check_input_path, extract_upload  # noqa: F401 - re-exported for callers of jobs
from .models import FINAL_STATES, SERVED_FILES, JobState
from .ownership import JobLock, owner_alive, read_owner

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
        self.trash = self.jobs_dir / ".trash"

    def create_dirs(self) -> "JobStore":
        """The workspace's folders; InputError naming the workspace when it cannot be one."""
        try:
            for folder in (self.root, self.jobs_dir, self.incoming, self.trash):
                folder.mkdir(mode=0o700, parents=True, exist_ok=True)
            if os.name == "posix":
                self.root.chmod(0o700)  # older workspaces were made 0755
            probe = self.incoming / f".probe-{os.getpid()}-{secrets.token_hex(3)}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            where = Path(exc.filename) if exc.filename else self.root
            reason = exc.strerror or str(exc)
            if self.root.exists() and not self.root.is_dir():
                reason = "a file, not a folder"
            raise InputError(f"--workspace: {self.root}: cannot hold the jobs ({where}: {reason})") from None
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

    def purge_flag(self, job_id: str) -> Path:
        return self.job_dir(job_id) / "purge"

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
        staging.mkdir(mode=0o700)
        # A service started meanwhile must not take this folder for a killed upload's leftovers.
        JobLock.claim(staging, name=STAGING_LOCK)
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
            (staging / STAGING_LOCK).unlink(missing_ok=True)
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
        try:
            self.cancel_flag(job_id).touch()
        except FileNotFoundError:
            raise KeyError(job_id) from None  # purged meanwhile
        if state.state == "queued":
            lock = JobLock.claim(self.job_dir(job_id))
            if lock is None:  # a worker took it this moment: it sees the flag at once
                return self.read(job_id)
            with lock:
                state = self.read(job_id)
                if state.state == "queued":
                    state.state = "cancelled"
                    state.finished = now_iso()
                    state.messages.append("cancelled before it started")
                    self.finish(state)
        return state

    def is_cancelled(self, job_id: str) -> bool:
        return self.cancel_flag(job_id).exists()

    def recover(self) -> list[str]:
        """After a restart: running jobs whose owner is gone become failed (interrupted) and lose
        what their run left half made; returns the queued ids to requeue."""
        self._clear_leftovers()
        requeue = []
        for state in self.list():
            if state.state == "queued":
                requeue.append(state.id)
            else:
                self._settle(state.id)
        return requeue

    def current(self, job_id: str, watched=()) -> JobState:
        """``read``, after failing the job (interrupted) if it is running and its owner is gone: the
        service running it was killed (SIGKILL, out of memory) after this one started, so no
        ``recover`` saw it. ``watched``: pids of this service's own workers, whose death its pool
        reports with the exit code (``WorkerPool.pids``). KeyError when there is no such job."""
        state = self.read(job_id)
        if (state.state != "running" or state.worker_pid in watched
                or owner_alive(read_owner(self.job_dir(job_id)))):
            return state
        self._settle(job_id)
        return self.read(job_id)

    def list_current(self, watched=()) -> list[JobState]:
        """``list``, each running job as ``current`` gives it."""
        out = []
        for state in self.list():
            if state.state == "running":
                try:
                    state = self.current(state.id, watched)
                except KeyError:
                    continue  # purged meanwhile
            out.append(state)
        return out

    def _settle(self, job_id: str) -> None:
        """A job nobody runs: interrupted if it was running, half-made files removed, purged if asked."""
        lock = JobLock.claim(self.job_dir(job_id))
        if lock is None:
            return  # still owned by a live process (another service's worker)
        with lock:
            state = self.read(job_id)
            if state.state == "running":
                state.state = "failed"
                state.error = INTERRUPTED
                state.finished = now_iso()
                state.messages.append(INTERRUPTED)
                self.finish(state)
            clean_run_leftovers(self.job_dir(job_id))
            if self.purge_flag(job_id).exists() and state.state in FINAL_STATES:
                self._remove(job_id)

    def _clear_leftovers(self) -> None:
        """Staging folders of uploads whose process is gone, and purged folders not yet removed."""
        for folder in list(self.incoming.iterdir()) if self.incoming.is_dir() else []:
            if not owner_alive(read_owner(folder, STAGING_LOCK)):
                shutil.rmtree(folder, ignore_errors=True)
        for folder in list(self.trash.iterdir()) if self.trash.is_dir() else []:
            shutil.rmtree(folder, ignore_errors=True)

    def fail(self, job_id: str, error: str) -> None:
        """Mark a job failed from outside its worker (the worker process died)."""
        lock = JobLock.claim(self.job_dir(job_id))
        if lock is None:
            return
        with lock:
            state = self.read(job_id)
            if state.state in FINAL_STATES:
                return
            state.state, state.error, state.finished = "failed", error, now_iso()
            state.messages.append(error)
            self.finish(state)
            if self.purge_flag(job_id).exists():
                self._remove(job_id)

    # ---------------------------------------------------------------------------------- disk
    def finish(self, state: JobState) -> None:
        """Write a final state, last: the folder is settled first (what a run that did not end
        done left half made, a failed or cancelled upload's copy), so a client that sees the state
        sees the folder as it stays."""
        if state.state != "done":
            clean_run_leftovers(self.job_dir(state.id))
        self.release_input(state)
        self.write(state)

    def release_input(self, state: JobState) -> None:
        """A failed or cancelled upload's unpacked copy goes (the client still has its zip)."""
        if state.upload and state.state in ("failed", "cancelled"):
            shutil.rmtree(self.job_dir(state.id) / "input", ignore_errors=True)

    def purge(self, job_id: str) -> JobState:
        """Cancel the job and remove its folder: at once when no process runs it, else its worker
        removes it when it stops. Returns the last state; the job is gone from ``list`` after."""
        state = self.read(job_id)
        try:
            # The flag first: a worker that finishes the job now removes the folder itself.
            self.purge_flag(job_id).touch()
            state = self.cancel(job_id)
        except (FileNotFoundError, KeyError):
            return state  # it is gone already
        lock = JobLock.claim(self.job_dir(job_id))
        if lock is not None:
            with lock:
                try:
                    state = self.read(job_id)
                except KeyError:
                    return state
                if state.state in FINAL_STATES:
                    self._remove(job_id)
        return state

    def _remove(self, job_id: str) -> None:
        """Out of the listing at once (a rename), then deleted."""
        self.trash.mkdir(mode=0o700, parents=True, exist_ok=True)
        gone = self.trash / f"{job_id}-{secrets.token_hex(3)}"
        try:
            os.replace(self.job_dir(job_id), gone)
        except FileNotFoundError:
            return
        shutil.rmtree(gone, ignore_errors=True)

    def usage_bytes(self) -> int:
        total = 0
        for folder, _, names in os.walk(self.jobs_dir):
            for name in names:
                try:
                    total += os.lstat(os.path.join(folder, name)).st_size
                except OSError:
                    continue
        return total

    def enforce_quota(self, limit_bytes: int | None, keep=()) -> list[str]:
        """Remove the oldest finished jobs (by finish time) until the workspace holds at most
        ``limit_bytes``; jobs in ``keep`` stay. Returns the removed ids."""
        if limit_bytes is None:
            return []
        removed = []
        finished = sorted((s for s in self.list() if s.state in FINAL_STATES and s.id not in keep),
                          key=lambda s: (s.finished or "", s.id))
        used = self.usage_bytes()
        for state in finished:
            if used <= limit_bytes:
                break
            lock = JobLock.claim(self.job_dir(state.id))
            if lock is None:
                continue
            with lock:
                self._remove(state.id)
            removed.append(state.id)
            used = self.usage_bytes()
        return removed


#: The lock of a staging folder under ``jobs/.incoming`` (removed before it becomes a job).
STAGING_LOCK = "staging.lock"


def clean_run_leftovers(job_dir: Path) -> list[Path]:
    """Remove what a killed run leaves half made in a job folder; returns what was removed."""
    work = Path(job_dir) / "work"
    found = list((work / "sfm").glob("mapping.*")) + list((work / "sfm").glob("database.tmp.db*"))
    found += [p for p in work.rglob("*.tmp.*") if p.is_file()] if work.is_dir() else []
    found += list(Path(job_dir).glob("state.*.tmp.json")) + list(Path(job_dir).glob(".owner.lock.*"))
    for path in found:
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    return found
