"""The global decoder's model file (issue 33): a round trip decodes as the trained decoder, a tampered file, another
version, a policy file and a CRF model file are each refused with one line; ``policy eval --model`` scores the
swapped-words control against both goals; ``policy decode --text`` follows a typed sentence reading only the map.
All on the hand-made floor of test_stata_decoder (seconds each)."""

from __future__ import annotations

import hashlib
import json
import shutil
from types import SimpleNamespace

import pytest
from shapely.geometry import Point
from test_stata_decoder import floor_dir  # noqa: F401  (the hand-made floor: R1 leads to R2 and R3, R3 to R2)

from routekit.follow.stata import model_evaluation, model_file, space_cache, typed_sentence
from routekit.follow.stata.environment import route_name, stata_environment
from routekit.follow.stata.model_evaluation import evaluate_model
from routekit.follow.stata.model_file import DecoderModel, load_model, read_model_document, save_model
from routekit.follow.stata.model_training import train_model
from routekit.follow.stata.space_cache import space_of
from routekit.follow.stata.swapped_words import swapped_pairs
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import ModelError
from routekit.segment.stata import gold_annotator, load_stata_floor
from routekit.segment.tokenize import tokenize

TEXT = "Walk down the hall past the whiteboard. Go through the door into the room with the sofa."


@pytest.fixture
def trained(floor_dir, tmp_path):  # noqa: F811
    """A model trained on the hand-made floor (one pass: learned weights, not the prior) and its file."""
    model = train_model([floor_dir], decoder_params={"epoch_candidates": (1,)}, progress=False)
    path = tmp_path / "floor.decoder"
    save_model(model, path)
    return model, path


def _rewrite(path, edit, *, rehash: bool) -> None:
    """Edit the model file's JSON document in place; with ``rehash`` its checksum is made to fit again."""
    raw = path.read_bytes()
    doc = json.loads(raw[len(model_file.MODEL_MAGIC) :])
    edit(doc)
    if rehash:
        doc.pop("sha256")
        doc["sha256"] = model_file._digest(doc)
    path.write_bytes(model_file.MODEL_MAGIC + json.dumps(doc).encode() + b"\n")


def test_round_trip_decodes_as_the_trained_decoder(floor_dir, trained):  # noqa: F811
    model, path = trained
    back = load_model(path)
    assert back.decoder.to_json() == model.decoder.to_json()
    assert back.settings == model.settings and back.training_data == model.training_data
    env = stata_environment(floor_dir)
    space = space_of(env)
    floor = load_stata_floor(floor_dir)
    gold = floor.annotations[gold_annotator(floor)]
    texts = [list(d.tokens) for d in floor.directions] + [tokenize(TEXT), tokenize("Turn left at the trash.")]
    tagged = model.tagger.predict(texts)
    assert back.tagger.predict(texts) == tagged
    for k, sdcs in enumerate(tagged + [gold[i] for i in sorted(gold)]):
        for start in ("R1", "R3"):
            for heading in (None, 90.0):
                a = model.decoder.decode(space, sdcs, start, heading=heading)
                b = back.decoder.decode(space, sdcs, start, heading=heading)
                assert (b.end, b.segments, b.start_heading, b.transitions) == (
                    a.end,
                    a.segments,
                    a.start_heading,
                    a.transitions,
                ), (k, start, heading)
                assert b.score == a.score


def test_training_data_records_every_file_read(floor_dir, trained):  # noqa: F811
    model, _ = trained
    files = {f["path"]: f["sha256"] for f in model.training_data}
    expected = [
        "directions.csv",
        *sorted(str(p.relative_to(floor_dir)) for p in (floor_dir / "annotations").glob("*/subject_row_*.xml")),
        "map/occupancy.cmf.gz",
        "map/objects.tag",
        "map/regions.tag",
    ]
    assert list(files) == expected
    for rel, digest in files.items():
        assert digest == hashlib.sha256((floor_dir / rel).read_bytes()).hexdigest()
    assert model.settings["epochs"] == 1 and model.settings["decoder_directions"] == 9


def _one_line_error(capsys, argv) -> str:
    status = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1 and len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("change", ["weight", "version"])
