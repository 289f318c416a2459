"""Following figures rescored from saved predictions, written apart from routekit's metric code.

Standard library only (json, math, re): nothing here imports routekit or numpy, so a bug in the library's success
criterion, error distance or averaging shows as a difference between a command's rows and what its own
``--predictions`` file rescores to (tests/test_rescore_predictions.py).

* :func:`rescore_folds`: ``policy eval --env office`` and ``--env sail`` predictions (one line per followed test
  item and row: ``fold``, ``table``, ``config``, ``id``, ``map``, ``end`` place and heading, ``goal``). Office:
  success = the end place is a door of the goal office, error = metres from the end place to the nearest such door
  (the positions computed here from the floor JSON's hallways and doors, :func:`office_places`); rows pooled over
  the folds. SAIL: success = the goal place, and the goal heading within a degree when it has one; error =
  grid steps between the places (``"x,y"`` ids); rows are the mean of the maps' figures.
* :func:`rescore_follow_through`: ``routekit compare`` predictions (one line per front end and instruction: the
  end place its labelling reached, None when a chunk cannot execute, and the goal office); follow-through = the
  end is a door of the goal office.
* :func:`rescore_stata`: ``policy eval --env stata`` predictions (one line per test direction: each row's end
  node, the goal region, ``partner`` and ``partner_goal`` and each row's ``swapped:ROW`` end). Success = the end
  node within 5 m of the goal region's polygon (0 inside), within 10 / 15 m, and the swapped-words control against
  the original goal and against the partner's. Polygons from ``regions.tag`` (:func:`regions`); the roadmap's
  node positions are given (the roadmap is computed from the occupancy grid, not stored).
* :func:`rescore_sail_eval`: ``routekit sail eval`` predictions (one line per task, front end and item: its end
  pose) against the raw XML's paths: single sentences on the full pose (the place alone where the path's last
  heading is -1), paragraphs on the place; per-map accuracies averaged over the three maps.
"""

from __future__ import annotations

import ast
import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

DOOR_OFFSET_M = 1.0
"""How far a door lies beside the hallway track (the floor format's convention, docs/maps.md)."""
RADIUS = 5.0


def read_predictions(path) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def _r(v: float) -> float:
    return round(v, 2)


# -- office floors ---------------------------------------------------------------------------------------------
def office_places(floor_json) -> tuple[dict, dict]:
    """``({place id: (x, y)}, {door id: office})`` of an office floor JSON: its places, each door beside its
    hallway (``at`` metres from the hallway's first place, ``side`` left or right, or straight on from an ``end``)
    and each junction where a door branches off (``J.DOOR``, on the track)."""
    doc = json.loads(Path(floor_json).read_text())
    xy = {p["id"]: (float(p["x"]), float(p["y"])) for p in doc["places"]}
    neighbours: dict = {}
    for a, b in doc["hallways"]:
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    offices, junctions = {}, {}
    for d in doc["doors"]:
        did = d.get("id", f"D{d['office']}")
        offices[did] = d["office"]
        if "end" in d:
            end = d["end"]
            came = d.get("from", neighbours[end][0])
            (ex, ey), (cx, cy) = xy[end], xy[came]
            n = math.hypot(ex - cx, ey - cy)
            xy[did] = (ex + DOOR_OFFSET_M * (ex - cx) / n, ey + DOOR_OFFSET_M * (ey - cy) / n)
            continue
        (ax, ay), (bx, by) = xy[d["hallway"][0]], xy[d["hallway"][1]]
        n = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / n, (by - ay) / n
        sign = 1 if d["side"] == "left" else -1
        tx, ty = ax + d["at"] * ux, ay + d["at"] * uy
        xy[did] = (tx - sign * DOOR_OFFSET_M * uy, ty + sign * DOOR_OFFSET_M * ux)
        junctions[f"J.{did}"] = (tx, ty)
    for j, p in junctions.items():
        xy.setdefault(j, p)
    return xy, offices


# -- rows ------------------------------------------------------------------------------------------------------
def _rows(per: dict, *, average: bool) -> dict:
    """``{(table, config): row}`` from ``{(table, config): {fold: [(success, error), ...]}}``, rounded as the
    saved rows are."""
    out = {}
    for key, folds in per.items():
        figures = {f: (sum(s for s, _ in v) / len(v), sum(e for _, e in v) / len(v), len(v)) for f, v in folds.items()}
        n = sum(v[2] for v in figures.values())
        if average:
            success = sum(v[0] for v in figures.values()) / len(figures)
            error = sum(v[1] for v in figures.values()) / len(figures)
        else:
            success = sum(v[0] * v[2] for v in figures.values()) / n
            error = sum(v[1] * v[2] for v in figures.values()) / n
        out[key] = {
            "config": key[1],
            "success": _r(100.0 * success),
            "mean_error_m": _r(error),
            "n": n,
            "per_fold": {
                f: {"success": _r(100.0 * v[0]), "mean_error_m": _r(v[1]), "n": v[2]}
                for f, v in sorted(figures.items())
            },
        }
    return out


