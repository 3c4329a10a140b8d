"""A vantage actor in Python: the launcher's protocol and typed ports.

The launcher starts an external actor with its run, name and parameters in
the environment (``VANTAGE_RUN``, ``VANTAGE_ACTOR``, ``VANTAGE_PARAMS``, and
``VANTAGE_IOX_PREFIX`` / ``VANTAGE_IOX_ROOT`` for the shared memory). An actor
opens its ports, says it is ready, then waits on its inputs; it prints a
heartbeat while it lives, and ends cleanly on SIGTERM or SIGINT.

Each topic is two iceoryx2 services of one name, as in ``runtime/src/port.rs``:
publish-subscribe for the data and an event service whose notification wakes
the subscribers. Queue sizes must equal the Rust side's (iceoryx2 refuses an
open that asks for more), so they come from :data:`SMALL` and :data:`CLOUD`.
"""

import ctypes
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass

try:
    import iceoryx2 as iox2
except ImportError as _missing:
    raise SystemExit(
        f"error: {sys.executable} cannot import iceoryx2 ({_missing}): install "
        "python/requirements.txt into it, or set VANTAGE_PYTHON to an interpreter "
        "that has them (docs/python.md)"
    ) from None

from . import messages

READY_LINE = "vantage-actor-ready"
ALIVE_LINE = "vantage-actor-alive"
HEARTBEAT_PERIOD_S = 0.1
# How long one wait lasts before the loop looks at the stop flag again.
WAIT_SLICE = iox2.Duration.from_millis(50)


@dataclass(frozen=True)
class TopicOptions:
    """Queue sizes of a topic; every end must use the same (see topics.rs)."""

    subscriber_buffer: int
    history: int
    max_subscribers: int
    max_publishers: int


# actors/shells/src/topics.rs: small_topic() and cloud_topic().
SMALL = TopicOptions(16, 0, 6, 6)
CLOUD = TopicOptions(2, 0, 6, 6)
# runtime/src/port.rs TopicOptions::default(), the probes' and benches' clouds.
DEFAULT = TopicOptions(4, 0, 4, 2)


class ActorError(Exception):
    """Setting up or running the actor failed; the text says what and where."""


class Rejected(Exception):
    """A received message failed validation: it is logged and dropped."""


