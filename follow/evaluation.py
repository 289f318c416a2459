"""Table I of the imitation-learning paper on routekit's environments: measures and the seven configurations.

Measures (pure functions of finished rollouts): *success* is the environment's own test (office: the final place
is the goal office's door) and the *error* its distance (office: metres, straight line from the final place to the
goal office's door); both are averaged over test directions, success in percent.

Office protocol: **held out by map** (leave one floor out: train on the directions of two floors, test on the
third's, pool the three test sets), so every test direction is followed through a floor the policy never saw.
Each fold trains the CRF front end on the training floors' instructions only; test SDCs are ``to_sdcs`` over the
CRF's chunks. The policy is trained on the training directions' gold-chunk SDCs (their expert sub-goals need the
gold chunks). Besides Table I's seven rows, ``complete+gold-chunks`` follows the test directions' gold-chunk SDCs
with the complete policy (the oracle front end), and ``complete+chunking-selection`` follows the CRF's k best
chunkings of each test direction with the complete policy and reports the one a selector trained on the training
floors chooses (:mod:`routekit.follow.chunking_selection`).

``random-destination`` is the expectation for a destination drawn uniformly from the test floor's places
(complete graph knowledge, as the paper's footnote): success = the share of places that are the goal door, error =
the mean distance of all places to it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from joblib import delayed

from routekit.segment.plumbing.errors import ParameterError
from routekit.segment.plumbing.parallel import run_parallel

from .dagger import DEFAULT_EPOCHS, LEARNERS, DaggerTrainer, beta_schedule, rollout_many
from .environments import Environment, Episode
from .features import ABLATIONS

__all__ = [
    "CONFIGS",
    "EVALUATED_CONFIGS",
    "PAPER_TABLE1",
    "EPOCH_CANDIDATES",
    "inner_epoch_selection",
    "score_rollouts",
    "random_destination",
    "table_row",
    "fold_config",
    "evaluate_office",
    "format_table",
]

CONFIGS = ("complete", "full-map", "no-similarity", "no-stop", "no-verbs-relations", "supervised", "random-destination")
PAPER_TABLE1 = {
    "complete": (79.0, 2.39),
    "full-map": (85.0, 3.35),
    "no-similarity": (64.0, 4.44),
    "no-stop": (50.0, 7.15),
    "no-verbs-relations": (36.0, 16.56),
    "supervised": (71.0, 7.38),
    "random-destination": (5.0, 32.79),
}
"""The paper's Table I: (success within 5 m in %, mean error in m), Stata floor, 14 test directions."""

EVALUATED_CONFIGS = CONFIGS + tuple(a for a in ABLATIONS if a not in CONFIGS)
"""The configurations the office and SAIL evaluations accept: Table I's seven (:data:`CONFIGS`) and the other
ablations of :data:`routekit.follow.features.ABLATIONS` (``no-decoder``)."""


def score_rollouts(envs: dict, episodes: Sequence[Episode], ends) -> tuple[list[bool], list[float]]:
    """Per-episode success and error of the end poses."""
    ok = [bool(envs[e.env].success(e, p)) for e, p in zip(episodes, ends)]
    err = [float(envs[e.env].error(e, p)) for e, p in zip(episodes, ends)]
    return ok, err


def random_destination(envs: dict, episodes: Sequence[Episode]) -> tuple[float, float]:
    """Expected success (share) and error of a uniformly random pose (place, and heading on a grid) as the
    destination, averaged over episodes."""
    from routekit.backend.maps import Pose

    succ, errs = [], []
    for e in episodes:
        env: Environment = envs[e.env]
        headings = [0.0] if env.heading_step is None else list(np.arange(0.0, 360.0, env.heading_step))
        poses = [Pose(p, h) for p in env.nodes for h in headings]
        succ.append(np.mean([env.success(e, p) for p in poses]))
        errs.append(np.mean([env.error(e, p) for p in poses]))
    return float(np.mean(succ)), float(np.mean(errs))


