# -*- coding: utf-8 -*-
"""The ``ui`` of ``choices`` and ``importer`` in Revit, over pyRevit's forms (imported when used)."""
from __future__ import division, print_function, unicode_literals


class PyRevitUi(object):
    """Dialogs through ``pyrevit.forms``."""

    def pick_file(self, title, folder):
        from pyrevit import forms
        try:
            return forms.pick_file(file_ext="json", init_dir=folder or "", title=title)
        except TypeError:
            # pyRevit before 4.8 has no ``title`` argument.
            return forms.pick_file(file_ext="json", init_dir=folder or "")

    def choose(self, title, names, default):
        from pyrevit import forms
        return forms.ask_for_one_item(list(names), default=default, prompt=title, title="image2bim: " + title)

    def alert(self, message):
        from pyrevit import forms
        forms.alert(message, title="image2bim")
