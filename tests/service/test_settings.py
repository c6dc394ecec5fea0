"""Service settings: defaults that are safe, environment variables, flags over variables."""

from __future__ import annotations

from pathlib import Path

import pytest

from image2bim.errors import InputError
from image2bim.service.settings import Settings


def test_defaults_bind_loopback_without_a_token():
    s = Settings.from_env({})
    assert (s.host, s.port, s.token, s.workers) == ("127.0.0.1", 8765, None, 1) and s.loopback
    assert s.workspace == Path.home() / ".image2bim" / "service"
    assert s.max_upload_bytes == 512 * 2**20


def test_flags_win_over_the_environment(tmp_path):
    env = {"IMAGE2BIM_PORT": "9000", "IMAGE2BIM_TOKEN": "env-token", "IMAGE2BIM_WORKSPACE": str(tmp_path),
           "IMAGE2BIM_MAX_UPLOAD_MB": "2.5"}
    s = Settings.from_env(env)
    assert (s.port, s.token, s.workspace, s.max_upload_bytes) == (9000, "env-token", tmp_path, int(2.5 * 2**20))
    s = Settings.from_env(env, port=9100, token="flag-token", workers=None)
    assert (s.port, s.token, s.workers) == (9100, "flag-token", 1)
    assert not Settings.from_env({}, host="0.0.0.0").loopback
    assert Settings.from_env({"IMAGE2BIM_TOKEN": "  "}).token is None


@pytest.mark.parametrize("env, text", [({"IMAGE2BIM_PORT": "http"}, "IMAGE2BIM_PORT: expected a number"),
                                       ({"IMAGE2BIM_PORT": "70000"}, "--port: expected 1..65535"),
                                       ({"IMAGE2BIM_WORKERS": "0"}, "--workers: expected at least 1")])
def test_bad_values_are_input_errors(env, text):
    with pytest.raises(InputError, match=text):
        Settings.from_env(env)
