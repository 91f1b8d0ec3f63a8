"""What a log file must be before a reader touches it: the size a reader that loads it whole can
hold, and the start its format begins with.

Motor logs in CSV or Parquet and mocap CSVs are read whole into memory (pyarrow), roadrunner
pickles part by part; each is refused beyond :data:`MAX_WHOLE_LOG_BYTES` (a 10-minute 2 kHz
log of 30 motors is about 110 MB of CSV). A bag, MCAP or rosbag2 file must begin with its
format's magic bytes, so that a damaged or sparse copy (a 2 GB file of zeros) is refused
from its first bytes instead of being read through.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import ValidationError
from ..inputs import MIB

#: Largest log file read whole into memory (CSV, Parquet, a roadrunner pickle part).
MAX_WHOLE_LOG_BYTES = 1024 * MIB
#: The bytes each bag format starts with.
MAGIC = {".bag": (b"#ROSBAG V2.0\n", "ROS 1 bag"), ".mcap": (b"\x89MCAP", "MCAP file"),
         ".db3": (b"SQLite format 3\x00", "rosbag2 .db3 file")}


def _human(n: int) -> str:
    return f"{n / MIB:,.0f} MiB" if n >= MIB else f"{n:,} bytes"


def check_whole_log(path: Path, limit: int = MAX_WHOLE_LOG_BYTES) -> None:
    """Refuse a log file larger than ``limit`` that a reader would load whole."""
    size = os.stat(path).st_size
    if size > limit:
        raise ValidationError(f"{path}: {_human(size)} is larger than the limit for a log read into memory "
                              f"({_human(limit)}); cut the log to the trial (its command window) and give that")


def check_bag_start(path: Path) -> None:
    """Refuse a bag, MCAP or rosbag2 storage file that does not begin with its format's magic bytes."""
    magic, what = MAGIC.get(path.suffix.lower(), (None, ""))
    if magic is None or not path.is_file():
        return
    with open(path, "rb") as fh:
        head = fh.read(len(magic))
    if head != magic:
        start = "zeros (a sparse or unfinished copy?)" if not head.strip(b"\0") else f"{head[:16]!r}"
        raise ValidationError(f"{path}: not a readable {what} (truncated or corrupt?): it starts with {start}, "
                              "not with the format's magic bytes")