def test_a_tampered_file_or_another_version_is_refused_in_one_line(floor_dir, trained, change, capsys):  # noqa: F811
    _, path = trained
    if change == "weight":  # one weight edited, the checksum left as it was
        _rewrite(
            path, lambda d: d["decoder"]["weights"][0].__setitem__(0, d["decoder"]["weights"][0][0] + 0.5), rehash=False
        )
        problem = "decoder model checksum mismatch: the file was edited or truncated"
    else:  # a consistent file of another version
        _rewrite(path, lambda d: d.__setitem__("version", 2), rehash=True)
        problem = "model file version 2; this routekit reads 1"
    with pytest.raises(ModelError) as exc:
        load_model(path)
    assert str(exc.value) == f"{path}: {problem}"
    line = _one_line_error(
        capsys,
        [
            "policy",
            "decode",
            "--env",
            "stata",
            "--data",
            str(floor_dir),
            "--model",
            str(path),
            "--text",
            TEXT,
            "--start",
            "R1",
            "--json",
        ],
    )
    assert line == f"routekit: error: {path}: {problem}"


def test_a_policy_file_a_crf_model_and_a_truncated_file_are_refused(trained, tmp_path):
    from routekit.follow.features import FeatureSpace
    from routekit.follow.policy import POLICY_FORMAT, LinearPolicy

    model, path = trained
    assert model_file._POLICY_FORMAT == POLICY_FORMAT
    policy = tmp_path / "a.policy.json"
    LinearPolicy(FeatureSpace()).save(policy, "stata")
    crf = tmp_path / "sdc.crf"
    model.tagger.save(crf)
    cut = tmp_path / "cut.decoder"
    cut.write_bytes(path.read_bytes()[:-4000])
    for bad, words in (
        (policy, "is a routekit policy file"),
        (crf, "is a routekit CRF model file"),
        (cut, "not readable JSON"),
        (tmp_path / "missing", "no such model file"),
    ):
        with pytest.raises(ModelError) as exc:
            read_model_document(bad)
        assert words in str(exc.value) and str(bad) in str(exc.value) and "\n" not in str(exc.value)


