"""Run locks (claims): which sweep process runs a run, so that several sweeps of one folder
split the runs instead of computing each of them several times.

A run is claimed just before it starts by creating ``runs/<run_id>/claim.json`` with
``O_CREAT | O_EXCL``: of several processes, on one machine or on several machines sharing
the results folder, exactly one succeeds. The file names its owner (host, pid, a random
token), the sweep that will store the run (host, pid, a random id: ``Sweep``), and is kept
alive by a heartbeat: the owner touches its modification time every ``HEARTBEAT_S``
seconds while the run is computed. A claim is *stale*, and taken over by the next sweep
that wants the run, when its heartbeat is older than ``STALE_S`` seconds, when its owner
or its sweep is a process of this host that no longer exists (a killed sweep restarted at
once gets its runs back, also from Dask workers that outlived it), or when it was made for
the very sweep that asks again (its executor gave that attempt up: a lost Dask worker,
on whichever host). Taking over renames the stale file to a unique name first, which one
taker wins. A sweep clears the stale claims of its folder when it starts
(``clear_stale``). A claim ends when the run's tables are stored (the store replaces the
folder) or when its owner gives it up (``release``; an interrupted run does).
"""

from __future__ import annotations

import json
import os
import secrets
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

CLAIM = "claim.json"
HEARTBEAT_S = 10.0
STALE_S = 60.0


@dataclass(frozen=True)
class Sweep:
    """The sweep process that claims runs and stores them: its store's runs folder, host,
    pid and a random id."""

    runs_folder: Path
    host: str
    pid: int
    id: str


def this_sweep(runs_folder: Path) -> Sweep:
    """This process, as the sweep that stores the runs of ``runs_folder``."""
    return Sweep(runs_folder, socket.gethostname(), os.getpid(), secrets.token_hex(8))


@dataclass(frozen=True)
class Claim:
    """A held claim: its file and the token that proves ownership."""

    path: Path
    token: str


def _owner(path: Path) -> dict[str, object] | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def is_stale(path: Path, now: float | None = None, sweep: Sweep | None = None) -> bool:
    """Whether the claim at ``path`` may be taken over by ``sweep`` (see the module)."""
    try:
        age = (now if now is not None else time.time()) - path.stat().st_mtime
    except FileNotFoundError:
        return True
    if age > STALE_S:
        return True
    owner = _owner(path)
    if owner is None:  # being written, or unreadable: judged by its age alone
        return False
    stored_by = owner.get("sweep") or {}
    if sweep is not None and stored_by.get("id") == sweep.id:
        return True
    host = socket.gethostname()
    return any(
        who.get("host") == host and not _alive(int(who.get("pid", -1)))
        for who in (owner, stored_by)
        if who
    )


def describe(path: Path) -> str | None:
    """Who holds the claim at ``path`` and whether it is stale, or None when there is none."""
    owner = _owner(path)
    if owner is None and not path.exists():
        return None
    who = f"{owner.get('host')} pid {owner.get('pid')}" if owner else "an unknown owner"
    return f"{'stale claim' if is_stale(path) else 'claimed'} by {who}"


def _remove(path: Path) -> None:
    """Remove a stale claim: one taker wins the rename, the others find the file gone."""
    moved = path.with_name(f".stale-{secrets.token_hex(8)}.json")
    try:
        os.replace(path, moved)
    except FileNotFoundError:
        return
    moved.unlink(missing_ok=True)


def clear_stale(runs_folder: Path) -> None:
    """Remove the stale claims under ``runs_folder``, judged on this host.

    A sweep restarted on the host of a killed one so frees the runs that the killed one left
    claimed on workers of other hosts, which cannot tell that it died."""
    for path in runs_folder.glob(f"*/{CLAIM}"):
        if is_stale(path):
            _remove(path)


def try_claim(folder: Path, sweep: Sweep | None = None) -> Claim | None:
    """Claim the run whose folder is ``folder`` for ``sweep``; None when another live
    process holds it."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / CLAIM
    token = secrets.token_hex(8)
    owner: dict[str, object] = {"host": socket.gethostname(), "pid": os.getpid(), "token": token}
    if sweep is not None:
        owner["sweep"] = {"host": sweep.host, "pid": sweep.pid, "id": sweep.id}
    for _ in range(2):
        try:
            descriptor = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            if not is_stale(path, sweep=sweep):
                return None
            _remove(path)
            continue
        with os.fdopen(descriptor, "w", encoding="utf-8") as handle:
            json.dump(owner, handle)
        return Claim(path, token)
    return None


def held(claim: Claim) -> bool:
    """Whether ``claim`` is still this owner's."""
    owner = _owner(claim.path)
    return owner is not None and owner.get("token") == claim.token


def release(claim: Claim) -> None:
    """Give the claim up (only while it is still ours)."""
    if held(claim):
        claim.path.unlink(missing_ok=True)


@contextmanager
def heartbeat(claim: Claim) -> Iterator[None]:
    """Touch the claim every ``HEARTBEAT_S`` s while the block runs; give it up if the block
    raises (an interrupted run)."""
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(HEARTBEAT_S):
            try:
                os.utime(claim.path)
            except FileNotFoundError:
                return

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    except BaseException:
        release(claim)
        raise
    finally:
        stop.set()
        thread.join()
