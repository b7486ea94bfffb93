"""``pinswarm experiment``: bad input exits 2 naming the flag, nothing written; a tiny study writes it all."""

import json

import pytest

from pinswarm.cli.main import main


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["pin-selection", "--runs", "0"], "--runs"),
        (["pin-selection", "--runs", "many"], "--runs"),
        (["fragmentation", "--jobs", "0"], "--jobs"),
        (["delay", "--seed", "-1"], "--seed"),
        (["pin-selection", "--duration", "-3"], "--duration"),
        (["pin-selection", "--sensitivity-runs", "-1"], "--sensitivity-runs"),
        (["delay", "--delays", "1,x"], "--delays"),
        (["delay", "--delays", "2,2"], "--delays"),
        (["navigation", "--scenario", "no-such-scenario"], "--scenario"),
        (["delay", "--scenario", "paper-navigation"], "--scenario"),
    ],
)
def test_bad_input_exits_2_naming_the_flag(argv, flag, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        code = main(["experiment", *argv, "--out", str(out)])
        raise SystemExit(code)
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err
    assert not out.exists()


def test_unknown_study_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "no-such-study"])
    assert exc.value.code == 2


def test_tiny_pin_selection_writes_results_figures_report(tmp_path, capsys):
    out = tmp_path / "ps"
    argv = [
        "experiment",
        "pin-selection",
        "--runs",
        "2",
        "--duration",
        "1",
        "--sensitivity-runs",
        "0",
        "--jobs",
        "1",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    for name in (
        "results.json",
        "report.md",
        "timing.json",
        "pinned_fig6_tracking_error.png",
        "pinned_fig7_pin_effort.png",
        "pinned_fig8_distance_travelled.png",
        "pinned_paired_differences.png",
        "minimal_fig6_tracking_error.png",
    ):
        assert (out / name).exists(), name
    res = json.loads((out / "results.json").read_text())
    assert res["command"] in (out / "report.md").read_text()
    assert res["command"].startswith("pinswarm experiment pin-selection --runs 2 --seed 0 --duration 1.0")
    printed = capsys.readouterr().out
    assert "wall time" in printed
    assert printed.splitlines()[0].startswith("pin-selection: 2 iterations under both readings")
    assert "no sensitivity sweep" in printed.splitlines()[0]
    # Same command, same bytes (the wall time lives in timing.json only).
    first = (out / "results.json").read_bytes(), (out / "report.md").read_bytes()
    assert main(argv) == 0
    assert ((out / "results.json").read_bytes(), (out / "report.md").read_bytes()) == first


def test_pin_selection_help_states_the_sweep_default(capsys):
    from pinswarm.experiments.pin_selection import DEFAULT_SENSITIVITY_RUNS

    with pytest.raises(SystemExit):
        main(["experiment", "pin-selection", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "ON by default" in text and f"(default {DEFAULT_SENSITIVITY_RUNS})" in text