def table_row(config: str, per_fold: dict, *, average: bool) -> dict:
    """One Table I row from each fold's ``(success share, mean error, n)``: pooled over the test items, or (with
    ``average``) the mean of the folds' figures, as SAIL's published protocol averages its three maps."""
    folds = {f: v for f, v in per_fold.items() if v[2]}
    n = sum(v[2] for v in folds.values())
    if not n:
        return {"config": config, "success": 0.0, "mean_error_m": 0.0, "n": 0, "per_fold": {}}
    if average:
        success = float(np.mean([v[0] for v in folds.values()]))
        error = float(np.mean([v[1] for v in folds.values()]))
    else:
        success = sum(v[0] * v[2] for v in folds.values()) / n
        error = sum(v[1] * v[2] for v in folds.values()) / n
    return {
        "config": config,
        "success": round(100.0 * success, 2),
        "mean_error_m": round(error, 2),
        "n": n,
        "per_fold": {
            f: {"success": round(100.0 * v[0], 2), "mean_error_m": round(v[1], 2), "n": v[2]}
            for f, v in sorted(folds.items())
        },
    }


def follow_all(
    envs: dict, episodes: Sequence[Episode], features, policy, *, seed: int = 0, jobs: int = 1, **rollout_params
) -> list:
    """End poses of the policy on every episode. An episode whose start heading is unknown (``group ==
    "heading-unknown"``) is followed from each of its environment's :meth:`~Environment.start_headings` (SAIL's
    four grid headings; on a roadmap, the headings towards the start's neighbours) and the rollout with the lowest
    mean cost of its chosen actions is kept (``sail eval``'s "try the four headings, keep the best-scoring"
    convention)."""
    from dataclasses import replace

    from routekit.backend.maps import Pose

    expanded, owner = [], []
    for k, e in enumerate(episodes):
        if e.group == "heading-unknown":
            for h in envs[e.env].start_headings(e.start.place):
                expanded.append(replace(e, start=Pose(e.start.place, h)))
                owner.append(k)
        else:
            expanded.append(e)
            owner.append(k)
    res = rollout_many(
        envs, expanded, features, policy, jobs=jobs, seed=seed, round_=10_000, cost=True, **rollout_params
    )
    best: dict[int, tuple] = {}
    for k, r in zip(owner, res):
        score = r[4]
        if k not in best or score < best[k][0] - 1e-12:
            best[k] = (score, r[1])
    return [best[k][1] for k in range(len(episodes))]


EPOCH_CANDIDATES = (2, 5, 10, 20)
"""The passes per DAgger round :func:`inner_epoch_selection` chooses among."""


def inner_epoch_selection(
    envs: dict,
    episodes_by_map: dict,
    *,
    candidates: Sequence[int] = EPOCH_CANDIDATES,
    rounds: int = 3,
    jobs: int = 1,
    seed: int = 0,
    progress: bool = True,
) -> dict:
    """Choose the learner's passes per round for each leave-one-map-out fold without reading its test map.

    For every ordered pair of maps (G, H) and every candidate, a policy trained on G's directions (the supervised
    learner, ``rounds`` rounds, to keep the selection cheap) follows H's (gold SDCs; success as the environment
    measures it). Fold F (test map F) takes the candidate with the best mean success over the pairs that avoid
    F (ties: fewer passes); with three maps those are its two training maps, each validated on the other.
    Returns ``{fold: {"inner_success": {candidate: %}, "chosen": candidate}}`` and, under ``"*"``, the mean over
    every pair (the value the other environments default to, :data:`routekit.follow.dagger.DEFAULT_EPOCHS`).
    """
    maps = sorted(episodes_by_map)
    tasks = [
        delayed(_inner_pair)(
            envs, episodes_by_map[g], {h: episodes_by_map[h] for h in maps if h != g}, g, e, rounds, seed
        )
        for g in maps
        for e in candidates
    ]
    results = run_parallel(
        tasks,
        jobs=jobs,
        progress=progress,
        name="policy eval: epoch selection (train map x passes)",
        describe=lambda r: f"train {r[0]}, {r[1]} passes",
    )
    success = {(g, h, e): v for g, e, out in results for h, v in out.items()}

    def pick(pairs) -> dict:
        means = {e: float(np.mean([success[(g, h, e)] for g, h in pairs])) for e in candidates}
        best = min(candidates, key=lambda e: (-round(means[e], 6), e))
        return {"inner_success": {str(e): round(100.0 * m, 2) for e, m in means.items()}, "chosen": best}

    out = {f: pick([(g, h) for g in maps for h in maps if g != h and f not in (g, h)]) for f in maps}
    out["*"] = pick([(g, h) for g in maps for h in maps if g != h])
    return out


