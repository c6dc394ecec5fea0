"""The segmentation flags of ``image2bim run``."""

import argparse

import pytest

from image2bim.errors import InputError
from image2bim.options import SegmentOptions
from image2bim.segment import add_segment_arguments, segment_options_from_args


def _parse(argv):
    p = argparse.ArgumentParser()
    add_segment_arguments(p)
    return p.parse_args(argv)


def test_flags_become_options_and_unset_flags_keep_the_base():
    base = SegmentOptions(wall_confidence=0.05)
    opts = segment_options_from_args(_parse(["--detector", "d.onnx", "--sam-encoder", "e.onnx",
                                             "--sam-decoder", "x.onnx", "--opening-confidence", "0.4",
                                             "--onnx-provider", "cpu", "--segment-preview", "paper-interior"]), base)
    assert (opts.detector, opts.sam_encoder, opts.sam_decoder) == ("d.onnx", "e.onnx", "x.onnx")
    assert (opts.wall_confidence, opts.opening_confidence, opts.provider) == (0.05, 0.4, "cpu")
    assert opts.preview_palette == "paper-interior"
    assert segment_options_from_args(_parse([]), base) == base


def test_a_confidence_outside_0_1_is_refused():
    with pytest.raises(InputError, match="--wall-confidence: expected a score in 0..1, got 1.5"):
        segment_options_from_args(_parse(["--wall-confidence", "1.5"]), SegmentOptions())
