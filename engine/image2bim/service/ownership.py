"""Who owns a job, and workers that die with the service.

A job's ``state.json`` is written by one process at a time: the one holding the job's
``owner.lock``, a file naming that process (pid, its start time, host). It is taken atomically (a
hard link of a finished file, so nobody reads it half-written) and released by its owner. A lock
whose process is gone (the pid is free, or now belongs to a process started at another time) is
stale and may be taken over; a live one makes a second claimant back off (``JobLock.claim`` gives
None). The worker holds it while it runs the job; the web process takes it for the short changes it
makes (cancelling a queued job, marking an interrupted one failed, purging a folder).

Workers die with their parent: on Linux the kernel sends them SIGKILL when the thread that started
them exits (``PR_SET_PDEATHSIG``), even when the parent was SIGKILLed; elsewhere a thread waits on
the parent's process handle (multiprocessing's sentinel) and exits the worker. Before that a worker
left behind by a killed service went on taking jobs from the dead service's queue.
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import socket
import sys
import threading
from pathlib import Path

LOCK_NAME = "owner.lock"


def _proc_stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/PID/stat`` after the command name (Linux), or None when unknown."""
    try:
        with open(f"/proc/{int(pid)}/stat", "rb") as f:
            stat = f.read().decode("ascii", "replace")
    except OSError:
        return None
    # The command name (field 2) may hold spaces and parentheses: count fields after the last ')'.
    return stat.rsplit(")", 1)[-1].split()


def process_start_time(pid: int) -> str | None:
    """The kernel's start time of ``pid`` (Linux: clock ticks since boot), or None when unknown."""
    fields = _proc_stat(pid)
    return fields[19] if fields is not None and len(fields) > 19 else None


def process_alive(pid: int, start_time: str | None) -> bool:
    """Whether the process ``pid`` that started at ``start_time`` still runs (a reused pid does not count,
    nor a zombie: a killed worker whose parent has not reaped it yet holds no job)."""
    if not isinstance(pid, int) or pid <= 0:
        return False
    if sys.platform.startswith("linux"):
        fields = _proc_stat(pid)
        if fields is None or len(fields) <= 19 or fields[0] in ("Z", "X"):
            return False
        return start_time is None or fields[19] == start_time
    if os.name == "nt":  # pragma: no cover - Windows only
        import ctypes

        handle = ctypes.windll.kernel32.OpenProcess(0x1000, False, pid)  # PROCESS_QUERY_LIMITED_INFORMATION
        if not handle:
            return ctypes.windll.kernel32.GetLastError() == 5  # ERROR_ACCESS_DENIED: it exists
        try:
            code = ctypes.c_ulong()
            ctypes.windll.kernel32.GetExitCodeProcess(handle, ctypes.byref(code))
            return code.value == 259  # STILL_ACTIVE
        finally:
            ctypes.windll.kernel32.CloseHandle(handle)
    try:  # pragma: no cover - other POSIX systems
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def this_process() -> dict:
    pid = os.getpid()
    return {"pid": pid, "start_time": process_start_time(pid), "host": socket.gethostname()}


def read_owner(folder, name: str = LOCK_NAME) -> dict | None:
    """The owner recorded in ``folder/NAME``, or None when there is none (or it is unreadable)."""
    try:
        owner = json.loads((Path(folder) / name).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return owner if isinstance(owner, dict) else None


def owner_alive(owner: dict | None) -> bool:
    if not owner:
        return False
    if owner.get("host") != socket.gethostname():
        return True  # another machine's process (a shared drive): never take its job over
    return process_alive(owner.get("pid"), owner.get("start_time"))


class JobLock:
    """This process's hold on one job folder (``claim`` takes it, ``release`` gives it back)."""

    def __init__(self, folder: Path, owner: dict, name: str = LOCK_NAME):
        self.folder, self.owner, self.name = Path(folder), owner, name

    @property
    def path(self) -> Path:
        return self.folder / self.name

    @classmethod
    def claim(cls, folder, name: str = LOCK_NAME) -> "JobLock | None":
        """Take ``folder``'s lock: the lock, or None while a live process holds it."""
        folder = Path(folder)
        owner = dict(this_process(), nonce=secrets.token_hex(4))
        tmp = folder / f".{name}.{owner['pid']}.{owner['nonce']}.tmp"
        lock = cls(folder, owner, name)
        try:
            tmp.write_text(json.dumps(owner), encoding="utf-8")
        except FileNotFoundError:
            return None  # the folder is gone (purged)
        try:
            for _ in range(2):
                try:
                    os.link(tmp, lock.path)
                    return lock
                except FileNotFoundError:
                    return None  # the folder went meanwhile (its job was purged)
                except FileExistsError:
                    held = read_owner(folder, name)
                    if owner_alive(held):
                        return None
                    lock._set_aside(held)
            return None
        finally:
            tmp.unlink(missing_ok=True)

    def _set_aside(self, stale: dict | None) -> None:
        """Move a stale lock out of the way, putting it back if it turned out to be a fresh one
        (another claimant took over between our read and the rename)."""
        aside = self.folder / f".{self.name}.stale.{self.owner['nonce']}"
        try:
            os.replace(self.path, aside)
        except FileNotFoundError:
            return
        try:
            moved = json.loads(aside.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            moved = None
        if moved != stale:
            try:
                os.link(aside, self.path)
            except FileExistsError:
                pass
        aside.unlink(missing_ok=True)

    def held(self) -> bool:
        return read_owner(self.folder, self.name) == self.owner

    def release(self) -> None:
        if self.held():
            self.path.unlink(missing_ok=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()
        return False


def die_with_parent(parent_pid: int) -> None:
    """Make this (worker) process end when its parent does, however the parent ended."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            pass
        if os.getppid() != parent_pid:  # the parent died before prctl took effect
            os._exit(1)
    import multiprocessing

    parent = multiprocessing.parent_process()
    if parent is not None:
        def watch():
            parent.join()  # returns when the parent's sentinel closes: it has exited
            os._exit(1)

        threading.Thread(target=watch, name="image2bim-parent-watch", daemon=True).start()


def parent_alive(parent_pid: int) -> bool:
    import multiprocessing

    parent = multiprocessing.parent_process()
    if parent is not None:
        return parent.is_alive()
    return os.getppid() == parent_pid
