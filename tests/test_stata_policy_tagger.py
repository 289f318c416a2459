"""A Stata policy file carries its own SDC tagger (issue 34, item 4): `policy train --env stata` keeps a tagger
trained on every gold-annotated direction of the training floor; `policy eval --model FILE --data ANY_FLOOR` takes
the test directions' SDCs from it and reads only the floor's directions.csv and map/; a missing or tampered tagger
is refused in one line naming the file. One DAgger round on the hand-made floor, trained once for the module."""

from __future__ import annotations

import base64
import json
import shutil

import pytest
import test_follow_stata as hand
from test_map_only_floor import needs_directions

from routekit.follow import evaluation
from routekit.follow import policy as policy_module
from routekit.follow.policy import LinearPolicy
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import ModelError
from routekit.segment.sdc_tagger import SdcTagger
from routekit.segment.stata import load_stata_floor
from routekit.segment.tokenize import tokenize

TEXT = "Walk down the hall past the whiteboard and stop at the sofa."


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """The hand-made floor (directions, one annotator, map) and a policy file trained on it with `policy train`."""
    root = tmp_path_factory.mktemp("policy-tagger")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROUTEKIT_CACHE_DIR", str(root / "cache"))
        floor_dir = hand.make_floor(root / "floor")
        path = root / "stata.policy.json"
        assert (
            main(
                [
                    "policy",
                    "train",
                    "--env",
                    "stata",
                    "--data",
                    str(floor_dir),
                    "--rounds",
                    "1",
                    "--jobs",
                    "1",
                    "-o",
                    str(path),
                    "--quiet",
                ]
            )
            == 0
        )
        yield floor_dir, path


def _file_tagger(path, tmp_path) -> SdcTagger:
    """The tagger in a policy file, read without routekit's policy code: base64 -> a CRF model file -> load."""
    crf = tmp_path / "from-file.crf"
    crf.write_bytes(base64.b64decode(json.loads(path.read_text())["tagger"]["crf"]))
    return SdcTagger.load(crf)


def _rewrite(src, dst, edit, *, rehash: bool):
    """A copy of a policy file with its JSON edited; with ``rehash`` the checksum is made to fit again."""
    doc = json.loads(src.read_text())
    edit(doc)
    if rehash:
        doc.pop("sha256")
        doc["sha256"] = policy_module._digest(doc)
    dst.write_text(json.dumps(doc))
    return dst


def test_the_file_round_trips_with_its_tagger(trained, tmp_path):
    floor_dir, path = trained
    policy, env = LinearPolicy.load(path)
    floor = load_stata_floor(floor_dir)
    gold = floor.annotations["gold"]
    assert env == "stata" and policy.params["stata_expert"] == "goal" and policy.planner is None  # the default
    assert {k: v for k, v in policy.tagger.items() if k != "crf"} == {
        "floor": floor_dir.name,
        "directions": len(gold),
        "gold_annotator": "gold",
    }
    # the tagger trained on all the floor's gold SDCs, here independently of the command
    expected = SdcTagger().fit(
        [list(floor.directions[i].tokens) for i in sorted(gold)], [gold[i] for i in sorted(gold)]
    )
    texts = [list(d.tokens) for d in floor.directions] + [tokenize(TEXT)]
    tagged = expected.predict(texts)
    assert policy.sdc_tagger(path).predict(texts) == tagged == _file_tagger(path, tmp_path).predict(texts)
    again = tmp_path / "again.policy.json"
    policy.save(again, env)
    back, _ = LinearPolicy.load(again)
    assert back.tagger == policy.tagger and back.planner == policy.planner
    assert json.loads(again.read_text()) == json.loads(path.read_text())  # the checksum covers the tagger too


@pytest.fixture
def recorded(monkeypatch):
    """Every episode `policy eval --model` follows, by direction index (the id's second part)."""
    seen = {}
    original = evaluation.follow_all

    def follow_all(envs, episodes, *args, **kw):
        seen.update({int(e.id.split("/")[1]): e for e in episodes})
        return original(envs, episodes, *args, **kw)

    monkeypatch.setattr(evaluation, "follow_all", follow_all)
    return seen


