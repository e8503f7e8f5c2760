"""The controller side of the two-process mode: wall-clock pacing and the zenoh sensor bridge.

:class:`RemoteSensorBridge` is a :class:`sotnav.core.sensors.SensorPlugin` attached to the
:class:`sotnav.simulation.simulation.Simulation` like any in-process plugin. Its ``rate_hz`` is
the control rate, so the sensor bus hands it the truth and calls
:meth:`RemoteSensorBridge.capture` at every 200 Hz tick; that call never waits on the network:

1. when the ~75 Hz stream is due, it posts the configuration and the truth it was handed (true
   world_M_camera and world_M_left_ankle at the tick's stamp) to background publishers;
2. it drains the estimates that zenoh's callback thread queued, rejects (and counts) those whose
   capture time is not a stamp this controller published and still holds in its history
   (future, stale or unknown), and hands the oldest accepted one to the bus with
   ``latency_s = now - capture_time_s``, so the bus delivers it at this tick and the estimator
   compensates the latency with the controller's pose at the capture time;
3. it tracks the time since the last estimate: beyond ``silence_timeout_s`` it says "localizer
   silent ... walking without vision corrections" (once per outage, counted), and "localizer
   back" when estimates resume.

(The bus counts the ticks with nothing to hand on as ``dropouts``; the link's own figures are in
:meth:`RemoteSensorBridge.stats`.) While the bridge exists it holds the liveliness token
``<prefix>/controller/alive/<sender id>``: a standalone localizer stops once it is gone.

The capture time of an estimate is the stamp of the truth it was rendered from, i.e. controller
time: no clock synchronization between the two machines is needed, and the end-to-end latency
(capture to use) is measured on the controller's clock alone.

:class:`WallClockExecutor` paces the kinematic simulation on the wall clock (sim time = wall time
since the first tick), as a real robot's control loop is.
"""

from __future__ import annotations

import collections
import contextlib
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sotnav.core.sensors import ConfigurationMessage, PoseEstimate, SensorPlugin, Truth
from sotnav.experiments.vision_sensor import VisionLog
from sotnav.transport.errors import LinkTimeoutError, TransportError
from sotnav.transport.link import Outbox, Subscription, new_sender_id
from sotnav.transport.schema import Envelope, MessageKind, TruthMessage
from sotnav.transport.session import ZenohEndpoints
from walking.timing import LoopTiming, RateTimer


