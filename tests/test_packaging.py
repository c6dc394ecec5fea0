"""The installed package is complete: every subpackage is listed, the schema travels with it."""

import importlib.resources
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def listed_packages():
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    block = re.search(r"^packages = \[(.*?)\]", text, re.S | re.M).group(1)
    return set(re.findall(r'"([^"]+)"', block))


def test_every_package_folder_is_listed_in_pyproject():
    found = {".".join(p.parent.relative_to(ROOT / "engine").parts)
             for p in (ROOT / "engine" / "image2bim").rglob("__init__.py")}
    missing = found - listed_packages()
    assert not missing, f"add these to [tool.setuptools] packages in pyproject.toml: {sorted(missing)}"


def test_schema_is_package_data_and_identical_to_shared_schema():
    installed = importlib.resources.files("image2bim.schema_data").joinpath("bim.schema.json")
    assert json.loads(installed.read_text(encoding="utf-8")) == json.loads(
        (ROOT / "shared_schema" / "bim.schema.json").read_text(encoding="utf-8"))


def test_torch_is_not_a_core_dependency():
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    core = re.search(r"^dependencies = \[(.*?)\]", text, re.S | re.M).group(1)
    assert "torch" not in core
