"""The partial semantic map M = {V, E, O} of the imitation-learning paper (Section III-B, Eq. 4).

M starts with the start place only (Fig. 3, lines 2-4) and grows by perception: each observation adds the
places, edges and objects an environment's perception reports from the robot's pose. *Frontier places* are known
places with at least one neighbour in the full map that is not known yet: the places between explored and
unexplored space. In full-map mode (the Table I ablation) everything is known from the start and there are no
frontiers.

The full graph is never exposed through M: the policy sees :meth:`SemanticMap.known_graph`, the known places
and edges copied into a graph of their own (rebuilt only when M grows).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import networkx as nx

__all__ = ["Observation", "SemanticMap"]


@dataclass(frozen=True)
class Observation:
    """What perception reports from one pose: place ids, edges (as frozensets of two places) and object indices."""

    places: frozenset
    edges: frozenset
    objects: frozenset


@dataclass(eq=False)
class SemanticMap:
    """M = {V, E, O}: the known places, edges and objects, over a full graph the robot cannot see at once.

    Parameters
    ----------
    graph : networkx.Graph
        The environment's full graph (read only).
    start : str
        The start place: M holds it and nothing else until the first observation.

    Examples
    --------
    >>> g = nx.path_graph(["a", "b", "c"])
    >>> m = SemanticMap(g, "a")
    >>> m.frontier()
    ['a']
    >>> m.observe(Observation(frozenset({"a", "b"}), frozenset({frozenset({"a", "b"})}), frozenset()))
    >>> m.frontier()
    ['b']
    """

    graph: nx.Graph
    start: str
    places: set = field(default_factory=set)
    edges: set = field(default_factory=set)
    objects: set = field(default_factory=set)

    def __post_init__(self):
        self.places.add(self.start)
        self.version = 0
        self._known = None
        self._paths: dict = {}
        self.derived: dict = {}  # what consumers compute from M (the path features' view), emptied when M changes

    def observe(self, obs: Observation) -> None:
        """Add what was perceived (Fig. 3, line 10: M <- PERCEIVE_WORLD(M))."""
        if obs.places <= self.places and obs.edges <= self.edges and obs.objects <= self.objects:
            return
        self.places |= obs.places
        self.edges |= {e for e in obs.edges if e <= self.places}
        self.objects |= obs.objects
        self._changed()

    def _changed(self) -> None:
        self.version += 1
        self._known = None
        self._paths = {}
        self.derived = {}

    def shortest_paths(self, source: str) -> dict:
        """``{place: shortest known path from source}`` (by edge length), cached until M changes."""
        paths = self._paths.get(source)
        if paths is None:
            paths = nx.single_source_dijkstra_path(self.known_graph(), source, weight="length")
            self._paths[source] = paths
        return paths

    def know_everything(self, objects: Iterable[int]) -> None:
        """Full-map mode: every place, edge and object known."""
        self.places |= set(self.graph.nodes)
        self.edges |= {frozenset(e) for e in self.graph.edges}
        self.objects |= set(objects)
        self._changed()

    def known_graph(self) -> nx.Graph:
        """The known places and edges (with the full graph's attributes), as a graph of its own."""
        if self._known is None:
            # in sorted order, not the sets' (which follows the process's string hashing): shortest paths of equal
            # length are then broken the same way in every process, so results do not depend on which worker ran
            g = nx.Graph()
            g.add_nodes_from((n, self.graph.nodes[n]) for n in sorted(self.places))
            g.add_edges_from((u, v, self.graph.edges[u, v]) for u, v in sorted(tuple(sorted(e)) for e in self.edges))
            self._known = g
        return self._known

    def frontier(self) -> list[str]:
        """Known places with an unexplored neighbour (a neighbour in the full graph not yet known), sorted."""
        return sorted(p for p in self.places if any(q not in self.places for q in self.graph.adj[p]))

    def key(self) -> tuple:
        """A hashable summary of M (for deduplicating aggregated states)."""
        return (frozenset(self.places), frozenset(self.edges), frozenset(self.objects))
