"""Test helper (not a test module): a policy whose StateMsg has one value
too few under the real type name; opening `state` must be refused."""

import ctypes
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import vantage  # noqa: E402
from vantage import messages as m  # noqa: E402


class StateMsg(ctypes.Structure):
    _fields_ = [
        ("tag", m.Tag),
        ("len", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("values", ctypes.c_float * (m.STATE_CAPACITY - 2)),
    ]

    @staticmethod
    def type_name() -> str:
        return "vantage.StateMsg.v2"


def main() -> None:
    actor = vantage.Actor()
    actor.subscribe("state", StateMsg, lambda sample: None)
    actor.run_loop()


if __name__ == "__main__":
    vantage.main(main)