def _inner_pair(envs, train, validate: dict, g: str, epochs: int, rounds: int, seed: int):
    trainer = DaggerTrainer(rounds=rounds, schedule="supervised", epochs=epochs, seed=seed).fit(envs, train)
    params = trainer._rollout_params()
    out = {}
    for h, eps in validate.items():
        ok, _ = score_rollouts(
            envs, eps, follow_all(envs, eps, trainer.features_, trainer.policy_, seed=seed, **params)
        )
        out[h] = float(np.mean(ok)) if ok else 0.0
    return g, epochs, out


def _every_config(name: str) -> bool:
    """Test sets every configuration follows: ``"main"`` and ``"task:..."`` (another task's examples); the rest
    (``"oracle"``, and ``"row:NAME"``, a row of its own) only the complete policy."""
    return name == "main" or name.startswith("task:")


def _row_of(name: str, config: str, oracle_name: str) -> tuple[str, str]:
    """The (table, row) a test set's figures go to."""
    if _every_config(name):
        return name, config
    return "main", name[len("row:") :] if name.startswith("row:") else oracle_name


def fold_config(fold: str, config: str, envs, train, tests: dict, trainer_params, keep_ends: bool = False):
    """One (fold, Table I configuration) task: train on ``train`` and follow every test set of ``tests`` (only
    ``"main"`` and ``"task:..."`` sets for the ablations); ``random-destination`` trains nothing and gives the
    expected figures. A test set may be a :class:`~routekit.follow.chunking_selection.ChunkingSelectionTest`
    (followed by its own method, which adds diagnostics). Returns ``(fold, config, {test set: (successes, errors[,
    diagnostics]) or expected figures}, DAgger history, expected?)``; with ``keep_ends`` each test set's entry is
    ``(successes, errors, end poses)``."""
    from .chunking_selection import ChunkingSelectionTest

    if config == "random-destination":
        return (
            fold,
            config,
            {name: random_destination(envs, eps) + (len(eps),) for name, eps in tests.items() if _every_config(name)},
            [],
            True,
        )
    trainer = DaggerTrainer(config=config, **trainer_params).fit(envs, train)
    params = trainer._rollout_params()
    out = {}
    for name, test in tests.items():
        if not _every_config(name) and config != "complete":
            continue
        if isinstance(test, ChunkingSelectionTest):
            out[name] = test.follow(envs, trainer)
            continue
        ends = follow_all(envs, test, trainer.features_, trainer.policy_, seed=trainer.seed, **params)
        out[name] = score_rollouts(envs, test, ends) + ((ends,) if keep_ends else ())
    return fold, config, out, trainer.history_, False


