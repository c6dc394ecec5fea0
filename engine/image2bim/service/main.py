"""The service: ``create_app(settings)`` wires the routes, the job store and the worker pool.

Run it with ``image2bim serve`` (``pip install 'image2bim[serve]'``); the routes are documented in
``routes.py`` and served as OpenAPI at ``/openapi.json`` and ``/docs``. Jobs live under
``settings.workspace/jobs`` (``jobs.py``) and run in worker processes (``worker.py``).
"""

from __future__ import annotations

from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.responses import JSONResponse
from starlette.middleware.trustedhost import TrustedHostMiddleware

from .. import __version__
from .jobs import JobStore
from .routes import BodyTooLarge, public, router
from .settings import LOOPBACK_HOSTS, Settings
from .worker import WorkerPool


class BodyLimit:
    """Refuses request bodies over ``max_bytes``: at once from Content-Length, else while reading."""

    def __init__(self, app, max_bytes: int):
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            response = JSONResponse({"detail": f"upload larger than {self.max_bytes / 2**20:g} MiB "
                                               "(image2bim serve --max-upload-mb)"}, status_code=413)
            return await response(scope, receive, send)
        seen = 0

        async def limited():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    raise BodyTooLarge()
            return message

        await self.app(scope, limited, send)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings.from_env()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        store = JobStore(settings.workspace).create_dirs()
        requeue = store.recover()
        pool = WorkerPool(store, settings.workers).start()
        for job_id in requeue:
            pool.submit(job_id)
        app.state.store, app.state.pool = store, pool
        try:
            yield
        finally:
            pool.stop()
            app.state.pool = None

    app = FastAPI(title="image2bim", version=__version__, lifespan=lifespan,
                  description="Photos or video of a building to bim.json (walls, doors, windows; metres, z up).")
    app.state.settings = settings
    app.include_router(public)
    app.include_router(router)
    if settings.loopback:
        # A web page must not reach the engine through DNS rebinding: only loopback Host headers.
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=list(LOOPBACK_HOSTS) + ["[::1]"])
    app.add_middleware(BodyLimit, max_bytes=settings.max_upload_bytes)
    return app


def serve(settings: Settings) -> None:
    """Run the service in this process until Ctrl-C (uvicorn; one web process, jobs in workers)."""
    import uvicorn

    # No access log: the add-in polls twice a second, which would bury the job messages.
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info", access_log=False,
                timeout_graceful_shutdown=10)
