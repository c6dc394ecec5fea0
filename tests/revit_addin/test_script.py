# -*- coding: utf-8 -*-
"""The "Import from JSON" button's script.py run as pyRevit would, against a fake ``pyrevit``
(forms, revit.doc, script config and output) and the fake Revit API."""
from __future__ import division, print_function, unicode_literals

import io
import json
import os
import runpy
import sys
import types

import pytest

from addin_samples import project, room_bim

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
SCRIPT = os.path.join(REPO, "revit_addin", "image2bim.extension", "image2bim.tab", "Import.panel",
                      "ImportFromJSON.pushbutton", "script.py")


class FakeConfig(object):
    def get_option(self, name, default=None):
        return getattr(self, name, default)


class FakeOutput(object):
    def __init__(self):
        self.title = None

    def set_title(self, title):
        self.title = title


@pytest.fixture
def fake_pyrevit(fake_revit):
    calls = {"pick_file": [], "ask": [], "alerts": [], "saved": 0}
    config, output = FakeConfig(), FakeOutput()
    forms = types.ModuleType(str("pyrevit.forms"))
    revit = types.ModuleType(str("pyrevit.revit"))
    script = types.ModuleType(str("pyrevit.script"))
    pyrevit = types.ModuleType(str("pyrevit"))

    def pick_file(file_ext="*", init_dir="", title=None):
        calls["pick_file"].append((file_ext, init_dir, title))
        return calls.get("path")

    def ask_for_one_item(items, default=None, prompt=None, title=None):
        calls["ask"].append((prompt, list(items), default))
        return default

    def save_config():
        calls["saved"] += 1

    forms.pick_file = pick_file
    forms.ask_for_one_item = ask_for_one_item
    forms.alert = lambda message, title=None: calls["alerts"].append(message)
    script.get_config = lambda: config
    script.save_config = save_config
    script.get_output = lambda: output
    pyrevit.forms, pyrevit.revit, pyrevit.script = forms, revit, script
    modules = {"pyrevit": pyrevit, "pyrevit.forms": forms, "pyrevit.revit": revit, "pyrevit.script": script}
    for name, module in modules.items():
        sys.modules[str(name)] = module
    try:
        yield calls, revit, config, output
    finally:
        for name in modules:
            sys.modules.pop(str(name), None)


def test_the_button_imports_a_file_and_prints_the_summary(fake_revit, fake_pyrevit, tmpdir, capsys):
    calls, revit, config, output = fake_pyrevit
    doc, _ = project(fake_revit.db)
    revit.doc = doc
    path = os.path.join(str(tmpdir), "room.json")
    with io.open(path, "wb") as f:
        f.write(json.dumps(room_bim()).encode("utf-8"))
    calls["path"] = path
    runpy.run_path(SCRIPT, run_name=str("__main__"))
    printed = capsys.readouterr().out
    assert "Walls created: 4 (0 duplicates removed)" in printed
    assert "Doors placed: 1, windows placed: 2" in printed
    assert output.title == "image2bim: import from JSON"
    assert len(doc.elements_of(fake_revit.db.Wall)) == 4
    assert calls["pick_file"][0][0] == "json"
    assert [a[0] for a in calls["ask"]] == ["Level for the walls", "Wall type", "Door family", "Window family"]
    assert calls["saved"] == 1 and config.wall_type == "Generic - 200mm"


def test_the_button_shows_an_invalid_file_s_errors(fake_revit, fake_pyrevit, tmpdir):
    calls, revit, _, _ = fake_pyrevit
    revit.doc, _ = project(fake_revit.db)
    path = os.path.join(str(tmpdir), "bad.json")
    with io.open(path, "wb") as f:
        f.write(b"{}")
    calls["path"] = path
    runpy.run_path(SCRIPT, run_name=str("__main__"))
    (message,) = calls["alerts"]
    assert message.startswith(path + ": ")
    assert calls["ask"] == [] and calls["saved"] == 0
