"""The one target check of every output: a folder that takes no file is refused before any work."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from coverplan.exceptions import InputError
from coverplan.io.write import files


@pytest.mark.skipif(not Path("/proc/version").is_file(), reason="needs Linux's /proc")
def test_a_file_of_proc_is_refused_even_with_force_and_for_root():
    with pytest.raises(InputError, match="no file can be written in the folder /proc"):
        files.check_target(Path("/proc/version"), "plan", force=True)


def test_a_folder_that_refuses_files_is_said(tmp_path, monkeypatch):
    real_open = os.open

    def refuse(path, *a, **k):
        if str(path).endswith(files.temporary_name(tmp_path / "plan.json")):
            raise OSError(errno.EROFS, "Read-only file system")
        return real_open(path, *a, **k)

    monkeypatch.setattr(files.os, "open", refuse)
    with pytest.raises(InputError, match=r"no file can be written in the folder .* \(Read-only file system\)"):
        files.check_target(tmp_path / "plan.json", "plan")


def test_the_probe_leaves_nothing_behind(tmp_path):
    files.check_target(tmp_path / "plan.json", "plan")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("length", [200, 230, 240])
def test_a_name_whose_temporary_fits_needs_no_longer_probe(tmp_path, length):
    # the probe is the temporary's own name: a target whose temporary fits the limit is never refused for it
    name = "p" * (length - 5) + ".json"
    fits = len(os.fsencode(files.temporary_name(tmp_path / name))) <= files._name_max(tmp_path)
    if fits:
        files.check_target(tmp_path / name, "plan")
        files.commit_files([(tmp_path / name, b"{}")])
        assert (tmp_path / name).read_bytes() == b"{}"
    else:
        with pytest.raises(InputError, match="too long"):
            files.check_target(tmp_path / name, "plan")
    assert [p.name for p in tmp_path.iterdir()] == ([name] if fits else [])
