"""Policy environments: a graph with metric coordinates, named landmarks with positions, perception, the expert's
sub-goals, and the success measure. The only module of ``routekit.follow`` that reads files.

Every environment is a :class:`Environment`: the policy, the rollout and DAgger see nothing else, so a new kind of
floor (the occupancy-grid floors of the next issue) is one more subclass with its own ``perceive``. An environment
holds one map; an :class:`Episode` is one direction on it (start pose, SDCs, the expert's sub-goal per SDC, the
goal).

**office** (``annotations/office``). Landmarks are what the floors hold: every door (named ``"office N door"``),
every hallway intersection (``"hallway intersection"``), corner (``"hallway corner"``) and hall end (``"hall
end"``), and ``"elevators"`` at each place an instruction of the corpus starts from (the instructions say "get
off the elevator"; the floor format has no elevator element, so the start places stand for them -- documented in
docs/following.md). Perception (:meth:`OfficeEnvironment.perceive`) is line of sight along the map geometry: from place
``p`` the robot sees place ``q`` when ``|pq| <= max_range`` (default 25 m) and the shortest graph path from ``p``
to ``q`` stays within ``sight_width`` (default 1.25 m, half a hallway plus the 1 m door offset) of the straight
segment ``pq`` -- i.e. down the straight hallways it stands in, doors included, but not round corners. It sees the
edges between seen places and the landmarks at seen places. Success: the final place is the door of the goal
office. Error: the straight-line distance (metres) from the final place to the goal office's door.

Expert (office): the gold labels executed with ``go`` (:func:`routekit.backend.actions.execute`); the end pose of
each gold chunk is the sub-goal of the chunk's last SDC. A chunk that ``to_sdcs`` splits into ``m > 1`` SDCs gives
its earlier SDCs the chunk's start place (any heading): a chunk is one action of the CRF paper, its earlier SDCs
("walk up the hall" before "make a right") are done at once, and the last SDC, which carries the indicators of the
whole chunk (:meth:`routekit.follow.features.FeatureSpace.active`), performs the action.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np

from routekit.backend.maps import Map, Pose
from routekit.segment.plumbing.errors import ParameterError
from routekit.segment.sdc import Sdc

from .semantic_map import Observation, SemanticMap

__all__ = [
    "Landmark",
    "SubGoal",
    "Episode",
    "Environment",
    "OfficeEnvironment",
    "office_environments",
    "office_episodes",
    "SailEnvironment",
    "sail_environments",
    "SAIL_TASKS",
    "sail_episodes",
    "office_sdc_sequence",
]


@dataclass(frozen=True)
class Landmark:
    """A named object of the world with a position (metres, or grid steps on SAIL) and the place it is seen at."""

    name: str
    x: float
    y: float
    place: str | None = None
    kind: str = "object"


@dataclass(frozen=True)
class SubGoal:
    """Where an SDC (or a whole direction) should end: a place and a heading in degrees, or None when the heading
    does not matter."""

    place: str
    heading: float | None = None

    @classmethod
    def of(cls, pose: Pose) -> SubGoal:
        return cls(pose.place, pose.heading)

    def __str__(self) -> str:
        return self.place if self.heading is None else f"{self.place}@{self.heading:g}"


@dataclass(frozen=True, eq=False)
class Episode:
    """One direction to follow: ``sdcs`` in order; ``subgoals[i]`` (a :class:`SubGoal`) is where the expert ends SDC
    ``i``; ``goal`` is what success is measured against (office: the goal office; SAIL: a :class:`SubGoal`)."""

    id: str
    env: str
    start: Pose
    sdcs: tuple[Sdc, ...]
    subgoals: tuple | None
    goal: object
    text: str = ""
    group: str = ""
    units: tuple[int, ...] = ()
    last_per_unit: bool = False

    def unit_of(self, k: int) -> tuple[list, bool]:
        """The SDCs of SDC ``k``'s unit (chunk or sentence) and whether ``k`` is the unit's last."""
        if not self.units:
            return [self.sdcs[k]], True
        u = self.units[k]
        members = [j for j, v in enumerate(self.units) if v == u]
        return [self.sdcs[j] for j in members], k == members[-1]


class Environment:
    """The interface every environment implements (see the module docstring).

    Attributes
    ----------
    name : str
    graph : networkx.Graph
        Full graph; node attributes ``x``, ``y``; edge attribute ``length``.
    landmarks : tuple of Landmark
    scale : float
        Distance unit of the features (metres or steps per feature unit).
    heading_step : float or None
        None when turning in place may face any neighbour (office); 90 on a grid (SAIL: turn actions face the
        four headings).
    """

    name: str
    graph: nx.Graph
    landmarks: tuple[Landmark, ...]
    scale: float = 10.0
    heading_step: float | None = None

    def _setup(self) -> None:
        nodes = list(self.graph.nodes)
        self.index = {n: i for i, n in enumerate(nodes)}
        self.nodes = nodes
        self.xy = np.array([[self.graph.nodes[n]["x"], self.graph.nodes[n]["y"]] for n in nodes], dtype=float)
        self.landmark_xy = np.array([[o.x, o.y] for o in self.landmarks], dtype=float).reshape(-1, 2)
        self._perceived: dict = {}
        self.cache: dict = {}

    def __getstate__(self) -> dict:
        # an environment travels to parallel tasks without its feature caches: they hold what recomputation gives,
        # so a task rebuilds them where it runs instead of receiving every cached path of the sender
        state = self.__dict__.copy()
        state["cache"] = {}
        return state

    # -- geometry ---------------------------------------------------------------------------------------------
    def position(self, place: str) -> np.ndarray:
        return self.xy[self.index[place]]

    def heading_to(self, a: str, b: str) -> float:
        d = self.position(b) - self.position(a)
        return math.degrees(math.atan2(d[1], d[0])) % 360.0

    @property
    def _dist(self) -> np.ndarray:
        """All-pairs shortest-path lengths of the full graph, computed on first use (Floyd-Warshall: seconds on a
        floor of a thousand nodes, which a decode of a typed sentence never needs)."""
        d = self.__dict__.get("_dist_matrix")
        if d is None:
            d = self.__dict__["_dist_matrix"] = nx.floyd_warshall_numpy(
                self.graph, nodelist=self.nodes, weight="length"
            )
        return d

    def distance(self, a: str, b: str) -> float:
        """Shortest-path length between two places in the full graph (the expert's privileged knowledge)."""
        return float(self._dist[self.index[a], self.index[b]])

    # -- perception and actions ---------------------------------------------------------------------------------
    def perceive(self, pose: Pose) -> Observation:  # pragma: no cover - abstract
        raise NotImplementedError

    def is_target(self, place: str, smap: SemanticMap | None = None) -> bool:
        """May a path action end at this known place (besides frontier places)? ``smap``: judged on what the
        semantic map holds (an unknown-map follower's view); None: on the full map."""
        return True

    def observed_crossings(self, smap: SemanticMap) -> frozenset | None:
        """The places the path features count side branches at, judged on ``smap`` (None: every place)."""
        return None

    def observed_door_xy(self, smap: SemanticMap) -> dict | None:
        """``{place: door object positions}`` of the doors ``smap`` holds (None: the floor has no door objects)."""
        return None

    def turn_headings(self, pose: Pose) -> list[float]:
        """Headings a turn-in-place action may face from ``pose`` (never the current one)."""
        if self.heading_step is None:
            hs = self._edge_headings(pose.place)
        else:
            hs = {(pose.heading + k * self.heading_step) % 360.0 for k in range(1, int(round(360 / self.heading_step)))}
        return sorted(h for h in hs if abs((h - pose.heading + 180) % 360 - 180) > 1e-6)

    def start_headings(self, place: str) -> list[float]:
        """Headings to try at ``place`` when a direction does not give the start heading: on a grid every grid
        heading (0, 90, 180, 270 on SAIL), else the headings towards the place's neighbours -- the headings a
        training start faces (along the expert's first edge) and a turn in place can reach, never an angle that no
        edge has."""
        if self.heading_step is not None:
            return [k * self.heading_step for k in range(int(round(360 / self.heading_step)))]
        return sorted(self._edge_headings(place)) or [0.0]

    def _edge_headings(self, place: str) -> set[float]:
        """Headings (degrees) from ``place`` towards each of its neighbours."""
        return {round(self.heading_to(place, n), 6) % 360.0 for n in self.graph.adj[place]}

    def new_map(self, start: Pose, *, full_map: bool = False) -> SemanticMap:
        m = SemanticMap(self.graph, start.place)
        if full_map:
            m.know_everything(range(len(self.landmarks)))
        return m

    # -- measures ---------------------------------------------------------------------------------------------
    def success(self, episode: Episode, pose: Pose) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError

    def error(self, episode: Episode, pose: Pose) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def goal_places(self, episode: Episode) -> list[str]:  # pragma: no cover - abstract
        raise NotImplementedError


def _sight(graph: nx.Graph, xy: dict, p: str, max_range: float, width: float) -> set[str]:
    """Places seen from ``p``: within range, reached by a shortest path hugging the straight segment from ``p``."""
    lengths, paths = nx.single_source_dijkstra(graph, p, cutoff=max_range + 2 * width, weight="length")
    a = xy[p]
    seen = {p}
    for q, path in paths.items():
        b = xy[q]
        d = b - a
        span = float(np.hypot(*d))
        if q == p or span > max_range:
            continue
        pts = np.array([xy[n] for n in path])
        t = np.clip(((pts - a) @ d) / (span * span), 0.0, 1.0)
        off = np.hypot(*(pts - (a + t[:, None] * d)).T)
        if off.max() <= width and lengths[q] <= span + width:
            seen.add(q)
    return seen


class OfficeEnvironment(Environment):
    """One office floor (see the module docstring for landmarks, perception and measures).

    Parameters
    ----------
    floor : routekit.backend.maps.Map
    elevator_places : sequence of str
        Places that hold the elevators (the corpus's start places on this floor).
    max_range : float, default 25.0
        Maximum sight distance, metres.
    sight_width : float, default 1.25
        How far (metres) the seen path may stray from the line of sight.
    """

    scale = 10.0
    heading_step = None

    def __init__(
        self, floor: Map, *, elevator_places: Sequence[str] = (), max_range: float = 25.0, sight_width: float = 1.25
    ):
        self.floor = floor
        self.name = floor.name
        self.graph = floor.graph
        self.max_range = max_range
        self.sight_width = sight_width
        names = {"intersection": "hallway intersection", "corner": "hallway corner", "hall_end": "hall end"}
        marks = []
        for n, d in floor.graph.nodes(data=True):
            if d.get("kind") == "door":
                marks.append(Landmark(f"office {d['office']} door", d["x"], d["y"], n, "door"))
            elif d.get("kind") in names:
                marks.append(Landmark(names[d["kind"]], d["x"], d["y"], n, d["kind"]))
        for n in sorted(set(elevator_places)):
            d = floor.graph.nodes[n]
            marks.append(Landmark("elevators", d["x"], d["y"], n, "elevators"))
        self.landmarks = tuple(marks)
        self._at_place: dict[str, list[int]] = {}
        for i, o in enumerate(self.landmarks):
            self._at_place.setdefault(o.place, []).append(i)
        self._setup()

    def perceive(self, pose: Pose) -> Observation:
        obs = self._perceived.get(pose.place)
        if obs is None:
            xy = {n: self.xy[i] for n, i in self.index.items()}
            seen = _sight(self.graph, xy, pose.place, self.max_range, self.sight_width)
            edges = frozenset(frozenset((u, v)) for u in seen for v in self.graph.adj[u] if v in seen)
            objs = frozenset(i for p in seen for i in self._at_place.get(p, ()))
            obs = Observation(frozenset(seen), edges, objs)
            self._perceived[pose.place] = obs
        return obs

    def is_target(self, place: str, smap: SemanticMap | None = None) -> bool:
        # junctions are pass-through points where a door branches off; the door itself is the target (a kind of
        # the floor file's place, which perception of the place itself tells)
        return self.graph.nodes[place].get("kind") != "junction"

    def goal_places(self, episode: Episode) -> list[str]:
        return [n for n, o in self.floor.doors().items() if o == episode.goal]

    def success(self, episode: Episode, pose: Pose) -> bool:
        return self.floor.office_of(pose.place) == episode.goal

    def error(self, episode: Episode, pose: Pose) -> float:
        goals = self.goal_places(episode)
        here = self.position(pose.place)
        return float(min(np.hypot(*(self.position(g) - here)) for g in goals)) if goals else float("nan")


def office_sdc_sequence(tokens: Sequence[str], action_chunks) -> tuple[list[Sdc], list[int]]:
    """SDCs of the chunks (``to_sdcs`` chunk by chunk) and, for each SDC, the index of the chunk it came from."""
    from routekit.segment.sdc import to_sdcs

    sdcs, owner = [], []
    for k, c in enumerate(action_chunks):
        part = to_sdcs(tokens, [c])
        sdcs.extend(part)
        owner.extend([k] * len(part))
    return sdcs, owner


def _gold_subgoals(inst, floor: Map, owner: Sequence[int]) -> tuple | None:
    from routekit.backend.actions import execute_sequence
    from routekit.backend.gold_paths import start_pose
    from routekit.segment.labels import chunk_labels

    moves, failed = execute_sequence(chunk_labels(inst.labels), start_pose(inst), floor)
    if failed is not None:
        return None
    out = []
    for i, k in enumerate(owner):
        m = sum(1 for o in owner if o == k)
        j = sum(1 for o in owner[:i] if o == k)
        move = moves[k]
        if j == m - 1:
            out.append(SubGoal.of(move.end))
            continue
        out.append(SubGoal(move.start.place))
    return tuple(out)


def office_environments(corpus_dir=None, instructions=None, **params) -> dict[str, OfficeEnvironment]:
    """One :class:`OfficeEnvironment` per floor of an office corpus (default: the embedded one)."""
    from routekit.backend.cli import default_corpus, maps_dir_for
    from routekit.backend.gold_paths import maps_for
    from routekit.segment.corpus import read_corpus

    corpus_dir = corpus_dir or default_corpus()
    if instructions is None:
        instructions = read_corpus(corpus_dir)
    maps = maps_for(instructions, maps_dir_for(corpus_dir, None))
    starts: dict[str, set] = {}
    for inst in instructions:
        starts.setdefault(inst.map, set()).add(inst.start[0])
    return {
        name: OfficeEnvironment(floor, elevator_places=sorted(starts.get(name, ())), **params)
        for name, floor in maps.items()
    }


def office_episodes(instructions, envs: dict[str, OfficeEnvironment], *, tagger=None) -> list[Episode]:
    """Episodes of office instructions. ``tagger`` (a fitted chunker with ``predict``) supplies the chunks; None
    uses the gold chunks (training, and the oracle row). Expert sub-goals come from the gold chunks and exist only
    when SDCs come from them (the expert labels training episodes)."""
    from routekit.segment.labels import chunks

    if tagger is not None:
        predicted = tagger.predict([i.sequence() for i in instructions])
    out = []
    for n, inst in enumerate(instructions):
        tags = inst.labels if tagger is None else predicted[n]
        sdcs, owner = office_sdc_sequence(inst.tokens, chunks(tags))
        env = envs[inst.map]
        subgoals = _gold_subgoals(inst, env.floor, owner) if tagger is None else None
        out.append(
            Episode(
                inst.id,
                inst.map,
                Pose(inst.start[0], inst.start[1]),
                tuple(sdcs),
                subgoals,
                inst.goal,
                inst.text or " ".join(inst.tokens),
                inst.map,
                tuple(owner),
            )
        )
    return out


# ---------------------------------------------------------------------------------------------------------------
# SAIL


_SAIL_NAMES = {"hatrack": "hat rack", "barstool": "bar stool"}
_SAIL_WALLS = {"fish": "fish painting", "butterfly": "butterfly painting", "tower": "eiffel tower painting"}


class SailEnvironment(Environment):
    """One SAIL grid map (MacMahon et al. 2006) as a policy environment.

    Landmarks: each place's object (``"sofa"``, ``"hat rack"``, ...); each edge's floor pattern (``"blue floor"``,
    at the edge's midpoint) and wall painting (``"fish painting"``, ``"butterfly painting"``, ``"eiffel tower
    painting"``). Perception (:meth:`perceive`) is what a follower sees down the hallway it faces: the places
    straight ahead along consecutive edges in the facing direction, up to ``max_range`` steps (default 8, the
    longest hallway run in the corpus), plus the places one step away in every direction (the openings where it
    stands); the edges among those, the objects at those places and the patterns and paintings on those edges.
    The robot has a heading: turn-in-place actions face each of the three other grid headings (see
    :mod:`routekit.follow.actions`). Distances are grid steps (feature unit 5 steps).

    Success: single sentences need the final pose (place and heading) to equal the path's last pose; paragraphs
    the place only (the SAIL notes' protocol). Error: straight-line distance in grid steps to the goal place.
    """

    scale = 5.0
    heading_step = 90.0

    def __init__(self, floor: Map, *, max_range: int = 8):
        self.floor = floor
        self.name = floor.name
        self.graph = floor.graph
        self.max_range = max_range
        marks, self._edge_marks = [], {}
        for n, d in floor.graph.nodes(data=True):
            for item in d.get("objects", ()):
                marks.append(Landmark(_SAIL_NAMES.get(item, item), d["x"], d["y"], n, "object"))
        for u, v, d in floor.graph.edges(data=True):
            mx = (floor.graph.nodes[u]["x"] + floor.graph.nodes[v]["x"]) / 2
            my = (floor.graph.nodes[u]["y"] + floor.graph.nodes[v]["y"]) / 2
            key = frozenset((u, v))
            if d.get("floor") and d["floor"] != "none":
                self._edge_marks.setdefault(key, []).append(len(marks))
                marks.append(Landmark(f"{d['floor']} floor", mx, my, None, "floor"))
            if d.get("wall") and d["wall"] != "none":
                self._edge_marks.setdefault(key, []).append(len(marks))
                marks.append(Landmark(_SAIL_WALLS.get(d["wall"], f"{d['wall']} painting"), mx, my, None, "wall"))
        self.landmarks = tuple(marks)
        self._at_place: dict[str, list[int]] = {}
        for i, o in enumerate(self.landmarks):
            if o.place is not None:
                self._at_place.setdefault(o.place, []).append(i)
        self._setup()

    def perceive(self, pose: Pose) -> Observation:
        key = (pose.place, round(pose.heading) % 360)
        obs = self._perceived.get(key)
        if obs is None:
            from routekit.backend.sail import forward

            seen = {pose.place} | set(self.graph.adj[pose.place])
            edges = {frozenset((pose.place, n)) for n in self.graph.adj[pose.place]}
            p = Pose(pose.place, key[1])
            for _ in range(self.max_range):
                q = forward(self.floor, p)
                if q is None:
                    break
                seen.add(q.place)
                edges.add(frozenset((p.place, q.place)))
                p = q
            objs = {i for n in seen for i in self._at_place.get(n, ())}
            objs |= {i for e in edges for i in self._edge_marks.get(e, ())}
            obs = Observation(frozenset(seen), frozenset(edges), frozenset(objs))
            self._perceived[key] = obs
        return obs

    def success(self, episode: Episode, pose: Pose) -> bool:
        goal = episode.goal
        if pose.place != goal.place:
            return False
        return goal.heading is None or abs((pose.heading - goal.heading + 180) % 360 - 180) < 1.0

    def error(self, episode: Episode, pose: Pose) -> float:
        return float(np.hypot(*(self.position(pose.place) - self.position(episode.goal.place))))

    def goal_places(self, episode: Episode) -> list[str]:
        return [episode.goal.place]


def sail_environments(data_dir, **params) -> dict[str, SailEnvironment]:
    """The three SAIL maps of a data directory as environments."""
    from routekit.backend.sail import load_sail_maps

    return {name: SailEnvironment(floor, **params) for name, floor in load_sail_maps(data_dir).items()}


def _sail_goal(path, *, heading: bool) -> Pose:
    from routekit.backend.sail import sail_pose

    x, y, h = path[-1]
    if heading and h != -1:
        return SubGoal.of(sail_pose(x, y, h))
    return SubGoal(f"{x},{y}")


SAIL_TASKS = ("single", "paragraph")
"""The SAIL tasks :func:`sail_episodes` builds: single sentences, or paragraphs."""


def sail_episodes(data_dir, envs: dict, tagger, *, task: str = "single", maps=None) -> list[Episode]:
    """SAIL episodes with SDCs from ``tagger`` (an :class:`routekit.segment.sdc_tagger.SdcTagger`).

    ``single``: one episode per sentence; its SDCs form one unit whose last SDC ends at the path's last pose (the
    human follower's path cut at sentence boundaries; the sentence's earlier SDCs end where they start). The start
    pose is the path's first pose with a known heading for the expert; a start heading -1 is kept as 0 in
    ``start`` and flagged in ``group`` as ``"heading-unknown"`` (evaluation tries the four headings).
    ``paragraph``: one episode per paragraph P of the data's own segmentation, its sentences P-1, P-2, ... in
    order, one unit per sentence with that sentence's end as sub-goal; success on the place only. A paragraph
    with no sentences is kept with no SDCs (it scores as standing still). Each sentence's
    last SDC is marked ``last_sdc`` as in the single sentences the policy was trained on (``last_per_unit``).
    A task not in :data:`SAIL_TASKS` raises :class:`~routekit.segment.plumbing.errors.ParameterError` before
    anything is read.
    """
    from pathlib import Path

    from routekit.backend.sail import read_sail_examples

    if task not in SAIL_TASKS:
        raise ParameterError(f"unknown SAIL task {task!r} (expected one of {', '.join(SAIL_TASKS)})")
    data_dir = Path(data_dir)
    floors = {n: e.floor for n, e in envs.items()}
    singles = read_sail_examples(data_dir / "SingleSentence.xml", floors)
    if maps is not None:
        singles = [s for s in singles if s.map in maps]
    sdcs_of = dict(zip((s.id for s in singles), tagger.predict([list(s.tokens) for s in singles])))
    if task == "single":
        return [_sentence_episode(s, tuple(sdcs_of[s.id])) for s in singles]
    by_par: dict[str, list] = {}
    for s in singles:
        p, _, k = s.id.rpartition("-")
        by_par.setdefault(p, []).append((int(k), s))
    paragraphs = read_sail_examples(data_dir / "Paragraph.xml", floors)
    # a paragraph without single sentences (4 in the corpus) stays, with no SDCs: the follower stays at its
    # start, as `routekit sail eval` counts it (never dropped from the denominator)
    return [
        _paragraph_episode(par, [s for _, s in sorted(by_par.get(par.id, []), key=lambda kv: kv[0])], sdcs_of)
        for par in paragraphs
        if maps is None or par.map in maps
    ]


def _sail_start(path) -> tuple[Pose, str]:
    """A SAIL path's start pose and its ``group`` flag: the first pose, or where its heading is -1 (unknown), the
    first known heading (:func:`routekit.backend.sail.known_start`; heading 0 when none is), flagged
    ``"heading-unknown"``."""
    from routekit.backend.sail import known_start, sail_pose

    x, y, h = path[0]
    if h != -1:
        return sail_pose(x, y, h), ""
    try:
        return known_start(path), "heading-unknown"
    except ValueError:
        return sail_pose(x, y, 0), "heading-unknown"


def _sentence_episode(s, sdcs: tuple) -> Episode:
    """The episode of one single sentence with its SDCs (:func:`sail_episodes`, ``single``)."""
    start, flag = _sail_start(s.path)
    goal = _sail_goal(s.path, heading=True)
    return Episode(
        s.id,
        s.map,
        start,
        sdcs,
        tuple(goal for _ in sdcs) and tuple([SubGoal(start.place)] * (len(sdcs) - 1) + [goal]),
        goal,
        s.text,
        flag,
        tuple([0] * len(sdcs)),
    )


def _paragraph_episode(par, sents: Sequence, sdcs_of: dict) -> Episode:
    """The episode of one paragraph from its sentences in order (:func:`sail_episodes`, ``paragraph``): one unit
    per sentence, the sentence's end its last SDC's sub-goal."""
    sdcs, subgoals, units = [], [], []
    for u, s in enumerate(sents):
        part = list(sdcs_of[s.id])
        st, _ = _sail_start(s.path)
        sdcs += part
        subgoals += [SubGoal(st.place)] * (len(part) - 1) + [_sail_goal(s.path, heading=True)][: len(part)]
        units += [u] * len(part)
    start, flag = _sail_start(par.path)
    return Episode(
        par.id,
        par.map,
        start,
        tuple(sdcs),
        tuple(subgoals),
        _sail_goal(par.path, heading=False),
        par.text,
        flag,
        tuple(units),
        last_per_unit=True,
    )
