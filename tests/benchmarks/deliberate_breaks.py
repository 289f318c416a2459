"""Break the evaluation and learning code on purpose and check that a test catches each break (issue 28, item 9; issue 36, item 5).

Each entry below is one deliberate edit of the source, of a kind that would change a published figure, and the test
that must fail with it in place. The script first runs every chosen break's test on the clean tree (each must pass:
``baseline: N passed``), then applies one edit at a time to the checkout, runs that test, restores the file (also
on Ctrl-C) and prints whether the break was caught -- the named test *failed* (pytest's ``-rf`` summary names it;
failures, no errors: a collection error, another test's failure or edited code that no longer runs is not a catch)
-- and ``caught: K of M``; the exit status is 1 if a baseline test failed or any break went unnoticed.
Run it from a checkout installed in editable mode (``pip install -e '.[test]'``), or with ``PYTHONPATH`` naming a
directory whose ``routekit`` links to the checkout, with ``../shared/data`` beside it;
the whole run takes about 5 minutes on 2 cores (9 on a shared machine; each test alone, in a few seconds)::

    python tests/benchmarks/deliberate_breaks.py            # every break
    python tests/benchmarks/deliberate_breaks.py 0 7        # breaks 0 and 7
    python tests/benchmarks/deliberate_breaks.py --list     # what each break is
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]

# (class of issue 28 item 9, what the break does, file, text replaced, replacement, test that must fail)
BREAKS = [
    (
        "unknown map",
        "office/SAIL semantic map learns every place of the floor at its first observation",
        "follow/semantic_map.py",
        "        self.places |= obs.places\n",
        "        self.places |= obs.places | set(self.graph.nodes)\n",
        "tests/test_blind_spots.py::test_unknown_map_rows_read_only_what_they_perceived",
    ),
    (
        "unknown map",
        "Stata receding-horizon decoder plans over unperceived roadmap nodes",
        "follow/stata/receding.py",
        "    ptr, idx = _pair_all(space)\n    pair_ok",
        "    known = np.ones_like(known, dtype=bool)\n    ptr, idx = _pair_all(space)\n    pair_ok",
        "tests/test_stata_policy.py::test_receding_horizon_reads_only_what_it_has_perceived",
    ),
    (
        "ablation",
        "an ablation row keeps the columns it claims to drop",
        "follow/features.py",
        "                    mask[_COL[n]] = 0.0\n",
        "                    pass\n",
        "tests/test_blind_spots.py::test_an_ablation_drops_its_columns_and_they_do_not_steer",
    ),
    (
        "success radius",
        "Stata success within 6 m instead of 5 m",
        "follow/stata/environment.py",
        "        return self.error(episode, pose) <= self.success_radius\n",
        "        return self.error(episode, pose) <= self.success_radius + 1.0\n",
        "tests/test_blind_spots.py::test_stata_policy_and_table_criteria_agree_at_five_metres",
    ),
    (
        "success radius",
        "SAIL success ignores the goal heading",
        "follow/environments.py",
        "return goal.heading is None or abs((pose.heading - goal.heading + 180) % 360 - 180) < 1.0",
        "return True",
        "tests/test_blind_spots.py::test_sail_error_is_straight_line_grid_steps_and_success_the_full_pose",
    ),
    (
        "goal distance",
        "office error measured in city-block metres, not straight-line",
        "follow/environments.py",
        'return float(min(np.hypot(*(self.position(g) - here)) for g in goals)) if goals else float("nan")',
        'return float(min(np.abs(self.position(g) - here).sum() for g in goals)) if goals else float("nan")',
        "tests/test_blind_spots.py::test_office_success_is_the_goal_door_and_error_the_straight_line",
    ),
    (
        "baseline sees the goal",
        "random destination drawn among the successful poses only",
        "follow/evaluation.py",
        "        poses = [Pose(p, h) for p in env.nodes for h in headings]\n",
        "        poses = [Pose(p, h) for p in env.nodes for h in headings if env.success(e, Pose(p, h))] or "
        "[Pose(p, h) for p in env.nodes for h in headings]\n",
        "tests/test_blind_spots.py::test_office_random_destination_is_uniform_whatever_the_goal",
    ),
    (
        "DAgger",
        "the expert drives every round (beta = 1 throughout)",
        "follow/dagger.py",
        "        return lambda t: 1.0 if t == 1 else 0.0\n",
        "        return lambda t: 1.0\n",
        "tests/test_blind_spots.py::test_beta_schedules_in_closed_form",
    ),
    (
        "DAgger",
        "each round forgets the earlier rounds' decisions",
        "follow/dagger.py",
        "        added = 0\n",
        "        added = 0\n        self.data_ = Decisions()\n",
        "tests/test_blind_spots.py::test_each_round_rolls_out_the_current_policy_and_learns_from_all_of_d",
    ),
    (
        "start heading",
        "the start heading whose rollout reaches the goal is kept",
        "follow/evaluation.py",
        "        score = r[4]\n",
        "        score = 0.0 if envs[episodes[k].env].success(episodes[k], r[1]) else 1.0\n",
        "tests/test_blind_spots.py::test_start_heading_choice_is_the_least_mean_cost_never_the_goal",
    ),
    (
        "overlap",
        "leave-one-route-out trains each fold on its held-out route too",
        "follow/stata/protocol.py",
        "            if self is StataProtocol.LEAVE_ONE_ROUTE_OUT:\n                return route_name(dirs[i]) != r\n",
        "            if self is StataProtocol.LEAVE_ONE_ROUTE_OUT:\n                return True\n",
        "tests/test_stata_decoder.py::test_leave_one_route_out_never_trains_on_the_held_out_route",
    ),
    (
        "overlap",
        "the start split trains on its test directions too",
        "follow/stata/protocol.py",
        "            return (Fold(self.value, list(split.train), list(split.test)),)",
        "            return (Fold(self.value, list(split.train) + list(split.test), list(split.test)),)",
        "tests/test_follow_stata.py::test_table1_trains_on_the_split_and_tests_on_the_rest",
    ),
    (
        "overlap",
        "an office fold trains on its test floor too",
        "follow/evaluation.py",
        "        train_inst = [i for i in instructions if i.map != fold]\n",
        "        train_inst = list(instructions)\n",
        "tests/test_follow_protocol.py::test_office_folds_hold_out_whole_floors",
    ),
    (
        "overlap",
        "the Stata expert's sub-goals come from a decoder trained on every direction",
        "follow/stata/evaluation.py",
        "    return name, train_decoder(space_of(env), floor, gold, train, decoder_params, receding=receding)",
        "    return name, train_decoder(space_of(env), floor, gold, list(range(len(floor.directions))), "
        "decoder_params, receding=receding)",
        "tests/test_stata_policy.py::test_fold_subgoals_come_from_a_decoder_of_the_folds_training_directions",
    ),
    (
        "floor-specific decoder",
        "the global decoder's places anchor every region again (issue 33)",
        "follow/stata/space.py",
        "place_graph(floor, regions=False)",
        "place_graph(floor, regions=True)",
        "tests/test_stata_transfer.py::test_removing_every_region_but_the_start_leaves_every_decode_unchanged",
    ),
    (
        "floor-specific decoder",
        "the model's JSON stores the training routes' region names",
        "follow/stata/decoder.py",
        '            "lexicon": [[w, t, float(v)] for (w, t), v in sorted(self.lexicon_.items())],\n        }',
        '            "lexicon": [[w, t, float(v)] for (w, t), v in sorted(self.lexicon_.items())],\n'
        '            "fitted_on": [list(p) for p in getattr(self, "fitted_on_", ())],\n        }',
        "tests/test_stata_transfer.py::test_no_stored_parameter_names_a_region_an_instance_or_a_coordinate",
    ),
    (
        "floor-specific decoder",
        "a path feature reads the map's x coordinate",
        "follow/stata/space.py",
        '    out["length"][p] = min(length, 60.0) / 10.0\n',
        '    out["length"][p] = min(length, 60.0) / 10.0 - g.nodes[path[-1]]["x"] / 3.0\n',
        "tests/test_stata_transfer.py::test_translating_rotating_and_renaming_a_floor_gives_the_same_decode",
    ),
    (
        "transfer proxy",
        "unseen-regions trains on the routes that share a region with the test route",
        "follow/stata/protocol.py",
        "            return not ({dirs[i].start_region, dirs[i].goal_region} & regions[r])",
        "            return route_name(dirs[i]) != r",
        "tests/test_stata_transfer.py::test_unseen_regions_folds_never_train_on_a_route_sharing_a_region",
    ),
    (
        "swapped control",
        "the swapped-words control scored against the partner's goal, not the original",
        "follow/stata/decoder_evaluation.py",
        "        score_ends(env, [floor.directions[i].goal_region for i in sw_test], [sw[i] for i in sw_test])",
        "        score_ends(env, [floor.directions[swapped[i]].goal_region for i in sw_test], [sw[i] for i in sw_test])",
        "tests/test_stata_transfer.py::test_each_half_of_the_swapped_control_is_scored_against_its_own_goal",
    ),
    (
        "unknown map",
        "a door place is a target whether or not its door object was perceived",
        "follow/stata/environment.py",
        "        if p.doors and any(k in smap.objects for k in p.doors):\n",
        "        if p.doors:\n",
        "tests/test_unknown_map_leaks.py::test_a_door_object_beyond_sight_range_changes_no_feature_or_action",
    ),
    (
        "unknown map",
        "every region of regions.tag becomes a place the policy may walk to",
        "follow/stata/environment.py",
        "        self.places = place_graph(floor, regions=False)\n",
        "        self.places = place_graph(floor)\n",
        "tests/test_unknown_map_leaks.py::test_regions_other_than_the_start_shape_no_feature_or_action",
    ),
    (
        "unknown map",
        "dead_end read on the full graph at a frontier place",
        "follow/geometry.py",
        "    ahead = path[-1] in frontier or any(",
        "    adj = env.graph.adj\n    ahead = path[-1] in frontier and False or any(",
        "tests/test_unknown_map_leaks.py::test_a_corridor_beyond_the_frontier_changes_no_feature",
    ),
    (
        "unknown map",
        "side branches counted on the full graph",
        "follow/geometry.py",
        "        for m, data in adj[here].items():",
        "        for m, data in env.graph.adj[here].items():",
        "tests/test_unknown_map_leaks.py::test_a_side_branch_out_of_sight_is_not_counted",
    ),
    (
        "unknown map",
        "a junction counts as an intersection with an arm out of sight",
        "follow/stata/environment.py",
        "        return bool(arms) and sum(e in smap.edges for e in arms) >= 3\n",
        "        return bool(arms)\n",
        "tests/test_unknown_map_leaks.py::test_a_junction_whose_third_arm_is_unseen_is_no_intersection",
    ),
    (
        "learner",
        "the softmax learner leaves the weights where they were",
        "follow/policy.py",
        "    policy.w = res.x[:nb].copy()\n",
        "    policy.w = policy.w\n",
        "tests/test_policy_learners.py::test_softmax_fit_separates_what_it_can",
    ),
    (
        "DAgger",
        "the policy drives every round, the first included (the expert never does)",
        "follow/dagger.py",
        "        return lambda t: 1.0 if t == 1 else 0.0\n",
        "        return lambda t: 0.0\n",
        "tests/test_follow_core.py::test_supervised_keeps_to_expert_states_and_dagger_does_not",
    ),
    (
        "swapped words",
        "the policy rows' partner-goal control scored against the original goal",
        "follow/stata/evaluation.py",
        "            env.region_distance(floor.directions[partner[i]].goal_region, p.place) <= env.success_radius",
        "            env.region_distance(floor.directions[i].goal_region, p.place) <= env.success_radius",
        "tests/test_stata_policy.py::test_policy_swapped_words_are_scored_against_the_original_goal",
    ),
    (
        "fold leak",
        "a Stata fold's policy trains on its test directions too (goal expert)",
        "follow/stata/evaluation.py",
        "            fold_train[name] = [data.train[i] for i in tr]\n",
        "            fold_train[name] = [data.train[i] for i in list(tr) + list(_te)]\n",
        "tests/test_follow_stata.py::test_table1_trains_on_the_split_and_tests_on_the_rest",
    ),
    (
        "SAIL success",
        "a single sentence's goal is the path's final place, not its final pose (the heading is not checked)",
        "follow/environments.py",
        "    goal = _sail_goal(s.path, heading=True)\n",
        "    goal = _sail_goal(s.path, heading=False)\n",
        "tests/test_blind_spots_36.py::test_sail_single_sentences_succeed_at_the_final_pose_and_paragraphs_at_the_final_place",
    ),
    (
        "SAIL success",
        "a paragraph's goal is the path's final pose, not its final place (the heading is checked)",
        "follow/environments.py",
        "        _sail_goal(par.path, heading=False),\n",
        "        _sail_goal(par.path, heading=True),\n",
        "tests/test_blind_spots_36.py::test_sail_single_sentences_succeed_at_the_final_pose_and_paragraphs_at_the_final_place",
    ),
    (
        "SAIL cross-fitting",
        "a training decoding's CRF is fitted on the sentences it decodes, not on the ones it is given (in-sample)",
        "backend/sail_reranker_training.py",
        "        model = front_end().fit([e.sequence() for e in fit_on], [list(e.tags) for e in fit_on])\n",
        "        model = front_end().fit([e.sequence() for e in sentences], [list(e.tags) for e in sentences])\n",
        "tests/test_blind_spots_36.py::test_no_front_end_decodes_a_sentence_it_was_fitted_on",
    ),
    (
        "SAIL cross-fitting",
        "the shared cross-fitting decodes each map's training sentences with a CRF fitted on that map",
        "backend/sail_folds.py",
        "        m: decode_training(by_map[m], fit_on, front_end, floor_of, start_heading, seed, model)\n",
        "        m: decode_training(by_map[m], by_map[m], front_end, floor_of, start_heading, seed)\n",
        "tests/test_blind_spots_36.py::test_no_front_end_decodes_a_sentence_it_was_fitted_on",
    ),
    (
        "SAIL cross-fitting",
        "a fold trained on its own decodes each training map with a CRF fitted on that same map",
        "backend/sail_reranker_training.py",
        "                [e for e in train if e.map == m], [e for e in train if e.map != m], front_end, maps, start_heading, seed\n",
        "                [e for e in train if e.map == m], [e for e in train if e.map == m], front_end, maps, start_heading, seed\n",
        "tests/test_blind_spots_36.py::test_a_fold_trained_on_its_own_decodes_no_training_sentence_in_sample",
    ),
    (
        "SAIL cross-fitting",
        "the inner selection's half is decoded by a CRF fitted on that half",
        "backend/sail_reranker_training.py",
        "        decode_training(a, b, front_end, floor_of, start_heading, seed),\n",
        "        decode_training(a, a, front_end, floor_of, start_heading, seed),\n",
        "tests/test_blind_spots_36.py::test_no_front_end_decodes_a_sentence_it_was_fitted_on",
    ),
    (
        "Stata controls",
        "the policy's own-training figure rolls out on the fold's test directions, not its training ones",
        "follow/stata/evaluation.py",
        '"self": fold_train[name]}',
        '"self": [main[i] for i in te]}',
        "tests/test_blind_spots_36.py::test_the_own_training_figure_is_the_policy_on_its_folds_training_directions",
    ),
    (
        "Stata controls",
        "the decoder's swapped gold-SDC row decodes the direction's own gold SDCs, not the partner's",
        "follow/stata/decoder_evaluation.py",
        'ends["swapped:global-decoder+gold-sdcs"][i] = decoder.decode(space, gold[j], d.start_region).end',
        'ends["swapped:global-decoder+gold-sdcs"][i] = decoder.decode(space, gold[i], d.start_region).end',
        "tests/test_blind_spots_36.py::test_the_decoder_rows_swapped_control_decodes_the_partners_words_from_the_own_start",
    ),
    (
        "Stata controls",
        "the receding-horizon swapped row follows the direction's own SDCs, not the partner's",
        "follow/stata/decoder_evaluation.py",
        "            env, space, decoder, sdcs_of(swapped[i]), d.start_region, unknown_cost=cost\n",
        "            env, space, decoder, sdcs_of(i), d.start_region, unknown_cost=cost\n",
        "tests/test_blind_spots_36.py::test_the_decoder_rows_swapped_control_decodes_the_partners_words_from_the_own_start",
    ),
    (
        "success decided",
        "backend's office follow-through counts an end in any office as a success",
        "backend/comparison.py",
        "    return end is not None and floor.office_of(end.place) == inst.goal, None",
        "    return end is not None and floor.office_of(end.place) is not None, None",
        "tests/test_evaluation_protocols.py::test_hand_made_successes_and_failures",
    ),
    (
        "success decided",
        "the office policy succeeds at any door, not the goal office's",
        "follow/environments.py",
        "        return self.floor.office_of(pose.place) == episode.goal\n",
        "        return self.floor.office_of(pose.place) is not None\n",
        "tests/test_blind_spots.py::test_office_success_is_the_goal_door_and_error_the_straight_line",
    ),
    (
        "success decided",
        "the Stata table criterion counts within 6 m instead of 5 m",
        "follow/stata/criteria.py",
        '        "success": err <= radius,\n',
        '        "success": err <= radius + 1.0,\n',
        "tests/test_blind_spots.py::test_stata_policy_and_table_criteria_agree_at_five_metres",
    ),
    (
        "success decided",
        "backend's SAIL pose criterion ignores the final heading",
        "backend/sail_protocol.py",
        '    return criterion == "place" or h == -1 or end.heading == sail_pose(x, y, h).heading\n',
        "    return True\n",
        "tests/test_sail_protocol.py::test_a_legal_end_elsewhere_fails_and_a_wrong_heading_fails_under_pose",
    ),
    (
        "success decided",
        "backend's SAIL single sentences scored on the final place by default",
        "backend/sail_eval.py",
        'criterion or ("pose" if t == "single" else "place")',
        'criterion or "place"',
        "tests/test_sail_protocol.py::test_a_legal_end_elsewhere_fails_and_a_wrong_heading_fails_under_pose",
    ),
    (
        "swapped control",
        "the decoder rows' partner-goal figure scored against the original goal",
        "follow/stata/decoder_evaluation.py",
        "        score_ends(env, [floor.directions[swapped[i]].goal_region for i in sw_test], [sw[i] for i in sw_test])[",
        "        score_ends(env, [floor.directions[i].goal_region for i in sw_test], [sw[i] for i in sw_test])[",
        "tests/test_stata_transfer.py::test_each_half_of_the_swapped_control_is_scored_against_its_own_goal",
    ),
    (
        "swapped control",
        "a decoder model's swapped-words figure scored against the partner's goal, not the original",
        "follow/stata/model_evaluation.py",
        'rec["swapped_words_success"] = score_ends(env, [dirs[i].goal_region for i in sw], [swapped[i] for i in sw])[',
        'rec["swapped_words_success"] = score_ends(env, [dirs[partner[i]].goal_region for i in sw], '
        "[swapped[i] for i in sw])[",
        "tests/test_stata_model.py::test_eval_scores_the_swapped_words_against_the_own_and_the_partners_goal",
    ),
    (
        "swapped control",
        "a decoder model's partner-goal figure scored against the original goal",
        "follow/stata/model_evaluation.py",
        "            env, [dirs[partner[i]].goal_region for i in sw], [swapped[i] for i in sw]",
        "            env, [dirs[i].goal_region for i in sw], [swapped[i] for i in sw]",
        "tests/test_stata_model.py::test_eval_scores_the_swapped_words_against_the_own_and_the_partners_goal",
    ),
    (
        "swapped control",
        "the policy's swapped episodes carry the partner's goal (the original-goal figure scored against it)",
        "follow/stata/swapped_words.py",
        "        replace(episodes[i], sdcs=tuple(sdcs_of(partner[i])),",
        "        replace(episodes[i], goal=episodes[partner[i]].goal, sdcs=tuple(sdcs_of(partner[i])),",
        "tests/test_stata_policy.py::test_policy_swapped_words_are_scored_against_the_original_goal",
    ),
    (
        "fold built",
        "each SAIL fold's CRF (staged grounded folds) is trained on its test map too",
        "backend/sail_folds.py",
        "    train_of = {f: [e for e in trainable if e.map != f] for f in SAIL_MAPS}\n",
        "    train_of = {f: list(trainable) for f in SAIL_MAPS}\n",
        "tests/test_sail_grounded.py::test_no_test_map_sentence_or_path_reaches_the_lexicon_or_the_reranker",
    ),
    (
        "fold built",
        "the inner selection validates each training map on a model that learned from it",
        "backend/sail_reranker_training.py",
        "        rest = [e for e in train if e.map != v]\n",
        "        rest = list(train)\n",
        "tests/test_sail_grounded.py::test_inner_selection_never_sees_the_held_out_map",
    ),
    (
        "fold built",
        "a Stata per-route fold's SDC tagger is trained on its test directions too",
        "follow/stata/decoder_evaluation.py",
        "            name, floor, gold, tr, sorted(set(te) | {partner[i] for i in te if i in partner}), tagger_factory\n",
        "            name, floor, gold, list(tr) + list(te), sorted(set(te) | {partner[i] for i in te if i in partner}), "
        "tagger_factory\n",
        "tests/test_stata_decoder.py::test_leave_one_route_out_never_trains_on_the_held_out_route",
    ),
    (
        "fold built",
        "each SAIL fold (one fold at a time, any front end) trains on its test map too",
        "backend/sail_folds.py",
        "            [e for e in trainable if e.map != m],\n",
        "            list(trainable),\n",
        "tests/test_sail_protocol.py::test_no_test_map_sentence_reaches_its_folds_training_data",
    ),
    (
        "baseline sees the goal",
        "the Stata random destination is the goal region's anchor node",
        "follow/stata/criteria.py",
        "            per = [criteria(env, g, n) for n in env.nodes]\n",
        "            per = [criteria(env, g, n) for n in [env.start_node(g)]]\n",
        "tests/test_blind_spots.py::test_stata_random_destination_is_uniform_over_nodes",
    ),
    (
        "baseline sees the goal",
        "the SAIL random destination draws places only, never a heading",
        "follow/evaluation.py",
        "        headings = [0.0] if env.heading_step is None else list(np.arange(0.0, 360.0, env.heading_step))\n",
        "        headings = [0.0]\n",
        "tests/test_blind_spots.py::test_sail_random_destination_is_uniform_over_places_and_headings",
    ),
    (
        "metric",
        "overlap recall finds a gold chunk by any overlapping predicted chunk, whatever its label",
        "segment/metrics.py",
        "        cg += sum(any(q.label == c.label and q.overlaps(c) for q in pc) for c in gc)\n",
        "        cg += sum(any(q.overlaps(c) for q in pc) for c in gc)\n",
        "tests/test_cross_validation.py::test_cv_result_shape_and_baseline_exact_is_null",
    ),
    (
        "folds",
        "compare deals its folds with another seed than the one it reports (segment cv's folds differ)",
        "backend/comparison.py",
        "    parts = fold_indices(len(instructions), folds, seed=seed)\n",
        "    parts = fold_indices(len(instructions), folds, seed=seed + 1)\n",
        "tests/test_compare.py::test_compare_json_and_table",
    ),
    (
        "baseline sees the goal",
        "the random destination's error is the median place's, not the mean over places",
        "follow/evaluation.py",
        "        errs.append(np.mean([env.error(e, p) for p in poses]))\n",
        "        errs.append(np.median([env.error(e, p) for p in poses]))\n",
        "tests/test_follow_core.py::test_random_destination_is_one_place_in_all",
    ),
    (
        "records",
        "a docs figure may come from any saved result, not only from the results its page names",
        "tests/benchmarks/results.py",
        "    out = set(PAGE_SOURCES.get(name, ()))\n",
        "    out = set(REGISTRY)\n",
        "tests/test_results_registry.py::test_a_figure_only_another_pages_source_holds_has_no_saved_source",
    ),
    (
        "records",
        "a figure printed with a unit of time matches any saved number (24 ms against a count of 24)",
        "tests/benchmarks/results.py",
        "                cache[unit, d] = _printed(values[unit], d)\n",
        "                cache[unit, d] = _printed(values[None], d)\n",
        "tests/test_results_registry.py::test_a_time_is_matched_against_saved_times_in_its_unit",
    ),
]


def _pytest(test: str) -> tuple[int, str, list[str]]:
    """Run one test; its exit status, pytest's last line and its ``FAILED`` summary lines (``-rf``)."""
    r = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rf", "-p", "no:cacheprovider", test],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "ROUTEKIT_REQUIRE_SHARED": "1"},
    )
    last = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr.strip()[-200:]
    return r.returncode, last, [ln for ln in r.stdout.splitlines() if ln.startswith("FAILED ")]