def evaluate_folds(
    envs: dict,
    folds: Sequence[tuple],
    *,
    configs: Sequence[str] = CONFIGS,
    jobs: int = 1,
    progress: bool = True,
    oracle_name: str = "complete+gold-chunks",
    average: bool = False,
    fold_params: dict | None = None,
    predictions: bool = False,
    **trainer_params,
) -> tuple:
    """Table I rows over folds ``(name, training episodes, {"main": test episodes, "oracle": ...})``: pooled over
    the test items, or with ``average`` the mean of the per-fold figures; each row also has ``per_fold``. A test set
    ``"row:NAME"`` gives the row NAME after the configurations and the oracle; its diagnostics, if any, go to the
    history under ``NAME`` by fold.
    ``fold_params[name]`` overrides trainer parameters for one fold (the inner selection's passes). The
    (fold, configuration) pairs run in parallel. Returns ``(rows, histories)``; an unknown configuration, learner
    or schedule raises :class:`~routekit.segment.plumbing.errors.ParameterError` before any training.
    With ``predictions`` the history's ``"predictions"`` has one record per followed test item (:func:`_prediction`;
    not the expected ``random-destination`` figures nor a chunking-selection row)."""
    from .chunking_selection import ChunkingSelectionTest

    _check_configurations(configs, trainer_params)
    fold_params = fold_params or {}
    tasks = [
        delayed(fold_config)(
            name, config, envs, train, tests, {**trainer_params, **fold_params.get(name, {})}, predictions
        )
        for name, train, tests in folds
        for config in configs
    ]
    test_sets = {name: tests for name, _, tests in folds}
    records = []
    results = run_parallel(
        tasks, jobs=jobs, progress=progress, name="policy eval: fold x config", describe=lambda r: f"{r[0]} {r[1]}"
    )
    per_fold: dict[tuple, dict] = {}  # (test set, config) -> fold -> (success share, mean error, n)
    history = {}
    for fold, config, out, hist, expected in results:
        if expected:
            for name, v in out.items():
                per_fold.setdefault((name, config), {})[fold] = v
            continue
        history[f"{fold}/{config}"] = hist
        for name, (ok, err, *details) in out.items():
            key = _row_of(name, config, oracle_name)
            test = test_sets[fold][name] if predictions else None  # looked up only to write its items' ends
            if predictions and not isinstance(test, ChunkingSelectionTest):
                ends = details.pop(0)
                records += [_prediction(fold, key, e, end, envs) for e, end in zip(test, ends)]
            per_fold.setdefault(key, {})[fold] = (
                float(np.mean(ok)) if ok else 0.0,
                float(np.mean(err)) if err else 0.0,
                len(ok),
            )
            if details:
                history.setdefault(key[1], {})[fold] = details[0]
    names = ["main"] + sorted({n for n, _ in per_fold if n != "main"})
    order = list(configs) + [oracle_name]
    order += sorted({c for _, c in per_fold if c not in order})
    tables = {
        n: [table_row(config, per_fold[(n, config)], average=average) for config in order if (n, config) in per_fold]
        for n in names
    }
    rows = tables.pop("main")
    if tables:  # other tasks' rows, from the same trainings
        history["task_rows"] = {n.split(":", 1)[1]: r for n, r in tables.items()}
    if predictions:
        history["predictions"] = sorted(records, key=lambda r: (r["table"], r["config"], r["fold"], r["id"]))
    return rows, history


def _prediction(fold: str, key: tuple, episode: Episode, end, envs: dict) -> dict:
    """One test item's record for ``--predictions``: its fold, table (``"main"``, or another task's name) and
    row, its id and map, the end pose the policy reached (place, heading in degrees), and the goal: the office
    (office floors) or the place and heading, None when it does not matter (SAIL)."""
    goal = episode.goal
    return {
        "fold": fold,
        "table": key[0].split(":", 1)[1] if ":" in key[0] else key[0],
        "config": key[1],
        "id": episode.id,
        "map": episode.env,
        "end": {"place": end.place, "heading": round(float(end.heading), 6)},
        "goal": {"office": goal}
        if isinstance(goal, str)
        else {"place": goal.place, "heading": None if goal.heading is None else float(goal.heading)},
    }


