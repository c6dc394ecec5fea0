# -*- coding: utf-8 -*-
"""The add-in's real client and the "Import from images" flow against the real engine service
(``image2bim serve`` in a child process) and the fake Revit API: health and schema check, a job on
the small rendered room to a schema-valid result, poll, cancel, result, plan view.

CPython 3 only (the engine needs it); the client's pure logic is tested under 2.7 in test_client.py.
"""
from __future__ import division, print_function, unicode_literals

import sys

import pytest

if sys.version_info[0] < 3:
    pytest.skip("the engine service runs on CPython 3 only", allow_module_level=True)

import requests  # noqa: E402

from _service_server import (remember_room_job, room_job, room_scene, running_service,  # noqa: E402
                             shared_workspace)
from addin_samples import project  # noqa: E402
from fake_pyrevit import ConfigSection as Config  # noqa: E402
from image2bim_revit import client as engine_client  # noqa: E402
from image2bim_revit import images_import, settings, validation  # noqa: E402


@pytest.fixture(scope="module")
def service():
    with running_service(shared_workspace()) as svc:
        yield svc


class Bar(object):
    def __init__(self, ui):
        self.ui = ui
        self.cancelled = False

    def update(self, fraction, text):
        self.ui.updates.append((fraction, text))
        if self.ui.cancel_when is not None and self.ui.cancel_when(text):
            self.cancelled = True


class Progress(object):
    def __init__(self, ui):
        self.ui = ui

    def __enter__(self):
        return Bar(self.ui)

    def __exit__(self, *exc_info):
        return False


class ScriptedUi(object):
    """Answers every dialog from a script; records the questions, alerts and progress updates."""

    def __init__(self, url, images, masks=None, door_height="", camera="", cancel_when=None):
        self.texts = {"image2bim engine URL": url, "Door height": door_height, "Camera": camera}
        self.folders = {"Folder of photos": images, "Folder of label masks": masks}
        self.masks = masks
        self.cancel_when = cancel_when
        self.asked, self.alerts, self.updates = [], [], []

    def _answer(self, table, title):
        for prefix, value in table.items():
            if title.startswith(prefix):
                return value
        raise AssertionError("unexpected dialog %r" % title)

    def ask_text(self, title, default):
        self.asked.append((title, default))
        return self._answer(self.texts, title)

    def pick_folder(self, title, folder):
        self.asked.append((title, folder))
        return self._answer(self.folders, title)

    def ask_yes_no(self, question):
        return self.masks is not None

    def choose(self, title, names, default):
        self.asked.append((title, default))
        return default

    def alert(self, message):
        self.alerts.append(message)

    def progress(self, title):
        return Progress(self)


def room_ui(service, **kw):
    scene = room_scene()
    return ScriptedUi(service.url, str(scene.out_dir / "images"), str(scene.out_dir / "masks"),
                      door_height="%g" % scene.door_height_m, camera=scene.camera_arg, **kw)


