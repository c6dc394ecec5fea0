"""The routes of the real service (``image2bim serve`` in a child process), driven over HTTP by the
add-in's client and by plain ``requests``: answers, refusals, a failing and a cancelled job, many
pollers at once, a restart that keeps the finished job, and a killed service whose running job the
other one fails."""

from __future__ import annotations

import io
import threading
import zipfile

import pytest
import requests

from _service_server import (room_job, room_options, room_scene, running_service, shared_workspace, wait_final,
                             wait_for)
from image2bim_revit.client import EngineClient, EngineError

TOKEN = "s3cret-token"
HEADERS = {"X-Image2BIM-Token": TOKEN}


@pytest.fixture(scope="module")
def service():
    with running_service(shared_workspace(), token=TOKEN, max_upload_mb=1) as svc:
        yield svc


@pytest.fixture(scope="module")
def client(service):
    return EngineClient(service.url, token=TOKEN)


@pytest.fixture(scope="module")
def done_job(client):
    return room_job(client)


def test_health_needs_no_token_and_names_the_schema(service):
    r = requests.get(service.url + "/health")
    assert r.status_code == 200
    assert r.json() == {"name": "image2bim", "version": "0.1.0", "schema_version": "1.0",
                        "token_required": True, "workers": 1}
    spec = requests.get(service.url + "/openapi.json").json()
    assert {"/jobs", "/jobs/{job_id}", "/jobs/{job_id}/result", "/jobs/{job_id}/files/{name}", "/health"} <= set(
        spec["paths"])
    assert set(spec["paths"]["/jobs"]) == {"get", "post"}
    body = spec["paths"]["/jobs"]["post"]["requestBody"]["content"]
    assert "images" in body["application/json"]["schema"]["properties"]
    assert "archive" in body["multipart/form-data"]["schema"]["properties"]


def test_a_wrong_or_missing_token_is_refused(service):
    assert requests.get(service.url + "/jobs").status_code == 401
    assert requests.get(service.url + "/jobs", headers={"X-Image2BIM-Token": "nope"}).status_code == 401
    assert requests.get(service.url + "/jobs", headers={"Authorization": "Bearer " + TOKEN}).status_code == 200
    with pytest.raises(EngineError, match="needs its token"):
        EngineClient(service.url, token="wrong").jobs()


@pytest.mark.slow  # runs the one real job when no earlier module did
def test_the_finished_job_has_its_result_files_and_summary(service, client, done_job):
    job = client.job(done_job)
    assert job["state"] == "done" and job["progress"] == 1.0 and job["error"] is None
    assert set(job["files"]) == {"report.json", "plan.png", "cloud.ply"}
    assert job["summary"]["walls"] >= 4 and job["summary"]["scale"]["method"] == "door_height"
    stages = [m.split(":")[0] for m in job["messages"] if m.endswith("started")]
    # With a door height, the doors are measured on the walls after the openings stage.
    assert stages == ["frames", "poses", "cloud", "orient", "walls", "openings", "door-height", "layout", "export"]
    png = requests.get(client.file_url(done_job, "plan.png"), headers=HEADERS)
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    # Only the whitelist is served: not bim.json through /files, not the job's state or inputs.
    for name in ("bim.json", "state.json", "..%2Fstate.json", "poses.json"):
        assert requests.get(client.file_url(done_job, name), headers=HEADERS).status_code == 404
    assert requests.get(service.url + "/jobs/../../etc/passwd", headers=HEADERS).status_code == 404


def test_a_missing_folder_is_refused_before_any_job_is_queued(service, client, tmp_path):
    before = len(client.jobs())
    r = requests.post(service.url + "/jobs", json={"images": str(tmp_path / "nope")}, headers=HEADERS)
    assert r.status_code == 400 and r.json()["detail"] == f"images: {tmp_path / 'nope'}: no such file or folder"
    (tmp_path / "file.txt").write_text("x")
    r = requests.post(service.url + "/jobs", json={"images": str(tmp_path), "masks": str(tmp_path / "file.txt")},
                      headers=HEADERS)
    assert r.status_code == 400 and "not a folder" in r.json()["detail"]
    r = requests.post(service.url + "/jobs", json={"images": "relative/dir"}, headers=HEADERS)
    assert r.status_code == 400 and "absolute path" in r.json()["detail"]
    r = requests.post(service.url + "/jobs", json={"images": str(tmp_path), "preset": "fast"}, headers=HEADERS)
    assert r.status_code == 400 and "unknown preset 'fast'" in r.json()["detail"]
    r = requests.post(service.url + "/jobs", json={"images": str(tmp_path), "scale": 1, "door_height": 2},
                      headers=HEADERS)
    assert r.status_code == 422
    r = requests.post(service.url + "/jobs", data="images=/x", headers=dict(HEADERS, **{
        "Content-Type": "text/plain"}))
    assert r.status_code == 415
    assert len(client.jobs()) == before


