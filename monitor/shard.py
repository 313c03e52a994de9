"""Which assets one monitor process serves: ``blower-monitor run --assets PATTERN`` (issue 12, sharding).

A pattern is a shell glob on the asset name (``fnmatch.fnmatchcase``: ``*``, ``?``, ``[seq]``,
case-sensitive like Zenoh keys); several patterns are a union. No pattern: every asset the monitor
has a map for. Samples of an asset outside the patterns belong to another shard: the ingest pump
drops them before the queue (counted as ``other_shard``), so they are neither evaluated, nor logged,
nor rejected as ``unknown-asset``.
"""

from __future__ import annotations

import argparse
from fnmatch import fnmatchcase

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

    def describe(self) -> str:
        return "every asset with a map" if self.everything else "assets matching " + ", ".join(self.patterns)


def asset_of_key(key: str, prefix: str) -> str | None:
    """The ASSET segment of ``PREFIX/ASSET/...`` (PREFIX may hold ``/``), or None."""
    head = prefix + "/"
    if not key.startswith(head):
        return None
    asset, sep, _ = key[len(head):].partition("/")
    return asset if sep and asset else None
