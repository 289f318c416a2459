"""The office policy's passes per DAgger round, chosen without looking at any test floor (standalone).

Prints :func:`routekit.follow.evaluation.inner_epoch_selection` on the embedded office corpus: for every ordered
pair of floors (train on one, follow the other's directions; supervised learner, gold-chunk SDCs) and every
candidate, the success; per leave-one-floor-out fold the mean over the pairs that avoid its test floor and the
candidate chosen; under ``"*"`` the mean over all six pairs (``DEFAULT_EPOCHS``). ``routekit policy eval --env
office`` runs the same selection inside (``--epochs inner``, its default).

    python tests/benchmarks/select_policy_epochs.py [--rounds 3] [--jobs 2] [--json]
"""

from __future__ import annotations

import argparse
import json


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from routekit.backend.cli import default_corpus
    from routekit.follow.environments import office_environments, office_episodes
    from routekit.follow.evaluation import inner_epoch_selection
    from routekit.segment.corpus import read_corpus

    instructions = read_corpus(default_corpus())
    envs = office_environments(instructions=instructions)
    by_floor = {f: office_episodes([i for i in instructions if i.map == f], envs) for f in sorted(envs)}
    result = inner_epoch_selection(envs, by_floor, rounds=args.rounds, jobs=args.jobs)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for fold, v in result.items():
            print(
                f"{'all pairs' if fold == '*' else 'test ' + fold}: inner success {v['inner_success']} -> "
                f"{v['chosen']} passes"
            )


if __name__ == "__main__":
    main()
