"""The policy's decision limits on Stata floors, and how often the expert alone reaches its sub-goals and the goal
under them (:func:`expert_reach`).
"""

from __future__ import annotations

__all__ = ["STATA_MAX_STEPS", "STATA_MAX_SDC_STEPS", "expert_reach", "pooled_reach"]


STATA_MAX_STEPS = 250
"""FOLLOW_DIR's decision limit on these floors (DAgger's default is 40), sized so that the expert finishes: with the
decoder's sub-goals (``cuts="decoder"``) an SDC takes the expert at most 7 decisions on floor 8 (STOP included;
median 5 for the SDC that needs most), directions have up to 27 SDCs, and the per-SDC limit of 8 stays
(:func:`expert_reach` reports how often the expert reaches every sub-goal under these limits)."""


STATA_MAX_SDC_STEPS = 20
"""FOLLOW_DIR's per-SDC decision limit on these floors (8 elsewhere): with the goal expert (``--stata-expert
goal``) the last SDC walks the whole route, which 8 decisions cut short (:func:`expert_reach` reports how often
the expert alone reaches the goal under the limits: on every training direction of floor 8 with 20)."""


def expert_reach(env, episodes, *, name: str = "", max_steps: int = STATA_MAX_STEPS, max_sdc_steps: int = 8) -> dict:
    """How often the expert, rolled out alone under the policy's decision limits, reaches every sub-goal of a
    direction (STOPs at each SDC's sub-goal place, one STOP per SDC) and the goal (within the success radius).
    ``episodes`` need sub-goals; the percentages are over them."""
    from ..features import FeatureSpace
    from ..rollout import follow_dir

    bare = FeatureSpace()
    every = goal = 0
    decisions = []
    for ep in episodes:
        trace = follow_dir(
            env,
            ep,
            bare,
            lambda B, active, actions, expert: expert,
            label=True,
            max_steps=max_steps,
            max_sdc_steps=max_sdc_steps,
        )
        stops = [s for s in trace.steps if s.action.is_stop]
        every += len(stops) == len(ep.sdcs) and all(s.action.end.place == ep.subgoals[s.sdc].place for s in stops)
        goal += env.success(ep, trace.end)
        decisions.append(len(trace.steps))
    n = max(len(episodes), 1)
    return {
        "fold": name,
        "n": len(episodes),
        "subgoals": round(100.0 * every / n, 2),
        "goal": round(100.0 * goal / n, 2),
        "decisions_max": int(max(decisions, default=0)),
    }


def pooled_reach(per_fold: list) -> dict:
    n = sum(r["n"] for r in per_fold)
    return {
        "n": n,
        "subgoals": round(sum(r["subgoals"] * r["n"] for r in per_fold) / max(n, 1), 2),
        "goal": round(sum(r["goal"] * r["n"] for r in per_fold) / max(n, 1), 2),
        "decisions_max": max((r["decisions_max"] for r in per_fold), default=0),
    }
