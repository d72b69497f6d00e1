"""Checks of the command line's arguments before anything is simulated or written.

* :func:`check_output_dir`: the ``--out`` folder can be created and written (no file in
  the way, no read-only folder), without creating it.
* :func:`parse_scheduler` and :func:`probe_scheduler`: a ``--scheduler`` address is
  well-formed (scheme, host, port) and a Dask scheduler answers there. A Dask scheduler
  sends its handshake as soon as a connection opens; a web server sends nothing (Dask's
  client would wait for it past its own timeout) and another service sends bytes that Dask
  would read as the length of a huge frame (a MemoryError). The probe reads the first
  frame with a deadline and checks that it is a Dask handshake.
* :func:`check_run_count`: a campaign of very many runs is refused above a cap and
  announced (with a rough time) above :data:`WARN_RUNS`.
"""

from __future__ import annotations

import errno
import logging
import os
import socket
import struct
import tempfile
from pathlib import Path
from urllib.parse import urlsplit

from scenarios.errors import CampaignError

__all__ = ["DEFAULT_MAX_RUNS", "SCHEMES", "WARN_RUNS", "check_output_dir", "check_run_count",
           "parse_scheduler", "probe_scheduler"]

log = logging.getLogger(__name__)

SCHEMES = ("tcp", "tls", "ws", "wss")
"""Address schemes of Dask's comms that ``--scheduler`` accepts (a bare ``host:port`` is
``tcp``)."""
CONNECT_TIMEOUT = 5.0
"""Seconds to open the TCP connection to a scheduler."""
HANDSHAKE_TIMEOUT = 3.0
"""Seconds to wait for the scheduler's handshake frame."""
MAX_HANDSHAKE_BYTES = 1 << 20
"""A Dask handshake is well under 1 kB; a larger announced frame is not Dask."""
WARN_RUNS = 1000
"""A campaign of more runs is announced with a warning."""
DEFAULT_MAX_RUNS = 10_000
"""Default cap of runs per campaign (``--max-runs``)."""
WALL_PER_SIMULATED_SECOND = 0.1
"""Rough wall time of one core per simulated second of a run, s (measured RTF 0.09)."""


def check_output_dir(path: Path, option: str = "--out") -> None:
    """Check that ``path`` is, or can be created as, a writable folder; create nothing.

    A probe folder is created in (and removed from) the deepest existing ancestor, since
    ``os.access`` does not see read-only file systems for root.

    Parameters
    ----------
    path : pathlib.Path
    option : str
        Name of the option, for messages.

    Raises
    ------
    CampaignError
        Naming the option and the path: a file in the way, a read-only or missing folder.
    """
    text = str(path)
    if "\x00" in text:
        raise CampaignError(f"{option} {text!r}: a path cannot contain NUL")
    if not text.strip():
        raise CampaignError(f"{option}: empty path")
    path = Path(path)
    for part in path.parts:
        if len(os.fsencode(part)) > 255:
            raise CampaignError(f"{option} {text[:60]}...: a path component is longer "
                                "than 255 bytes")
    _check_links(path, option)
    if path.exists() and not path.is_dir():
        raise CampaignError(f"{option} {path}: is a file, not a folder")
    existing = path
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise CampaignError(f"{option} {path}: cannot be created, {existing} is a file")
    try:
        probe = tempfile.mkdtemp(prefix=".drmpc-probe-", dir=existing)
        os.rmdir(probe)
    except OSError as err:
        where = "" if existing == path else f" (its nearest existing parent {existing})"
        raise CampaignError(f"{option} {path}: cannot write there{where}: "
                            f"{err.strerror or err}") from None


def _check_links(path: Path, option: str) -> None:
    """Refuse a path (or a parent of it) that is a symlink loop or a dangling symlink."""
    for candidate in [path, *path.parents]:
        if not candidate.is_symlink():
            continue
        try:
            os.stat(candidate)
        except OSError as err:
            what = ("is a symlink loop" if err.errno == errno.ELOOP else
                    f"is a symlink to {os.readlink(candidate)}, which does not exist"
                    if err.errno == errno.ENOENT else f"cannot be followed ({err.strerror})")
            where = "" if candidate == path else f" (its parent {candidate})"
            raise CampaignError(f"{option} {path}{where}: {what}; give a folder or a new "
                                "path") from None


