"""The deployment file (pinswarm.services.deployment): field-named errors, exit 2 from the CLI, shard maps."""

import pytest

from pinswarm.cli.main import main
from pinswarm.services.deployment import DeploymentError, assign_shards, parse_deployment

GOOD = {
    "run_id": "d-1",
    "agents_per_process": 2,
    "hosts": {
        "control": {"router": "tls/10.77.0.1:7447", "services": ["world", "monitor", "operators"]},
        "a": {"router": "tls/10.77.0.2:7447", "shards": 2},
        "b": {"router": "tls/10.77.0.3:7447", "shard_ranges": ["3-4"]},
    },
}


def _with(path: str, value):
    import copy

    doc = copy.deepcopy(GOOD)
    node = doc
    *parents, leaf = path.split(".")
    for p in parents:
        node = node[p]
    if value is None:
        del node[leaf]
    else:
        node[leaf] = value
    return doc


def test_good_file_and_shard_map():
    dep = parse_deployment(GOOD)
    assert dep.world_host == "control" and dep.run_id == "d-1" and dep.agents_per_process == 2
    # ranges first (b: 3, 4), counts fill the rest in host order (a: 0, 1); shard 2 is nowhere
    with pytest.raises(DeploymentError, match="shards 2..2 run nowhere"):
        assign_shards(dep, 5)
    doc = _with("hosts.a.shards", 3)
    assert assign_shards(parse_deployment(doc), 5) == {"control": [], "a": [0, 1, 2], "b": [3, 4]}


@pytest.mark.parametrize(
    "path, value, field",
    [
        ("run_id", None, "run_id"),
        ("run_id", "bad id/x", "run_id"),
        ("agents_per_process", 0, "agents_per_process"),
        ("start_timeout", -1, "start_timeout"),
        ("hosts.a.router", "udp/1.2.3.4:1", "hosts.a.router"),
        ("hosts.a.router", "tls/10.77.0.1:7447", "hosts.a.router"),  # same as control's
        ("hosts.a.router", "tcp/10.77.0.2:7447", "hosts.a.router"),  # plaintext between hosts
        ("hosts.a.router", "tcp/127.0.0.1:7447", "hosts"),  # tcp/ and tls/ mixed
        ("certs", 3, "certs"),
        ("hosts.a.router", None, "hosts.a.router"),
        ("hosts.a.shards", -2, "hosts.a.shards"),
        ("hosts.a.services", ["world"], "hosts.a.services"),
        ("hosts.a.services", ["gateway"], "hosts.a.services"),
        ("hosts.a.services", ["monitor"], "hosts.a.services"),  # monitor away from the world
        ("hosts.b.shard_ranges", ["4-3"], "hosts.b.shard_ranges[0]"),
        ("hosts.b.shard_ranges", [], "hosts.b.shard_ranges"),
        ("hosts.b.colour", "red", "hosts.b.colour"),
        ("extra", 1, "extra"),
        ("hosts.control.services", ["world", "monitor"], "hosts"),  # nobody runs the operators
    ],
)
def test_bad_fields_are_named(path, value, field):
    with pytest.raises(DeploymentError) as exc:
        parse_deployment(_with(path, value))
    assert exc.value.field == field


def test_overlapping_and_missing_shards_are_named():
    doc = _with("hosts.a.shard_ranges", ["0-3"])
    with pytest.raises(DeploymentError) as exc:
        assign_shards(parse_deployment(doc), 5)
    assert exc.value.field == "hosts.b.shard_ranges[0]" and "already on host a" in str(exc.value)
    with pytest.raises(DeploymentError) as exc:
        assign_shards(parse_deployment(GOOD), 3)
    assert exc.value.field == "hosts.b.shard_ranges[0]"


