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
    assert run_options(JobOptions(mask_walls=False)) == cli_options("--no-mask-walls")
    assert run_options(JobOptions(sam_size="small")) == cli_options("--sam-size", "small")
    assert cli_options("--no-mask-walls").walls.boundaries is False and cli_options().walls.boundaries is True
    assert run_options(JobOptions(sloping_ground=True)) == cli_options("--sloping-ground")
    assert cli_options("--sloping-ground").orient.level_from_ground is False
    assert cli_options().orient.level_from_ground is True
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


def test_non_finite_and_out_of_range_numbers_are_refused_like_the_cli_does():
    for field in ("scale", "door_height", "wall_confidence"):
        for bad in (float("nan"), float("inf"), float("-inf")):
            with pytest.raises(ValidationError, match="Input should be a finite number"):
                JobOptions(**{field: bad})
    with pytest.raises(ValidationError, match="Input should be a finite number"):
        JobOptions.model_validate_json('{"door_height": 1e400}')
    for options, text in (({"camera": "1e300,1e300,160,120"}, r"--camera: .*at most 1e\+06"),
                          ({"scale": 1e300}, r"--scale must be a finite number above 0 and at most 1e\+06"),
                          ({"seed": 2**40}, r"--seed must be an integer at least 0 and at most 2147483647")):
        with pytest.raises(InputError, match=text):
            run_options(JobOptions(**options))
