"""Feature templates: the paper's Table 2 as default, CRF++ syntax, derived columns, errors."""

import pytest

from routekit.segment.features import (
    CONLL_CHUNKING_TEMPLATE,
    PAPER_TEMPLATE,
    RICH_TEMPLATE,
    compile_template,
    ordinal_value,
    word_shape,
)

TOKENS = ["make", "left", ",", "first", "door", "on", "the", "right"]


def test_paper_template_is_table_2():
    t = compile_template(PAPER_TEMPLATE)
    feats = t.extract(TOKENS)
    assert len(feats) == len(TOKENS)
    at_door = dict(f.split("=", 1) for f in feats[4])
    # no lexicalization, x[j-4] .. x[j+3], (x[j-1], x[j]), (x[j], x[j+1])
    assert at_door == {
        "U00": "",
        "U01": "make",
        "U02": "left",
        "U03": ",",
        "U04": "first",
        "U05": "door",
        "U06": "on",
        "U07": "the",
        "U08": "right",
        "U09": "first/door",
        "U10": "door/on",
    }


def test_offsets_past_the_ends_read_as_crfpp_boundaries():
    feats = compile_template(PAPER_TEMPLATE).extract(["go", "left"])
    first = dict(f.split("=", 1) for f in feats[0])
    assert first["U01"] == "_B-4" and first["U04"] == "_B-1" and first["U07"] == "_B+1" and first["U08"] == "_B+2"
    assert first["U09"] == "_B-1/go"


def test_derived_and_extra_columns():
    t = compile_template(
        ["U1:%x[0,lower]", "U2:%x[0,shape]", "U3:%x[-1,ordinal]", "U4:%x[0,pos]/%x[1,1]", "U5:x=%x[0,suffix3]!", "B"]
    )
    feats = t.extract(["The", "2nd", "Door"], [["DT", "JJ", "NN"]])
    assert feats[2] == ["U1=door", "U2=Xx", "U3=2", "U4=NN/_B+1", "U5=x=oor!"]
    assert t.n_columns == 2
    with pytest.raises(ValueError, match="reads column 1"):
        t.extract(["The"])


def test_rich_and_conll_presets_compile():
    assert len(compile_template(RICH_TEMPLATE).features) > len(compile_template(PAPER_TEMPLATE).features)
    conll = compile_template(CONLL_CHUNKING_TEMPLATE)
    assert conll.n_columns == 2
    assert "U21=NN/VB/IN" in conll.extract(["a", "b", "c"], [["NN", "VB", "IN"]])[1]


def test_template_text_with_comments():
    t = compile_template("# words\nU00:%x[0,0]\n\nB\n")
    assert t.extract(["hi"]) == [["U00=hi"]]


@pytest.mark.parametrize(
    "lines, message",
    [
        (["U00:%x[0,0]"], "no 'B' line"),
        (["B"], "no 'U' feature"),
        (["X00:%x[0,0]", "B"], "expected 'U<name>:<macros>'"),
        (["U00:%x[0,colour]", "B"], "unknown column 'colour'"),
        (["U00:%x[0,0]", "U00:%x[1,0]", "B"], "duplicate feature name"),
        (["U00:%x[a,0]", "B"], "malformed"),
        (["U00:%x[0,0]", "B2:%x[0,0]/%x[1,0]"], "only first-order"),
    ],
)
def test_template_errors(lines, message):
    with pytest.raises(ValueError, match=message):
        compile_template(lines)


def test_ordinals_and_shapes():
    assert [ordinal_value(w) for w in ["First", "2nd", "third", "last", "END", "door"]] == [
        "1",
        "2",
        "3",
        "LAST",
        "END",
        "-",
    ]
    assert word_shape("Hallway") == "Xx" and word_shape("2nd") == "dx" and word_shape("B-12") == "X-d"