def _eval(floor_dir, path, capsys) -> dict:
    capsys.readouterr()
    assert (
        main(
            [
                "policy",
                "eval",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--model",
                str(path),
                "--jobs",
                "1",
                "--json",
                "--quiet",
            ]
        )
        == 0
    )
    return json.loads(capsys.readouterr().out)


def test_eval_takes_the_sdcs_from_the_files_tagger_and_reads_no_annotations(
    trained, tmp_path, monkeypatch, recorded, capsys
):
    floor_dir, path = trained
    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    bare = tmp_path / "no-annotations"
    shutil.copytree(floor_dir, bare)
    shutil.rmtree(bare / "annotations")
    result = _eval(bare, path, capsys)
    floor = load_stata_floor(floor_dir)
    tagger = _file_tagger(path, tmp_path)
    assert sorted(recorded) == [d.index for d in floor.directions]  # every direction of the floor
    for d in floor.directions:
        assert list(recorded[d.index].sdcs) == tagger.predict([list(d.tokens)])[0], d.index
    (row,) = result["rows"]
    assert row["config"] == "model" and row["n"] == len(floor.directions)
    assert {"success", "within_10m", "within_15m", "mean_error_m"} <= set(row)
    assert row["success"] <= row["within_10m"] <= row["within_15m"]
    assert result["corpus"]["directions"] == len(floor.directions) and result["data"] == str(bare)
    assert result["tagger"]["floor"] == floor_dir.name
    # annotations that are there are not read either: unreadable ones change nothing
    garbled = tmp_path / "garbled"
    shutil.copytree(floor_dir, garbled)
    for xml in (garbled / "annotations").rglob("*.xml"):
        xml.write_text("<session><instruction>not XML")
    sdcs = {i: ep.sdcs for i, ep in recorded.items()}
    recorded.clear()
    again = _eval(garbled, path, capsys)
    assert {i: ep.sdcs for i, ep in recorded.items()} == sdcs
    assert again["rows"] == result["rows"] and again["per_route"] == result["per_route"]


@pytest.mark.parametrize("change", ["edited", "corrupt", "missing", "not-an-object"])
def test_a_missing_or_tampered_tagger_is_refused_in_one_line(trained, tmp_path, change, capsys):
    floor_dir, path = trained
    bad = tmp_path / f"{change}.policy.json"
    if change == "edited":  # the tagger's text edited, the checksum left as it was
        _rewrite(
            path, bad, lambda d: d["tagger"].__setitem__("crf", d["tagger"]["crf"][:-8] + "AAAAAAA="), rehash=False
        )
        problem = "policy file checksum mismatch: the file was edited or truncated"
    elif change == "corrupt":  # one byte of the CRF model inside changed, the policy file's checksum made to fit

        def flip(doc):
            raw = bytearray(base64.b64decode(doc["tagger"]["crf"]))
            raw[-10] ^= 0xFF
            doc["tagger"]["crf"] = base64.b64encode(bytes(raw)).decode("ascii")

        _rewrite(path, bad, flip, rehash=True)
        problem = "malformed policy file (its SDC tagger: model file checksum mismatch (modified or damaged))"
    elif change == "missing":  # a consistent Stata policy file without a tagger (as files written before)
        _rewrite(path, bad, lambda d: d.pop("tagger"), rehash=True)
        problem = (
            "policy file carries no SDC tagger (written before policy files kept one, or edited): train it "
            "again with `routekit policy train --env stata`"
        )
    else:
        _rewrite(path, bad, lambda d: d.__setitem__("tagger", "AAAA"), rehash=True)
        problem = "malformed policy file (tagger is not an object)"
    with pytest.raises(ModelError) as exc:
        LinearPolicy.load(bad)[0].sdc_tagger(bad)
    assert str(exc.value) == f"{bad}: {problem}"
    capsys.readouterr()
    assert main(["policy", "eval", "--env", "stata", "--data", str(floor_dir), "--model", str(bad), "--json"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.splitlines() == [f"routekit: error: {bad}: {problem}"]


def test_a_map_only_floor_is_refused_naming_its_directions(trained, tmp_path, capsys):
    floor_dir, path = trained
    maponly = tmp_path / "maponly"
    shutil.copytree(floor_dir / "map", maponly / "map")
    capsys.readouterr()
    assert main(["policy", "eval", "--env", "stata", "--data", str(maponly), "--model", str(path), "--json"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.splitlines() == [needs_directions(maponly)]
