"""The HTTP routes. Every answer is JSON except the files; errors are ``{"detail": "text"}``.

=======  ==========================  ==========================================================
POST     /jobs                       start a job: JSON ``JobRequest`` (folders on this machine) or
                                     multipart with ``archive`` (a zip of images/ [masks/]) and
                                     ``options`` (JSON text of ``JobOptions``); 202 + the JobState
GET      /jobs                       every job, oldest first
GET      /jobs/{id}                  state, stage, progress 0..1, messages, error
GET      /jobs/{id}/result           the bim.json (409 until the job is done)
GET      /jobs/{id}/files/{name}     report.json, plan.png or cloud.ply (nothing else)
DELETE   /jobs/{id}                  cancel a queued or running job; 202 + the JobState
DELETE   /jobs/{id}?purge=true       cancel it and remove its folder (at once, or when its worker
                                     stops); 202 + the last JobState, then GET is 404
GET      /health                     name, version, schema_version, token_required (no token needed)
=======  ==========================  ==========================================================

Status codes: 400 bad input (a folder that does not exist or lies outside the allowed roots, a bad
zip entry or option), 401 missing or wrong token, 403 a web page's request (an ``Origin`` that is
not the engine's), 404 no such job or file, 409 result not ready, 413 upload too large, 415 neither
JSON nor multipart, 422 a body that does not match the model (NaN, Infinity, not UTF-8, ...),
507 the workspace quota is full of unfinished jobs.
"""

from __future__ import annotations

import hmac

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse
from pydantic import ValidationError

from .. import SCHEMA_VERSION, __version__
from ..errors import InputError
from .inputs import check_input_path, check_option_files, extract_upload
from .models import SERVED_FILES, Health, JobList, JobOptions, JobRequest, JobState, run_options

TOKEN_HEADER = "X-Image2BIM-Token"


class BodyTooLarge(Exception):
    """Raised by ``BodyLimit`` while a request body is read past the limit."""


def require_token(request: Request) -> None:
    expected = request.app.state.settings.token
    if not expected:
        return
    given = request.headers.get(TOKEN_HEADER.lower())
    auth = request.headers.get("authorization", "")
    if not given and auth.lower().startswith("bearer "):
        given = auth[7:].strip()
    if not given or not hmac.compare_digest(given.encode("utf-8"), expected.encode("utf-8")):
        raise HTTPException(401, f"missing or wrong token: send the service's token in the {TOKEN_HEADER} "
                                 "header (image2bim serve --token / IMAGE2BIM_TOKEN)",
                            headers={"WWW-Authenticate": "Bearer"})


public = APIRouter()
router = APIRouter(dependencies=[Depends(require_token)])


def _store(request: Request):
    return request.app.state.store


def _watched(request: Request) -> set[int]:
    pool = request.app.state.pool
    return pool.pids() if pool is not None else set()


def _read(request: Request, job_id: str) -> JobState:
    try:
        return _store(request).current(job_id, _watched(request))
    except KeyError:
        raise HTTPException(404, f"no job {job_id!r}") from None


@public.get("/health", response_model=Health)
def health(request: Request) -> Health:
    settings = request.app.state.settings
    return Health(version=__version__, schema_version=SCHEMA_VERSION, token_required=bool(settings.token),
                  workers=settings.workers)


_OPTIONS_SCHEMA = JobOptions.model_json_schema()
_POST_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": JobRequest.model_json_schema()},
    "multipart/form-data": {"schema": {"type": "object", "required": ["archive"], "properties": {
        "archive": {"type": "string", "format": "binary",
                    "description": "zip holding images/ and optionally masks/"},
        "options": {"type": "string", "description": "JSON text of: " + _OPTIONS_SCHEMA.get("title", "")},
    }}}}}}