def test_decode_text_path_starts_in_the_start_region_with_the_taggers_sdcs(
    floor_dir,
    trained,
    tmp_path,  # noqa: F811
    capsys,
):
    model, path = trained
    png = tmp_path / "typed.png"
    assert (
        main(
            [
                "policy",
                "decode",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--model",
                str(path),
                "--text",
                TEXT,
                "--start",
                "R3",
                "--json",
                "-o",
                str(png),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    env = stata_environment(floor_dir)
    assert env.floor.regions["R3"].shape.covers(Point(*out["path"][0]))
    assert out["tokens"] == tokenize(TEXT)
    sdcs = model.tagger.predict([tokenize(TEXT)])[0]
    assert len(out["sdcs"]) == len(sdcs) > 0
    # every SDC's end lies on the path, in order, and the last is the path's end
    at = 0
    for s in out["sdcs"]:
        assert s["end"] in out["path"][at:]
        at = out["path"].index(s["end"], at)
        assert s["span_text"] == " ".join(out["tokens"][s["span"][0] : s["span"][1]])
        for g in s["grounded"]:
            assert env.floor.objects[g["object"]].name == g["name"]
    assert out["sdcs"][-1]["end"] == out["path"][-1] == out["end_xy"]
    assert png.stat().st_size > 10_000


def test_decode_text_heading_picks_the_nearest_start_facing(floor_dir, trained, capsys):  # noqa: F811
    _, path = trained
    headings = set()
    for given in (0.0, 180.0):
        assert (
            main(
                [
                    "policy",
                    "decode",
                    "--env",
                    "stata",
                    "--data",
                    str(floor_dir),
                    "--model",
                    str(path),
                    "--text",
                    TEXT,
                    "--start",
                    "R1",
                    "--heading",
                    str(given),
                    "--json",
                ]
            )
            == 0
        )
        out = json.loads(capsys.readouterr().out)
        assert abs((out["start_heading"] - given + 180) % 360 - 180) <= 45  # R1's corridor runs east-west
        headings.add(out["start_heading"])
    assert len(headings) == 2


def test_decode_text_unknown_region_lists_the_valid_ones(floor_dir, trained, capsys):  # noqa: F811
    _, path = trained
    status = main(
        [
            "policy",
            "decode",
            "--env",
            "stata",
            "--data",
            str(floor_dir),
            "--model",
            str(path),
            "--text",
            TEXT,
            "--start",
            "R99",
            "--json",
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and err == [
        f"routekit: error: no region 'R99' in {floor_dir / 'map' / 'regions.tag'} (valid: R1, R2, R3)"
    ]


def test_decode_text_reads_the_map_not_the_directions(floor_dir, trained, monkeypatch, capsys):  # noqa: F811
    """A map-only floor needs only its environment: with the environment given and the directions' reader
    broken, --text still decodes."""
    import routekit.follow.stata.environment as se
    import routekit.segment.stata as st

    _, path = trained
    env = stata_environment(floor_dir)
    monkeypatch.setattr(se, "stata_environment", lambda data_dir, **kw: env)

    def no_directions(*a, **kw):
        raise AssertionError("--text read the floor's directions")

    monkeypatch.setattr(st, "load_stata_floor", no_directions)
    assert (
        main(
            [
                "policy",
                "decode",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--model",
                str(path),
                "--text",
                TEXT,
                "--start",
                "R1",
                "--json",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["sdcs"]


class _Grounder:
    """A stand-in decoder that follows the words perfectly: it ends at the goal anchor of the direction whose SDCs
    it is given, from whatever start, and records every (words' goal, start) it decodes."""

    def __init__(self, env, goal_of):
        self.env, self.goal_of, self.calls = env, goal_of, []

    def decode(self, space, sdcs, start_region, *, heading=None):
        goal = self.goal_of[tuple(str(s) for s in sdcs)]
        self.calls.append((goal, start_region))
        return SimpleNamespace(end=self.env.start_node(goal))

    def prior_decoder(self):
        return self


def test_eval_scores_the_swapped_words_against_the_own_and_the_partners_goal(floor_dir):  # noqa: F811
    env = stata_environment(floor_dir)
    floor = load_stata_floor(floor_dir)
    gold = floor.annotations[gold_annotator(floor)]
    dirs = floor.directions
    goal_of = {tuple(str(s) for s in gold[i]): dirs[i].goal_region for i in gold}
    assert len(set(goal_of.values())) == 2
    by_text = {" ".join(d.tokens): gold[d.index] for d in dirs}
    tagger = SimpleNamespace(predict=lambda lists: [by_text[" ".join(t)] for t in lists])
    grounder = _Grounder(env, goal_of)
    model = DecoderModel(grounder, tagger, {}, (), "test")
    out = evaluate_model(model, env, floor, progress=False, predictions=True)
    rows = {r["config"]: r for r in out["rows"]}
    pairs = swapped_pairs(floor, sorted(gold))
    multi = [d.index for d in dirs if len({e.goal_region for e in dirs if e.start_region == d.start_region}) > 1]
    assert out["swapped_pairs"] == len(pairs) == len(multi) > 0
    for i, j in pairs.items():  # a partner leaves from the same start for another goal
        assert dirs[j].goal_region != dirs[i].goal_region and dirs[j].start_region == dirs[i].start_region
    # every decode, own words or the partner's, starts from the test direction's own start region
    starts = [s for _, s in grounder.calls]
    assert sorted(starts) == sorted(
        dirs[i].start_region for i in gold for _ in range(2 if i in pairs else 1) for _ in range(3)
    )
    for row in model_evaluation.MODEL_ROWS:
        r = rows[row]
        assert r["success"] == 100.0 and r["n"] == len(dirs)
        # the partner's words lead to the partner's goal, 13 m or more from the direction's own
        assert r["swapped_words_success"] == 0.0
        assert r["swapped_words_partner_goal"] == 100.0
    assert rows["random-destination"]["swapped_words_success"] is None
    assert rows["random-destination"]["swapped_words_partner_goal"] is None
    for p in out["predictions"]:
        if p["id"] not in pairs:
            assert p["partner"] is None and p["swapped:global-decoder"] is None
            continue
        assert p["partner"] == pairs[p["id"]] and p["partner_goal"] == dirs[p["partner"]].goal_region
        assert p["swapped:global-decoder"] == env.start_node(p["partner_goal"])
        assert p["global-decoder"] == env.start_node(dirs[p["id"]].goal_region)


def test_policy_eval_model_rows_rescored_from_the_predictions(floor_dir, trained, tmp_path, capsys):  # noqa: F811
    _, path = trained
    preds = tmp_path / "pred.jsonl"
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
                "--json",
                "--quiet",
                "--predictions",
                str(preds),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert [r["config"] for r in out["rows"]] == [*model_evaluation.MODEL_ROWS, "random-destination"]
    assert out["trained_on_this_floor"] is True
    env = stata_environment(floor_dir)
    lines = [json.loads(x) for x in preds.read_text().splitlines()]
    assert len(lines) == out["test"] == 9

    def share(ends_goals):
        ok = [env.region_distance(g, e) <= env.success_radius for e, g in ends_goals]
        return round(100 * sum(ok) / len(ok), 2)

    for r in out["rows"][:-1]:
        row = r["config"]
        assert r["success"] == share([(p[row], p["goal"]) for p in lines])
        sw = [p for p in lines if p["partner"] is not None]
        assert sw and r["swapped_words_success"] == share([(p["swapped:" + row], p["goal"]) for p in sw])
        assert r["swapped_words_partner_goal"] == share([(p["swapped:" + row], p["partner_goal"]) for p in sw])


def test_train_on_two_floors_tags_with_both_and_decodes_with_the_first(floor_dir, tmp_path, capsys):  # noqa: F811
    second = tmp_path / "second"
    shutil.copytree(floor_dir, second)
    out = tmp_path / "two.decoder"
    assert (
        main(
            [
                "policy",
                "train",
                "--env",
                "stata",
                "--config",
                "global-decoder",
                "--data",
                str(floor_dir),
                "--data",
                str(second),
                "-o",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    model = load_model(out)
    assert model.settings["tagger_directions"] == 18 and model.settings["decoder_directions"] == 9
    assert model.settings["tagger_floors"] == [floor_dir.name, second.name]
    assert model.settings["decoder_floor"] == floor_dir.name
    assert not hasattr(model.decoder, "fitted_on_") or not model.decoder.fitted_on_  # no region names stored
    assert {f["floor"] for f in model.training_data} == {floor_dir.name, second.name}
    capsys.readouterr()
    assert (
        main(
            [
                "policy",
                "train",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--data",
                str(second),
                "-o",
                str(tmp_path / "p.json"),
            ]
        )
        == 2
    )
    assert "--data is given once" in capsys.readouterr().err


def test_decode_direction_with_a_model_uses_its_decoder(floor_dir, trained, capsys, monkeypatch):  # noqa: F811
    """``--direction N --model FILE`` decodes with the file's decoder: nothing is trained."""
    from routekit.follow.stata import training

    model, path = trained
    monkeypatch.setattr(training, "train_decoder", lambda *a, **k: pytest.fail("trained a decoder"))
    assert (
        main(
            [
                "policy",
                "decode",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--model",
                str(path),
                "--direction",
                "2",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    floor = load_stata_floor(floor_dir)
    d = floor.directions[2]
    env = stata_environment(floor_dir)
    expected = model.decoder.decode(space_of(env), floor.annotations[gold_annotator(floor)][2], d.start_region)
    assert out["route"] == route_name(d) and out["end"] == expected.end
    assert out["segments"] == [list(s) for s in expected.segments]


def test_cached_decoder_space_equals_the_built_one_and_follows_the_map(
    floor_dir,
    trained,  # noqa: F811
    monkeypatch,
):
    """A space loaded from the disk cache has every field of a fresh build and decodes the same; a map file
    changed gives another cache entry."""
    from dataclasses import fields

    import numpy as np

    from routekit.follow.stata.space import DecoderSpace, decoder_space
    from routekit.follow.stata.space_cache import MAX_MOVE
    from routekit.segment.plumbing.disk_cache import cache_root

    model, _ = trained
    shutil.rmtree(cache_root() / "stata-decoder-spaces", ignore_errors=True)
    monkeypatch.setattr(space_cache, "_SPACES", {})  # space_of's in-process memo: keyed by path, not content
    env = stata_environment(floor_dir)
    built = decoder_space(env, max_move=MAX_MOVE)
    space_cache.cached_space(env)  # written (or found) ...
    folder = cache_root() / "stata-decoder-spaces"
    assert len(list(folder.glob("*.npz"))) == 1
    loaded = space_cache.cached_space(stata_environment(floor_dir))  # ... and read back in a new environment
    for f in fields(DecoderSpace):
        if f.name in ("env", "places"):
            continue
        a, b = getattr(built, f.name), getattr(loaded, f.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b), f.name
        else:
            assert a == b and type(a) is type(b), f.name
    tokens, sdcs = typed_sentence.text_sdcs(model, TEXT)
    a = model.decoder.decode(built, sdcs, "R1")
    b = model.decoder.decode(loaded, sdcs, "R1")
    assert (a.segments, a.score) == (b.segments, b.score)
    objects = floor_dir / "map" / "objects.tag"
    objects.write_text(objects.read_text().replace("tag:trash", "tag:bin"))
    space_cache._SPACES.clear()
    renamed = space_cache.cached_space(stata_environment(floor_dir))
    assert len(list(folder.glob("*.npz"))) == 2 and "bin" in renamed.object_names


def test_picture_numbers_the_ends_names_the_grounded_objects_and_draws_the_start_region(  # noqa: F811
    floor_dir, trained, tmp_path, monkeypatch
):
    import matplotlib.pyplot as plt

    from routekit.follow.decoded_figure import draw_decoded

    model, _ = trained
    env = stata_environment(floor_dir)
    space = space_of(env)
    tokens, sdcs, decoded = typed_sentence.decode_text(model, space, TEXT, "R1")
    grounded = model.decoder.grounded_objects(space, sdcs, decoded)
    assert any(grounded)
    figures, close = [], plt.close
    monkeypatch.setattr(plt, "close", figures.append)
    out = draw_decoded(
        env, decoded, sdcs, None, tmp_path / "t.png", title="typed", caption=TEXT, grounded=grounded, start_region="R1"
    )
    assert out.stat().st_size > 10_000
    ax = figures[0].axes[0]
    texts = [t.get_text() for t in ax.texts]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    numbers = {n for t in texts for n in t.split(", ") if n.isdigit()}
    assert numbers == {str(k + 1) for k in range(len(sdcs))}  # every SDC's end numbered, once
    assert {env.floor.objects[o].name for objs in grounded for o in objs} <= set(texts)
    assert "start region R1" in legend and not any("goal region" in t for t in legend)
    assert ax.get_title() == "typed"  # no goal: no reached / missed line
    assert any(TEXT in t for t in texts)
    close(figures[0])


def test_eval_on_a_floor_without_annotations_tests_every_direction_without_the_gold_row(  # noqa: F811
    floor_dir, trained, tmp_path
):
    model, _ = trained
    bare = tmp_path / "bare"
    shutil.copytree(floor_dir, bare)
    shutil.rmtree(bare / "annotations")
    floor = load_stata_floor(bare)
    out = evaluate_model(model, stata_environment(bare), floor, progress=False)
    assert out["gold_annotator"] is None and out["test"] == len(floor.directions)
    assert [r["config"] for r in out["rows"]] == ["global-decoder", "global-decoder+prior", "random-destination"]
    assert out["trained_on_this_floor"] is True  # the same directions.csv as the training floor's


def test_a_typed_sentence_decodes_on_the_map_only_first_floor(trained, capsys):  # noqa: F811
    """A model trained on one floor decodes a typed sentence on stata1-map, a floor it never saw, that has a map
    and no directions: the path starts at the start region's anchor and every grounded object is one of that
    floor's objects, under its own label."""
    from conftest import shared_data

    from routekit.backend.stata.places import region_anchor

    _, path = trained
    floor1 = shared_data("stata1-map")
    assert (
        main(
            [
                "policy",
                "decode",
                "--env",
                "stata",
                "--data",
                str(floor1),
                "--model",
                str(path),
                "--text",
                "Go past the elevators and walk to the tables near the windows.",
                "--start",
                "R5",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    env = stata_environment(floor1)
    start = env.position(region_anchor(env.floor, "R5"))
    assert out["path"] and out["path"][0] == pytest.approx([float(v) for v in start])
    assert out["sdcs"] and all(s["end"] is not None for s in out["sdcs"])
    labels = {t.name for t in env.floor.objects}
    assert all(g["name"] in labels for s in out["sdcs"] for g in s["grounded"])
