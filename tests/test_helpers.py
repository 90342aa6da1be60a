"""The core's shared helpers: atomic files and folders, the bounded cache, the namespaces and local_name."""

from __future__ import annotations

import os
import sys
import threading

import pytest
from rdflib import URIRef

from mixing_kb.core.cache import Cache
from mixing_kb.core.files import TEMPORARY_PREFIX, atomic_folder, write_atomic
from mixing_kb.core.namespaces import MIX, OWL, local_name
from probes import run_restricted, wait_until

# ---- files


def test_write_atomic_writes_bytes_or_what_a_function_writes_and_leaves_no_temporary(tmp_path):
    write_atomic(tmp_path / "a.bin", b"\x00bytes")
    write_atomic(tmp_path / "b.txt", lambda f: (f.write(b"stream"), f.write(b"ed")))
    assert (tmp_path / "a.bin").read_bytes() == b"\x00bytes"
    assert (tmp_path / "b.txt").read_bytes() == b"streamed"
    assert sorted(os.listdir(tmp_path)) == ["a.bin", "b.txt"]


def test_a_write_that_fails_keeps_the_old_file_and_removes_its_temporary(tmp_path):
    path = tmp_path / "data.nt"
    write_atomic(path, b"old")

    def half(f):
        f.write(b"new, but only ha")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_atomic(path, half)
    assert path.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["data.nt"]


def test_mode_sets_the_new_files_permissions(tmp_path):
    write_atomic(tmp_path / "key", b"secret", mode=0o600)
    assert (tmp_path / "key").stat().st_mode & 0o777 == 0o600