@router.post("/jobs", status_code=202, response_model=JobState, openapi_extra=_POST_BODY)
async def post_job(request: Request) -> JobState:
    """Start a job from folders on the engine's machine or from an uploaded zip; answers at once."""
    settings, store = request.app.state.settings, _store(request)
    content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    try:
        roots = settings.allow_roots
        if content_type == "application/json":
            body = await request.body()
            job = _parse(JobRequest, body)
            options = job.options()
            await run_in_threadpool(run_options, options)
            images = check_input_path(job.images, "images", folder_only=False, roots=roots)
            masks = check_input_path(job.masks, "masks", folder_only=True, roots=roots)
            await run_in_threadpool(check_option_files, _dump(options), roots)
            state = await run_in_threadpool(store.create, images, masks, _dump(options))
        elif content_type == "multipart/form-data":
            form = await request.form(max_files=1, max_fields=4)
            archive = form.get("archive")
            if archive is None or not hasattr(archive, "file"):
                raise InputError("upload: the multipart body has no file field 'archive' (a zip)")
            options = _parse(JobOptions, form.get("options") or "{}")
            await run_in_threadpool(run_options, options)
            await run_in_threadpool(check_option_files, _dump(options), roots)

            def unpack(input_dir):
                archive.file.seek(0)
                return extract_upload(archive.file, input_dir, settings.max_unzipped_bytes)

            state = await run_in_threadpool(store.create, None, None, _dump(options), unpack)
        else:
            raise HTTPException(415, "send JSON (application/json) or a zip upload (multipart/form-data)")
    except BodyTooLarge:
        raise HTTPException(413, f"upload larger than {settings.max_upload_mb:g} MiB "
                                 "(image2bim serve --max-upload-mb)") from None
    except InputError as exc:
        raise HTTPException(400, str(exc)) from None
    if settings.max_workspace_bytes is not None:
        await run_in_threadpool(store.enforce_quota, settings.max_workspace_bytes, {state.id})
        if state.upload and await run_in_threadpool(store.usage_bytes) > settings.max_workspace_bytes:
            await run_in_threadpool(store.purge, state.id)
            raise HTTPException(507, f"the workspace is over its quota of {settings.max_workspace_gb:g} GiB "
                                     "with jobs that are not finished; wait for them or purge some "
                                     "(DELETE /jobs/ID?purge=true)")
    request.app.state.pool.submit(state.id)
    return state


def _parse(model, text):
    try:
        return model.model_validate_json(text)
    except ValidationError as exc:
        # Without the input: it may be NaN (not JSON) or bytes that are not UTF-8 (not text).
        raise RequestValidationError(exc.errors(include_url=False, include_context=False,
                                                include_input=False)) from None


def _dump(options: JobOptions) -> dict:
    return options.model_dump(exclude_none=True)


@router.get("/jobs", response_model=JobList)
def list_jobs(request: Request) -> JobList:
    return JobList(jobs=_store(request).list_current(_watched(request)))


@router.get("/jobs/{job_id}", response_model=JobState)
def get_job(request: Request, job_id: str) -> JobState:
    return _read(request, job_id)


@router.delete("/jobs/{job_id}", status_code=202, response_model=JobState)
def cancel_job(request: Request, job_id: str, purge: bool = False) -> JobState:
    """Cancel a queued job at once, a running one at its next unit of work; a finished job is unchanged.
    With ``purge=true`` its folder is removed too (results, upload and all)."""
    _read(request, job_id)
    store = _store(request)
    try:
        return store.purge(job_id) if purge else store.cancel(job_id)
    except KeyError:
        raise HTTPException(404, f"no job {job_id!r}") from None


@router.get("/jobs/{job_id}/result", response_class=FileResponse,
            responses={200: {"content": {"application/json": {}}, "description": "the bim.json"}})
def get_result(request: Request, job_id: str):
    state = _read(request, job_id)
    if state.state != "done":
        detail = f"job {job_id} is {state.state}; the result is ready when its state is done"
        if state.error:
            detail += f" (error: {state.error})"
        raise HTTPException(409, detail)
    return FileResponse(_store(request).file_path(job_id, "bim.json"), media_type="application/json",
                        filename="bim.json")


@router.get("/jobs/{job_id}/files/{name}", response_class=FileResponse)
def get_file(request: Request, job_id: str, name: str):
    _read(request, job_id)
    if name not in SERVED_FILES:
        raise HTTPException(404, f"{name!r} is not served; files: {', '.join(SERVED_FILES)}")
    path = _store(request).file_path(job_id, name)
    if not path.is_file():
        raise HTTPException(404, f"job {job_id} has no {name} (yet)")
    return FileResponse(path, media_type=SERVED_FILES[name], filename=name)
