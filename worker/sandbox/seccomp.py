"""A seccomp filter that kills the child the moment it starts a process or a program.

The guard refuses os.fork, os.system and subprocess with a clear message, but an audit hook
cannot see everything: ``_posixsubprocess.fork_exec`` (the C function behind subprocess)
raises no audit event at all, so participant code can start programs past the guard, up to
the process limit, and the run would not even fail. So the child, before it loads the
participant's file, installs this filter on all its threads: a fork, vfork, clone without
CLONE_THREAD, execve or execveat kills the whole child with SIGSYS, which the supervisor
reports as forbidden. Threads are still allowed (clone with CLONE_THREAD); clone3, whose
flags a filter cannot read, fails with ENOSYS, so the C library falls back to clone.
Nothing can remove a seccomp filter, and every process would inherit it.
"""

from __future__ import annotations

import ctypes
import errno
import platform
import struct

# Classic BPF, as seccomp reads it (linux/filter.h, linux/seccomp.h, linux/audit.h).
LD_W_ABS, JEQ_K, JGE_K, JSET_K, RET_K = 0x20, 0x15, 0x35, 0x45, 0x06
RET_KILL_PROCESS, RET_ERRNO, RET_ALLOW = 0x80000000, 0x00050000, 0x7FFF0000
NR, ARCH, ARG0 = 0, 4, 16
"""Offsets in struct seccomp_data: the syscall number, the architecture, the first argument's low half."""
CLONE_THREAD = 0x00010000
X32_SYSCALL_BIT = 0x40000000
PR_SET_NO_NEW_PRIVS = 38
SECCOMP_SET_MODE_FILTER, SECCOMP_FILTER_FLAG_TSYNC = 1, 1

MACHINES = {
    # machine: (audit arch, seccomp syscall, clone, clone3, syscalls that start a process or program)
    "x86_64": (0xC000003E, 317, 56, 435, {"fork": 57, "vfork": 58, "execve": 59, "execveat": 322}),
    "aarch64": (0xC00000B7, 277, 220, 435, {"execve": 221, "execveat": 281}),
}


class SockFprog(ctypes.Structure):
    """struct sock_fprog: the filter program handed to the kernel."""

    _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_char_p)]


def op(code: int, k: int, jt: int = 0, jf: int = 0) -> bytes:
    """One BPF instruction (struct sock_filter)."""
    return struct.pack("=HBBI", code, jt, jf, k)


def program(machine: str) -> list[bytes]:
    """The filter for ``machine`` (see the module docstring)."""
    arch, _, clone, clone3, denied = MACHINES[machine]
    kill = op(RET_K, RET_KILL_PROCESS)
    code = [
        op(LD_W_ABS, ARCH),
        op(JEQ_K, arch, jt=1),
        kill,  # another ABI (int 0x80, say): kill
        op(LD_W_ABS, NR),
    ]
    if machine == "x86_64":
        code += [op(JGE_K, X32_SYSCALL_BIT, jf=1), kill]  # the x32 ABI's numbers: kill
    for number in denied.values():
        code += [op(JEQ_K, number, jf=1), kill]
    code += [
        op(JEQ_K, clone3, jf=1),
        op(RET_K, RET_ERRNO | errno.ENOSYS),
        op(JEQ_K, clone, jf=3),
        op(LD_W_ABS, ARG0),
        op(JSET_K, CLONE_THREAD, jt=1),
        kill,
        op(RET_K, RET_ALLOW),
    ]
    return code


def forbid_processes() -> None:
    """Install the filter on every thread of this process; OSError if it cannot be."""
    machine = platform.machine()
    if machine not in MACHINES:
        raise OSError(f"no seccomp filter for this machine ({machine})")
    code = b"".join(program(machine))
    fprog = SockFprog(len(code) // 8, code)
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS) failed")
    seccomp = MACHINES[machine][1]
    done = libc.syscall(seccomp, SECCOMP_SET_MODE_FILTER, SECCOMP_FILTER_FLAG_TSYNC, ctypes.byref(fprog))
    if done != 0:  # -1 with errno, or the id of a thread that could not take the filter
        raise OSError(ctypes.get_errno(), f"seccomp filter not installed ({done})")
