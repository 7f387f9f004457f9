"""MAVLink 2 signing on pymavlink's implementation, configured from a user's key.

A key is 32 bytes. Users give either 64 hex digits (the key itself) or a
passphrase, hashed with SHA-256 as MAVProxy and Mission Planner do, so the
same passphrase gives the same key in every tool.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError

_EPOCH_2015 = 1420070400


def key_from_text(text: str) -> bytes:
    """64 hex digits are the key; anything else is a passphrase hashed with SHA-256."""
    text = text.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode()).digest()


def read_key_file(path: str | Path) -> bytes:
    """The key in a file (64 hex digits or a passphrase, surrounding whitespace ignored).

    A key in a file stays out of the process list and the shell history, where
    a key given as a command-line argument would show. Raises InputError naming
    the file when it cannot be read or is empty.
    """
    p = Path(path).expanduser()
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the signing key: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(
            f"{path}: the signing key file is not text (64 hex digits or a passphrase)"
        ) from None
    if not text.strip():
        raise InputError(f"{path}: the signing key file is empty")
    return key_from_text(text)


@dataclass(frozen=True)
class SigningConfig:
    """Sign everything sent; refuse unsigned or badly signed input except `allow_unsigned` message ids."""

    key: bytes
    link_id: int = 0
    allow_unsigned: frozenset[int] = field(default_factory=frozenset)
    accept_all_unsigned: bool = False

    def __post_init__(self) -> None:
        if len(self.key) != 32:
            raise InputError(f"signing key: a MAVLink signing key is 32 bytes, got {len(self.key)}")

    def apply(self, mav: mavlink.MAVLink) -> None:
        """Set up pymavlink's signing state on `mav`."""
        mav.signing.secret_key = self.key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = self.link_id
        mav.signing.timestamp = int((max(time.time(), _EPOCH_2015) - _EPOCH_2015) * 100_000)
        allowed, accept_all = self.allow_unsigned, self.accept_all_unsigned
        mav.signing.allow_unsigned_callback = lambda _mav, msg_id: accept_all or msg_id in allowed
