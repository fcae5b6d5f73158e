"""The jail a sandbox child runs in: bubblewrap's command line, or the weaker development mode.

Inside bubblewrap the child has new user, PID, network, IPC, UTS and cgroup namespaces (no
network but its own loopback, no other process in sight), no capabilities, an empty
environment, a read-only view of just the system libraries, the Python installation, the
engine's code and its compile cache, and a private size-capped /tmp as its only writable
place. The platform's database, configuration, secrets and other runs are not in it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from app.core.hostid import pid_namespace

PROJECT = Path(__file__).resolve().parents[2]
CODE = ("app/__init__.py", "app/rl", "worker/__init__.py", "worker/sandbox")
"""The project's files the child needs, bound at the same paths (numba's cache keys on them)."""
SYSTEM = ("/usr", "/bin", "/lib", "/lib64", "/sbin")
SETPRIV = "/usr/bin/setpriv"
WORK = "/tmp/sasslab-participant"
"""The jailed child's working folder, in its private /tmp."""
SANDBOX_UID_BASE, SANDBOX_UIDS = 100_000, 60_000
"""As root, children run as a uid in BASE .. BASE + UIDS that their worker process picks."""
THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
BOOT = "import sys; sys.path[:0] = sys.argv[1:]; from worker.sandbox.child import main; main({spare})"
UNSANDBOXED_SETTING = "SASSLAB_DEV_ALLOW_UNSANDBOXED"
DEGRADED = f"none: no bubblewrap, allowed by {UNSANDBOXED_SETTING} (development only)"


class SandboxUnavailable(RuntimeError):
    """bubblewrap is missing or cannot make namespaces here, and weaker runs are not allowed."""


@dataclass(frozen=True)
class Jail:
    """How children are started: ``bwrap`` (the path) or None for the development mode."""

    bwrap: str | None

    @property
    def description(self) -> str:
        """What each run records about how it ran."""
        return f"bubblewrap {bubblewrap_version(self.bwrap)}" if self.bwrap else DEGRADED

    def command(self, tmp_mb: int, temp_dir: str, spare: bool = False) -> list[str]:
        """The child's command line (``spare``: warm up before reading the job).

        In development mode ``temp_dir`` is the child's working folder; in the jail its /tmp
        is a fresh tmpfs of ``tmp_mb``.
        """
        boot = BOOT.format(spare=spare)
        child = [sys.executable, "-I", "-S", "-B", "-c", boot, str(PROJECT), *site_packages()]
        if self.bwrap is None:
            return child
        return [self.bwrap, *namespace_args(), *mount_args(tmp_mb), *env_args(), "--", *user_args(), *child]

    def environment(self) -> dict[str, str]:
        """The environment the command starts with: nothing of the worker's."""
        return {} if self.bwrap else {name: "1" for name in THREADS} | cache_env()


def site_packages() -> list[str]:
    """The installed packages' folders (numpy, numba) for the child's sys.path."""
    paths = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    return sorted(p for p in paths if os.path.isdir(p))


def cache_env() -> dict[str, str]:
    """Where the engine's compile cache is, for the child to read."""
    return {"SASSLAB_NUMBA_CACHE": str(numba_cache_base()), "SASSLAB_NUMBA_CACHE_READONLY": "1"}


@cache
def numba_cache_base() -> Path:
    """The compile cache's base folder (the engine adds a folder per engine version)."""
    from app.rl.agents.jit import cache_dir

    return cache_dir().parent


def privileged() -> bool:
    """Whether the worker runs as root (bubblewrap then makes no user namespace)."""
    return os.geteuid() == 0


def namespace_args() -> list[str]:
    """New namespaces, no capabilities (as root: only those setpriv needs to drop to a user)."""
    common = ["--die-with-parent", "--new-session", "--hostname", "sandbox", "--cap-drop", "ALL"]
    if not privileged():
        return [*common, "--unshare-all", "--uid", "65534", "--gid", "65534"]
    return [
        *common,
        "--unshare-ipc",
        "--unshare-pid",
        "--unshare-net",
        "--unshare-uts",
        "--unshare-cgroup-try",
        "--cap-add",
        "CAP_SETUID",
        "--cap-add",
        "CAP_SETGID",
        "--cap-add",
        "CAP_SETPCAP",
    ]


def user_args() -> list[str]:
    """As root, the child drops to a user of its own before Python starts.

    The kernel never applies the process-count limit to root, and a user namespace made by
    root maps the child to root: a fork bomb would reach the host's process table. A
    non-root uid per worker process (it needs no account) gets the limit, and a bomb in one
    worker's jail cannot use up another's processes.
    """
    if not privileged():
        return []
    uid = str(sandbox_uid())
    return [
        SETPRIV,
        "--reuid",
        uid,
        "--regid",
        uid,
        "--clear-groups",
        "--inh-caps=-all",
        "--bounding-set=-all",
        "--no-new-privs",
        "--",
    ]


def sandbox_uid() -> int:
    """This worker process's children's uid: its pid and PID namespace together pick it, so
    worker containers on one host (each counting pids from 1) rarely share one."""
    return SANDBOX_UID_BASE + (pid_namespace() * 7919 + os.getpid()) % SANDBOX_UIDS


