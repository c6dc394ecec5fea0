"""The job store on disk, upload unpacking, input checks, and running one job in-process (worker.run_job)."""

from __future__ import annotations

import io
import json
import os
import zipfile

import pytest

from image2bim.errors import InputError
from image2bim.service.inputs import check_input_path, extract_upload
from image2bim.service.jobs import INTERRUPTED, JobStore, clean_run_leftovers, valid_job_id
from image2bim.service.ownership import JobLock
from image2bim.service.worker import FlagEvent, JobProgress, planned_stages, run_job


@pytest.fixture
def store(tmp_path):
    return JobStore(tmp_path / "svc").create_dirs()


def test_a_job_is_a_folder_with_an_atomic_state(store, tmp_path):
    state = store.create(str(tmp_path), None, {"door_height": 2.1})
    assert valid_job_id(state.id) and state.state == "queued"
    on_disk = json.loads((store.jobs_dir / state.id / "state.json").read_text())
    assert on_disk["state"] == "queued" and on_disk["options"] == {"door_height": 2.1}
    assert [s.id for s in store.list()] == [state.id]
    assert list(store.incoming.iterdir()) == []
    # Leftovers of a write (state.*.tmp.json) or stray folders are not jobs.
    (store.jobs_dir / "not-a-job").mkdir()
    assert [s.id for s in store.list()] == [state.id]


def test_an_upload_that_fails_leaves_no_job(store):
    def broken(input_dir):
        raise InputError("upload: boom")

    with pytest.raises(InputError):
        store.create(None, None, {}, upload=broken)
    assert store.list() == [] and list(store.incoming.iterdir()) == []


def test_cancel_flags_a_running_job_and_finishes_a_queued_one(store, tmp_path):
    queued = store.create(str(tmp_path), None, {})
    assert store.cancel(queued.id).state == "cancelled" and store.is_cancelled(queued.id)
    running = store.create(str(tmp_path), None, {})
    state = store.read(running.id)
    state.state = "running"
    store.write(state)
    assert store.cancel(running.id).state == "running" and store.is_cancelled(running.id)


def test_recover_fails_interrupted_jobs_and_requeues_queued_ones(store, tmp_path):
    ids = [store.create(str(tmp_path), None, {}).id for _ in range(3)]
    for job_id, name in zip(ids, ("running", "done", "queued")):
        state = store.read(job_id)
        state.state = name
        store.write(state)
    assert store.recover() == [ids[2]]
    interrupted = store.read(ids[0])
    assert interrupted.state == "failed" and interrupted.error == INTERRUPTED and interrupted.finished
    assert store.read(ids[1]).state == "done"


def test_a_running_job_whose_owner_died_is_failed_when_read(store, tmp_path):
    """Another service ran it and was killed after this one's recover (``current``, the routes' read)."""
    import subprocess
    import sys

    dead, live = (store.create(str(tmp_path), None, {}).id for _ in range(2))
    for job_id in (dead, live):
        _state(store, job_id, "running")
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from image2bim.service.ownership import JobLock; "
        "locks = [JobLock.claim(f) for f in sys.argv[1:]]; print(all(locks), flush=True); time.sleep(60)"),
        str(store.job_dir(dead)), str(store.job_dir(live))], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "True"
    holder.kill()
    holder.wait()
    lock = JobLock.claim(store.job_dir(live))  # this process runs it now: alive
    assert store.read(dead).state == "running"  # read alone changes nothing
    assert {s.id: s.state for s in store.list_current()} == {dead: "failed", live: "running"}
    interrupted = store.current(dead)
    assert interrupted.error == INTERRUPTED and interrupted.finished and not (store.job_dir(dead) / "owner.lock").exists()
    assert store.current(live).state == "running"
    lock.release()


def test_a_final_state_is_written_after_the_folder_is_settled(store, tmp_path, monkeypatch):
    """A client that sees failed must not still find the upload's copy or a half-made mapping."""
    def unpack(input_dir):
        (input_dir / "images").mkdir(parents=True)
        return input_dir / "images", None

    job = store.create(None, None, {}, upload=unpack)
    state = _state(store, job.id, "running")
    (store.work_dir(job.id) / "sfm" / "mapping.x1").mkdir(parents=True)
    seen = []
    write = store.write
    monkeypatch.setattr(store, "write", lambda s: (seen.append(sorted(
        str(p.relative_to(store.job_dir(job.id))) for p in store.job_dir(job.id).rglob("*"))), write(s)))
    state.state = "failed"
    store.finish(state)
    assert seen == [["state.json", "work", "work/sfm"]] and store.read(job.id).state == "failed"


