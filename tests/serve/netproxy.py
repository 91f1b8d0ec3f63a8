"""A TCP proxy the browser tests put between Chromium and ``serve``, to cut the connection for real.

``cut()`` closes the listening socket and every open connection: the browser's next request
is refused by the operating system (as when the Wi-Fi drops or the laptop is away), and
requests in flight fail. ``restore()`` listens on the same port again. Playwright's
``set_offline`` only tells the browser it is offline; a service worker's fetch or a queued
request can still go through, so the offline tests use this instead.
"""
from __future__ import annotations

import select
import socket
import threading


class CuttableProxy:
    """Forwards ``127.0.0.1:<port>`` to ``target`` (host, port) until cut."""

    def __init__(self, target: tuple[str, int]):
        self.target = target
        self.port = 0
        self._listener: socket.socket | None = None
        self._conns: set[socket.socket] = set()
        self._lock = threading.Lock()
        self._drop_posts = False
        #: POST requests whose answer was dropped (the server stored, the browser saw the network fail)
        self.dropped: list[bytes] = []
        self._dropped_one = threading.Event()
        self.restore()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def restore(self) -> None:
        """Listen (again) on the proxy's port."""
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", self.port))
        s.listen(64)
        self.port = s.getsockname()[1]
        self._listener = s
        threading.Thread(target=self._accept, args=(s,), daemon=True).start()

    def cut(self) -> None:
        """Refuse every new connection and break the open ones."""
        listener, self._listener = self._listener, None
        if listener is not None:
            try:  # wakes the thread blocked in accept(): close() alone leaves the port listening until it returns
                listener.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            listener.close()
        with self._lock:
            conns, self._conns = self._conns, set()
        for c in conns:
            try:
                c.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            c.close()

    def drop_post_answers(self, on: bool = True) -> None:
        """While on: forward each POST to the server, then break its connection instead of passing the answer
        back (the browser's network stack may retry a POST once on a reused connection: that answer is lost too)."""
        with self._lock:
            self._drop_posts = on

    def wait_dropped(self, timeout: float) -> bool:
        """Wait until an answer has been dropped (True), or ``timeout`` seconds have passed (False)."""
        return self._dropped_one.wait(timeout)

    def _accept(self, listener: socket.socket) -> None:
        while True:
            try:
                client, _ = listener.accept()
            except OSError:  # closed by cut()
                return
            try:
                upstream = socket.create_connection(self.target, timeout=10)
            except OSError:
                client.close()
                continue
            with self._lock:
                if self._listener is not listener:  # cut meanwhile
                    client.close()
                    upstream.close()
                    return
                self._conns |= {client, upstream}
            threading.Thread(target=self._pipe, args=(client, upstream), daemon=True).start()

    def _pipe(self, a: socket.socket, b: socket.socket) -> None:
        """Copy bytes both ways between the browser's socket ``a`` and the server's ``b``."""
        pair = {a: b, b: a}
        dropping = False
        try:
            while True:
                ready, _, _ = select.select([a, b], [], [], 1.0)
                if a.fileno() < 0 or b.fileno() < 0:
                    return
                for s in ready:
                    data = s.recv(65536)
                    if not data:
                        return
                    if s is a and data.startswith(b"POST "):
                        with self._lock:
                            if self._drop_posts:
                                dropping = True
                                self.dropped.append(data.split(b"\r\n", 1)[0])
                    if s is b and dropping:  # the server answered: the browser never hears it
                        self._dropped_one.set()
                        return
                    pair[s].sendall(data)
        except (OSError, ValueError):
            return
        finally:
            with self._lock:
                self._conns -= {a, b}
            for s in (a, b):
                try:
                    s.close()
                except OSError:
                    pass
