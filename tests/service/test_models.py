"""Request bodies and their one mapping to RunOptions (the CLI's own ``options_from_args``)."""

from __future__ import annotations

import argparse

import pytest
from pydantic import ValidationError

from image2bim.cli.run import add_run_arguments, options_from_args
from image2bim.errors import InputError
from image2bim.service.models import JobOptions, JobRequest, run_options


def cli_options(*flags):
    parser = argparse.ArgumentParser()
    add_run_arguments(parser)
    return options_from_args(parser.parse_args(["imgs", "--out", "o", *flags]))


def test_a_request_maps_to_the_same_options_as_the_command_line():
    request = JobRequest(images="/i", masks="/m", camera="256,256,160,120", door_height=2.05, preset="indoor-walk",
                         openings="dbscan", video_frames=30, wall_confidence=0.2)
    assert request.options().model_dump(exclude_none=True) == {
        "preset": "indoor-walk", "labels": "ids", "camera": "256,256,160,120", "door_height": 2.05,
        "openings": "dbscan", "video_frames": 30, "wall_confidence": 0.2}
    assert run_options(request.options()) == cli_options(
        "--camera", "256,256,160,120", "--door-height", "2.05", "--preset", "indoor-walk", "--openings", "dbscan",
        "--video-frames", "30", "--wall-confidence", "0.2")
    assert run_options(JobOptions()) == cli_options()
    opts = run_options(JobOptions(scale=0.5))
    assert opts.orient.scale == 0.5 and opts.orient.door_height_m is None


def test_bad_options_are_refused_with_the_cli_texts():
    with pytest.raises(InputError, match="unknown preset 'fast'"):
        run_options(JobOptions(preset="fast"))
    with pytest.raises(InputError, match="--camera: expected four positive numbers"):
        run_options(JobOptions(camera="1,2"))
    for bad in ({"scale": 1.0, "door_height": 2.0}, {"scale": 0}, {"speed": "fast"}, {"openings": "magic"},
                {"wall_confidence": 2}):
        with pytest.raises(ValidationError):
            JobOptions(**bad)
    with pytest.raises(ValidationError):
        JobRequest.model_validate_json('{"masks": "/m"}')
