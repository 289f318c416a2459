"""``routekit policy train|eval|show`` end to end on a small configuration, and the one-line error for a bad file."""

import json

import pytest

from routekit.segment.plumbing.cli import main


def test_train_show_and_reject_a_tampered_file(tmp_path, capsys):
    model = tmp_path / "office.policy.json"
    assert main(["policy", "train", "--env", "office", "--rounds", "1", "--train-limit", "20", "-o", str(model)]) == 0
    doc = json.loads(model.read_text())
    assert doc["format"] == "routekit-policy" and doc["env"] == "office"
    assert len(doc["weights"]) == len(doc["feature_names"])
    assert doc["params"]["rounds"] == 1 and "canonical" in doc["features"]
    assert "dagger[complete]: round 1/1" in capsys.readouterr().err  # progress on stderr by default
    quiet = tmp_path / "quiet.policy.json"
    assert (
        main(
            ["policy", "train", "--env", "office", "--rounds", "1", "--train-limit", "20", "--quiet", "-o", str(quiet)]
        )
        == 0
    )
    assert "dagger[" not in capsys.readouterr().err
    assert json.loads(quiet.read_text())["weights"] == doc["weights"]  # --quiet changes nothing else

    picture = tmp_path / "fig6.png"
    assert (
        main(["policy", "show", "--env", "office", "--model", str(model), "--direction", "c1-002", "-o", str(picture)])
        == 0
    )
    assert picture.stat().st_size > 10_000

    doc["weights"][3] = 123.0
    model.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["policy", "show", "--env", "office", "--model", str(model), "-o", str(picture)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"routekit: error: {model}: policy file checksum mismatch: the file was edited or truncated"]


def test_sail_needs_its_data_directory(capsys):
    assert main(["policy", "train", "--env", "sail", "-o", "x.json"]) == 2
    assert "--env sail needs --data DIR" in capsys.readouterr().err


def test_epochs_option(capsys, tmp_path):
    # "inner" selects per fold, so it only exists where there are folds to select for: office's eval
    assert main(["policy", "train", "--env", "office", "--epochs", "inner", "-o", str(tmp_path / "p.json")]) == 2
    assert "--epochs inner" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["policy", "eval", "--env", "office", "--epochs", "0"])
    assert "positive number or 'inner'" in capsys.readouterr().err
