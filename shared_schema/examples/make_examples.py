"""Writes the bim.json examples in this folder: ``python shared_schema/examples/make_examples.py``.

``valid_*.json`` are valid documents; each ``invalid_<rule>.json`` is the small room with one
change that breaks one rule, listed in ``INVALID`` with the JSON path the error is reported at.
tests/shared_schema checks that the committed files are exactly what this script writes and that
both validators (engine and add-in) give the verdict each name says. Python 3.
"""

import copy
import io
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def _source(images, registered, method, factor, uncertainty):
    return {
        "engine_version": "0.1.0",
        "image_count": images,
        "registered_images": registered,
        "backend": "sparse",
        "scale": {"method": method, "factor": factor, "relative_uncertainty": uncertainty},
    }


def small_room():
    """A 5 m x 4 m room seen from inside: 4 walls (inner faces), 2 windows, 1 door."""
    corners = [(0.0, 0.0), (5.0, 0.0), (5.0, 4.0), (0.0, 4.0)]
    normals = [(0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 0.0)]  # into the room
    walls = []
    for i in range(4):
        wall = {
            "id": "wall-%d" % (i + 1),
            "start": list(corners[i]),
            "end": list(corners[(i + 1) % 4]),
            "normal": list(normals[i]),
            "base_z": 0.0,
            "height": 2.7,
            "confidence": [0.94, 0.91, 0.88, 0.9][i],
        }
        if i < 2:
            wall["thickness"] = 0.24
        walls.append(wall)
    windows = [
        {"id": "window-1", "host_wall_id": "wall-1", "center": [2.5, 0.0, 1.5], "width": 1.2,
         "height": 1.2, "depth": 0.16, "confidence": 0.85},
        {"id": "window-2", "host_wall_id": "wall-3", "center": [1.6, 4.0, 1.45], "width": 1.0,
         "height": 1.3, "confidence": 0.78},
    ]
    doors = [
        {"id": "door-1", "host_wall_id": "wall-2", "center": [5.0, 1.1, 1.05], "width": 0.9,
         "height": 2.1, "depth": 0.24, "confidence": 0.9},
    ]
    return {"schema_version": "1.0", "units": "m", "source": _source(48, 46, "door_height", 0.4375, 0.03),
            "walls": walls, "windows": windows, "doors": doors}


