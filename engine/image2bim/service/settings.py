"""The service's settings: one frozen object, from the command line and the environment.

Every field has an ``IMAGE2BIM_*`` environment variable (``IMAGE2BIM_HOST``, ``IMAGE2BIM_PORT``,
``IMAGE2BIM_WORKSPACE``, ``IMAGE2BIM_TOKEN``, ``IMAGE2BIM_MAX_UPLOAD_MB``, ``IMAGE2BIM_WORKERS``);
a command-line flag wins over the variable, the variable over the default.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields, replace
from pathlib import Path

from ..errors import InputError

#: Hosts that only this machine can reach; anything else makes the service reachable from the network.
LOOPBACK_HOSTS = ("127.0.0.1", "::1", "localhost")


def default_workspace() -> Path:
    return Path.home() / ".image2bim" / "service"


@dataclass(frozen=True)
class Settings:
    host: str = "127.0.0.1"
    """Interface to bind. The default answers only this machine; 0.0.0.0 exposes every job to the network."""
    port: int = 8765
    """TCP port."""
    workspace: Path = None  # type: ignore[assignment]
    """Folder holding one sub-folder per job (``jobs/ID/``); default ``~/.image2bim/service``."""
    token: str | None = None
    """When set, every request except ``/health`` and the API docs must carry it in the
    ``X-Image2BIM-Token`` header (or ``Authorization: Bearer TOKEN``)."""
    max_upload_mb: float = 512.0
    """Largest request body (an uploaded zip), MiB; a bigger one is refused with 413."""
    max_unzipped_mb: float = 4096.0
    """Largest total size of an uploaded zip's contents once extracted, MiB (guards against zip bombs)."""
    workers: int = 1
    """Jobs run at once, each in its own worker process (the pipeline uses the CPU fully: keep it low)."""

    def __post_init__(self):
        object.__setattr__(self, "workspace",
                           Path(self.workspace).expanduser().resolve() if self.workspace else default_workspace())
        if not 0 < int(self.port) < 65536:
            raise InputError(f"--port: expected 1..65535, got {self.port}")
        if int(self.workers) < 1:
            raise InputError(f"--workers: expected at least 1, got {self.workers}")
        if not self.max_upload_mb > 0 or not self.max_unzipped_mb > 0:
            raise InputError("upload limits must be positive (--max-upload-mb)")
        if self.token is not None and not self.token.strip():
            object.__setattr__(self, "token", None)

    @property
    def max_upload_bytes(self) -> int:
        return int(self.max_upload_mb * 1024 * 1024)

    @property
    def max_unzipped_bytes(self) -> int:
        return int(self.max_unzipped_mb * 1024 * 1024)

    @property
    def loopback(self) -> bool:
        return self.host in LOOPBACK_HOSTS

    @classmethod
    def from_env(cls, environ=None, **overrides) -> "Settings":
        """Settings from ``IMAGE2BIM_*`` variables, then ``overrides`` (None values are ignored)."""
        environ = os.environ if environ is None else environ
        values = {}
        for f in fields(cls):
            raw = environ.get("IMAGE2BIM_" + f.name.upper())
            if raw is None or raw == "":
                continue
            kind = {"port": int, "workers": int, "max_upload_mb": float, "max_unzipped_mb": float}.get(f.name, str)
            try:
                values[f.name] = kind(raw)
            except ValueError:
                raise InputError(f"IMAGE2BIM_{f.name.upper()}: expected a number, got {raw!r}") from None
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    def with_changes(self, **changes) -> "Settings":
        return replace(self, **changes)