def test_exclusive_never_replaces_and_racing_writers_agree_on_one_file(tmp_path):
    path = tmp_path / "secret_key"
    start = threading.Barrier(8)
    won: list[bytes] = []
    lost: list[Exception] = []

    def race(i: int) -> None:
        start.wait()
        try:
            write_atomic(path, f"key {i}".encode(), mode=0o600, exclusive=True)
            won.append(f"key {i}".encode())
        except FileExistsError as exc:
            lost.append(exc)

    threads = [threading.Thread(target=race, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert len(won) == 1 and len(lost) == 7
    assert path.read_bytes() == won[0]
    assert os.listdir(tmp_path) == ["secret_key"]


def test_atomic_folder_appears_whole_or_not_at_all(tmp_path):
    with atomic_folder(tmp_path / "upload") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(TEMPORARY_PREFIX)
        write_atomic(tmp / "meta.json", b"{}")
        assert not (tmp_path / "upload").exists()
    assert os.listdir(tmp_path / "upload") == ["meta.json"]

    with pytest.raises(RuntimeError):
        with atomic_folder(tmp_path / "broken") as tmp:
            write_atomic(tmp / "source", b"half")
            raise RuntimeError("parse failed")
    assert sorted(os.listdir(tmp_path)) == ["upload"]


def test_atomic_folder_never_replaces_a_folder_with_content(tmp_path):
    (tmp_path / "id").mkdir()
    (tmp_path / "id" / "meta.json").write_bytes(b"kept")
    with pytest.raises(OSError):
        with atomic_folder(tmp_path / "id") as tmp:
            write_atomic(tmp / "meta.json", b"other")
    assert (tmp_path / "id" / "meta.json").read_bytes() == b"kept"
    assert os.listdir(tmp_path) == ["id"]


REFUSED_WRITES = """
from pathlib import Path
from mixing_kb.core.errors import StorageError
from mixing_kb.core.files import atomic_folder, write_atomic
folder = Path(ARGS["folder"])


def upload():
    with atomic_folder(folder / "upload") as tmp:
        write_atomic(tmp / "source", b"new " * 4000)


out = {}
for name, write in [("file", lambda: write_atomic(folder / "data.nt", b"new " * 4000)), ("folder", upload)]:
    try:
        write()
        out[name] = "written"
    except StorageError as exc:
        out[name] = [exc.code, exc.status, exc.fields["reason"], exc.message]
print(json.dumps(out))
"""


def test_a_full_disk_is_a_storage_error_and_the_old_file_stays(tmp_path):
    (tmp_path / "data.nt").write_bytes(b"old")
    # a real EFBIG: the kernel refuses to grow a file of this process past 1000 bytes
    out = run_restricted(REFUSED_WRITES, {"folder": str(tmp_path)}, max_file_bytes=1000)
    assert out["file"][:3] == out["folder"][:3] == ["storage_unavailable", 507, "EFBIG"]
    assert "cannot write" in out["file"][3]
    assert os.listdir(tmp_path) == ["data.nt"]  # no temporary file or folder left
    assert (tmp_path / "data.nt").read_bytes() == b"old"


def test_a_read_only_folder_is_a_storage_error_and_nothing_is_changed(tmp_path):
    (tmp_path / "data.nt").write_bytes(b"old")
    # a real EROFS: the folder is mounted read-only for the writing process
    out = run_restricted(REFUSED_WRITES, {"folder": str(tmp_path)}, read_only=str(tmp_path))
    assert out["file"][:3] == ["storage_unavailable", 507, "EROFS"]
    assert out["folder"][:3] == ["storage_unavailable", 507, "EROFS"]
    assert "read-only" in out["folder"][3]
    assert os.listdir(tmp_path) == ["data.nt"]
    assert (tmp_path / "data.nt").read_bytes() == b"old"


def test_other_os_errors_are_not_storage_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_atomic(tmp_path / "missing" / "a", b"x")
    with pytest.raises(FileExistsError):
        write_atomic(tmp_path / "a", b"x")
        write_atomic(tmp_path / "a", b"y", exclusive=True)


# ---- cache


def test_the_least_recently_used_entry_goes_first():
    cache = Cache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1  # now b is the least recently used
    cache.put("c", 3)
    assert "b" not in cache and cache.get("a") == 1 and cache.get("c") == 3 and len(cache) == 2


def test_a_weight_budget_drops_old_entries_but_keeps_an_oversized_newest_one():
    cache = Cache(10, maxweight=10, weigh=len)
    cache.put("a", "aaaaaa")
    cache.put("b", "bbbb")
    assert cache.weight == 10 and len(cache) == 2
    cache.put("c", "cc")
    assert "a" not in cache and cache.weight == 6
    cache.put("huge", "x" * 50)
    assert list(k for k in ("b", "c", "huge") if k in cache) == ["huge"] and cache.weight == 50
    cache.put("huge", "y")  # replacing an entry replaces its weight
    assert cache.weight == 1


def test_discard_drops_the_entries_a_predicate_picks():
    cache = Cache(8, maxweight=100, weigh=len)
    for key in ("x@1", "x@2", "y@1"):
        cache.put(key, "12345")
    cache.discard(lambda key: key.startswith("x@"))
    assert "x@1" not in cache and "x@2" not in cache and cache.get("y@1") == "12345" and cache.weight == 5


def _inside(thread: threading.Thread, function: str) -> bool:
    frame = sys._current_frames().get(thread.ident)
    while frame is not None:
        if frame.f_code.co_name == function:
            return True
        frame = frame.f_back
    return False


def test_get_or_build_builds_once_for_threads_asking_at_once():
    cache = Cache(4)
    release = threading.Event()
    calls: list[int] = []
    results: list[object] = []

    def build() -> object:
        calls.append(1)
        release.wait(30)
        return object()

    threads = [threading.Thread(target=lambda: results.append(cache.get_or_build("k", build))) for _ in range(5)]
    for t in threads:
        t.start()
    # all asking while the first build runs
    wait_until(lambda: all(_inside(t, "get_or_build") for t in threads), "every thread asking for the key")
    release.set()
    for t in threads:
        t.join(30)
    assert len(calls) == 1 and len(results) == 5 and all(r is results[0] for r in results)


def test_a_failed_build_is_not_kept():
    cache = Cache(4)

    def fail():
        raise ValueError("broken file")

    with pytest.raises(ValueError):
        cache.get_or_build("k", fail)
    assert "k" not in cache
    assert cache.get_or_build("k", lambda: 42) == 42


# ---- namespaces


@pytest.mark.parametrize("iri, name", [
    (MIX + "Whisk", "Whisk"),
    ("http://purl.obolibrary.org/obo/FOODON_00001014", "FOODON_00001014"),
    ("http://x.org/onto/", "onto"),
    ("http://x.org/onto#", "onto"),
    ("urn:isbn:0451450523", "0451450523"),
    ("plain", "plain"),
])
def test_local_name_is_the_last_part_of_an_iri(iri, name):
    assert local_name(iri) == name
    assert local_name(URIRef(iri)) == name


def test_the_namespaces_are_the_w3c_ones():
    assert OWL + "Class" == "http://www.w3.org/2002/07/owl#Class"
