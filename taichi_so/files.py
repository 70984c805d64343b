"""Files that survive a kill: atomic writes, the fault-injection hook, the one-writer lock.

Every file this package writes goes through `write_atomic` (a temporary name beside the target,
fsync, rename, fsync of the folder), so a reader finds either the old file or the new one, never
half of one. Each file operation (open, write, fsync, rename, remove) calls `file_op`, the
fault-injection hook of the crash tests:

    TAICHI_SO_KILL_AFTER_FILE_OPS=k    the process kills itself (SIGKILL) right after its k-th
                                       file operation: a kill at a chosen moment inside a write
    TAICHI_SO_FILE_OPS_LOG=PATH        append one line per file operation ("k op path") to PATH,
                                       to learn how many there are and what each one is

`Lock` makes one process the only writer of an output folder: DIR/.lock holds its pid, host and
start time; a second writer stops with a one-line error naming that process, and a lock whose
process is gone (killed, crashed) is taken over.
"""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import signal
import socket
import sys
import time

from .errors import TaichiSOError

KILL_AFTER_ENV = "TAICHI_SO_KILL_AFTER_FILE_OPS"
OPS_LOG_ENV = "TAICHI_SO_FILE_OPS_LOG"
_ops = 0


class LockError(TaichiSOError):
    """Another live process writes the output folder."""


def file_op(what: str, path: str = ""):
    """Count one file operation; the fault-injection hook (see the module docstring)."""
    global _ops
    _ops += 1
    log = os.environ.get(OPS_LOG_ENV)
    if log:
        with open(log, "a") as fh:
            fh.write(f"{_ops} {what} {path}\n")
    kill = os.environ.get(KILL_AFTER_ENV)
    if kill and _ops == int(kill):
        os.kill(os.getpid(), signal.SIGKILL)


def _fsync_dir(folder):
    try:
        fd = os.open(folder or ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(path, data: bytes | None = None, write=None) -> str:
    """Write `data` (or call write(fh)) to path atomically: path.tmp, fsync, rename, fsync of the
    folder; -> the sha256 of what was written (when given as bytes, else '')."""
    path = os.fspath(path)
    tmp = path + ".tmp"
    with open(tmp, "wb") as fh:
        file_op("open", tmp)
        if data is not None:
            fh.write(data)
        else:
            write(fh)
        file_op("write", tmp)
        fh.flush()
        os.fsync(fh.fileno())
        file_op("fsync", tmp)
    os.replace(tmp, path)
    file_op("rename", path)
    _fsync_dir(os.path.dirname(path))
    return hashlib.sha256(data).hexdigest() if data is not None else ""


def write_json(path, obj) -> str:
    return write_atomic(path, json.dumps(obj, indent=1, sort_keys=True, default=str).encode())


def remove(path):
    """Remove a file if it is there (one counted file operation)."""
    try:
        os.remove(path)
    except FileNotFoundError:
        return
    file_op("remove", path)


def sha256_of(path, block=1 << 22) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(block), b""):
            h.update(chunk)
    return h.hexdigest()


def stale_temporaries(folder):
    """Files left by a write that was killed before its rename (*.tmp, *.tmp.*)."""
    out = []
    for root, _, names in os.walk(folder):
        out += [os.path.join(root, n) for n in names if n.endswith(".tmp") or ".tmp." in n]
    return out


def command_line(argv=None) -> str:
    """The command as a user would type it again."""
    argv = list(sys.argv if argv is None else argv)
    if argv and os.path.basename(argv[0]) in ("taichi-so", "cli.py", "__main__.py"):
        argv = argv[1:]
    return "taichi-so " + " ".join(shlex.quote(a) for a in argv)


# -- one writer per folder -------------------------------------------------------------------

def _start_time(pid):
    """The process's start time in clock ticks since boot (Linux), to tell a reused pid apart."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return int(fh.read().rsplit(")", 1)[1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def _alive(pid, start):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    now = _start_time(pid)
    return start is None or now is None or now == start


class Lock:
    """DIR/.lock for as long as this process writes DIR (a context manager)."""

    NAME = ".lock"

    def __init__(self, folder, what="writing"):
        self.folder, self.what = os.fspath(folder), what
        self.path = os.path.join(self.folder, self.NAME)
        self.held = False
        self.previous = None        # the stale lock taken over: a writer that died (its pid, command)

    def _mine(self):
        return dict(pid=os.getpid(), start=_start_time(os.getpid()), host=socket.gethostname(),
                    command=command_line(), since=time.strftime("%Y-%m-%d %H:%M:%S"))

    def _read(self):
        try:
            with open(self.path) as fh:
                return json.load(fh)
        except (OSError, ValueError):
            return None

    def acquire(self):
        os.makedirs(self.folder, exist_ok=True)
        mine = json.dumps(self._mine()).encode()
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                other = self._read()
                if other and other.get("pid") == os.getpid():
                    return self                         # this process holds it already (nested)
                if other and other.get("host") == socket.gethostname() and _alive(int(other["pid"]),
                                                                                  other.get("start")):
                    raise LockError(f"out: {self.folder} is being written by process {other['pid']} "
                                    f"({other.get('command', '?')}, since {other.get('since', '?')}); wait for "
                                    f"it to end or pass another --out") from None
                if other and other.get("host") != socket.gethostname():
                    raise LockError(f"out: {self.folder} is locked by process {other.get('pid')} on host "
                                    f"{other.get('host')} ({other.get('command', '?')}); if that process is gone, "
                                    f"remove {self.path}") from None
                self.previous = other
                write_atomic(self.path + f".{os.getpid()}", mine)      # stale: take it over
                os.replace(self.path + f".{os.getpid()}", self.path)
                if (self._read() or {}).get("pid") == os.getpid():
                    break
                continue
            with os.fdopen(fd, "wb") as fh:
                fh.write(mine)
            break
        else:
            raise LockError(f"out: {self.folder}: could not take {self.path} (another process keeps taking it)")
        self.held = True
        return self

    def release(self):
        if self.held and (self._read() or {}).get("pid") == os.getpid():
            os.remove(self.path)
        self.held = False

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
