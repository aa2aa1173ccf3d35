"""Run a G-code program through LinuxCNC's own interpreter and print what it does as JSON.

Run with Debian's /usr/bin/python3 (which has LinuxCNC's ``gcode`` module):

    python3 linuxcnc_replay.py PROGRAM.ngc [TOOL_TABLE] [INI]

Prints one JSON object: ``result`` and ``error`` (the interpreter's), and
``events``, in program order: ``["G0", line, x, y, z, a, b, c, u, v, w]``
(linear axes in the interpreter's internal inches, angular ones as given),
``["M", line, number, p, q]`` for user M-codes M100-M199, ``["dwell", line, s]``,
``["tool", line, pocket]`` and ``["comment", line, text]``.  The I/O words (``M62``-``M68``, ``M66``)
are the controller's, not the canon's: the interpreter checks them, but its canon reports none.
"""

import ctypes
import json
import os
import sys
import tempfile


class Canon:
    def __init__(self, parameter_file):
        self.events = []
        self.lineno = 0
        self.parameter_file = parameter_file

    def next_line(self, st):
        self.lineno = st.sequence_number

    def comment(self, text):
        self.events.append(["comment", self.lineno, text])

    def message(self, text):
        self.events.append(["comment", self.lineno, text])

    def straight_traverse(self, *pos):
        self.events.append(["G0", self.lineno, *pos])

    def straight_feed(self, *pos):
        self.events.append(["G1", self.lineno, *pos])

    def straight_probe(self, *pos):
        self.events.append(["probe", self.lineno, *pos])

    def rigid_tap(self, *pos):
        self.events.append(["tap", self.lineno, *pos])

    def arc_feed(self, *args):
        self.events.append(["arc", self.lineno, *args])

    def user_defined_function(self, number, p, q):
        self.events.append(["M", self.lineno, 100 + int(number), p, q])

    def dwell(self, seconds):
        self.events.append(["dwell", self.lineno, seconds])

    def change_tool(self, pocket):
        self.events.append(["tool", self.lineno, pocket])

    def set_g5x_offset(self, *a):
        pass

    def set_g92_offset(self, *a):
        pass

    def set_xy_rotation(self, *a):
        pass

    def set_plane(self, *a):
        pass

    def set_feed_rate(self, *a):
        pass

    def set_traverse_rate(self, *a):
        pass

    def set_spindle_rate(self, *a):
        pass

    def tool_offset(self, *a):
        pass

    def get_axis_mask(self):
        return 0x1FF

    def get_external_length_units(self):
        return 1.0 / 25.4

    def get_external_angular_units(self):
        return 1.0

    def get_block_delete(self):
        return 0

    def check_abort(self):
        return False

    def get_tool(self, pocket):
        return (pocket, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)


def load_tool_table(path):
    """Give the interpreter a tool table: without one a T word crashes it outside a running LinuxCNC."""
    lib = ctypes.CDLL("libtooldata.so.0", mode=ctypes.RTLD_GLOBAL)
    lib._Z17tool_mmap_creatorPK13EMC_TOOL_STATi(None, 0)
    lib._Z13tooldata_initb(0)
    if path:
        bufs = [ctypes.create_string_buffer(256) for _ in range(1001)]
        comments = (ctypes.c_char_p * len(bufs))(*[ctypes.cast(b, ctypes.c_char_p) for b in bufs])
        lib._Z13tooldata_loadPKcPPc(path.encode(), comments)


def main():
    program = sys.argv[1]
    tool_table = sys.argv[2] if len(sys.argv) > 2 and sys.argv[2] else None
    ini = sys.argv[3] if len(sys.argv) > 3 and sys.argv[3] else None
    work = tempfile.mkdtemp(prefix="coverplan-linuxcnc-")
    os.environ["HOME"] = work  # the tool data's mmap file lives there
    if ini:
        os.environ["INI_FILE_NAME"] = os.path.abspath(ini)
    load_tool_table(tool_table)
    import gcode

    parameter_file = os.path.join(work, "linuxcnc.var")
    open(parameter_file, "w").close()
    canon = Canon(parameter_file)
    result, seq = gcode.parse(program, canon, "", "")
    error = gcode.strerror(result) if result > gcode.MIN_ERROR else None
    json.dump(
        {"result": result, "last_line": seq, "error": error, "min_error": gcode.MIN_ERROR, "events": canon.events},
        sys.stdout,
    )


if __name__ == "__main__":
    main()
