"""Reading a campaign folder as untrusted input, and OS errors as one line.

A campaign folder may come from someone else (a colleague's ``results/``, an archive from a
paper): every name in it and every file it holds is untrusted input (threat model in
``docs/reliability.md``). This module holds the checks that every reader of a campaign
folder goes through:

* :func:`inside`: a path built from names of the folder resolves (symlinks followed) to a
  place inside the campaign folder; a path that leaves it is refused before it is opened,
  moved or written.
* :func:`read_bounded` / :func:`read_json_bounded`: a file is read only if it is a regular
  file of at most a given size; it is opened with ``O_NONBLOCK`` (a named pipe does not
  block the open), checked with ``fstat`` (a pipe, a device such as ``/dev/zero``, a folder
  are refused) and read with a bound (a file that grows while read is refused too).
* :func:`check_output_paths`: the files a command is about to write in the campaign folder
  are absent or regular files inside it (not a folder, not a symlink leading out).
* :func:`os_error_text`: an :class:`OSError` as one line that names the path and what is
  wrong (``/x/report.html: is a folder, not a file``).

A folder that fails a check raises :class:`UnsafeFolderError` (a :class:`CampaignError`:
exit code 2 on the command line) before anything is moved or written. Damage that a crash or
a full disk can cause (a truncated ``metrics.json``, a broken ``.npz``) is not tampering: it
stays a :class:`~scenarios.errors.ResultFormatError` and the run is quarantined, inside the
campaign, as before.
"""

from __future__ import annotations

import errno
import json
import os
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from scenarios.errors import CampaignError, ResultFormatError

__all__ = ["MAX_JSON_BYTES", "MAX_MANIFEST_BYTES", "MAX_NPZ_BYTES", "UnsafeFolderError",
           "check_output_paths", "check_regular", "inside", "os_error_text", "read_bounded",
           "read_json_bounded"]

MAX_JSON_BYTES = 4 << 20
"""Largest run JSON file read (``metrics.json``, ``result.json``), bytes: a run writes a few
kB (one entry per constraint, at most 48)."""

MAX_MANIFEST_BYTES = 64 << 20
"""Largest ``campaign.json`` read, bytes: 10,000 runs (``--max-runs``) take about 3 MB."""

MAX_NPZ_BYTES = 4 << 30
"""Largest ``result.npz`` opened, and largest sum of its members' uncompressed sizes, bytes:
a run at the schema's bounds keeps about 0.4 GB of states and clearances plus its plans."""


class UnsafeFolderError(CampaignError):
    """A campaign folder holds something a reader must not follow, open or read.

    The message names the file and what is wrong. Raised before anything is moved or
    written; the command line exits with code 2.
    """


def _real(path: Path) -> Path:
    try:
        return Path(os.path.realpath(path))
    except (OSError, ValueError) as err:   # a symlink loop (strict=False still may raise)
        raise UnsafeFolderError(f"{path}: cannot be resolved ({os_error_text(err)})") from None


def inside(root: str | Path, path: str | Path) -> Path:
    """Return ``path`` if it resolves to a place inside ``root``, else refuse it.

    Symlinks are followed (a link to another place in the folder is fine, a link that leads
    out is not); a path that does not exist yet is checked through its existing parents.

    Parameters
    ----------
    root : str or pathlib.Path
        The campaign folder.
    path : str or pathlib.Path
        A path built from names read from the folder.

    Returns
    -------
    pathlib.Path
        ``path`` unchanged.

    Raises
    ------
    UnsafeFolderError
        If ``path`` leads outside ``root`` (``..``, an absolute name, a symlink).
    """
    root, path = Path(root), Path(path)
    real_root, real = _real(root), _real(path)
    if real != real_root and not real.is_relative_to(real_root):
        raise UnsafeFolderError(f"{path}: leads outside the campaign folder {root} (to "
                                f"{real}); the folder was altered, it is not read")
    return path


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_regular(path: str | Path, limit: int, root: str | Path | None = None) -> int:
    """Check, without opening it, that ``path`` is a regular file of at most ``limit`` bytes.

    Returns
    -------
    int
        Its size, bytes.

    Raises
    ------
    UnsafeFolderError
        If it leads outside ``root`` (when given), is not a regular file, or is too large.
    FileNotFoundError
        If it does not exist.
    """
    path = Path(path)
    if root is not None:
        inside(root, path)
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise UnsafeFolderError(f"{path}: is {_kind(st.st_mode)}, not a regular file; it is "
                                "not read")
    if st.st_size > limit:
        raise UnsafeFolderError(f"{path}: {st.st_size} bytes, more than the {limit} a "
                                "drmpc file of this kind can have; it is not read")
    return st.st_size


