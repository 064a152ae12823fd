"""`binpick run`: bad input fails with one line before any work."""

from typer.testing import CliRunner

from binpick.cli.main import app


def test_unknown_recipe_lists_the_valid_ones(tmp_path):
    r = CliRunner().invoke(app, ["run", "--recipe", "nope", "--json", str(tmp_path / "o.json")])
    assert r.exit_code == 2
    assert "valid recipes: binpick, pose-hierarchy, selfsup-grasp, two-level, unet-watershed" in r.output


def test_unknown_recipe_setting_is_named(tmp_path, monkeypatch):
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    r = CliRunner().invoke(app, ["run", "--set", "controller.nope=1", "--json", str(tmp_path / "o.json")])
    assert r.exit_code == 2
    assert "nope" in r.output
    assert not (tmp_path / "cache").exists()  # nothing was onboarded
