"""The roadmap of a Stata-style floor's occupancy grid (:func:`routekit.backend.roadmap.skeleton_roadmap`), cached on
disk.

The roadmap is built once per map and parameters and cached on disk (``<cache>/stata-roadmaps/``, see
:func:`routekit.segment.plumbing.disk_cache.cache_root`), keyed by content only: the occupancy map's bytes (SHA-256),
the roadmap parameters and the source of the code that builds it (:mod:`routekit.backend.roadmap`). Where the floor
directory lies does not enter the key, so two copies of a floor share one entry, and a checkout whose roadmap code
differs never reads another's roadmap. ``info["cached"]`` is true only when this call read the roadmap from the cache,
false when it built it.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from pathlib import Path

import networkx as nx
import numpy as np

from routekit.segment.plumbing.atomic_write import atomic_write_text
from routekit.segment.plumbing.disk_cache import cache_root

from ..occupancy import OccupancyGrid
from ..roadmap import FREE_BELOW, free_space, skeleton_roadmap

__all__ = ["ROADMAP_SCHEMA", "cached_roadmap"]


ROADMAP_SCHEMA = "routekit-roadmap/1"


def _roadmap_params(spacing: float, min_spur: float, min_edge: float, free_below: float, min_area: float) -> dict:
    return {
        "spacing": spacing,
        "min_spur": min_spur,
        "min_edge": min_edge,
        "free_below": free_below,
        "min_area": min_area,
    }


def _builder_digest() -> str:
    """SHA-256 of the source that turns an occupancy grid into a roadmap (:mod:`routekit.backend.roadmap`)."""
    from routekit.backend import roadmap

    return hashlib.sha256(Path(roadmap.__file__).read_bytes()).hexdigest()


def cached_roadmap(
    map_file,
    grid: OccupancyGrid,
    *,
    spacing: float = 1.5,
    min_spur: float = 1.0,
    min_edge: float = 0.5,
    free_below: float = FREE_BELOW,
    min_area: float = 1.0,
    use_cache: bool = True,
) -> tuple[nx.Graph, np.ndarray, dict]:
    """The roadmap of ``grid`` (read from ``map_file``), from the disk cache when it is current.

    Returns ``(graph, free mask, info)`` where ``info`` has ``cache_file``, ``cached`` (bool) and
    ``build_seconds`` (free-space mask and roadmap, in the build that produced the graph).
    """
    map_file = Path(map_file).resolve()
    digest = hashlib.sha256(map_file.read_bytes()).hexdigest()
    params = _roadmap_params(spacing, min_spur, min_edge, free_below, min_area)
    t0 = time.perf_counter()
    free = free_space(
        grid.cells, free_below=free_below, min_area_cells=max(1, int(round(min_area / grid.resolution**2)))
    )
    code = _builder_digest()
    key = hashlib.sha256(json.dumps([ROADMAP_SCHEMA, digest, params, code], sort_keys=True).encode()).hexdigest()[:20]
    cache_file = cache_root() / "stata-roadmaps" / f"{key}.json"
    if use_cache:
        try:
            doc = json.loads(cache_file.read_text())
            if (
                doc.get("schema") == ROADMAP_SCHEMA
                and doc.get("map_sha256") == digest
                and doc.get("params") == params
                and doc.get("code_sha256") == code
            ):
                return (
                    _graph_from_doc(doc, grid.resolution),
                    free,
                    {"cache_file": str(cache_file), "cached": True, "build_seconds": doc["build_seconds"]},
                )
        except (OSError, ValueError, KeyError, TypeError):
            pass
    print(f"building the roadmap of {map_file} ...", file=sys.stderr)
    graph = skeleton_roadmap(free, grid.resolution, spacing=spacing, min_spur=min_spur, min_edge=min_edge)
    seconds = time.perf_counter() - t0
    doc = {
        "schema": ROADMAP_SCHEMA,
        "map_file": str(map_file),
        "map_sha256": digest,
        "params": params,
        "code_sha256": code,
        "build_seconds": seconds,
        "nodes": [[int(n), list(d["cell"])] for n, d in sorted(graph.nodes(data=True))],
        "edges": [[int(u), int(v)] for u, v in sorted(graph.edges)],
    }
    if use_cache:
        atomic_write_text(cache_file, json.dumps(doc))
    # the graph as the cache will give it back (nodes and edges in sorted order): adjacency order breaks ties in
    # the shortest paths and alignments downstream, so a fresh build must not differ from a cached load
    return (
        _graph_from_doc(doc, grid.resolution),
        free,
        {"cache_file": str(cache_file), "cached": False, "build_seconds": seconds},
    )


def _graph_from_doc(doc: dict, resolution: float) -> nx.Graph:
    g = nx.Graph()
    for n, (i, j) in doc["nodes"]:
        g.add_node(n, cell=(i, j), x=i * resolution, y=j * resolution)
    for u, v in doc["edges"]:
        g.add_edge(
            u,
            v,
            kind="roadmap",
            length=float(np.hypot(g.nodes[u]["x"] - g.nodes[v]["x"], g.nodes[u]["y"] - g.nodes[v]["y"])),
        )
    for n, d in g.degree():
        g.nodes[n]["kind"] = "junction" if d >= 3 else "end" if d <= 1 else "waypoint"
    return g
