"""``routekit policy train|eval|show``: the imitation-learning paper's DAgger policy on the office floors and SAIL."""

from __future__ import annotations

import sys

from routekit.segment.cli import print_json
from routekit.segment.errors import UsageError

__all__ = ["register"]


def _training(args):
    """The environments and the training episodes (with expert sub-goals) of ``--env``."""
    if args.env == "office":
        from routekit.backend.cli import default_corpus
        from routekit.segment.corpus import read_corpus

        from .environments import office_environments, office_episodes

        instructions = read_corpus(default_corpus())
        envs = office_environments(instructions=instructions)
        return envs, office_episodes(instructions, envs)
    from .environments import sail_environments, sail_episodes
    from .evaluation import sail_tagger

    envs = sail_environments(_sail_dir(args))
    return envs, sail_episodes(_sail_dir(args), envs, sail_tagger(_stata_dir(args)), task=args.task)


def _sail_dir(args):
    if not args.data:
        raise UsageError("--env sail needs --data DIR (the SAIL data directory)")
    return args.data


def _stata_dir(args):
    from pathlib import Path

    from routekit.segment.errors import DataDirError

    if args.stata:
        return args.stata
    guess = Path(args.data).resolve().parent / "stata8"
    if not guess.is_dir():
        raise DataDirError("the SAIL SDC tagger trains on a Stata floor directory: pass --stata DIR", path=guess)
    return guess


def _trainer_params(args) -> dict:
    return {"rounds": args.rounds, "epochs": args.epochs, "seed": args.seed}


def _cmd_train(args) -> int:
    from .dagger import DaggerTrainer

    envs, episodes = _training(args)
    if args.train_limit:
        episodes = episodes[::max(1, len(episodes) // args.train_limit)][:args.train_limit]
    print(f"training on {len(episodes)} {args.env} directions, {args.rounds} DAgger rounds", file=sys.stderr)
    trainer = DaggerTrainer(config=args.config, jobs=args.jobs, progress=True, **_trainer_params(args))
    trainer.fit(envs, episodes)
    trainer.policy_.save(args.output, args.env)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


def _cmd_eval(args) -> int:
    from .evaluation import evaluate_office, evaluate_sail, follow_all, format_table, score_rollouts

    if args.model:
        from .policy import LinearPolicy

        policy, env_name = LinearPolicy.load(args.model)
        if env_name != args.env:
            raise UsageError(f"--model was trained on {env_name!r}, not {args.env!r}")
        envs, episodes = _training(args)
        ends = follow_all(envs, episodes, policy.features, policy, jobs=args.jobs,
                          full_map=policy.params.get("config") == "full-map",
                          max_steps=policy.params.get("max_steps", 40),
                          max_sdc_steps=policy.params.get("max_sdc_steps", 8))
        ok, err = score_rollouts(envs, episodes, ends)
        sdcs = "gold-chunk SDCs" if args.env == "office" else "SDC-tagger SDCs"
        result = {"env": args.env, "protocol": f"the given model on every direction ({sdcs}; not held out)",
                  "rows": [{"config": "model", "success": round(100 * sum(ok) / len(ok), 2),
                            "mean_error_m": round(sum(err) / len(err), 2), "n": len(ok)}]}
    else:
        configs = args.configs.split(",") if args.configs else None
        kwargs = {"configs": configs} if configs else {}
        if args.env == "office":
            result = evaluate_office(jobs=args.jobs, train_limit=args.train_limit, **_trainer_params(args), **kwargs)
        else:
            result = evaluate_sail(_sail_dir(args), stata_dir=_stata_dir(args), task=args.task, jobs=args.jobs,
                                   train_limit=args.train_limit, **_trainer_params(args), **kwargs)
        history = result.pop("history", None)
        if args.history:
            from routekit.segment.atomic_write import atomic_write_text
            import json

            atomic_write_text(args.history, json.dumps(history, indent=1) + "\n")
    if args.json:
        print_json(result)
    else:
        print(format_table(result))
    return 0


def _common(p) -> None:
    p.add_argument("--env", choices=("office", "sail"), default="office", help="environment (default office)")
    p.add_argument("--data", help="data directory (SAIL)")
    p.add_argument("--stata", help="Stata floor directory the SAIL SDC tagger trains on (default: stata8 beside --data)")
    p.add_argument("--task", choices=("single", "paragraph"), default="single", help="SAIL task (default single)")
    p.add_argument("--train-limit", type=int, help="use at most this many training directions (per fold)")
    p.add_argument("--rounds", type=int, default=25, help="DAgger rounds N (default 25, as the paper)")
    p.add_argument("--epochs", type=int, default=2, help="passes over the aggregate per round (default 2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the tie-breaking generators (default 0)")
    p.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")


def register(sub) -> None:
    """Add the ``policy`` command group."""
    pp = sub.add_parser("policy", help="direction following in unknown maps (DAgger policy, imitation-learning paper)")
    psub = pp.add_subparsers(dest="policy_command", metavar="SUBCOMMAND")
    psub.required = True
    p = psub.add_parser("train", help="train a policy on all directions of an environment")
    _common(p)
    p.add_argument("--config", default="complete", help="Table I configuration (default complete)")
    p.add_argument("-o", "--output", required=True, help="policy file to write (JSON)")
    p.set_defaults(func=_cmd_train)
    p = psub.add_parser("eval", help="Table I: held-out success and mean error of each configuration")
    _common(p)
    p.add_argument("--model", help="evaluate this policy file instead of training per fold")
    p.add_argument("--configs", help="comma-separated subset of the configurations (default all seven)")
    p.add_argument("--history", help="write each fold's per-round DAgger history here (JSON)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_eval)
