"""The production server: gunicorn with a worker that reads whole requests before a thread runs them.

gunicorn's gthread worker gives a connection to a thread as soon as its first byte arrives, so a
client sending a byte every few seconds holds a thread until it stops; a few dozen of them leave
nothing for anyone else. ``BufferedWorker`` reads each request's headers and body in the worker's
event loop instead (non-blocking, many connections at once, the body spooled to a temporary file
past ``MEMORY_BYTES``) and hands only complete requests to the threads. A request must bring its
headers within ``HEADER_TIMEOUT_S`` and its body within ``BODY_TIMEOUT_S`` plus one second per
``BODY_MIN_BYTES_S`` bytes, or it is answered 408; headers over ``MAX_HEAD_BYTES`` are answered
431 and a body over the app's ``MAX_CONTENT_LENGTH`` 413, before it is read. Kept-alive
connections go through the same. A thread writing an answer gives up on a client that takes none
of it for ``SEND_TIMEOUT_S``.
"""

from __future__ import annotations

import errno
import http
import json
import selectors
import socket
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, fields, replace
from functools import partial
from typing import Any

from gunicorn.app.base import BaseApplication
from gunicorn.http.body import Body, ChunkedReader, LengthReader
from gunicorn.http.errors import NoMoreData
from gunicorn.http.message import Request
from gunicorn.http.unreader import IterUnreader
from gunicorn.workers.gthread import TConn, ThreadWorker

from ..core.errors import HeadersTooLargeError, MixingError, RequestError, RequestTimeoutError, UploadTooLargeError
from .inputs import size

__all__ = ["BufferedWorker", "Limits", "serve"]

RECV_BYTES = 256 * 1024
# after an error answer, how long the rest of the request is read and dropped, so closing does not
# reset the connection before the client has read the answer
LINGER_S = 2.0
HEX = frozenset(b"0123456789abcdefABCDEF")


@dataclass(frozen=True)
class Limits:
    """How long and how much the server waits for a request; each field is the config key in upper case."""

    header_timeout_s: float = 10.0
    body_timeout_s: float = 10.0
    body_min_bytes_s: int = 256 * 1024
    max_head_bytes: int = 32 * 1024
    memory_bytes: int = 64 * 1024
    send_timeout_s: float = 60.0
    max_content_length: int | None = None

    @classmethod
    def from_config(cls, config: Mapping[str, Any], **overrides: Any) -> Limits:
        """The limits from an app's config (HEADER_TIMEOUT_S, …), then the overrides that are not None."""
        limits = cls(**{f.name: config[f.name.upper()] for f in fields(cls) if config.get(f.name.upper()) is not None})
        return replace(limits, **{k: v for k, v in overrides.items() if v is not None})


class _Chunks:
    """The chunked transfer coding, decoded as it arrives, strictly as gunicorn reads it."""

    def __init__(self) -> None:
        self.stage = "size"
        self.line = bytearray()
        self.left = 0
        self.done = False

    def feed(self, data: bytes, write: Callable[[bytes], object]) -> bytes:
        """Decode data, writing the chunks' bytes; what follows the body once it is done."""
        i = 0
        while i < len(data) and not self.done:
            if self.stage == "data":
                take = data[i:i + self.left]
                write(take)
                self.left -= len(take)
                i += len(take)
                if not self.left:
                    self.stage = "crlf"
                continue
            end = data.find(b"\n", i)
            self.line += data[i:] if end < 0 else data[i:end + 1]
            if len(self.line) > 8192:
                raise RequestError("A chunk-size line or trailer of the chunked body is longer than 8 KB.")
            if end < 0:
                return b""
            i = end + 1
            line, self.line = bytes(self.line), bytearray()
            if not line.endswith(b"\r\n"):
                raise RequestError("The chunked body has a line that does not end in CRLF.")
            line = line[:-2]
            if self.stage == "crlf":
                if line:
                    raise RequestError("A chunk of the chunked body is longer than its size says.")
                self.stage = "size"
            elif self.stage == "size":
                digits, semicolon, _ = line.partition(b";")
                digits = digits.rstrip(b" \t") if semicolon else digits
                if not digits or len(digits) > 16 or not HEX.issuperset(digits):
                    raise RequestError("The chunked body has a chunk size that is not a hexadecimal number.")
                self.left = int(digits, 16)
                self.stage = "data" if self.left else "trailer"
            elif not line:  # the empty line after the trailers ends the body
                self.done = True
        return data[i:]


