"""Nesting depth and key length checked on the raw text, before any parse (issue 31).

``tomllib`` is quadratic in a dotted key's depth (40 000 levels, 80 KiB: 3.75 GB and a MemoryError), and
the 16-level limit ran only after the parse. The scan refuses such text at once and in little memory;
it agrees with the validation's own count of levels (:func:`pinswarm.scenario.mapping.plain`), so no
text the validation accepts is refused; and it reads every bundled scenario, every template and the
TOML constructs whose brackets, dots or ``#`` are not structure.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib

import pytest

from pinswarm.cli.main import main
from pinswarm.scenario import ScenarioError, bundled_names, load_scenario
from pinswarm.scenario.loader import _bundled_dir
from pinswarm.scenario.mapping import MAX_DEPTH, plain
from pinswarm.scenario.text_limits import MAX_KEY_CHARS, check_json_text, check_toml_text

DEEP_LEVELS = 40_000
PEAK_RSS_MB = 300


def deep_key(levels: int) -> str:
    return ".".join(["a"] * levels) + " = 1\n"


def plain_accepts(text: str) -> bool:
    try:
        plain(tomllib.loads(text))
    except ScenarioError:
        return False
    return True


def scan_accepts(text: str) -> bool:
    try:
        check_toml_text(text, "t")
    except ScenarioError:
        return False
    return True


SHAPES = {
    "dotted key": lambda d: ".".join(f"k{i}" for i in range(d)) + " = 1\n",
    "table header": lambda d: "[" + ".".join(f"k{i}" for i in range(d)) + "]\nx = 1\n",
    "array of tables": lambda d: "[[" + ".".join(f"k{i}" for i in range(d)) + "]]\nx = 1\n",
    "header and dotted key": lambda d: "[h.i]\n" + ".".join(f"k{i}" for i in range(d)) + " = 1\n",
    "arrays": lambda d: "x = " + "[" * d + "]" * d + "\n",
    "inline tables": lambda d: "x = " + "{ a = " * d + "1" + " }" * d + "\n",
    "inline dotted keys": lambda d: "x = { " + ".".join(["b"] * d) + " = 1 }\n",
    "mixed": lambda d: "[t]\nx.y = [" + "{ z = [" * d + "]}" * d + "]\n",
}


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_the_scan_counts_levels_as_the_validation_does(shape):
    make = SHAPES[shape]
    verdicts = [(d, scan_accepts(make(d)), plain_accepts(make(d))) for d in range(1, MAX_DEPTH + 3)]
    assert all(scan == full for _, scan, full in verdicts), verdicts
    assert verdicts[0][1] and not verdicts[-1][1]  # the limit is reached within the range tried


TRICKY = '''
# a comment with [[[[ {{{{ and a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r
"quoted.key.with.many.dots.a.b.c.d.e.f.g.h.i.j.k.l.m" = "a.b.c [ { # ]"
'literal.key' = 'x [ { # "'
a . b . c = 1
ml = """
 [[[[[[[[[[[[[[[[[[[[ a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r = 1
 "" \\""" x
 """"
ml2 = \'\'\'
[[[[[[[[[[[[[[[[[[[[ ''
\'\'\'
arr = [
  1, # [[[[[[[[[[[[[[[[[[[[[[[[[
  [2, 3],
  { x = 1, y.z = [4] },
  "str ] [",
]
dt = 1979-05-27 07:32:00Z
dt2 = 1979-05-27T07:32:00.5-07:00
f = [+inf, -nan, 1_000, 0x1F, 1e-3, true, false, ]
[tab.le]
k = 1
[[arrt.tab]]
k = { a = { b = [ { c = 1 } ] } }
"3.14" = 1
3.15 = 2
[ spaced . header ]
x = 1
'''.replace("\\'", "'")


def test_text_that_is_not_structure_is_not_counted():
    tomllib.loads(TRICKY)  # valid TOML
    check_toml_text(TRICKY, "tricky")


def test_every_bundled_scenario_and_template_passes_the_scan(capsys):
    for name in bundled_names():
        check_toml_text(_bundled_dir().joinpath(f"{name}.toml").read_text(), name)
        assert main(["scenarios", "show", name]) == 0
        check_toml_text(capsys.readouterr().out, f"{name} template")
        load_scenario(name)


@pytest.mark.parametrize("levels", [17, 20_000, DEEP_LEVELS, 500_000])
def test_a_deep_dotted_key_is_refused_at_once_naming_the_limit(levels):
    text = "seed = 0\n" + deep_key(levels)
    with pytest.raises(ScenarioError) as exc:
        check_toml_text(text, "deep.toml")
    assert str(exc.value) == (
        f"deep.toml: line 2: a dotted key nested deeper than {MAX_DEPTH} levels, the limit (checked before "
        "parsing)"
    )


def test_a_long_key_is_refused_naming_the_limit():
    check_toml_text("k" * MAX_KEY_CHARS + " = 1\n", "ok")
    for text in (
        "k" * (MAX_KEY_CHARS + 1) + " = 1\n",
        '"' + "k" * 100_000 + '" = 1\n',
        "[" + "k" * 10**6 + "]",
    ):
        with pytest.raises(ScenarioError, match=f"longer than {MAX_KEY_CHARS} characters, the limit"):
            check_toml_text(text, "long.toml")
    with pytest.raises(ScenarioError, match=f"longer than {MAX_KEY_CHARS} characters"):
        check_json_text('{"' + "k" * 1000 + '": 1}', "long.json")
    check_json_text('{"k": "' + "v" * 10_000 + '"}', "a long value is no key")


def test_json_nesting_is_counted_outside_strings():
    ok = "[" * MAX_DEPTH + "]" * MAX_DEPTH
    check_json_text(f'{{"s": "{"[" * 100}", "x": {ok[1:-1]}}}', "ok.json")
    with pytest.raises(ScenarioError, match=f"nested deeper than {MAX_DEPTH} levels"):
        check_json_text("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), "deep.json")


def test_syntax_errors_keep_the_parsers_own_message():
    for text, words in [
        ("x = ", "Invalid value"),
        ("x = [1, 2", "Unclosed array"),
        ("[a", "Expected ']'"),
        ("x = 1 = 2", "at line 1, column 7"),
        ('x = "unterminated', "Unterminated string"),
    ]:
        with pytest.raises(ScenarioError, match="TOML syntax error") as exc:
            check_toml_text(text, "bad.toml")
        assert words in str(exc.value)


def test_scenarios_check_refuses_a_40000_level_key_with_exit_2_in_little_memory(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text(load_text("paper-navigation") + deep_key(DEEP_LEVELS))
    assert path.stat().st_size > 80_000
    # The check runs as the child of a small Python process that reports its wait4 peak RSS: Linux keeps
    # a process's peak across exec, so a child forked straight from this (large) test process would
    # carry the test process's RSS into its own ru_maxrss.
    report = (
        "import os, subprocess, sys\n"
        "p = subprocess.Popen(sys.argv[1:], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)\n"
        "out = p.stdout.read()\n"
        "_, status, usage = os.wait4(p.pid, 0)\n"
        "sys.stdout.buffer.write(out)\n"
        "print(f'\\nPEAK_KIB {usage.ru_maxrss} EXIT {os.waitstatus_to_exitcode(status)}')\n"
    )
    cmd = [sys.executable, "-m", "pinswarm.cli.main", "scenarios", "check", str(path)]
    done = subprocess.run([sys.executable, "-c", report, *cmd], capture_output=True, text=True, timeout=300)
    out, _, tail = done.stdout.rpartition("\nPEAK_KIB ")
    peak_kib, _, code = tail.split()
    assert int(code) == 2, out
    assert f"nested deeper than {MAX_DEPTH} levels, the limit" in out and "Traceback" not in out, out
    assert int(peak_kib) / 1024 < PEAK_RSS_MB, peak_kib


def test_mission_start_refuses_the_file_before_anything_is_sent(tmp_path, capsys):
    toml_path, json_path = tmp_path / "deep.toml", tmp_path / "deep.json"
    toml_path.write_text(deep_key(DEEP_LEVELS))
    json_path.write_text('{"x": ' + "[" * DEEP_LEVELS + "]" * DEEP_LEVELS + "}")
    for path in (toml_path, json_path):  # no gateway at that address: the file is refused first
        assert main(["mission", "--url", "http://127.0.0.1:9", "--token", "t" * 16, "start", str(path)]) == 2
        err = capsys.readouterr().err
        assert f"nested deeper than {MAX_DEPTH} levels, the limit" in err, err


def load_text(name: str) -> str:
    return _bundled_dir().joinpath(f"{name}.toml").read_text()
