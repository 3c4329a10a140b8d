"""Times Open3D on what vantage's fusion does to one frame (docs/benchmarks.md).

For each PCD written by `vantage render --object NAME --out NAME.pcd` (an
organised 640x480 camera-frame cloud with its camera pose as VIEWPOINT):
the world transform, the workspace crop, a 7.5 mm voxel grid and a RANSAC
table plane (100 hypotheses, 5 mm band), on one thread. Unprojecting the
depth image, which vantage's figure includes, is left out here (the PCD
already holds the points), and so are the unexplored region and normals.

    pip install open3d numpy
    python3 python/examples/open3d_fusion_bench.py /tmp/o3/*.pcd
"""

import statistics
import sys
import time

import numpy as np
import open3d as o3d


def viewpoint(path):
    """The PCD's VIEWPOINT (tx ty tz qw qx qy qz) as a 4x4 camera-to-world matrix."""
    with open(path, "rb") as f:
        for line in f:
            if line.startswith(b"VIEWPOINT"):
                tx, ty, tz, qw, qx, qy, qz = map(float, line.split()[1:8])
                break
        else:
            raise SystemExit(f"{path}: no VIEWPOINT line")
    m = np.eye(4)
    m[:3, :3] = o3d.geometry.get_rotation_matrix_from_quaternion([qw, qx, qy, qz])
    m[:3, 3] = [tx, ty, tz]
    return m


def fuse(points, pose):
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.transform(pose)
    crop = o3d.geometry.AxisAlignedBoundingBox([-0.2, -0.2, -0.1], [0.2, 0.2, 0.5])
    cloud = cloud.crop(crop).voxel_down_sample(0.0075)
    cloud.segment_plane(distance_threshold=0.005, ransac_n=3, num_iterations=100)
    return cloud


def main(paths):
    o3d.utility.random.seed(0)
    times = []
    for path in paths:
        raw = np.asarray(o3d.io.read_point_cloud(path, remove_nan_points=True).points)
        pose = viewpoint(path)
        for _ in range(40):
            start = time.perf_counter()
            fuse(raw, pose)
            times.append((time.perf_counter() - start) * 1e3)
    times.sort()
    p99 = times[min(len(times) - 1, int(0.99 * len(times)))]
    print(f"open3d {o3d.__version__}: {len(times)} frames, p50 {statistics.median(times):.2f} ms, p99 {p99:.2f} ms")


if __name__ == "__main__":
    main(sys.argv[1:])
