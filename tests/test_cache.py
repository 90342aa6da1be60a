"""The LRU cache bounded by bytes, and memory handed back after large frees."""

from __future__ import annotations

from pathlib import Path

from mixing_kb.core.cache import Cache, release_memory


def test_a_byte_budget_is_never_exceeded_when_oversized_entries_are_not_kept():
    cache: Cache[str, bytes] = Cache(100, maxweight=1000, weigh=len, keep_oversized=False)
    for i in range(50):
        cache.put(f"k{i}", bytes(37 * (i % 9)))
        assert cache.weight <= 1000
        assert cache.weight == sum(len(cache.get(k) or b"") for k in [f"k{j}" for j in range(50)] if k in cache)
    assert cache.get_or_build("big", lambda: bytes(5000)) == bytes(5000)  # handed back
    assert "big" not in cache and cache.weight <= 1000


def test_an_oversized_replacement_drops_the_old_entry_too():
    cache: Cache[str, bytes] = Cache(4, maxweight=100, weigh=len, keep_oversized=False)
    cache.put("a", bytes(60))
    cache.put("a", bytes(600))
    assert "a" not in cache and cache.weight == 0


def test_discard_tells_how_much_it_dropped():
    cache: Cache[str, bytes] = Cache(8, maxweight=1 << 20, weigh=len)
    cache.put("x@1", bytes(300))
    cache.put("x@2", bytes(200))
    cache.put("y@1", bytes(50))
    assert cache.discard(lambda key: key.startswith("x@")) == 500
    assert cache.weight == 50 and len(cache) == 1


def _rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def test_release_memory_gives_a_large_free_back_to_the_os():
    # many 2 kB strings come from the C heap (above pymalloc's 512 bytes), as a graph's titles do; one
    # kept after them pins the top of the heap, so that free() alone cannot shrink it
    held = [f"{i:06d}" * 340 for i in range(100_000)]
    kept = f"{7:06d}" * 340
    grown = _rss_mb()
    del held
    freed = _rss_mb()
    release_memory()
    assert freed > grown - 50, "free() alone gave the memory back: this test would show nothing"
    assert _rss_mb() < grown - 100 and kept


def test_the_store_keeps_no_triples_beyond_its_byte_budget(tmp_path):
    from mixing_kb.core.ontologies.store import OntologyStore
    from mixing_kb.core.ontologies.synthetic import generate

    store = OntologyStore(tmp_path / "o", cache_bytes=1 << 20)  # about 3,700 triples at 280 bytes
    small = store.add(generate(20, seed=1), filename="small.owl")
    big = store.add(generate(600, seed=1), filename="big.owl")
    assert small.stats["triples"] * 280 < 1 << 20 < big.stats["triples"] * 280
    assert list(store._cache.keys()) == []  # an upload keeps its triples as the stored file only
    assert len(store.triples(small.id)) == small.stats["triples"]
    keys = list(store._cache.keys())
    assert keys == [f"{small.id}@{small.created}"] and store._cache.weight <= 1 << 20
    assert len(store.triples(big.id)) == big.stats["triples"]  # read from its file, and not kept
    assert list(store._cache.keys()) == keys
