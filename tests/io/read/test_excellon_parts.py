"""Parts of the Excellon reader: tool names and plated flags (`excellon.tools`), setting sources (`excellon.settings`)."""

from __future__ import annotations

from coverplan.io.read.excellon import prepare, settings, tools


def test_tool_names():
    assert tools._tool_name(3, 0, None) == "T03"
    assert tools._tool_name(12, 5, 13) == "T12"
    assert tools._tool_name(13, 5, 13) == "T00"  # the renumbered T0
    assert tools._tool_name(None, 4, None) == "T05"  # no number: its place


def test_kicad_file_function_gives_plated():
    def pre(text):
        return prepare._preprocess(text)

    assert tools._kicad_plated(pre("; #@! TF.FileFunction,Plated,1,4,PTH\nM48\n")) is True
    assert tools._kicad_plated(pre("; #@! TF.FileFunction,NonPlated,1,4,NPTH\nM48\n")) is False
    assert tools._kicad_plated(pre("M48\nMETRIC\n")) is None


def test_setting_sources():
    side = settings._Side()
    log = {"unit": [("mm", False)], "number_format": [((2, 4), True)]}
    sources = settings._setting_sources({"zeros": "leading"}, log, side)
    assert sources == {
        "units": "file",
        "number_format": "implicit 2.4 (bare INCH, no format in the file)",
        "zeros": "override",
    }
    assert settings._setting_sources({}, {}, side) == {
        "units": "default",
        "number_format": "default",
        "zeros": "default",
    }