def rescore_folds(predictions: list[dict], office_maps=None) -> dict:
    """``{(table, config): row}`` of office or SAIL predictions (module docstring); ``office_maps`` is the folder
    of the office floors' JSON (needed when the predictions have office goals)."""
    floors: dict = {}
    per: dict = {}
    office = any("office" in p["goal"] for p in predictions)
    for p in predictions:
        end, goal = p["end"], p["goal"]
        if "office" in goal:
            if p["map"] not in floors:
                floors[p["map"]] = office_places(Path(office_maps) / f"{p['map']}.json")
            xy, offices = floors[p["map"]]
            doors = [d for d, o in offices.items() if o == goal["office"]]
            ok = offices.get(end["place"]) == goal["office"]
            ex, ey = xy[end["place"]]
            err = min(math.hypot(xy[d][0] - ex, xy[d][1] - ey) for d in doors) if doors else math.nan
        else:
            ok = end["place"] == goal["place"] and (
                goal["heading"] is None or abs((end["heading"] - goal["heading"] + 180) % 360 - 180) < 1.0
            )
            (ex, ey), (gx, gy) = ([float(v) for v in q.split(",")] for q in (end["place"], goal["place"]))
            err = math.hypot(ex - gx, ey - gy)
        per.setdefault((p["table"], p["config"]), {}).setdefault(p["fold"], []).append((ok, err))
    return _rows(per, average=not office)


def rescore_follow_through(predictions: list[dict], office_maps) -> dict:
    """``{front end: follow-through %}`` of ``routekit compare --predictions`` lines: the share of instructions
    whose labelling ended (``end`` not None) at a door of the goal office."""
    floors: dict = {}
    per: dict = {}
    for p in predictions:
        if p["map"] not in floors:
            floors[p["map"]] = office_places(Path(office_maps) / f"{p['map']}.json")[1]
        ok = p["end"] is not None and floors[p["map"]].get(p["end"]) == p["goal"]
        per.setdefault(p["front_end"], []).append(ok)
    return {f: _r(100.0 * sum(v) / len(v)) for f, v in per.items()}


# -- Stata -----------------------------------------------------------------------------------------------------
def _seg_dist(p, a, b) -> float:
    (px, py), (ax, ay), (bx, by) = p, a, b
    dx, dy = bx - ax, by - ay
    t = 0.0 if dx == dy == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


def _inside(p, poly) -> bool:
    x, y = p
    hit = False
    for (x1, y1), (x2, y2) in zip(poly, poly[1:] + poly[:1]):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            hit = not hit
    return hit


def polygon_distance(p, poly) -> float:
    """Metres from a point to a polygon (0 inside or on it)."""
    edge = min(_seg_dist(p, a, b) for a, b in zip(poly, poly[1:] + poly[:1]))
    return 0.0 if edge < 1e-9 or _inside(p, poly) else edge


def regions(path, resolution: float) -> dict:
    """``regions.tag`` as ``{name: [(x, y) metres, ...]}`` (``tag:NAME polygon:x,y:x,y:...:``, grid cells)."""
    out = {}
    for line in Path(path).read_text().splitlines():
        m = re.match(r"tag:(\S+)\s+polygon:(.*)", line.strip())
        if m:
            pts = [tuple(float(v) * resolution for v in c.split(",")) for c in m.group(2).strip(":").split(":") if c]
            out[m.group(1)] = pts
    return out


def rescore_stata(predictions: list[dict], rows, node_xy: dict, polygons: dict) -> dict:
    """``{row: {success, within_10m, within_15m, inside_region, mean_error_m, n[, swapped_words_success,
    swapped_words_partner_goal]}}`` of
    Stata predictions for each of ``rows`` found in them (module docstring)."""

    def err(goal, node):
        return polygon_distance(node_xy[node], polygons[goal])

    out = {}
    for row in rows:
        have = [p for p in predictions if p.get(row) is not None]
        if not have:
            continue
        e = [err(p["goal"], p[row]) for p in have]
        rec = {
            "success": 100.0 * sum(x <= RADIUS for x in e) / len(e),
            "within_10m": 100.0 * sum(x <= 10 for x in e) / len(e),
            "within_15m": 100.0 * sum(x <= 15 for x in e) / len(e),
            "inside_region": 100.0 * sum(x == 0 for x in e) / len(e),
            "mean_error_m": sum(e) / len(e),
            "n": len(e),
        }
        sw = [p for p in have if p.get("swapped:" + row) is not None]
        if sw:
            rec["swapped_words_success"] = (
                100.0 * sum(err(p["goal"], p["swapped:" + row]) <= RADIUS for p in sw) / len(sw)
            )
            paired = [p for p in sw if "partner_goal" in p]  # issue-25 predictions name no partner goal
            if paired:
                rec["swapped_words_partner_goal"] = (
                    100.0 * sum(err(p["partner_goal"], p["swapped:" + row]) <= RADIUS for p in paired) / len(paired)
                )
        out[row] = {k: _r(v) if isinstance(v, float) else v for k, v in rec.items()}
    return out


def rescore_sail_eval(data, lines: list[dict]) -> dict:
    """``{(task, front_end): accuracy %}`` of ``routekit sail eval`` prediction lines, from ``data``'s raw XML
    (ElementTree, ``ast``): a single sentence succeeds on the path's final pose (its place alone where the last
    heading is -1), a paragraph on the final place; each map's share, then the mean over the maps."""
    paths = {}
    for task, name in (("single", "SingleSentence.xml"), ("paragraph", "Paragraph.xml")):
        for ex in ET.parse(Path(data) / name).getroot().iter("example"):
            paths[task, ex.get("map").lower(), ex.get("id")] = ast.literal_eval(ex.find("path").text.strip())
    hits: dict = {}
    for line in lines:
        last = paths[line["task"], line["map"], line["id"]][-1]
        end = line["end"]
        place = end is not None and (end[0], end[1]) == (last[0], last[1])
        ok = place if line["task"] == "paragraph" else place and (last[2] == -1 or end[2] == last[2])
        hits.setdefault((line["task"], line["front_end"]), {}).setdefault(line["map"], []).append(ok)
    return {
        key: round(sum(round(100 * sum(v) / len(v), 2) for v in per_map.values()) / len(per_map), 2)
        for key, per_map in hits.items()
    }
