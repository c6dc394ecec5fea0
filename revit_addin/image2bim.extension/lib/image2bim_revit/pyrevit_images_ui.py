# -*- coding: utf-8 -*-
"""The ``ui`` of ``images_import`` in Revit: ``pyrevit_ui.PyRevitUi`` plus text, folder, yes/no and
a cancellable progress bar, over ``pyrevit.forms`` (imported when used)."""
from __future__ import division, print_function, unicode_literals

from .pyrevit_ui import PyRevitUi

#: The pyRevit progress bar counts in integer steps; this many make 0..1.
PROGRESS_STEPS = 1000


class _Bar(object):
    def __init__(self, bar):
        self._bar = bar

    @property
    def cancelled(self):
        return self._bar.cancelled

    def update(self, fraction, text):
        self._bar.title = text
        self._bar.update_progress(int(round(PROGRESS_STEPS * max(0.0, min(1.0, fraction)))), PROGRESS_STEPS)


class _Progress(object):
    def __init__(self, title):
        from pyrevit import forms
        self._inner = forms.ProgressBar(title=title, cancellable=True)

    def __enter__(self):
        return _Bar(self._inner.__enter__())

    def __exit__(self, *exc_info):
        return self._inner.__exit__(*exc_info)


class PyRevitImagesUi(PyRevitUi):
    """Dialogs through ``pyrevit.forms``."""

    def ask_text(self, title, default):
        from pyrevit import forms
        return forms.ask_for_string(default=default or "", prompt=title, title="image2bim")

    def pick_folder(self, title, folder):
        from pyrevit import forms
        return forms.pick_folder(title=title)

    def ask_yes_no(self, question):
        from pyrevit import forms
        return bool(forms.alert(question, title="image2bim", yes=True, no=True))

    def progress(self, title):
        return _Progress(title)
