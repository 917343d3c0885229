"""The journal that lets long runs resume (formats/journal.py): whole lines, forced to disk,
a line cut by a kill dropped, a refused write cut back."""

from __future__ import annotations

import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from movingforce.errors import MovingForceError
from movingforce.formats.journal import append_journal, read_journal

LINES = st.lists(st.text(alphabet=st.characters(blacklist_characters="\n\r",
                                                blacklist_categories=("Cs",)), max_size=20),
                 max_size=6)


@settings(max_examples=60, deadline=None)
@given(lines=LINES, cut=st.integers(min_value=1, max_value=40))
def test_a_cut_last_line_is_dropped_and_whole_lines_kept(tmp_path_factory, lines, cut):
    """Oracle: the journal's contract - appends of whole lines read back exactly; a kill in
    the middle of the next append (any prefix of it, without its newline) reads back as the
    lines before it, flagged repaired."""
    path = tmp_path_factory.mktemp("j") / "journal"
    path.write_text("")
    for line in lines:
        append_journal(path, line + "\n")
    text, repaired = read_journal(path)
    assert text.split("\n")[:-1] == lines and not repaired
    tail = ("x" * 40)[:cut]
    with path.open("a") as handle:
        handle.write(tail)  # what a SIGKILL mid-append leaves
    text, repaired = read_journal(path)
    assert text.split("\n")[:-1] == lines and repaired


def test_only_whole_lines_are_appended(tmp_path):
    path = tmp_path / "journal"
    path.write_text("a\n")
    with pytest.raises(ValueError, match="whole lines"):
        append_journal(path, "b")
    assert path.read_text() == "a\n"


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_refused_write_is_one_error_naming_the_file_and_what_is_kept():
    """Oracle: ENOSPC (/dev/full refuses every write) - one MovingForceError naming the file
    and the advice, no OSError escaping."""
    with pytest.raises(MovingForceError, match=r"cannot write '/dev/full'.*rows kept"):
        append_journal("/dev/full", "a\n", kept="rows kept")


def test_a_journal_that_is_not_text_is_refused_with_the_advice(tmp_path):
    path = tmp_path / "journal"
    path.write_bytes(b"\xff\xfe\x81\n")
    with pytest.raises(MovingForceError, match=r"is not a study output \(not UTF-8 text\); "
                                               r"move it"):
        read_journal(path, "study output", "move it")