def mount_args(tmp_mb: int) -> list[str]:
    """Read-only system, Python, engine and cache; a private /tmp of ``tmp_mb``."""
    args: list[str] = []
    for path in SYSTEM:
        if os.path.islink(path):
            args += ["--symlink", os.readlink(path), path]
        elif os.path.isdir(path):
            args += ["--ro-bind", path, path]
    args += ["--ro-bind-try", "/etc/ld.so.cache", "/etc/ld.so.cache"]
    # The private /tmp first: a checkout or an environment under the host's /tmp is then
    # bound on top of it, not hidden by it.
    args += ["--perms", "1777", "--size", str(tmp_mb << 20), "--tmpfs", "/tmp"]
    cache = numba_cache_base()
    binds = python_roots() + [str(PROJECT / part) for part in CODE] + ([str(cache)] if cache.is_dir() else [])
    for folder in ancestors(binds):
        # Made traversable for the child's user (the host's /root, say, is not).
        args += ["--perms", "0755", "--dir", folder]
    for path in binds:
        args += ["--ro-bind", path, path]
    # The child's writable folder is one of its own inside /tmp: the guard lets participant
    # code write there, and a checkout under /tmp must not count as part of it.
    return [
        *args,
        "--perms",
        "1777",
        "--dir",
        WORK,
        "--proc",
        "/proc",
        "--dev",
        "/dev",
        "--chdir",
        WORK,
        "--remount-ro",
        "/",
    ]


def ancestors(paths: list[str]) -> list[str]:
    """The folders above ``paths`` that the jail must make, outermost first (not the system's)."""
    found = {str(parent) for path in paths for parent in Path(path).parents}
    return sorted(folder for folder in found - {"/", "/tmp"} if not folder.startswith(SYSTEM))


def python_roots() -> list[str]:
    """The Python installation and the virtual environment, unless they are under /usr."""
    roots = {os.path.realpath(sys.base_prefix), os.path.realpath(sys.prefix), sys.prefix}
    return sorted(r for r in roots if not r.startswith("/usr/"))


def env_args() -> list[str]:
    args = ["--clearenv", "--setenv", "HOME", WORK, "--setenv", "PATH", "/usr/bin:/bin"]
    for name, value in ({name: "1" for name in THREADS} | cache_env()).items():
        args += ["--setenv", name, value]
    return args


@cache
def bubblewrap_version(bwrap: str) -> str:
    """bubblewrap's version number."""
    out = subprocess.run([bwrap, "--version"], capture_output=True, text=True, check=False)
    return out.stdout.split()[-1] if out.stdout.strip() else "unknown"


def bubblewrap_works(bwrap: str) -> str | None:
    """None if bubblewrap can make its namespaces here, else why not."""
    if privileged() and not os.path.exists(SETPRIV):
        return f"{SETPRIV} (util-linux) is missing: as root the sandbox needs it to drop to a user"
    # The probe reads its own capability sets: a jail that starts but leaves the child some
    # (setpriv without CAP_SETPCAP keeps the bounding set, quietly) is no jail.
    status = ["/bin/grep", "^Cap", "/proc/self/status"]
    probe = [bwrap, *namespace_args(), "--ro-bind", "/", "/", "--proc", "/proc", "--", *user_args(), *status]
    try:
        done = subprocess.run(probe, capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.TimeoutExpired) as error:
        return str(error)
    if done.returncode != 0:
        return done.stderr.strip() or f"exit {done.returncode}"
    left = capabilities_left(done.stdout, bounding=privileged())
    if left:
        return (
            f"the jailed child keeps capabilities ({', '.join(left)}); as root in a container the "
            "worker needs CAP_SETPCAP, which setpriv uses to empty the child's bounding set"
        )
    return None


def capabilities_left(status: str, bounding: bool) -> list[str]:
    """The non-empty capability sets in a /proc/PID/status text (the bounding set only when
    ``bounding``: in a user namespace of its own the child's is that namespace's, harmless)."""
    checked = {"CapInh", "CapPrm", "CapEff", "CapAmb"} | ({"CapBnd"} if bounding else set())
    left = []
    for line in status.splitlines():
        name, _, value = line.partition(":")
        if name in checked and int(value.strip() or "0", 16):
            left.append(f"{name} {value.strip()}")
    return left


def find_jail(allow_unsandboxed: bool | None = None) -> Jail:
    """bubblewrap if it works; else the development mode if allowed; else SandboxUnavailable."""
    if allow_unsandboxed is None:
        allow_unsandboxed = os.environ.get(UNSANDBOXED_SETTING, "").lower() in ("1", "true", "yes")
    bwrap = shutil.which("bwrap")
    problem = bubblewrap_works(bwrap) if bwrap else "bubblewrap (bwrap) is not installed"
    if problem is None:
        return Jail(bwrap)
    if allow_unsandboxed:
        return Jail(None)
    remedy = "Install it (apt-get install bubblewrap)" if bwrap is None else "Give the worker what it lacks"
    raise SandboxUnavailable(
        f"cannot sandbox participant code: {problem}. {remedy}, "
        f"or for development only set {UNSANDBOXED_SETTING}=1 to run participant code unjailed."
    )