# exceptions that say the edited code no longer runs (a typo in the break, a name it lost), not that the test's
# check saw the wrong figure: a failure with one of these is not a catch
BROKEN_CODE = ("SyntaxError", "IndentationError", "NameError", "ImportError", "ModuleNotFoundError")


def failed_for_the_break(code: int, last: str, failed: list[str] = (), test: str | None = None) -> bool:
    """A test caught a break when it *failed* (pytest's exit status 1, failures and no errors): an error in
    collection or in a fixture, or no test run, is the break not reaching the assertion. With ``test``, the
    failure must also be that test's (its ``FAILED`` line of ``-rf``), and not the edited code failing to run
    (:data:`BROKEN_CODE`).

    >>> failed_for_the_break(1, "1 failed in 3.2s"), failed_for_the_break(1, "1 failed, 1 error in 3.2s")
    (True, False)
    >>> failed_for_the_break(2, "1 error in 0.5s"), failed_for_the_break(5, "no tests ran in 0.1s")
    (False, False)
    >>> t = "tests/t.py::test_a"
    >>> failed_for_the_break(1, "1 failed in 1s", ["FAILED tests/t.py::test_a - AssertionError: assert 1 == 2"], t)
    True
    >>> failed_for_the_break(1, "1 failed in 1s", ["FAILED tests/t.py::test_a[fixed] - AssertionError"], t)
    True
    >>> failed_for_the_break(1, "1 failed in 1s", ["FAILED tests/t.py::test_ab - AssertionError"], t)
    False
    >>> failed_for_the_break(1, "1 failed in 1s", ["FAILED tests/t.py::test_a - NameError: name 'x' is not defined"], t)
    False
    """
    if not (code == 1 and "failed" in last and "error" not in last):
        return False
    if test is None:
        return True
    mine = [ln for ln in failed if ln == f"FAILED {test}" or ln.startswith((f"FAILED {test} ", f"FAILED {test}["))]
    return len(mine) == len(failed) >= 1 and not any(f" - {e}" in ln for ln in mine for e in BROKEN_CODE)


