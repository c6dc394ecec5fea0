"""Jobs run outside the web process: a pool of worker processes (multiprocessing, spawn) fed by a queue.

Each worker takes one job id at a time from the queue and runs ``run_job``: the pipeline into the
job's ``work/`` folder, with a ``JobProgress`` that writes stage and progress to ``state.json``. The
web process cancels a job by creating its ``cancel`` flag file; ``FlagEvent`` makes that file look
like the ``threading.Event`` that ``image2bim.progress.Progress`` (and pycolmap's cancel watch)
checks, so a running job stops at its next unit of work, with state ``cancelled``.

Spawn (not fork) everywhere: the web process runs threads and an event loop, which fork would copy
half-way; spawn also behaves the same on Windows, where the add-in's engine usually runs. A monitor
thread restarts a worker that died (a crash in a native library) and marks its job failed.
"""

from __future__ import annotations

import multiprocessing
import os
import queue as queue_module
import signal
import threading
import time
import traceback
from pathlib import Path

from ..progress import Progress
from .jobs import INTERRUPTED, JobStore, now_iso
from .ownership import JobLock, die_with_parent, parent_alive

#: Rough share of a job's time per stage, for the overall progress 0..1 (poses dominates on CPU).
STAGE_WEIGHTS = {"frames": 1.0, "segment": 6.0, "poses": 12.0, "cloud": 1.0, "nerf": 12.0, "orient": 1.5,
                 "walls": 1.0, "openings": 1.5, "door-height": 1.5, "layout": 1.0, "export": 1.0}


class FlagEvent:
    """A ``threading.Event`` look-alike over a flag file: set when the file exists (any process)."""

    def __init__(self, path, poll_s: float = 0.1):
        self.path = Path(path)
        self.poll_s = poll_s

    def is_set(self) -> bool:
        return self.path.exists()

    def set(self) -> None:
        self.path.touch()

    def wait(self, timeout: float | None = None) -> bool:
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self.is_set():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return False
            time.sleep(self.poll_s if left is None else min(self.poll_s, left))
        return True


def planned_stages(masks: bool, backend: str, lifted: bool = False) -> list[str]:
    """Stage names in pipeline order (``image2bim.pipeline``), for the progress weights. ``lifted``:
    the run measures the doors on the walls after the openings (``rescale.measures_lifted``), which
    may run orient, walls and openings again."""
    names = ["frames"] + ([] if masks else ["segment"]) + ["poses", "nerf" if backend == "nerf" else "cloud"]
    return names + ["orient", "walls", "openings"] + (["door-height"] if lifted else []) + ["layout", "export"]


class JobProgress(Progress):
    """Records the stage, the whole job's progress and a stage log in the job's state.json.

    Writes at each stage start and end, and at most every ``min_interval_s`` seconds in between.
    """

    def __init__(self, store: JobStore, state, stages, cancel_event, min_interval_s: float = 0.25):
        super().__init__(cancel_event)
        self.store, self.state = store, state
        total = sum(STAGE_WEIGHTS.get(s, 1.0) for s in stages)
        self.offsets, acc = {}, 0.0
        for s in stages:
            self.offsets[s] = (acc / total, STAGE_WEIGHTS.get(s, 1.0) / total)
            acc += STAGE_WEIGHTS.get(s, 1.0)
        self.min_interval_s = min_interval_s
        self._last_write = 0.0
        self._stage_started = time.monotonic()

    def _show(self, stage, fraction, message, start=False, end=False):
        offset, weight = self.offsets.get(stage, (self.state.progress, 0.0))
        self.state.stage = stage
        self.state.progress = round(min(max(offset + weight * fraction, self.state.progress), 1.0), 4)
        if start:
            self._stage_started = time.monotonic()
            self.state.messages.append(f"{stage}: started")
        elif end:
            seconds = time.monotonic() - self._stage_started
            self.state.messages.append(f"{stage}: {message or 'done'} ({seconds:.1f} s)")
        now = time.monotonic()
        if start or end or now - self._last_write >= self.min_interval_s:
            self._last_write = now
            self.store.write(self.state)


