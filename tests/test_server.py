"""The production server (mixing-kb serve): slow clients hold no thread, and every request has deadlines.

Each server here is the real one, `mixing-kb serve` in a subprocess on a free loopback port, driven
over raw sockets so that requests can stop half-way. Nothing waits on the clock: a slow client's
"byte now and then" is sent by the test between its steps, and answers are awaited with hang guards.
"""

from __future__ import annotations

import http.client
import json
import os
import signal
import socket
import struct
import subprocess
import sys
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path

import pytest

from mixing_kb.core.errors import RequestError
from mixing_kb.web.server import Limits, _Chunks
from probes import HANG_S, wait_until

ROOT = Path(__file__).resolve().parents[1]
SERVE = [sys.executable, "-c", "from mixing_kb.web.console import main; main()", "serve", "--host", "127.0.0.1"]
INFER = json.dumps({"task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot"}).encode()
GET = b"GET /api/ontologies HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
POST_HEAD = (b"POST /api/infer HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
             b"Content-Length: %d\r\n\r\n" % len(INFER))
POST = POST_HEAD + INFER


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Served:
    port: int
    process: subprocess.Popen
    log: Path

    def request(self, method: str, path: str, body: bytes | None = None) -> tuple[int, bytes]:
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=HANG_S)
        try:
            connection.request(method, path, body=body, headers={"Content-Type": "application/json"} if body else {})
            response = connection.getresponse()
            return response.status, response.read()
        finally:
            connection.close()

    def ready(self) -> bool:
        if self.process.poll() is not None:
            raise AssertionError(f"mixing-kb serve exited {self.process.returncode}:\n{self.log.read_text()}")
        try:
            return self.request("GET", "/api/ontologies")[0] == 200
        except OSError:
            return False

    def connect(self) -> Connection:
        return Connection(self)

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=60)
        with suppress(ProcessLookupError):
            os.killpg(self.process.pid, signal.SIGKILL)  # whatever of its group outlived it


