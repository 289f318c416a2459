"""Property-based tests: every reader parses or raises its documented error; decoders keep their properties."""

import itertools
import json
import random

import numpy as np
import pytest
from conftest import corridor_doc
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from routekit.backend.crf_scores import viterbi
from routekit.backend.decoding import constrained_viterbi, end_distribution, execute_tags, paper_viterbi
from routekit.backend.maps import Pose, load_floor
from routekit.backend.occupancy import CARMEN_MAGIC, parse_carmen_map
from routekit.backend.sail import load_sail_map, read_sail_examples
from routekit.segment.corpus import read_conll, read_jsonl
from routekit.segment.plumbing.errors import CorpusError, DataDirError, MapError
from routekit.segment.stata import load_stata_floor

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def mutate(data: bytes, ops) -> bytes:
    out = bytearray(data)
    for kind, pos, byte in ops:
        if not out:
            out.append(byte)
            continue
        i = pos % len(out)
        if kind == 0:
            out[i] = byte
        elif kind == 1:
            del out[i]
        elif kind == 2:
            out.insert(i, byte)
        else:
            del out[i:]
    return bytes(out)


OPS = st.lists(st.tuples(st.integers(0, 3), st.integers(0, 10**6), st.integers(0, 255)), max_size=6)

GOOD_LINE = (
    json.dumps(
        {
            "id": "x-1",
            "map": "corridor",
            "start": {"place": "S", "heading": 90},
            "goal": "102",
            "text": "Go up and take the first door on the right.",
            "tokens": ["Go", "up", "and", "take", "the", "first", "door", "on", "the", "right", "."],
            "labels": ["O", "O", "O", "B-EDR1"] + ["I-EDR1"] * 7,
        }
    )
    + "\n"
)


@SETTINGS
@given(ops=OPS)
def test_jsonl_reader(tmp_path, ops):
    path = tmp_path / "c.jsonl"
    path.write_bytes(mutate((GOOD_LINE * 2).replace("x-1", "x-2", 1).encode(), ops))
    try:
        read_jsonl(path)
    except CorpusError as exc:
        assert exc.path == str(path)


@SETTINGS
@given(text=st.text(alphabet=st.sampled_from(list("ab\t \nBIO-GHLR1EDSZ")), max_size=200))
def test_conll_reader(tmp_path, text):
    path = tmp_path / "c.conll"
    path.write_text(text)
    try:
        read_conll(path)
    except CorpusError as exc:
        assert exc.path == str(path)


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 40) | st.floats(allow_nan=True) | st.text(max_size=4),
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=3), c, max_size=3),
    max_leaves=5,
)


@SETTINGS
@given(seed=st.integers(0, 10**6), value=JSON_VALUES, ops=OPS)
def test_floor_reader(tmp_path, seed, value, ops):
    rng = random.Random(seed)
    doc = corridor_doc()
    # replace one value somewhere in the document by a random JSON value
    container = doc[rng.choice(["places", "hallways", "doors"])]
    item = rng.randrange(len(container))
    if isinstance(container[item], dict):
        container[item][rng.choice(sorted(container[item]) + ["extra"])] = value
    else:
        container[item][rng.randrange(2)] = value
    path = tmp_path / "m.json"
    raw = json.dumps(doc).encode()
    path.write_bytes(mutate(raw, ops) if seed % 3 == 0 else raw)
    try:
        load_floor(path)
    except MapError as exc:
        assert exc.path == str(path)


GRID = (
    b'<?xml version="1.0"?><map name="Tiny"><nodes><node x="0" y="0" item="sofa"></node>'
    b'<node x="1" y="0" item=""></node></nodes><edges>'
    b'<edge node1="0,0" node2="1,0" wall="fish" floor="blue"></edge></edges></map>'
)
EXAMPLES = (
    b'<?xml version="1.0"?><examples><example id="1-1" map="Tiny"><instruction filename="f">go forward'
    b"</instruction><path>[(0, 0, 90), (1, 0, 90)]</path></example></examples>"
)


@SETTINGS
@given(ops=OPS, which=st.booleans())
def test_sail_readers(tmp_path, ops, which):
    m, e = tmp_path / "map-tiny.xml", tmp_path / "ex.xml"
    m.write_bytes(mutate(GRID, ops) if which else GRID)
    e.write_bytes(EXAMPLES if which else mutate(EXAMPLES, ops))
    try:
        floor = load_sail_map(m)
        read_sail_examples(e, {"tiny": floor})
    except DataDirError as exc:
        assert exc.path in (str(m), str(e))


