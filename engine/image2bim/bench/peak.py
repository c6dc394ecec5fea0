"""``python -m image2bim.bench.peak USAGE.json CMD [ARG ...]``: run CMD and write its own resource use.

On Linux a child's ``ru_maxrss`` is at least its parent's peak resident set: ``exec`` keeps the
high-water mark of the memory it replaces, which for a child of ``fork`` or ``vfork`` is the
parent's. A bench that has just synthesised a 20 M point scan (3 GB) would see every run it starts
peak at 3 GB. So the bench starts this small process, which forks CMD from its own few megabytes and
writes what ``wait4`` reports for it (``maxrss_kib``, ``user_s``, ``system_s``) to USAGE.json; its
exit status is CMD's.
"""

from __future__ import annotations

import json
import os
import sys


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print("usage: python -m image2bim.bench.peak USAGE.json CMD [ARG ...]", file=sys.stderr)
        return 2
    usage_path, cmd = argv[0], argv[1:]
    pid = os.fork()
    if pid == 0:  # the child: CMD in place of this small interpreter
        try:
            os.execvp(cmd[0], cmd)
        finally:
            os._exit(127)
    _, status, usage = os.wait4(pid, 0)
    tmp = usage_path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump({"maxrss_kib": usage.ru_maxrss, "user_s": usage.ru_utime, "system_s": usage.ru_stime}, f)
    os.replace(tmp, usage_path)
    return os.waitstatus_to_exitcode(status)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
