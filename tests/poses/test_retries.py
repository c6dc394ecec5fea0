"""Matching and mapping again when the model contradicts strongly matched pairs (``poses._retried``)."""

from dataclasses import dataclass, replace

from image2bim.options import PosesOptions
from image2bim.poses import _retried
from image2bim.poses.mapping import MappingRun
from image2bim.workspace import Workspace


class _Model:
    def __init__(self, registered, contradicted):
        self.registered, self.contradicted = registered, contradicted

    def num_reg_images(self):
        return self.registered


@dataclass
class _Match:
    reused: bool = False
    colmap_seconds: float = 5.0


def _attempts(ws, outcomes):
    """An ``attempt`` that writes a database naming its seed and maps to ``outcomes[seed]``
    (registered, contradicted pairs); ``seeds`` lists each attempt's seed, ``sources`` what its
    ``features_from`` held."""
    seeds, sources = [], []

    def attempt(o, features_from=None):
        seeds.append(o.seed)
        sources.append(None if features_from is None else features_from.read_text())
        (ws.sfm / "database.db").write_text(f"seed {o.seed}")
        (ws.sfm / "database.json").write_text(f'{{"seed": {o.seed}}}')
        registered, contradicted = outcomes[o.seed]
        run = MappingRun(_Model(registered, contradicted), registered, 0, 10.0)
        return _Match(), run, lambda model: [{"frames": ["a", f"b{i}"]} for i in range(model.contradicted)]

    attempt.sources = sources
    return attempt, seeds


def _ws(tmp_path):
    ws = Workspace(tmp_path).create()
    ws.sfm.mkdir(parents=True, exist_ok=True)
    return ws


def test_a_model_that_contradicts_nothing_runs_once(tmp_path):
    ws = _ws(tmp_path)
    attempt, seeds = _attempts(ws, {0: (90, 0)})
    match, run, pairs, tries, spent = _retried(ws, attempt, PosesOptions())
    assert seeds == [0] and tries == [] and spent == 0.0 and run.model.contradicted == 0


def test_the_retries_stop_at_a_model_that_contradicts_nothing_and_its_database_stays(tmp_path):
    ws = _ws(tmp_path)
    attempt, seeds = _attempts(ws, {0: (90, 8), 1: (90, 0), 2: (90, 0)})
    match, run, pairs, tries, spent = _retried(ws, attempt, PosesOptions())
    assert seeds == [0, 1] and run.model.contradicted == 0 and pairs == []
    assert tries == [{"seed": 1, "registered": 90, "contradicted_pairs": 0, "seconds": 15.0}]
    assert spent == 15.0  # seed 0's attempt, not kept
    assert (ws.sfm / "database.db").read_text() == "seed 1"
    assert sorted(p.name for p in ws.sfm.iterdir()) == ["database.db", "database.json"]


def test_the_fewest_contradictions_win_then_the_most_frames_and_the_winners_database_comes_back(tmp_path):
    ws = _ws(tmp_path)
    attempt, seeds = _attempts(ws, {5: (90, 5), 6: (88, 2), 7: (90, 3)})
    match, run, pairs, tries, _ = _retried(ws, attempt, replace(PosesOptions(), seed=5))
    assert seeds == [5, 6, 7] and run.model.registered == 88 and len(pairs) == 2
    # Each retry is handed the attempt before's database, kept aside, to take its features from.
    assert attempt.sources == [None, "seed 5", "seed 6"]
    assert [t["contradicted_pairs"] for t in tries] == [2, 3]
    assert (ws.sfm / "database.db").read_text() == "seed 6" and '"seed": 6' in (ws.sfm / "database.json").read_text()
    assert sorted(p.name for p in ws.sfm.iterdir()) == ["database.db", "database.json"]
    # A tie keeps the first, with its own database and not a later one's journal; no retries: one attempt.
    attempt, seeds = _attempts(ws, {0: (90, 2), 1: (90, 2), 2: (90, 2)})

    def with_journal(o, features_from=None):
        out = attempt(o, features_from)
        if o.seed == 2:
            (ws.sfm / "database.db-wal").write_text("seed 2's journal")
        return out

    _, run, pairs, tries, _ = _retried(ws, with_journal, PosesOptions())
    assert len(tries) == 2 and (ws.sfm / "database.db").read_text() == "seed 0"
    assert sorted(p.name for p in ws.sfm.iterdir()) == ["database.db", "database.json"]
    attempt, seeds = _attempts(ws, {0: (90, 2)})
    assert _retried(ws, attempt, replace(PosesOptions(), retries=0))[3] == [] and seeds == [0]
