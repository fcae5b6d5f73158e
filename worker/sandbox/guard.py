"""Refuse, with a clear message, what participant code has no business doing.

An audit hook (PEP 578) sees every audited operation of the child. Those started from the
participant's file (any of its frames on the stack) or from a thread (the engine starts
none) are checked: process, signal, network, ctypes, introspection and file-system
operations are refused, and so is opening any file outside the private temporary directory
except for reading the installed Python and the engine (imports). The refusal is a
``ForbiddenOperation`` at the participant's line, and it is remembered: catching it does
not hide it. A refusal in a thread of the participant's ends the run at once (``stop``):
nobody would see its exception, and a thread per call would flood the output with them.

This is the friendly first layer; the jail (namespaces, a read-only system, no network,
resource limits, the seccomp filter) holds even where it is bypassed.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Iterable
from types import FrameType
from typing import Any

REFUSED = {
    "os.system": "running a shell command",
    "os.exec": "starting a program",
    "os.posix_spawn": "starting a program",
    "os.spawn": "starting a program",
    "os.fork": "starting a process",
    "os.forkpty": "starting a process",
    "subprocess.Popen": "starting a program",
    "pty.spawn": "starting a program",
    "os.kill": "sending a signal to a process",
    "os.killpg": "sending a signal to a process",
    "signal.pthread_kill": "sending a signal",
    "socket.__new__": "opening a network connection",
    "socket.connect": "opening a network connection",
    "socket.bind": "opening a network connection",
    "socket.getaddrinfo": "looking up a network address",
    "socket.gethostbyname": "looking up a network address",
    "socket.sendto": "sending on the network",
    "sqlite3.connect": "opening a database",
    "ctypes.dlopen": "loading native code (ctypes)",
    "ctypes.dlsym": "loading native code (ctypes)",
    "ctypes.cdata": "reading raw memory (ctypes)",
    "ctypes.addressof": "reading raw memory (ctypes)",
    "ctypes.string_at": "reading raw memory (ctypes)",
    "ctypes.wstring_at": "reading raw memory (ctypes)",
    "ctypes.call_function": "calling native code (ctypes)",
    "ctypes.create_string_buffer": "using raw memory (ctypes)",
    "mmap.__new__": "mapping memory",
    "os.symlink": "making a link",
    "os.link": "making a link",
    "os.remove": "deleting a file",
    "os.rmdir": "deleting a folder",
    "os.rename": "renaming a file",
    "os.mkdir": "making a folder",
    "os.chmod": "changing file permissions",
    "os.chown": "changing file ownership",
    "os.truncate": "changing a file",
    "os.utime": "changing a file",
    "os.chdir": "changing folder",
    "os.listdir": "listing a folder",
    "os.scandir": "listing a folder",
    "glob.glob": "listing a folder",
    "shutil.rmtree": "deleting files",
    "shutil.copyfile": "copying files",
    "shutil.move": "moving files",
    "os.putenv": "changing the environment",
    "os.unsetenv": "changing the environment",
    "resource.setrlimit": "changing resource limits",
    "resource.prlimit": "changing resource limits",
    "sys.addaudithook": "installing an audit hook",
    "sys.setprofile": "tracing the platform",
    "sys.settrace": "tracing the platform",
    "sys._getframe": "inspecting the platform's frames",
    "sys._current_frames": "inspecting the platform's frames",
    "gc.get_objects": "inspecting the platform's objects",
    "gc.get_referrers": "inspecting the platform's objects",
    "gc.get_referents": "inspecting the platform's objects",
    "object.__getattr__": "inspecting the platform's frames",
    "object.__setattr__": "changing a built-in type",
    "object.__delattr__": "changing a built-in type",
    "urllib.Request": "opening a network connection",
    "http.client.connect": "opening a network connection",
    "webbrowser.open": "opening a web browser",
    "open": "opening a file",
}


LISTING = frozenset({"os.listdir", "os.scandir", "glob.glob"})
TEMP_ONLY = frozenset({"os.remove", "os.rmdir", "os.mkdir", "os.truncate", "os.utime", "os.rename"})
DIRECT_ONLY = frozenset({"sys._getframe", "object.__getattr__"})


class ForbiddenOperation(PermissionError):
    """An operation the sandbox does not allow participant code."""

    hook_error_kind = "forbidden"


Refusal = tuple[str, int | None, str | None]
"""What was refused, at which line of which function of the participant's."""


