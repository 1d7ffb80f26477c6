"""MAVLink 2 message signing for ``coopgvf fly`` and ``coopgvf sitl`` (``--signing-key FILE``).

A signed MAVLink 2 packet carries a link id, a 48-bit timestamp (10 microseconds since
2015-01-01) and the first 6 bytes of ``SHA-256(key + header + payload + crc + link id +
timestamp)``: only who holds the 32-byte key can make one, and the timestamps of a stream
(link id, system, component) only grow, so a recorded packet cannot be replayed.

The key file: its first line is the key as 64 hexadecimal digits (the 32 bytes), or any other
text, a passphrase whose SHA-256 is the key, as MAVProxy's ``signing setup PASSPHRASE`` and
Mission Planner derive it (so the same passphrase gives an ArduPilot vehicle the same key;
docs/mavlink.md, "Signing"). Leading and trailing white space is not part of it.

With a key, a link signs everything it sends and refuses every packet that is unsigned or
whose signature or timestamp is wrong (pymavlink's parser then gives ``BAD_DATA``). pymavlink's
own check stores a stream's timestamp *before* it has checked the signature, so one forged
packet with a timestamp far ahead would lock the true sender out; :func:`sign` replaces it with
a check that updates a stream only after its signature is verified, and keeps at most
:data:`MAX_STREAMS` streams.
"""

from __future__ import annotations

import hashlib
import hmac
import re
from collections.abc import Callable
from pathlib import Path

from coopgvf.errors import CoopGVFError

__all__ = ["MAX_STREAMS", "SigningError", "read_key", "sign"]

#: Streams (link id, system id, component id) whose newest timestamp a link keeps.
MAX_STREAMS = 1024
#: A new stream's first timestamp may be at most this far behind our own (10 us units: 60 s),
#: as in pymavlink and ArduPilot.
_NEW_STREAM_BEHIND = 6_000_000
_HEX_KEY = re.compile(r"^[0-9a-fA-F]{64}$")


class SigningError(CoopGVFError):
    """The signing key file cannot be read or holds no key."""


def read_key(path: str | Path) -> bytes:
    """The 32-byte key of a key file (64 hexadecimal digits, or a passphrase: its SHA-256).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "key"; _ = p.write_text("coopgvf\\n")
    ...     read_key(p) == hashlib.sha256(b"coopgvf").digest()
    True
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as err:
        raise SigningError(f"--signing-key {str(path)!r}: cannot read it "
                           f"({err.strerror or err})") from None
    try:
        text = raw.decode("utf-8").splitlines()[0].strip() if raw.strip() else ""
    except UnicodeDecodeError:
        raise SigningError(f"--signing-key {str(path)!r}: not UTF-8 text; the file holds the "
                           "key as 64 hexadecimal digits or a passphrase") from None
    if not text:
        raise SigningError(f"--signing-key {str(path)!r}: the file is empty; it holds the key "
                           "as 64 hexadecimal digits or a passphrase")
    if _HEX_KEY.match(text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


def sign(conn, key: bytes, on_refused: Callable[[str, int, int], None],
         link_id: int = 0) -> None:
    """Sign all ``conn`` sends with ``key``; refuse what arrives unsigned or wrongly signed.

    ``on_refused(reason, system id, component id)`` is called for each refused packet, with
    ``reason`` ``"unsigned"``, ``"bad signature"`` or ``"old timestamp"``.
    """
    mav = conn.mav
    failed = [False]  # the packet being parsed failed check(): already counted

    def unsigned(_mav, _msg_id) -> bool:
        # pymavlink calls this for an unsigned packet, and after a failed check
        if failed[0]:
            failed[0] = False
        else:
            on_refused("unsigned", -1, -1)
        return False

    conn.setup_signing(key, sign_outgoing=True, link_id=link_id,
                       allow_unsigned_callback=unsigned)
    streams = mav.signing.stream_timestamps

    def check(msgbuf, src_system: int, src_component: int) -> bool:
        link = msgbuf[-13]
        stamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        digest = hashlib.sha256(key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(msgbuf[-6:])):
            on_refused("bad signature", src_system, src_component)
            failed[0] = True
            return False
        stream = (link, src_system, src_component)
        newest = streams.get(stream)
        if (newest is not None and stamp <= newest) or (
                newest is None and stamp + _NEW_STREAM_BEHIND < mav.signing.timestamp):
            on_refused("old timestamp", src_system, src_component)
            failed[0] = True
            return False
        if newest is None and len(streams) >= MAX_STREAMS:
            streams.pop(next(iter(streams)))
        streams[stream] = stamp
        return True

    mav.check_signature = check

