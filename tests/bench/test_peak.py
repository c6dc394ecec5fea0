"""``bench.peak``: a child's peak memory is its own, not the bench's that started it."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="ru_maxrss semantics are Linux's")


def test_a_child_started_through_peak_does_not_inherit_the_parents_peak(tmp_path):
    held = np.ones(400 * 2**20 // 8)  # the bench after synthesising a scan: 400 MiB resident
    held[::512] = 2.0
    small = [sys.executable, "-c", "pass"]
    direct = subprocess.Popen(small)
    _, _, usage = os.wait4(direct.pid, 0)
    assert usage.ru_maxrss / 1024 > 400  # what the bench used to report for a child that holds nothing
    usage_path = tmp_path / "usage.json"
    code = subprocess.call([sys.executable, "-m", "image2bim.bench.peak", str(usage_path), *small])
    got = json.loads(usage_path.read_text())
    assert code == 0 and got["maxrss_kib"] / 1024 < 200 and got["user_s"] >= 0
    del held


def test_peak_exits_with_the_commands_status(tmp_path):
    code = subprocess.call([sys.executable, "-m", "image2bim.bench.peak", str(tmp_path / "u.json"),
                            sys.executable, "-c", "import sys; sys.exit(3)"])
    assert code == 3 and (tmp_path / "u.json").exists()
