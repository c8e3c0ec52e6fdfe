"""Output directories: checked before anything runs, never silently overwritten.

:func:`prepare_output_dir` is called by ``pcsim run``, ``study`` and ``sweep`` before the
first case starts: it refuses a path that cannot be written as UTF-8 text (results files
record paths and configurations as UTF-8), creates the directory and proves it writable
with a probe file, so an unwritable ``--out`` is found in a second, not after the run.
:func:`existing_outputs` lists what a directory already holds of pcsim's files, for the
"holds results, pass --overwrite" refusal.
"""

from __future__ import annotations

import json
import os

from ._atomic import atomic_path

__all__ = ["OutputDirError", "claim_output", "existing_outputs", "prepare_output_dir", "RUN_FILES",
           "STUDY_FILES", "SWEEP_FILES", "IDENTIFY_FILES", "ALL_FILES"]

# What each command writes at the top of its --out (cases/ holds one directory per case).
RUN_FILES = ("summary.json", "results.nc")
STUDY_FILES = ("study.json", "summary.csv", "cases.csv", "report.md", "plots", "cases")
SWEEP_FILES = ("sweep.json", "catalog.csv", "plots", "cases")
IDENTIFY_FILES = ("identify.json", "parameters.csv", "targets.csv", "report.md", "plots",
                  "cases")
ALL_FILES = tuple(dict.fromkeys(RUN_FILES + STUDY_FILES + SWEEP_FILES + IDENTIFY_FILES))


class OutputDirError(ValueError):
    """An output directory that cannot be used; ``str()`` says why and what to do."""


def _display(path: str) -> str:
    # A path with undecodable bytes (surrogate escapes) printed without crashing.
    return os.fsdecode(path).encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def existing_outputs(out: str, names: tuple[str, ...] = ALL_FILES) -> list[str]:
    """The names of ``names`` present in directory ``out`` (empty if ``out`` does not exist)."""
    return [n for n in names if os.path.lexists(os.path.join(out, n))]


def prepare_output_dir(out: str) -> str:
    """Check ``out`` can hold results, create it, and return its absolute path.

    Raises :class:`OutputDirError` naming ``--out`` when the path is not UTF-8 text, is not
    a directory, or cannot be created or written to.
    """
    if not os.fspath(out):  # "" would silently mean the current directory
        raise OutputDirError("--out: empty path; name the output directory")
    try:
        os.fsdecode(out).encode("utf-8")
    except UnicodeEncodeError:
        raise OutputDirError(
            f"--out {_display(out)}: the path is not valid UTF-8 (results files record paths "
            "as UTF-8 text); choose a directory name of UTF-8 characters") from None
    path = os.path.abspath(out)
    if os.path.exists(path) and not os.path.isdir(path):
        raise OutputDirError(f"--out {_display(out)}: exists and is not a directory")
    try:
        os.makedirs(path, exist_ok=True)
        # A real write, as results are written (temporary file + rename): catches read-only
        # mounts and ACLs that os.access misses.
        with atomic_path(os.path.join(path, ".pcsim-write-test")) as tmp:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write("ok\n")
        os.remove(os.path.join(path, ".pcsim-write-test"))
    except OSError as exc:
        raise OutputDirError(f"--out {_display(out)}: cannot write there: "
                             f"{exc.strerror or exc}") from None
    return path


_MARKER = {"study": "study.json", "sweep": "sweep.json", "identify": "identify.json"}


def claim_output(out: str, kind: str, fingerprint: str | None = None,
                 overwrite: bool = False) -> None:
    """Refuse to write the results of a ``kind`` ("run", "study", "sweep") into ``out`` when
    it holds other results, unless ``overwrite``.

    A run is refused over any pcsim results.  A study or sweep resumes (no error) when
    ``out`` holds the same one: its marker file (study.json / sweep.json) records the same
    ``fingerprint``; anything else there is refused.  Raises :class:`OutputDirError`.
    """
    present = existing_outputs(out)
    if not present or overwrite:
        return
    shown = _display(out)
    advice = ("pass --overwrite to replace them, or choose another --out")
    if kind == "run":
        raise OutputDirError(f"--out {shown}: already holds results ({', '.join(present)}); "
                             + advice)
    marker = os.path.join(out, _MARKER[kind])
    if _MARKER[kind] not in present:
        raise OutputDirError(f"--out {shown}: holds other pcsim results ({', '.join(present)}), "
                             f"not a {kind}'s; " + advice)
    try:
        with open(marker, encoding="utf-8") as fh:
            recorded = json.load(fh).get("fingerprint")
    except (OSError, ValueError, AttributeError) as exc:
        raise OutputDirError(f"--out {shown}: unreadable {_MARKER[kind]} ({exc}); "
                             + advice) from None
    if recorded != fingerprint:
        raise OutputDirError(
            f"--out {shown}: holds the results of another {kind} (its cases or evaluation "
            f"settings differ from this one's); pass --overwrite to replace them (finished "
            f"cases whose configuration is unchanged are kept), or choose another --out")
