from safetymap_cli import main


def test_unknown_experiment_lists_known(capsys):
    assert main(["experiment", "no-such-thing"]) == 2
    err = capsys.readouterr().err
    assert "unknown experiment 'no-such-thing'" in err and "path-safety" in err
    assert len(err.strip().splitlines()) == 1


def test_bad_param_and_workers(tmp_path, capsys):
    assert main(["experiment", "path-safety", "--param", "nonsense", "--out", str(tmp_path)]) == 2
    assert "K=V" in capsys.readouterr().err
    assert main(["experiment", "path-safety", "--param", "bogus=1", "--out", str(tmp_path)]) == 2
    assert "does not take it" in capsys.readouterr().err
    assert main(["experiment", "path-safety", "--workers", "0", "--out", str(tmp_path)]) == 2
    assert main(["experiment", "path-safety", "--param", f"rates_file={tmp_path}/missing.json",
                 "--out", str(tmp_path)]) == 2
    assert "cannot read rates" in capsys.readouterr().err


def test_discovery_finds_path_safety():
    from safetymap_cli.commands.experiment import discover

    mods = discover()
    assert "path-safety" in mods and callable(mods["path-safety"].run)