class WallClockExecutor:
    """Runs an executor's ticks no faster than the wall clock (tick k at t0 + k·dt / factor).

    Args:
        inner: The executor (reference-level or full stack).
        dt_s: Control period [s].
        real_time_factor: 1 paces at real time; 2 runs twice as fast [-].
        clock: Monotonic clock [s].
        sleep: Sleep function [s].
    """

    def __init__(
        self,
        inner,
        dt_s: float,
        real_time_factor: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not dt_s > 0 or not real_time_factor > 0:
            raise TransportError(
                f"WallClockExecutor needs dt_s > 0 and real_time_factor > 0, got {dt_s}, "
                f"{real_time_factor}"
            )
        self.inner = inner
        self.period_s = float(dt_s) / float(real_time_factor)
        self.clock = clock
        self.sleep = sleep
        self.ticks = 0
        self.late_ticks = 0
        self.max_late_s = 0.0
        self.start_wall_s: float | None = None

    @property
    def robot(self):
        """The inner executor's robot (None for the reference-level executor)."""
        return self.inner.robot

    @property
    def failed_ticks(self) -> int:
        """Stack failures of the inner executor."""
        return int(getattr(self.inner, "failed_ticks", 0))

    @property
    def tick_s(self) -> list[float]:
        """Per-tick compute time of the inner executor, when it measures it [s]."""
        return list(getattr(self.inner, "tick_s", []))

    def start(self, references) -> None:
        """Start the inner executor; the clock starts at the first tick."""
        self.inner.start(references)
        self.start_wall_s = None
        self.ticks = 0

    def believe(self, transform_odom_to_world) -> None:
        """Hand the controller's belief (4, 4) to the inner executor."""
        self.inner.believe(transform_odom_to_world)

    def step(self, references, index: int):
        """Wait for the tick's wall time (never when late), then run the inner step."""
        now = self.clock()
        if self.start_wall_s is None:
            self.start_wall_s = now
        target = self.start_wall_s + self.ticks * self.period_s
        if now < target:
            self.sleep(target - now)
        else:
            late = now - target
            if late > self.period_s:
                self.late_ticks += 1
            self.max_late_s = max(self.max_late_s, late)
        self.ticks += 1
        return self.inner.step(references, index)


@dataclass
class BridgeCounters:
    """What the controller's bridge did.

    Attributes:
        configurations_posted: Configuration messages handed to the publisher.
        truths_posted: Truth messages handed to the publisher.
        estimates_accepted: Estimates handed to the sensor bus.
        rejected_future: Estimates captured after the controller's newest tick.
        rejected_stale: Estimates captured before the controller's history.
        rejected_unknown_stamp: Capture times that are not a stamp this controller published.
        inbox_overflow: Estimates dropped because the inbox was full.
        silences: Times the localizer went silent.
        recoveries: Times it came back.
        localizer_connected: Liveliness tokens of ready localizers seen appearing.
        localizer_disconnected: Liveliness tokens seen disappearing.
    """

    configurations_posted: int = 0
    truths_posted: int = 0
    estimates_accepted: int = 0
    rejected_future: int = 0
    rejected_stale: int = 0
    rejected_unknown_stamp: int = 0
    inbox_overflow: int = 0
    silences: int = 0
    recoveries: int = 0
    localizer_connected: int = 0
    localizer_disconnected: int = 0


@dataclass(frozen=True)
class LinkEvent:
    """A change of the link's state.

    Attributes:
        time_s: Controller time [s].
        kind: "first_estimate", "silent", "back", "connected" or "disconnected".
        text: The message logged.
    """

    time_s: float
    kind: str
    text: str


@dataclass
class _Published:
    truth: TruthMessage
    wall_s: float


class RemoteSensorBridge(SensorPlugin):
    """The remote localizer as a sensor plugin of the controller, over zenoh.

    Args:
        session: An open zenoh session.
        endpoints: Topics (and where the session was opened).
        frames: Frames whose truth is published ("camera" needs the full-stack executor).
        timing: The loop's rates: the configuration and truth streams, the controller's pose
            history (older estimates are stale), the latency budget (frames whose reported
            compute time exceeds it are ``over_budget``).
        control_rate_hz: The control rate; ``capture`` is called at every tick [Hz] (default:
            ``timing.control_rate_hz``).
        silence_timeout_s: No estimate for this long means the localizer is silent [s].
        log: Where the link's state changes are reported.
        clock: Monotonic clock [s].
    """

    def __init__(
        self,
        session,
        endpoints: ZenohEndpoints,
        frames: Sequence[str] = ("camera", "left_ankle"),
        timing: LoopTiming | None = None,
        control_rate_hz: float | None = None,
        silence_timeout_s: float = 0.5,
        log: Callable[[str], None] = print,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not silence_timeout_s > 0:
            raise TransportError(f"silence_timeout_s={silence_timeout_s} must be > 0 [s]")
        timing = timing or LoopTiming()
        self.name = "remote"
        self.rate_hz = float(control_rate_hz or timing.control_rate_hz)
        self.endpoints = endpoints
        self.truth_frames = tuple(frames)
        self.history_s = float(timing.history_s)
        self.silence_timeout_s = float(silence_timeout_s)
        self.latency_budget_s = timing.latency_budget_s
        self.say = log
        self.clock = clock
        self.counters = BridgeCounters()
        self.events: list[LinkEvent] = []
        self.log = VisionLog()
        self.over_budget = 0
        self.latency_s: list[float] = []
        self.wall_latency_s: list[float] = []
        self.used: list[tuple[float, float]] = []  # (use time, capture time) [s]
        sender = new_sender_id()
        self._configuration_out = Outbox(session, endpoints.configuration_key, sender, log=log)
        self._truth_out = Outbox(session, endpoints.truth_key, sender, log=log)
        self._inbox: collections.deque[tuple[Envelope, float]] = collections.deque()
        self._inbox_lock = threading.Lock()
        self._ready: collections.deque[tuple[PoseEstimate, np.ndarray | None]] = collections.deque()
        self._first_tick_wall: float | None = None
        self._published: collections.OrderedDict[int, _Published] = collections.OrderedDict()
        self._timer = RateTimer(timing.configuration_rate_hz, "configuration stream")
        self._configuration: ConfigurationMessage | None = None
        self._state = "waiting"
        self._last_estimate_wall: float | None = None
        self._silent_since_wall: float | None = None
        self._alive = threading.Event()
        self._time_s = 0.0
        self._dt_s = 1.0 / self.rate_hz
        self.estimates = Subscription(
            session, endpoints.estimate_key, MessageKind.ESTIMATE, self._on_estimate, log
        )
        self._liveliness = session.liveliness().declare_subscriber(
            endpoints.alive_key, self._on_liveliness, history=True
        )
        # the localizer waits for this token and stops when it is gone (the run is over)
        self._token = session.liveliness().declare_token(endpoints.controller_token_key(sender))

    # ------------------------------------------------------------------ zenoh threads

    def _on_estimate(self, envelope: Envelope) -> None:
        with self._inbox_lock:
            if len(self._inbox) >= 256:
                self._inbox.popleft()
                self.counters.inbox_overflow += 1
            self._inbox.append((envelope, self.clock()))

    def _on_liveliness(self, sample) -> None:
        import zenoh

        if sample.kind == zenoh.SampleKind.PUT:
            self.counters.localizer_connected += 1
            self._alive.set()
            self._event("connected", f"localizer {sample.key_expr} is up")
        else:
            self.counters.localizer_disconnected += 1
            self._alive.clear()
            self._event("disconnected", f"localizer {sample.key_expr} is gone")

    # ------------------------------------------------------------------ control thread

    def _event(self, kind: str, text: str) -> None:
        self.events.append(LinkEvent(self._time_s, kind, text))
        self.say(f"controller t={self._time_s:6.2f} s: {text}")

    def wait_for_localizer(self, timeout_s: float) -> None:
        """Block (before the walk) until a localizer declared itself ready.

        Raises:
            LinkTimeoutError: If none did within ``timeout_s`` [s].
        """
        if not self._alive.wait(timeout_s):
            raise LinkTimeoutError(
                f"no localizer became ready on {self.endpoints.alive_key} within {timeout_s:.0f} "
                "s; start `sotnav node localizer` with --connect to this controller's --listen "
                "endpoint (same --prefix)"
            )

    def on_configuration(self, message: ConfigurationMessage) -> None:
        """Keep the configuration the bus streams (published with the truth in ``capture``)."""
        self._configuration = message

    def _publish(self, truth: Truth) -> None:
        time_s = truth.time_s
        configuration = self._configuration
        if configuration is not None and abs(configuration.stamp_s - time_s) < 1e-9:
            self._configuration_out.post(configuration)
            self.counters.configurations_posted += 1
        # a frame the plant cannot give (no camera without a joint configuration) is absent
        transforms = {f: np.asarray(pose, dtype=float) for f, pose in truth.transforms.items()}
        if not transforms:
            return
        velocities = {f: np.asarray(v, dtype=float) for f, v in truth.velocities.items()}
        truth = TruthMessage(time_s, transforms, velocities)
        self._truth_out.post(truth)
        self.counters.truths_posted += 1
        self._published[round(time_s / self._dt_s)] = _Published(truth, self.clock())
        oldest = round((time_s - self.history_s) / self._dt_s)
        while self._published and next(iter(self._published)) < oldest:
            self._published.popitem(last=False)

    def _admit(self, envelope: Envelope, arrival_wall_s: float, time_s: float) -> None:
        estimate = envelope.message
        if not isinstance(estimate, PoseEstimate):  # the subscription decodes ESTIMATE only
            return
        capture = estimate.capture_time_s
        if capture > time_s + 1e-9:
            self.counters.rejected_future += 1
            return
        if capture < time_s - self.history_s + 2 * self._dt_s:
            self.counters.rejected_stale += 1
            return
        index = round(capture / self._dt_s)
        published = self._published.get(index)
        if published is None or abs(published.truth.stamp_s - capture) > 1e-9:
            self.counters.rejected_unknown_stamp += 1
            return
        self._last_estimate_wall = arrival_wall_s
        if self._state == "waiting":
            self._event("first_estimate", f"first estimate from {estimate.source!r}")
        elif self._state == "silent":
            self.counters.recoveries += 1
            gone = arrival_wall_s - (self._silent_since_wall or arrival_wall_s)
            self._event(
                "back",
                f"localizer back after {gone:.2f} s of silence: correcting from its estimates "
                "again",
            )
        self._state = "alive"
        truth = published.truth.transforms.get(estimate.frame)
        if truth is None and estimate.frame == "left_camera":
            truth = published.truth.transforms.get("camera")
        self._ready.append((estimate, truth))
        self.wall_latency_s.append(self.clock() - published.wall_s)

    def _log_frame(self, estimate: PoseEstimate, truth: np.ndarray, latency_s: float) -> None:
        compute = float(estimate.info.get("compute_s", estimate.latency_s))
        if self.latency_budget_s is not None and compute > self.latency_budget_s:
            self.over_budget += 1
        log = self.log
        log.record(estimate, truth)
        log.compute_s.append(compute)
        log.render_s.append(float(estimate.info.get("render_s", 0.0)))
        log.latency_s.append(latency_s)

    def _check_silence(self) -> None:
        if self._state == "silent":
            return
        now = self.clock()
        last = self._last_estimate_wall
        if last is None:
            last = self._first_tick_wall if self._first_tick_wall is not None else now
        if now - last > self.silence_timeout_s:
            self._state = "silent"
            self._silent_since_wall = last
            self.counters.silences += 1
            self._event(
                "silent",
                f"localizer silent for {now - last:.2f} s: walking without vision corrections "
                "(on the last estimate and the drift prediction)",
            )

    def capture(self, truth: Truth) -> PoseEstimate | None:
        """Publish when due, drain the inbox, hand one estimate to the bus; never waits."""
        time_s = truth.time_s
        if self._first_tick_wall is None:
            self._first_tick_wall = self.clock()
        self._time_s = float(time_s)
        if self._timer.due(time_s):
            self._publish(truth)
        with self._inbox_lock:
            arrived = list(self._inbox)
            self._inbox.clear()
        for envelope, arrival in arrived:
            self._admit(envelope, arrival, time_s)
        self._check_silence()
        if not self._ready:
            return None
        estimate, truth = self._ready.popleft()
        latency = max(float(time_s) - estimate.capture_time_s, 0.0)
        self.latency_s.append(latency)
        self.used.append((float(time_s), estimate.capture_time_s))
        self.counters.estimates_accepted += 1
        if truth is not None:
            self._log_frame(estimate, truth, latency)
        return replace(
            estimate, latency_s=latency, info=dict(estimate.info, link_latency_s=latency)
        )

    # ------------------------------------------------------------------ report

    def stats(self) -> dict[str, Any]:
        """Counters and latency figures of the link (JSON-ready)."""
        latency = np.asarray(self.latency_s)
        wall = np.asarray(self.wall_latency_s)

        def percentile(values: np.ndarray, q: float) -> float | None:
            return float(np.percentile(values, q) * 1e3) if values.size else None

        return {
            "endpoints": {
                "listen": list(self.endpoints.listen),
                "connect": list(self.endpoints.connect),
                "prefix": self.endpoints.prefix,
            },
            "controller": vars(self.counters).copy(),
            "configuration_publisher": vars(self._configuration_out.counters).copy(),
            "truth_publisher": vars(self._truth_out.counters).copy(),
            "estimate_subscription": self.estimates.counters.as_dict(),
            "latency_capture_to_use_ms": {
                "median": percentile(latency, 50),
                "p90": percentile(latency, 90),
                "max": float(latency.max() * 1e3) if latency.size else None,
            },
            "latency_wall_publish_to_admit_ms": {
                "median": percentile(wall, 50),
                "p90": percentile(wall, 90),
            },
            "events": [vars(e) for e in self.events],
        }

    def close(self) -> None:
        """Flush and stop the publishers and the subscriptions; withdraw the liveliness token."""
        self._configuration_out.close()
        self._truth_out.close()
        self.estimates.close()
        with contextlib.suppress(Exception):
            self._liveliness.undeclare()
        with contextlib.suppress(Exception):
            self._token.undeclare()
