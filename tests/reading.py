"""Helpers of the readers' tests: a file written in a temporary folder, a read that must fail in one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from coverplan.exceptions import InputError
from coverplan.io import read_points


def write(tmp_path, name, text):
    """``text`` (str or bytes) written to ``tmp_path / name``; its path."""
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def expect_error(path, *fragments, **kw):
    """``read_points(path, **kw)`` refused in one line naming the file and every fragment; the message."""
    with pytest.raises(InputError) as ei:
        read_points(path, **kw)
    msg = str(ei.value)
    assert "\n" not in msg, msg
    assert Path(path).name in msg, msg
    for f in fragments:
        assert f in msg, msg
    return msg
