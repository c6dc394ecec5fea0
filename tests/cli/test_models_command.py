"""``image2bim models``: check resolves and checks model files; export fails clearly without its extra."""

import json
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest

from image2bim.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "segment"))
from tiny_models import detector_model, write_tiny_models  # noqa: E402


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    return write_tiny_models(tmp_path_factory.mktemp("models"))


def _flags(models):
    return ["--detector", str(models["detector"]), "--sam-encoder", str(models["sam_encoder"]),
            "--sam-decoder", str(models["sam_decoder"])]


def test_check_reports_classes_and_provider(models, capsys):
    assert main(["models", "check", *_flags(models), "--onnx-provider", "cpu", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["detector"]["classes"] == {"0": "wall", "1": "window", "2": "door"}
    assert report["sam_decoder"]["provider"] == "CPUExecutionProvider"
    assert report["sam_encoder"]["inputs"] == {"image": [1, 3, 1024, 1024]}


def test_check_refuses_a_wrong_model_with_exit_2_naming_it(models, tmp_path, capsys):
    bad = tmp_path / "bad_det.onnx"
    onnx.save(detector_model(np.zeros((1, 7, 4)), input_name="pixel_values"), bad)
    flags = _flags(models)
    flags[1] = str(bad)
    assert main(["models", "check", *flags]) == 2
    err = capsys.readouterr().err
    assert "bad_det.onnx" in err and "no input 'images'" in err and "'pixel_values'" in err


def test_check_from_a_models_config(models, tmp_path, capsys):
    cfg = tmp_path / "models.json"
    cfg.write_text(json.dumps({k: str(v) for k, v in models.items()}))
    assert main(["models", "check", "--models-config", str(cfg)]) == 0
    assert "from " + str(cfg) in capsys.readouterr().out


def test_export_without_the_export_extra_says_what_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ultralytics", None)  # import fails as if not installed
    monkeypatch.setitem(sys.modules, "sam2", None)
    assert main(["models", "export", "--out", str(tmp_path / "m")]) == 1
    err = capsys.readouterr().err
    assert "ultralytics, sam2" in err and "pip install 'image2bim[export]'" in err
    assert not (tmp_path / "m").exists()


def test_help_and_bare_command(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["models", "export", "--help"])
    assert exit_.value.code == 0 and "--classes" in capsys.readouterr().out
    assert main(["models"]) == 2
