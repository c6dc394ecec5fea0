# -*- coding: utf-8 -*-
"""Import from JSON: walls, doors and windows of a bim.json (image2bim) into the active model.

Thin on purpose: the flow is ``image2bim_revit.importer.import_from_json`` (documented and tested
outside Revit); this script only hands it the document, pyRevit's dialogs and the user config.
"""
from __future__ import division, print_function, unicode_literals

from pyrevit import revit, script

from image2bim_revit import importer
from image2bim_revit.pyrevit_ui import PyRevitUi


def main():
    config = script.get_config()
    result = importer.import_from_json(revit.doc, PyRevitUi(), config, script.save_config)
    if result is None:
        return
    script.get_output().set_title("image2bim: import from JSON")
    for line in importer.format_summary(result["plan"], result["summary"], result["path"]):
        print(line)


main()
