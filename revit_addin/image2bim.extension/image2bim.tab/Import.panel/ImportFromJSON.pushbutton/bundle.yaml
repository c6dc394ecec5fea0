title: "Import\nfrom JSON"
tooltip: >-
  Create Revit walls, doors and windows from a bim.json written by image2bim
  (photos or video of a building). Pick the file, then the level, wall type and the door and
  window families; duplicate walls are removed and the last choices are remembered.
author: image2bim
