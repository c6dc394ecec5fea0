"""How stages report progress and learn that the user cancelled.

A stage receives a ``Progress`` and calls ``progress.update(done, total, message)`` inside its
loops; ``update`` raises ``Cancelled`` when the job was cancelled, so a stage stops between two
units of work (its outputs are written atomically, so nothing half-written stays). The CLI shows a
tqdm bar (``TerminalProgress``); the service records the fraction in the job's state file.
"""

from __future__ import annotations

import sys
import threading

from .errors import Cancelled


class Progress:
    """Silent progress that only honours cancellation. Subclass and override ``_show``."""

    def __init__(self, cancel_event: threading.Event | None = None):
        self.cancel_event = cancel_event
        self.stage_name = ""

    def start_stage(self, name: str) -> None:
        self.check_cancelled()
        self.stage_name = name
        self._show(name, 0.0, None, start=True)

    def update(self, done: float, total: float | None = None, message: str | None = None) -> None:
        """``done`` of ``total`` units (or a fraction 0..1 when ``total`` is None)."""
        self.check_cancelled()
        fraction = float(done) / float(total) if total else float(done)
        self._show(self.stage_name, min(max(fraction, 0.0), 1.0), message)

    def end_stage(self, message: str | None = None) -> None:
        self._show(self.stage_name, 1.0, message, end=True)

    def check_cancelled(self) -> None:
        if self.cancel_event is not None and self.cancel_event.is_set():
            raise Cancelled(f"cancelled during {self.stage_name or 'start-up'}")

    def _show(self, stage: str, fraction: float, message: str | None, start=False, end=False) -> None:
        pass


class TerminalProgress(Progress):
    """A tqdm bar per stage on stderr; silent when stderr is not a terminal unless ``force``."""

    def __init__(self, cancel_event=None, force: bool = False):
        super().__init__(cancel_event)
        self.enabled = force or sys.stderr.isatty()
        self._bar = None

    def _show(self, stage, fraction, message, start=False, end=False):
        if not self.enabled:
            return
        from tqdm import tqdm

        if start:
            self._close()
            self._bar = tqdm(total=1000, desc=f"{stage:<9}", leave=False, file=sys.stderr,
                             bar_format="{desc} {bar} {percentage:3.0f}% {postfix}")
        if self._bar is not None:
            self._bar.n = int(fraction * 1000)
            if message:
                self._bar.set_postfix_str(message, refresh=False)
            self._bar.refresh()
        if end:
            self._close()

    def _close(self):
        if self._bar is not None:
            self._bar.close()
            self._bar = None
