"""Issue 31's command-line leftovers: an empty ``--out`` is bad input, and a message names a flag only
when that flag was given (a value that came from the file is named by its field alone)."""

from __future__ import annotations

import pytest

from pinswarm.cli.main import main

FILE = """
seed = 0
[scenario]
name = "from-file"
[agents]
count = 4
positions = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
[world]
bounds = {{ xmin = -5.0, xmax = 10.0, ymin = -5.0, ymax = 5.0 }}
duration = {duration}
[goal]
position = [8.0, 0.0]
"""


@pytest.mark.parametrize("command", [["simulate"], ["up"], ["experiment", "pin-selection"]])
@pytest.mark.parametrize("value", ["", "  "])
def test_an_empty_out_is_refused_and_is_not_the_default_folder(command, value, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scenario = [] if command[0] == "experiment" else ["paper-navigation"]
    assert main([*command, *scenario, "--out", value]) == 2
    err = capsys.readouterr().err
    assert "--out: empty" in err, err
    assert not (tmp_path / "runs").exists()  # nothing was written, the default folder neither


def test_a_bad_value_from_the_file_is_named_by_its_field_not_by_a_flag(tmp_path, capsys):
    path = tmp_path / "inf.toml"
    path.write_text(FILE.format(duration="inf"))
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "world.duration: must be finite" in err and "--duration" not in err, err
    assert main(["scenarios", "check", str(path)]) == 2
    said = "".join(capsys.readouterr())
    assert "world.duration" in said and "--duration" not in said, said


def test_a_bad_value_from_a_flag_still_names_the_flag(tmp_path, capsys):
    path = tmp_path / "ok.toml"
    path.write_text(FILE.format(duration="1.0"))
    assert main(["simulate", str(path), "--duration", "0.001", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pinswarm: error: --duration: world.duration:") and "you gave --duration" in err
    assert not (tmp_path / "o").exists()


def test_the_studies_name_duration_only_when_it_was_given(tmp_path, capsys):
    path = tmp_path / "inf.toml"
    path.write_text(FILE.format(duration="inf"))
    code = main(["experiment", "pin-selection", "--scenario", str(path), "--out", str(tmp_path / "o")])
    assert code == 2
    err = capsys.readouterr().err
    assert "--scenario: " in err and "--duration" not in err, err
