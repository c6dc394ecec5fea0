"""``--help`` works for every command, without importing the heavy libraries."""

import subprocess
import sys

import pytest

from image2bim.cli import COMMANDS, build_parser, main


def test_top_level_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert name.replace("_", "-") in out


@pytest.mark.parametrize("name", COMMANDS)
def test_each_command_has_help(name, capsys):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    cmd = next(k for k in sub.choices if k.replace("-", "_") == name or k == name)
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    assert "usage:" in capsys.readouterr().out


def test_help_does_not_import_heavy_libraries():
    code = ("import sys; from image2bim.cli import build_parser; build_parser(); "
            "heavy = [m for m in ('open3d', 'pycolmap', 'torch', 'onnxruntime', 'cv2', 'fastapi') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