class Guard:
    """The audit hook's state: which file is the participant's, what it may read."""

    def __init__(
        self,
        participant_file: str,
        read_roots: Iterable[str],
        temp_dir: str,
        stop: Callable[[Refusal], None] | None = None,
    ) -> None:
        self.participant_file = participant_file
        self.read_roots = tuple(os.path.realpath(root) + os.sep for root in read_roots)
        self.temp_dir = os.path.realpath(temp_dir) + os.sep
        self.main_thread = threading.main_thread().ident
        self.stop = stop
        self.refusals: list[Refusal] = []
        """(what, line, function) of every refusal, in order."""
        # Per thread: a flag shared by all threads would let one thread's events pass
        # unchecked while another thread is inside the hook.
        self._busy = threading.local()

    def __call__(self, event: str, args: tuple[Any, ...]) -> None:
        # The hook's own frame lookups are audited events too: ignore those.
        if event not in REFUSED or getattr(self._busy, "on", False):
            return
        self._busy.on = True
        try:
            self._check(event, args, sys._getframe(1))
        finally:
            self._busy.on = False

    def _check(self, event: str, args: tuple[Any, ...], caller: FrameType) -> None:
        if event in DIRECT_ONLY:
            # The standard library looks at frames for its own ends (namedtuple's module
            # name, logging): refuse only the participant's own look.
            culprit = caller if caller.f_code.co_filename == self.participant_file else None
        else:
            culprit = self._participant_frame(caller)
        if culprit is None and threading.get_ident() == self.main_thread:
            return
        if self._may(event, args):
            return
        self._refuse(event, args, culprit)

    def _participant_frame(self, frame: FrameType | None) -> FrameType | None:
        while frame is not None:
            if frame.f_code.co_filename == self.participant_file:
                return frame
            frame = frame.f_back
        return None

    def _may(self, event: str, args: tuple[Any, ...]) -> bool:
        """Reading the installed Python (imports need it) and anything in the temp directory."""
        if event in TEMP_ONLY:
            return self._inside(args[0], self.temp_dir) if args else False
        if event in LISTING:
            path = args[0] if args and args[0] is not None else "."
            return self._inside(path, self.temp_dir, *self.read_roots)
        if event != "open":
            return False
        path, mode = args[0], args[1] if len(args) > 1 else "r"
        reading = isinstance(mode, str) and not any(flag in mode for flag in "wax+")
        roots = (self.temp_dir, *self.read_roots) if reading else (self.temp_dir,)
        return self._inside(path, *roots)

    @staticmethod
    def _inside(path: object, *roots: str) -> bool:
        """Whether ``path``, links resolved, is inside one of ``roots``."""
        if not isinstance(path, str | bytes | os.PathLike):
            return False  # an open file descriptor: the result channel, perhaps
        real = os.path.realpath(os.fsdecode(path)) + os.sep
        return real.startswith(roots)

    def _refuse(self, event: str, args: tuple[Any, ...], frame: FrameType | None) -> None:
        line = frame.f_lineno if frame else None
        function = frame.f_code.co_name if frame else None
        what = REFUSED[event]
        if event == "open" and args and isinstance(args[0], str | bytes):
            what = f"opening {os.fsdecode(args[0])!r}"
        self.refusals.append((what, line, function))
        if self.stop is not None and threading.get_ident() != self.main_thread:
            self.stop(self.refusals[-1])
        raise ForbiddenOperation(f"the sandbox does not allow {what}")


def install(
    participant_file: str,
    read_roots: Iterable[str],
    temp_dir: str,
    stop: Callable[[Refusal], None] | None = None,
) -> Guard:
    """Add the guard as an audit hook (for good: audit hooks cannot be removed)."""
    guard = Guard(participant_file, read_roots, temp_dir, stop)
    sys.addaudithook(guard)
    return guard
