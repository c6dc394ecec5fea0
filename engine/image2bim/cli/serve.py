"""``image2bim serve``: the engine as a local HTTP service for the Revit add-in (``image2bim.service``)."""

from __future__ import annotations

import sys

from ..errors import InputError


def register(sub) -> None:
    p = sub.add_parser("serve", help="run the engine as a local HTTP service (for the Revit add-in)",
                       description="Serve the pipeline over HTTP: POST /jobs, GET /jobs/ID, GET "
                                   "/jobs/ID/result, DELETE /jobs/ID, GET /health; API docs at /docs. "
                                   "Binds 127.0.0.1 unless told otherwise. Needs pip install 'image2bim[serve]'.")
    p.add_argument("--host", help="interface to bind (default 127.0.0.1; $IMAGE2BIM_HOST)")
    p.add_argument("--port", type=int, help="TCP port (default 8765; $IMAGE2BIM_PORT)")
    p.add_argument("--workspace", metavar="DIR",
                   help="folder for the jobs (default ~/.image2bim/service; $IMAGE2BIM_WORKSPACE)")
    p.add_argument("--token", help="require this token in the X-Image2BIM-Token header ($IMAGE2BIM_TOKEN)")
    p.add_argument("--workers", type=int, help="jobs run at once, one process each (default 1)")
    p.add_argument("--max-upload-mb", type=float, metavar="MB", help="largest uploaded zip, MiB (default 512)")
    p.set_defaults(func=main)


def main(args) -> int:
    try:
        from ..service.main import serve
        from ..service.settings import Settings
    except ImportError as exc:
        raise InputError(f"serve needs the service extra: pip install 'image2bim[serve]' ({exc})") from None

    settings = Settings.from_env(host=args.host, port=args.port, workspace=args.workspace, token=args.token,
                                 workers=args.workers, max_upload_mb=args.max_upload_mb)
    if not settings.loopback:
        print(f"image2bim: warning: binding {settings.host} makes the service reachable from other machines"
              + ("" if settings.token else "; set --token"), file=sys.stderr)
    print(f"image2bim: serving on http://{settings.host}:{settings.port} (jobs in {settings.workspace}, "
          f"{settings.workers} worker{'s' if settings.workers != 1 else ''})", file=sys.stderr)
    serve(settings)
    return 0
