"""Docs tables rendered from saved benchmark and front-end runs (a library of ``results.py``).

``crf_nested``: docs/front-end.md's nested selection of the CRF settings (``routekit segment tune``); ``front_door``: ``demo_time.py``, ``startup.py`` and ``interrupts.py`` (issue 28's targets); ``limits``:
``bench_limits.py``. Each reads ``notebooks/policy_results/NAME.json`` as ``save_result.py`` wrote it (the
script's JSON under ``result``, with its provenance).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[2] / "notebooks" / "policy_results"
DEMO_TARGET_S = 60
"""Issue 28's target for ``routekit demo`` on 2 cores (``demo_time.py`` records no target of its own)."""


def _load(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text())


def _when(doc: dict, load) -> str:
    return f"{doc['provenance']['started'][:10]}, load average {load:.1f}"


def front_door() -> str:
    """The front door's targets: the demo's wall time and stages, ``--help``, the slowest bad-input report, Ctrl-C."""
    demo, start, stop = _load("front_door_demo"), _load("front_door_startup"), _load("front_door_interrupts")
    d, s, i = demo["result"], start["result"], stop["result"]
    stages = ", ".join(f"{re.split(r'[:(,;]', st['name'])[0].strip()} {st['wall_s']:.1f} s" for st in d["stages"])
    runs = ""
    if len(d.get("runs_s", [])) > 1:
        runs = f"; the median of {len(d['runs_s'])} runs: {', '.join(f'{x:.2f}' for x in d['runs_s'])} s"
    secs = [r["seconds"] for r in i["rows"]]
    clean = all(r["clean"] for r in i["rows"]) and not i["half_written"]

    def status(ok: bool) -> str:
        return "met" if ok else "**missed**"

    return "\n".join(
        [
            "| what | target | measured | | when |",
            "|---|---|---|---|---|",
            f"| `routekit demo`, wall (`demo_time.py`) | <= {DEMO_TARGET_S} s on 2 cores | {d['wall_s']:.2f} s "
            f"({d['cpu_s']:.1f} CPU-s; stages: {stages}){runs} | {status(d['wall_s'] <= DEMO_TARGET_S)} | "
            f"{_when(demo, d['load_before'][0])} before |",
            f"| `routekit --help` (`startup.py`) | <= {s['help_target_s']} s | {s['help_s']:.3f} s | "
            f"{status(s['help_s'] <= s['help_target_s'])} | {_when(start, s['load_average'][0])} |",
            f"| slowest report of a missing or bad input (`startup.py`) | <= {s['bad_input_target_s']} s | "
            f"{s['bad_input_max_s']:.3f} s | {status(s['bad_input_max_s'] <= s['bad_input_target_s'])} | "
            f"{_when(start, s['load_average'][0])} |",
            f"| one or two Ctrl-C to exit 130 (`interrupts.py`) | <= {i['target_s']:.0f} s, no worker left | "
            f"{min(secs):.2f}-{max(secs):.2f} s, {'every run clean' if clean else 'NOT every run clean'} | "
            f"{status(max(secs) <= i['target_s'] and clean)} | {_when(stop, i['load_average'][0])} |",
        ]
    )


def limits() -> str:
    """``bench_limits.py``: long instructions through the front end and the decoders, and a 10,000-place floor."""
    doc = _load("limits")
    r = doc["result"]
    lines = [
        "| tokens | CRF tagging (s) | `paper_viterbi` (s) | `constrained_viterbi` (s) | `end_distribution` (s) |",
        "|---|---|---|---|---|",
    ]
    for row in r["instruction_lengths"]:
        lines.append(
            f"| {row['tokens']:,} | {row['crf_tag_s']:.3f} | {row['paper_viterbi_s']:.3f} | "
            f"{row['constrained_s']:.2f} ({row['constrained_us_per_token']:.0f} us/token) | "
            f"{row['end_distribution_s']:.2f} ({row['end_distribution_us_per_token']:.0f} us/token) |"
        )
    big = r["big_map"]
    per = [row["constrained_us_per_token"] for row in r["instruction_lengths"]]
    dist = [row["end_distribution_us_per_token"] for row in r["instruction_lengths"]]
    return "\n".join(lines) + (
        f"\n\nPer token, the exact decode costs {min(per):.0f}-{max(per):.0f} us and the end distribution "
        f"{min(dist):.0f}-{max(dist):.0f} us over these lengths. The 10,000-token exact decode peaks at {r['peak_memory_mb_10000_tokens']:.1f} MB. A generated grid floor "
        f"of {big['places']:,} places ({big['graph_nodes']:,} graph nodes with door junctions) loads in "
        f"{big['load_s']:.2f} s; `go` takes {1000 * big['go_first_call_s']:.1f} ms the first time from a pose (a walk "
        f"across the floor) and {1e6 * big['go_cached_s']:.0f} us cached; decoding 200 tokens from a corner touches "
        f"{big['poses_reachable_from_corner']:,} poses (the pose table is filled lazily) and takes "
        f"{big['constrained_200_tokens_s']:.1f} s. Made by `{doc['command']}` on {doc['provenance']['started'][:10]}."
    )