@pytest.mark.slow  # the one real pipeline job of the service tests (~20-40 s)
def test_the_button_flow_imports_the_room_from_its_photos(service, fake_revit, tmp_path):
    doc, _ = project(fake_revit.db)
    ui, config, saved = room_ui(service), Config(), []
    result = images_import.import_from_images(doc, ui, config, lambda: saved.append(True),
                                              download_dir=str(tmp_path), poll_s=0.2)
    assert ui.alerts == [] and result["state"] == "done", (ui.alerts, result)
    remember_room_job(result["job"]["id"])  # the one real job: the other tests reuse it
    summary = result["summary"]
    assert summary["status"] == "committed"
    assert summary["walls_created"] >= 4 and summary["walls_created"] == len(doc.elements_of(fake_revit.db.Wall))
    assert summary["doors_placed"] + summary["windows_placed"] >= 1
    # The progress bar showed the stages it saw in pipeline order (polling may miss a short one).
    order = ["frames", "poses", "cloud", "orient", "walls", "openings", "layout", "export"]
    # The engine's stages ("stage (N %)"); the import's chunks follow them ("walls (4 of 9)").
    engine_updates = [u for u in ui.updates if u[1].endswith("%)")]
    # rooms come last when the engine found any (bim.json 1.1), else the doors and windows
    last = "image2bim: rooms (" if summary.get("rooms_placed") else "image2bim: doors and windows ("
    assert ui.updates[-1][1].startswith(last), ui.updates[-1]
    seen = []
    for _, text in engine_updates:
        stage = text.split(": ", 1)[1].split(" (")[0]
        if stage in order and stage not in seen:
            seen.append(stage)
    assert "poses" in seen and seen == sorted(seen, key=order.index)
    assert engine_updates[-1] == (1.0, "image2bim: export (100 %)")
    assert [f for f, _ in engine_updates] == sorted(f for f, _ in engine_updates)
    # The plan view was downloaded next to the other job files.
    with open(result["plan_png"], "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert images_import.plan_link(result)[0].startswith("file:///")
    lines = images_import.format_result(result)
    assert lines[0].startswith("Engine job %s: " % result["job"]["id"])
    assert "Walls created: %d (%d duplicates removed)" % (
        summary["walls_created"], summary["duplicates_removed"]) in lines
    assert any(line.startswith("Scale: door_height, factor ") for line in lines)
    # The choices and the engine settings are remembered.
    assert saved == [True]
    config.reload()
    assert settings.read(config, "engine_url") == service.url
    assert settings.read(config, "door_height") == "%g" % room_scene().door_height_m
    assert settings.read(config, "masks_folder").endswith("masks") and settings.read(config, "level") == "Level 1"


def test_the_real_result_is_schema_valid_for_the_engine_and_the_addin(service):
    client = engine_client.EngineClient(service.url)
    health = client.check_engine()
    # The engine writes 1.0 or 1.1; this add-in reads both.
    assert health["schema_version"] in engine_client.addin_schema_versions()
    bim = client.result(room_job(client))
    assert validation.validate_document(bim) == []
    from image2bim.schema import validate_document as engine_validate

    assert engine_validate(bim) == []
    assert len(bim["walls"]) >= 4 and bim["source"]["scale"]["method"] == "door_height"


def test_cancelling_the_progress_bar_cancels_the_job(service, fake_revit, tmp_path):
    doc, _ = project(fake_revit.db)
    ui = room_ui(service, cancel_when=lambda text: "poses" in text)
    result = images_import.import_from_images(doc, ui, Config(), lambda: None, download_dir=str(tmp_path),
                                              poll_s=0.1)
    assert result["state"] == "cancelled" and ui.alerts == []
    job = engine_client.EngineClient(service.url).job(result["job"]["id"])
    assert job["state"] == "cancelled" and job["messages"][-1] == "cancelled during poses"
    assert doc.elements_of(fake_revit.db.Wall) == []
    assert images_import.format_result(result) == ["Job %s was cancelled; nothing was imported." % job["id"]]


def test_a_failed_job_shows_the_pipeline_error(service, fake_revit, tmp_path):
    doc, _ = project(fake_revit.db)
    (tmp_path / "empty").mkdir()
    ui = ScriptedUi(service.url, str(tmp_path / "empty"))
    result = images_import.import_from_images(doc, ui, Config(), lambda: None, poll_s=0.1)
    assert result["state"] == "failed"
    (alert,) = ui.alerts
    assert alert.endswith("%s: the images folder is empty" % (tmp_path / "empty"))
    assert doc.elements_of(fake_revit.db.Wall) == []


def test_an_engine_that_is_not_running_gets_the_command_to_start_it(fake_revit):
    from _service_server import free_port

    doc, _ = project(fake_revit.db)
    url = "http://127.0.0.1:%d" % free_port()
    ui = ScriptedUi(url, "unused")
    assert images_import.import_from_images(doc, ui, Config(), lambda: None) is None
    (alert,) = ui.alerts
    assert alert.startswith("The image2bim engine is not running at %s (connection refused)." % url)
    assert "    image2bim serve --port %d\n" % int(url.rsplit(":", 1)[1]) in alert


def test_an_engine_with_a_token_asks_for_it_until_it_is_right(fake_revit, tmp_path):
    doc, _ = project(fake_revit.db)
    (tmp_path / "empty").mkdir()
    with running_service(tmp_path / "svc", token="right") as svc:
        ui = ScriptedUi(svc.url, str(tmp_path / "empty"))
        tokens = ["wrong", "right"]
        ui.texts["Token of the image2bim engine"] = None
        ui.ask_text = lambda title, default: tokens.pop(0) if title.startswith("Token") else (
            ScriptedUi.ask_text(ui, title, default))
        config = Config()
        settings.write(config, "engine_token", "stale")
        result = images_import.import_from_images(doc, ui, config, lambda: None, poll_s=0.1)
        assert tokens == [] and result["state"] == "failed" and settings.read(config, "engine_token") == "right"
        assert result["job"]["error"].endswith("the images folder is empty")


def test_the_zip_upload_path_of_the_client_reaches_the_same_job_folder(service, tmp_path):
    scene = room_scene()
    client = engine_client.EngineClient(service.url)
    job = client.submit_folders(str(scene.out_dir / "images"), str(scene.out_dir / "masks"),
                                {"camera": scene.camera_arg}, upload=True)
    assert job["upload"] is True and job["images"].endswith("/input/images")
    job_dir = shared_workspace() / "jobs" / job["id"]
    # Counted before the cancel: a cancelled upload's unpacked copy is removed (jobs.release_input),
    # and on a loaded machine CI counted it half removed.
    assert len(list((job_dir / "input" / "images").iterdir())) == len(scene.images)
    assert client.cancel(job["id"])["state"] in ("queued", "running", "cancelled")
    r = requests.get(service.url + "/jobs/%s" % job["id"])
    assert r.status_code == 200


def test_the_engines_warnings_are_shown_after_the_photos_registered(monkeypatch):
    """A model the engine doubts is shown as doubted: its warning lines come with the result."""
    monkeypatch.setattr(images_import.importer, "format_summary", lambda plan, summary: ["Walls created: 5"])
    warning = ("WARNING: 27 frame(s) were left out (frame_0000, frame_0001, frame_0002 ...): placing them "
               "contradicted 3 strongly matched photo pair(s)")
    result = {"state": "done", "plan": None, "summary": {},
              "job": {"id": "j1", "images": "C:/photos", "summary": {"warnings": [warning]}},
              "bim": {"source": {"registered_images": 63, "image_count": 90}}}
    assert images_import.format_result(result) == [
        "Engine job j1: C:/photos", "Photos registered: 63 of 90", warning, "Walls created: 5"]
    result["job"]["summary"] = {"walls": 4}  # an engine from before warnings: none shown
    assert images_import.format_result(result)[2] == "Walls created: 5"
