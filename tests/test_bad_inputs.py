"""Every hand-made broken file in tests/bad_inputs gets its one-line error and exit status, never a traceback."""

import json
from pathlib import Path

import pytest

from routekit.segment.plumbing.cli import main

HERE = Path(__file__).parent / "bad_inputs"
EXPECTED = json.loads((HERE / "expected.json").read_text())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_input(name, tmp_path, capsys):
    args, status, message = EXPECTED[name]
    fill = {"file": str(HERE / name), "dir": str(HERE), "tmp": str(tmp_path)}
    argv = [a.format(**fill) for a in args]
    if status == 2 and argv[0] == "segment" and "--template" in argv:
        with pytest.raises(SystemExit) as info:  # argparse rejects the option value
            main(argv)
        assert info.value.code == 2
    else:
        assert main(argv) == status
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert message.format(**fill) in err
    assert err.strip().splitlines()[-1].startswith(("routekit: error: ", "usage: ", "routekit segment train: error:"))
    assert not any(tmp_path.iterdir())  # nothing half-written


def test_every_broken_file_is_listed():
    files = {p.name for p in HERE.iterdir() if p.is_file() and p.name not in ("expected.json", "README.md")}
    assert files == set(EXPECTED)


def test_debug_shows_the_traceback():
    from routekit.segment.plumbing.errors import CorpusError

    with pytest.raises(CorpusError):
        main(["--debug", "corpus", "stats", str(HERE / "bad_json.jsonl")])
