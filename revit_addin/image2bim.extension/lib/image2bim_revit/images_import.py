# -*- coding: utf-8 -*-
"""The "Import from images" flow: the engine service builds bim.json from photos, then the same
plan and writer as "Import from JSON" put it into Revit.

``import_from_images(doc, ui, config, save_config, make_client=EngineClient)`` is what the button
calls. Steps: engine URL (remembered) and health/schema check -> images folder, optional masks
folder, optional door height and camera -> level, wall type, families (``choices``) -> post the job
-> poll with a cancellable progress bar -> result, validated (``validation``) -> ``importer.
import_document`` -> plan.png downloaded beside the other job files. Nothing here imports Revit.

The ``ui`` is ``choices``' ``ui`` plus:
  ``ask_text(title, default)`` -> text or None (cancelled);
  ``pick_folder(title, folder)`` -> a folder or None (cancelled);
  ``ask_yes_no(question)`` -> True / False;
  ``progress(title)`` -> a context manager whose value has ``update(fraction, text)`` and a
  ``cancelled`` attribute (pyRevit's ``forms.ProgressBar(cancellable=True)``).

The engine options are those of ``image2bim run``: ``door_height`` (metres, fixes the scale) and
``camera`` ("fx,fy,cx,cy" pixels). An engine that needs a token (``image2bim serve``'s default) gets,
in turn: the token kept in the pyRevit user config (``engine_token``); for an engine on this
computer, the one in the token file it wrote (``engine_token.local_engine_token``: the engine's
own path rule, ``IMAGE2BIM_TOKEN_FILE`` included); then the user's answers until one is accepted.
A token the user typed is kept in the config with the URL (``engine_url``); one read from the token
file is not copied there (the file stays its one copy, and a kept token the engine refused is
dropped).
"""
from __future__ import division, print_function, unicode_literals

import os
import tempfile

from . import choices, engine_token, importer, settings, validation, writer
from .client import DEFAULT_URL, EngineClient, EngineError, EngineUnauthorized, is_local_url

#: Keys of the pyRevit user config this flow keeps, besides ``choices.REMEMBERED_KEYS``.
ENGINE_KEYS = ("engine_url", "engine_token", "images_folder", "masks_folder", "door_height", "camera")


def load_engine_config(config):
    """This flow's remembered settings (``settings.read``: a fresh config is fine); missing: None."""
    return dict((key, settings.read(config, key)) for key in ENGINE_KEYS)


def _store(config, values):
    for key, value in values.items():
        settings.write(config, key, value)


def parse_door_height(text):
    """Metres from the user's text; None for blank; ValueError with a message otherwise."""
    text = (text or "").strip().replace(",", ".")
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ValueError("Door height: expected metres such as 2.1, got %r" % text)
    if not 0.5 <= value <= 5.0:
        raise ValueError("Door height: %g m is not a door height (0.5 to 5 m)" % value)
    return value