def result_summary(bim_path, workspace=None) -> dict:
    """Counts and scale source of a finished job's bim.json (shown by ``GET /jobs/{id}``), and the
    run's warnings (``pipeline.run_warnings``: a part of the model that may be placed wrongly, frames
    left out, sizes no photo showed whole), one line each, which the CLI prints last and the add-in shows
    after the import."""
    import json

    from ..errors import Image2BimError
    from ..pipeline import run_warnings

    doc = json.loads(Path(bim_path).read_text(encoding="utf-8"))
    source = doc.get("source", {})
    try:
        warnings = [line for line in run_warnings(workspace).splitlines() if line] if workspace is not None else []
    except (Image2BimError, OSError, ValueError) as exc:
        # The bim.json is written and valid: a stage file the warnings read, changed since, must not
        # fail a finished job; it is one more line for the modeller instead.
        warnings = [f"WARNING: the run's warnings could not be read ({exc})"]
    return {"walls": len(doc["walls"]), "doors": len(doc["doors"]), "windows": len(doc["windows"]),
            "registered_images": source.get("registered_images"), "image_count": source.get("image_count"),
            "scale": source.get("scale"), "warnings": warnings}


def run_job(store_root, job_id: str) -> str:
    """Run one queued job to its end in this process; returns the final state name.

    A job that is no longer queued (cancelled meanwhile, or already run), or that another live
    process holds, is left alone.
    """
    store = JobStore(store_root)
    try:
        lock = JobLock.claim(store.job_dir(job_id))
    except KeyError:
        return "unknown"
    if lock is None:
        return "owned elsewhere"
    try:
        state = store.read(job_id)
    except KeyError:
        lock.release()
        return "unknown"  # purged while it waited
    try:
        if state.state == "queued":
            _run_claimed(store, state)
        if store.purge_flag(job_id).exists() and state.state in ("done", "failed", "cancelled"):
            store._remove(job_id)
            return state.state
    finally:
        lock.release()
    return state.state


def _run_claimed(store: JobStore, state) -> None:
    from ..errors import Cancelled, Image2BimError
    from ..pipeline import choose_backend, run_pipeline
    from ..rescale import measures_lifted
    from .models import JobOptions, run_options

    job_id = state.id
    if store.is_cancelled(job_id):
        state.state, state.finished = "cancelled", now_iso()
        store.finish(state)
        return
    state.state, state.started, state.worker_pid = "running", now_iso(), os.getpid()
    state.messages.append(f"running in worker process {os.getpid()}")
    store.write(state)
    progress = None
    try:
        options = run_options(JobOptions(**state.options))
        backend, _ = choose_backend(options.backend)
        lifted = measures_lifted(options.orient, options.openings)
        progress = JobProgress(store, state, planned_stages(state.masks is not None, backend, lifted),
                               FlagEvent(store.cancel_flag(job_id)))
        result = run_pipeline(state.images, store.work_dir(job_id), masks=state.masks, options=options,
                              progress=progress)
        state.summary = result_summary(result.bim_json, result.workspace)
        state.summary["seconds"] = round(result.seconds, 2)
        state.state, state.progress = "done", 1.0
        state.messages.append(f"done in {result.seconds:.1f} s")
    except Cancelled as exc:
        state.state = "cancelled"
        state.messages.append(str(exc))
    except Exception as exc:
        if store.is_cancelled(job_id):
            # A library stopped by the cancel request may raise its own error (pycolmap: InterruptedError).
            stage = progress.stage_name if progress is not None else ""
            state.state = "cancelled"
            state.messages.append(f"cancelled during {stage or 'start-up'}")
        elif isinstance(exc, Image2BimError):
            state.state, state.error = "failed", _redacted(str(exc), state.options)
            state.messages.append(f"failed: {state.error}")
        else:  # a bug, not bad input: keep the traceback for the report
            (store.job_dir(job_id) / "traceback.txt").write_text(traceback.format_exc(), encoding="utf-8")
            state.state = "failed"
            state.error = f"internal error: {type(exc).__name__}: {exc} (traceback.txt in the job folder)"
            state.messages.append(state.error)
    state.finished = now_iso()
    store.finish(state)


def _redacted(error: str, options: dict) -> str:
    """An error about a file the client named (palette, models config) without what follows its name:
    the routes checked those files, but one changed since may have texts that quote its content."""
    for field in ("labels", "models_config"):
        path = options.get(field)
        if path and path.endswith(".json") and error.startswith(str(Path(path).expanduser())):
            return f"{field}: {path}: not usable (checked when the job started; the file's content is not shown)"
    return error