@SETTINGS
@given(ops=OPS, target=st.sampled_from(["csv", "xml"]))
def test_stata_reader(tmp_path, ops, target):
    from test_sdc import make_floor, sdc_xml

    root = tmp_path / "floor"
    if root.exists():
        import shutil

        shutil.rmtree(root)
    make_floor(
        root,
        [("Subject 01", ["Walk through the doors.", "Turn left."])],
        {0: sdc_xml([{"v": (0, 4), "sr": (5, 12), "l": (13, 22)}], [{"v": (0, 9)}])},
    )
    f = root / "directions.csv" if target == "csv" else root / "annotations" / "ann" / "subject_row_00.xml"
    f.write_bytes(mutate(f.read_bytes(), ops))
    try:
        load_stata_floor(root)
    except DataDirError:
        pass


def carmen_bytes(nx=3, ny=2):
    cells = np.arange(nx * ny, dtype="<f4") / 10
    grid = np.array([nx, ny], dtype="<i4").tobytes() + np.array([0.1], dtype="<f4").tobytes() + cells.tobytes()
    creator = b"CREATOR   " + b"me" + bytes(8)
    chunk = lambda kind, body: bytes([kind]) + np.array([len(body)], dtype="<i4").tobytes() + body  # noqa: E731
    return b"# comment\n#\n" + CARMEN_MAGIC + chunk(0x20, creator) + chunk(0x01, b"GRIDMAP   " + grid)


def test_carmen_good_bytes():
    g = parse_carmen_map(carmen_bytes())
    assert (g.size_x, g.size_y) == (3, 2) and g.cells[2, 1] == pytest.approx(0.5)


@SETTINGS
@given(ops=OPS)
def test_carmen_reader(ops):
    try:
        parse_carmen_map(mutate(carmen_bytes(), ops))
    except DataDirError:
        pass


TAGS = ["O", "B-GHL1", "I-GHL1", "B-GHR1", "I-GHR1", "B-EDL1", "I-EDL1"]


def random_go(rng, n_poses):
    """A random deterministic go over a few poses: each (action, pose) leads to a pose or fails."""
    table = {}
    for a in ("GHL1", "GHR1", "EDL1"):
        for p in range(n_poses):
            table[a, p] = rng.randrange(n_poses) if rng.random() < 0.6 else None

    def go(action, pose):
        q = table[action, int(pose.place)]
        return None if q is None else Pose(str(q), 0)

    return go


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(1, 4), n_poses=st.integers(1, 5))
def test_decoders_on_random_maps(seed, n, n_poses):
    rng = random.Random(seed)
    nrng = np.random.default_rng(seed)
    go = random_go(rng, n_poses)
    state, trans = nrng.normal(0, 2, (n, len(TAGS))), nrng.normal(0, 2, (len(TAGS), len(TAGS)))
    start = Pose("0", 0)
    legal = []
    for path in itertools.product(range(len(TAGS)), repeat=n):
        tags = [TAGS[i] for i in path]
        end = execute_tags(tags, start, go)
        if end is not None:
            score = state[np.arange(n), list(path)].sum() + trans[list(path[:-1]), list(path[1:])].sum()
            legal.append((score, tuple(tags), end))
    legal.sort(key=lambda x: -x[0])
    got = constrained_viterbi(state, trans, TAGS, start, go, k=3)
    assert [g.tags for g in got] == [t[1] for t in legal[:3]]
    assert all(execute_tags(g.tags, start, go) == g.end for g in got)
    best = constrained_viterbi(state, trans, TAGS, start, go)
    assert best[0].tags == legal[0][1]
    paper = paper_viterbi(state, trans, TAGS, start, go)
    if paper is not None:
        assert paper.score <= best[0].score + 1e-9
    assert best[0].score <= viterbi(state, trans)[1] + 1e-9
    places, mass = end_distribution(state, trans, TAGS, start, go)
    assert sum(places.values()) == pytest.approx(1.0) and 0 < mass <= 1 + 1e-9


def test_sail_heading_outside_the_compass_is_a_data_error(tmp_path):
    """A path pose with heading 9 (a corrupted 90, as hypothesis once produced) names the file and example."""
    m, e = tmp_path / "map-tiny.xml", tmp_path / "ex.xml"
    m.write_bytes(GRID)
    e.write_bytes(EXAMPLES.replace(b"(1, 0, 90)]", b"(1, 0, 9)]"))
    with pytest.raises(DataDirError, match="pose 1 of the path has heading 9") as info:
        read_sail_examples(e, {"tiny": load_sail_map(m)})
    assert info.value.path == str(e) and "1-1" in str(info.value.location_message())
