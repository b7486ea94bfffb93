"""Bad input: exit code 2, a message naming the field, and nothing written."""

import os
import re
import subprocess
import sys

import pytest

BASE = """
seed = 0
[scenario]
name = "bad"
[agents]
count = 4
positions = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
[world]
bounds = {{ xmin = -5.0, xmax = 10.0, ymin = -5.0, ymax = 5.0 }}
duration = 1.0
[goal]
position = [8.0, 0.0]
[control]
operators = {operators}
{extra}
"""

CASES = {
    "negative radius": (
        dict(operators=1, extra="[[obstacles.circle]]\ncenter = [5.0, 3.0]\nradius = -1.0"),
        "obstacles.circle[0].radius",
    ),
    "operators > agents": (dict(operators=9, extra=""), "control.operators"),
    "goal inside an obstacle": (
        dict(operators=1, extra="[[obstacles.circle]]\ncenter = [8.0, 0.0]\nradius = 1.0"),
        "goal.position",
    ),
    "unknown key": (dict(operators=1, extra="colour = 'red'"), "control.colour"),
}


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_exits_2_naming_the_field_and_writes_nothing(case, tmp_path):
    fmt, field = CASES[case]
    path = tmp_path / "bad.toml"
    path.write_text(BASE.format(**fmt))
    out = tmp_path / "out"
    proc = run_cli("simulate", str(path), "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    assert field in proc.stderr
    assert not out.exists()


def test_unknown_bundled_name_exits_2(tmp_path):
    proc = run_cli("simulate", "no-such-scenario", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "no-such-scenario" in proc.stderr


def test_bad_flag_value_exits_2():
    proc = run_cli("simulate", "paper-navigation", "--pin-selection", "best")
    assert proc.returncode == 2
    assert "--pin-selection" in proc.stderr


def test_scenarios_lists_the_bundled_ones():
    proc = run_cli("scenarios")
    assert proc.returncode == 0
    for name in ("paper-navigation", "paper-pin-selection", "showcase-60"):
        assert name in proc.stdout


def test_version():
    from importlib.metadata import version

    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"pinswarm {version('pinswarm')}"


def test_a_mistyped_flag_gets_a_suggestion_from_its_sub_command(tmp_path):
    proc = run_cli("simulate", "paper-navigation", "--seeds", "3", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "unrecognized arguments: --seeds 3 (did you mean --seed?)" in proc.stderr
    proc = run_cli("experiment", "navigation", "--scenaro", "x")
    assert proc.returncode == 2 and "did you mean --scenario?" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_mistyped_sub_command_or_scenario_name_gets_a_suggestion(tmp_path):
    proc = run_cli("simulat", "paper-navigation")
    assert proc.returncode == 2 and "did you mean simulate?" in proc.stderr
    proc = run_cli("simulate", "paper-navigaton", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "did you mean paper-navigation?" in proc.stderr


@pytest.mark.parametrize("argv", [[], ["mission"], ["experiment"]])
def test_a_command_group_alone_prints_its_help(argv):
    proc = run_cli(*argv)
    assert proc.returncode == 2
    assert "positional arguments" in proc.stderr and "required:" not in proc.stderr
    assert "name a sub-command" in proc.stderr


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--delay-ticks", "-1"], "--delay-ticks must be >= 0 (got -1)"),
        (["--duration", "-3"], "--duration must be a number of seconds > 0 (got -3)"),
        (["--seed", "-1"], "--seed must be >= 0 (got -1)"),
        (["--duration", "0.001"], "--duration: world.duration:"),
    ],
)
def test_flag_errors_name_the_flag_in_its_own_unit(argv, message, tmp_path):
    proc = run_cli("simulate", "paper-navigation", *argv, "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "comm_delay" not in proc.stderr
    assert not (tmp_path / "o").exists()


NO_ROUTE = """
seed = 0
[scenario]
name = "boxed-goal"
[agents]
count = 4
positions = [[1.0, 1.0], [2.0, 1.0], [1.0, 2.0], [2.0, 2.0]]
[world]
bounds = { xmin = 0.0, xmax = 20.0, ymin = 0.0, ymax = 10.0 }
duration = 12.0
[goal]
position = [15.0, 5.0]
[[obstacles.wall]]
start = [13.0, 3.0]
end = [17.0, 3.0]
[[obstacles.wall]]
start = [17.0, 3.0]
end = [17.0, 7.0]
[[obstacles.wall]]
start = [17.0, 7.0]
end = [13.0, 7.0]
[[obstacles.wall]]
start = [13.0, 7.0]
end = [13.0, 3.0]
[control]
planner_max_iterations = 300
"""


def test_a_run_that_does_not_arrive_says_so_with_the_distance_left(tmp_path):
    """A goal walled in: no route, the swarm stalls (literal model: nothing moves it), it does not arrive;
    the closing lines, the warnings and run.json's summary all say so, in metres."""
    import json

    path = tmp_path / "boxed.toml"
    path.write_text(NO_ROUTE)
    out = tmp_path / "out"
    proc = run_cli("simulate", str(path), "--model", "paper", "--out", str(out))
    assert proc.returncode == 0, proc.stderr  # safe and cut short: not a failed run
    s = json.loads((out / "run.json").read_text())["summary"]
    assert s["arrived"] is False and s["arrival_time"] is None
    assert s["no_route_goals"] and s["no_route_goals"][0]["goal"] == [15.0, 5.0]
    assert s["distance_left"] == pytest.approx(((15 - 1.5) ** 2 + (5 - 1.5) ** 2) ** 0.5, abs=0.3)
    assert [g["group"] for g in s["stalled_groups"]] == [0] and s["stalled_groups"][0]["stalled_for"] >= 8
    left = f"{s['distance_left']:.2f} m"
    assert f"did NOT arrive: distance left {left} (group centre to goal)" in proc.stdout
    assert "warning: no route for group 0 to (15.00, 5.00) m" in proc.stderr
    assert "warning: group 0 (4 agents) stalled" in proc.stderr
    assert f"warning: the swarm did not arrive: distance left {left}" in proc.stderr
    assert "None" not in proc.stdout + proc.stderr
    strict = run_cli(
        "simulate", str(path), "--model", "paper", "--require-arrival", "--out", str(tmp_path / "s")
    )
    assert strict.returncode == 1 and "NOT ARRIVED" in strict.stderr


def test_no_progress_frames_when_stderr_is_not_a_terminal(tmp_path):
    """stderr to a pipe (a log): no tqdm bar, however long the run."""
    proc = run_cli("simulate", "paper-navigation", "--duration", "20", "--out", str(tmp_path / "o"))
    assert proc.returncode == 0
    assert "\r" not in proc.stderr and "tick/s" not in proc.stderr


def _run_on_pty(*args, env=None):
    """(exit code, everything written) of the CLI on a pseudo-terminal of 100 columns."""
    import os
    import pty
    import select
    import time

    pid, fd = pty.fork()
    if pid == 0:  # pragma: no cover - the child
        import fcntl
        import struct
        import termios

        fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
        os.execve(
            sys.executable, [sys.executable, "-m", "pinswarm.cli.main", *args], {**os.environ, **(env or {})}
        )
    chunks, deadline = [], time.monotonic() + 300
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([fd], [], [], 1.0)
            if ready:
                try:
                    data = os.read(fd, 65536)
                except OSError:
                    break
                if not data:
                    break
                chunks.append(data)
    finally:
        if time.monotonic() >= deadline:
            os.kill(pid, 9)
        _, status = os.waitpid(pid, 0)
        os.close(fd)
    return os.waitstatus_to_exitcode(status), b"".join(chunks).decode(errors="replace")


def test_a_progress_bar_on_a_terminal(tmp_path):
    """On a terminal a run shows a tick bar once it has lasted the delay (here 0 s); --quiet shows none,
    and a run shorter than the default 2 s none either."""
    code, text = _run_on_pty(
        "simulate",
        "paper-navigation",
        "--duration",
        "4",
        "--out",
        str(tmp_path / "a"),
        env={"PINSWARM_PROGRESS_DELAY": "0"},
    )
    assert code == 0 and re.search(r"paper-navigation: +\d+%\|.*\| \d+/200 ", text), text
    code, text = _run_on_pty(
        "simulate",
        "paper-navigation",
        "--duration",
        "4",
        "--quiet",
        "--out",
        str(tmp_path / "b"),
        env={"PINSWARM_PROGRESS_DELAY": "0"},
    )
    assert code == 0 and "/200 " not in text and "paper-navigation: 10 agents" in text
    code, text = _run_on_pty(
        "simulate", "paper-navigation", "--duration", "0.2", "--out", str(tmp_path / "c")
    )
    assert code == 0 and "/10 " not in text and "paper-navigation: 10 agents" in text


def test_up_shows_a_progress_bar_on_a_terminal(tmp_path):
    """`pinswarm up` (real router and service processes) counts the world's ticks on a terminal."""
    code, text = _run_on_pty(
        "up",
        "paper-pin-selection",
        "--agents-per-process",
        "9",
        "--duration",
        "4",
        "--out",
        str(tmp_path / "up"),
        env={"PINSWARM_PROGRESS_DELAY": "0"},
    )
    assert code == 0, text
    assert re.search(r"paper-pin-selection: +\d+%\|.*\| \d+/200 ", text), text


def test_a_closed_output_pipe_ends_the_command_quietly_with_sigpipes_code():
    """``pinswarm scenarios | head -1``: the reader went away; no traceback, exit 128 + SIGPIPE."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # every write now fails with EPIPE
    try:
        writer = subprocess.run(
            [sys.executable, "-m", "pinswarm.cli.main", "scenarios"],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    finally:
        os.close(write_end)
    assert "Traceback" not in writer.stderr, writer.stderr
    assert writer.returncode == 141
