"""One run per output folder: an exclusive lock naming its holder.

The lock is ``flock`` on ``FOLDER/.lock``: the kernel drops it when its holder dies, however it
dies, so a lock file left by a killed run is stale by construction and is simply taken over.
Where the file system has no ``flock`` (some network mounts), the file's contents decide: a
holder on this host whose process is gone is stale; any other holder is respected.

A hold belongs to a thread: the thread that holds a folder may take it again (a command holds
its folder and calls a study that takes it too), another thread of the same process is refused
as another process is (each opens the file anew, and ``flock`` locks an open file, not a process).
"""

from __future__ import annotations

import errno
import fcntl
import functools
import inspect
import json
import os
import socket
import threading
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

from ..errors import ConfigError

LOCK = ".lock"
_held: dict[tuple[Path, int], list] = {}   # (folder, thread) -> [fd, depth]: a thread may nest its holds


def _holder_text(path: Path) -> str:
    try:
        h = json.loads(path.read_text(encoding="utf-8"))
        mine = " (another thread of this process)" if (h["pid"], h["host"]) == (os.getpid(), socket.gethostname()) else ""
        return f"pid {h['pid']} on {h['host']}{mine} since {h['started']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


def _refuse(folder: Path, path: Path):
    return ConfigError("--out", str(folder), f"a folder no other run is writing to; it is locked by "
                                             f"{_holder_text(path)} (remove {path} if that run is gone)")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stale_without_flock(path: Path) -> bool:
    try:
        h = json.loads(path.read_text(encoding="utf-8"))
        return h["host"] == socket.gethostname() and not _pid_alive(int(h["pid"]))
    except FileNotFoundError:
        return True
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _acquire(folder: Path) -> int:
    path = folder / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise _refuse(folder, path) from None
    except OSError as exc:
        if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOTSUP):
            os.close(fd)
            raise
        if os.fstat(fd).st_size and not _stale_without_flock(path):
            os.close(fd)
            raise _refuse(folder, path) from None
    holder = {"pid": os.getpid(), "host": socket.gethostname(),
              "started": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    os.ftruncate(fd, 0)
    os.pwrite(fd, json.dumps(holder).encode(), 0)
    return fd


def refuse_if_held(folder: Path) -> None:
    """The refusal :func:`folder_lock` would give if another process or thread holds ``folder``; nothing is made or
    taken (a check before work that comes before the hold, such as a pilot run)."""
    if (folder.resolve(), threading.get_ident()) in _held:
        return
    path = folder / LOCK
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:          # no lock file, or none this user can open: folder_lock decides
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _refuse(folder, path) from None
    except OSError:          # no flock here: folder_lock decides from the file's contents
        pass
    finally:
        os.close(fd)         # closing releases a lock taken here


@contextmanager
def folder_lock(folder: Path | str):
    """Hold ``folder`` for this thread (made if needed); another process or thread gets a one-line ConfigError."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError("--out", str(folder), f"a folder that can be made ({exc.strerror})") from None
    if not folder.is_dir():
        raise ConfigError("--out", str(folder), "a folder, not a file")
    key = (folder.resolve(), threading.get_ident())
    if key in _held:
        _held[key][1] += 1
    else:
        try:
            _held[key] = [_acquire(folder), 1]
        except PermissionError as exc:
            raise ConfigError("--out", str(folder), f"a writable folder ({exc.strerror})") from None
        except OSError as exc:
            raise ConfigError("--out", str(folder), f"a folder a lock can be made in ({exc.strerror})") from None
    try:
        yield folder
    finally:
        entry = _held[key]
        entry[1] -= 1
        if entry[1] == 0:
            del _held[key]
            try:
                os.ftruncate(entry[0], 0)
            except OSError:
                pass
            os.close(entry[0])            # closing the descriptor releases the flock


def holding_folder(study):
    """``study(..., folder, ...)`` called holding its ``folder`` argument (``folder_lock``) until it returns."""
    signature = inspect.signature(study)

    @functools.wraps(study)
    def held(*args, **kwargs):
        with folder_lock(signature.bind(*args, **kwargs).arguments["folder"]):
            return study(*args, **kwargs)

    return held
