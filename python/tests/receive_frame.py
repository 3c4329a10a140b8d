"""Test helper (not a test module): receives one depth image on TOPIC of the
run in VANTAGE_RUN with `cloud_view`'s helpers, and prints one JSON line: the
image's shape, whether its array is the sample's memory, and the points of
its returns as `camera_points` computes them."""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples"))

import ctypes  # noqa: E402

import iceoryx2 as iox2  # noqa: E402

import vantage  # noqa: E402
from cloud_view import camera_points, depth_view  # noqa: E402
from vantage import messages as m  # noqa: E402


def main() -> None:
    actor = vantage.Actor()
    seen = {}

    def on_frame(sample):
        header = sample.user_header().contents
        depth = depth_view(sample, header)
        points = camera_points(depth, header)
        seen.update(
            shape=list(depth.shape),
            same_address=depth.ctypes.data == sample.payload_ptr,
            owndata=bool(depth.flags.owndata),
            points=[[float(c) for c in p] for p in points],
        )
        actor.stop()

    actor.subscribe(sys.argv[1], iox2.Slice[ctypes.c_float], on_frame, options=vantage.DEFAULT, header=m.FrameHeader)
    actor.run_loop()
    vantage.line(json.dumps(seen))  # one write: the heartbeat thread writes to stdout too


if __name__ == "__main__":
    vantage.main(main)
