"""One process owns a job at a time (a lock file naming its pid and start time), and workers die
with their parent however it ends."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from image2bim.service.ownership import JobLock, owner_alive, process_alive, process_start_time, read_owner

CLAIM = ("import sys, time; from image2bim.service.ownership import JobLock; "
         "lock = JobLock.claim(sys.argv[1]); print('claimed' if lock else 'refused', flush=True); "
         "time.sleep(float(sys.argv[2]))")


def _claim_in_child(folder, hold_s):
    child = subprocess.Popen([sys.executable, "-c", CLAIM, str(folder), str(hold_s)], stdout=subprocess.PIPE,
                             text=True)
    return child, child.stdout.readline().strip()


def test_a_second_owner_is_refused_while_the_first_lives(tmp_path):
    lock = JobLock.claim(tmp_path)
    assert lock is not None and lock.held()
    owner = read_owner(tmp_path)
    assert owner["pid"] == os.getpid() and owner["start_time"] == process_start_time(os.getpid())
    child, said = _claim_in_child(tmp_path, 0)
    child.wait()
    assert said == "refused"
    lock.release()
    assert read_owner(tmp_path) is None
    child, said = _claim_in_child(tmp_path, 0)
    child.wait()
    assert said == "claimed"
    # The child exited holding it: its lock is stale and this process takes it over.
    assert not owner_alive(read_owner(tmp_path))
    assert JobLock.claim(tmp_path) is not None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["owner.lock"]


def test_a_reused_pid_does_not_keep_a_lock_alive(tmp_path):
    start = process_start_time(os.getpid())
    assert process_alive(os.getpid(), start) and not process_alive(os.getpid(), str(int(start) - 1))
    assert not process_alive(0, None) and not process_alive(-4, None)


def test_a_zombie_holds_no_lock():
    """A killed worker is a zombie until its parent reaps it: its pid still has a /proc entry."""
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.3)"])
    start = process_start_time(child.pid)
    assert process_alive(child.pid, start)
    deadline = time.monotonic() + 30
    with open(f"/proc/{child.pid}/stat", "rb") as f:
        while b") Z " not in f.read() and time.monotonic() < deadline:
            time.sleep(0.05)
            f.seek(0)
    assert not process_alive(child.pid, start)
    child.wait()


def test_a_worker_dies_with_its_parent_even_when_the_parent_is_killed(tmp_path):
    """The parent starts a child that calls die_with_parent and then sleeps; SIGKILL the parent."""
    script = tmp_path / "parent.py"
    script.write_text(
        "import multiprocessing, os, sys, time\n"
        "from image2bim.service.ownership import die_with_parent\n"
        "def child(parent):\n"
        "    die_with_parent(parent)\n"
        "    time.sleep(120)\n"
        "if __name__ == '__main__':\n"
        "    p = multiprocessing.get_context('spawn').Process(target=child, args=(os.getpid(),))\n"
        "    p.start()\n"
        "    print(p.pid, flush=True)\n"
        "    time.sleep(120)\n")
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    child_pid = int(parent.stdout.readline())
    time.sleep(1.0)  # the child is past die_with_parent
    assert process_alive(child_pid, None)
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 5
    while process_alive(child_pid, None) and _zombie_free(child_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not process_alive(child_pid, None) or not _zombie_free(child_pid)


def _zombie_free(pid):
    """False when ``pid`` is a zombie (dead, waiting for init to reap it)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
