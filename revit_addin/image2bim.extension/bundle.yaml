author: image2bim
description: "image2bim: photos or video of a building to Revit walls, doors and windows (bim.json in metres)."
