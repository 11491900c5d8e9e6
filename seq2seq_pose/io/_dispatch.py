"""``read_recording``: one entry point that picks the reader by file type."""

from __future__ import annotations

import os
from pathlib import Path

from ._files import file_problem
from ._frames import reader_error

_BAG_SUFFIXES = (".bag", ".mcap", ".db3")
_CARMEN_SUFFIXES = (".log", ".clf", ".gz")


def _reader(path: Path):
    """The reader function for ``path`` (imported lazily)."""
    name = path.name.lower()
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            from ._bag import read_bag

            return read_bag
        from ._csv import csv_topic, read_topic_csv

        if any(csv_topic(p) for p in path.iterdir()):
            return read_topic_csv
        raise reader_error(
            path, "a folder that is neither a ROS 2 bag (metadata.yaml) nor holds CSVs"
        )
    if name.endswith(_BAG_SUFFIXES):
        from ._bag import read_bag

        return read_bag
    if name.endswith((".csv", ".csv.gz")):
        from ._csv import csv_topic, read_topic_csv

        return lambda p, **kw: read_topic_csv({csv_topic(path): p}, **kw)
    if name.endswith(_CARMEN_SUFFIXES):
        from ._carmen import read_carmen

        return read_carmen
    raise reader_error(
        path,
        "unknown file type; read_recording reads .bag, ROS 2 bag folders, .mcap, "
        ".db3, CARMEN .log/.clf (or .gz), rostopic .csv exports or a folder of them",
    )


def read_recording(path, **kwargs):
    """Read a recording with the reader its file type calls for.

    ============================================  =============================
    ``.bag``, ROS 2 bag folder, ``.mcap``,        :func:`read_bag`
    ``.db3``
    ``.log``, ``.clf``, ``.gz`` (CARMEN)           :func:`read_carmen`
    ``topic.csv[.gz]`` (as topic ``topic``), or   :func:`read_topic_csv`
    a folder of ``<topic>.csv[.gz]``
    ============================================  =============================

    Parameters
    ----------
    path : str or path-like
    **kwargs
        Passed to the reader (``topics=``, ``rename=`` for bags,
        ``laser_poses=`` for CARMEN logs ...).

    Returns
    -------
    recording : dict of str to pandas.DataFrame

    Raises
    ------
    ReaderError
        A missing path, an unknown file type, or whatever the reader raises.

    Examples
    --------
    >>> from importlib.resources import files
    >>> log = files("seq2seq_pose.datasets") / "data/mit_csail/mit-csail.clf.gz"
    >>> sorted(read_recording(log))
    ['odom', 'scan']
    """
    path = Path(os.fspath(path))
    problem = file_problem(path, folder_ok=True)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        raise reader_error(path, problem)
    return _reader(path)(path, **kwargs)