def evaluate_office(
    *,
    rounds: int = 25,
    configs: Sequence[str] = CONFIGS,
    jobs: int = 1,
    seed: int = 0,
    train_limit: int | None = None,
    progress: bool = True,
    epochs: int | str = "inner",
    kbest: int = 5,
    predictions: bool = False,
    **trainer_params,
) -> dict:
    """Leave-one-floor-out Table I on the embedded office corpus (module docstring); the ``policy eval`` JSON.

    ``epochs="inner"`` chooses each fold's passes per round by :func:`inner_epoch_selection` on that fold's two
    training floors (the JSON's ``epoch_selection``); an int fixes them for every fold. ``kbest`` > 0 adds the
    ``complete+chunking-selection`` row over the CRF's ``kbest`` best chunkings (with ``complete`` among the
    configurations; the JSON's ``chunking_selection`` has each fold's diagnostics); 0 leaves it out. An unknown
    configuration, learner, schedule or ``epochs`` raises :class:`~routekit.segment.plumbing.errors.ParameterError`
    before the corpus is read. With ``predictions`` the JSON's ``predictions`` has every followed test item's end
    and goal (:func:`evaluate_folds`)."""
    from routekit.backend.cli import default_corpus
    from routekit.segment.corpus import read_corpus

    from .chunking_selection import SELECTION_ROW
    from .environments import office_environments, office_episodes

    _check_configurations(configs, trainer_params)
    if epochs != "inner":
        _check_passes(epochs)
    instructions = read_corpus(default_corpus())
    envs = office_environments(instructions=instructions)
    selecting = kbest > 0 and "complete" in configs
    folds = _office_folds(instructions, envs, train_limit=train_limit, kbest=kbest if selecting else 0)
    selection, fold_params = None, {}
    if epochs == "inner":
        by_floor = {f: office_episodes([i for i in instructions if i.map == f], envs) for f in sorted(envs)}
        selection = inner_epoch_selection(envs, by_floor, jobs=jobs, seed=seed, progress=progress)
        fold_params = {f: {"epochs": selection[f]["chosen"]} for f in sorted(envs)}
    else:
        trainer_params["epochs"] = int(epochs)
    rows, history = evaluate_folds(
        envs,
        folds,
        configs=configs,
        jobs=jobs,
        progress=progress,
        rounds=rounds,
        seed=seed,
        fold_params=fold_params,
        predictions=predictions,
        **trainer_params,
    )
    records = history.pop("predictions", None)
    return {
        "env": "office",
        "protocol": _office_protocol(
            rounds=rounds,
            train_limit=train_limit,
            seed=seed,
            fold_params=fold_params,
            epochs=trainer_params.get("epochs"),
            kbest=kbest if selecting else 0,
        ),
        "rows": rows,
        "paper_table1": {k: {"success": v[0], "mean_error_m": v[1]} for k, v in PAPER_TABLE1.items()},
        **({"epoch_selection": selection} if selection else {}),
        **({"chunking_selection": history.pop(SELECTION_ROW)} if SELECTION_ROW in history else {}),
        **({"predictions": records} if predictions else {}),
        "history": history,
    }


