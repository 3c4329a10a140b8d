"""Reads point clouds in place as numpy arrays: no copy, the array's memory
is the shared-memory sample the sender wrote.

    cloud_view.py                 the sensor's `frame` topic of a closed loop:
                                  one line per depth image (pixels, returns,
                                  the returns' centroid as points)
    cloud_view.py --bench         the receiving end of `vantage bench python`:
                                  clouds of the IPC benchmark, each checked
                                  against its test pattern, answered with a
                                  receipt

Every array is checked to start at the sample's payload address and not to
own its data; a copy anywhere would fail that check.
"""

import argparse
import ctypes
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import iceoryx2 as iox2  # noqa: E402
import numpy as np  # noqa: E402

import vantage  # noqa: E402
from vantage import messages as m  # noqa: E402

# src/bench/ipc.rs: the benchmark's topics and their queue sizes.
BENCH_CLOUD = "bench/cloud"
BENCH_RECEIPT = "bench/receipt"
BENCH_TOPIC = vantage.TopicOptions(2, 0, 1, 1)
# The sequence number that ends the benchmark.
END = 2**64 - 1


def in_place(sample, n: int, width: int) -> np.ndarray:
    """The sample's first n * width float32 numbers as an (n, width) array
    over shared memory, valid while the sample is held.

    iceoryx2 0.10's Python `Slice.len()` counts bytes, not elements, so the
    element count comes from the sample's header, checked against it.
    """
    payload_bytes = sample.payload().len()
    if n * width * ctypes.sizeof(ctypes.c_float) > payload_bytes:
        raise vantage.Rejected(f"{n} elements do not fit the sample's {payload_bytes} bytes")
    if n == 0:
        return np.empty((0, width), dtype=np.float32)
    address = sample.payload_ptr
    numbers = ctypes.cast(address, ctypes.POINTER(ctypes.c_float))
    view = np.ctypeslib.as_array(numbers, shape=(n, width))
    if view.ctypes.data != address or view.flags.owndata:
        raise vantage.ActorError("the numpy view is not over the sample's memory: a copy was made")
    return view


def points_view(sample) -> np.ndarray:
    """The sample's points as an (n, 3) float32 array over shared memory."""
    return in_place(sample, sample.header.number_of_elements, 3)


def depth_view(sample, header) -> np.ndarray:
    """A `frame`'s depths as a (height, width) float32 array over shared
    memory, metres, 0 where there is no return."""
    n = sample.header.number_of_elements
    if n != header.pixel_count or n != header.width * header.height:
        raise vantage.Rejected(
            f"header says {header.width}x{header.height} ({header.pixel_count}) pixels, "
            f"the payload holds {n}"
        )
    # The bounds Rust's frame check holds (vantage_schemas::MIN_FOCAL_PX).
    for name in ("fx", "fy"):
        f = getattr(header, name)
        if not 0.01 <= f <= 1.0e6:
            raise vantage.Rejected(f"field `{name}` = {f} is outside [0.01, 1000000]")
    if not 0.0 < header.min_range_m < header.max_range_m:
        raise vantage.Rejected(
            f"range [{header.min_range_m}, {header.max_range_m}] m: "
            "must satisfy 0 < min_range_m < max_range_m"
        )
    return in_place(sample, n, 1).reshape(header.height, header.width)


def camera_points(depth: np.ndarray, header) -> np.ndarray:
    """The returns of a depth image as (k, 3) camera-frame points: pixel
    (u, v) at depth d is ((u + 0.5 - cx) / fx * d, (v + 0.5 - cy) / fy * d, d),
    in float32 as the sensor's renderer computes its rays."""
    v, u = np.nonzero(depth > 0)
    d = depth[v, u]
    f32 = np.float32
    x = (u.astype(f32) + f32(0.5) - f32(header.cx)) / f32(header.fx) * d
    y = (v.astype(f32) + f32(0.5) - f32(header.cy)) / f32(header.fy) * d
    return np.stack([x, y, d], axis=1)


def pattern(sequence: int, n: int) -> np.ndarray:
    """`vantage_schemas::pattern_point` for i in 0..n, in float32 as Rust computes it."""
    i = np.arange(n, dtype=np.float32)
    out = np.empty((n, 3), dtype=np.float32)
    out[:, 0] = i * np.float32(1e-4)
    out[:, 1] = np.float32(sequence % 1000) * np.float32(1e-3)
    out[:, 2] = -i * np.float32(2e-4)
    return out


def serve_frames(actor: vantage.Actor) -> None:
    def on_frame(sample) -> None:
        header = sample.user_header().contents
        depth = depth_view(sample, header)
        if not np.isfinite(depth).all() or (depth < 0).any():
            raise vantage.Rejected("a depth is negative or not finite")
        returns = camera_points(depth, header)
        centre = returns.mean(axis=0) if returns.size else np.zeros(3)
        tag = header.tag
        actor.say(
            f"episode {tag.episode} cycle {tag.cycle}: {depth.size} depths in place at "
            f"{depth.ctypes.data:#x}, {returns.shape[0]} returns, centroid "
            f"({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f}) m in the camera frame"
        )

    actor.subscribe(
        "frame", iox2.Slice[ctypes.c_float], on_frame, options=vantage.CLOUD, header=m.FrameHeader
    )
    actor.run_loop()


def serve_bench(actor: vantage.Actor) -> None:
    receipts = actor.publish(BENCH_RECEIPT, m.CloudReceipt, options=BENCH_TOPIC)

    def on_cloud(sample) -> None:
        header = sample.user_header().contents
        if header.sequence == END:
            actor.stop()
            return
        points = points_view(sample)
        received = vantage.monotonic_ns()
        # Reads every point: the receiver proves it saw the whole cloud.
        valid = points.shape[0] == header.point_count and np.array_equal(
            points, pattern(header.sequence, points.shape[0])
        )
        receipt = m.CloudReceipt()
        receipt.run = header.run
        receipt.sequence = header.sequence
        receipt.points = points.shape[0]
        receipt.latency_ns = max(0, received - header.capture_time_ns)
        receipt.read_ns = vantage.monotonic_ns() - received
        receipt.receiver_pid = os.getpid()
        receipt.valid = 1 if valid else 0
        receipts.send(receipt)

    actor.subscribe(BENCH_CLOUD, iox2.Slice[m.Point], on_cloud, options=BENCH_TOPIC, header=m.CloudHeader)
    actor.run_loop()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", action="store_true", help="serve `vantage bench python`")
    args = parser.parse_args()

    def body() -> None:
        actor = vantage.Actor()
        (serve_bench if args.bench else serve_frames)(actor)

    vantage.main(body)
