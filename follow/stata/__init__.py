"""Following directions on a Stata-style floor: the global decoder, its evaluation and the DAgger policy's.

**The decoder**, one module per concept: :mod:`~routekit.follow.stata.feature_names` (the columns of ``phi``),
:mod:`~routekit.follow.stata.space` (states, transitions, geometry), :mod:`~routekit.follow.stata.grounding` (the
landmark against the floor), :mod:`~routekit.follow.stata.viterbi` (inference), :mod:`~routekit.follow.stata.prior`
and :mod:`~routekit.follow.stata.lexicon`, :mod:`~routekit.follow.stata.marginal` (forward-backward),
:mod:`~routekit.follow.stata.decoder` (the estimator, :class:`GlobalDecoder`), :mod:`~routekit.follow.stata.training`
(passes chosen inside a fold), :mod:`~routekit.follow.stata.space_cache`, and the model file
(:mod:`~routekit.follow.stata.model_file`, :mod:`~routekit.follow.stata.model_training`,
:mod:`~routekit.follow.stata.model_evaluation`, :mod:`~routekit.follow.stata.typed_sentence`).

**Following and evaluating**: :mod:`~routekit.follow.stata.environment` (the policy environment and episodes),
:mod:`~routekit.follow.stata.protocol` (the protocols and their folds), :mod:`~routekit.follow.stata.prepared`
(a floor prepared for them), :mod:`~routekit.follow.stata.criteria`, :mod:`~routekit.follow.stata.swapped_words`,
:mod:`~routekit.follow.stata.decoder_evaluation` (the decoder's rows), :mod:`~routekit.follow.stata.receding`
(receding horizon in the unknown map), :mod:`~routekit.follow.stata.planner` (the decoder as the policy's helper),
:mod:`~routekit.follow.stata.expert_reach`, :mod:`~routekit.follow.stata.corpus_profile`,
:mod:`~routekit.follow.stata.evaluation` (Table I) and :mod:`~routekit.follow.stata.random_splits` (Fig. 5).

:class:`GlobalDecoder` is importable from here (``from routekit.follow.stata import GlobalDecoder``); the package
imports it on first use, so that importing a light module of the package stays light.
"""

__all__ = ["GlobalDecoder"]


def __getattr__(name: str):
    if name == "GlobalDecoder":
        from .decoder import GlobalDecoder

        return GlobalDecoder
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