def read_bounded(path: str | Path, limit: int, root: str | Path | None = None) -> bytes:
    """Read a regular file of at most ``limit`` bytes, never blocking on it.

    The file is opened with ``O_NONBLOCK`` (a named pipe without a writer does not block the
    open), checked with ``fstat`` after the open (what was opened is what is read) and read
    with a bound of ``limit + 1`` bytes.

    Parameters
    ----------
    path : str or pathlib.Path
    limit : int
        Largest size accepted, bytes.
    root : str or pathlib.Path, optional
        The campaign folder ``path`` must stay inside (:func:`inside`).

    Returns
    -------
    bytes

    Raises
    ------
    UnsafeFolderError
        If it leads outside ``root``, is not a regular file, or holds more than ``limit``
        bytes.
    OSError
        If it cannot be opened or read (``FileNotFoundError`` if it does not exist).
    """
    path = Path(path)
    if root is not None:
        inside(root, path)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeFolderError(f"{path}: is {_kind(st.st_mode)}, not a regular file; "
                                    "it is not read")
        if st.st_size > limit:
            raise UnsafeFolderError(f"{path}: {st.st_size} bytes, more than the {limit} a "
                                    "drmpc file of this kind can have; it is not read")
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > limit:
            raise UnsafeFolderError(f"{path}: grew past {limit} bytes while read; it is not "
                                    "read")
        return b"".join(chunks)
    finally:
        os.close(fd)


def read_json_bounded(path: str | Path, limit: int = MAX_JSON_BYTES,
                      root: str | Path | None = None) -> Any:
    """Read JSON from a bounded regular file.

    ``NaN`` and ``Infinity`` are read as floats, for the caller's range checks to name the
    field that holds them (:func:`scenarios.campaigns.campaign_folder.find_nonfinite`).

    Raises
    ------
    UnsafeFolderError
        As :func:`read_bounded`.
    ResultFormatError
        If the file is missing, unreadable, not UTF-8 or not strict JSON (the message names
        it): damage a crash can cause, for the caller to quarantine.
    """
    path = Path(path)
    try:
        data = read_bounded(path, limit, root)
    except FileNotFoundError:
        raise ResultFormatError(f"{path}: missing") from None
    except UnsafeFolderError:
        raise
    except OSError as err:
        raise ResultFormatError(f"{path}: cannot be read: {os_error_text(err)}") from None
    try:
        return json.loads(data.decode("utf-8"), object_pairs_hook=unique_keys)
    except UnicodeDecodeError as err:
        raise ResultFormatError(f"{path}: not UTF-8 text: {err}") from None
    except (json.JSONDecodeError, RecursionError) as err:
        raise ResultFormatError(f"{path}: not valid JSON (truncated?): {err}") from None
    except ValueError as err:  # a repeated key, a number of more than 4300 digits
        raise ResultFormatError(f"{path}: not valid JSON: {err}") from None


def unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """Build a JSON object from its pairs, refusing a key given twice (``object_pairs_hook``).

    ``json`` keeps the last of repeated keys and other readers the first, so a file with a
    repeated key says two things (``{"seed": 0, "seed": 1}``); drmpc never writes one.

    Raises
    ------
    ValueError
        Naming the first repeated key.
    """
    obj: dict[str, Any] = {}
    for key, value in pairs:
        if key in obj:
            raise ValueError(f"key {key[:64]!r} is given twice in one object")
        obj[key] = value
    return obj


def check_output_paths(root: str | Path, names: Iterable[str], folders: Iterable[str] = ()
                       ) -> None:
    """Check that the outputs a command writes into ``root`` can be written there safely.

    Each of ``names`` (files) must be absent or a regular file, each of ``folders`` absent
    or a folder, and none may resolve outside ``root`` (a symlink planted in a received
    folder would make the command overwrite a file elsewhere).

    Raises
    ------
    UnsafeFolderError
        Naming the first path in the way and what is wrong with it.
    """
    root = Path(root)
    for name, want_dir in [(n, False) for n in names] + [(f, True) for f in folders]:
        path = root / name
        if not os.path.lexists(path):
            continue
        inside(root, path)
        try:
            st = os.stat(path)
        except OSError as err:
            raise UnsafeFolderError(f"{path}: {os_error_text(err)}") from None
        if want_dir and not stat.S_ISDIR(st.st_mode):
            raise UnsafeFolderError(f"{path}: is a file, not a folder; drmpc writes a folder "
                                    "there: move it away")
        if not want_dir and not stat.S_ISREG(st.st_mode):
            raise UnsafeFolderError(f"{path}: is {_kind(st.st_mode)}, not a file; drmpc "
                                    "writes a file there: move it away")
        if not want_dir and st.st_nlink > 1:  # writing it would change the other names
            raise UnsafeFolderError(f"{path}: is a hard link ({st.st_nlink} names of one "
                                    "file); drmpc would overwrite every name of it: move it "
                                    "away")


_WHAT = {
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EROFS: "read-only file system",
    errno.EISDIR: "is a folder, not a file",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EEXIST: "already exists (a file in the way?)",
    errno.ELOOP: "a symlink loop",
    errno.ENAMETOOLONG: "name too long",
    errno.ENOENT: "no such file or folder (a dangling symlink?)",
    errno.EPIPE: "the reader closed the pipe",
    errno.EBADF: "the stream is closed",
    errno.EIO: "input/output error",
    errno.EMFILE: "too many open files",
}


def os_error_text(err: OSError) -> str:
    """Return an OS error as ``"<path>: <what is wrong>"`` (or only what, without a path)."""
    what = _WHAT.get(err.errno or -1) or (err.strerror or str(err) or type(err).__name__)
    names = [n for n in (err.filename, err.filename2) if n is not None]
    if not names:
        return what
    text = " -> ".join(os.fsdecode(n) if isinstance(n, bytes | str) else str(n)
                       for n in names)
    return f"{text}: {what}"
