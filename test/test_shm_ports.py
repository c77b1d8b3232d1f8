"""Which Fast DDS shared-memory port segments are removed before a process starts DDS."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import time

from geograsp_ros.shm_ports import MIN_AGE_S, clear_unbuilt_ports, remove_unbuilt_ports

SEGMENT_BYTES = 52400  # the size of a real port segment here


def _segment(folder, name, state, age_s=3600.0, size=SEGMENT_BYTES):
    path = folder / name
    path.write_bytes(struct.pack("<I", state) + bytes(size - 4) if size >= 4 else bytes(size))
    then = time.time() - age_s
    os.utime(path, (then, then))
    return path


def test_only_old_unbuilt_port_segments_that_nobody_holds_are_removed(tmp_path):
    """Only old, unbuilt, unheld port segments are removed.

    Pass: of an unbuilt (state 0) and an initialising (1) old port segment, a built one (2), a
    fresh unbuilt one, one of 2 bytes, lock files and another Fast DDS segment, only the first two
    are removed; a second pass removes nothing.
    """
    unbuilt = _segment(tmp_path, "fastrtps_port12915", 0)
    initializing = _segment(tmp_path, "fastrtps_port7003", 1)
    keep = [
        _segment(tmp_path, "fastrtps_port12913", 2),
        _segment(tmp_path, "fastrtps_port12917", 0, age_s=MIN_AGE_S / 10),
        _segment(tmp_path, "fastrtps_port12919", 0, size=2),
        _segment(tmp_path, "fastrtps_port12915_el", 0, size=0),
        _segment(tmp_path, "sem.fastrtps_port12915_mutex", 0, size=32),
        _segment(tmp_path, "fastrtps_0e808a31164829f2", 0),
    ]
    assert set(remove_unbuilt_ports(tmp_path)) == {unbuilt, initializing}
    assert not unbuilt.exists() and not initializing.exists()
    assert all(path.exists() for path in keep)
    assert remove_unbuilt_ports(tmp_path) == []


def test_an_unbuilt_port_segment_that_a_live_process_holds_is_kept(tmp_path):
    """A segment some process has open (its creator may still build it) is kept.

    Pass: an old unbuilt segment held open by a live child process is not removed, and is removed
    once that process has ended.
    """
    held = _segment(tmp_path, "fastrtps_port12921", 0)
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys; f = open(sys.argv[1], 'rb'); print('open', flush=True)"
         "; sys.stdin.read()", str(held)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "open"
        assert remove_unbuilt_ports(tmp_path) == []
        assert held.exists()
    finally:
        holder.communicate("", timeout=30)
    assert remove_unbuilt_ports(tmp_path) == [held]


def test_the_removal_is_said_in_one_line_naming_the_files(tmp_path):
    """A removal is said in one line.

    Pass: clearing says one line naming each removed file and the folder, and nothing when there
    was nothing to remove.
    """
    _segment(tmp_path, "fastrtps_port12915", 0)
    said: list[str] = []
    clear_unbuilt_ports(said.append, tmp_path)
    assert len(said) == 1
    assert "fastrtps_port12915" in said[0] and str(tmp_path) in said[0]
    clear_unbuilt_ports(said.append, tmp_path)
    assert len(said) == 1


def test_a_missing_shared_memory_folder_is_nothing_to_clear(tmp_path):
    """A missing folder is nothing to clear.

    Pass: a folder that does not exist (no /dev/shm on this system) gives no removal, no error.
    """
    assert remove_unbuilt_ports(tmp_path / "absent") == []