@pytest.mark.parametrize(
    "text, extra, needle",
    [
        ("run_id = 'x'\n[hosts.a]\nrouter = 'tcp/1.2.3.4:99999'\n", ["--host", "a"], "hosts.a.router"),
        ("not toml ===", ["--host", "a"], "not valid TOML"),
        (
            "run_id='x'\n[hosts.a]\nrouter='tcp/127.0.0.1:1'\nservices=['world','monitor','operators']\n",
            ["--host", "zz"],
            "--host",
        ),
        (
            "run_id='x'\n[hosts.a]\nrouter='tcp/127.0.0.1:1'\nservices=['world','monitor','operators']\n",
            [],
            "--host",
        ),
        (  # 10 agents, K = 1: 10 shards, the file places none
            "run_id='x'\n[hosts.a]\nrouter='tcp/127.0.0.1:1'\nservices=['world','monitor','operators']\n",
            ["--host", "a"],
            "run nowhere",
        ),
    ],
)
def test_cli_bad_deployment_exits_2(text, extra, needle, tmp_path, capsys):
    path = tmp_path / "d.toml"
    path.write_text(text)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["up", "paper-navigation", "--deploy", str(path), *extra, "--out", str(out)]))
    assert exc.value.code == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def test_cli_missing_deploy_file_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(
            main(["up", "paper-navigation", "--deploy", str(tmp_path / "no.toml"), "--host", "a"])
        )
    assert exc.value.code == 2
    assert "cannot read" in capsys.readouterr().err


def test_plaintext_only_on_loopback_and_certs_beside_the_file(tmp_path):
    doc = {
        "run_id": "lo",
        "hosts": {
            "c": {"router": "tcp/127.0.0.1:7000", "services": ["world", "monitor", "operators"]},
            "a": {"router": "tcp/127.0.0.2:7001"},
        },
    }
    dep = parse_deployment(doc, str(tmp_path / "d.toml"))
    assert dep.hosts["a"].protocol == "tcp" and dep.certs == (tmp_path / "certs").resolve()
    with pytest.raises(DeploymentError, match="links between hosts must be TLS"):
        parse_deployment({**doc, "hosts": {**doc["hosts"], "a": {"router": "tcp/192.168.1.2:7001"}}})


def test_cli_missing_certificates_exit_2_naming_the_folder(tmp_path, capsys):
    path = tmp_path / "d.toml"
    path.write_text(
        "run_id='x'\nagents_per_process=10\n[hosts.a]\nrouter='tls/127.0.0.1:1'\n"
        "services=['world','monitor','operators']\nshards=1\n"
    )
    code = main(
        ["up", "paper-navigation", "--deploy", str(path), "--host", "a", "--out", str(tmp_path / "o")]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert (
        "certs" in err and str(tmp_path / "certs" / "a" / "ca.pem") in err and "pinswarm deploy certs" in err
    )


def test_a_deployment_holds_a_fixed_number_of_shards_for_serve(tmp_path):
    from pinswarm.services.shard_host import deployment_shards, serve_principals

    doc = _with("hosts.a.shards", 3)  # a: 3 by count, b: 3-4 by range
    n, shards = deployment_shards(parse_deployment(doc))
    assert n == 5 and shards == {"control": [], "a": [0, 1, 2], "b": [3, 4]}
    principals = serve_principals(parse_deployment(doc))
    assert principals["b"] == {"agent-3", "agent-4"}
    assert {"world", "monitor", "gateway", "operator-0"} <= principals["control"]
    with pytest.raises(DeploymentError, match="no host runs agent shards"):
        deployment_shards(parse_deployment({**GOOD, "hosts": {"control": GOOD["hosts"]["control"]}}))


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--deploy-host", "a"], "--deploy-host: only with --deploy"),
        (["--deploy", "D", "--router", "tcp/127.0.0.1:1"], "--router, --router-port"),
        (["--deploy", "D", "--deploy-host", "zz"], "no host 'zz'"),
        (["--deploy", "D", "--deploy-host", "a"], "certs"),  # no certificates made yet
    ],
)
def test_serve_deploy_bad_input_exits_2(argv, needle, tmp_path, capsys):
    path = tmp_path / "d.toml"
    path.write_text(
        "run_id='x'\nagents_per_process=5\n[hosts.control]\nrouter='tls/127.0.0.1:1'\n"
        "services=['world','monitor','operators']\n[hosts.a]\nrouter='tls/127.0.0.1:2'\nshards=2\n"
    )
    argv = [str(path) if a == "D" else a for a in argv]
    assert main(["serve", *argv, "--data-dir", str(tmp_path / "data")]) == 2
    assert needle in capsys.readouterr().err