@contextmanager
def serving(folder: Path, *args: str, **config: str):
    """mixing-kb serve with these options and MIXING_* config, ready: it has answered GET /api/ontologies."""
    port = free_port()
    log = folder / "server.log"
    env = {**os.environ, "MIXING_INSTANCE_PATH": str(folder / "instance"),
           **{f"MIXING_{key}": value for key, value in config.items()}}
    with log.open("wb") as out:
        process = subprocess.Popen([*SERVE, "--port", str(port), *args], cwd=ROOT, env=env,
                                   stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    served = Served(port, process, log)
    try:
        wait_until(served.ready, "mixing-kb serve answering GET /api/ontologies")
        yield served
    finally:
        served.stop()


class Connection:
    """A raw client connection, its answers read in order from one buffered stream."""

    def __init__(self, served: Served) -> None:
        self.sock = socket.create_connection(("127.0.0.1", served.port), timeout=HANG_S)
        self.stream = self.sock.makefile("rb")

    def __enter__(self) -> Connection:
        return self

    def __exit__(self, *exc) -> None:
        self.stream.close()
        self.sock.close()

    def send(self, data: bytes) -> None:
        self.sock.sendall(data)

    def answer(self) -> tuple[int, dict]:
        """The next response: its status and its JSON body ({} for another type)."""
        status_line = self.stream.readline()
        assert status_line, "the server closed the connection without an answer"
        headers = {}
        while (line := self.stream.readline()) not in (b"\r\n", b""):
            name, _, value = line.decode("latin-1").partition(":")
            headers[name.strip().lower()] = value.strip()
        body = self.stream.read(int(headers.get("content-length", "0")))
        return int(status_line.split()[1]), json.loads(body) if "json" in headers.get("content-type", "") else {}

    def closed(self) -> bool:
        """Whether the server closes the connection after what it sent; waits for it within the hang guard."""
        try:
            return self.stream.read() is not None
        except ConnectionResetError:
            return True


class SlowClient:
    """A connection that sends its request one byte per step, after a first part."""

    def __init__(self, served: Served, request: bytes, first: int, *, kept_alive: bool = False) -> None:
        self.connection = served.connect()
        self.sock = self.connection.sock
        if kept_alive:  # served once already, so the server holds it as a kept-alive connection
            self.connection.send(GET)
            assert self.connection.answer()[0] == 200
        self.rest = request
        self.send(first)

    def send(self, n: int) -> None:
        self.connection.send(self.rest[:n])
        self.rest = self.rest[n:]

    def step(self) -> None:
        assert len(self.rest) > 1, "a slow client keeps its request unfinished"
        self.send(1)

    def unanswered(self) -> bool:
        """Still connected and not answered: nothing to read, and no end of stream."""
        self.sock.setblocking(False)
        try:
            self.sock.recv(1, socket.MSG_PEEK)
        except BlockingIOError:
            return True
        finally:
            self.sock.settimeout(HANG_S)
        return False

    def finish(self) -> int:
        self.send(len(self.rest))
        return self.connection.answer()[0]


# ---- slow clients hold no thread

@pytest.fixture(scope="module")
def patient(tmp_path_factory):
    """The server as deployed, with deadlines far past the test: only reading requests whole protects it."""
    with serving(tmp_path_factory.mktemp("patient"), HEADER_TIMEOUT_S=str(10 * HANG_S),
                 BODY_TIMEOUT_S=str(10 * HANG_S)) as served:
        yield served


def test_normal_requests_are_answered_while_32_slow_clients_stay_connected(patient):
    clients = [SlowClient(patient, request, first, kept_alive=kept_alive)
               for kept_alive in (False, True)
               for request, first in ((GET, len(GET) - 10), (POST, len(POST_HEAD) + 5))
               for _ in range(8)]
    assert len(clients) == 32  # each worker has 8 threads: with a thread each, they would hold all 16 twice over
    for _ in range(3):
        for client in clients:
            client.step()
        status, body = patient.request("GET", "/api/ontologies")
        assert status == 200 and "mixing" in [o["id"] for o in json.loads(body)["ontologies"]]
        status, body = patient.request("POST", "/api/infer", INFER)
        assert status == 200 and json.loads(body)["motions"]
    assert all(client.unanswered() for client in clients)
    assert [client.finish() for client in clients] == [200] * 32, "each slow client was still connected, and served"


# ---- deadlines and limits

@pytest.fixture(scope="module")
def strict(tmp_path_factory):
    """Small deadlines: the headers' through config (MIXING_HEADER_TIMEOUT_S), the body's through --body-timeout."""
    with serving(tmp_path_factory.mktemp("strict"), "--body-timeout", "0.5",
                 HEADER_TIMEOUT_S="0.5", MAX_UPLOAD_BYTES="100000") as served:
        yield served


@pytest.mark.parametrize("sent", [b"GET /api/ontol", b"GET /api/ontologies HTTP/1.1\r\nHost: 127.0.0.1\r\n", b""],
                         ids=["request-line", "headers", "nothing"])
def test_headers_that_never_complete_are_answered_408_and_closed(strict, sent):
    with strict.connect() as c:
        c.send(sent)
        status, error = c.answer()
        assert (status, error["error"]["code"]) == (408, "request_timeout")
        assert "headers" in error["error"]["message"] and error["error"]["limit_s"] == 0.5
        assert c.closed()


def test_a_byte_now_and_then_does_not_extend_the_header_deadline(strict):
    import select

    with strict.connect() as c:
        c.send(b"GET /api/ontologies HTTP/1.1\r\nX-Slow: ")
        # one more byte each time nothing has come back yet: the headers never end
        while not select.select([c.sock], [], [], 0.05)[0]:
            c.send(b"a")
        assert c.answer()[0] == 408


CHUNKED_HEAD = (b"POST /api/infer HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                b"Transfer-Encoding: chunked\r\n\r\n")


@pytest.mark.parametrize("sent", [POST_HEAD + INFER[:5], POST_HEAD, CHUNKED_HEAD + b"10\r\n{\"ta"],
                         ids=["part-of-the-body", "no-body", "chunked"])
def test_a_body_shorter_than_announced_is_answered_408_and_closed(strict, sent):
    with strict.connect() as c:
        c.send(sent)
        status, error = c.answer()
        assert (status, error["error"]["code"]) == (408, "request_timeout")
        assert "body" in error["error"]["message"]
        assert c.closed()


def test_a_kept_alive_connection_has_the_same_deadlines(strict):
    with strict.connect() as c:
        c.send(POST)
        assert c.answer()[0] == 200
        c.send(b"GET /api/ontologies HTTP/1.1\r\n")
        assert c.answer()[0] == 408


def test_headers_over_the_limit_are_answered_431(strict):
    with strict.connect() as c:
        c.send(b"GET /api/ontologies HTTP/1.1\r\n" + b"X-Padding: " + b"a" * 4000 + b"\r\n")
        for i in range(Limits().max_head_bytes // 4000 + 1):
            c.send(b"X-Padding-%d: %s\r\n" % (i, b"a" * 4000))
        status, error = c.answer()
        assert (status, error["error"]["code"], error["error"]["limit_bytes"]) == (431, "headers_too_large", 32 * 1024)


def test_a_body_over_the_upload_limit_is_refused_413_before_it_is_sent(strict):
    with strict.connect() as c:
        c.send(b"POST /api/ontologies HTTP/1.1\r\nHost: x\r\nContent-Length: 1000000000\r\n\r\n")
        status, error = c.answer()
        assert (status, error["error"]["code"]) == (413, "too_large")
        assert error["error"]["limit_bytes"] == 100000 + 64 * 1024  # MAX_CONTENT_LENGTH from MAX_UPLOAD_BYTES


def test_expect_100_continue_is_answered_before_the_body(strict):
    with strict.connect() as c:
        c.send(POST_HEAD.replace(b"\r\n\r\n", b"\r\nExpect: 100-continue\r\n\r\n"))
        assert c.stream.readline() == b"HTTP/1.1 100 Continue\r\n" and c.stream.readline() == b"\r\n"
        c.send(INFER)
        status, body = c.answer()
        assert status == 200 and body["motions"], "and no second 100 Continue before the answer"


def test_chunked_and_pipelined_requests_are_answered_in_order(strict):
    chunked = (CHUNKED_HEAD + b"".join(b"%x;part=%d\r\n%s\r\n" % (len(INFER[i:i + 7]), i, INFER[i:i + 7])
                          for i in range(0, len(INFER), 7))
               + b"0\r\nX-Trailer: yes\r\n\r\n")
    expected = json.loads(strict.request("POST", "/api/infer", INFER)[1])
    with strict.connect() as c:
        c.send(chunked + GET + POST)
        assert c.answer() == (200, expected)
        status, listing = c.answer()
        assert status == 200 and "mixing" in [o["id"] for o in listing["ontologies"]]
        assert c.answer() == (200, expected)


def test_broken_chunked_framing_is_answered_400(strict):
    with strict.connect() as c:
        c.send(b"POST /api/infer HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n")
        status, error = c.answer()
        assert (status, error["error"]["code"]) == (400, "invalid_request")


def test_a_malformed_request_line_is_answered_400_as_gunicorn_does(strict):
    with strict.connect() as c:
        c.send(b"NOT HTTP AT ALL\r\n\r\n")
        assert c.answer()[0] == 400


def test_an_upload_past_the_memory_buffer_is_read_whole_from_its_spooled_file(strict):
    triples = 1500  # about 90 KB: past the 64 KB kept in memory, within the 100 KB upload limit
    turtle = b"".join(b"<http://x.org/s%d> <http://x.org/p> \"%06d\" .\n" % (i, i) for i in range(triples))
    assert Limits().memory_bytes < len(turtle) < 100000
    boundary = b"b0undary"
    body = (b"--%s\r\nContent-Disposition: form-data; name=\"file\"; filename=\"big.ttl\"\r\n"
            b"Content-Type: text/turtle\r\n\r\n%s\r\n--%s--\r\n" % (boundary, turtle, boundary))
    with strict.connect() as c:
        c.send(b"POST /api/ontologies HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=%s\r\n"
                     b"Content-Length: %d\r\n\r\n" % (boundary, len(body)))
        for i in range(0, len(body), 10_000):  # in pieces, as a network delivers it
            c.send(body[i:i + 10_000])
        status, record = c.answer()
    assert status == 201 and record["stats"]["triples"] == triples
    assert strict.request("GET", f"/api/ontologies/{record['id']}/graph")[0] == 200


# ---- the log

def test_slow_and_aborted_clients_leave_no_traceback_in_the_log(tmp_path):
    # one worker with one thread: events and requests are handled in the order they come
    with serving(tmp_path, "--workers", "1", "--threads", "1", HEADER_TIMEOUT_S="0.5", BODY_TIMEOUT_S="0.5") as served:
        for sent in (b"GET /api/ontol", POST_HEAD + INFER[:5], POST, b"POST /api/infer HTTP/1.1\r\nHost: x\r\n"
                     b"Transfer-Encoding: chunked\r\n\r\n5\r\nab"):
            with served.connect() as c:  # gone mid-request, or before reading its answer
                c.send(sent)
            with served.connect() as c:  # reset mid-request
                c.send(sent)
                c.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        with served.connect() as c:  # one that times out, last: its answer comes after all the above
            c.send(b"GET /api/ontol")
            assert c.answer()[0] == 408
        assert served.request("POST", "/api/infer", INFER)[0] == 200
    log = served.log.read_text()
    assert "408 from 127.0.0.1" in log
    assert "Traceback" not in log and "Error handling request" not in log, log


# ---- the parts

def test_chunks_decode_byte_by_byte_and_stop_at_the_end_of_the_body():
    body = bytearray()
    chunks = _Chunks()
    encoded = b"4\r\nWiki\r\n5;ext=1\r\npedia\r\n0\r\nTrailer: x\r\n\r\nNEXT"
    rest = [chunks.feed(encoded[i:i + 1], body.extend) for i in range(len(encoded))]
    assert bytes(body) == b"Wikipedia" and chunks.done
    assert b"".join(rest) == b"NEXT"


@pytest.mark.parametrize("encoded", [b"zz\r\n", b"\r\n", b"4\r\nWikiX\r\n", b"4\nWiki", b"1" * 17 + b"\r\n",
                                     b"a" * 9000])
def test_chunks_refuse_broken_framing(encoded):
    with pytest.raises(RequestError):
        _Chunks().feed(encoded, lambda data: None)


def test_limits_come_from_the_config_then_the_options_given():
    limits = Limits.from_config({"HEADER_TIMEOUT_S": 3, "BODY_TIMEOUT_S": 4, "MAX_CONTENT_LENGTH": 1000},
                                header_timeout_s=None, body_timeout_s=7)
    assert (limits.header_timeout_s, limits.body_timeout_s, limits.max_content_length) == (3, 7, 1000)
    assert Limits.from_config({}) == Limits()