def _office_folds(instructions, envs: dict, *, train_limit: int | None, kbest: int) -> list[tuple]:
    """The three leave-one-floor-out folds ``(test floor, training episodes, test sets)``: each fold's CRF trained
    on its training floors' instructions (the first ``train_limit``, spread evenly, when given) chunks the
    ``"main"`` test set; ``"oracle"`` has the gold chunks; with ``kbest`` > 0 the chunking-selection row's test."""
    from routekit.segment.crf import CrfChunker

    from .chunking_selection import SELECTION_ROW, ChunkingSelectionTest
    from .environments import office_episodes

    folds = []
    for fold in sorted(envs):
        train_inst = [i for i in instructions if i.map != fold]
        test_inst = [i for i in instructions if i.map == fold]
        if train_limit:
            train_inst = train_inst[:: max(1, len(train_inst) // train_limit)][:train_limit]
        crf = CrfChunker().fit([i.sequence() for i in train_inst], [list(i.labels) for i in train_inst])
        tests = {"main": office_episodes(test_inst, envs, tagger=crf), "oracle": office_episodes(test_inst, envs)}
        if kbest:
            by_floor = tuple((f, tuple(i for i in train_inst if i.map == f)) for f in sorted(envs) if f != fold)
            tests[f"row:{SELECTION_ROW}"] = ChunkingSelectionTest(tuple(test_inst), by_floor, crf, k=kbest)
        folds.append((fold, office_episodes(train_inst, envs), tests))
    return folds


def _office_protocol(*, rounds: int, train_limit: int | None, seed: int, fold_params: dict, epochs, kbest: int) -> str:
    """The office JSON's ``protocol``: the folds, the SDCs, the measures, the settings and the passes per round
    (each fold's inner choice, ``fold_params``, or the fixed ``epochs``); with ``kbest`` > 0 the
    chunking-selection row's."""
    from .chunking_selection import SELECTION_ROW

    if fold_params:
        passes = ", ".join(f"{f} {p['epochs']}" for f, p in fold_params.items()) + (
            " (inner selection on each fold's training floors)"
        )
    else:
        passes = str(epochs)
    return (
        "held out by map: leave one floor out (train on two floors' directions, test on the third; "
        "pooled); test SDCs = to_sdcs over the chunks of a CRF trained on the training floors; "
        "training SDCs from gold chunks; success = ends at the goal office's door; error = metres "
        f"to it; DAgger rounds = {rounds}, training directions per fold = "
        f"{train_limit or 'all'}, seed = {seed}; passes per round: {passes}"
    ) + (
        f"; {SELECTION_ROW}: the CRF's {kbest} best chunkings followed, one chosen by a logistic "
        "selector trained on the fold's policy following each training floor chunked by a CRF "
        "trained on the other training floor"
        if kbest
        else ""
    )


def _check_configurations(configs: Sequence[str], trainer_params: dict) -> None:
    """Raise :class:`~routekit.segment.plumbing.errors.ParameterError`, naming the bad value and the valid ones,
    for a configuration outside :data:`EVALUATED_CONFIGS`, a learner outside
    :data:`routekit.follow.dagger.LEARNERS` or an unknown schedule (:func:`routekit.follow.dagger.beta_schedule`):
    before any corpus is read or policy trained."""
    bad = [c for c in configs if c not in EVALUATED_CONFIGS]
    if bad:
        raise ParameterError(
            f"unknown configuration{'s' if len(bad) > 1 else ''} {', '.join(map(repr, bad))} "
            f"(expected one of {', '.join(EVALUATED_CONFIGS)})"
        )
    learner = trainer_params.get("learner", "subgradient")
    if learner not in LEARNERS:
        raise ParameterError(f"unknown learner {learner!r} (expected one of {', '.join(LEARNERS)})")
    if "schedule" in trainer_params:
        beta_schedule(trainer_params["schedule"])  # raises on an unknown one, naming the valid ones


def _check_passes(epochs) -> None:
    """``epochs`` is ``"inner"`` or a number of passes (an int, or a string of one)."""
    try:
        int(epochs)
    except (TypeError, ValueError):
        raise ParameterError(f"epochs {epochs!r} is neither 'inner' nor a number of passes") from None


def sail_tagger(stata_dir):
    """The SDC tagger trained on a Stata floor directory's gold annotations (``stefie10``, else the first)."""
    from routekit.segment.sdc_tagger import SdcTagger
    from routekit.segment.stata import load_stata_floor

    floor = load_stata_floor(stata_dir)
    humans = [a for a in sorted(floor.annotations) if a != "crf_chunker"]
    gold = "stefie10" if "stefie10" in humans else humans[0]
    idx = floor.annotated_by(gold)
    return SdcTagger().fit([list(floor.directions[i].tokens) for i in idx], [floor.annotations[gold][i] for i in idx])


def evaluate_sail(
    data_dir,
    *,
    stata_dir,
    task: str = "single",
    rounds: int = 25,
    configs: Sequence[str] = CONFIGS,
    jobs: int = 1,
    seed: int = 0,
    train_limit: int | None = None,
    progress: bool = True,
    predictions: bool = False,
    **trainer_params,
) -> dict:
    """Leave-one-map-out Table I on SAIL: train on the single sentences of two maps, test on the third map's
    single sentences (success = full final pose) or paragraphs (success = place); success and error are the mean
    of the three maps' figures, as the published protocol averages them (``per_fold`` has each map's).
    SDCs from the SDC tagger trained on ``stata_dir``; errors in grid steps. ``task="both"`` follows the single
    sentences and the paragraphs with the same trained policies and returns ``{"single": ..., "paragraph": ...}``
    (each as one task's result; the trainings do not depend on the task). An unknown task, configuration, learner
    or schedule raises :class:`~routekit.segment.plumbing.errors.ParameterError` before the tagger is trained.
    With ``predictions`` the (top-level) ``predictions`` has every followed test item's end and goal, each
    with its task as ``table`` (:func:`evaluate_folds`)."""
    from routekit.backend.sail import SAIL_MAPS

    from .environments import SAIL_TASKS, sail_environments, sail_episodes

    tasks = SAIL_TASKS + ("both",)
    if task not in tasks:
        raise ParameterError(f"unknown SAIL task {task!r} (expected one of {', '.join(tasks)})")
    _check_configurations(configs, trainer_params)
    tagger = sail_tagger(stata_dir)
    envs = sail_environments(data_dir)
    singles = sail_episodes(data_dir, envs, tagger, task="single")
    paragraphs = sail_episodes(data_dir, envs, tagger, task="paragraph") if task != "single" else []
    folds = []
    for m in SAIL_MAPS:
        train = [e for e in singles if e.env != m]
        if train_limit:
            train = train[:: max(1, len(train) // train_limit)][:train_limit]
        tests = {"main": [e for e in (paragraphs if task == "paragraph" else singles) if e.env == m]}
        if task == "both":  # the paragraphs followed by the same trained policies
            tests["task:paragraph"] = [e for e in paragraphs if e.env == m]
        folds.append((m, train, tests))
    rows, history = evaluate_folds(
        envs,
        folds,
        configs=configs,
        jobs=jobs,
        progress=progress,
        rounds=rounds,
        seed=seed,
        average=True,
        predictions=predictions,
        **trainer_params,
    )
    records = history.pop("predictions", [])
    for r in records:  # the test set "main" is the task's own
        r["table"] = ("single" if task == "both" else task) if r["table"] == "main" else r["table"]
    kept = {"predictions": records} if predictions else {}

    def result(t: str, rows: list) -> dict:
        return {
            "env": "sail",
            "protocol": f"leave one map out (train on two maps' single sentences, test on the third's {t} "
            "examples; success and error averaged over the three maps, as published); SDCs from the "
            "SDC tagger trained on the Stata annotations; success = final pose (place and heading) "
            "for single sentences, place for paragraphs; unknown start heading: the four headings "
            "tried, lowest mean decision cost kept; mean_error_m is in grid steps; DAgger rounds = "
            f"{rounds}, training sentences per fold = {train_limit or 'all'}, seed = {seed}, "
            f"passes per round = {trainer_params.get('epochs', DEFAULT_EPOCHS)}",
            "task": t,
            "rows": rows,
        }

    if task != "both":
        return {**result(task, rows), **kept, "history": history}
    paragraph_rows = history.pop("task_rows")["paragraph"]
    return {
        "single": result("single", rows),
        "paragraph": result("paragraph", paragraph_rows),
        **kept,
        "history": history,
    }


def format_table(result: dict) -> str:
    lines = [f"{'configuration':24} {'success %':>9} {'mean err':>9} {'n':>5}   paper: success, error (Stata)"]
    for r in result["rows"]:
        p = PAPER_TABLE1.get(r["config"])
        paper = f"{p[0]:.0f} %, {p[1]:.2f} m" if p else ""
        lines.append(f"{r['config']:24} {r['success']:9.2f} {r['mean_error_m']:9.2f} {r['n']:5d}   {paper}")
    return "\n".join(lines)
