"""The docs quote the bundled scenarios' own figures: docs/scenario-format.md's table is what
``pinswarm scenarios --markdown`` reads from the files, and the numbers in each file's description (and the
docs' notes) agree with the file."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from pinswarm.scenario import bundled_names, list_bundled, load_scenario

DOC = Path(__file__).resolve().parents[2] / "docs" / "scenario-format.md"
NUMBER = r"(\d+(?:\.\d+)?)"


def test_the_docs_table_is_the_files_own():
    proc = subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", "scenarios", "--markdown"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    table = proc.stdout.strip()
    assert table.count("\n") == len(bundled_names()) + 1
    assert table in DOC.read_text(encoding="utf-8"), "regenerate with `pinswarm scenarios --markdown`"
    for name in bundled_names():
        s = load_scenario(name)
        row = next(line for line in table.splitlines() if line.startswith(f"| `{name}` |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert float(cells[6]) == s.duration and int(cells[1]) == s.n_agents and int(cells[7]) == s.seed


@pytest.mark.parametrize("name", bundled_names())
def test_numbers_in_a_description_match_its_file(name):
    s = load_scenario(name)
    text = " ".join(dict(list_bundled())[name].split())
    b = s.bounds
    checks = [
        (rf"\b{NUMBER} agents\b", [s.n_agents]),
        (rf"\b{NUMBER} operators\b", [s.operators]),
        (rf"N_min = {NUMBER}", [s.n_min]),
        (rf"\b{NUMBER} s\b", [s.duration]),  # a description quotes only the run's duration in seconds
    ]
    for pattern, allowed in checks:
        for found in re.findall(pattern, text):
            assert float(found) in allowed, f"{name}: {pattern} gives {found}, the file {allowed}"
    for w, h in re.findall(rf"{NUMBER} x {NUMBER} m map", text):
        assert (float(w), float(h)) == (b.xmax - b.xmin, b.ymax - b.ymin)


def test_the_docs_notes_quote_the_start_regions_and_spacing():
    notes = {
        m.group(1): m.group(2)
        for m in re.finditer(
            r"^\* `([\w-]+)` — (.*?)(?=^\* |\Z)", DOC.read_text(encoding="utf-8"), re.M | re.S
        )
    }
    assert set(notes) == set(bundled_names())
    for name, note in notes.items():
        region = load_scenario(name).spec["agents"].get("region")
        for w, h in re.findall(rf"{NUMBER} × {NUMBER} m", note):
            assert region is not None and (float(w), float(h)) == (
                region["xmax"] - region["xmin"],
                region["ymax"] - region["ymin"],
            ), f"{name}: {w} × {h} m"
        wps = load_scenario(name).explicit_waypoints
        for gap in re.findall(rf"{NUMBER} m apart", note):
            steps = {round(float(v), 9) for v in ((wps[1:] - wps[:-1]) ** 2).sum(axis=1) ** 0.5}
            assert steps == {float(gap)}, f"{name}: waypoints {steps} m apart"
