"""``cpus.cores``: the cores a process may use, which sizes every worker pool."""

import os

from image2bim import cpus


def test_cores_follow_the_affinity_mask_and_fall_back_to_every_core(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 3}, raising=False)
    assert cpus.cores() == 2  # a container or taskset gave this process 2 of the machine's cores
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: None)
    assert cpus.cores() == 1  # nothing known: one
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert cpus.cores() == 8