def run_id_number(run: str) -> int:
    """A run's numeric id, as ``RunId::as_u64`` computes it (FNV-1a)."""
    h = 0xCBF29CE484222325
    for b in run.encode():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def monotonic_ns() -> int:
    """CLOCK_MONOTONIC in ns: the clock of every stamp (schemas/src/lib.rs)."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def stamp(tag: messages.Tag, stage: int) -> None:
    """Stamps ``stage`` (a ``messages.STAGE_*``) as finished now."""
    tag.stamps_ns[stage] = monotonic_ns()


def _layout_problems(cls) -> list:
    size, align, fields = cls._layout_
    problems = []
    if ctypes.sizeof(cls) != size or ctypes.alignment(cls) != align:
        problems.append(
            f"{cls.type_name()}: ctypes gives {ctypes.sizeof(cls)} bytes, align "
            f"{ctypes.alignment(cls)}; Rust has {size} bytes, align {align}"
        )
    for name, offset, fsize in fields:
        d = getattr(cls, name, None)
        if d is None or (d.offset, d.size) != (offset, fsize):
            got = "missing" if d is None else f"at {d.offset}, {d.size} bytes"
            problems.append(
                f"{cls.type_name()}.{name}: {got}; Rust has it at {offset}, {fsize} bytes"
            )
    return problems


def check_layouts(classes=messages.MESSAGES) -> None:
    """Raises ActorError unless ctypes lays out every mirror as Rust does."""
    problems = [p for cls in classes for p in _layout_problems(cls)]
    if problems:
        raise ActorError("message layouts differ from Rust's: " + "; ".join(problems))


def _env(name: str) -> str:
    value = os.environ.get(name, "")
    if not value:
        raise ActorError(
            f"environment variable {name} is not set: run this actor from a "
            "descriptor (kind = \"external\") with `vantage run` or `vantage launch`"
        )
    return value


def _config(prefix: str, root: str):
    # Only errors, as the Rust side (VANTAGE_IOX_LOG brings the rest back):
    # vantage sets everything iceoryx2 would read from a config file.
    levels = {"trace": "Trace", "debug": "Debug", "info": "Info", "warn": "Warn"}
    level = levels.get(os.environ.get("VANTAGE_IOX_LOG", ""), "Error")
    iox2.set_log_level(getattr(iox2.LogLevel, level))
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(prefix)
    config.global_cfg.root_path = iox2.Path.new(root.rstrip("/") + "/")
    return config


def _default_prefix() -> str:
    return os.environ.get("VANTAGE_IOX_PREFIX") or f"vantage_u{os.geteuid()}_"


def _default_root() -> str:
    if os.environ.get("VANTAGE_IOX_ROOT"):
        return os.environ["VANTAGE_IOX_ROOT"]
    if os.environ.get("XDG_RUNTIME_DIR"):
        return os.path.join(os.environ["XDG_RUNTIME_DIR"], "vantage-iceoryx2")
    return f"/tmp/vantage-u{os.geteuid()}"


def _type_text(payload, header) -> str:
    text = f"`{iox2.get_type_name(payload)}` ({ctypes.sizeof(payload)} bytes, align {ctypes.alignment(payload)})"
    if header is not None:
        text += f" with header `{header.type_name()}` ({ctypes.sizeof(header)} bytes)"
    return text


class Input:
    """A subscription: its samples, validated, go to ``handler``."""

    def __init__(self, subscriber, listener, topic, handler, validate):
        self.subscriber = subscriber
        self.listener = listener
        self.topic = topic
        self.handler = handler
        self.validate = validate


class Output:
    """A publisher of fixed-size messages with the notifier that wakes readers."""

    def __init__(self, publisher, notifier, topic):
        self._publisher = publisher
        self._notifier = notifier
        self.topic = topic

    def send(self, message) -> None:
        """Copies ``message`` into shared memory, sends it, wakes the readers."""
        self._publisher.send_copy(message)
        self._notifier.notify()


class Actor:
    """One actor process: its node, its ports and its event loop."""

    def __init__(self, run=None, name=None, params=None):
        check_layouts()
        self.run = run or _env("VANTAGE_RUN")
        self.name = name or os.environ.get("VANTAGE_ACTOR") or "python-actor"
        self.params = params if params is not None else self._params_from_env()
        self._config = _config(_default_prefix(), _default_root())
        self._stop = threading.Event()
        self._inputs = []
        try:
            self.node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(self.name))
                .config(self._config)
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except Exception as e:  # iceoryx2 raises its own error classes
            raise ActorError(f"creating node `{self.name}`: {e!r}") from e

    @staticmethod
    def _params_from_env() -> dict:
        text = os.environ.get("VANTAGE_PARAMS", "{}")
        try:
            params = json.loads(text)
        except json.JSONDecodeError as e:
            raise ActorError(
                f"VANTAGE_PARAMS line {e.lineno} column {e.colno}: {e.msg}"
            ) from e
        if not isinstance(params, dict):
            raise ActorError("VANTAGE_PARAMS must be a JSON object of parameters")
        return params

    def say(self, text: str) -> None:
        """One line on stderr, prefixed with the actor's name (as Rust's say)."""
        print(f"[{self.name}] {text}", file=sys.stderr, flush=True)

    def service(self, topic: str) -> str:
        """The full service name of ``topic`` in this run."""
        return f"vantage/{self.run}/{topic}"

    def _pubsub(self, topic, payload, options, header):
        full = self.service(topic)
        try:
            builder = self.node.service_builder(iox2.ServiceName.new(full)).publish_subscribe(
                payload
            )
            if header is not None:
                builder = builder.user_header(header)
            service = (
                builder.subscriber_max_buffer_size(options.subscriber_buffer)
                .history_size(options.history)
                .max_subscribers(options.max_subscribers)
                .max_publishers(options.max_publishers)
                .open_or_create()
            )
        except Exception as e:
            why = repr(e)
            if "IncompatibleTypes" in why:
                raise ActorError(
                    f"topic `{full}`: refused this actor's {_type_text(payload, header)}: "
                    "the dataflow carries another layout under this topic (a different "
                    "type name, version, size or alignment); use the messages of "
                    "python/vantage/messages.py as generated from the Rust schemas"
                ) from e
            raise ActorError(f"opening topic `{full}`: {why}") from e
        event = self._event(full)
        return full, service, event

    def _event(self, full):
        try:
            return self.node.service_builder(iox2.ServiceName.new(full)).event().open_or_create()
        except Exception as e:
            raise ActorError(f"opening event service `{full}`: {e!r}") from e

    def subscribe(self, topic, payload, handler, options=SMALL, header=None, validate=None):
        """Calls ``handler(sample)`` for each sample of ``topic`` that passes
        ``validate(sample)`` (which raises :class:`Rejected`)."""
        full, service, event = self._pubsub(topic, payload, options, header)
        try:
            subscriber = service.subscriber_builder().create()
            listener = event.listener_builder().create()
        except Exception as e:
            raise ActorError(f"creating a subscriber on `{full}`: {e!r}") from e
        self._inputs.append(Input(subscriber, listener, full, handler, validate))

    def publish(self, topic, payload, options=SMALL) -> Output:
        """A publisher of fixed-size ``payload`` messages on ``topic``."""
        full, service, event = self._pubsub(topic, payload, options, None)
        try:
            publisher = service.publisher_builder().create()
            notifier = event.notifier_builder().create()
        except Exception as e:
            raise ActorError(f"creating a publisher on `{full}`: {e!r}") from e
        return Output(publisher, notifier, full)

    def stop(self) -> None:
        """Ends the loop after the messages already waiting (any thread)."""
        self._stop.set()

    def run_loop(self) -> None:
        """Says ready, then serves the inputs until SIGTERM or SIGINT."""
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: self._stop.set())
        waitset = (
            iox2.WaitSetBuilder.new()
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        guards = [waitset.attach_notification(i.listener) for i in self._inputs]
        announce_ready()
        # Samples may have arrived while the ports were set up.
        for i in self._inputs:
            self._drain(i)
        while not self._stop.is_set():
            woken, _ = waitset.wait_and_process_with_timeout(WAIT_SLICE)
            for attachment in woken:
                for guard, i in zip(guards, self._inputs):
                    if attachment.has_event_from(guard):
                        i.listener.try_wait()
                        self._drain(i)
        # Told to stop: what already arrived is handled first.
        for i in self._inputs:
            self._drain(i)

    def _drain(self, i: Input) -> None:
        while True:
            sample = i.subscriber.receive()
            if sample is None:
                return
            try:
                if i.validate is not None:
                    i.validate(sample)
                i.handler(sample)
            except Rejected as e:
                self.say(f"{i.topic}: rejected: {e}")


def line(text: str) -> None:
    """Writes one whole line to stdout in one write and flushes it.

    The heartbeat thread writes to stdout too; print() writes its text and
    its newline separately, so a heartbeat can land between them and both
    lines come out broken. An actor that prints to stdout uses this."""
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def announce_ready() -> None:
    """Prints the ready line, then a heartbeat every 100 ms on a thread of its own."""
    line(READY_LINE)

    def beat():
        try:
            while True:
                line(ALIVE_LINE)
                threading.Event().wait(HEARTBEAT_PERIOD_S)
        except (BrokenPipeError, OSError):
            pass  # the launcher is gone

    threading.Thread(target=beat, daemon=True).start()


def finite(name: str, values) -> None:
    """Raises Rejected naming the first value that is not finite."""
    for k, v in enumerate(values):
        if not math.isfinite(v):
            raise Rejected(f"{name}[{k}] is {v}, not a finite number")


def main(body) -> None:
    """Runs ``body()`` and turns an ActorError into one clear line and exit 2."""
    try:
        body()
    except ActorError as e:
        print(f"error: {e}", file=sys.stderr, flush=True)
        sys.exit(2)