def _zip(entries):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    return buf.getvalue()


def test_a_zip_entry_outside_the_job_folder_is_refused(service, client):
    before = len(client.jobs())
    for bad, why in (("../evil.jpg", "outside the job folder"), ("images/../../evil.jpg", "outside"),
                     ("/etc/evil.jpg", "absolute path")):
        body = _zip({"images/a.jpg": b"x", bad: b"x"})
        r = requests.post(service.url + "/jobs", files={"archive": ("job.zip", body, "application/zip")},
                          headers=HEADERS)
        assert r.status_code == 400 and why in r.json()["detail"], r.text
    link = zipfile.ZipInfo("images/link.jpg")
    link.external_attr = (0o120777 << 16)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr(link, "/etc/passwd")
    r = requests.post(service.url + "/jobs", files={"archive": ("job.zip", buf.getvalue())}, headers=HEADERS)
    assert r.status_code == 400 and "symbolic link" in r.json()["detail"]
    r = requests.post(service.url + "/jobs", files={"archive": ("job.zip", b"not a zip")}, headers=HEADERS)
    assert r.status_code == 400 and "not a zip" in r.json()["detail"]
    assert len(client.jobs()) == before
    assert not (shared_workspace() / "evil.jpg").exists() and not (shared_workspace() / "jobs" / "evil.jpg").exists()
    assert list((shared_workspace() / "jobs" / ".incoming").iterdir()) == []


def test_an_oversized_upload_is_refused(service, client):
    before = len(client.jobs())
    body = _zip({"images/big.bin": b"\0" * 100}) + b"\0" * (1024 * 1024 + 1)
    r = requests.post(service.url + "/jobs", files={"archive": ("job.zip", body)}, headers=HEADERS)
    assert r.status_code == 413 and "larger than 1 MiB" in r.json()["detail"]

    def chunks():  # no Content-Length (chunked): the limit is applied while reading
        yield (b'--x\r\nContent-Disposition: form-data; name="archive"; filename="a.zip"\r\n'
               b"Content-Type: application/zip\r\n\r\n")
        for _ in range(20):
            yield b"\0" * 65536
    r = requests.post(service.url + "/jobs", data=chunks(),
                      headers=dict(HEADERS, **{"Content-Type": "multipart/form-data; boundary=x"}))
    assert r.status_code == 413
    assert len(client.jobs()) == before


def test_a_job_on_an_empty_folder_fails_with_the_pipeline_error(client, tmp_path):
    (tmp_path / "images").mkdir()
    job = client.submit(str(tmp_path / "images"))
    assert job["state"] == "queued"
    job = wait_final(client, job["id"])
    assert job["state"] == "failed"
    assert job["error"] == f"{tmp_path / 'images'}: the images folder is empty"
    with pytest.raises(EngineError, match="is failed; the result is ready when its state is done"):
        client.result(job["id"])


def test_an_uploaded_zip_job_runs_on_its_extracted_copy(service, client, done_job):
    scene = room_scene()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:  # inside one top folder, as zipping a folder does
        for name in ("frame_0000", "frame_0001"):
            z.write(scene.out_dir / "images" / f"{name}.jpg", f"room/images/{name}.jpg")
            z.write(scene.out_dir / "masks" / f"{name}.png", f"room/masks/{name}.png")
    r = requests.post(service.url + "/jobs", files={"archive": ("room.zip", buf.getvalue())},
                      data={"options": '{"camera": "%s"}' % scene.camera_arg}, headers=HEADERS)
    assert r.status_code == 202, r.text
    job = wait_final(client, r.json()["id"])
    assert job["upload"] is True and job["options"]["camera"] == scene.camera_arg
    job_dir = shared_workspace() / "jobs" / job["id"]
    assert job["images"] == str(job_dir / "input" / "room" / "images")
    # The frames stage read the unpacked masks (its label-id copies are in the job's work folder).
    assert sorted(p.name for p in (job_dir / "work" / "masks").iterdir()) == ["frame_0000.png", "frame_0001.png"]
    # Two frames are too few to register: the pipeline's own error comes back, and the unpacked copy
    # goes (the client still has its zip).
    assert job["state"] == "failed" and job["error"].startswith("poses: ")
    assert not (job_dir / "input").exists() and (job_dir / "state.json").is_file()


def test_a_running_job_is_cancelled_and_stops(client, done_job):
    scene = room_scene()
    job = client.submit(str(scene.out_dir / "images"), str(scene.out_dir / "masks"), room_options(scene))
    wait_for(client, job["id"], lambda j: j["state"] == "running" and j["stage"] == "poses")
    assert client.cancel(job["id"])["state"] in ("running", "cancelled")
    job = wait_final(client, job["id"], timeout_s=60)
    assert job["state"] == "cancelled" and job["error"] is None, job
    assert job["messages"][-1] == "cancelled during poses"
    # Cancelling again changes nothing; a finished job is not cancelled.
    assert client.cancel(job["id"])["state"] == "cancelled"
    assert client.cancel(room_job(client))["state"] == "done"


