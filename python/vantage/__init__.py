"""vantage in Python: ctypes mirrors of the messages (generated from the
Rust schemas), an actor helper that speaks the launcher's protocol, and the
learned policy in numpy. See docs/python.md."""

from . import messages
from .actor import (
    CLOUD,
    DEFAULT,
    SMALL,
    Actor,
    ActorError,
    Rejected,
    TopicOptions,
    check_layouts,
    finite,
    line,
    main,
    monotonic_ns,
    run_id_number,
    stamp,
)

__all__ = [
    "CLOUD",
    "DEFAULT",
    "SMALL",
    "Actor",
    "ActorError",
    "Rejected",
    "TopicOptions",
    "check_layouts",
    "finite",
    "line",
    "main",
    "messages",
    "monotonic_ns",
    "run_id_number",
    "stamp",
]
