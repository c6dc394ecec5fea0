"""The image2bim Revit add-in's library: bim.json (metres, z up) to Revit walls, doors and windows.

Everything here except ``writer`` is pure Python that runs unchanged on IronPython 2.7 (pyRevit)
and CPython 3, and imports nothing from Revit, so it is tested outside Revit:

- ``validation``: load a bim.json and check it against the shipped copy of the schema
  (``bim.schema.json`` beside this file) plus the checks no schema can express; the same verdicts
  and the same semantic error texts as the engine's ``image2bim.schema``.
- ``dedupe``, ``units``, ``plan``: duplicate-wall removal, metres to feet, and the import plan (plain
  data saying what the writer will create). ``plan.build_plan(doc, config.PlanOptions(...))`` is the
  one entry; ``placement`` (face line -> location line, hosts, insertion points) and ``families``
  (closest loaded type, or a new type of the measured size) are its parts.
- ``writer``: the only module that imports ``Autodesk.Revit.DB``; ``apply_plan(doc, plan, choices)``
  applies an import plan in one transaction group; ``collect_project_choices(doc)`` lists levels,
  wall types and door/window families as plain data.
- ``choices``, ``importer``, ``pyrevit_ui``: the "Import from JSON" button's flow
  (``importer.import_from_json(doc, ui, config, save_config)``; ``importer.import_document(doc,
  bim, picked)`` for a bim.json from elsewhere), with the dialogs behind a ``ui`` object so the
  flow is tested without Revit; ``pyrevit_ui.PyRevitUi`` is that object over ``pyrevit.forms``.

Flow: validation.load_bim -> plan.build_plan (metres in, feet out) -> writer.apply_plan. The shell
dry run ``python revit_addin/dry_run.py BIM_JSON`` prints the plan without Revit.
"""
