"""The image2bim Revit add-in's library: bim.json (metres, z up) to Revit walls, doors and windows.

Everything here except ``writer`` is pure Python that runs unchanged on IronPython 2.7 (pyRevit)
and CPython 3, and imports nothing from Revit, so it is tested outside Revit:

- ``validation``: load a bim.json and check it against the shipped copy of the schema
  (``bim.schema.json`` beside this file) plus the checks no schema can express; the same verdicts
  and the same semantic error texts as the engine's ``image2bim.schema``.
- ``dedupe``, ``units``, ``plan``: duplicate-wall removal, metres to feet, and the import plan (plain
  data saying what the writer will create).
- ``writer``: the only module that imports ``Autodesk.Revit.DB``; applies an import plan.
"""
