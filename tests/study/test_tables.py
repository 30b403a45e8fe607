"""The one table model: the same cells as text, Markdown and HTML."""

import pytest

from mjxcpg.study.tables import Table


def _table():
    return Table(["algorithm", "walking"], [["bo", "12"], ["random|x", "3"]], title="t", note="n")


def test_text_aligns_columns_and_keeps_title_and_note():
    lines = _table().text().splitlines()
    assert lines[0] == "t" and lines[-1] == "n"
    assert lines[1] == "algorithm  walking"
    assert lines[3] == "bo              12"
    assert lines[4] == "random|x         3"


def test_markdown_escapes_pipes_and_right_aligns_numbers():
    md = _table().markdown().splitlines()
    assert md[2] == "| algorithm | walking |"
    assert md[3] == "|---|---:|"
    assert md[5] == "| random\\|x | 3 |"


def test_html_escapes_cells():
    t = Table(["a", "b"], [["<x>", "1"]]).html()
    assert "&lt;x&gt;" in t and "<x>" not in t
    assert '<td class="num">1</td>' in t


def test_a_short_row_is_refused_naming_it():
    with pytest.raises(ValueError, match="row 0 has 1 cells"):
        Table(["a", "b"], [["only"]])