def test_run_job_reports_the_pipeline_error(store, tmp_path):
    (tmp_path / "images").mkdir()
    job = store.create(str(tmp_path / "images"), None, {})
    assert run_job(store.root, job.id) == "failed"
    state = store.read(job.id)
    assert state.error == f"{tmp_path / 'images'}: the images folder is empty"
    assert state.stage == "frames" and state.worker_pid == os.getpid() and state.finished
    assert run_job(store.root, job.id) == "failed"  # a finished job is not run again


def test_run_job_skips_a_job_cancelled_before_it_started(store, tmp_path):
    job = store.create(str(tmp_path), None, {})
    store.cancel_flag(job.id).touch()  # the web process flagged it but had not yet rewritten the state
    assert run_job(store.root, job.id) == "cancelled"
    assert store.read(job.id).started is None


def test_flag_event_looks_like_a_threading_event(tmp_path):
    event = FlagEvent(tmp_path / "cancel", poll_s=0.01)
    assert not event.is_set() and event.wait(0.03) is False
    event.set()
    assert event.is_set() and event.wait(10) is True


def test_job_progress_is_monotonic_over_the_weighted_stages(store, tmp_path):
    state = store.create(str(tmp_path), None, {})
    stages = planned_stages(masks=True, backend="sparse")
    assert stages == ["frames", "poses", "cloud", "orient", "walls", "openings", "layout", "export"]
    # With a door height the doors are measured again on the walls, after the openings.
    assert planned_stages(masks=True, backend="sparse", lifted=True)[5:7] == ["openings", "door-height"]
    progress = JobProgress(store, state, stages, None, min_interval_s=0.0)
    seen = []
    for name in stages:
        progress.start_stage(name)
        progress.update(1, 2)
        seen.append(store.read(state.id).progress)
        progress.end_stage("skipped" if name == "frames" else None)
    assert seen == sorted(seen) and 0 < seen[0] < seen[1] and store.read(state.id).progress == 1.0
    # poses (weight 12 of 20) takes most of the bar: halfway through it is 1/20 + 6/20.
    assert seen[1] == pytest.approx(7 / 20, abs=1e-4)
    messages = store.read(state.id).messages
    assert messages[1] == "frames: started" and messages[2].startswith("frames: skipped (")


def _zip_bytes(entries):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    buf.seek(0)
    return buf


def test_extract_finds_images_at_the_root_or_in_one_top_folder(tmp_path):
    images, masks = extract_upload(_zip_bytes({"images/a.jpg": b"1", "masks/a.png": b"2"}), tmp_path / "a", 10**6)
    assert images == str(tmp_path / "a" / "images") and masks == str(tmp_path / "a" / "masks")
    images, masks = extract_upload(_zip_bytes({"scan/images/a.jpg": b"1"}), tmp_path / "b", 10**6)
    assert images == str(tmp_path / "b" / "scan" / "images") and masks is None
    assert (tmp_path / "b" / "scan" / "images" / "a.jpg").read_bytes() == b"1"


@pytest.mark.parametrize("name, why", [
    ("../x.jpg", "points outside the job folder"), ("images/../../x.jpg", "points outside the job folder"),
    ("/abs/x.jpg", "is an absolute path"), ("C:/x.jpg", "is an absolute path"),
    ("..\\x.jpg", "points outside the job folder")])
def test_extract_refuses_entries_outside_the_folder_before_writing(tmp_path, name, why):
    with pytest.raises(InputError, match=why.replace("(", r"\(")):
        extract_upload(_zip_bytes({"images/a.jpg": b"1", name: b"2"}), tmp_path / "in", 10**6)
    assert not (tmp_path / "in").exists() and not (tmp_path / "x.jpg").exists()


def test_extract_refuses_links_bombs_and_zips_without_images(tmp_path):
    link = zipfile.ZipInfo("images/a.jpg")
    link.external_attr = 0o120777 << 16
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr(link, "/etc/passwd")
    with pytest.raises(InputError, match="symbolic link"):
        extract_upload(buf, tmp_path / "l", 10**6)
    with pytest.raises(InputError, match="exceed 1 MiB"):
        extract_upload(_zip_bytes({"images/a.bin": b"\0" * (2 * 2**20)}), tmp_path / "z", 2**20)
    with pytest.raises(InputError, match="no images/ folder"):
        extract_upload(_zip_bytes({"photos/a.jpg": b"1", "other/b.jpg": b"1"}), tmp_path / "n", 10**6)
    with pytest.raises(InputError, match="not a zip file"):
        extract_upload(io.BytesIO(b"plain"), tmp_path / "p", 10**6)


