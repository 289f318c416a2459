"""The Stata floors as a policy environment: perception on the grid, region success, the expert's cuts, the start
split, subject-held-out SDCs, and the protocols end to end (a hand-made floor; a short run on stata8)."""

from __future__ import annotations

import csv
import json
import re
import shutil

import numpy as np
import pytest
from conftest import ROOT, shared_data, working_tree_kernel

from routekit.backend.maps import Pose
from routekit.backend.occupancy import write_carmen_map
from routekit.backend.stata.tags import parse_tags
from routekit.follow.environments import Episode
from routekit.follow.rollout import follow_dir
from routekit.follow.stata.corpus_profile import corpus_profile
from routekit.follow.stata.environment import (
    align_sdcs,
    expert_path,
    follower_ceiling,
    route_breakdown,
    stata_environment,
    stata_episodes,
)
from routekit.follow.stata.evaluation import ORACLE, evaluate_stata
from routekit.follow.stata.prepared import predicted_sdcs
from routekit.follow.stata.protocol import start_split
from routekit.segment.plumbing.cli import main
from routekit.segment.stata import load_stata_floor

RES = 0.1
CORRIDOR = (5, 295, 10, 20)  # cells [x0, x1) x [y0, y1): a 29 m x 1 m corridor
DOORWAY = (146, 154, 20, 30)  # 0.8 m wide, through the 1 m wall above the corridor
ROOM = (140, 160, 30, 55)  # a 2 m x 2.5 m side room
CLOSET = ((76, 84, 20, 30), (70, 90, 30, 45))  # a doorway and a closet further left (a junction at x = 8 m)
REGIONS = (
    "tag:R1 polygon:5,10:20,10:20,20:5,20:\n"
    "tag:R2 polygon:142,40:158,40:158,54:142,54:\n"
    "tag:R3 polygon:280,10:294,10:294,20:280,20:\n"
)
OBJECTS = (
    "tag:sofa polygon:145,48:155,48:155,54:145,54:\n"
    "tag:door point:150,25:\n"
    "tag:trash point:290,15:\n"
    "tag:whiteboard point:74,20:\n"
)
ROUTES = ("R1 to R2", "R3 to R2")
# per route: the text, and its SDCs as (verb, spatial relation, landmark) substrings ("" = empty field)
TEXTS = {
    "R1 to R2": (
        "{w} down the hall past the whiteboard. Go through the door into the room with the sofa.",
        [
            ("{w}", "down", "the hall"),
            ("", "past", "the whiteboard"),
            ("Go", "through", "the door"),
            ("", "into", "the room with the sofa"),
        ],
    ),
    "R3 to R2": (
        "{w} past the trash and down the hall. Go into the room with the sofa.",
        [("{w}", "past", "the trash"), ("", "down", "the hall"), ("Go", "into", "the room with the sofa")],
    ),
}
SUBJECTS = (("Subject 01", "Walk"), ("Subject 02", "Head"), ("Subject 03", "Stroll"))


def floor_cells() -> np.ndarray:
    cells = np.ones((300, 60), dtype=np.float32)
    for x0, x1, y0, y1 in (CORRIDOR, ROOM, DOORWAY) + CLOSET:
        cells[x0:x1, y0:y1] = 0.0
    return cells


def _span(text: str, part: str, after: int) -> tuple[int, int]:
    if not part:
        return 0, 0
    s = text.index(part, after)
    return s, s + len(part)