class _Incoming:
    """One request as it arrives: its head parsed by gunicorn, then its body into a spooled file."""

    def __init__(self, cfg, client, limits: Limits, now: float) -> None:
        self.cfg, self.client, self.limits = cfg, client, limits
        self.head = bytearray()
        self.request: Request | None = None
        self.error: Exception | None = None  # a head gunicorn refuses: its thread answers as gunicorn does
        self.body: Any = None
        self.length: int | None = None  # None while chunked
        self.chunks: _Chunks | None = None
        self.received = 0
        self.expects_continue = False
        self.started = now

    @property
    def deadline(self) -> float:
        if self.request is None:
            return self.started + self.limits.header_timeout_s
        size_ = max(self.length or 0, self.received)
        return self.started + self.limits.body_timeout_s + size_ / self.limits.body_min_bytes_s

    def timeout_error(self) -> RequestTimeoutError:
        if self.request is None:
            limit = self.limits.header_timeout_s
            return RequestTimeoutError(f"The request's headers did not arrive within {limit:g} s.", limit_s=limit)
        limit = round(self.deadline - self.started, 1)
        return RequestTimeoutError(
            f"The request's body did not arrive within {limit:g} s ({self.limits.body_timeout_s:g} s, "
            f"and 1 s more per {size(self.limits.body_min_bytes_s)} of it).", limit_s=limit)

    def feed(self, data: bytes, now: float) -> bytes | None:
        """Take the bytes that arrived; once the request is complete, the bytes past it, else None."""
        if self.request is None and self.error is None:
            start = max(0, len(self.head) - 3)
            self.head += data
            end = self.head.find(b"\r\n\r\n", start)
            if end < 0 or end + 4 > self.limits.max_head_bytes:
                if len(self.head) > self.limits.max_head_bytes:
                    limit = self.limits.max_head_bytes
                    raise HeadersTooLargeError(
                        f"The request line and headers are larger than the limit of {size(limit)}.",
                        limit_bytes=limit)
                return None
            data = bytes(self.head[end + 4:])
            del self.head[end + 4:]
            if not self._parse_head(now):
                return b""
        return self._take_body(data)

    def _parse_head(self, now: float) -> bool:
        try:
            request = Request(self.cfg, IterUnreader([bytes(self.head)]), self.client)
        except Exception as exc:  # gunicorn's own answer to a bad head is given by the thread
            self.error = exc
            return False
        self.request, self.started = request, now
        if isinstance(request.body.reader, ChunkedReader):
            self.chunks = _Chunks()
        else:
            self.length = request.body.reader.length
        most = self.limits.max_content_length
        if self.length is not None and most is not None and self.length > most:
            raise UploadTooLargeError(f"The request body is larger than the limit of {size(most)}.", limit_bytes=most)
        # answered here, as the body is read here; gunicorn would answer it again when the app starts
        expects = [value for name, value in request.headers if name == "EXPECT"]
        request.headers = [(name, value) for name, value in request.headers if name != "EXPECT"]
        self.expects_continue = any(v.lower() == "100-continue" for v in expects) and self.length != 0
        if self.length != 0:
            self.body = tempfile.SpooledTemporaryFile(max_size=self.limits.memory_bytes)
        return True

    def _write(self, data: bytes) -> None:
        self.body.write(data)
        self.received += len(data)
        most = self.limits.max_content_length
        if self.chunks is not None and most is not None and self.received > most:
            raise UploadTooLargeError(f"The request body is larger than the limit of {size(most)}.", limit_bytes=most)

    def _take_body(self, data: bytes) -> bytes | None:
        if self.chunks is not None:
            rest = self.chunks.feed(data, self._write)
            return rest if self.chunks.done else None
        assert self.length is not None
        take = data[:self.length - self.received]
        if take:
            self._write(take)
        return data[len(take):] if self.received == self.length else None

    def complete(self) -> Request:
        """The parsed request, reading its body from the spooled file."""
        assert self.request is not None
        chunks: Iterator[bytes] = iter(())
        if self.body is not None:
            self.body.seek(0)
            chunks = iter(partial(self.body.read, 64 * 1024), b"")
        self.request.body = Body(LengthReader(IterUnreader(chunks), self.received))
        return self.request

    def close(self) -> None:
        if self.body is not None:
            self.body.close()


