"""ctypes mirrors of vantage's messages.

Generated from the compiled Rust types by `schemas/src/python_mirror.rs`
(run `VANTAGE_BLESS=1 cargo test -p vantage-schemas layout` after a
change); do not edit. docs/schemas.md gives each field's meaning and unit.
"""

# ruff: noqa: D101, D102

import ctypes

MAX_STAGES = 12
STATE_LEN = 52
STATE_CAPACITY = 60
MAX_PLANS = 8
TEXT_BYTES = 124

# Stage indices into `Tag.stamps_ns`.
STAGE_REQUEST = 0
STAGE_MOTION = 1
STAGE_CAPTURE = 2
STAGE_SENSOR = 3
STAGE_FUSION = 4
STAGE_GRASP = 5
STAGE_ENCODER = 6
STAGE_POLICY = 7

# Direction names by index (`DirectionReport.direction`).
DIRECTIONS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")


class Tag(ctypes.Structure):
    """`vantage.Tag.v1`: 128 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("run", ctypes.c_uint64),
        ("episode", ctypes.c_uint32),
        ("cycle", ctypes.c_uint32),
        ("attempt", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("seed", ctypes.c_uint64),
        ("stamps_ns", (ctypes.c_uint64 * MAX_STAGES)),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (128, 8, (
        ("run", 0, 8),
        ("episode", 8, 4),
        ("cycle", 12, 4),
        ("attempt", 16, 4),
        ("_pad", 20, 4),
        ("seed", 24, 8),
        ("stamps_ns", 32, 96),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.Tag.v1"


class StateMsg(ctypes.Structure):
    """`vantage.StateMsg.v2`: 376 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("len", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("values", (ctypes.c_float * STATE_CAPACITY)),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (376, 8, (
        ("tag", 0, 128),
        ("len", 128, 4),
        ("_pad", 132, 4),
        ("values", 136, 240),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.StateMsg.v2"


class DirectionReport(ctypes.Structure):
    """`vantage.DirectionReport.v1`: 136 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("direction", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (136, 8, (
        ("tag", 0, 128),
        ("direction", 128, 4),
        ("_pad", 132, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.DirectionReport.v1"


class Notice(ctypes.Structure):
    """`vantage.Notice.v1`: 136 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("reason", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (136, 8, (
        ("tag", 0, 128),
        ("reason", 128, 4),
        ("_pad", 132, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.Notice.v1"


class ArmState(ctypes.Structure):
    """`vantage.ArmState.v1`: 176 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("q", (ctypes.c_double * 6)),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (176, 8, (
        ("tag", 0, 128),
        ("q", 128, 48),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.ArmState.v1"


class Probe(ctypes.Structure):
    """`vantage.Probe.v1`: 136 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("stage", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (136, 8, (
        ("tag", 0, 128),
        ("stage", 128, 4),
        ("_pad", 132, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.Probe.v1"


class Text(ctypes.Structure):
    """`vantage.Text.v1`: 128 bytes, align 4 (docs/schemas.md)."""

    _fields_ = [
        ("len", ctypes.c_uint32),
        ("bytes", (ctypes.c_uint8 * TEXT_BYTES)),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (128, 4, (
        ("len", 0, 4),
        ("bytes", 4, 124),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.Text.v1"


class ExecutionReport(ctypes.Structure):
    """`vantage.ExecutionReport.v1`: 416 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("execution", ctypes.c_uint32),
        ("held", ctypes.c_uint32),
        ("failure", ctypes.c_uint32),
        ("moved", ctypes.c_uint32),
        ("stopped", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("lift_m", ctypes.c_double),
        ("reason", Text),
        ("stopped_why", Text),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (416, 8, (
        ("tag", 0, 128),
        ("execution", 128, 4),
        ("held", 132, 4),
        ("failure", 136, 4),
        ("moved", 140, 4),
        ("stopped", 144, 4),
        ("_pad", 148, 4),
        ("lift_m", 152, 8),
        ("reason", 160, 128),
        ("stopped_why", 288, 128),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.ExecutionReport.v1"


class Point(ctypes.Structure):
    """`vantage.Point.v1`: 12 bytes, align 4 (docs/schemas.md)."""

    _fields_ = [
        ("x", ctypes.c_float),
        ("y", ctypes.c_float),
        ("z", ctypes.c_float),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (12, 4, (
        ("x", 0, 4),
        ("y", 4, 4),
        ("z", 8, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.Point.v1"


class Pose(ctypes.Structure):
    """`vantage.Pose.v1`: 56 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("position_m", (ctypes.c_double * 3)),
        ("orientation_xyzw", (ctypes.c_double * 4)),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (56, 8, (
        ("position_m", 0, 24),
        ("orientation_xyzw", 24, 32),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.Pose.v1"


class CloudHeader(ctypes.Structure):
    """`vantage.CloudHeader.v1`: 104 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("run", ctypes.c_uint64),
        ("episode", ctypes.c_uint32),
        ("cycle", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("capture_time_ns", ctypes.c_uint64),
        ("camera_pose", Pose),
        ("width", ctypes.c_uint32),
        ("height", ctypes.c_uint32),
        ("point_count", ctypes.c_uint32),
        ("organized", ctypes.c_uint32),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (104, 8, (
        ("run", 0, 8),
        ("episode", 8, 4),
        ("cycle", 12, 4),
        ("sequence", 16, 8),
        ("capture_time_ns", 24, 8),
        ("camera_pose", 32, 56),
        ("width", 88, 4),
        ("height", 92, 4),
        ("point_count", 96, 4),
        ("organized", 100, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.CloudHeader.v1"


class CloudReceipt(ctypes.Structure):
    """`vantage.CloudReceipt.v1`: 56 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("run", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("points", ctypes.c_uint64),
        ("checksum", ctypes.c_uint64),
        ("latency_ns", ctypes.c_uint64),
        ("read_ns", ctypes.c_uint64),
        ("receiver_pid", ctypes.c_uint32),
        ("valid", ctypes.c_uint32),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (56, 8, (
        ("run", 0, 8),
        ("sequence", 8, 8),
        ("points", 16, 8),
        ("checksum", 24, 8),
        ("latency_ns", 32, 8),
        ("read_ns", 40, 8),
        ("receiver_pid", 48, 4),
        ("valid", 52, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.CloudReceipt.v1"


class CycleRequest(ctypes.Structure):
    """`vantage.CycleRequest.v2`: 304 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("kind", ctypes.c_uint32),
        ("object_id", ctypes.c_uint32),
        ("initial_theta_rad", ctypes.c_double),
        ("initial_phi_rad", ctypes.c_double),
        ("direction", ctypes.c_uint32),
        ("driven", ctypes.c_uint32),
        ("centre_m", (ctypes.c_double * 3)),
        ("execution", ctypes.c_uint32),
        ("resume", ctypes.c_uint32),
        ("gripper_pose", Pose),
        ("width_m", ctypes.c_double),
        ("resume_q", (ctypes.c_double * 6)),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (304, 8, (
        ("tag", 0, 128),
        ("kind", 128, 4),
        ("object_id", 132, 4),
        ("initial_theta_rad", 136, 8),
        ("initial_phi_rad", 144, 8),
        ("direction", 152, 4),
        ("driven", 156, 4),
        ("centre_m", 160, 24),
        ("execution", 184, 4),
        ("resume", 188, 4),
        ("gripper_pose", 192, 56),
        ("width_m", 248, 8),
        ("resume_q", 256, 48),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.CycleRequest.v2"


class CameraState(ctypes.Structure):
    """`vantage.CameraState.v2`: 304 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("object_id", ctypes.c_uint32),
        ("replaced", ctypes.c_uint32),
        ("object_pose", Pose),
        ("camera_pose", Pose),
        ("view_rad", (ctypes.c_double * 2)),
        ("start_rad", (ctypes.c_double * 2)),
        ("asked", ctypes.c_uint32),
        ("made", ctypes.c_uint32),
        ("move_s", ctypes.c_double),
        ("fresh", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (304, 8, (
        ("tag", 0, 128),
        ("object_id", 128, 4),
        ("replaced", 132, 4),
        ("object_pose", 136, 56),
        ("camera_pose", 192, 56),
        ("view_rad", 248, 16),
        ("start_rad", 264, 16),
        ("asked", 280, 4),
        ("made", 284, 4),
        ("move_s", 288, 8),
        ("fresh", 296, 4),
        ("_pad", 300, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.CameraState.v2"


class FrameHeader(ctypes.Structure):
    """`vantage.FrameHeader.v3`: 472 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("camera", CameraState),
        ("width", ctypes.c_uint32),
        ("height", ctypes.c_uint32),
        ("pixel_count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("fx", ctypes.c_float),
        ("fy", ctypes.c_float),
        ("cx", ctypes.c_float),
        ("cy", ctypes.c_float),
        ("min_range_m", ctypes.c_float),
        ("max_range_m", ctypes.c_float),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (472, 8, (
        ("tag", 0, 128),
        ("camera", 128, 304),
        ("width", 432, 4),
        ("height", 436, 4),
        ("pixel_count", 440, 4),
        ("_pad", 444, 4),
        ("fx", 448, 4),
        ("fy", 452, 4),
        ("cx", 456, 4),
        ("cy", 460, 4),
        ("min_range_m", 464, 4),
        ("max_range_m", 468, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.FrameHeader.v3"


class FusedHeader(ctypes.Structure):
    """`vantage.FusedHeader.v4`: 480 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("camera", CameraState),
        ("plane", (ctypes.c_float * 4)),
        ("first_centroid", (ctypes.c_float * 3)),
        ("frames", ctypes.c_uint32),
        ("object", ctypes.c_uint32),
        ("table", ctypes.c_uint32),
        ("unexplored", ctypes.c_uint32),
        ("voxel_size_m", ctypes.c_float),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (480, 8, (
        ("tag", 0, 128),
        ("camera", 128, 304),
        ("plane", 432, 16),
        ("first_centroid", 448, 12),
        ("frames", 460, 4),
        ("object", 464, 4),
        ("table", 468, 4),
        ("unexplored", 472, 4),
        ("voxel_size_m", 476, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.FusedHeader.v4"


class GraspPlan(ctypes.Structure):
    """`vantage.GraspPlan.v1`: 136 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("gripper_pose", Pose),
        ("contacts_m", ((ctypes.c_double * 3) * 2)),
        ("width_m", ctypes.c_double),
        ("margin", ctypes.c_double),
        ("quality_deg", ctypes.c_double),
        ("checked", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (136, 8, (
        ("gripper_pose", 0, 56),
        ("contacts_m", 56, 48),
        ("width_m", 104, 8),
        ("margin", 112, 8),
        ("quality_deg", 120, 8),
        ("checked", 128, 4),
        ("_pad", 132, 4),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.GraspPlan.v1"


class GraspReport(ctypes.Structure):
    """`vantage.GraspReport.v2`: 1352 bytes, align 8 (docs/schemas.md)."""

    _fields_ = [
        ("tag", Tag),
        ("success", ctypes.c_uint32),
        ("failure", ctypes.c_uint32),
        ("quality_deg", ctypes.c_double),
        ("gripper_pose", Pose),
        ("width_m", ctypes.c_double),
        ("object_points", ctypes.c_uint32),
        ("made", ctypes.c_uint32),
        ("first_centroid", (ctypes.c_double * 3)),
        ("view_rad", (ctypes.c_double * 2)),
        ("plan_count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("plans", (GraspPlan * MAX_PLANS)),
    ]
    # What Rust measured: size, alignment, (field, offset, size).
    _layout_ = (1352, 8, (
        ("tag", 0, 128),
        ("success", 128, 4),
        ("failure", 132, 4),
        ("quality_deg", 136, 8),
        ("gripper_pose", 144, 56),
        ("width_m", 200, 8),
        ("object_points", 208, 4),
        ("made", 212, 4),
        ("first_centroid", 216, 24),
        ("view_rad", 240, 16),
        ("plan_count", 256, 4),
        ("_pad", 260, 4),
        ("plans", 264, 1088),
    ))

    @staticmethod
    def type_name() -> str:
        """The cross-language type name iceoryx2 matches."""
        return "vantage.GraspReport.v2"


MESSAGES = (Tag, CycleRequest, CameraState, FrameHeader, FusedHeader, GraspReport, StateMsg, DirectionReport, Notice, ArmState, Probe, GraspPlan, Text, ExecutionReport, Point, Pose, CloudHeader, CloudReceipt,)
