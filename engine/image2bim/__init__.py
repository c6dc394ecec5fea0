"""image2bim: photos or video of an existing building to walls, doors and windows (bim.json, metres, z up).

The engine is a chain of stages (see ``pipeline.py``); each reads its inputs from a job's
workspace folder and writes its outputs there (``workspace.py`` spells every path).
"""

__version__ = "0.1.0"
SCHEMA_VERSION = "1.0"
