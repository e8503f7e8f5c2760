"""Counting subscriptions and non-blocking publishers on a zenoh session.

* :class:`Subscription` decodes every sample in zenoh's callback thread; a message that fails
  :func:`sotnav.transport.schema.decode` is counted (``rejected_malformed`` or
  ``rejected_version``) and dropped, never raised. Sequence gaps per sender count as ``lost``.
* :class:`Outbox` publishes from its own thread: :meth:`Outbox.post` only appends to a bounded
  queue (the oldest message is dropped when it is full), so a slow or stalled link never blocks
  the caller (the 200 Hz control loop). Zenoh's own queue uses ``CongestionControl.DROP``.
"""

from __future__ import annotations

import collections
import contextlib
import random
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from sotnav.transport.errors import SchemaVersionError, TransportError
from sotnav.transport.schema import Envelope, Message, MessageKind, decode, encode


def new_sender_id() -> int:
    """A random u32 identifying this process's publishers (changes at every restart)."""
    return random.SystemRandom().getrandbits(32)


@dataclass
class LinkCounters:
    """What a subscription received.

    Attributes:
        received: Samples received (valid or not).
        accepted: Messages decoded and handed on.
        rejected_malformed: Samples rejected as malformed (framing, checksum, fields, kind).
        rejected_version: Samples rejected for their schema version.
        lost: Sequence gaps after the first message of each sender [messages].
        reordered: Messages whose sequence number was not above the sender's last one.
        senders: Distinct senders seen (a restarted peer is a new sender).
        handler_errors: Messages whose handler raised (counted, logged once).
    """

    received: int = 0
    accepted: int = 0
    rejected_malformed: int = 0
    rejected_version: int = 0
    lost: int = 0
    reordered: int = 0
    senders: int = 0
    handler_errors: int = 0
    last_seq: dict[int, int] = field(default_factory=dict, repr=False)

    def as_dict(self) -> dict[str, int]:
        """The counters as a JSON-ready dictionary (without the per-sender state)."""
        values = asdict(self)
        values.pop("last_seq")
        return values


class Subscription:
    """A zenoh subscriber that decodes, validates and counts, then calls ``handler``.

    Args:
        session: An open zenoh session.
        key: Key expression.
        kind: The message kind the topic carries (another kind is malformed).
        handler: Called with each accepted :class:`Envelope`, in zenoh's thread; keep it short.
        log: Where the first rejection of each reason is reported.
    """

    def __init__(
        self,
        session,
        key: str,
        kind: MessageKind,
        handler: Callable[[Envelope], None],
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.key = key
        self.kind = kind
        self.handler = handler
        self.log = log
        self.counters = LinkCounters()
        self._lock = threading.Lock()
        self._reported: set[str] = set()
        self._subscriber = session.declare_subscriber(key, self._on_sample)

    def _say_once(self, reason: str, text: str) -> None:
        if self.log is not None and reason not in self._reported:
            self._reported.add(reason)
            self.log(text)

    def _on_sample(self, sample) -> None:
        try:
            data = sample.payload.to_bytes()
        except Exception as error:
            data, problem = b"", error
        else:
            problem = None
        with self._lock:
            counters = self.counters
            counters.received += 1
            try:
                if problem is not None:
                    raise TransportError(f"unreadable payload: {problem}")
                envelope = decode(data, self.kind)
            except SchemaVersionError as error:
                counters.rejected_version += 1
                self._say_once("version", f"{self.key}: rejected a message: {error}")
                return
            except TransportError as error:
                counters.rejected_malformed += 1
                self._say_once("malformed", f"{self.key}: rejected a message: {error}")
                return
            last = counters.last_seq.get(envelope.sender)
            if last is None:
                counters.senders += 1
            elif envelope.seq <= last:
                counters.reordered += 1
            else:
                counters.lost += envelope.seq - last - 1
            if last is None or envelope.seq > last:
                counters.last_seq[envelope.sender] = envelope.seq
            counters.accepted += 1
        try:
            self.handler(envelope)
        except Exception as error:
            with self._lock:
                self.counters.handler_errors += 1
            self._say_once("handler", f"{self.key}: handler failed on a message: {error!r}")

    def close(self) -> None:
        """Undeclare the subscriber."""
        with contextlib.suppress(Exception):
            self._subscriber.undeclare()


@dataclass
class OutboxCounters:
    """What a publisher sent.

    Attributes:
        posted: Messages handed to :meth:`Outbox.post`.
        published: Messages given to zenoh.
        dropped_full: Messages dropped because the local queue was full (link too slow).
        errors: Messages zenoh refused (encoding or session error).
        max_put_s: Longest single zenoh ``put`` [s] (off the caller's thread).
    """

    posted: int = 0
    published: int = 0
    dropped_full: int = 0
    errors: int = 0
    max_put_s: float = 0.0


class Outbox:
    """Publishes messages on one key from a background thread; ``post`` never blocks.

    Args:
        session: An open zenoh session.
        key: Key expression.
        sender: This process's sender id (header field).
        capacity: Messages queued at most before the oldest is dropped.
        log: Where the first error is reported.
    """

    def __init__(
        self,
        session,
        key: str,
        sender: int,
        capacity: int = 64,
        log: Callable[[str], None] | None = None,
    ) -> None:
        import zenoh

        self.key = key
        self.sender = sender
        self.log = log
        self.counters = OutboxCounters()
        self._publisher = session.declare_publisher(
            key, congestion_control=zenoh.CongestionControl.DROP, express=True
        )
        self._queue: collections.deque[Message] = collections.deque()
        self._capacity = int(capacity)
        self._seq = 0
        self._condition = threading.Condition()
        self._closed = False
        self._reported = False
        self._thread = threading.Thread(target=self._run, name=f"outbox {key}", daemon=True)
        self._thread.start()

    def post(self, message: Message) -> None:
        """Queue a message for publication (drops the oldest one when the queue is full)."""
        with self._condition:
            if self._closed:
                return
            self.counters.posted += 1
            if len(self._queue) >= self._capacity:
                self._queue.popleft()
                self.counters.dropped_full += 1
            self._queue.append(message)
            self._condition.notify()

    def _run(self) -> None:
        while True:
            with self._condition:
                while not self._queue and not self._closed:
                    self._condition.wait()
                if not self._queue:
                    return
                message = self._queue.popleft()
                seq = self._seq
                self._seq += 1
            try:
                data = encode(message, self.sender, seq)
                start = time.perf_counter()
                self._publisher.put(data)
                elapsed = time.perf_counter() - start
            except Exception as error:
                with self._condition:
                    self.counters.errors += 1
                if self.log is not None and not self._reported:
                    self._reported = True
                    self.log(f"{self.key}: could not publish: {error!r}")
                continue
            with self._condition:
                self.counters.published += 1
                self.counters.max_put_s = max(self.counters.max_put_s, elapsed)

    def flush(self, timeout_s: float = 1.0) -> bool:
        """Wait until the queue is empty (at most ``timeout_s`` [s]); True if it is."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._condition:
                if not self._queue:
                    return True
            time.sleep(0.002)
        return False

    def close(self, timeout_s: float = 1.0) -> None:
        """Stop the thread (after publishing what is queued, for at most ``timeout_s``)."""
        with self._condition:
            self._closed = True
            self._condition.notify()
        self._thread.join(timeout_s)
        with contextlib.suppress(Exception):
            self._publisher.undeclare()
