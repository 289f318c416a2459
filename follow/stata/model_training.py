"""Training a decoder model file (:func:`train_model`, ``routekit policy train --env stata --config global-decoder``):
the SDC tagger is trained on the gold SDCs of every annotated direction of every floor given (the floor's gold
annotator, :func:`routekit.segment.stata.gold_annotator`; with one floor it is
:func:`~routekit.follow.stata.training.fold_tagger` over all its directions); the decoder is
:func:`~routekit.follow.stata.training.train_decoder` (its passes chosen inside, on the training directions) on every
annotated direction of the *first* floor. :meth:`~routekit.follow.stata.decoder.GlobalDecoder.fit` learns over one
floor's decoder space, so further floors add to the tagger's training data only (``settings`` records which floors
trained what).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from routekit.segment.plumbing.errors import ParameterError

from .model_file import DecoderModel, floor_files
from .space_cache import cached_space

__all__ = ["train_model"]


def train_model(floor_dirs: Sequence, *, decoder_params: dict | None = None, progress: bool = True) -> DecoderModel:
    """Train the SDC tagger on every floor's annotated directions and the decoder on the first floor's (module
    docstring).

    Parameters
    ----------
    floor_dirs : sequence of path
        Stata-style floor directories with directions and human annotations; the first trains the decoder.
    decoder_params : dict, optional
        Passed to :func:`~routekit.follow.stata.training.train_decoder` (e.g. ``{"epoch_candidates": (0, 1)}``).
    progress : bool, default True
        One line per stage on stderr.

    Raises
    ------
    ParameterError
        Before any work: with no floor directory, or ``decoder_params`` the decoder cannot use
        (:func:`~routekit.follow.stata.training.check_decoder_params`).
    DataDirError
        For a floor without directions or without human annotations.
    """
    from routekit.segment.stata import load_stata_floor

    from .training import check_decoder_params

    dirs = [Path(d) for d in floor_dirs]
    if not dirs:
        raise ParameterError("no floor directory to train on")
    check_decoder_params(decoder_params)
    loaded = [load_stata_floor(d) for d in dirs]  # a bad floor directory is reported before the heavy imports
    import routekit
    from routekit.segment.sdc_tagger import SdcTagger
    from routekit.segment.stata import gold_annotator

    from .environment import stata_environment
    from .space_cache import MAX_MOVE
    from .training import EPOCH_CANDIDATES, fold_tagger, train_decoder

    floors, golds, annotators = [], [], []
    for floor in loaded:
        name = gold_annotator(floor)
        floors.append(floor)
        annotators.append(name)
        golds.append(floor.annotations[name])
    n_tagger = sum(len(g) for g in golds)
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else (lambda msg: None)
    say(f"training the SDC tagger on {n_tagger} annotated directions of {len(dirs)} floor(s)")
    if len(dirs) == 1:
        tagger = fold_tagger(floors[0], golds[0], sorted(golds[0]))
    else:
        idx = [(f, g, i) for f, g in zip(floors, golds) for i in sorted(g)]
        tagger = SdcTagger().fit([list(f.directions[i].tokens) for f, _, i in idx], [g[i] for _, g, i in idx])
    say(
        f"training the global decoder on the {len(golds[0])} annotated directions of {dirs[0]} "
        f"(passes chosen inside, on the same directions)"
    )
    env = stata_environment(dirs[0])
    space = cached_space(env)
    params = dict(decoder_params or {})
    candidates = tuple(params.get("epoch_candidates", EPOCH_CANDIDATES))
    decoder, chosen, inner = train_decoder(space, floors[0], golds[0], sorted(golds[0]), params)
    say(f"chose {chosen} passes (inner success % by passes: {inner})")
    settings = {
        "epochs": int(chosen),
        "inner_success": dict(inner),
        "epoch_candidates": [int(c) for c in candidates],
        "max_move_m": MAX_MOVE,
        "success_radius_m": env.success_radius,
        "decoder_floor": dirs[0].resolve().name,
        "decoder_directions": len(golds[0]),
        "tagger_floors": [d.resolve().name for d in dirs],
        "tagger_directions": n_tagger,
        "gold_annotators": annotators,
    }
    files = tuple(f for d in dirs for f in floor_files(d))
    return DecoderModel(decoder, tagger, settings, files, routekit.__version__)