def test_a_queued_job_is_cancelled_at_once(client, tmp_path):
    scene = room_scene()
    running = client.submit(str(scene.out_dir / "images"), str(scene.out_dir / "masks"), room_options(scene))
    queued = client.submit(str(scene.out_dir / "images"), str(scene.out_dir / "masks"), room_options(scene))
    assert client.job(queued["id"])["state"] == "queued"
    assert client.cancel(queued["id"])["state"] == "cancelled"
    client.cancel(running["id"])
    assert wait_final(client, running["id"], timeout_s=60)["state"] == "cancelled"
    job = client.job(queued["id"])
    assert job["state"] == "cancelled" and job["started"] is None


def test_twenty_clients_polling_at_once_all_get_answers(service, done_job):
    answers, errors = [], []

    def poll():
        c = EngineClient(service.url, token=TOKEN)
        try:
            for _ in range(5):
                answers.append(c.job(done_job)["state"])
        except Exception as exc:  # collected and asserted below, not lost in the thread
            errors.append(exc)

    threads = [threading.Thread(target=poll) for _ in range(20)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert errors == [] and answers == ["done"] * 100


def test_unknown_jobs_are_404(service, client):
    for path in ("/jobs/20990101-000000-abcdef", "/jobs/not-an-id", "/jobs/not-an-id/result"):
        r = requests.get(service.url + path, headers=HEADERS)
        assert r.status_code == 404 and "no job" in r.json()["detail"]
    assert requests.delete(service.url + "/jobs/20990101-000000-abcdef", headers=HEADERS).status_code == 404


def test_a_worker_that_dies_fails_its_job_and_is_replaced(client, tmp_path):
    import os
    import signal

    scene = room_scene()
    job = client.submit(str(scene.out_dir / "images"), str(scene.out_dir / "masks"), room_options(scene))
    job = wait_for(client, job["id"], lambda j: j["state"] == "running" and j["worker_pid"])
    os.kill(job["worker_pid"], signal.SIGKILL)  # the worker this service spawned for this job
    job = wait_final(client, job["id"], timeout_s=30)
    assert job["state"] == "failed" and job["error"] == "the worker process died (exit code -9)"
    (tmp_path / "images").mkdir()
    after = wait_final(client, client.submit(str(tmp_path / "images"))["id"], timeout_s=60)
    assert after["state"] == "failed" and after["worker_pid"] != job["worker_pid"]


@pytest.mark.slow  # two more services, one killed with a job running
def test_a_service_killed_with_a_job_running_leaves_it_failed_on_the_other_one(tmp_path):
    """SIGKILL: no shutdown runs and no recover comes after; the survivor fails the job when asked."""
    scene = room_scene()
    with running_service(tmp_path / "ws", token=TOKEN) as first, running_service(tmp_path / "ws", token=TOKEN) as other:
        job = EngineClient(first.url, token=TOKEN).submit(str(scene.out_dir / "images"), str(scene.out_dir / "masks"),
                                                          room_options(scene))
        other_client = EngineClient(other.url, token=TOKEN)
        wait_for(other_client, job["id"], lambda j: j["state"] == "running")
        first.process.kill()
        first.process.wait()
        # Its worker dies with it (PR_SET_PDEATHSIG), a moment later.
        job = wait_final(other_client, job["id"], timeout_s=30)
        assert job["state"] == "failed" and job["error"].startswith("interrupted: the service stopped")
        assert [j["state"] for j in other_client.jobs() if j["id"] == job["id"]] == ["failed"]


@pytest.mark.slow  # two services, one stopped with a job running (last test: it stops the module's service)
def test_a_restarted_service_keeps_finished_jobs_and_fails_interrupted_ones(service, client, done_job):
    scene = room_scene()
    before = client.result(done_job)
    interrupted = client.submit(str(scene.out_dir / "images"), str(scene.out_dir / "masks"), room_options(scene))
    wait_for(client, interrupted["id"], lambda j: j["state"] == "running")
    with running_service(shared_workspace(), token=TOKEN, workers=2) as other:
        # Both services share the workspace; stopping the first one interrupts its running job.
        from _service_server import stop_service

        stop_service(service)
        again = EngineClient(other.url, token=TOKEN)
        assert again.result(done_job) == before
        ids = [j["id"] for j in again.jobs()]
        assert done_job in ids and interrupted["id"] in ids
        job = again.job(interrupted["id"])
        assert job["state"] == "failed" and job["error"].startswith("interrupted: the service stopped")
