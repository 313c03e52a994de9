"""Key expressions of ``shared/design/interfaces.md``: ``PREFIX/ASSET/speed`` and
``PREFIX/ASSET/accel/SENSOR``, and which prefixes may start them.

Plain string rules, no pydantic or zenoh: ``--prefix`` is checked by the console scripts'
argument layer (``monitor.zenoh_session.key_prefix``) before any wire model is loaded.
``monitor.payloads`` imports ``DEFAULT_PREFIX`` and ``parse_key`` from here (its sample parsing
and ``monitor.comparator`` use them through it); ``monitor.config`` and ``monitor.zenoh_session``
import ``prefix_problem`` from here.
"""

from __future__ import annotations

DEFAULT_PREFIX = "blower"

#: Characters a key prefix must not hold: zenoh's wildcards and reserved characters (a prefix
#: ``a/*/b`` would subscribe to other plants' keys and publish on keys nobody can match exactly).
_PREFIX_RESERVED = set("*$?#")


def prefix_problem(prefix: str) -> str | None:
    """Why ``prefix`` cannot start a key expression (``PREFIX/ASSET/...``), or None if it can."""
    if not prefix or not prefix.strip():
        return "it is empty"
    if prefix != prefix.strip():
        return "it has spaces at its ends"
    if prefix.startswith("/") or prefix.endswith("/") or "//" in prefix:
        return "a key expression has no empty chunk (no leading, trailing or double '/')"
    bad = sorted(_PREFIX_RESERVED & set(prefix))
    if bad:
        return f"{''.join(bad)!r} are zenoh wildcards or reserved characters, not part of a key"
    return None


def parse_key(key: str, prefix: str = DEFAULT_PREFIX) -> tuple[str, str | None] | None:
    """``(asset, sensor)`` of a sample key (``sensor`` None for speed), or None if it is not one.

    ``PREFIX/ASSET/speed`` and ``PREFIX/ASSET/accel/SENSOR``; PREFIX may itself contain ``/``.
    """
    head = prefix + "/"
    if not key.startswith(head):
        return None
    parts = key[len(head):].split("/")
    if len(parts) == 2 and parts[1] == "speed" and parts[0]:
        return parts[0], None
    if len(parts) == 3 and parts[1] == "accel" and parts[0] and parts[2]:
        return parts[0], parts[2]
    return None
