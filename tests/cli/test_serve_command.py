"""``image2bim serve``: bad settings are one clear line and exit 2, before anything binds."""

from image2bim.cli import main


def test_bad_settings_exit_2_with_one_line(capsys, monkeypatch):
    monkeypatch.delenv("IMAGE2BIM_PORT", raising=False)
    assert main(["serve", "--port", "0"]) == 2
    assert capsys.readouterr().err.strip() == "image2bim: error: --port: expected 1..65535, got 0"
    assert main(["serve", "--workers", "0"]) == 2
    monkeypatch.setenv("IMAGE2BIM_PORT", "eighty")
    assert main(["serve"]) == 2
    assert "IMAGE2BIM_PORT: expected a number, got 'eighty'" in capsys.readouterr().err
