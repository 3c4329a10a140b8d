"""Test helper (not a test module): receives one cloud on TOPIC of the run in
VANTAGE_RUN, views it in place with numpy, and prints one JSON line: the
point count, whether every point equals the pattern, the array's address
and the file the address is mapped from (/proc/self/maps)."""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples"))

import iceoryx2 as iox2  # noqa: E402
import numpy as np  # noqa: E402

import vantage  # noqa: E402
from cloud_view import pattern, points_view  # noqa: E402
from vantage import messages as m  # noqa: E402


def mapping_of(address: int) -> str:
    with open("/proc/self/maps", encoding="utf-8") as f:
        for line in f:
            parts = line.split()
            lo, hi = (int(x, 16) for x in parts[0].split("-"))
            if lo <= address < hi:
                return parts[5] if len(parts) > 5 else "(anonymous)"
    return "(unmapped)"


def main() -> None:
    actor = vantage.Actor()
    seen = {}

    def on_cloud(sample):
        header = sample.user_header().contents
        view = points_view(sample)
        seen.update(
            points=int(view.shape[0]),
            sequence=int(header.sequence),
            equal=bool(np.array_equal(view, pattern(header.sequence, view.shape[0]))),
            owndata=bool(view.flags.owndata),
            same_address=view.ctypes.data == sample.payload_ptr,
            mapping=mapping_of(view.ctypes.data),
        )
        actor.stop()

    actor.subscribe(sys.argv[1], iox2.Slice[m.Point], on_cloud, options=vantage.DEFAULT, header=m.CloudHeader)
    actor.run_loop()
    vantage.line(json.dumps(seen))  # one write: the heartbeat thread writes to stdout too


if __name__ == "__main__":
    vantage.main(main)
