"""``routekit policy train|eval|show``: the imitation-learning paper's DAgger policy on the office floors, SAIL and
Stata-style floor directories (``--env stata --data DIR``, :mod:`routekit.follow.stata.evaluation`)."""

from __future__ import annotations

import sys
from pathlib import Path

from routekit.segment.plumbing.cli import (
    add_jobs_options,
    add_path_argument,
    add_quiet_option,
    available_cores,
    print_json,
)
from routekit.segment.plumbing.errors import UsageError

__all__ = ["register", "demo"]


def _training(args):
    """The environments and the training episodes (with expert sub-goals) of ``--env``."""
    if args.env == "office":
        from routekit.backend.cli import default_corpus
        from routekit.segment.corpus import read_corpus

        from .environments import office_environments, office_episodes

        instructions = read_corpus(default_corpus())
        envs = office_environments(instructions=instructions)
        return envs, office_episodes(instructions, envs)
    if args.env == "stata":
        return _stata_training(args)
    from .environments import sail_environments, sail_episodes
    from .evaluation import sail_tagger

    if args.task == "both":
        raise UsageError("--task both is for `policy eval` without --model (one training, both tasks followed)")
    envs = sail_environments(_sail_dir(args))
    return envs, sail_episodes(_sail_dir(args), envs, sail_tagger(_stata_dir(args)), task=args.task)


def _stata_training(args):
    """A floor's environment and all its directions with gold SDCs and expert sub-goals."""
    from routekit.segment.stata import gold_annotator, load_stata_floor

    from .stata.environment import stata_environment, stata_episodes

    floor = load_stata_floor(_floor_dir(args))  # first: a map-only floor is refused before the map is built
    env = stata_environment(_floor_dir(args))
    gold = floor.annotations[gold_annotator(floor)]
    if args.stata_expert == "decoder":
        from .stata.planner import DecoderPlanner, decoder_episodes, with_planner
        from .stata.space_cache import space_of
        from .stata.training import train_decoder

        space = space_of(env)
        decoder, _, inner = train_decoder(space, floor, gold, sorted(gold), receding=True)
        planned = with_planner(env, DecoderPlanner(space, decoder, inner["unknown_cost"]["cost"]))
        return {env.name: planned}, decoder_episodes(planned, floor, gold, sorted(gold), decoder, space)
    return {env.name: env}, stata_episodes(env, floor, gold, cuts=args.stata_expert)