class _Conn(TConn):
    """A client connection: reading a request, with a thread, kept alive (idle) or closing after an error."""

    def __init__(self, cfg, sock, client, server) -> None:
        super().__init__(cfg, sock, client, server)
        self.stage = "reading"
        self.incoming: _Incoming | None = None
        self.leftover = b""  # pipelined bytes past the request being answered
        self.linger_until = 0.0


SWITCH_INTERVAL_S = 0.001  # Python's default is 5 ms


class BufferedWorker(ThreadWorker):
    """gunicorn's gthread worker, with every request read whole in the event loop before a thread gets it."""

    def load_wsgi(self) -> None:
        super().load_wsgi()
        # a cheap request waits for the interpreter at most this long behind a thread parsing a big upload
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        overrides = getattr(self.app, "limits", {})
        self.limits = Limits.from_config(getattr(self.wsgi, "config", {}), **overrides)
        self._reading: set[_Conn] = set()

    def accept(self, server, listener) -> None:
        try:
            sock, client = listener.accept()
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.ECONNABORTED, errno.EWOULDBLOCK):
                raise
            return
        conn = _Conn(self.cfg, sock, client, server)
        self.nr_conns += 1
        with self._lock:
            self._start(conn)
            self.poller.register(conn.sock, selectors.EVENT_READ, partial(self.on_client_socket_readable, conn))

    def _start(self, conn: _Conn) -> None:
        conn.stage = "reading"
        conn.incoming = _Incoming(self.cfg, conn.client, self.limits, time.monotonic())
        self._reading.add(conn)

    def on_client_socket_readable(self, conn: _Conn, client) -> None:
        with self._lock:
            if conn.stage == "idle":  # a kept-alive connection: its next request begins
                try:
                    self._keep.remove(conn)
                except ValueError:
                    return  # closed as idle meanwhile
                self._start(conn)
            if conn.stage not in ("reading", "closing"):
                return
            try:
                data = conn.sock.recv(RECV_BYTES)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                self.log.debug("Client %s went away mid-request: %s", conn.client, exc)
                self._close(conn)
                return
            if not data:
                self._close(conn)
            elif conn.stage == "reading":
                self._feed(conn, data)

    def _feed(self, conn: _Conn, data: bytes) -> None:
        incoming = conn.incoming
        assert incoming is not None
        try:
            rest = incoming.feed(data, time.monotonic())
        except MixingError as exc:
            self._refuse(conn, exc)
            return
        if incoming.expects_continue:
            incoming.expects_continue = False
            try:
                conn.sock.send(b"HTTP/1.1 100 Continue\r\n\r\n")
            except OSError:
                pass  # the client sends its body all the same, or goes away
        if rest is not None:
            conn.leftover = rest
            self._dispatch(conn)

    def _dispatch(self, conn: _Conn) -> None:
        """Give a complete request to a thread (from the event loop's thread only)."""
        self._reading.discard(conn)
        self.poller.unregister(conn.sock)
        conn.stage = "handling"
        conn.initialized = True
        conn.sock.setblocking(True)
        conn.sock.settimeout(self.limits.send_timeout_s)
        self._wrap_future(self.tpool.submit(self.handle, conn), conn)

    def _refuse(self, conn: _Conn, error: MixingError) -> None:
        """Answer an error from the event loop, then drop what else the client sends for a moment."""
        body = json.dumps(error.to_dict()).encode()
        head = (f"HTTP/1.1 {error.status} {http.HTTPStatus(error.status).phrase}\r\n"
                f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\nConnection: close\r\n\r\n")
        self.log.info("%s from %s: %s", error.status, conn.client[0] if conn.client else "?", error.message)
        if conn.incoming is not None:
            conn.incoming.close()
            conn.incoming = None
        try:
            conn.sock.send(head.encode() + body)
            conn.sock.shutdown(socket.SHUT_WR)
        except OSError:
            self._close(conn)
            return
        conn.stage = "closing"
        conn.linger_until = time.monotonic() + LINGER_S

    def _close(self, conn: _Conn) -> None:
        self._reading.discard(conn)
        try:
            self.poller.unregister(conn.sock)
        except (KeyError, ValueError, OSError):
            pass
        if conn.incoming is not None:
            conn.incoming.close()
            conn.incoming = None
        conn.close()
        self.nr_conns -= 1

    def murder_keepalived(self) -> None:
        super().murder_keepalived()
        now = time.monotonic()
        with self._lock:
            for conn in list(self._reading):
                if conn.stage == "closing":
                    if now >= conn.linger_until:
                        self._close(conn)
                elif conn.incoming is not None and now >= conn.incoming.deadline:
                    self._refuse(conn, conn.incoming.timeout_error())

    def handle(self, conn: _Conn):
        req = None
        incoming = conn.incoming
        try:
            assert incoming is not None
            if incoming.error is not None:
                raise incoming.error
            req = incoming.complete()
            return (self.handle_request(req, conn), conn)
        except (ConnectionError, TimeoutError, NoMoreData) as exc:
            self.log.debug("Client %s went away or stopped reading: %s", conn.client, exc)
        except OSError as exc:
            if exc.errno == errno.ENOTCONN:
                self.log.debug("Client %s not connected", conn.client)
            else:
                self.log.exception("Socket error processing request.")
        except StopIteration:
            pass  # gunicorn closes the connection after an app error once the headers are out; logged there
        except Exception as exc:  # a head gunicorn refuses (400 and the like) or an app error
            self.handle_error(req, conn.sock, conn.client, exc)
        return (False, conn)

    def finish_request(self, fs) -> None:
        conn: _Conn = fs.conn
        if conn.incoming is not None:
            conn.incoming.close()
            conn.incoming = None
        try:
            keepalive = not fs.cancelled() and fs.result()[0]
        except Exception:
            keepalive = False
        if not (keepalive and self.alive):
            self.nr_conns -= 1
            conn.close()
            return
        conn.sock.setblocking(False)
        with self._lock:
            if conn.leftover:
                # the next request is here already: writable at once, so the event loop picks it up
                self.poller.register(conn.sock, selectors.EVENT_WRITE, partial(self._resume, conn))
            else:
                conn.stage = "idle"
                conn.set_timeout()
                self._keep.append(conn)
                self.poller.register(conn.sock, selectors.EVENT_READ, partial(self.on_client_socket_readable, conn))

    def _resume(self, conn: _Conn, client) -> None:
        with self._lock:
            self.poller.modify(conn.sock, selectors.EVENT_READ, partial(self.on_client_socket_readable, conn))
            self._start(conn)
            data, conn.leftover = conn.leftover, b""
            self._feed(conn, data)


class _Application(BaseApplication):
    def __init__(self, factory: Callable[[], Any], settings: dict[str, Any], limits: dict[str, Any]) -> None:
        self.factory, self.settings, self.limits = factory, settings, limits
        super().__init__()

    def load_config(self) -> None:
        for key, value in self.settings.items():
            self.cfg.set(key, value)

    def load(self):
        return self.factory()


def serve(factory: Callable[[], Any], *, host: str = "127.0.0.1", port: int = 5000, workers: int = 2,
          threads: int = 8, header_timeout_s: float | None = None, body_timeout_s: float | None = None) -> None:
    """Run the app from factory under gunicorn with BufferedWorker until stopped; None takes the app's config."""
    settings = {"bind": f"{host}:{port}", "workers": workers, "threads": threads,
                "worker_class": f"{__name__}.BufferedWorker"}
    _Application(factory, settings, {"header_timeout_s": header_timeout_s, "body_timeout_s": body_timeout_s}).run()