def test_check_input_path_names_the_field_and_the_problem(tmp_path):
    assert check_input_path(str(tmp_path), "images", folder_only=False) == str(tmp_path.resolve())
    assert check_input_path(None, "masks", folder_only=True) is None
    (tmp_path / "v.mp4").write_bytes(b"x")
    assert check_input_path(str(tmp_path / "v.mp4"), "images", folder_only=False).endswith("v.mp4")
    with pytest.raises(InputError, match=r"^masks: .*v\.mp4: not a folder$"):
        check_input_path(str(tmp_path / "v.mp4"), "masks", folder_only=True)
    with pytest.raises(InputError, match="no such file or folder"):
        check_input_path(str(tmp_path / "gone"), "images", folder_only=False)
    with pytest.raises(InputError, match="give an absolute path"):
        check_input_path("rel", "images", folder_only=False)
    if os.geteuid() != 0:  # root reads every folder
        locked = tmp_path / "locked"
        locked.mkdir(mode=0)
        with pytest.raises(InputError, match="cannot be read"):
            check_input_path(str(locked), "images", folder_only=False)


def test_a_state_write_retries_while_the_file_is_held(store, tmp_path, monkeypatch):
    import image2bim.service.jobs as jobs

    state = store.create(str(tmp_path), None, {})
    real, calls = jobs.write_json, []

    def held_twice(path, data):
        calls.append(path)
        if len(calls) <= 2:
            raise PermissionError(13, "The process cannot access the file", str(path))
        real(path, data)

    monkeypatch.setattr(jobs, "write_json", held_twice)
    state.stage = "poses"
    store.write(state)
    assert len(calls) == 3 and store.read(state.id).stage == "poses"


def _state(store, job_id, name, finished=None):
    state = store.read(job_id)
    state.state, state.finished = name, finished
    store.write(state)
    return state


def test_recover_removes_what_a_killed_run_left_half_made(store, tmp_path):
    job = store.create(str(tmp_path), None, {})
    _state(store, job.id, "running")
    work = store.work_dir(job.id)
    (work / "sfm" / "mapping.k3j2" / "0").mkdir(parents=True)
    for name in ("sfm/database.tmp.db", "sfm/database.tmp.db-journal", "cloud.x1y2.tmp.ply", "poses.json"):
        (work / name).write_bytes(b"x")
    (store.job_dir(job.id) / "state.abc.tmp.json").write_text("{")
    store.incoming.joinpath("20990101-000000-dead00").mkdir()  # an upload killed while unpacking
    assert store.recover() == []
    left = sorted(str(p.relative_to(store.job_dir(job.id))) for p in store.job_dir(job.id).rglob("*"))
    assert left == ["state.json", "work", "work/poses.json", "work/sfm"]
    assert list(store.incoming.iterdir()) == []


def test_a_job_held_by_a_live_process_is_not_touched_by_recover_cancel_or_purge(store, tmp_path):
    """Another service's worker (here: a child process holding the lock) owns the running job."""
    import subprocess
    import sys
    import time

    job = store.create(str(tmp_path), None, {})
    _state(store, job.id, "running")
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from image2bim.service.ownership import JobLock; "
        f"lock = JobLock.claim({str(store.job_dir(job.id))!r}); print(lock is not None, flush=True); "
        "time.sleep(60)")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "True"
        assert store.recover() == [] and store.read(job.id).state == "running"
        store.fail(job.id, "died")
        assert store.purge(job.id).state == "running" and store.read(job.id).state == "running"
        assert store.purge_flag(job.id).exists() and store.is_cancelled(job.id)
    finally:
        holder.kill()
        holder.wait()
    time.sleep(0.05)
    # Its owner gone, the lock is stale: the next start fails the job and, as asked, purges it.
    assert store.recover() == []
    with pytest.raises(KeyError):
        store.read(job.id)


def test_purge_removes_a_finished_or_queued_job_and_its_folder(store, tmp_path):
    done, queued = (store.create(str(tmp_path), None, {}).id for _ in range(2))
    _state(store, done, "done", "2026-01-01T00:00:00Z")
    assert store.purge(done).state == "done"
    assert store.purge(queued).state == "cancelled"
    assert store.list() == [] and not any(store.jobs_dir.glob("2*")) and list(store.trash.iterdir()) == []


