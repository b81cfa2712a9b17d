"""hoi.progress: bounded log lines in a job (or without a terminal), a tqdm bar on a terminal, never both."""

import io
import logging

import pytest

from hoi import progress as P
from hoi.joblog import job_logging


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def _lines(caplog):
    return [r.getMessage() for r in caplog.records if r.name == "hoi.progress"]


@pytest.mark.parametrize("total,lines", [(1200, 10), (7, 10), (10, 3), (1, 10), (0, 10), (100, 0)])
def test_log_lines_are_bounded_and_end_at_the_total(caplog, total, lines):
    caplog.set_level(logging.INFO, "hoi.progress")
    out = FakeTerminal()
    P.set_job_mode(True)  # as inside a job: the terminal gets nothing
    try:
        with P.Progress(total, "flow cello", unit="step", lines=lines, stream=out) as bar:
            for i in range(total):
                bar.update(1, loss=1.0 / (i + 1))
    finally:
        P.set_job_mode(False)
    got = _lines(caplog)
    assert out.getvalue() == ""
    assert 1 <= len(got) <= lines + 1
    assert got[-1].startswith("flow cello")
    assert f"{total}/{total}" in got[-1] or (total == 0 and "0step" in got[-1])  # tqdm shows a total of 0 as none


def test_lines_fall_at_each_tenth(caplog):
    caplog.set_level(logging.INFO, "hoi.progress")
    P.set_job_mode(True)
    try:
        bar = P.Progress(100, "fit ours/cello", unit="step", lines=10)
        for _ in range(100):
            bar.update(1)
        bar.close()
        bar.close()  # once only
    finally:
        P.set_job_mode(False)
    got = _lines(caplog)
    assert len(got) == 10
    # a naive reference: the count printed in each line is 10, 20, ..., 100
    assert [int(g.split("/100")[0].split()[-1]) for g in got] == list(range(10, 101, 10))


def test_unknown_total_logs_at_powers_of_two(caplog):
    caplog.set_level(logging.INFO, "hoi.progress")
    P.set_job_mode(True)
    try:
        list(P.progress(iter(range(40)), "frames", unit="frame"))
    finally:
        P.set_job_mode(False)
    got = _lines(caplog)
    assert len(got) == 6 + 1  # 1, 2, 4, 8, 16, 32, then the end
    assert "40" in got[-1]


def test_a_terminal_gets_a_bar_and_no_log_lines(caplog):
    caplog.set_level(logging.INFO, "hoi.progress")
    out = FakeTerminal()
    assert list(P.progress(range(5), "annotate cello", unit="video", stream=out)) == list(range(5))
    assert "annotate cello" in out.getvalue() and "5/5" in out.getvalue()
    assert _lines(caplog) == []


def test_without_a_terminal_it_logs(caplog):
    caplog.set_level(logging.INFO, "hoi.progress")
    out = io.StringIO()
    list(P.progress(range(3), "world cello", unit="video", stream=out))
    assert out.getvalue() == "" and len(_lines(caplog)) >= 1


def test_a_job_log_holds_the_lines_and_the_mode_ends_with_it(tmp_path):
    path = tmp_path / "job.log"
    with job_logging(path):
        assert P._in_job
        list(P.progress(range(50), "flow skateboard", unit="step", lines=5))
    assert not P._in_job
    text = path.read_text()
    assert text.count("flow skateboard") == 5 and "50/50" in text


def test_bad_arguments():
    with pytest.raises(ValueError, match="total"):
        P.Progress(-1, "x")
    with pytest.raises(ValueError, match="lines"):
        P.Progress(3, "x", lines=-2)
