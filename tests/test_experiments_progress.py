"""Progress of long commands: ETA, plain lines in a log, nested reports reach the outer bar."""

from __future__ import annotations

import io
import re

from tdhl.experiments import progress as prog


def test_plain_lines_give_an_eta_and_name_the_finished_cell() -> None:
    out = io.StringIO()
    bar = prog.Progress(10, "evaluation", "trials", stream=out, every_s=0.0, tty=False)
    bar.items_total = 2
    first = out.getvalue()
    assert "0/10 trials" in first and "ETA ?" in first
    with prog.tagged("cell-a"), prog.local_sink(bar):
        prog.report(2)
    bar.finish("cell-a", 5, "TDHL-RL / grasp_place")  # 5 trials, 2 reported: 3 more done
    assert bar.done == 5
    last = out.getvalue().strip().splitlines()[-1]
    assert "5/10 trials, 1/2 cells" in last and "TDHL-RL / grasp_place" in last
    assert re.search(r"ETA \d+s", last), last
    bar.close()


def test_a_nested_sink_forwards_to_the_outer_one() -> None:
    outer = prog.Progress(4, "outer", "trials", enabled=False)
    inner = prog.Progress(4, "inner", "trials", enabled=False)
    with prog.local_sink(outer), prog.local_sink(inner):
        prog.report(1)
        prog.report(1)
    assert inner.done == 2 and outer.done == 2
    prog.report(1)  # no sink: nothing moves
    assert outer.done == 2


def test_durations_read_like_durations() -> None:
    assert prog.format_duration(5) == "5s"
    assert prog.format_duration(75) == "1m15s"
    assert prog.format_duration(3725) == "1h02m"
