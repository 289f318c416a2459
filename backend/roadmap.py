"""A roadmap over an occupancy grid's free space, and line of sight on the grid.

The roadmap follows the skeleton (medial axis) of free space: free cells are thinned to a one-cell-wide skeleton
(scikit-image), whose pixels form an 8-connected graph; a node goes at every junction (a cluster of skeleton
pixels with three or more branches), every end, and every ``spacing`` metres along each branch; consecutive nodes
of a branch are joined where the straight segment between them crosses only free cells (a branch that bends
between two nodes gets a node at its middle until every segment is straight and free). Spurs (end branches
shorter than ``min_spur``) are pruned, and nodes closer than ``min_edge`` merged. Node ``kind`` is ``junction``, ``end`` or ``waypoint`` by final degree.

Cells are indexed ``[x, y]`` as in :class:`~routekit.backend.occupancy.OccupancyGrid`; cell ``(i, j)`` lies at
``(i * resolution, j * resolution)`` metres.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np

__all__ = ["FREE_BELOW", "free_space", "skeleton_roadmap", "segment_free", "line_cells", "visible_points"]

FREE_BELOW = 0.09
"""Cells with occupancy probability below this are free; unknown (-1) and the rest block (the original's rule)."""

_OFFSETS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


def free_space(cells: np.ndarray, *, free_below: float = FREE_BELOW, min_area_cells: int = 100) -> np.ndarray:
    """Boolean ``[x, y]`` mask of traversable cells: known, occupancy below ``free_below``, median-filtered (3 x 3)
    so that single-cell specks of free space vanish (never adds free cells), and free regions smaller than
    ``min_area_cells`` (8-connected) dropped.

    Examples
    --------
    >>> cells = np.ones((12, 12)); cells[1:11, 1:11] = 0.0; cells[5, 5] = -1
    >>> int(free_space(cells, min_area_cells=10).sum())  # 100 free cells, less the unknown one and 4 corners
    95
    """
    from scipy import ndimage

    free = (cells >= 0) & (cells < free_below)
    free &= ndimage.median_filter(free.astype(np.uint8), size=3, mode="constant").astype(bool)
    labels, n = ndimage.label(free, structure=np.ones((3, 3)))
    if n:
        sizes = np.bincount(labels.ravel())
        keep = sizes >= min_area_cells
        keep[0] = False
        free = keep[labels]
    return free


def line_cells(a, b) -> tuple[np.ndarray, np.ndarray]:
    """Cells of the Bresenham line from cell ``a`` to cell ``b`` (both included), as ``(xs, ys)``."""
    from skimage.draw import line

    return line(int(a[0]), int(a[1]), int(b[0]), int(b[1]))


def segment_free(free: np.ndarray, a, b) -> bool:
    """Whether every cell of the straight segment from cell ``a`` to cell ``b`` is free.

    Examples
    --------
    >>> free = np.ones((5, 5), bool); free[2, 1:4] = False
    >>> segment_free(free, (0, 2), (4, 2)), segment_free(free, (0, 0), (4, 0))
    (False, True)
    """
    xs, ys = line_cells(a, b)
    inside = (xs >= 0) & (ys >= 0) & (xs < free.shape[0]) & (ys < free.shape[1])
    return bool(inside.all() and free[xs, ys].all())


def visible_points(blocked: np.ndarray, origin, targets: np.ndarray, *, max_cells: float) -> np.ndarray:
    """Which target cells a ray from ``origin`` reaches: within ``max_cells`` and crossing no blocked cell.

    The target cell itself may be blocked (objects sit on walls); every cell before it must be clear.

    Parameters
    ----------
    blocked : ndarray of bool, ``[x, y]``
        Cells that stop a ray (occupied or unknown).
    origin : (int, int)
        Viewpoint cell.
    targets : ndarray, shape (n, 2)
        Target cells (e.g. the vertices of the objects' polygons).
    max_cells : float
        Range, in cells.

    Examples
    --------
    >>> blocked = np.zeros((9, 9), bool); blocked[4, :] = True; blocked[4, 4] = False  # a wall with a doorway
    >>> visible_points(blocked, (1, 4), np.array([[7, 4], [7, 1], [4, 1]]), max_cells=10).tolist()
    [True, False, True]
    """
    targets = np.asarray(targets, dtype=np.int64).reshape(-1, 2)
    out = np.zeros(len(targets), dtype=bool)
    ox, oy = int(origin[0]), int(origin[1])
    near = np.hypot(targets[:, 0] - ox, targets[:, 1] - oy) <= max_cells
    for k in np.flatnonzero(near):
        xs, ys = line_cells((ox, oy), targets[k])
        xs, ys = xs[:-1], ys[:-1]
        inside = (xs >= 0) & (ys >= 0) & (xs < blocked.shape[0]) & (ys < blocked.shape[1])
        out[k] = bool(inside.all() and not blocked[xs, ys].any())
    return out


def _skeleton_graph(skeleton: np.ndarray) -> nx.Graph:
    """8-connected graph of skeleton pixels, without the diagonal links that close a triangle with an orthogonal
    pair (those make every staircase pixel look like a junction)."""
    pixels = np.argwhere(skeleton)
    index = -np.ones(skeleton.shape, dtype=np.int64)
    index[pixels[:, 0], pixels[:, 1]] = np.arange(len(pixels))
    padded = np.pad(index, 1, constant_values=-1)
    g = nx.Graph()
    g.add_nodes_from(range(len(pixels)))
    for dx, dy in _OFFSETS:
        nb = padded[pixels[:, 0] + 1 + dx, pixels[:, 1] + 1 + dy]
        ok = nb > np.arange(len(pixels))
        if dx and dy:  # diagonal: skip when an orthogonal path of two skeleton steps exists
            via_x = padded[pixels[:, 0] + 1 + dx, pixels[:, 1] + 1]
            via_y = padded[pixels[:, 0] + 1, pixels[:, 1] + 1 + dy]
            ok &= (via_x < 0) & (via_y < 0)
        src = np.flatnonzero(ok)
        g.add_edges_from(zip(src.tolist(), nb[src].tolist()))
    g.graph["pixels"] = pixels
    return g


def _trace_branches(g: nx.Graph) -> tuple[dict[int, int], list[list[int]]]:
    """Group key pixels (degree != 2) into nodes (adjacent junction pixels form one), and trace the pixel chains
    between them. Returns ``{pixel: node}`` for key pixels and the chains (each from one key pixel to another)."""
    degree = dict(g.degree())
    key = {p for p, d in degree.items() if d != 2}
    # a skeleton loop with no junction or end: make one of its pixels a key pixel
    for comp in nx.connected_components(g):
        if not comp & key:
            key.add(min(comp))
    junction = g.subgraph(p for p in key if degree[p] >= 3)
    groups = sorted(nx.connected_components(junction), key=min)
    groups += [{p} for p in sorted(key) if degree[p] < 3]
    node_of = {p: n for n, group in enumerate(groups) for p in group}
    chains, used = [], set()
    for start in sorted(key):
        for first in sorted(g[start]):
            if (start, first) in used or (first in node_of and node_of[first] == node_of[start] and first != start):
                continue
            chain = [start, first]
            used.add((start, first))
            while chain[-1] not in key:
                prev, here = chain[-2], chain[-1]
                nxt = next(q for q in g[here] if q != prev)
                chain.append(nxt)
            used.add((chain[-1], chain[-2]))
            chains.append(chain)
    return node_of, chains


def _chain_lengths(pixels: np.ndarray) -> np.ndarray:
    steps = np.hypot(*np.diff(pixels, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _merge_close_nodes(road: nx.Graph, free: np.ndarray, min_cells: float) -> nx.Graph:
    """Contract edges shorter than ``min_cells`` (the rings a skeleton draws round small specks), shortest first,
    when every edge of the merged node stays straight and free; node ids are then renumbered ``0..n-1``."""

    def cells_apart(u, v):
        (a, b), (c, d) = road.nodes[u]["cell"], road.nodes[v]["cell"]
        return math.hypot(a - c, b - d)

    for u, v in sorted(road.edges, key=lambda e: (cells_apart(*e), e)):
        if u not in road or v not in road or not road.has_edge(u, v) or cells_apart(u, v) >= min_cells:
            continue
        keep, drop = (u, v) if road.degree(u) >= road.degree(v) else (v, u)
        cell = road.nodes[keep]["cell"]
        others = [w for w in road[drop] if w != keep]
        if all(segment_free(free, cell, road.nodes[w]["cell"]) for w in others):
            road.add_edges_from((keep, w) for w in others)
            road.remove_node(drop)
    return nx.convert_node_labels_to_integers(road, ordering="sorted")


def skeleton_roadmap(
    free: np.ndarray, resolution: float, *, spacing: float = 1.5, min_spur: float = 1.0, min_edge: float = 0.5
) -> nx.Graph:
    """The roadmap graph of a free-space mask (see the module docstring).

    Parameters
    ----------
    free : ndarray of bool, ``[x, y]``
        Traversable cells (:func:`free_space`).
    resolution : float
        Metres per cell.
    spacing : float
        Target distance between consecutive nodes along a branch, metres (1-2 m).
    min_spur : float
        End branches shorter than this (metres) are pruned.
    min_edge : float
        Nodes closer than this (metres) along an edge are merged where the merged node's edges stay free.

    Returns
    -------
    networkx.Graph
        Nodes ``0..n-1`` with ``cell`` (i, j), ``x``, ``y`` (metres) and ``kind``; edges with ``length`` (metres)
        and ``kind="roadmap"``.

    Examples
    --------
    An L-shaped corridor 1 m wide, 10 m and 6 m long, at 0.1 m per cell:

    >>> free = np.zeros((120, 80), bool); free[5:105, 5:15] = True; free[95:105, 5:65] = True
    >>> g = skeleton_roadmap(free, 0.1)
    >>> nx.is_connected(g), sorted(k for _, k in g.nodes(data="kind")).count("end")
    (True, 2)
    """
    from skimage.morphology import skeletonize

    sk = _skeleton_graph(skeletonize(free))
    pixels = sk.graph["pixels"]
    node_of, chains = _trace_branches(sk)
    degree = dict(sk.degree())
    if min_spur > 0:
        chains = _prune_spurs(chains, degree, pixels, resolution, min_spur)
    road = nx.Graph()
    group_node = _key_nodes(road, node_of, chains, degree, pixels)
    for chain in chains:
        _add_branch(road, free, chain, group_node, node_of, pixels, resolution, spacing)
    if min_edge > 0:
        road = _merge_close_nodes(road, free, min_edge / resolution)
    _finish(road, resolution)
    return road


def _prune_spurs(
    chains: list[list[int]], degree: dict, pixels: np.ndarray, resolution: float, min_spur: float
) -> list[list[int]]:
    """The chains without the spurs: branches from an end pixel to a junction, shorter than ``min_spur`` metres."""
    kept = []
    for chain in chains:
        ends = degree[chain[0]], degree[chain[-1]]
        length = _chain_lengths(pixels[chain])[-1] * resolution
        if length < min_spur and min(ends) <= 1 and max(ends) >= 3:
            continue
        kept.append(chain)
    return kept


def _add_node(road: nx.Graph, cell) -> int:
    """Add a node at ``cell`` (numbered in order of addition); its id."""
    n = len(road)
    road.add_node(n, cell=(int(cell[0]), int(cell[1])))
    return n


def _key_nodes(road: nx.Graph, node_of: dict, chains: list[list[int]], degree: dict, pixels: np.ndarray) -> dict:
    """One node per key-pixel group that a chain ends in (and per isolated pixel), at the group's pixel nearest its
    mean: ``{group: node}``."""
    used = {node_of[c[0]] for c in chains} | {node_of[c[-1]] for c in chains}
    used |= {node_of[p] for p, d in degree.items() if d == 0}  # isolated pixels: a node each
    members_of: dict[int, list[int]] = {}
    for p, group in node_of.items():
        members_of.setdefault(group, []).append(p)
    group_node: dict[int, int] = {}
    for group in sorted(used):
        members = sorted(members_of[group])
        pts = pixels[members]
        best = members[int(np.argmin(np.hypot(*(pts - pts.mean(axis=0)).T)))]
        group_node[group] = _add_node(road, pixels[best])
    return group_node


def _link(road: nx.Graph, free: np.ndarray, a: int, b: int, chain_pixels: np.ndarray) -> None:
    """Join nodes a and b, whose chain is ``chain_pixels``; split the chain until each segment is free."""
    ca, cb = road.nodes[a]["cell"], road.nodes[b]["cell"]
    if len(chain_pixels) <= 2 or segment_free(free, ca, cb):
        if a != b:
            road.add_edge(a, b)
        return
    mid = len(chain_pixels) // 2
    m = _add_node(road, chain_pixels[mid])
    _link(road, free, a, m, chain_pixels[: mid + 1])
    _link(road, free, m, b, chain_pixels[mid:])


def _add_branch(
    road: nx.Graph,
    free: np.ndarray,
    chain: list[int],
    group_node: dict,
    node_of: dict,
    pixels: np.ndarray,
    resolution: float,
    spacing: float,
) -> None:
    """One branch: nodes about every ``spacing`` metres along its chain (at least two inside a loop), each pair of
    consecutive nodes linked (:func:`_link`)."""
    a, b = group_node[node_of[chain[0]]], group_node[node_of[chain[-1]]]
    pts = np.vstack([[road.nodes[a]["cell"]], pixels[chain[1:-1]], [road.nodes[b]["cell"]]])
    arc = _chain_lengths(pts) * resolution
    parts = max(1, int(round(arc[-1] / spacing)))
    if a == b:
        parts = max(parts, 3)  # a loop needs intermediate nodes to be a cycle
    cuts = [int(np.argmin(np.abs(arc - arc[-1] * k / parts))) for k in range(1, parts)]
    cuts = sorted(set(c for c in cuts if 0 < c < len(pts) - 1))
    nodes = [a] + [_add_node(road, pts[c]) for c in cuts] + [b]
    bounds = [0] + cuts + [len(pts) - 1]
    for (u, v), (i, j) in zip(zip(nodes, nodes[1:]), zip(bounds, bounds[1:])):
        _link(road, free, u, v, pts[i : j + 1])


def _finish(road: nx.Graph, resolution: float) -> None:
    """Positions in metres, edge lengths and kinds, and node kinds by final degree."""
    for n, cell in road.nodes(data="cell"):
        road.nodes[n]["x"] = cell[0] * resolution
        road.nodes[n]["y"] = cell[1] * resolution
    for u, v in road.edges:
        road.edges[u, v]["kind"] = "roadmap"
        road.edges[u, v]["length"] = math.hypot(
            road.nodes[u]["x"] - road.nodes[v]["x"], road.nodes[u]["y"] - road.nodes[v]["y"]
        )
    for n, d in road.degree():
        road.nodes[n]["kind"] = "junction" if d >= 3 else "end" if d <= 1 else "waypoint"