def parse_camera(text):
    """``"fx,fy,cx,cy"`` (pixels) normalised; None for blank; ValueError otherwise."""
    text = (text or "").strip()
    if not text:
        return None
    parts = [p.strip() for p in text.replace(";", ",").split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 4 or min(values) <= 0:
        raise ValueError("Camera: expected four positive numbers fx,fy,cx,cy in pixels, got %r" % text)
    return ",".join("%g" % v for v in values)


def progress_text(job):
    """The progress bar's text for a job state: stage and percentage."""
    if job["state"] == "queued":
        return "image2bim: waiting for the engine (queued)"
    stage = job.get("stage") or "starting"
    return "image2bim: %s (%d %%)" % (stage, int(round(100 * float(job.get("progress") or 0.0))))


def token_question(url, token_file=None):
    """The question asking for the engine's token; ``token_file``: the file already tried, if any."""
    if token_file:
        return ("Token of the image2bim engine at %s (the one in %s was refused or is missing; "
                "image2bim serve prints where it keeps its token)" % (url, token_file))
    return ("Token of the image2bim engine at %s (image2bim serve prints where it keeps its token, "
            "by default ~/.image2bim/token on the engine's computer)" % url)


def _authorised(ui, url, engine, make_client, client, environ=None):
    """A client whose token the engine accepts, or None (the user backed out). Tried in turn:
    ``client``'s token (the kept one), the engine's token file once when ``url`` is on this
    computer (``engine_token``), then the user's answers. ``engine["engine_token"]`` ends as the
    token to keep: the typed one, or None when the file's was accepted instead of a kept one."""
    file_tried = not is_local_url(url)
    while True:
        try:
            client.jobs()
            return client
        except EngineUnauthorized:
            if not file_tried:
                file_tried = True
                token = engine_token.local_engine_token(url, environ)
                if token and token != client.token:
                    engine["engine_token"] = None
                    client = make_client(url, token)
                    continue
            token_file = engine_token.token_file_path(environ) if is_local_url(url) else None
            token = ui.ask_text(token_question(url, token_file), "")
            if not token:
                return None
            engine["engine_token"] = token.strip()
            client = make_client(url, engine["engine_token"])


def import_from_images(doc, ui, config, save_config, make_client=EngineClient, download_dir=None,
                       poll_s=0.5, environ=None):
    """The whole button. Returns None when the user backs out or the engine refuses before a job
    runs; otherwise ``{"state", "job", ...}``: with ``state`` ``done`` also ``plan``, ``summary``,
    ``plan_png`` (local copy or None) and ``plan_url``; ``failed`` and ``cancelled`` carry the job.

    make_client(url, token) -> an ``EngineClient``; download_dir: where job files are saved
    (default: the temp folder's ``image2bim``); environ: the environment the engine's token file
    is found by (default ``os.environ``).
    """
    engine = load_engine_config(config)
    url = ui.ask_text("image2bim engine URL", engine["engine_url"] or DEFAULT_URL)
    if not url:
        return None
    url = url.strip()
    client = make_client(url, engine["engine_token"])
    try:
        health = client.check_engine()
        if health.get("token_required"):
            client = _authorised(ui, url, engine, make_client, client, environ)
            if client is None:
                return None
    except EngineError as exc:
        ui.alert("%s" % exc)
        return None
    engine["engine_url"] = url

    images = ui.pick_folder("Folder of photos (or frames) of the building", engine["images_folder"])
    if not images:
        return None
    masks = None
    if ui.ask_yes_no("Do you have label masks for these photos (one PNG per photo)? "
                     "No: the engine segments the photos itself."):
        masks = ui.pick_folder("Folder of label masks", engine["masks_folder"] or images)
        if not masks:
            return None
    options = {}
    for key, title, parse in (("door_height", "Door height in metres, for the scale (blank: unknown)",
                               parse_door_height),
                              ("camera", "Camera fx,fy,cx,cy in pixels (blank: estimate it)", parse_camera)):
        text = ui.ask_text(title, engine[key] or "")
        if text is None:
            return None
        try:
            value = parse(text)
        except ValueError as exc:
            ui.alert("%s" % exc)
            return None
        if value is not None:
            options[key] = value
        engine[key] = text.strip() or None

    remembered = choices.load_remembered(config)
    picked = choices.gather_choices(ui, writer.collect_project_choices(doc), remembered)
    if picked is None:
        return None
    engine.update(images_folder=images, masks_folder=masks)
    _store(config, engine)
    choices.store_remembered(config, choices.remembered_from(picked, images))
    import_options = importer.import_settings(config)
    save_config()

    try:
        job = client.submit_folders(images, masks, options)
        with ui.progress("image2bim: sending the job") as bar:
            def on_progress(state):
                bar.update(float(state.get("progress") or 0.0), progress_text(state))
                return bool(bar.cancelled)

            job = client.wait(job["id"], on_progress, poll_s=poll_s)
        if job["state"] == "failed":
            ui.alert("The engine could not build the model from %s:\n\n%s" % (images, job.get("error")))
            return {"state": "failed", "job": job}
        if job["state"] == "cancelled":
            return {"state": "cancelled", "job": job}
        bim = client.result(job["id"])
    except EngineError as exc:
        ui.alert("%s" % exc)
        return None

    issues = validation.validate_document(bim)
    if issues:
        importer.alert_report(ui, "The engine's bim.json for job %s is not valid (%d errors):\n%s"
                              % (job["id"], len(issues), validation.format_issues(issues)))
        return {"state": "invalid", "job": job, "issues": issues}
    the_plan, summary = importer.import_document(doc, bim, picked, ui=ui, import_options=import_options)
    folder = os.path.join(download_dir or os.path.join(tempfile.gettempdir(), "image2bim"), job["id"])
    plan_png = None
    try:
        plan_png = client.download(job["id"], "plan.png", os.path.join(folder, "plan.png"))
    except (EngineError, IOError, OSError):
        plan_png = None  # the model is in Revit; a missing preview is no reason to fail
    return {"state": "done", "job": job, "bim": bim, "plan": the_plan, "summary": summary,
            "plan_png": plan_png, "plan_url": client.file_url(job["id"], "plan.png")}


def format_result(result):
    """Lines for the pyRevit output window (the plan link is separate: ``plan_link``)."""
    job = result["job"]
    if result["state"] == "failed":
        return ["Job %s failed: %s" % (job["id"], job.get("error"))]
    if result["state"] == "cancelled":
        return ["Job %s was cancelled; nothing was imported." % job["id"]]
    if result["state"] == "invalid":
        return ["Job %s: the engine's bim.json is not valid; nothing was imported." % job["id"]]
    lines = ["Engine job %s: %s" % (job["id"], job.get("images"))]
    source = result["bim"].get("source", {})
    lines.append("Photos registered: %s of %s" % (source.get("registered_images"), source.get("image_count")))
    # The engine's warnings (a part of the model that may be placed wrongly, photos left out) are
    # the modeller's to see before trusting the walls.
    lines += list((job.get("summary") or {}).get("warnings") or [])
    lines += importer.format_summary(result["plan"], result["summary"])
    return lines


def plan_link(result):
    """``(href, label)`` of the job's plan view: the local copy when there is one, else the engine URL."""
    path = result.get("plan_png")
    if path:
        return "file:///" + os.path.abspath(path).replace("\\", "/").lstrip("/"), "Plan view (plan.png)"
    return result["plan_url"], "Plan view (plan.png, on the engine)"
