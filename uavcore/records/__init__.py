"""Run records in MCAP, in rosbag2's conventions (docs/requirements.md: Benchmark, Recording).

One record format for sweeps and the planner node: each run (configuration, result, cost
breakdown, convergence history, best path) is one chunk of a ``ros2``-profile MCAP file
holding a ``std_msgs/String`` JSON record, a ``nav_msgs/Path`` (frame ``map``) and a
``diagnostic_msgs/DiagnosticArray`` summary; a ``metadata.yaml`` beside the files makes the
folder a rosbag2 bag. Written and read without ROS running (CDR by ``rosbags``, container by
``mcap``); :func:`read_runs` recovers every complete run of a file whose writer was killed.
Pure I/O: reading loads no instance and runs no kernel; records of older format versions are
upgraded by the study's admission (:mod:`uavcore.study.admission`).

Example:
    >>> from uavcore.records import RecordWriter, RunRecord, read_runs  # doctest: +SKIP
    >>> with RecordWriter("out/bag") as w:                                # doctest: +SKIP
    ...     w.write_run(RunRecord.from_result(problem, result, source="node"))
    >>> runs = read_runs("out/bag")                                      # doctest: +SKIP
"""

from uavcore.records.bag import BagWriter, check_bag_folder, is_bag_index, iter_messages, write_metadata_yaml
from uavcore.records.io import (
    NotARecordError,
    RecordWriter,
    decode_path,
    is_mcap,
    iter_runs,
    path_message,
    read_runs,
    record_files,
    seal_truncated,
)
from uavcore.records.record import (
    FORMAT,
    FORMAT_VERSION,
    TOPIC_COST,
    TOPIC_PATH,
    TOPIC_RUN,
    TYPE_COST,
    TYPE_PATH,
    TYPE_RUN,
    RunRecord,
    package_versions,
)

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "TOPIC_COST",
    "TOPIC_PATH",
    "TOPIC_RUN",
    "TYPE_COST",
    "TYPE_PATH",
    "TYPE_RUN",
    "BagWriter",
    "NotARecordError",
    "RecordWriter",
    "RunRecord",
    "check_bag_folder",
    "decode_path",
    "is_bag_index",
    "is_mcap",
    "iter_messages",
    "iter_runs",
    "package_versions",
    "path_message",
    "read_runs",
    "record_files",
    "seal_truncated",
    "write_metadata_yaml",
]
