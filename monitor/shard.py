"""Which assets one monitor process serves: ``blower-monitor run --assets PATTERN`` (issue 12, sharding).

A pattern is a shell glob on the asset name (``fnmatch.fnmatchcase``: ``*``, ``?``, ``[seq]``,
case-sensitive like Zenoh keys); several patterns are a union. No pattern: every asset the monitor
has a map for.

Subscriptions (:meth:`AssetSelection.subscription_keys`, :meth:`AssetSelection.covers`): a monitor
receives only its own assets' samples, so that Zenoh (the router, or the publishing peer) sends
each shard's samples to its monitors alone and two monitors carry twice one's rate. A glob whose
only wildcard is ``*`` is one key expression (``PREFIX/hall-1-$*/**``: ``$*`` is Zenoh's wildcard
inside a chunk, the same set of names); a glob with ``?`` or ``[seq]`` has no Zenoh equivalent, so
each asset it selects gets its own ``PREFIX/ASSET/**`` once the monitor has its map. Subscriptions
never overlap (a sample matched by two would arrive twice): a pattern key that intersects an
earlier one is left to per-asset keys, and an asset a pattern key covers gets none of its own.
Without patterns one ``PREFIX/*/**``: every asset's samples, rejected as ``unknown-asset`` until
it has a map. The ingest pump still checks each sample against the patterns (``other_shard``
counts the ones outside): zero with these subscriptions, it says so if a configuration makes them
wider.
"""

from __future__ import annotations

import argparse
from fnmatch import fnmatchcase

import zenoh

PATTERN_EXAMPLE = "e.g. 'blower-*' or 'hall-2-fan-?'"


def pattern_problem(pattern: str) -> str | None:
    """Why ``pattern`` cannot be an ``--assets`` glob, or None. An asset name is one key chunk, so
    a pattern holds no ``/``; Zenoh's own wildcards ``**`` and ``$*`` are not globs here."""
    if not isinstance(pattern, str) or not pattern.strip():
        return "an empty pattern matches no asset"
    if "/" in pattern:
        return "an asset name is one key segment: no '/'"
    if "$" in pattern or "**" in pattern:
        return "a shell glob (*, ?, [seq]), not a Zenoh key expression"
    return None


def asset_pattern(text: str) -> str:
    """An argparse ``type`` for ``--assets`` (the error names the flag: exit 2)."""
    problem = pattern_problem(text)
    if problem is not None:
        raise argparse.ArgumentTypeError(f"{text!r} is not an asset pattern: {problem}; {PATTERN_EXAMPLE}")
    return text


class AssetSelection:
    """``selects(asset)``: is the asset this monitor's (cached per name: the ingest pump asks it
    once per sample)."""

    def __init__(self, patterns=()):
        self.patterns = tuple(patterns)
        self._cache: dict[str, bool] = {}
        # the patterns subscribed as key expressions: Zenoh can say them, and no two intersect
        self.key_patterns: dict[str, str] = {}
        for p in self.patterns:
            chunk = key_chunk(p)
            if chunk is not None and not any(_intersect(chunk, c) for c in self.key_patterns.values()):
                self.key_patterns[p] = chunk

    @property
    def everything(self) -> bool:
        return not self.patterns

    def selects(self, asset: str) -> bool:
        hit = self._cache.get(asset)
        if hit is None:
            hit = self._cache[asset] = self.everything or any(fnmatchcase(asset, p) for p in self.patterns)
        return hit

    def select(self, assets):
        """The names among ``assets`` this monitor serves, in their order."""
        return [a for a in assets if self.selects(a)]

    def subscription_keys(self, prefix: str) -> list[str]:
        """The key expressions to subscribe at start: ``PREFIX/*/**`` for every asset, else one per
        pattern Zenoh can say (:attr:`key_patterns`)."""
        if self.everything:
            return [f"{prefix}/*/**"]
        return [f"{prefix}/{chunk}/**" for chunk in self.key_patterns.values()]

    def covers(self, asset: str) -> bool:
        """Whether :meth:`subscription_keys` receive ``asset``'s samples; if not (a glob with ``?`` or
        ``[seq]``), it needs its own ``PREFIX/ASSET/**`` (:func:`asset_key`)."""
        return self.everything or any(fnmatchcase(asset, p) for p in self.key_patterns)

    def describe(self) -> str:
        return "every asset with a map" if self.everything else "assets matching " + ", ".join(self.patterns)


def asset_of_key(key: str, prefix: str) -> str | None:
    """The ASSET segment of ``PREFIX/ASSET/...`` (PREFIX may hold ``/``), or None."""
    head = prefix + "/"
    if not key.startswith(head):
        return None
    asset, sep, _ = key[len(head):].partition("/")
    return asset if sep and asset else None


def key_chunk(pattern: str) -> str | None:
    """The Zenoh key chunk that matches the asset names ``pattern`` matches (``*`` -> ``$*`` inside a
    chunk, ``*`` alone), or None: ``?`` and ``[seq]`` have no Zenoh equivalent, and a character Zenoh
    forbids in a key (``#``) makes no key expression. An asset name is one chunk (no ``/``)."""
    if "?" in pattern or "[" in pattern:
        return None
    chunk = "*" if pattern == "*" else pattern.replace("*", "$*")
    try:
        zenoh.KeyExpr(f"x/{chunk}")
    except zenoh.ZError:
        return None
    return chunk


def _intersect(a: str, b: str) -> bool:
    return zenoh.KeyExpr(f"x/{a}").intersects(zenoh.KeyExpr(f"x/{b}"))


def asset_key(prefix: str, asset: str) -> str:
    """The key expression of one asset's samples (and its other keys: the pump keeps the samples)."""
    return f"{prefix}/{asset}/**"