def parse_scheduler(address: str) -> tuple[str, str, int]:
    """Parse a ``--scheduler`` address into ``(scheme, host, port)``.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (or ``tls://``, ``ws://``, ``wss://``), or ``host:port``.

    Returns
    -------
    tuple of (str, str, int)

    Raises
    ------
    CampaignError
        If the address has no host or port, a port out of range, a web scheme, a path.
    """
    text = address.strip()
    hint = "give the scheduler's address, e.g. tcp://127.0.0.1:8786, or 'synchronous'"
    if not text:
        raise CampaignError(f"--scheduler {address!r}: empty address; {hint}")
    if "://" in text:
        scheme = text.split("://", 1)[0].lower()
    else:
        scheme, text = "tcp", "tcp://" + text
    if scheme in ("http", "https"):
        raise CampaignError(f"--scheduler {address}: a web address (the dashboard?); "
                            f"the scheduler speaks Dask's protocol: {hint}")
    if scheme not in SCHEMES:
        raise CampaignError(f"--scheduler {address}: unknown scheme {scheme!r} (use one of "
                            f"{', '.join(SCHEMES)}); {hint}")
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError as err:
        raise CampaignError(f"--scheduler {address}: malformed address ({err}); {hint}"
                            ) from None
    if parts.path not in ("", "/") or parts.query or parts.fragment:
        raise CampaignError(f"--scheduler {address}: an address has no path or query; {hint}")
    if not parts.hostname:
        raise CampaignError(f"--scheduler {address}: no host; {hint}")
    if port is None or port == 0:
        raise CampaignError(f"--scheduler {address}: no port (a scheduler listens on 8786 "
                            f"by default); {hint}")
    return scheme, parts.hostname, port


def _recv_exactly(sock: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise ConnectionError("the server closed the connection")
        data += chunk
    return data


def probe_scheduler(address: str) -> None:
    """Check that a Dask scheduler answers at ``address`` (within a few seconds).

    Raises
    ------
    CampaignError
        If the address is malformed, nothing listens, or what answers is not Dask.
    """
    scheme, host, port = parse_scheduler(address)
    try:
        sock = socket.create_connection((host, port), timeout=CONNECT_TIMEOUT)
    except socket.gaierror as err:
        raise CampaignError(f"--scheduler {address}: cannot connect: unknown host {host!r} "
                            f"({err.strerror})") from None
    except TimeoutError:
        raise CampaignError(f"--scheduler {address}: cannot connect: no answer within "
                            f"{CONNECT_TIMEOUT:g} s") from None
    except OSError as err:
        raise CampaignError(f"--scheduler {address}: cannot connect: "
                            f"{err.strerror or err}") from None
    with sock:
        if scheme != "tcp":  # TLS and websockets handshake first; Dask's client checks them
            return
        sock.settimeout(HANDSHAKE_TIMEOUT)
        not_dask = f"--scheduler {address}: not a Dask scheduler"
        try:
            (n,) = struct.unpack("<Q", _recv_exactly(sock, 8))
            if not 0 < n <= MAX_HANDSHAKE_BYTES:
                raise CampaignError(f"{not_dask} (it announced a first frame of {n} bytes)")
            body = _recv_exactly(sock, n)
        except TimeoutError:
            raise CampaignError(f"{not_dask}: it sent no Dask handshake within "
                                f"{HANDSHAKE_TIMEOUT:g} s (a web server? the dashboard is "
                                "usually on 8787, the scheduler on 8786)") from None
        except OSError as err:
            raise CampaignError(f"{not_dask}: {err}") from None
        if b"pickle-protocol" not in body:
            raise CampaignError(f"{not_dask}: its first frame is not a Dask handshake")


def check_run_count(n_runs: int, max_runs: int, seconds_per_run: float, workers: int) -> None:
    """Refuse a campaign above ``max_runs`` runs; warn above :data:`WARN_RUNS`.

    Parameters
    ----------
    n_runs : int
        Runs of the campaign (repeats dropped).
    max_runs : int
        The cap (``--max-runs``).
    seconds_per_run : float
        Simulated seconds per run (mean over the scenarios).
    workers : int
        Workers the runs are spread over.

    Raises
    ------
    CampaignError
        If ``n_runs > max_runs``.
    """
    hours = n_runs * seconds_per_run * WALL_PER_SIMULATED_SECOND / max(workers, 1) / 3600
    if n_runs > max_runs:
        raise CampaignError(f"--seeds: the campaign has {n_runs} runs (roughly {hours:.1f} h "
                            f"on {workers} workers), above --max-runs {max_runs}; use fewer "
                            "seeds or controllers, or raise --max-runs")
    if n_runs > WARN_RUNS:
        log.warning("the campaign has %d runs: roughly %.1f h on %d workers (finished runs "
                    "are saved; Ctrl-C and the same command resume)", n_runs, hours, workers)
