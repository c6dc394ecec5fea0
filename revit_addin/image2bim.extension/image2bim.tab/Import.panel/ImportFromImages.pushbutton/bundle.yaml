title: "Import\nfrom images"
tooltip: >-
  Build Revit walls, doors and windows from photos (or video frames) of a building. The image2bim
  engine must be running on this computer (image2bim serve --port 8765). Pick the photos folder and,
  optionally, a folder of label masks, the door height and camera, then the level, wall type and
  door and window families; the engine's progress is shown and can be cancelled.
author: image2bim
