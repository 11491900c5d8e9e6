"""Issue 24.2 and 24.8: an atomic write never replaces a file that appeared
while the program ran (unless forced), and the temporary files of writes that
were killed are removed by the next write of the same target."""

import errno
import os
import signal
import subprocess
import sys

import pytest

from seq2seq_pose import _atomic
from seq2seq_pose._atomic import atomic_write, stale_parts, write_text


def parts(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


def dead_pid() -> int:
    """The id of a process that has ended."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_file_that_appeared_meanwhile_is_not_replaced(tmp_path):
    target = tmp_path / "poses.csv"
    with pytest.raises(FileExistsError, match="appeared while this ran"):
        with atomic_write(target, "w") as fh:
            fh.write("ours")
            target.write_text("theirs")  # another program, mid-run
    assert target.read_text() == "theirs"
    assert parts(tmp_path) == []


def test_two_writers_of_one_new_path_one_wins(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(FileExistsError, match="out.json appeared"):
        with atomic_write(target, "w") as first:
            first.write("first")
            write_text(target, "second")  # finishes first
    assert target.read_text() == "second"
    assert parts(tmp_path) == []


def test_forcing_replaces_and_exclusive_false_checks_at_the_start(tmp_path):
    target = tmp_path / "out.json"
    with atomic_write(target, "w", overwrite=True) as fh:
        fh.write("ours")
        target.write_text("theirs")
    assert target.read_text() == "ours"
    target.unlink()
    with atomic_write(target, "w", exclusive=False) as fh:
        fh.write("ours")
        target.write_text("theirs")
    assert target.read_text() == "ours"
    with pytest.raises(FileExistsError, match="exists already"):
        write_text(target, "again", exclusive=False)
    with pytest.raises(ValueError, match="exclude each other"):
        write_text(target, "again", overwrite=True, exclusive=True)


def test_exclusive_without_hard_links(tmp_path, monkeypatch):
    def no_links(*args):
        raise OSError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_links)
    target = tmp_path / "a.txt"
    write_text(target, "one")
    assert target.read_text() == "one"
    with pytest.raises(FileExistsError, match="appeared"):
        with atomic_write(target.with_name("b.txt"), "w") as fh:
            fh.write("ours")
            target.with_name("b.txt").write_text("theirs")
    assert target.with_name("b.txt").read_text() == "theirs"
    assert parts(tmp_path) == []


def test_stale_parts_of_the_target_are_removed_by_the_next_write(tmp_path):
    target = tmp_path / "m.zip"
    dead = dead_pid()
    stale = tmp_path / f".m.zip.{dead}-abcdefgh.part"
    live = tmp_path / f".m.zip.{os.getpid()}-abcdefgh.part"  # a write running
    other = tmp_path / f".m.zip.b.{dead}-abcdefgh.part"  # target "m.zip.b"
    old = tmp_path / ".m.zip.abcdefgh.part"  # an older version's, no pid
    for path in (stale, live, other, old):
        path.write_bytes(b"half")
    assert stale_parts(target) == [stale]
    os.utime(old, (0, 0))  # hours old
    assert stale_parts(target) == sorted([stale, old])
    write_text(target, "new")
    assert parts(tmp_path) == sorted([live.name, other.name])
    assert target.read_text() == "new"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_write_leaves_a_part_the_next_write_removes(tmp_path, sig):
    target = tmp_path / "m.zip"
    target.write_bytes(b"old")
    code = (
        "import os, signal; from seq2seq_pose._atomic import atomic_write\n"
        f"with atomic_write({str(target)!r}, overwrite=True) as fh:\n"
        "    fh.write(b'half')\n"
        f"    os.kill(os.getpid(), {int(sig)})\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run([sys.executable, "-c", code], env=env)
    assert done.returncode == -sig
    left = parts(tmp_path)
    assert len(left) == 1 and left[0].startswith(".m.zip.")
    assert target.read_bytes() == b"old"  # the old file is intact
    with atomic_write(target, overwrite=True) as fh:
        fh.write(b"new")
    assert parts(tmp_path) == []
    assert target.read_bytes() == b"new"


def test_old_version_parts_are_kept_while_young(tmp_path, monkeypatch):
    young = tmp_path / ".m.zip.abcdefgh.part"
    young.write_bytes(b"half")
    assert stale_parts(tmp_path / "m.zip") == []
    monkeypatch.setattr(_atomic, "STALE_AFTER_S", -1.0)
    assert stale_parts(tmp_path / "m.zip") == [young]
