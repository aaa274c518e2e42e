"""Readers and writers: encoder logs, fixes, robot files, trajectories, the bundled
OptiOdom runs, ROS bags and messages, ros2_control parameters, example data, and the
atomic, no-clobber outputs (I/O layer: the math core never imports it).

Its public face: the names below, re-exported from the modules that define them and
imported on first use (PEP 562), so that optional extras (rosbags) load only when used.
"""

from __future__ import annotations

# what the lazy table resolves to, for type checkers (``X as X``: an explicit re-export)
TYPE_CHECKING = False
if TYPE_CHECKING:
    from odokit.io.example_data import (
        EPOCH_NS as EPOCH_NS,
        ExampleFiles as ExampleFiles,
        FILES as FILES,
        write_example as write_example,
    )
    from odokit.io.fixes import (
        FIX_COLUMNS as FIX_COLUMNS,
        read_fixes as read_fixes,
    )
    from odokit.io.logs import (
        LogColumns as LogColumns,
        iter_log_chunks as iter_log_chunks,
        log_header as log_header,
        read_columns as read_columns,
    )
    from odokit.io.optiodom import (
        OptiOdomRun as OptiOdomRun,
        OptiOdomSet as OptiOdomSet,
        bundled_set_dirs as bundled_set_dirs,
        read_run_csv as read_run_csv,
        read_set as read_set,
    )
    from odokit.io.outputs import (
        CSV_HEADER as CSV_HEADER,
        FIGURE_FORMATS as FIGURE_FORMATS,
        FOLDER_KINDS as FOLDER_KINDS,
        KINDS as KINDS,
        MANIFEST as MANIFEST,
        REPORT_FILES as REPORT_FILES,
        REPRODUCE_FILES as REPRODUCE_FILES,
        ROBOT_KEYS as ROBOT_KEYS,
        ROS2_CONTROL_HEADER as ROS2_CONTROL_HEADER,
        TRAJECTORY_FORMATS as TRAJECTORY_FORMATS,
        VALIDATION_HEADER as VALIDATION_HEADER,
        atomic_dir as atomic_dir,
        atomic_file as atomic_file,
        check_output as check_output,
        is_output_of_kind as is_output_of_kind,
        rename_noreplace as rename_noreplace,
        write_manifest as write_manifest,
    )
    from odokit.io.robot_file import (
        RobotFile as RobotFile,
        read_robot as read_robot,
        write_robot as write_robot,
    )
    from odokit.io.ros2_control import (
        DiffDriveParameters as DiffDriveParameters,
        HEADER as HEADER,
        check_joint_name as check_joint_name,
        check_node_name as check_node_name,
        diff_drive_parameters as diff_drive_parameters,
        geometry as geometry,
        to_yaml as to_yaml,
        write_diff_drive_yaml as write_diff_drive_yaml,
    )
    from odokit.io.ros_messages import (
        JointStateIncrements as JointStateIncrements,
        MESSAGE_TYPES as MESSAGE_TYPES,
        TOPIC_MAX as TOPIC_MAX,
        WheelReading as WheelReading,
        check_topic as check_topic,
        joint_increment as joint_increment,
        message_classes as message_classes,
        odometry_message as odometry_message,
        stamp_ns as stamp_ns,
        tf_message as tf_message,
        time_message as time_message,
        wheel_reading as wheel_reading,
    )
    from odokit.io.rosbag import (
        JointLog as JointLog,
        read_joint_states as read_joint_states,
        write_joint_states as write_joint_states,
        write_odometry as write_odometry,
    )
    from odokit.io.trajectories import (
        TrajectoryWriter as TrajectoryWriter,
        format_rows as format_rows,
    )

# public name -> the module that defines it (imported on first access)
_LAZY = {
    "EPOCH_NS": "odokit.io.example_data",
    "ExampleFiles": "odokit.io.example_data",
    "FILES": "odokit.io.example_data",
    "write_example": "odokit.io.example_data",
    "FIX_COLUMNS": "odokit.io.fixes",
    "read_fixes": "odokit.io.fixes",
    "LogColumns": "odokit.io.logs",
    "iter_log_chunks": "odokit.io.logs",
    "log_header": "odokit.io.logs",
    "read_columns": "odokit.io.logs",
    "OptiOdomRun": "odokit.io.optiodom",
    "OptiOdomSet": "odokit.io.optiodom",
    "bundled_set_dirs": "odokit.io.optiodom",
    "read_run_csv": "odokit.io.optiodom",
    "read_set": "odokit.io.optiodom",
    "CSV_HEADER": "odokit.io.outputs",
    "FIGURE_FORMATS": "odokit.io.outputs",
    "FOLDER_KINDS": "odokit.io.outputs",
    "KINDS": "odokit.io.outputs",
    "MANIFEST": "odokit.io.outputs",
    "REPORT_FILES": "odokit.io.outputs",
    "REPRODUCE_FILES": "odokit.io.outputs",
    "ROBOT_KEYS": "odokit.io.outputs",
    "ROS2_CONTROL_HEADER": "odokit.io.outputs",
    "TRAJECTORY_FORMATS": "odokit.io.outputs",
    "VALIDATION_HEADER": "odokit.io.outputs",
    "atomic_dir": "odokit.io.outputs",
    "atomic_file": "odokit.io.outputs",
    "check_output": "odokit.io.outputs",
    "is_output_of_kind": "odokit.io.outputs",
    "rename_noreplace": "odokit.io.outputs",
    "write_manifest": "odokit.io.outputs",
    "RobotFile": "odokit.io.robot_file",
    "read_robot": "odokit.io.robot_file",
    "write_robot": "odokit.io.robot_file",
    "DiffDriveParameters": "odokit.io.ros2_control",
    "HEADER": "odokit.io.ros2_control",
    "check_joint_name": "odokit.io.ros2_control",
    "check_node_name": "odokit.io.ros2_control",
    "diff_drive_parameters": "odokit.io.ros2_control",
    "geometry": "odokit.io.ros2_control",
    "to_yaml": "odokit.io.ros2_control",
    "write_diff_drive_yaml": "odokit.io.ros2_control",
    "JointStateIncrements": "odokit.io.ros_messages",
    "MESSAGE_TYPES": "odokit.io.ros_messages",
    "TOPIC_MAX": "odokit.io.ros_messages",
    "WheelReading": "odokit.io.ros_messages",
    "check_topic": "odokit.io.ros_messages",
    "joint_increment": "odokit.io.ros_messages",
    "message_classes": "odokit.io.ros_messages",
    "odometry_message": "odokit.io.ros_messages",
    "stamp_ns": "odokit.io.ros_messages",
    "tf_message": "odokit.io.ros_messages",
    "time_message": "odokit.io.ros_messages",
    "wheel_reading": "odokit.io.ros_messages",
    "JointLog": "odokit.io.rosbag",
    "read_joint_states": "odokit.io.rosbag",
    "write_joint_states": "odokit.io.rosbag",
    "write_odometry": "odokit.io.rosbag",
    "TrajectoryWriter": "odokit.io.trajectories",
    "format_rows": "odokit.io.trajectories",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