def make_floor(root, *, follower=True):
    """A floor directory in the real layout: grid, tags, regions, directions.csv, one annotator's XML."""
    (root / "map").mkdir(parents=True, exist_ok=True)
    write_carmen_map(root / "map" / "occupancy.cmf.gz", floor_cells(), RES)
    (root / "map" / "regions.tag").write_text(REGIONS)
    (root / "map" / "objects.tag").write_text(OBJECTS)
    ann = root / "annotations" / "gold"
    ann.mkdir(parents=True, exist_ok=True)
    with open(root / "directions.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["Timestamp", "Which Subject?", "Which Floor?", *ROUTES])
        for row, (subject, verb) in enumerate(SUBJECTS):
            texts = [TEXTS[r][0].format(w=verb) for r in ROUTES]
            w.writerow(["t", subject, "Test Floor", *texts])
            xml = ['<?xml version="1.0" ?>', "<session>"]
            for r, text in zip(ROUTES, texts):
                xml.append("  <instruction>")
                at = 0
                for v, sr, lm in TEXTS[r][1]:
                    spans = {}
                    for tag, part in (("verb", v.format(w=verb)), ("spatialRelation", sr), ("landmark", lm)):
                        spans[tag] = _span(text, part, at)
                        at = max(at, spans[tag][1])
                    xml.append("    <annotation>")
                    for tag, (s, e) in spans.items():
                        xml.append(f'      <{tag} end="{e}" start="{s}"/>')
                    xml.append('      <figure end="0" start="0"/>')
                    xml.append("    </annotation>")
                xml.append("  </instruction>")
            xml.append("</session>")
            (ann / f"subject_row_{row:02d}.xml").write_text("\n".join(xml) + "\n")
    if follower:
        with open(root / "follower_check.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["Question", "1", "2"])
            w.writerows([["subject 01", "1", "1"], ["SUBJECT  02", "1", "0"], ["Subject 03", "-1", "1"]])
    return root


@pytest.fixture
def floor_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    return make_floor(tmp_path / "floor")


def _node_near(env, x, y):
    return min(env.nodes, key=lambda n: float(np.hypot(*(env.position(n) - (x, y)))))


def test_perception_through_the_doorway_not_through_the_wall(floor_dir):
    env = stata_environment(floor_dir)
    sofa = next(i for i, o in enumerate(env.landmarks) if o.name == "sofa")
    room = [n for n in env.nodes if env.position(n)[1] >= ROOM[2] * RES]
    assert room
    below_door = _node_near(env, 15.0, 1.5)
    far_left = _node_near(env, 6.0, 1.5)
    obs = env.perceive(Pose(below_door, 0.0))
    assert set(room) & obs.places  # room nodes seen through the doorway
    assert sofa in obs.objects  # the sofa's near edge is within 5 m, through the doorway
    far = env.perceive(Pose(far_left, 0.0))
    assert not set(room) & far.places and sofa not in far.objects  # the wall hides the room
    assert (
        max(
            float(np.hypot(*(env.position(n) - env.position(far_left))))
            for n in far.places
            if n not in env.graph.adj[far_left]
        )
        <= env.node_range
    )
    short = stata_environment(floor_dir, max_range=1.0)
    assert sofa not in short.perceive(Pose(below_door, 0.0)).objects  # object range is a parameter


def test_success_within_five_metres_of_the_goal_region(floor_dir):
    env = stata_environment(floor_dir)
    node = _node_near(env, 10.0, 1.5)
    i, j = env.graph.nodes[node]["cell"]
    # regions whose left edge lies 4.9 m and 5.1 m east of the node (cells are 0.1 m); one around it
    env.floor.regions.update(
        {
            t.name: t
            for t in parse_tags(
                f"tag:A polygon:{i + 49},{j - 5}:{i + 60},{j - 5}:{i + 60},{j + 5}:{i + 49},{j + 5}:\n"
                f"tag:B polygon:{i + 51},{j - 5}:{i + 60},{j - 5}:{i + 60},{j + 5}:{i + 51},{j + 5}:\n"
                f"tag:C polygon:{i - 2},{j - 2}:{i + 2},{j - 2}:{i + 2},{j + 2}:{i - 2},{j + 2}:\n",
                resolution=RES,
            )
        }
    )
    pose = Pose(node, 0.0)

    def ep(goal):
        return Episode("x", env.name, pose, (), None, goal)

    assert env.error(ep("A"), pose) == pytest.approx(4.9) and env.success(ep("A"), pose)
    assert env.error(ep("B"), pose) == pytest.approx(5.1) and not env.success(ep("B"), pose)
    assert env.error(ep("C"), pose) == 0.0 and env.success(ep("C"), pose)  # inside: distance 0
    assert node in env.goal_places(ep("A")) and node not in env.goal_places(ep("B"))


def test_expert_cuts_are_monotone_cover_the_path_and_reach_the_goal(floor_dir):
    env = stata_environment(floor_dir)
    floor = load_stata_floor(floor_dir)
    episodes = stata_episodes(env, floor, floor.annotations["gold"])
    assert len(episodes) == len(SUBJECTS) * len(ROUTES)
    for e in episodes:
        d = floor.directions[int(e.id.split("/")[1])]
        path = expert_path(env, e.start.place, env.goal_node(d.goal_region, e.start.place))
        assert env.region_distance(d.start_region, path[0]) == 0.0
        cuts = [path.index(g.place) for g in e.subgoals]
        assert cuts == sorted(cuts) and cuts[-1] == len(path) - 1 and len(cuts) == len(e.sdcs)
        assert env.success(e, Pose(path[-1], 0.0))
        trace = follow_dir(env, e, _bare_features(), lambda B, a, acts, expert: expert, label=True, max_steps=60)
        assert env.success(e, trace.end)
    # a landmark that grounds pulls its SDC's cut to the target node nearest it, away from the proportional one
    e = episodes[0]
    path = expert_path(env, e.start.place, e.subgoals[-1].place)
    blank = align_sdcs(env, path, [[], [], [], []])  # nothing grounds: proportional cuts
    assert blank == sorted(blank) and blank[-1] == len(path) - 1 and len(set(blank)) > 1
    cuts = align_sdcs(env, path, [[], [], ["whiteboard"], ["room", "sofa"]])
    allowed = [k for k, p in enumerate(path) if env.is_target(p)]
    nearest = min(allowed, key=lambda k: float(np.hypot(*(env.position(path[k]) - (7.4, 2.0)))))
    assert cuts[2] == nearest != blank[2]
    assert cuts == sorted(cuts) and cuts[-1] == len(path) - 1


def _bare_features():
    from routekit.follow.features import FeatureSpace

    return FeatureSpace()


def test_start_split_proportions():
    # 30 distinct start positions: exactly 16 train (the leftmost) and 14 test, as the paper's
    x = np.random.default_rng(0).permutation(30).astype(float)
    tr, te, t = start_split(x)
    assert len(tr) == 16 and len(te) == 14 and x[tr].max() < t <= x[te].min()
    # 10 start places x 15 directions (a Stata floor): the achievable share nearest 16/30 is 75/150
    x = np.repeat(np.arange(10.0), 15)
    tr, te, t = start_split(x)
    assert (len(tr), len(te)) == (75, 75) and set(x[tr]) == set(range(5))
    # uneven groups: shares 0.2, 0.5, 0.6 -> 0.5 is nearest 0.533
    x = np.array([0] * 2 + [1] * 3 + [2] * 1 + [3] * 4, float)
    assert len(start_split(x)[0]) == 5


class RecordingTagger:
    """A tagger that remembers which subjects' texts it trained on and which it read."""

    log: list = []
    subject_of: dict = {}

    def fit(self, token_lists, sdcs):
        self.trained = {self.subject_of[tuple(t)] for t in token_lists}
        return self

    def predict(self, token_lists):
        RecordingTagger.log.append((self.trained, {self.subject_of[tuple(t)] for t in token_lists}))
        return [[] for _ in token_lists]


def test_a_directions_tagger_never_saw_its_subject(floor_dir):
    floor = load_stata_floor(floor_dir)
    RecordingTagger.log = []
    RecordingTagger.subject_of = {tuple(d.tokens): d.subject for d in floor.directions}
    out = predicted_sdcs(floor, factory=RecordingTagger, progress=False)
    assert sorted(out) == [d.index for d in floor.directions]
    assert RecordingTagger.log
    for trained, read in RecordingTagger.log:
        assert trained and read and not trained & read
    assert set().union(*(r for _, r in RecordingTagger.log)) == {s for s, _ in SUBJECTS}


def test_follower_ceiling_matches_subjects_case_blind(floor_dir):
    floor = load_stata_floor(floor_dir)
    got = follower_ceiling(floor)
    expect = {
        ("Subject 01", 0): True,
        ("Subject 01", 1): True,
        ("Subject 02", 0): True,
        ("Subject 02", 1): False,
        ("Subject 03", 0): False,
        ("Subject 03", 1): True,
    }
    assert {(d.subject, d.route): got[d.index] for d in floor.directions} == expect


def test_cli_eval_train_and_a_model_on_another_floor(floor_dir, tmp_path, capsys):
    assert (
        main(
            [
                "policy",
                "eval",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--rounds",
                "1",
                "--splits",
                "2",
                "--configs",
                "complete,random-destination",
                "--json",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    rows = {r["config"]: r for r in doc["rows"]}
    assert set(rows) == {"complete", "random-destination", ORACLE}
    assert doc["split"]["train"] + doc["split"]["test"] == 6
    assert doc["followers"]["all"] == {"success": round(100 * 4 / 6, 2), "reached": 4, "n": 6}
    rs = doc["random_splits"]
    assert rs["n"] == 2 and len(rs["per_split"]) == 2
    assert rs["success_mean"] == pytest.approx(np.mean([s["success"] for s in rs["per_split"]]), abs=0.01)
    for r in rows.values():
        assert r["success"] <= r["within_10m"] <= r["within_15m"]
    model = tmp_path / "stata.policy.json"
    assert main(["policy", "train", "--env", "stata", "--data", str(floor_dir), "--rounds", "1", "-o", str(model)]) == 0
    other = make_floor(tmp_path / "other", follower=False)
    capsys.readouterr()
    assert main(["policy", "eval", "--env", "stata", "--data", str(other), "--model", str(model), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["rows"][0]["n"] == 6 and doc["data"] == str(other)
    by_route = doc["per_route"]["model"]
    assert {r: v["n"] for r, v in by_route.items()} == {"R1-R2": 3, "R3-R2": 3}
    assert sum(v["success"] for v in by_route.values()) / 2 == pytest.approx(doc["rows"][0]["success"], abs=0.01)
    assert "followers_per_route" not in doc and doc["corpus"]["directions"] == 6
    assert main(["policy", "eval", "--env", "stata", "--data", str(floor_dir), "--model", str(model), "--json"]) == 0
    # follower_check.csv of the hand floor: 1, 1, -1 on route 1 and 1, 0, 1 on route 2
    assert json.loads(capsys.readouterr().out)["followers_per_route"] == {
        "R1-R2": {"n": 3, "success": 66.67},
        "R3-R2": {"n": 3, "success": 66.67},
    }
    picture = tmp_path / "fig6.png"
    assert (
        main(["policy", "show", "--env", "stata", "--data", str(floor_dir), "--model", str(model), "-o", str(picture)])
        == 0
    )
    assert picture.stat().st_size > 5_000


def test_short_eval_on_stata8():
    data_dir = shared_data("stata8")
    # the shortest-path expert: this test is about the protocol's bookkeeping on the real floor, and the decoder's
    # sub-goals (a decoder per split) would take minutes; they are tested on the hand-made floor and in
    # test_stata_policy.py. Two jobs, as the commands' tests run (the 5-fold SDC tagger, the configurations and the
    # random splits in parallel): results do not depend on them (test_stata_policy.py compares --jobs 1 and 2)
    result = evaluate_stata(
        data_dir,
        rounds=1,
        configs=("complete", "random-destination"),
        splits=2,
        split_rounds=1,
        progress=False,
        cuts="goal",
        jobs=2,
    )
    split = result["split"]
    assert split["train"] + split["test"] == 150
    assert not set(split["train_starts"]) & set(split["test_starts"])
    assert result["followers"]["all"] == {"success": 86.0, "reached": 129, "n": 150}
    rows = {r["config"]: r for r in result["rows"]}
    assert rows["complete"]["n"] == rows[ORACLE]["n"] == split["test"]
    assert result["random_splits"]["n"] == 2 and result["random_splits"]["train"] == split["train"]
    floor = load_stata_floor(data_dir)
    by_route = result["per_route"]["complete"]
    assert set(by_route) == {
        f"{d.start_region}-{d.goal_region}" for d in floor.directions if d.start_region in split["test_starts"]
    }
    assert sum(r["n"] for r in by_route.values()) == split["test"]
    pooled = sum(r["n"] * r["success"] for r in by_route.values()) / split["test"]
    assert pooled == pytest.approx(rows["complete"]["success"], abs=0.01)
    gold = floor.annotations["stefie10"]
    assert result["corpus"]["directions"] == 150
    assert result["corpus"]["sdcs_per_direction"]["mean"] == pytest.approx(
        float(np.mean([len(gold[i]) for i in range(150)])), abs=0.01
    )


RESULTS = ROOT / "notebooks" / "policy_results" / "stata.json"


def test_stata_notebook_runs_on_the_saved_results(tmp_path, monkeypatch):
    """The notebook prints the saved results' rows and draws Fig. 5 from them; its live cells (the roadmap, a policy
    trained on the start split's training directions and followed on a test direction, Fig. 6) read the floor
    ROUTEKIT_STATA_DIR names: here stata8's map with 8 of its 15 subjects' rows, every route still written 8 times,
    so those cells run the same code on 80 directions instead of 150 (nothing they print is a saved figure)."""
    from conftest import stata_floor_of_rows

    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv(
        "ROUTEKIT_STATA_DIR", str(stata_floor_of_rows(shared_data("stata8"), tmp_path / "floor", range(8)))
    )
    work = tmp_path / "notebooks"
    (work / "policy_results").mkdir(parents=True)
    shutil.copy(RESULTS, work / "policy_results" / "stata.json")
    shutil.copy(RESULTS.with_name("stata_fig5.json"), work / "policy_results" / "stata_fig5.json")
    nb = nbformat.read(ROOT / "notebooks" / "stata.ipynb", as_version=4)
    nbclient.NotebookClient(
        nb,
        timeout=900,
        kernel_name=working_tree_kernel(tmp_path, monkeypatch),
        resources={"metadata": {"path": str(work)}},
    ).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    saved = json.loads(RESULTS.read_text())
    for r in saved["result"]["rows"]:
        assert re.search(
            rf"^{re.escape(r['config'])}\s+{r['success']:.2f}\s+{r['mean_error_m']:.2f}\s+{r['n']}\b", text, re.M
        ), r
    assert "reached the goal:" in text
    assert (work / "fig6_stata.png").stat().st_size > 10_000 and (work / "stata_roadmap.png").stat().st_size > 10_000
    images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert images >= 3  # Fig. 5's histograms, the roadmap, Fig. 6


def test_table1_trains_on_the_split_and_tests_on_the_rest(floor_dir, monkeypatch):
    """Every configuration of the start split trains on the training directions only and is followed on the
    others (a recording stand-in replaces the training): a fold that saw its test items fails here."""
    import routekit.follow.stata.evaluation as stata_evaluation

    seen = []

    def recording(fold, config, envs, train, tests, params, keep_ends=False):
        seen.append((config, [e.id for e in train], {k: [e.id for e in v] for k, v in tests.items()}))
        n = len(tests["main"])
        if config == "random-destination":
            return fold, config, {"main": (0.0, 0.0, n)}, [], True
        return (
            fold,
            config,
            {k: ([False] * len(v), [1.0] * len(v), [e.start for e in v]) for k, v in tests.items()},
            [],
            False,
        )

    monkeypatch.setattr(stata_evaluation, "fold_config", recording)
    result = evaluate_stata(floor_dir, rounds=1, splits=0, progress=False, configs=stata_evaluation.CONFIGS)
    direction = lambda eid: eid.split("/")[1]  # noqa: E731  (ids: floor/direction index/subject/route)
    assert {c for c, _, _ in seen} == set(stata_evaluation.CONFIGS)
    for _, train, tests in seen:
        trained = {direction(i) for i in train}
        assert tests["main"] and tests["oracle"]
        assert {direction(i) for i in tests.get("self", train)} == trained  # the policy's reach of its own training
        for name, ids in tests.items():  # the swapped-words set too (empty here: both routes end in R2)
            if name != "self":
                assert not trained & {direction(i) for i in ids}
        assert len(trained) == result["split"]["train"] and len(tests["main"]) == result["split"]["test"]


def test_per_route_breakdown_is_the_test_directions_outcomes(floor_dir, monkeypatch):
    """``per_route`` groups each row's test outcomes by the direction's own route: a stand-in that succeeds only
    for the first subject's directions (and everywhere with gold SDCs) must show 1 of 3 on the one test route,
    3 of 3 for the oracle row, and no training route."""
    import routekit.follow.stata.evaluation as stata_evaluation

    floor = load_stata_floor(floor_dir)
    first = lambda e: floor.directions[int(e.id.split("/")[1])].subject == "Subject 01"  # noqa: E731

    def stand_in(fold, config, envs, train, tests, params, keep_ends=False):
        if config == "random-destination":
            return fold, config, {"main": (0.0, 0.0, len(tests["main"]))}, [], True
        out = {
            "main": (
                [first(e) for e in tests["main"]],
                [1.0 if first(e) else 9.0 for e in tests["main"]],
                [e.start for e in tests["main"]],
            ),
            "oracle": ([True] * len(tests["oracle"]), [0.0] * len(tests["oracle"]), [e.start for e in tests["oracle"]]),
            "task:swapped": ([], [], []),
        }
        return fold, config, out, [], False

    monkeypatch.setattr(stata_evaluation, "fold_config", stand_in)
    result = evaluate_stata(floor_dir, rounds=1, configs=("complete", "random-destination"), splits=0, progress=False)
    assert result["split"]["test_starts"] == ["R3"]
    assert result["per_route"]["complete"] == {"R3-R2": {"n": 3, "success": 33.33, "mean_error_m": 6.33}}
    assert result["per_route"][ORACLE] == {"R3-R2": {"n": 3, "success": 100.0, "mean_error_m": 0.0}}
    # follower_check.csv of the hand floor: route 2 (R3 to R2) is 1, 0, 1 for the three subjects
    assert result["followers"]["test_per_route"] == {"R3-R2": {"n": 3, "success": 66.67}}
    assert "random-destination" not in result["per_route"]
    with pytest.raises(ValueError, match="3 directions, 2 successes"):
        route_breakdown(floor, [0, 1, 2], [True, False], [0.0, 1.0, 2.0])


def test_corpus_profile_counts_sdcs_and_measures_the_shortest_route(floor_dir):
    """The floor's profile beside the paper's corpus: SDCs per direction as annotated (4 and 3 on the two hand
    routes) and the route length, recomputed here from node positions along the shortest path."""
    env = stata_environment(floor_dir)
    floor = load_stata_floor(floor_dir)
    episodes = stata_episodes(env, floor, floor.annotations["gold"])
    profile = corpus_profile(env, episodes)
    assert profile["directions"] == 6
    assert profile["sdcs_per_direction"] == {"mean": 3.5, "median": 3.5, "min": 3.0, "max": 4.0}
    metres = []
    for e in episodes:
        path = expert_path(env, e.start.place, e.subgoals[-1].place)
        metres.append(sum(float(np.hypot(*(env.position(a) - env.position(b)))) for a, b in zip(path, path[1:])))
    assert profile["route_m"]["min"] == pytest.approx(min(metres), abs=0.01)
    assert profile["route_m"]["max"] == pytest.approx(max(metres), abs=0.01)
    assert profile["route_m"]["mean"] == pytest.approx(float(np.mean(metres)), abs=0.01)
    by_route = corpus_profile(env, episodes, routes=[e.id.split("/")[-1] for e in episodes])["route_m_by_route"]
    assert sorted(by_route.values()) == pytest.approx(sorted(set(round(m, 2) for m in metres)), abs=0.01)
    with pytest.raises(ValueError, match="6 episodes but 1 route names"):
        corpus_profile(env, episodes, routes=["R1-R2"])


def test_random_splits_train_on_their_split_and_test_on_the_rest(floor_dir, monkeypatch):
    """Fig. 5's splits: each training sees its split's training directions only (a recording stand-in replaces
    the training), the test set is the rest, and the shared expert passes hold training episodes only."""
    import routekit.follow.dagger as dagger
    import routekit.follow.stata.random_splits as stata_random_splits
    from routekit.follow.stata.prepared import stata_folds
    from routekit.follow.stata.random_splits import random_splits

    seen, demonstrated = [], []

    decoded = []

    def recording(k, envs, train, test, params, demonstrations=None, decoder=None):
        seen.append(({e.id for e in train}, {e.id for e in test}, train, test))
        if decoder is not None:  # (floor, gold, training indices, params): the split's decoder trains on those
            decoded.append((set(decoder[2]), {int(e.id.split("/")[1]) for e in test}))
        return {"split": k, "success": 0.0, "mean_error_m": 1.0, "within_10m": 0.0, "within_15m": 0.0}

    def passes(envs, episodes, **params):
        demonstrated.extend(episodes)
        return None

    monkeypatch.setattr(stata_random_splits, "_one_split", recording)
    monkeypatch.setattr(dagger, "expert_demonstrations", passes)
    data = stata_folds(floor_dir, progress=False)
    result = random_splits(data, n=4, rounds=1, progress=False)
    everything = {data.train[i].id for i in data.indices}
    n_train = len(data.split[0])
    assert result["n"] == 4 and len(seen) == 4
    for train_ids, test_ids, train, test in seen:
        assert not train_ids & test_ids and train_ids | test_ids == everything and len(train_ids) == n_train
        assert all(e.subgoals is not None for e in train)  # gold SDCs with the expert's sub-goals ...
        assert all(any(e is data.main[i] for i in data.indices) for e in test)  # ... tested on predicted ones
    assert len({frozenset(s[0]) for s in seen}) > 1  # the splits differ
    assert all(any(e is data.train[i] for i in data.indices) for e in demonstrated)
    assert not decoded
    # with the decoder's sub-goals each split trains its own decoder on its training directions alone
    seen.clear()
    data = stata_folds(floor_dir, progress=False, cuts="decoder")
    random_splits(data, n=3, rounds=1, progress=False)
    assert len(decoded) == 3
    for tr, te in decoded:
        assert tr and te and not tr & te and len(tr) == n_train
