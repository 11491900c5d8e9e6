"""Readers and writers: ROS bags, rostopic CSV exports, CARMEN logs, benchmark
relations, OptiOdom runs and TUM trajectories, all to and from recordings;
and the frame constructors a reader of another format builds them with.

Examples
--------
>>> from seq2seq_pose import io
>>> callable(io.read_bag)
True
"""

from .._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "read_bag": "._bag",
        "write_bag": "._bag_write",
        "read_topic_csv": "._csv",
        "read_carmen": "._carmen",
        "read_relations": "._relations",
        "anchor_odometry": "._ground_truth",
        "pose_frame_of": "._ground_truth",
        "anchors_from_corrected": "._ground_truth",
        "match_scans": "._match",
        "ScanMatch": "._match",
        "describe_recording": "._describe",
        "format_description": "._describe",
        "read_optiodom": "._optiodom",
        "read_tum": "._tum",
        "write_tum": "._tum",
        "write_kitti": "._tum",
        "read_poses": "._poses",
        "write_poses": "._poses",
        "load_ground_truth": "._poses",
        "attach_ground_truth": "._poses",
        "check_overlap": "._poses",
        "odometry_at": "._poses",
        "select_topics": "._selection",
        "scan_span": "._selection",
        "time_window": "._selection",
        "check_output": "._outputs",
        "write_json": "._outputs",
        "read_recording": "._dispatch",
        # the data model's frame constructors, for readers of other formats
        "laser_frame": "._frames",
        "odom_frame": "._frames",
        "planar_odom_frame": "._frames",
        "pose_frame": "._frames",
        "encoder_frame": "._frames",
    },
)