def _planned_envs(envs: dict, policy) -> dict:
    """Stata environments with the planner a saved policy's ``decoder`` features read (from its file)."""
    if not policy.planner:
        return envs
    from routekit.segment.plumbing.errors import ModelError

    from .stata.decoder import GlobalDecoder
    from .stata.planner import DecoderPlanner, with_planner
    from .stata.space_cache import space_of

    try:
        decoder = GlobalDecoder.from_json(policy.planner["decoder"])
        cost = float(policy.planner["unknown_cost"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(f"malformed policy file (planner: {exc})") from None
    return {name: with_planner(env, DecoderPlanner(space_of(env), decoder, cost)) for name, env in envs.items()}


def _planner_doc(envs: dict):
    """The planner of the training environments, as a policy file stores it (None without one)."""
    planner = next((getattr(e, "planner", None) for e in envs.values()), None)
    if planner is None:
        return None
    return {"decoder": planner.decoder.to_json(), "unknown_cost": planner.unknown_cost}


def _tagger_doc(args) -> dict:
    """The SDC tagger a Stata policy file carries (:attr:`routekit.follow.policy.LinearPolicy.tagger`): trained on
    the gold SDCs of every annotated direction of the training floor, as the decoder model file's
    (:func:`routekit.follow.stata.model_training.train_model`)."""
    from routekit.segment.stata import gold_annotator, load_stata_floor

    from .stata.training import fold_tagger

    floor = load_stata_floor(_floor_dir(args))
    annotator = gold_annotator(floor)
    gold = floor.annotations[annotator]
    if not args.quiet:
        print(
            f"training the SDC tagger the policy file keeps on the {len(gold)} directions {annotator} annotated",
            file=sys.stderr,
        )
    tagger = fold_tagger(floor, gold, sorted(gold))
    return {
        "crf": tagger.to_base64(),
        "floor": Path(floor.path).resolve().name,
        "directions": len(gold),
        "gold_annotator": annotator,
    }


def _policy_expert(policy) -> str:
    """The expert a Stata policy file was trained with (older files: the decoder's when it keeps a planner)."""
    return policy.params.get("stata_expert") or ("decoder" if policy.planner else "goal")


def _stata_model_episodes(args, tagger, cuts: str = "goal"):
    """A floor's environment and every direction with words, its SDCs from ``tagger`` (the policy file's), start
    heading unknown (for ``policy eval --model``): only ``directions.csv`` and ``map/`` are read, never the
    annotations."""
    from routekit.segment.stata import load_stata_floor

    from .stata.environment import stata_environment, stata_episodes

    floor = load_stata_floor(_floor_dir(args), annotations=False)
    env = stata_environment(_floor_dir(args))
    indices = [d.index for d in floor.directions if d.tokens]
    tagged = dict(zip(indices, tagger.predict([list(floor.directions[i].tokens) for i in indices])))
    episodes = stata_episodes(env, floor, tagged, indices=indices, expert=False, heading_unknown=True, cuts=cuts)
    # the goal as the only sub-goal: the corpus profile's route lengths
    profiled = stata_episodes(env, floor, tagged, indices=indices, cuts="goal")
    return {env.name: env}, episodes, {"env": env, "floor": floor, "indices": indices, "profiled": profiled}


def _check_inputs(args, *, annotations: bool = True) -> None:
    """Read what the command will read first, with light modules only, so that a bad floor or SAIL directory or
    policy file is reported in a fraction of a second, before the policy, scikit-learn and spaCy are imported
    (a Stata floor's annotations only with ``annotations``)."""
    if args.env == "stata":
        from routekit.segment.stata import load_stata_floor

        load_stata_floor(_floor_dir(args), annotations=annotations)
    elif args.env == "sail":
        from routekit.backend.sail import load_sail_maps

        load_sail_maps(_sail_dir(args))


def _floor_dir(args):
    if not args.data:
        raise UsageError("--env stata needs --data DIR (a Stata-style floor directory)")
    return args.data


def _sail_dir(args):
    if not args.data:
        raise UsageError("--env sail needs --data DIR (the SAIL data directory)")
    return args.data


def _stata_dir(args):
    from pathlib import Path

    from routekit.segment.plumbing.errors import DataDirError

    if args.stata:
        return args.stata
    guess = Path(args.data).resolve().parent / "stata8"
    if not guess.is_dir():
        raise DataDirError("the SAIL SDC tagger trains on a Stata floor directory: pass --stata DIR", path=guess)
    return guess


def _trainer_params(args, *, inner: bool = False) -> dict:
    """``--rounds``, ``--seed`` and ``--epochs`` (``inner`` only where the caller can select per fold)."""
    from .dagger import DEFAULT_EPOCHS

    epochs = args.epochs if args.epochs is not None else ("inner" if inner else DEFAULT_EPOCHS)
    if epochs == "inner" and not inner:
        raise UsageError("--epochs inner is for `policy eval --env office` (per-fold selection); give a number")
    if args.rounds is None:
        args.rounds = STATA_ROUNDS if args.env == "stata" else 25
    params = {"rounds": args.rounds, "epochs": epochs if epochs == "inner" else int(epochs), "seed": args.seed}
    learner = getattr(args, "learner", None)
    params["learner"] = learner or ("softmax" if args.env == "stata" else "subgradient")
    if args.env == "stata":
        from .stata.expert_reach import STATA_MAX_SDC_STEPS, STATA_MAX_STEPS

        params["max_steps"] = STATA_MAX_STEPS
        params["max_sdc_steps"] = STATA_MAX_SDC_STEPS
    return params


STATA_ROUNDS = 5
"""DAgger rounds on Stata floors when ``--rounds`` is not given (docs/stata-policy.md)."""


def _panels(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 8:
        import argparse

        raise argparse.ArgumentTypeError(f"expected a number of panels from 0 to 8, got {text!r}")
    return value


def _epochs(text: str):
    if text == "inner":
        return text
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        import argparse

        raise argparse.ArgumentTypeError(f"expected a positive number or 'inner', got {text!r}")
    return value


def _cmd_train(args) -> int:
    if args.config == GLOBAL_DECODER:
        return _train_decoder_model(args)
    if args.data and len(args.data) > 1:
        raise UsageError("--data is given once, except with --env stata --config global-decoder")
    args.data = args.data[0] if args.data else None
    _check_inputs(args)
    from .dagger import DaggerTrainer

    envs, episodes = _training(args)
    if args.train_limit:
        episodes = episodes[:: max(1, len(episodes) // args.train_limit)][: args.train_limit]
    params = _trainer_params(args)
    print(f"training on {len(episodes)} {args.env} directions, {args.rounds} DAgger rounds", file=sys.stderr)
    trainer = DaggerTrainer(config=args.config, jobs=args.jobs, progress=not args.quiet, **params)
    trainer.fit(envs, episodes)
    trainer.policy_.planner = _planner_doc(envs)
    if args.env == "stata":
        trainer.policy_.tagger = _tagger_doc(args)
        trainer.policy_.params["stata_expert"] = args.stata_expert  # how eval --model cuts its episodes
    trainer.policy_.save(args.output, args.env)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


GLOBAL_DECODER = "global-decoder"
"""``policy train --config``'s value for the known-map decoder (:mod:`routekit.follow.stata.model_file`)."""


def _train_decoder_model(args) -> int:
    """``policy train --env stata --config global-decoder``: the decoder model file (:func:`routekit.follow
    .stata.model_training.train_model`; the tagger on every ``--data`` floor, the decoder on the first)."""
    if args.env != "stata":
        raise UsageError(
            "--config global-decoder trains the known-map decoder of Stata-style floors: give --env stata --data DIR"
        )
    if not args.data:
        raise UsageError(
            "--config global-decoder needs --data DIR (a Stata-style floor directory; give it again for more floors)"
        )
    from .stata.model_file import save_model
    from .stata.model_training import train_model

    model = train_model(args.data, progress=not args.quiet)
    save_model(model, args.output)
    from .features import _similarity_scorer

    _similarity_scorer().save()  # the training floors' landmark words against their labels, for later decodes
    print(
        f"wrote {args.output} (decoder trained on {model.settings['decoder_directions']} directions of "
        f"{model.settings['decoder_floor']}, {model.settings['epochs']} passes chosen inside; SDC tagger on "
        f"{model.settings['tagger_directions']} directions of {', '.join(model.settings['tagger_floors'])})",
        file=sys.stderr,
    )
    return 0


def _eval_decoder_model(args) -> int:
    """``policy eval --env stata --model DECODER-MODEL``: the model's rows on every annotated direction of the
    floor (:func:`routekit.follow.stata.model_evaluation.evaluate_model`; nothing trained)."""
    from routekit.segment.stata import load_stata_floor

    from .stata.model_evaluation import format_model_table
    from .stata.model_file import model_from_document, read_model_document

    if args.env != "stata":
        raise UsageError(f"--model is a Stata decoder model: give --env stata, not --env {args.env}")
    doc = read_model_document(args.model)  # a bad model file is reported before the decoder is imported
    floor = load_stata_floor(_floor_dir(args))
    from .stata.environment import stata_environment
    from .stata.model_evaluation import evaluate_model

    model = model_from_document(doc, args.model)
    env = stata_environment(_floor_dir(args))
    result = evaluate_model(model, env, floor, progress=not args.quiet, predictions=bool(args.predictions))
    predictions = result.pop("predictions", None)
    held = "trained on this floor: not held out" if result["trained_on_this_floor"] else "not trained on this floor"
    result = {
        "env": "stata",
        "data": str(args.data),
        "model": str(args.model),
        "protocol": f"the given decoder model on every annotated direction of the floor (nothing trained here; "
        f"the model was {held}); SDCs from the model's tagger, gold SDCs for the gold row, the "
        f"start heading decoded",
        **result,
    }
    if args.predictions:
        _write_predictions(args.predictions, predictions)
    if args.json:
        print_json(result)
    else:
        print(format_model_table(result))
    return 0


def _cmd_eval(args) -> int:
    if args.model:
        from .stata.model_file import model_kind

        if model_kind(args.model) == "decoder":
            return _eval_decoder_model(args)
    if args.kbest is not None and (args.env != "office" or args.model or args.kbest < 0):
        raise UsageError(
            "--kbest is for `policy eval --env office` without --model and takes a count >= 0 (0: no "
            "chunking-selection row)"
        )
    if args.model and args.predictions:
        raise UsageError(
            "--predictions is for the per-fold evaluation (no --model) or, with --env stata, a decoder model file"
        )
    if args.model:
        from .policy import LinearPolicy

        policy, env_name = LinearPolicy.load(args.model)  # a bad policy file is reported before the heavy imports
        if env_name != args.env:
            raise UsageError(f"--model was trained on {env_name!r}, not {args.env!r}")
        tagger = policy.sdc_tagger(args.model) if args.env == "stata" else None  # and a bad tagger in it
    _check_inputs(args, annotations=not args.model)
    from .evaluation import evaluate_office, evaluate_sail, follow_all, format_table, score_rollouts

    if args.model:
        envs, episodes, stata = (
            _stata_model_episodes(args, tagger, _policy_expert(policy))
            if args.env == "stata"
            else (*_training(args), None)
        )
        envs = _planned_envs(envs, policy)
        ends = follow_all(
            envs,
            episodes,
            policy.features,
            policy,
            jobs=args.jobs,
            full_map=policy.params.get("config") == "full-map",
            max_steps=policy.params.get("max_steps", 40),
            max_sdc_steps=policy.params.get("max_sdc_steps", 8),
        )
        ok, err = score_rollouts(envs, episodes, ends)
        sdcs = {
            "office": "gold-chunk SDCs",
            "sail": "SDC-tagger SDCs",
            "stata": "SDCs of the policy file's SDC tagger, the floor's annotations not read; start heading "
            "unknown: each heading towards a neighbour of the start tried",
        }[args.env]
        held = "not held out" if args.env != "stata" else "not held out on the floor the file was trained on"
        result = {
            "env": args.env,
            "protocol": f"the given model on every direction ({sdcs}; {held})",
            "rows": [
                {
                    "config": "model",
                    "success": round(100 * sum(ok) / len(ok), 2),
                    "mean_error_m": round(sum(err) / len(err), 2),
                    "n": len(ok),
                }
            ],
        }
        if stata is not None:
            from .stata.corpus_profile import corpus_profile
            from .stata.criteria import within_fractions
            from .stata.environment import follower_ceiling, route_breakdown

            floor, indices = stata["floor"], stata["indices"]
            result["data"] = str(args.data)
            result["tagger"] = {k: v for k, v in policy.tagger.items() if k != "crf"}
            result["rows"][0].update(within_fractions(err))
            result["per_route"] = {"model": route_breakdown(floor, indices, ok, err)}
            ceiling = follower_ceiling(floor)
            if ceiling:
                judged = [i for i in indices if i in ceiling]
                result["followers_per_route"] = route_breakdown(floor, judged, [ceiling[i] for i in judged])
            result["corpus"] = {**corpus_profile(stata["env"], stata["profiled"]), "sdcs": "the policy file's tagger"}
    else:
        configs = args.configs.split(",") if args.configs else None
        kwargs = {"configs": configs} if configs else {}
        if args.env == "stata":
            from .stata.evaluation import evaluate_stata
            from .stata.protocol import StataProtocol

            result = evaluate_stata(
                _floor_dir(args),
                jobs=args.jobs,
                splits=args.splits,
                progress=not args.quiet,
                split_rounds=args.split_rounds,
                cuts=args.stata_expert,
                protocol=StataProtocol(args.protocol),
                predictions=bool(args.predictions),
                **_trainer_params(args),
                **kwargs,
            )
            if args.predictions:
                _write_predictions(args.predictions, result.pop("predictions", []))
        elif args.env == "office":
            result = evaluate_office(
                jobs=args.jobs,
                train_limit=args.train_limit,
                progress=not args.quiet,
                kbest=5 if args.kbest is None else args.kbest,
                predictions=bool(args.predictions),
                **_trainer_params(args, inner=True),
                **kwargs,
            )
        else:
            result = evaluate_sail(
                _sail_dir(args),
                stata_dir=_stata_dir(args),
                task=args.task,
                jobs=args.jobs,
                train_limit=args.train_limit,
                progress=not args.quiet,
                predictions=bool(args.predictions),
                **_trainer_params(args),
                **kwargs,
            )
        if args.predictions and args.env != "stata":
            _write_predictions(args.predictions, result.pop("predictions", []), "test items")
        history = result.pop("history", None)
        if args.history:
            import json

            from routekit.segment.plumbing.atomic_write import atomic_write_text

            atomic_write_text(args.history, json.dumps(history, indent=1) + "\n")
    if args.json:
        print_json(result)
    elif "rows" in result:
        print(format_table(result))
    else:
        print("\n\n".join(f"{task}:\n{format_table(r)}" for task, r in result.items()))
    return 0


def _write_predictions(path, predictions, what: str = "directions") -> None:
    """One JSON line per prediction record, sorted keys: Stata's per test direction (its id, route, subject, each
    row's end node, the swapped-words end, the decoded start heading and segments); office's and SAIL's per
    (test item, row) (:func:`routekit.follow.evaluation.evaluate_folds`)."""
    import json

    from routekit.segment.plumbing.atomic_write import atomic_write_text

    atomic_write_text(path, "".join(json.dumps(p, sort_keys=True) + "\n" for p in predictions))
    print(f"wrote {path} ({len(predictions)} {what})", file=sys.stderr)


def _cmd_decode(args) -> int:
    """``policy decode``: decode a typed sentence (``--text``, with ``--model``) or one corpus direction with the
    global decoder (a model file's, or one trained on every route but the direction's own) and draw or print it."""
    if args.env != "stata":
        raise UsageError("policy decode decodes a Stata-style floor: give --env stata --data DIR")
    if args.output is None and not args.json:
        raise UsageError("give -o PICTURE, --json, or both")
    if args.text is not None:
        return _decode_text(args)
    if args.start is not None:
        raise UsageError("--start is for --text: a corpus direction starts from its own start region")
    from routekit.segment.plumbing.errors import CorpusError
    from routekit.segment.stata import load_stata_floor

    doc = None
    if args.model:
        from .stata.model_file import read_model_document

        doc = read_model_document(args.model)  # a bad model file is reported before the decoder is imported
    floor = load_stata_floor(_floor_dir(args))  # a bad floor directory is reported before the decoder is imported
    from routekit.segment.stata import gold_annotator

    from .decoded_figure import draw_decoded
    from .stata.environment import route_name, stata_environment
    from .stata.space_cache import cached_space, space_of
    from .stata.training import fold_tagger, train_decoder
    from .stata.typed_sentence import decoded_json

    env = stata_environment(_floor_dir(args))
    gold = floor.annotations[gold_annotator(floor)]
    idx = sorted(gold)
    number = 0 if args.direction is None else args.direction
    kind = args.sdcs or "gold"
    if not 0 <= number < len(floor.directions) or number not in gold:
        raise CorpusError(
            f"no annotated direction {number} (0-{len(floor.directions) - 1})",
            path=Path(_floor_dir(args)) / "directions.csv",
        )
    d = floor.directions[number]
    space = space_of(env) if doc is None else cached_space(env)
    if doc is not None:
        from .stata.model_file import model_from_document

        model = model_from_document(doc, args.model)
        decoder, chosen, tagger = model.decoder, model.settings.get("epochs"), model.tagger
        trained = f"the decoder of {Path(args.model).name}"
    else:
        train = [i for i in idx if route_name(floor.directions[i]) != route_name(d)]
        decoder, chosen, _ = train_decoder(space, floor, gold, train)
        tagger = fold_tagger(floor, gold, train) if kind == "tagger" else None
        trained = "decoder trained on the other routes"
    sdcs = gold[number] if kind == "gold" else tagger.predict([list(d.tokens)])[0]
    decoded = decoder.decode(space, sdcs, d.start_region, heading=args.heading)
    described = decoded_json(decoder, space, d.tokens, sdcs, decoded)
    if args.output:
        draw_decoded(
            env,
            decoded,
            sdcs,
            d.goal_region,
            args.output,
            title=f"{env.name}: direction {d.index} ({d.subject}, {route_name(d)}), {kind} SDCs, {trained}",
            caption=d.text,
            grounded=[[g["object"] for g in s["grounded"]] for s in described["sdcs"]],
            start_region=d.start_region,
        )
        print(f"wrote {args.output}", file=sys.stderr)
    err = env.region_distance(d.goal_region, decoded.end)
    if args.json:
        print_json(
            {
                "direction": d.index,
                "route": route_name(d),
                "sdcs": kind,
                "end": decoded.end,
                "error_m": round(err, 2),
                "success": err <= env.success_radius,
                "start_heading": round(decoded.start_heading, 1),
                "epochs": chosen,
                "segments": [list(seg) for seg in decoded.segments],
                "model": None if args.model is None else str(args.model),
                "path": described["path"],
                "decoded_sdcs": described["sdcs"],
                "output": None if args.output is None else str(args.output),
            }
        )
    return 0


def _decode_text(args) -> int:
    """``policy decode --text``: tokenise, tag with the model's tagger, decode from ``--start`` over the floor's
    map (the floor's directions are never read)."""
    if args.direction is not None:
        raise UsageError("--text and --direction both give the words to decode: give one")
    if args.sdcs is not None:
        raise UsageError("--sdcs is for --direction: a typed sentence's SDCs come from the model's tagger")
    if not args.model:
        raise UsageError("--text needs --model FILE (`policy train --env stata --config global-decoder` writes one)")
    if args.start is None:
        raise UsageError("--text needs --start REGION (the region of the floor's map/regions.tag it starts from)")
    from .stata.model_file import read_model_document

    doc = read_model_document(args.model)  # a bad model file is reported before the decoder is imported
    from .stata.environment import stata_environment
    from .stata.model_file import model_from_document
    from .stata.space_cache import cached_space
    from .stata.typed_sentence import check_region, decode_text, decoded_json

    env = stata_environment(_floor_dir(args))
    check_region(env, args.start)
    model = model_from_document(doc, args.model)
    space = cached_space(env)
    tokens, sdcs, decoded = decode_text(model, space, args.text, args.start, heading=args.heading)
    described = decoded_json(model.decoder, space, tokens, sdcs, decoded)
    from .features import _similarity_scorer

    _similarity_scorer().save()  # the next sentence with these words on this map opens no WordNet
    if args.output:
        from .decoded_figure import draw_decoded

        heading = "start heading decoded" if args.heading is None else f"start heading {args.heading:g} deg given"
        draw_decoded(
            env,
            decoded,
            sdcs,
            None,
            args.output,
            title=f"{env.name}: a typed sentence from {args.start}, {len(sdcs)} SDCs of the model's tagger, {heading}",
            caption=args.text,
            grounded=[[g["object"] for g in s["grounded"]] for s in described["sdcs"]],
            start_region=args.start,
        )
        print(f"wrote {args.output}", file=sys.stderr)
    if args.json:
        print_json(
            {
                "data": str(args.data),
                "model": str(args.model),
                "text": args.text,
                "tokens": tokens,
                "start_region": args.start,
                "heading": args.heading,
                **described,
                "output": None if args.output is None else str(args.output),
            }
        )
    return 0


def _cmd_show(args) -> int:
    _check_inputs(args)
    from routekit.segment.plumbing.errors import CorpusError

    from .policy import LinearPolicy
    from .stata.model_file import model_kind

    if model_kind(args.model) == "decoder":
        raise UsageError(f"{args.model} is a decoder model file: `policy decode --model FILE` draws its decodes")
    policy, env_name = LinearPolicy.load(args.model)  # a bad policy file is reported before matplotlib is imported
    if env_name != args.env:
        raise UsageError(f"--model was trained on {env_name!r}, not {args.env!r}")
    from .draw import draw_rollout

    if args.env == "stata":  # no training: the saved planner (if any), the directions' gold SDCs
        from routekit.segment.stata import gold_annotator, load_stata_floor

        from .stata.environment import stata_environment, stata_episodes

        env = stata_environment(_floor_dir(args))
        floor = load_stata_floor(_floor_dir(args))
        envs = _planned_envs({env.name: env}, policy) if policy.planner else {env.name: env}
        episodes = stata_episodes(
            envs[env.name],
            floor,
            floor.annotations[gold_annotator(floor)],
            expert=False,
            cuts=_policy_expert(policy),
            heading_unknown=True,
        )
    else:
        envs, episodes = _training(args)
    if args.direction:
        found = [e for e in episodes if e.id == args.direction]
        if not found:
            raise CorpusError(f"no direction with id {args.direction!r}")
        ep = found[0]
    else:
        ep = episodes[0]
    params = {
        "full_map": policy.params.get("config") == "full-map",
        "max_steps": policy.params.get("max_steps", 40),
        "max_sdc_steps": policy.params.get("max_sdc_steps", 8),
    }
    trace = _shown_trace(envs[ep.env], ep, policy, params)
    draw_rollout(envs[ep.env], trace, args.output, title=f"{ep.env}: {ep.id}", caption=ep.text, panels=args.panels)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


def _shown_trace(env, ep, policy, params):
    """The rollout ``policy show`` draws: an episode whose start heading is unknown (Stata) is followed from each
    of the start's headings and the rollout of least mean chosen cost is kept, as evaluation does
    (:func:`routekit.follow.evaluation.follow_all`) -- never the heading towards the goal."""
    from dataclasses import replace

    import numpy as np

    from routekit.backend.maps import Pose

    from .rollout import follow_dir

    if ep.group != "heading-unknown":
        return follow_dir(env, ep, policy.features, _policy_actor(policy), **params)
    best = None
    for h in env.start_headings(ep.start.place):
        costs: list = []

        def actor(B, active, actions, expert, costs=costs):
            c = policy.costs(B, active)
            k = int(np.argmin(c))
            costs.append(float(c[k]))
            return k

        trace = follow_dir(env, replace(ep, start=Pose(ep.start.place, h)), policy.features, actor, **params)
        score = float(np.mean(costs)) if costs else 0.0
        if best is None or score < best[0] - 1e-12:
            best = (score, trace)
    return best[1]


def _policy_actor(policy):
    import numpy as np

    return lambda B, active, actions, expert: int(np.argmin(policy.costs(B, active)))


def demo(*, output, stage=lambda name: None, quiet: bool = False, **_) -> None:
    """The policy part of ``routekit demo`` (registered in the ``routekit.demo`` entry-point group, so that
    backend never imports follow): train a small DAgger policy on floors a and b, follow floor c's directions
    (held-out map, gold-chunk SDCs), print the success and draw Fig. 6 for one direction. ``stage(name)`` announces
    each of :attr:`demo.stages <demo>` as it starts.

    The rollouts run on 2 processes (the workers the front-end comparison started); the figures do not depend on
    the number of processes."""
    from pathlib import Path

    from routekit.backend.cli import default_corpus
    from routekit.segment.corpus import read_corpus

    from .dagger import DaggerTrainer
    from .draw import draw_rollout
    from .environments import office_environments, office_episodes
    from .evaluation import follow_all, score_rollouts
    from .rollout import follow_dir

    stage(demo.stages[0])
    instructions = read_corpus(default_corpus())
    envs = office_environments(instructions=instructions)
    episodes = office_episodes(instructions, envs)
    train = [e for e in episodes if e.env != "floor-c"][::5]
    test = [e for e in episodes if e.env == "floor-c"]
    print(
        f"\n== direction following in an unknown map (imitation-learning paper): DAgger, {DEMO_ROUNDS} rounds, "
        f"{len(train)} directions of floors a and b; {len(test)} directions of floor c",
        flush=True,
    )
    trainer = DaggerTrainer(rounds=DEMO_ROUNDS, jobs=2, progress=not quiet).fit(envs, train)
    stage(demo.stages[1])
    ends = follow_all(envs, test, trainer.features_, trainer.policy_, **trainer._rollout_params())
    ok, err = score_rollouts(envs, test, ends)
    print(
        f"reached the goal office in {100 * sum(ok) / len(ok):.2f} % of floor c's directions "
        f"(mean error {sum(err) / len(err):.2f} m)"
    )
    ep = next((e for e, hit in zip(test, ok) if hit and len(e.sdcs) >= 3), test[0])
    trace = follow_dir(envs[ep.env], ep, trainer.features_, _policy_actor(trainer.policy_))
    picture = Path(output) / f"policy-{ep.id}.png"
    draw_rollout(envs[ep.env], trace, picture, title=f"{ep.env}: {ep.id}", caption=ep.text)
    print(f"== picture: {picture}")


DEMO_ROUNDS = 3
"""DAgger rounds of the demo's policy: 3, not 5, so that the demo fits its 60 s on 2 cores (issue 28; on floor c
the policy reaches 43.33 % with 3 rounds and 44.67 % with 5 -- the demo shows the method, not a reported figure)."""

demo.stages = (
    f"DAgger policy (imitation-learning paper): {DEMO_ROUNDS} rounds on 60 directions of floors a and b, 2 jobs",
    "the policy follows floor c's 150 directions through a map it discovers; Fig. 6 of one of them",
)


def _where_options(p, *, several_data: bool = False) -> None:
    """--env and --data: the environment and its data or floor directory (every ``policy`` sub-command)."""
    p.add_argument("--env", choices=("office", "sail", "stata"), default="office", help="environment (default office)")
    if several_data:
        add_path_argument(
            p,
            "--data",
            kind="dir",
            action="append",
            help="data directory (SAIL) or floor directory (stata); --config global-decoder takes it "
            "more than once: the SDC tagger trains on every floor's annotated directions, the "
            "decoder on the first floor's (it learns over one floor's map)",
        )
    else:
        add_path_argument(p, "--data", kind="dir", help="data directory (SAIL) or floor directory (stata)")


def _sail_options(p) -> None:
    """--stata and --task: the floor the SAIL SDC tagger trains on and the SAIL task (the sub-commands that build
    SAIL episodes: train, eval, show)."""
    add_path_argument(
        p,
        "--stata",
        kind="dir",
        what="floor directory",
        help="Stata floor directory the SAIL SDC tagger trains on (default: stata8 beside --data)",
    )
    p.add_argument(
        "--task",
        choices=("single", "paragraph", "both"),
        default="single",
        help="SAIL task (default single; eval's 'both' follows both with the same trained policies)",
    )


def _training_options(p) -> None:
    """How DAgger trains: --train-limit, --rounds, --stata-expert, --epochs, --learner, --seed and --jobs /
    --scheduler (the sub-commands that train a policy: train, eval)."""
    p.add_argument("--train-limit", type=int, help="use at most this many training directions (per fold)")
    p.add_argument(
        "--rounds",
        type=int,
        default=None,
        help="DAgger rounds N (default 25, as the paper; 5 on Stata floors, where more rounds did not "
        "help and 25 do not fit the defaults' 15 minutes)",
    )
    p.add_argument(
        "--stata-expert",
        choices=("decoder", "goal", "aligned"),
        default="goal",
        help="Stata floors: the expert's sub-goals -- each SDC's end on the global decoder's alignment "
        "that reaches the goal (the decoder trained on the training directions; adds its planner "
        "features), the goal for the last SDC only (default: the expert reaches it on every "
        "training direction and the policy fits it, docs/stata-policy.md), or the path cut per SDC "
        "by landmark alignment",
    )
    p.add_argument(
        "--epochs",
        type=_epochs,
        default=None,
        help="passes over the aggregate per round: a number, or 'inner' (office eval's default: chosen "
        "per fold on its training floors); default 2 elsewhere",
    )
    p.add_argument(
        "--learner",
        choices=("subgradient", "softmax"),
        default=None,
        help="how each DAgger round fits the aggregate: Eq. 11's subgradient passes (default on office "
        "and SAIL) or the softmax ranking learner over each state's candidates (default on Stata "
        "floors, where the subgradient passes did not fit the expert: docs/stata-policy.md)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the tie-breaking generators (default 0)")
    cores = available_cores()
    add_jobs_options(
        p,
        default=cores,
        help=f"parallel processes (default: the cores available, at most 8; here {cores}); results do not depend on it",
    )


def register(sub) -> None:
    """Add the ``policy`` command group."""
    from .stata.protocol import StataProtocol

    pp = sub.add_parser("policy", help="direction following in unknown maps (DAgger policy, imitation-learning paper)")
    psub = pp.add_subparsers(dest="policy_command", metavar="SUBCOMMAND")
    psub.required = True
    p = psub.add_parser(
        "train",
        help="train a policy on all directions of an environment (or, with --env stata "
        "--config global-decoder, the known-map decoder and its SDC tagger)",
    )
    _where_options(p, several_data=True)
    _sail_options(p)
    _training_options(p)
    p.add_argument(
        "--config",
        default="complete",
        help="Table I configuration (default complete), or global-decoder (--env stata): the global "
        "decoder with its SDC tagger, written as a decoder model file (docs/stata-decoder.md)",
    )
    add_path_argument(
        p,
        "-o",
        "--output",
        kind="out-file",
        required=True,
        help="policy file to write (JSON; --env stata: with the decoder its features read and an SDC "
        "tagger trained on the floor's gold SDCs), or the decoder model file with --config "
        "global-decoder",
    )
    add_quiet_option(p)
    p.set_defaults(func=_cmd_train)
    p = psub.add_parser("eval", help="Table I: held-out success and mean error of each configuration")
    _where_options(p)
    _sail_options(p)
    _training_options(p)
    add_path_argument(
        p,
        "--model",
        kind="file",
        what="model file",
        help="evaluate this policy file instead of training per fold (--env stata: every direction "
        "of --data, SDCs from the file's tagger; the floor needs directions.csv and map/ only); "
        "or, with --env stata, a decoder model file (`policy train --config global-decoder`): its "
        "rows on every annotated direction of --data, nothing trained",
    )
    p.add_argument("--configs", help="comma-separated subset of the configurations (default all seven)")
    add_path_argument(p, "--history", kind="out-file", help="write each fold's per-round DAgger history here (JSON)")
    p.add_argument(
        "--splits",
        type=int,
        default=0,
        help="stata: random splits of the start split's sizes, each trained as Table I's rows (Fig. 5; "
        "default 0; the paper's 150 take about an hour on 2 cores, see docs/stata-policy.md)",
    )
    p.add_argument(
        "--kbest",
        type=int,
        default=None,
        help="office: follow the CRF's K best chunkings of each test direction and report the one a "
        "selector trained on the training floors picks (row complete+chunking-selection; default 5, "
        "0 for none)",
    )
    p.add_argument(
        "--split-rounds", type=int, help="stata: DAgger rounds of each random split's policy (default --rounds)"
    )
    p.add_argument(
        "--protocol",
        choices=[p.value for p in StataProtocol],
        default=StataProtocol.START_SPLIT.value,
        help="stata: the paper's start split (default), each route held out in turn, or each route held "
        "out with every route that shares a region with it (the transfer proxy)",
    )
    add_path_argument(
        p,
        "--predictions",
        kind="out-file",
        metavar="FILE",
        help="write every test item's end and goal, by row and fold (JSON lines; stata: also the start "
        "heading and segments), for tests/rescore.py",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_quiet_option(p)
    p.set_defaults(func=_cmd_eval)
    p = psub.add_parser(
        "decode",
        help="stata: decode a typed sentence (--text, with --model) or one corpus direction "
        "over the known map with the global decoder and draw or print it",
    )
    _where_options(p)
    add_path_argument(
        p,
        "--model",
        kind="file",
        what="decoder model file",
        help="a decoder model file (`policy train --env stata --config global-decoder`); without it "
        "--direction trains a decoder on the other routes",
    )
    p.add_argument(
        "--text",
        help="a sentence to follow (needs --model and --start): tokenised as the corpus "
        "directions are, SDCs from the model's tagger; only the floor's map is read",
    )
    p.add_argument("--start", metavar="REGION", help="--text: the start region (a name in DIR/map/regions.tag)")
    p.add_argument(
        "--heading",
        type=float,
        metavar="DEG",
        help="start heading in degrees counter-clockwise from +x (map east; 90 = north): the start "
        "place's facing nearest it (default: decoded with the rest)",
    )
    p.add_argument(
        "--direction", type=int, default=None, help="index of the direction in directions.csv order (default 0)"
    )
    p.add_argument(
        "--sdcs",
        choices=("gold", "tagger"),
        default=None,
        help="--direction: decode the gold SDCs (default) or a tagger's (the model's, or one trained on "
        "the other routes)",
    )
    add_path_argument(
        p,
        "-o",
        "--output",
        kind="out-file",
        help="picture to write (.png, .svg, .pdf): the map, the path, the SDC ends numbered, the "
        "grounded landmarks, the start region (and the goal region of a corpus direction)",
    )
    p.add_argument("--json", action="store_true", help="print the decoded path as JSON")
    p.set_defaults(func=_cmd_decode)
    p = psub.add_parser("show", help="draw one direction followed by a policy (the paper's Fig. 6)")
    _where_options(p)
    _sail_options(p)
    add_path_argument(p, "--model", kind="file", what="policy file", required=True, help="policy file")
    p.add_argument("--direction", help="id of the direction (default: the first)")
    p.add_argument(
        "--panels",
        type=_panels,
        default=0,
        metavar="N",
        help="draw a strip of up to N panels over the decisions, each to the end of one SDC, with the map "
        "known then (as the paper's Fig. 6; default 0: one picture of the whole rollout)",
    )
    add_path_argument(p, "-o", "--output", kind="out-file", required=True, help="picture to write (.png, .svg, .pdf)")
    p.set_defaults(func=_cmd_show)