def facade_many_windows():
    """A 30 m x 12 m, four-storey block seen from outside: 4 walls, 110 windows, 2 doors."""
    corners = [(0.0, 0.0), (30.0, 0.0), (30.0, 12.0), (0.0, 12.0)]
    normals = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)]  # out of the block
    storey_m, storeys, bay_m = 3.0, 4, 2.5
    walls, windows, doors = [], [], []
    for i in range(4):
        (x0, y0), (x1, y1) = corners[i], corners[(i + 1) % 4]
        wall_id = "wall-%d" % (i + 1)
        walls.append({"id": wall_id, "start": [x0, y0], "end": [x1, y1], "normal": list(normals[i]),
                      "base_z": 0.0, "height": storey_m * storeys, "thickness": 0.3, "confidence": 0.97})
        length = abs(x1 - x0) + abs(y1 - y0)
        bays = int(length // bay_m) - 1
        for storey in range(storeys):
            for bay in range(bays):
                t = (bay + 1) * bay_m / length
                x, y = round(x0 + t * (x1 - x0), 3), round(y0 + t * (y1 - y0), 3)
                if i == 0 and storey == 0 and bay in (3, 7):
                    doors.append({"id": "door-%d" % (len(doors) + 1), "host_wall_id": wall_id,
                                  "center": [x, y, 1.1], "width": 1.0, "height": 2.2, "depth": 0.2,
                                  "confidence": 0.88})
                    continue
                z = round(storey * storey_m + 0.9 + 0.75, 3)
                windows.append({"id": "window-%d" % (len(windows) + 1), "host_wall_id": wall_id,
                                "center": [x, y, z], "width": 1.2, "height": 1.5, "depth": 0.12,
                                "confidence": round(0.7 + 0.25 * ((bay * 7 + storey * 3) % 10) / 10, 3)})
    return {"schema_version": "1.0", "units": "m", "source": _source(212, 205, "given", 1.0, 0.0),
            "walls": walls, "windows": windows, "doors": doors}


def _set(path, value):
    def change(doc):
        target = doc
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    return change


def _delete(path):
    def change(doc):
        target = doc
        for key in path[:-1]:
            target = target[key]
        del target[path[-1]]
    return change


#: rule -> (change to the small room, JSON path every error of that file is reported at or under).
INVALID = {
    "nan_height": (_set(["walls", 0, "height"], float("nan")), "$.walls[0].height"),
    "infinite_coordinate": (_set(["walls", 1, "start", 0], float("inf")), "$.walls[1].start[0]"),
    "negative_height": (_set(["walls", 0, "height"], -2.7), "$.walls[0].height"),
    "zero_width": (_set(["doors", 0, "width"], 0), "$.doors[0].width"),
    "zero_length_wall": (_set(["walls", 2, "end"], [5.0, 4.0]), "$.walls[2]"),
    "unknown_field_top": (_set(["building_name"], "Block A"), "$.building_name"),
    "unknown_field_source": (_set(["source", "scale", "note"], "from door"), "$.source.scale.note"),
    "unknown_field_wall": (_set(["walls", 0, "colour"], "white"), "$.walls[0].colour"),
    "unknown_field_window": (_set(["windows", 0, "glazing"], "double"), "$.windows[0].glazing"),
    "unknown_field_door": (_set(["doors", 0, "swing"], "left"), "$.doors[0].swing"),
    "missing_walls": (_delete(["walls"]), "$"),
    "missing_wall_height": (_delete(["walls", 1, "height"]), "$.walls[1]"),
    "missing_source_scale": (_delete(["source", "scale"]), "$.source"),
    "wrong_type_start": (_set(["walls", 0, "start"], "0,0"), "$.walls[0].start"),
    "wrong_type_bool_confidence": (_set(["walls", 0, "confidence"], True), "$.walls[0].confidence"),
    "wrong_type_top_level_array": (lambda doc: [doc], "$"),
    "start_three_coordinates": (_set(["walls", 0, "start"], [0.0, 0.0, 0.0]), "$.walls[0].start"),
    "center_two_coordinates": (_set(["windows", 1, "center"], [1.6, 4.0]), "$.windows[1].center"),
    "fractional_image_count": (_set(["source", "image_count"], 48.5), "$.source.image_count"),
    "empty_id": (_set(["walls", 3, "id"], ""), "$.walls[3].id"),
    "duplicate_id": (_set(["doors", 0, "id"], "window-1"), "$.doors[0].id"),
    "duplicate_wall_id": (_set(["walls", 3, "id"], "wall-1"), "$.walls[3].id"),
    "unknown_host_wall": (_set(["windows", 0, "host_wall_id"], "wall-9"), "$.windows[0].host_wall_id"),
    "host_is_a_window": (_set(["doors", 0, "host_wall_id"], "window-2"), "$.doors[0].host_wall_id"),
    "confidence_above_one": (_set(["windows", 1, "confidence"], 1.2), "$.windows[1].confidence"),
    "units_feet": (_set(["units"], "ft"), "$.units"),
    "schema_version": (_set(["schema_version"], "2.0"), "$.schema_version"),
    "scale_method_unknown": (_set(["source", "scale", "method"], "guess"), "$.source.scale.method"),
    "zero_scale_factor": (_set(["source", "scale", "factor"], 0.0), "$.source.scale.factor"),
    "normal_not_unit": (_set(["walls", 0, "normal"], [0.0, 0.5]), "$.walls[0].normal"),
    "normal_out_of_range": (_set(["walls", 0, "normal"], [0.0, 1.5]), "$.walls[0].normal"),
}


def invalid_document(rule):
    """The small room with the one change of ``rule`` (a change may return a replacement)."""
    doc = copy.deepcopy(small_room())
    change, _ = INVALID[rule]
    replaced = change(doc)
    return doc if replaced is None else replaced


def render(doc):
    # allow_nan writes the NaN / Infinity literals Python's json reads but JSON forbids.
    return json.dumps(doc, indent=2, separators=(",", ": "), allow_nan=True, ensure_ascii=True) + "\n"


def all_examples():
    """file name -> exact text of every example."""
    out = {"valid_small_room.json": render(small_room()),
           "valid_facade_many_windows.json": render(facade_many_windows())}
    for rule in sorted(INVALID):
        out["invalid_%s.json" % rule] = render(invalid_document(rule))
    return out


def main():
    for name, text in sorted(all_examples().items()):
        with io.open(os.path.join(HERE, name), "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        print("wrote", name)


if __name__ == "__main__":
    main()
