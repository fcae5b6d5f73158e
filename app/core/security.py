"""Secrets, participant tokens and codes, researcher passwords and CSRF checks."""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import os
import secrets
import tempfile
from pathlib import Path

from fastapi import HTTPException, Request

from app.core.config import Settings
from app.core.hashing import text_sha256

CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"
"""No 0/O or 1/I: codes are read aloud and typed on lab machines; 32 letters, so a byte modulo
their number picks each one evenly."""
CODE_LENGTH = 8
CSRF_FIELD = "csrf_token"
CSRF_HEADER = "X-CSRF-Token"
SAFE_METHODS = ("GET", "HEAD", "OPTIONS")
SCRYPT = {"n": 2**14, "r": 8, "p": 1}


def secret_key(settings: Settings) -> str:
    """SASSLAB_SECRET_KEY, or a key generated once and kept (owner-only) in the data folder."""
    if settings.secret_key:
        return settings.secret_key
    path = settings.data_dir / "secret_key"
    if not path.exists():
        create_private(path, secrets.token_urlsafe(48))
    return path.read_text().strip()


def create_private(path: Path, text: str) -> None:
    """Create an owner-only file holding ``text`` unless it exists (of racing processes, one wins)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")  # mode 0600
    try:
        with os.fdopen(handle, "w") as file:
            file.write(text)
        # Unlike a rename, a link refuses to replace a file another process has just created; and
        # the file appears whole, so whoever reads it after this line reads the winner's key.
        with contextlib.suppress(FileExistsError):
            os.link(temporary, path)
    finally:
        os.unlink(temporary)


def write_private(path: Path, text: str) -> None:
    """Write a file only its owner can read, without a moment where others could."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".new")
    temporary.touch(mode=0o600)
    temporary.write_text(text)
    temporary.replace(path)


def new_token() -> str:
    """The secret in a participant's personal link."""
    return secrets.token_urlsafe(24)


def token_sha256(token: str) -> str:
    """What is stored of a token: the link works, a copy of the database does not open it."""
    return text_sha256(token)


CODE_SCRYPT = {"n": 2**12, "r": 8, "p": 1}
CODE_SALT = b"sasslab participant code"
"""A code has 40 bits: a fast hash of it is undone by trying them all, scrypt makes that take
years. The salt is fixed so the same code always finds its row (about 10 ms a lookup)."""


def code_of_token(token: str) -> str:
    """The participant code that goes with a personal link's secret, such as ``K7MQ-2XPA``.

    Derived, so that signing in by link can show the code without it being stored; a copy of
    the database holds only the token's SHA-256, which says nothing of this other digest.
    """
    digest = hashlib.sha256(b"participant code\0" + token.encode()).digest()
    raw = "".join(CODE_ALPHABET[byte % len(CODE_ALPHABET)] for byte in digest[:CODE_LENGTH])
    return f"{raw[:4]}-{raw[4:]}"


def code_digest(code: str) -> str:
    """What is stored of a participant code (normalised): its scrypt digest, in hex."""
    return hashlib.scrypt(normalise_code(code).encode(), salt=CODE_SALT, dklen=32, **CODE_SCRYPT).hex()


def normalise_code(typed: str) -> str:
    """A typed code in its stored form: case, spaces and dashes do not matter."""
    raw = "".join(ch for ch in typed.upper() if ch.isalnum())
    return f"{raw[:4]}-{raw[4:]}" if len(raw) == CODE_LENGTH else raw


def hash_password(password: str) -> str:
    """A salted scrypt hash, with its parameters, for storing."""
    salt = secrets.token_bytes(16)
    digest = hashlib.scrypt(password.encode(), salt=salt, dklen=32, **SCRYPT)
    return f"scrypt${SCRYPT['n']}${SCRYPT['r']}${SCRYPT['p']}${salt.hex()}${digest.hex()}"


DUMMY_PASSWORD_HASH = (
    "scrypt$16384$8$1$00000000000000000000000000000000$"
    "0000000000000000000000000000000000000000000000000000000000000000"
)
"""Checked against when no account has the name, so that both answers take the same time."""


def verify_password(password: str, stored: str) -> bool:
    """True if ``password`` matches the stored hash."""
    try:
        _, n, r, p, salt, digest = stored.split("$")
        computed = hashlib.scrypt(
            password.encode(), salt=bytes.fromhex(salt), dklen=32, n=int(n), r=int(r), p=int(p)
        )
    except ValueError:
        return False
    return hmac.compare_digest(computed.hex(), digest)


def csrf_token(request: Request) -> str:
    """The browser session's CSRF token, made on first use."""
    token = request.session.get("csrf")
    if not isinstance(token, str):
        token = secrets.token_urlsafe(24)
        request.session["csrf"] = token
    return token


async def verify_csrf(request: Request) -> None:
    """Refuse a state-changing request that does not carry the session's CSRF token."""
    if request.method in SAFE_METHODS:
        return
    expected = request.session.get("csrf")
    sent = request.headers.get(CSRF_HEADER)
    if sent is None and is_form(request):
        value = (await request.form()).get(CSRF_FIELD)
        sent = value if isinstance(value, str) else None
    # Compared as bytes: compare_digest refuses str with non-ASCII characters (a forged token).
    if (
        not isinstance(expected, str)
        or sent is None
        or not hmac.compare_digest(expected.encode(), sent.encode())
    ):
        raise HTTPException(
            403, "This form has expired or did not come from this site; reload the page and try again."
        )


def is_form(request: Request) -> bool:
    """True for a posted HTML form."""
    kind = request.headers.get("content-type", "")
    return kind.startswith(("application/x-www-form-urlencoded", "multipart/form-data"))
