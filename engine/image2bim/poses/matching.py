"""Matching and verifying the pairs with pycolmap, in one process or in several.

``match_pairs`` is the one pycolmap call (``MATCH_THREADS`` worker, a fixed RANSAC seed per pair).
One pycolmap worker already spreads its faiss search over about 1.5 cores, but a second worker makes
the matches change from run to run (``MATCH_THREADS``). Processes do not: ``match_in_processes`` gives
each of ``PosesOptions.match_processes`` processes (``python -m image2bim.poses.matching``) every n-th
pair and its own copy of the database, then writes their matches and two-view geometries back in the
pairs' order, which is the order one process writes them in. The database is then the same, row for
row, for any number of processes (checked on 55, 411 and 2,173 pairs), and so is the model.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

from ..errors import Cancelled, StageError

STAGE = "poses"
MATCH_THREADS = 1
"""pycolmap matching workers per process. With two, the raw matches of some pairs differed between
runs of the same input (40 frames of the synthetic room, 780 pairs: 2 of 2 runs differed; a 150-frame
facade: one pair had 1005 or 1003 matches), and so did the model: COLMAP's CPU matcher searches an
approximate faiss index, which is not repeatable when two workers search at once. With one worker four
runs, two of them beside two busy processes, gave the same bytes, and matching took 21.8 s against
19.9-24.7 s with two (faiss itself spreads a search over the cores). ``cpu_brute_force_matcher`` is
exact but took 200 s."""
MIN_PAIRS_PER_PROCESS = 16
"""A process is worth starting (a Python with pycolmap, a copy of the database) for this many pairs."""


def match_pairs(database, pairs_file, block: int, seed: int, device: str, token=None) -> None:
    """Match and verify the pairs listed in ``pairs_file`` (names, one pair a line) into ``database``."""
    import pycolmap

    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = MATCH_THREADS
    matching.use_gpu = device == "cuda"
    verification = pycolmap.TwoViewGeometryOptions()
    verification.ransac.random_seed = seed  # per pair
    pairing = pycolmap.ImportedPairingOptions()
    pairing.match_list_path = str(pairs_file)
    pairing.block_size = block
    pycolmap.match_image_pairs(str(database), matching_options=matching, pairing_options=pairing,
                               verification_options=verification,
                               device=pycolmap.Device.cuda if device == "cuda" else pycolmap.Device.cpu,
                               cancellation_token=token)


def match_processes(pairs: int, wanted: int, cores: int, device: str) -> int:
    """How many processes match ``pairs`` pairs: ``wanted`` (0: one per core), one on a GPU (one device),
    and no more than there are ``MIN_PAIRS_PER_PROCESS`` pairs for."""
    if device == "cuda":
        return 1
    n = wanted if wanted > 0 else cores
    return max(1, min(n, pairs // MIN_PAIRS_PER_PROCESS))


def write_pairs(path: Path, pairs: list[tuple[str, str]]) -> Path:
    path.write_text("".join(f"{a} {b}\n" for a, b in pairs), encoding="utf-8")
    return path


def match_in_processes(database: Path, pairs: list[tuple[str, str]], processes: int, block: int, seed: int,
                       device: str, token, verbose: bool = False) -> None:
    """``match_pairs`` over ``pairs`` in ``processes`` processes (see the module docstring). A cancelled
    ``token`` stops them (``Cancelled``); a process that fails is named with the end of its log
    (StageError). Their files (``database.tmp.db.part*``, beside ``database``) are removed either way."""
    parts = []
    for i in range(processes):
        db = database.with_name(f"{database.name}.part{i}")
        shutil.copyfile(database, db)
        parts.append((db, write_pairs(database.with_name(f"{database.name}.part{i}.pairs"), pairs[i::processes]),
                      database.with_name(f"{database.name}.part{i}.log")))
    # The processes import this package from where this process did, installed or not.
    package_root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, IMAGE2BIM_MATCH_VERBOSE="1" if verbose else "0",
               PYTHONPATH=os.pathsep.join([package_root] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    procs = []
    try:
        for db, pairs_file, log in parts:
            with open(log, "wb") as out:
                procs.append(subprocess.Popen(
                    [sys.executable, "-m", "image2bim.poses.matching", str(db), str(pairs_file), str(block),
                     str(seed), device, str(os.getpid())], stdout=out, stderr=subprocess.STDOUT, env=env))
        while any(p.poll() is None for p in procs):
            if token is not None and token.is_cancelled:
                raise Cancelled("cancelled during poses")
            time.sleep(0.1)
        for (db, _, log), p in zip(parts, procs):
            if p.returncode != 0:
                tail = log.read_text(encoding="utf-8", errors="replace").strip().splitlines()[-3:]
                raise StageError(STAGE, f"matching process {db.name} failed (exit code {p.returncode}): "
                                 + " | ".join(tail))
        merge_parts(database, pairs, [db for db, _, _ in parts])
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        for files in parts:
            for f in files:
                f.unlink(missing_ok=True)


def merge_parts(database: Path, pairs: list[tuple[str, str]], part_dbs: list[Path]) -> None:
    """Each pair's matches and two-view geometry, from the part that matched it (pair k: part k mod n),
    into ``database`` in the pairs' order."""
    import pycolmap

    main = pycolmap.Database.open(str(database))
    opened = []
    try:
        ids = {image.name: image.image_id for image in main.read_all_images()}
        opened = [pycolmap.Database.open(str(db)) for db in part_dbs]
        for k, (a, b) in enumerate(pairs):
            part, i1, i2 = opened[k % len(opened)], ids[a], ids[b]
            if part.exists_matches(i1, i2):
                main.write_matches(i1, i2, part.read_matches(i1, i2))
            if part.exists_two_view_geometry(i1, i2):
                main.write_two_view_geometry(i1, i2, part.read_two_view_geometry(i1, i2))
    finally:
        for db in opened:
            db.close()
        main.close()


def _exit_with_parent(parent_pid: int) -> None:
    """A matching process left by a killed run must not go on for minutes: it exits when its parent does."""
    def watch():
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="image2bim-match-parent", daemon=True).start()


def main(argv: list[str]) -> int:
    database, pairs_file, block, seed, device, parent = argv
    _exit_with_parent(int(parent))
    import pycolmap

    pycolmap.logging.minloglevel = 0 if os.environ.get("IMAGE2BIM_MATCH_VERBOSE") == "1" else 1
    match_pairs(Path(database), Path(pairs_file), int(block), int(seed), device)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
