"""The report's HTML kit: hover notes on `Table.html` cells, the header-less table, the style
sheet's numeric cells."""

from __future__ import annotations

import pytest

from mjxcpg.report.html import CSS, bare_table, escape, text_table
from mjxcpg.study.tables import Table


def test_table_titles_put_each_note_on_its_body_cell_and_leave_the_rest():
    table = Table(
        ["algorithm", "count"],
        [["a", "1"], ["b<", "2"]],
        titles=[["", "per seed: 1 0"], ["", 'say "2"']],
    )
    out = table.html()
    assert '<td class="num" title="per seed: 1 0">1</td>' in out
    assert '<td class="num" title="say &quot;2&quot;">2</td>' in out
    assert "<td>a</td>" in out and "<td>b&lt;</td>" in out
    assert out.count("title=") == 2 and "<th>algorithm</th>" in out


def test_table_titles_need_one_note_per_body_cell():
    with pytest.raises(ValueError, match="one note per body cell"):
        Table(["x", "y"], [["1", "2"]], titles=[["only one"]])


def test_text_tables_align_left_and_bare_tables_have_no_header():
    assert 'class="num"' not in text_table(["what", "value"], [["n", "3"]]).html()
    out = bare_table([["reward", "+0.1"], ["fell", "no"]])
    assert "<th" not in out and "<td>reward</td><td>+0.1</td>" in out
    assert escape('<a href="x">') == "&lt;a href=&quot;x&quot;&gt;"


def test_the_style_sheet_right_aligns_numeric_cells():
    assert "td.num{text-align:right" in CSS