def test_the_quota_removes_the_oldest_finished_jobs_first(store, tmp_path):
    ids = [store.create(str(tmp_path), None, {}).id for _ in range(4)]
    for job_id, name, when in zip(ids, ("done", "failed", "running", "done"),
                                  ("2026-01-03", "2026-01-01", None, "2026-01-02")):
        _state(store, job_id, name, when)
        (store.work_dir(job_id)).mkdir()
        (store.work_dir(job_id) / "cloud.ply").write_bytes(b"\0" * 100_000)
    assert store.enforce_quota(None) == []
    assert store.enforce_quota(250_000, keep={ids[1]}) == [ids[3], ids[0]]  # ids[1] kept, ids[2] running
    assert {s.id for s in store.list()} == {ids[1], ids[2]}
    assert store.usage_bytes() < 250_000


def test_store_files_are_the_users_only_under_the_service_umask(tmp_path):
    old = os.umask(0o077)
    try:
        store = JobStore(tmp_path / "svc").create_dirs()
        job = store.create(None, None, {}, upload=lambda d: extract_upload(
            _zip_bytes({"images/a.jpg": b"1", "masks/a.png": b"2"}), d, 10**6))
    finally:
        os.umask(old)
    job_dir = store.job_dir(job.id)
    modes = {str(p.relative_to(job_dir)): p.stat().st_mode & 0o777 for p in job_dir.rglob("*")}
    assert modes == {"state.json": 0o600, "input": 0o700, "input/images": 0o700, "input/masks": 0o700,
                     "input/images/a.jpg": 0o600, "input/masks/a.png": 0o600}
    assert (store.root.stat().st_mode & 0o777, job_dir.stat().st_mode & 0o777) == (0o700, 0o700)


def test_a_workspace_that_cannot_hold_jobs_is_named(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match=r"--workspace: .*file: cannot hold the jobs \(.*a file, not a folder\)"):
        JobStore(tmp_path / "file").create_dirs()
    with pytest.raises(InputError, match=r"--workspace: .*file/under: cannot hold the jobs"):
        JobStore(tmp_path / "file" / "under").create_dirs()
    with pytest.raises(InputError, match=r"--workspace: /proc/image2bim: cannot hold the jobs"):
        JobStore("/proc/image2bim").create_dirs()


def test_clean_run_leftovers_keeps_finished_outputs(tmp_path):
    (tmp_path / "work" / "sfm").mkdir(parents=True)
    (tmp_path / "work" / "sfm" / "database.db").write_bytes(b"x")
    (tmp_path / "work" / "bim.json").write_text("{}")
    assert clean_run_leftovers(tmp_path) == []
    assert sorted(p.name for p in (tmp_path / "work").rglob("*")) == ["bim.json", "database.db", "sfm"]


def test_a_finished_jobs_summary_carries_the_runs_warnings(tmp_path):
    """What the CLI prints last reaches the add-in: the frames left out and why."""
    from pathlib import Path

    from image2bim.service.worker import result_summary
    from image2bim.stages import record_stage
    from image2bim.workspace import Workspace

    bim = Path(__file__).resolve().parents[2] / "shared_schema" / "examples" / "valid_small_room.json"
    ws = Workspace(tmp_path / "ws").create()
    assert result_summary(bim, ws)["warnings"] == [] and result_summary(bim)["warnings"] == []
    record_stage(ws, "poses", {}, [], 1.0, {"contradicted_pairs": [], "unregistered": ["frame_0011"],
                                            "second_pass_rejected": [{"frames": ["frame_0010", "frame_0011"],
                                                                      "inliers": 719, "off_deg": 82.2}]})
    (line,) = result_summary(bim, ws)["warnings"]
    assert line.startswith("WARNING: 1 frame(s) were left out (frame_0011): placing them contradicted 1 ")


def test_a_stage_file_the_warnings_cannot_read_is_a_warning_not_a_failed_job(tmp_path):
    from pathlib import Path

    from image2bim.service.worker import result_summary
    from image2bim.workspace import Workspace

    bim = Path(__file__).resolve().parents[2] / "shared_schema" / "examples" / "valid_small_room.json"
    ws = Workspace(tmp_path / "ws").create()
    ws.walls_json.write_text("{not json", encoding="utf-8")
    summary = result_summary(bim, ws)
    assert summary["walls"] > 0
    (line,) = summary["warnings"]
    assert line.startswith("WARNING: the run's warnings could not be read (") and "walls.json" in line
