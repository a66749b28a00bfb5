"""The one report renderer (femcheck.rendering): Markdown and HTML carry the same content."""

import json
import math

import numpy as np
import pandas as pd

from femcheck.rendering import (
    Command,
    Emphasis,
    Findings,
    Section,
    Verdict,
    jsonable,
    markdown_table,
    render_html,
    render_markdown,
    write_page,
)

PNG = bytes.fromhex("89504e470d0a1a0a")  # the PNG signature: enough to be embedded


def _page(tmp_path):
    plot = tmp_path / "plot_a.png"
    plot.write_bytes(PNG)
    table = pd.DataFrame({"name": ["a|b"], "value": [0.001234], "count": [3]})
    return [Section("", [Verdict("FAIL: 1 failure", failed=True), Command("femcheck x --y 1")]),
            Section("Study <1>", [Emphasis("study, 1.0 s"),
                                  Findings([("ok", "fine"), ("fail", "x < y broke")])]),
            Section("numbers", [table], level=3),
            Section("", [[plot]])]


def test_markdown_has_every_block_in_order(tmp_path):
    text = render_markdown("femcheck demo", _page(tmp_path))
    lines = text.splitlines()
    assert lines[0] == "# femcheck demo"
    assert "**FAIL: 1 failure**" in lines and "Command: `femcheck x --y 1`" in lines
    assert "## Study <1>" in lines and "_study, 1.0 s_" in lines and "### numbers" in lines
    assert lines.index("- **OK** fine") < lines.index("- **FAIL** x < y broke")
    # a pipe in a cell is escaped; small floats in e-form
    assert "| a\\|b | 1.23e-03 | 3 |" in lines
    assert "![plot_a](plot_a.png)" in lines


def test_html_escapes_text_embeds_plots_and_colours_the_verdict(tmp_path):
    page = render_html("femcheck demo", _page(tmp_path), digits=4)
    assert page.startswith("<!DOCTYPE html>") and page.endswith("</body></html>")
    assert "<h2>Study &lt;1&gt;</h2>" in page and "x &lt; y broke" in page
    assert "<li class='fail'><b>FAIL</b>" in page and "color:#cf222e" in page
    assert "<code>femcheck x --y 1</code>" in page
    assert "0.001234" in page  # four significant digits asked for
    assert "data:image/png;base64,iVBORw0KGgo=" in page  # the PNG bytes themselves
    passing = render_html("t", [Section("", [Verdict("PASS", failed=False)])])
    assert "color:#1a7f37" in passing and "#cf222e'" not in passing


def test_empty_table_is_said_not_drawn():
    assert markdown_table(pd.DataFrame()) == "_(none)_\n"
    assert "(none)" in render_html("t", [Section("empty", [pd.DataFrame()])])


def test_write_page_writes_both_files(tmp_path):
    index = write_page(tmp_path / "report", "femcheck demo", _page(tmp_path))
    assert index.name == "index.md" and (index.parent / "index.html").exists()
    assert index.read_text() == render_markdown("femcheck demo", _page(tmp_path))


def test_jsonable_turns_numpy_and_non_finite_values_into_json():
    value = {1: (np.float64(0.5), np.int64(2), np.bool_(True), math.nan, -math.inf)}
    round_trip = json.loads(json.dumps(jsonable(value), allow_nan=False))
    assert round_trip == {"1": [0.5, 2, True, None, None]}
