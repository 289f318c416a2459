"""A floor prepared for the protocols: its environment, directions, gold and predicted SDCs and the episodes of every
direction.

**SDCs.** The gold SDCs are one human annotator's (``stefie10`` when present, else the first human annotator in
name order; ``crf_chunker`` is never gold). Each direction's *predicted* SDCs come from an
:class:`~routekit.segment.sdc_tagger.SdcTagger` cross-validated by subject
(:func:`routekit.segment.sdc_tagger.cross_validate_sdcs`, ``sdc_folds`` folds of whole subjects): the tagger that
reads a direction never saw its subject's annotations. Policies train on the training directions' gold SDCs (the
expert's cuts need them, as on the office floors); test directions are followed with the predicted SDCs (Table I's
rows) and with the gold SDCs (``complete+gold-sdcs``, the oracle front end).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from routekit.segment.stata import StataFloor, gold_annotator

from .environment import StataEnvironment, check_expert, stata_environment, stata_episodes
from .protocol import Fold, StartSplit, StataProtocol, floor_start_split

__all__ = ["PreparedFloor", "predicted_sdcs", "stata_folds"]


@dataclass(frozen=True, eq=False)
class PreparedFloor:
    """Everything the protocols need of one floor (:func:`stata_folds`).

    Attributes
    ----------
    env : StataEnvironment
    floor : StataFloor
        The floor's directions and annotations.
    gold : str
        The gold annotator (:func:`routekit.segment.stata.gold_annotator`).
    indices : tuple of int
        The directions with gold and predicted SDCs, in order.
    start_x : tuple of float
        Each one's start region's centroid x (metres).
    split : StartSplit
        The start split of ``indices``.
    cuts : str
        The expert's sub-goals the training episodes were built for
        (:data:`~routekit.follow.stata.environment.EXPERTS`).
    train, main, oracle : mapping of int to Episode
        Per direction: ``train`` gold SDCs with expert sub-goals; ``main`` predicted SDCs and ``oracle`` gold SDCs,
        both flagged heading-unknown.
    """

    env: StataEnvironment
    floor: StataFloor
    gold: str
    indices: tuple[int, ...]
    start_x: tuple[float, ...]
    split: StartSplit
    cuts: str
    train: Mapping
    main: Mapping
    oracle: Mapping

    @property
    def gold_sdcs(self) -> dict:
        """The gold annotator's SDCs, by direction index."""
        return self.floor.annotations[self.gold]

    def folds(self, protocol: StataProtocol) -> tuple[Fold, ...]:
        """``protocol``'s folds (a :class:`StataProtocol` or its value) over :attr:`indices`
        (:meth:`StataProtocol.folds`)."""
        return StataProtocol(protocol).folds(self.floor, self.indices, split=self.split)


def predicted_sdcs(
    floor, *, gold: str | None = None, folds: int = 5, jobs: int = 1, factory=None, progress: bool = True
) -> dict[int, list]:
    """Each direction's SDCs from a tagger trained on other subjects' gold annotations (module docstring)."""
    from routekit.segment.sdc_tagger import SdcTagger, cross_validate_sdcs

    gold = gold or gold_annotator(floor)
    idx = floor.annotated_by(gold)
    tokens = [list(floor.directions[i].tokens) for i in idx]
    subjects = [floor.directions[i].subject for i in idx]
    n_subjects = len(set(subjects))
    out = cross_validate_sdcs(
        tokens,
        [floor.annotations[gold][i] for i in idx],
        subjects,
        folds=min(folds, n_subjects),
        jobs=jobs,
        factory=factory or SdcTagger,
        progress=progress,
    )
    return dict(zip(idx, out))


def stata_folds(
    data_dir,
    *,
    jobs: int = 1,
    sdc_folds: int = 5,
    tagger_factory=None,
    progress: bool = True,
    env_params: dict | None = None,
    cuts: str = "goal",
) -> PreparedFloor:
    """Everything the protocols need: environment, floor, start split, and the episodes of every direction
    (:class:`PreparedFloor`).

    Raises
    ------
    ParameterError
        Before any work, for ``cuts`` not one of :data:`~routekit.follow.stata.environment.EXPERTS`.
    """
    from routekit.segment.stata import load_stata_floor

    check_expert(cuts)
    floor = load_stata_floor(data_dir)  # first: a map-only floor is refused before its environment is built
    env = stata_environment(data_dir, **(env_params or {}))
    gold = gold_annotator(floor)
    gold_sdcs = floor.annotations[gold]
    predicted = predicted_sdcs(floor, gold=gold, folds=sdc_folds, jobs=jobs, factory=tagger_factory, progress=progress)
    idx = sorted(set(gold_sdcs) & set(predicted))
    start_x = [env.floor.regions[floor.directions[i].start_region].centroid[0] for i in idx]
    return PreparedFloor(
        env=env,
        floor=floor,
        gold=gold,
        indices=tuple(idx),
        start_x=tuple(start_x),
        split=floor_start_split(env, floor, idx),
        cuts=cuts,
        # with the decoder's cuts the training episodes are built per fold (decoder_episodes); these, with
        # the goal as the only sub-goal, give the corpus profile's route lengths
        train=dict(
            zip(idx, stata_episodes(env, floor, gold_sdcs, indices=idx, cuts="goal" if cuts == "decoder" else cuts))
        ),
        main=dict(
            zip(idx, stata_episodes(env, floor, predicted, indices=idx, expert=False, heading_unknown=True, cuts=cuts))
        ),
        oracle=dict(
            zip(idx, stata_episodes(env, floor, gold_sdcs, indices=idx, expert=False, heading_unknown=True, cuts=cuts))
        ),
    )
