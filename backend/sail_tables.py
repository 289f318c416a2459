"""The SAIL evaluation's tables (:func:`~routekit.backend.sail_eval.evaluate_sail`'s result, one task) next to the
published systems' accuracies."""

from __future__ import annotations

__all__ = ["PUBLISHED", "PUBLISHED_START_HEADING", "format_sail_table", "sail_markdown"]

PUBLISHED = {
    "Chen & Mooney 2011": (54.40, 16.18),
    "Chen 2012": (57.28, 19.18),
    "Kim & Mooney 2012": (57.22, 20.17),
    "Kim & Mooney 2013": (62.81, 26.57),
    "Artzi & Zettlemoyer 2013": (65.28, 31.93),
    "Artzi et al. 2014": (64.36, 35.44),
    "Andreas & Klein 2015": (59.6, None),
    "Mei et al. 2016": (71.05, 30.34),
}
"""Published accuracies (single sentence, paragraph; %) as NOTES.md tabulates them (Mei et al.: test)."""

PUBLISHED_START_HEADING = {
    "Chen & Mooney 2011": "not stated in the notes",
    "Chen 2012": "not stated in the notes",
    "Kim & Mooney 2012": "not stated in the notes",
    "Kim & Mooney 2013": "not stated in the notes",
    "Artzi & Zettlemoyer 2013": "fixed 0, gold trace includes the first turn (navi): not told",
    "Artzi et al. 2014": "fixed 0, gold trace includes the first turn (navi): not told",
    "Andreas & Klein 2015": "-1 read as 0 (align-comp): not told",
    "Mei et al. 2016": "first known heading - 90 (NeuralWalker): in effect given",
}
"""The start-heading convention of each published system, as the corpus notes describe its public code."""


def _title(result: dict) -> str:
    given = (
        " (start heading GIVEN: the system is told which way the follower faced)"
        if result["start_heading"] == "given"
        else ""
    )
    return (
        f"SAIL {result['task']} task, leave-one-map-out, success = final {result['criterion']}, "
        f"{result['segmentation']} segmentation, start heading {result['start_heading']}{given}"
    )


def format_sail_table(result: dict) -> str:
    """Plain-text table of one task next to the published numbers."""
    col = 0 if result["task"] == "single" else 1
    lines = [
        _title(result),
        "examples per map: " + ", ".join(f"{m} {n}" for m, n in result["examples"].items()),
        "",
        f"{'':26} {'accuracy':>9} {'grid':>8} {'jelly':>8} {'l':>8}",
    ]
    for r in result["rows"]:
        pm = r["per_map"]
        lines.append(
            f"{'routekit ' + r['front_end']:26} {r['accuracy']:9.2f} {pm['grid']:8.2f} {pm['jelly']:8.2f} "
            f"{pm['l']:8.2f}"
        )
    seg = result.get("data_segmentation")
    if seg:
        lines.append(
            f"\n{seg['paragraphs']} paragraphs: {seg['with_gaps']} with gaps in their sentence numbers, "
            f"{seg['without_sentences']} without sentences ({seg['handling']})"
        )
    lines.append(f"\npublished ({'single sentence, final pose' if col == 0 else 'paragraph, final place'}):")
    for name, figures in PUBLISHED.items():
        v = figures[col]
        shown = "-" if v is None else f"{v:.2f}"
        lines.append(f"{name:26} {shown:>9}   start heading: {PUBLISHED_START_HEADING[name]}")
    return "\n".join(lines)


def sail_markdown(result: dict) -> str:
    """A markdown table of one task next to the published numbers (for docs/sail.md).

    For single sentences scored on the pose, the place-only figure of each row is in its own last column.
    """
    col = 0 if result["task"] == "single" else 1
    extra = result["task"] == "single" and result["criterion"] == "pose"
    place = {r["front_end"]: r["accuracy"] for r in result["rows_by_criterion"]["place"]} if extra else {}
    head = f"| {result['task']}: final {result['criterion']} | start heading | accuracy | grid | jelly | l |"
    rule = "|---|---|---|---|---|---|"
    if extra:
        head, rule = head + " place only (heading ignored; not the published metric) |", rule + "---|"
    lines = [head, rule]
    for r in result["rows"]:
        pm = r["per_map"]
        line = (
            f"| routekit {r['front_end']} | {result['start_heading']} | **{r['accuracy']:.2f}** | {pm['grid']:.2f} "
            f"| {pm['jelly']:.2f} | {pm['l']:.2f} |"
        )
        lines.append(line + (f" {place[r['front_end']]:.2f} |" if extra else ""))
    for name, figures in PUBLISHED.items():
        v = figures[col]
        if v is not None:
            lines.append(f"| {name} | {PUBLISHED_START_HEADING[name]} | {v:.2f} | | | |" + (" |" if extra else ""))
    return "\n".join(lines)
