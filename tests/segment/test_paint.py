"""The label map: walls first, windows and doors on top (the paper's precedence rule)."""

import numpy as np
import pytest

from image2bim.errors import InputError
from image2bim.labels import DOOR, PALETTES, WALL, WINDOW
from image2bim.segment.paint import colour_labels, paint_labels


def _rect(x1, y1, x2, y2, shape=(60, 80)):
    m = np.zeros(shape, bool)
    m[y1:y2, x1:x2] = True
    return m


def test_openings_win_over_walls_whatever_the_order_and_confidence():
    wall = (WALL, _rect(0, 0, 80, 60), 0.99)
    window = (WINDOW, _rect(10, 10, 30, 30), 0.31)
    door = (DOOR, _rect(50, 20, 70, 60), 0.4)
    for instances in ([wall, window, door], [door, window, wall]):
        out = paint_labels((60, 80), instances)
        assert out.dtype == np.uint8
        assert (out[10:30, 10:30] == WINDOW).all() and (out[20:60, 50:70] == DOOR).all()
        assert (out == WALL).sum() == 80 * 60 - 20 * 20 - 20 * 40


def test_between_openings_the_more_confident_wins_and_unpainted_is_background():
    out = paint_labels((60, 80), [(DOOR, _rect(0, 0, 20, 20), 0.9), (WINDOW, _rect(10, 10, 30, 30), 0.5)])
    assert out[15, 15] == DOOR and out[25, 25] == WINDOW and out[50, 70] == 0
    out = paint_labels((60, 80), [(DOOR, _rect(0, 0, 20, 20), 0.4), (WINDOW, _rect(10, 10, 30, 30), 0.5)])
    assert out[15, 15] == WINDOW


def test_colour_coded_image_uses_the_papers_palette():
    labels = np.array([[0, WALL], [WINDOW, DOOR]], np.uint8)
    rgb = colour_labels(labels, "paper-exterior")
    assert rgb[0, 0].tolist() == [0, 0, 0] and rgb[0, 1].tolist() == [220, 250, 50]
    assert rgb[1, 0].tolist() == [0, 255, 0] and rgb[1, 1].tolist() == list(PALETTES["paper-exterior"][DOOR])
    assert colour_labels(labels, "paper-interior")[0, 1].tolist() == [150, 50, 50]
    with pytest.raises(InputError, match="unknown palette 'pink'"):
        colour_labels(labels, "pink")
