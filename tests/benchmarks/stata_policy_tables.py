"""docs/stata-policy.md's tables, and docs/following.md's Stata headline, rendered from the saved JSON
(notebooks/policy_results/, each written by tests/benchmarks/save_result.py with its provenance).

    python tests/benchmarks/stata_policy_tables.py --render    # rewrite every table between the docs' markers
    python tests/benchmarks/stata_policy_tables.py --check     # exit 1, naming the file and table, on a difference
    python tests/benchmarks/stata_policy_tables.py             # print them

Each table NAME renders between ``<!-- results:NAME -->`` and ``<!-- /results -->``; :data:`TABLES` says which
saved files each one reads. ``tests/test_stata_policy.py`` runs ``--check``.

A library of ``tests/benchmarks/results.py``, the one entry point that renders and checks every page's tables
(``results.py --render`` / ``--check``); this script's own ``--render`` / ``--check`` cover its pages only.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "notebooks" / "policy_results"
DOCS = (ROOT / "docs" / "stata-policy.md", ROOT / "docs" / "following.md")
KEYS = (
    "success",
    "within_10m",
    "within_15m",
    "success_centroid",
    "inside_region",
    "mean_error_m",
    "n",
    "swapped_words_success",
    "own_training_success",
)
HEADER = (
    "| row | within 5 m % | within 10 m % | within 15 m % | 5 m of centroid % | inside region % | mean error (m) "
    "| n | swapped words % | own training directions % |"
)
NAMES = {
    "complete": "complete (DAgger, unknown map)",
    "supervised": "supervised (unknown map)",
    "receding-horizon": "receding-horizon (unknown map)",
    "global-decoder": "global-decoder (known map)",
    "complete+gold-sdcs": "complete+gold-sdcs",
    "random-destination": "random-destination",
}


def load(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text())


def cells(row: dict) -> list[str]:
    return ["-" if row.get(k) is None else str(row[k]) if k == "n" else f"{row[k]:.2f}" for k in KEYS]


def table(rows: list[dict]) -> str:
    out = [HEADER, "|" + "---|" * (len(KEYS) + 1)]
    for r in rows:
        out.append("| " + " | ".join([NAMES.get(r["config"], r["config"])] + cells(r)) + " |")
    return "\n".join(out)


def _command(doc: dict) -> str:
    p = doc.get("provenance", {})
    return (
        f"`{doc['command']}`: {doc['wall_seconds'] / 60:.1f} minutes, {doc['peak_rss_kb'] / 1e6:.1f} GB peak, "
        f"commit {p.get('commit', '?')[:7]}{' (dirty)' if p.get('dirty') else ''}"
    )


def rows_table(name: str) -> str:
    doc = load(name)
    res = doc["result"]
    out = [_command(doc), "", table(res["rows"])]
    ex = res.get("expert_alone")
    if ex:
        out += [
            "",
            f"The expert alone, under the policy's limits, reaches every sub-goal on {ex['subgoals']:.2f} % "
            f"and the goal region on {ex['goal']:.2f} % of its {ex['n']} (fold, training direction) pairs.",
        ]
    return "\n".join(out)


def seeds() -> str:
    """Start split, complete and supervised, seeds 0-2 (seed 0 from the start-split run), mean and spread."""
    docs = [load("stata"), load("stata_seed1"), load("stata_seed2")]
    out = [
        "| seed | complete within 5 m % | within 10 m % | supervised within 5 m % | within 10 m % | complete, own "
        "training directions % |",
        "|---|---|---|---|---|---|",
    ]
    got = {"complete": [], "supervised": []}
    for s, doc in enumerate(docs):
        rows = {r["config"]: r for r in doc["result"]["rows"]}
        c, u = rows["complete"], rows["supervised"]
        got["complete"].append(c["success"])
        got["supervised"].append(u["success"])
        out.append(
            f"| {s} | {c['success']:.2f} | {c['within_10m']:.2f} | {u['success']:.2f} | {u['within_10m']:.2f} "
            f"| {c['own_training_success']:.2f} |"
        )
    m = {k: (float(np.mean(v)), float(np.std(v))) for k, v in got.items()}
    out += [
        "",
        f"Over the three seeds (mean +- standard deviation): complete {m['complete'][0]:.2f} +- "
        f"{m['complete'][1]:.2f} %, supervised {m['supervised'][0]:.2f} +- {m['supervised'][1]:.2f} % "
        "within 5 m.",
    ]
    return "\n".join(out)


def fig5() -> str:
    doc = load("stata_fig5")
    rs = doc["result"]["random_splits"]
    return "\n".join(
        [
            _command(doc),
            "",
            "| splits | train / test | DAgger rounds | expert | within 5 m %, mean +- sd | mean error (m), "
            "mean +- sd |",
            "|---|---|---|---|---|---|",
            f"| {rs['n']} | {rs['train']} / {rs['test']} | {rs['rounds']} | {rs['expert']} | "
            f"{rs['success_mean']:.2f} +- {rs['success_std']:.2f} | {rs['mean_error_mean']:.2f} +- "
            f"{rs['mean_error_std']:.2f} |",
        ]
    )


def diagnosis(before: str = "stata_policy_diagnosis_before", after: str = "stata_policy_diagnosis_after") -> str:
    """Before (issue-26 policy: the decoder's sub-goals, Eq. 11's passes) and after (the goal expert, softmax)."""
    before, after = load(before), load(after)
    out = ["| measure | before | after |", "|---|---|---|"]
    b, a = before["result"], after["result"]
    fb, fa = b["final"], a["final"]
    hb, ha = b["history"], a["history"]

    def agreement(h):
        return " / ".join(f"{100 * r['agreement']:.1f}" for r in h)

    def losses(h):
        return " / ".join(f"{r['epoch_losses'][-1]:.2f}" for r in h)

    out.append(
        f"| expert, learner | {b.get('expert', 'decoder')}, {b['trainer'].get('learner', 'subgradient')} "
        f"| {a.get('expert', 'decoder')}, {a['trainer'].get('learner', 'subgradient')} |"
    )
    out.append(f"| agreement with the expert per DAgger round, % | {agreement(hb)} | {agreement(ha)} |")
    out.append(f"| loss at the end of each round | {losses(hb)} | {losses(ha)} |")
    out.append(f"| aggregate after the last round, states | {hb[-1]['aggregate']} | {ha[-1]['aggregate']} |")
    for label, key in (
        ("final policy: agreement, same row %", "agreement_row"),
        ("final policy: agreement, same movement %", "agreement_movement"),
    ):
        out.append(f"| {label} | {fb[key]:.2f} | {fa[key]:.2f} |")
    for pos in ("first", "middle", "last"):
        out.append(
            f"| agreement at the {pos} SDC % (decisions) | {fb['by_position'][pos]['agreement_movement']} "
            f"({fb['by_position'][pos]['n']}) | {fa['by_position'][pos]['agreement_movement']} "
            f"({fa['by_position'][pos]['n']}) |"
        )
    for kind in ("stop", "path"):
        out.append(
            f"| agreement when the expert's action is {kind.upper() if kind == 'stop' else 'a path'} % "
            f"(decisions) | {fb['by_expert_kind'][kind]['agreement_movement']} ({fb['by_expert_kind'][kind]['n']})"
            f" | {fa['by_expert_kind'][kind]['agreement_movement']} ({fa['by_expert_kind'][kind]['n']}) |"
        )
    out.append(
        f"| expert's row: median rank / top 1 % / top 5 % | {fb['expert_rank']['median']:g} / "
        f"{fb['expert_rank']['top1']:.2f} / {fb['expert_rank']['top5']:.2f} | {fa['expert_rank']['median']:g} / "
        f"{fa['expert_rank']['top1']:.2f} / {fa['expert_rank']['top5']:.2f} |"
    )
    out.append(
        f"| the sub-goal itself among the candidates % | {fb['subgoal_is_candidate']:.2f} | "
        f"{fa['subgoal_is_candidate']:.2f} |"
    )
    out.append(
        f"| the expert's row gets closer to the sub-goal (or STOPs, turns) % | {fb['expert_progress']:.2f} | "
        f"{fa['expert_progress']:.2f} |"
    )
    out.append(
        f"| another row with the expert's features but another movement % | {fb['indistinguishable']:.2f} | "
        f"{fa['indistinguishable']:.2f} |"
    )
    out.append(
        f"| candidates per decision, median / max | {fb['candidates']['median']:g} / {fb['candidates']['max']} | "
        f"{fa['candidates']['median']:g} / {fa['candidates']['max']} |"
    )
    out.append(
        f"| own training directions reached % | {fb['own_training_success']:.2f} | {fa['own_training_success']:.2f} |"
    )
    eb, ea = b.get("expert_alone"), a.get("expert_alone")

    def reach(e):
        return "-" if e is None else f"{e['subgoals']:.2f} / {e['goal']:.2f}"

    out.append(f"| the expert alone: every sub-goal % / the goal region % | {reach(eb)} | {reach(ea)} |")
    out += ["", f"Before: {_command(before)}. After: {_command(after)}."]
    return "\n".join(out)


def speed() -> str:
    doc = load("stata_policy_speed")
    r = doc["result"]
    return "\n".join(
        [
            _command(doc),
            "",
            "| measure | value |",
            "|---|---|",
            f"| DAgger rounds, s | {' / '.join(f'{x:.1f}' for x in r['round_seconds'])} |",
            f"| slowest round, s | {r['round_seconds_max']:.1f} |",
            f"| one decision, median / 90th percentile, ms | {r['decision_ms_median']:.2f} / "
            f"{r['decision_ms_p90']:.2f} |",
            f"| training directions / followed test directions | {r['training_directions']} / {r['directions']} |",
        ]
    )


def _office_sail_rows(doc: dict, env: str) -> dict:
    res = doc.get("result", doc)
    if env == "sail":
        res = res.get("single", res)
    return {r["config"]: r for r in res["rows"]}


def other_envs() -> str:
    """Office and SAIL (single sentences) before (commit d7eab3c, ``--configs complete``) and after the leaks were
    closed (the full runs' rows of the same configurations: each configuration trains and follows on its own, and
    issue 34's ``--configs complete`` runs printed these rows to the digit)."""
    out = [
        "| environment | row | before: success % | after: success % | before: mean error | after: mean error |",
        "|---|---|---|---|---|---|",
    ]
    for env, before, after in (("office", "office_before34", "office"), ("sail", "sail_before34", "sail")):
        b, a = _office_sail_rows(load(before), env), _office_sail_rows(load(after), env)
        for c in [c for c in b if c in a]:
            out.append(
                f"| {env} | {c} | {b[c]['success']:.2f} | {a[c]['success']:.2f} | "
                f"{b[c]['mean_error_m']:.2f} | {a[c]['mean_error_m']:.2f} |"
            )
    return "\n".join(out)


def targets() -> str:
    """Issue 34's targets against the saved runs (met / missed computed here, not typed)."""
    start, loro = load("stata"), load("stata_loro_dagger")
    s = {r["config"]: r for r in start["result"]["rows"]}
    lo = {r["config"]: r for r in loro["result"]["rows"]}
    un = {r["config"]: r for r in load("stata_unseen_dagger")["result"]["rows"]}
    # the start split's complete row trains as the diagnosis (after) does: its DAgger history is that run's
    hist = load("stata_policy_diagnosis_after")["result"]["history"]
    seeds_c = [load(n)["result"]["rows"] for n in ("stata", "stata_seed1", "stata_seed2")]
    comp = [next(r["success"] for r in rows if r["config"] == "complete") for rows in seeds_c]
    sup = [next(r["success"] for r in rows if r["config"] == "supervised") for rows in seeds_c]
    unknown = [c for c in ("complete", "supervised") if c in lo]
    best = max(unknown, key=lambda c: (lo[c]["success"], lo[c]["within_10m"]))
    out = ["| measure | issue 34's target | measured | |", "|---|---|---|---|"]

    def add(measure, target, value, ok):
        status = ok if isinstance(ok, str) else ("met" if ok else "missed")
        out.append(f"| {measure} | {target} | {value} | {status} |")

    add(
        "own training directions reached (start split, complete)",
        ">= 80 %",
        f"{s['complete']['own_training_success']:.2f} %",
        s["complete"]["own_training_success"] >= 80,
    )
    add(
        "agreement with the expert, last DAgger round (start split, complete; the diagnosis's run)",
        ">= 90 %",
        f"{100 * hist[-1]['agreement']:.2f} %",
        hist[-1]["agreement"] >= 0.9,
    )
    add(
        "leave-one-route-out, best unknown-map row, within 5 / 10 m",
        ">= 25 / >= 45",
        f"{lo[best]['success']:.2f} / {lo[best]['within_10m']:.2f} ({best})",
        lo[best]["success"] >= 25 and lo[best]["within_10m"] >= 45,
    )
    add("start split `complete` within 5 m", ">= 25", f"{s['complete']['success']:.2f}", s["complete"]["success"] >= 25)
    spread = max(float(np.std(comp)), float(np.std(sup)))
    margin = float(np.mean(comp)) - float(np.mean(sup))
    add(
        "DAgger above supervised by more than the spread over 3 seeds (start split, within 5 m)",
        "margin > spread",
        f"{np.mean(comp):.2f} +- {np.std(comp):.2f} vs {np.mean(sup):.2f} +- {np.std(sup):.2f}",
        margin > spread,
    )
    add(
        "DAgger vs supervised, leave-one-route-out (seed 0)",
        "above",
        f"{lo['complete']['success']:.2f} vs {lo['supervised']['success']:.2f}",
        lo["complete"]["success"] > lo["supervised"]["success"],
    )
    for name, rows in (("start split", s), ("leave-one-route-out", lo)):
        sw, rnd = rows["complete"]["swapped_words_success"], rows["random-destination"]["success"]
        add(
            f"swapped words vs the original goal, complete ({name})",
            "<= random + 5",
            f"{sw:.2f} (random {rnd:.2f})",
            sw <= rnd + 5,
        )
    add(
        "a floor-8 policy on a floor it never saw, within 5 m",
        ">= 15",
        f"floor 1's directions are not in `../shared/data`; the unseen-regions proxy: {un['complete']['success']:.2f} "
        f"(random {un['random-destination']['success']:.2f})",
        "not measured",
    )
    add(
        "leave-one-route-out, all DAgger rows, 2 cores",
        "<= 12 min",
        f"{loro['wall_seconds'] / 60:.1f} min",
        loro["wall_seconds"] <= 720,
    )
    try:
        fig = load("stata_fig5")
        add(
            "Fig. 5, 150 splits, 2 cores",
            "<= 60 min",
            f"{fig['wall_seconds'] / 60:.1f} min",
            fig["wall_seconds"] <= 3600,
        )
    except FileNotFoundError:
        add("Fig. 5, 150 splits, 2 cores", "<= 60 min", "not run", False)
    sp = load("stata_policy_speed")["result"]
    later = sp["round_seconds"][1:]
    add(
        "one DAgger round / one decision (median)",
        "<= 5 s / <= 5 ms",
        f"{sp['round_seconds_max']:.1f} s (round 1, with the expert's pass; later rounds {min(later):.1f} to "
        f"{max(later):.1f} s) / {sp['decision_ms_median']:.2f} ms",
        "decision met, round missed"
        if sp["decision_ms_median"] <= 5 and sp["round_seconds_max"] > 5
        else sp["round_seconds_max"] <= 5 and sp["decision_ms_median"] <= 5,
    )
    return "\n".join(out)


HEADLINE = ("complete", "supervised", "global-decoder", "random-destination")


def headline() -> str:
    """docs/following.md's Stata headline: within 5 / 10 m and the swapped-words control, both protocols, beside
    the paper (leave-one-route-out: the DAgger rows' run and the decoder's, issue 33)."""
    from routekit.follow.evaluation import PAPER_TABLE1

    s = {r["config"]: r for r in load("stata")["result"]["rows"]}
    lo = {r["config"]: r for r in load("stata_decoder_loro")["result"]["rows"]}
    lo.update({r["config"]: r for r in load("stata_loro_dagger")["result"]["rows"]})
    out = [
        "| row | start split: within 5 m % | within 10 m % | swapped words % | leave-one-route-out: within 5 m % "
        "| within 10 m % | swapped words % | paper (its corpus) % |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def f(r, k):
        return "-" if r is None or r.get(k) is None else f"{r[k]:.2f}"

    for c in HEADLINE:
        a, b = s.get(c), lo.get(c)
        paper = PAPER_TABLE1.get(c, (None,))[0]
        out.append(
            f"| {NAMES.get(c, c)} | {f(a, 'success')} | {f(a, 'within_10m')} | {f(a, 'swapped_words_success')} "
            f"| {f(b, 'success')} | {f(b, 'within_10m')} | {f(b, 'swapped_words_success')} | "
            f"{'-' if paper is None else f'{paper:g}'} |"
        )
    return "\n".join(out)


TABLES = {
    "stata": lambda: rows_table("stata"),
    "stata_seeds": seeds,
    "stata_loro_dagger": lambda: rows_table("stata_loro_dagger"),
    "stata_unseen_dagger": lambda: rows_table("stata_unseen_dagger"),
    "stata_fig5": fig5,
    "stata_policy_diagnosis": diagnosis,
    "stata_policy_speed": speed,
    "office_sail_issue34": other_envs,
    "stata_headline": headline,
    "stata_targets_34": targets,
}
"""Table name -> its markdown, from the saved files it reads."""

_BLOCK = re.compile(r"(<!-- results:([\w-]+) -->\n)((?:(?!<!-- results:).)*?)(<!-- /results -->)", re.S)
"""A table's block: its marker line, the rendered body (each line ending in a newline; empty before the first
render) and the end marker; a body never runs into the next block's marker."""


def render(text: str, *, missing: list | None = None) -> str:
    def sub(m):
        name = m.group(2)
        if name not in TABLES:
            return m.group(0)
        try:
            body = TABLES[name]()
        except FileNotFoundError as exc:
            if missing is not None:
                missing.append(f"{name}: {exc.filename}")
            return m.group(0)
        return m.group(1) + body + "\n" + m.group(4)

    return _BLOCK.sub(sub, text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--render", action="store_true")
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    bad = 0
    for path in DOCS:
        text = path.read_text()
        missing: list = []
        new = render(text, missing=missing)
        for m in missing:
            print(f"{path.relative_to(ROOT)}: no saved result for table {m}", file=sys.stderr)
            bad += 1
        if args.render and new != text:
            path.write_text(new)
            print(f"rendered {path.relative_to(ROOT)}", file=sys.stderr)
        elif args.check and new != text:
            for (name, old), (_, got) in zip(_blocks(text), _blocks(new)):
                if old != got:
                    print(f"{path.relative_to(ROOT)}: table {name} differs from its saved JSON", file=sys.stderr)
                    bad += 1
    if not (args.render or args.check):
        for name, fn in TABLES.items():
            print(f"<!-- results:{name} -->\n{fn()}\n<!-- /results -->\n")
    return 1 if bad and (args.check or args.render) else 0


def _blocks(text: str) -> list:
    return [(m.group(2), m.group(3)) for m in _BLOCK.finditer(text)]


if __name__ == "__main__":
    sys.exit(main())