def decoding_speed() -> str:
    """``bench_decoding.py``: per-instruction latency of the decoders against CRFsuite's own tagging."""
    doc = _load("decoding_speed")
    r = doc["result"]
    crf, exact, paper = r["crfsuite_tag"], r["constrained_viterbi"], r["paper_viterbi"]
    return (
        f"`{doc['command']}` ({doc['provenance']['started'][:10]}; each call timed best of 5): a CRF trained on every "
        f"other office instruction decodes the {r['instructions']} held-out ones. CRFsuite's own tagging "
        f"{crf['median_ms']:.3f} ms median / {crf['p95_ms']:.3f} ms 95th percentile per instruction; "
        f"`constrained_viterbi` (state scores included) {exact['median_ms']:.3f} / {exact['p95_ms']:.3f} ms, that is "
        f"**{r['constrained_over_crfsuite_median']:.2f}x** at the median and **{r['constrained_over_crfsuite_p95']:.2f}x** "
        f"at the 95th percentile (target within 10x; earlier code in History); `paper_viterbi` "
        f"{paper['median_ms']:.3f} / {paper['p95_ms']:.3f} ms. The map-free Viterbi labelling is illegal on the map "
        f"for {100 * r['plain_viterbi_illegal_share']:.1f} % of the held-out instructions."
    )


def policy_speed() -> str:
    """``bench_policy.py``: a fresh 2-round DAgger training over SAIL's grid and jelly maps, and its decisions."""
    doc = _load("policy_speed")
    r, t = doc["result"], doc["result"]["targets"]
    return (
        f"`{doc['command']}` ({doc['provenance']['started'][:10]}; SAIL's grid and jelly maps, "
        f"{r['training_sentences']:,} training sentences, {r['jobs']} jobs): a fresh 2-round DAgger training took "
        f"{r['fit_s']:.2f} s in all (the expert's canonical-path pass, then round 1, expert-driven, "
        f"{r['round_1_s']:.2f} s with cold caches); one policy-driven DAgger round (round 2: rollouts, labels, "
        f"aggregation, subgradient passes) took {r['dagger_round_s']:.2f} s (target <= {t['dagger_round_s']} s); the "
        f"median decision (perceive, A_s, feature rows, costs, move; per rollout, median over every tenth sentence) "
        f"{r['median_decision_ms']:.2f} ms (target <= {t['median_decision_ms']} ms)."
    )


def _setting(p: dict) -> str:
    return f"c1 {p['c1']:g}, c2 {p['c2']:g}, {p['max_iterations']} iterations"


def crf_nested() -> str:
    """``routekit segment tune``: the nested row, the untuned default's, and what each outer fold chose."""
    doc = _load("crf_nested")
    r = doc["result"]

    def row(name, rec):
        e, o = rec["exact"], rec["overlap"]
        return (
            f"| {name} | {e['precision']:.2f} | {e['recall']:.2f} | **{e['f1']:.2f}** | {o['precision']:.2f} | "
            f"{o['recall']:.2f} | **{o['f1']:.2f}** |"
        )

    chose: dict[str, list[int]] = {_setting(g): [] for g in r["grid"]}
    for f in r["outer_folds"]:
        chose[_setting(f["chosen"])].append(f["fold"] + 1)
    said = "; ".join(
        f"outer folds {', '.join(map(str, folds))} chose {name}" if folds else f"no fold chose {name}"
        for name, folds in chose.items()
    )
    de = r["default"]["exact"]["f1"] - r["nested"]["exact"]["f1"]
    do = r["nested"]["overlap"]["f1"] - r["default"]["overlap"]["f1"]
    gap = (
        f"The nested figure is {abs(de):.2f} exact F1 {'below' if de > 0 else 'above'} the default's and "
        f"{abs(do):.2f} {'above' if do > 0 else 'below'} it on overlap."
    )
    return "\n".join(
        [
            f"| CRF (Table 2 features), {r['folds']} outer folds | exact P | exact R | exact F1 | overlap P | "
            "overlap R | overlap F1 |",
            "|---|---|---|---|---|---|---|",
            row("nested: setting chosen inside each training part", r["nested"]),
            row(f"untuned default ({_setting(r['default']['params'])})", r["default"]),
        ]
    ) + (
        f"\n\n{said[0].upper() + said[1:]}. {gap} Made by `{doc['command']}` ({len(r['grid'])} settings, "
        f"{r['inner_folds']} inner folds, seed {r['seed']}, selected by {r['select_by']} F1): "
        f"{doc['wall_seconds'] / 60:.1f} minutes, {doc['provenance']['jobs']} jobs on {doc['provenance']['cores']} cores."
    )


TABLES = {
    "crf_nested": crf_nested,
    "front_door": front_door,
    "limits": limits,
    "decoding_speed": decoding_speed,
    "policy_speed": policy_speed,
}
