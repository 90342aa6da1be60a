"""A bounded, thread-safe LRU cache: at most maxsize entries and, optionally, a total weight.

    >>> graphs = Cache(8, maxweight=256 << 20, weigh=estimated_bytes)   # 8 entries, 256 MB between them
    >>> graphs.get_or_build(key, lambda: build(key))                       # built once, however many threads ask

``release_memory()`` hands what a large free left behind back to the operating system.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

__all__ = ["Cache", "release_memory"]

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class Cache(Generic[K, V]):
    """The least recently used entries go first, once there are more than maxsize or they weigh more than maxweight.

    weigh gives an entry's weight (bytes, triples, nodes…); the newest entry is kept even when it alone
    weighs more than maxweight, so that the one thing in use is never built twice in a row, unless
    keep_oversized is false: then such an entry is handed back but not kept.
    """

    def __init__(self, maxsize: int, *, maxweight: int | None = None, weigh: Callable[[V], int] | None = None,
                 keep_oversized: bool = True) -> None:
        if maxsize < 1:
            raise ValueError("A cache holds at least one entry.")
        if (maxweight is None) != (weigh is None):
            raise ValueError("maxweight and weigh go together.")
        self.maxsize = maxsize
        self.maxweight = maxweight
        self._weigh = weigh
        self.keep_oversized = keep_oversized
        self._entries: OrderedDict[K, tuple[V, int]] = OrderedDict()
        self._weight = 0
        self._lock = threading.Lock()
        self._building: dict[K, threading.Lock] = {}

    def get(self, key: K, default: V | None = None) -> V | None:
        """The entry of key, now the most recently used, or default."""
        with self._lock:
            hit = self._entries.get(key)
            if hit is None:
                return default
            self._entries.move_to_end(key)
            return hit[0]

    def put(self, key: K, value: V) -> None:
        """Keep value under key, dropping the least recently used entries past the bounds."""
        weight = self._weigh(value) if self._weigh is not None else 0
        with self._lock:
            old = self._entries.pop(key, None)
            if old is not None:
                self._weight -= old[1]
            if not self.keep_oversized and self.maxweight is not None and weight > self.maxweight:
                return
            self._entries[key] = (value, weight)
            self._weight += weight
            while len(self._entries) > 1 and (
                len(self._entries) > self.maxsize or (self.maxweight is not None and self._weight > self.maxweight)
            ):
                _, (_, dropped) = self._entries.popitem(last=False)
                self._weight -= dropped

    def get_or_build(self, key: K, build: Callable[[], V]) -> V:
        """The entry of key, built and kept if missing; threads asking for one key meanwhile wait for that build."""
        hit = self.get(key)
        if hit is not None:
            return hit
        with self._lock:
            building = self._building.setdefault(key, threading.Lock())
        try:
            with building:
                hit = self.get(key)
                if hit is not None:
                    return hit
                value = build()
                self.put(key, value)
                return value
        finally:
            with self._lock:
                if self._building.get(key) is building and not building.locked():
                    del self._building[key]

    def discard(self, where: Callable[[K], bool]) -> int:
        """Drop the entries whose key where() accepts; how much they weighed."""
        dropped = 0
        with self._lock:
            for key in [k for k in self._entries if where(k)]:
                weight = self._entries.pop(key)[1]
                self._weight -= weight
                dropped += weight
        return dropped

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()
            self._weight = 0

    def keys(self) -> list[K]:
        """The keys kept now, least recently used first: a snapshot, safe to use while others write."""
        with self._lock:
            return list(self._entries)

    @property
    def weight(self) -> int:
        """The total weight of the entries (0 without weigh)."""
        return self._weight

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: object) -> bool:
        return key in self._entries


def _malloc_trim() -> Callable[[int], int] | None:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return libc.malloc_trim
    except (OSError, AttributeError):  # not glibc: musl, macOS
        return None


_TRIM = _malloc_trim()


def release_memory() -> None:
    """Collect garbage, then return the C heap's free pages to the OS (glibc's malloc_trim), after a large free."""
    # Python gives back its own arenas once they are empty; what the C allocator holds stays mapped
    # until trimmed, which after freeing a big graph is most of it.
    gc.collect()
    if _TRIM is not None:
        _TRIM(0)