def run(index: int) -> bool:
    """Apply break ``index``, run its test, restore the file; True when the test failed for it
    (:func:`failed_for_the_break`)."""
    cls, what, rel, old, new, test = BREAKS[index]
    path = ROOT / rel
    src = path.read_text()
    if src.count(old) != 1:
        raise SystemExit(f"{rel}: break {index} ({what}) no longer applies: the text it replaces is not there once")
    path.write_text(src.replace(old, new))
    try:
        code, last, failed = _pytest(test)
    finally:
        path.write_text(src)
    caught = failed_for_the_break(code, last, failed, test)
    print(
        f"[{index}] {cls}: {what}: {'caught' if caught else 'NOT CAUGHT'} by {test.split('::')[1]} ({last})", flush=True
    )
    return caught


def baseline(chosen) -> list[str]:
    """Run each chosen break's test once on the clean tree; the tests that did not pass (a break counts as caught
    only by a test that passes without it)."""
    bad = []
    for test in dict.fromkeys(BREAKS[k][5] for k in chosen):
        code, last, _ = _pytest(test)
        if code != 0:
            print(f"baseline: {test} does not pass on the clean tree ({last})", flush=True)
            bad.append(test)
    return bad


def main(argv: list[str]) -> int:
    """``[INDEX ...] [--list] [--json]``: every break (or those given); ``--json`` prints the summary as one JSON
    object on stdout (the lines above go to stderr), which ``results.py --run deliberate_breaks`` saves."""
    if "--list" in argv:
        for k, (cls, what, rel, *_rest, test) in enumerate(BREAKS):
            print(f"[{k}] {cls}: {what} ({rel}) -> {test}")
        return 0
    as_json = "--json" in argv
    if as_json:
        sys.stdout = sys.stderr  # the progress lines; the JSON goes to the real stdout
    started = time.perf_counter()
    chosen = [int(a) for a in argv if a != "--json"] or range(len(BREAKS))
    tests = list(dict.fromkeys(BREAKS[k][5] for k in chosen))
    bad = baseline(chosen)
    print(f"baseline: {len(tests) - len(bad)} passed" + (f", {len(bad)} not" if bad else ""), flush=True)
    caught = {k: BREAKS[k][5] not in bad and run(k) for k in chosen}
    missed = [k for k, c in caught.items() if not c]
    print(f"caught: {len(chosen) - len(missed)} of {len(chosen)}" + (f"; not caught: {missed}" if missed else ""))
    if as_json:
        sys.stdout = sys.__stdout__
        per_break = [
            {"index": k, "class": BREAKS[k][0], "what": BREAKS[k][1], "file": BREAKS[k][2], "test": BREAKS[k][5],
             "caught": caught[k]}
            for k in chosen
        ]  # fmt: skip
        summary = {
            "breaks": len(chosen),
            "baseline_tests": len(tests),
            "baseline_passed": len(tests) - len(bad),
            "caught": len(chosen) - len(missed),
            "not_caught": missed,
            "per_break": per_break,
            "seconds": round(time.perf_counter() - started, 1),
        }
        print(json.dumps(summary, indent=1))
    return 1 if missed or bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
