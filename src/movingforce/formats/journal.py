"""The journal of a long run: what lets ``process`` and ``study`` resume after an interruption.

A journal is a text file appended to as each job finishes, one line per job, every line ending
in a newline and every append forced to the disk (fsync) before the next job is recorded. A
run killed in the middle of an append (SIGKILL, a power cut) leaves at most a last line
without its newline, which :func:`read_journal` drops: the job it belonged to runs again. A
rerun reads the journal, skips the jobs it holds under the same key, and appends the others.

The two long commands keep their journal where their output allows it:

* a study's rows carry their key (point, seed, variant), so its CSV output is its journal
  (:mod:`movingforce.studies.grids`): rows appended as points finish;
* a vehicle table (CSV, Parquet) is written whole at the end and a record may have no
  vehicles, so ``process`` journals beside it, ``OUTPUT.journal.jsonl``
  (:mod:`movingforce.field.process`): a header line with the settings' fingerprint, then one
  JSON line per finished record with its rows.
"""

from __future__ import annotations

import contextlib
import os

from ..errors import MovingForceError
from .paths import check_input


def read_journal(path, what: str = "journal", advice: str = "") -> tuple[str, bool]:
    """The complete lines of a journal, and whether a cut last line was dropped.

    Parameters
    ----------
    path : path
        The journal (it must exist).
    what : str
        What the file is, for the error message.
    advice : str
        What the user can do, appended to the error message.

    Returns
    -------
    text : str
        The file's text up to and including its last newline.
    repaired : bool
        True when the file ended in a line cut short (a killed append), which is left out.

    Raises
    ------
    MovingForceError
        The file is not UTF-8 text, or cannot be read.
    """
    path = check_input(path, what, MovingForceError)  # a FIFO would block
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise MovingForceError(f"'{path}' is not a {what} (not UTF-8 text)"
                               + (f"; {advice}" if advice else "")) from None
    except OSError as error:
        raise MovingForceError(f"cannot read '{path}': {error.strerror}") from None
    repaired = bool(text) and not text.endswith("\n")
    if repaired:
        text = text[:text.rfind("\n") + 1]
    return text, repaired


def append_journal(path, text: str, kept: str = "") -> None:
    """Append whole lines to a journal and force them to the disk.

    The write either lands whole or, when the disk refuses it (full, quota), is cut back to
    the file as it was, so no half line is left behind by an error this process sees.

    Parameters
    ----------
    path : path
        The journal; it must exist (create it with its first lines by an atomic write).
    text : str
        One or more lines, each ending in a newline.
    kept : str
        What the error message says is kept in the file when the append fails.

    Raises
    ------
    MovingForceError
        The write failed (the file keeps its earlier lines).
    """
    if text and not text.endswith("\n"):
        raise ValueError("a journal takes whole lines")
    data = text.encode()
    descriptor = size = None
    try:
        descriptor = os.open(path, os.O_WRONLY | os.O_APPEND)
        size = os.fstat(descriptor).st_size
        view = memoryview(data)
        while view:
            view = view[os.write(descriptor, view):]
        os.fsync(descriptor)
    except OSError as error:
        if size is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(descriptor, size)
        raise MovingForceError(f"cannot write '{path}': {error.strerror or error}"
                               + (f"; {kept}" if kept else "")) from None
    finally:
        if descriptor is not None:
            os.close(descriptor)