def worker_main(job_queue, store_root, parent_pid: int) -> None:
    """A worker process: run queued job ids until a None arrives or the web process is gone."""
    die_with_parent(parent_pid)
    os.umask(0o077)  # uploads, masks, the database and tracebacks are the user's only
    # Ctrl-C in the terminal reaches the whole process group; the web process decides when we stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            job_id = job_queue.get(timeout=1.0)
        except queue_module.Empty:
            if not parent_alive(parent_pid):
                return
            continue
        except (EOFError, OSError):  # the queue's pipe closed with its service
            return
        if job_id is None or not parent_alive(parent_pid):
            return
        try:
            run_job(store_root, job_id)
        except Exception:  # the store itself failed (disk full?): the next job may still run
            traceback.print_exc()


class WorkerPool:
    """``workers`` spawned processes over one queue of job ids; ``submit`` never blocks."""

    def __init__(self, store: JobStore, workers: int = 1, monitor_s: float = 1.0):
        self.store = store
        self.workers = int(workers)
        self.monitor_s = monitor_s
        self._ctx = multiprocessing.get_context("spawn")
        self.queue = self._ctx.Queue()
        self.processes: list = []
        self._stopping = threading.Event()
        self._stopped = threading.Event()
        self._lock = threading.Lock()
        self._monitor = None

    def start(self) -> "WorkerPool":
        with self._lock:
            for _ in range(self.workers):
                self.processes.append(self._spawn())
        self._monitor = threading.Thread(target=self._watch, name="image2bim-worker-monitor", daemon=True)
        self._monitor.start()
        return self

    def _spawn(self):
        p = self._ctx.Process(target=worker_main, args=(self.queue, str(self.store.root), os.getpid()),
                              name="image2bim-worker", daemon=True)
        p.start()
        return p

    def submit(self, job_id: str) -> None:
        self.queue.put(job_id)

    def pids(self) -> set[int]:
        """This pool's workers, dead ones included until the monitor has failed their job."""
        with self._lock:
            return {p.pid for p in self.processes}

    def _jobs_of(self, pid):
        return [s.id for s in self.store.list() if s.state == "running" and s.worker_pid == pid]

    def _watch(self):
        while not self._stopping.wait(self.monitor_s):
            with self._lock:
                for i, p in enumerate(self.processes):
                    if p.is_alive() or self._stopping.is_set():
                        continue
                    for job_id in self._jobs_of(p.pid):
                        self.store.fail(job_id, f"the worker process died (exit code {p.exitcode})")
                    self.processes[i] = self._spawn()
        # Workers started here die when this thread ends (PR_SET_PDEATHSIG is per thread): wait until
        # stop() has let them finish.
        self._stopped.wait()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Ask the workers to finish; a job still running after ``timeout_s`` is stopped and marked
        failed (interrupted). Queued jobs stay queued on disk and are requeued at the next start."""
        self._stopping.set()
        try:
            self._stop_workers(timeout_s)
        finally:
            self._stopped.set()
            if self._monitor is not None:
                self._monitor.join()
        # Dropping the queue releases its semaphores now, not in the resource tracker at exit.
        job_queue, self.queue = self.queue, None
        job_queue.close()
        job_queue.join_thread()

    def _stop_workers(self, timeout_s: float) -> None:
        with self._lock:
            # Drain queued ids first so idle workers see the None at once.
            try:
                while True:
                    self.queue.get_nowait()
            except (queue_module.Empty, OSError, ValueError):
                pass
            for _ in self.processes:
                self.queue.put(None)
            deadline = time.monotonic() + timeout_s
            for p in self.processes:
                p.join(max(0.0, deadline - time.monotonic()))
            for p in self.processes:
                if p.is_alive():
                    # SIGKILL, not SIGTERM: pycolmap installs glog's failure handler, which answers
                    # SIGTERM with a stack trace in the log, not async-signal-safe and so not sure to
                    # end; while the worker lives it holds the job's lock, and failing the job needs
                    # it. Nothing is lost: stage files are written then renamed, and fail() removes
                    # what the run left half made.
                    p.kill()
                    p.join(5.0)
                    for job_id in self._jobs_of(p.pid):
                        self.store.fail(job_id, INTERRUPTED)
            self.processes = []
