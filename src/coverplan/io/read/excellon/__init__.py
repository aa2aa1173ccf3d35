"""Excellon drill files, read with gerbonara, made safe for planning.

:func:`read_excellon_text` turns the text of an Excellon file into a
:class:`~coverplan.io.read.points.PointSet` in mm, with one tool per drill
diameter.  It wraps :class:`gerbonara.excellon.ExcellonParser` and adds what
real files need, so that a file is either read with the right count and scale
or refused with one line that names the overrides which read it right:

* **Overrides** ``units``, ``number_format`` and ``zeros`` for files that do
  not state them.  They win over anything the file (or a side file) says.
  ``zeros`` names the zeros the *file suppresses* (gerbonara's convention):
  ``"leading"`` for Excellon ``TZ`` files, ``"trailing"`` for ``LZ``.
* **Allegro side files**: ``nc_param.txt`` or ``ncdrill.log`` next to the drill
  file, also under a renamed form sharing the drill file's prefix
  (``board-nc_param.txt`` beside ``board-NCDRILL.drl``), give the number
  format, units and zero suppression (and the log the tool table).
* **Allegro default format**: an Allegro file (``;HEADER:`` / ``Holesize``
  comments) in inch with no number format anywhere is read as 2.5, Allegro's
  default, instead of gerbonara's implicit 2.4 (which makes boards 10x too
  large).
* **Tool T0**: a ``T0`` (``T00``) defined in the header is a real drill; gerbonara
  takes every ``T0`` for "unload the tool" and would drop the holes drilled
  with it, so such a tool is renumbered before parsing and named ``T00`` again.
* **Statements real files carry**: ``R,H`` / ``R,C`` / ``R,T`` (reset counters),
  a lone ``/`` (block delete) or a ``/`` before a statement, blanks inside a
  statement (``X-001000 Y030000``), ``;`` comments after a statement and
  ``( ... )`` comments anywhere are read or skipped on purpose.
* **Slots**: a ``G85`` drilled slot (``X..Y..G85X..Y..``, which gerbonara
  rejects) is handed to gerbonara as the rout it stands for (``G00``, ``M15``,
  ``G01``, ``M16``, ``G05``); rout-mode paths of straight ``G01`` segments
  (KiCad's oval holes) are read as they are.  Each slot becomes a row of
  drilled hits along its centre line (:func:`slot_hits`: the pitch leaves a
  cusp of at most ``slot_cusp`` mm between neighbouring hits, a hit at both
  ends), appended after the holes; ``PointSet.slots`` lists each slot's hits
  in drilling order.  A zero-length slot is one hole.  Rout arcs
  (``G02``/``G03``) are refused naming the file and line, or left out with
  ``skip_routes`` (``meta["left_out"]``).  A file of routs only (an Allegro
  ``.rou`` route file) is refused as such.
* **Gerber files** given as drill files are refused as Gerber files.
* **Allegro** ``;Tnn Holesize k.`` **comments** whose two tool numbers differ
  (which gerbonara rejects) are removed; their plated flag is kept for tool
  ``Tnn``.
* **Plausibility check**: a board larger than 1.5 m or smaller than 1 mm, more
  than half of the holes overlapping their nearest neighbour (closer than the
  sum of their radii; a correctly read board stays far below), holes outside
  the board outline of a Gerber outline file beside the drill file, or digits
  that contradict the zero suppression read (``X01095`` keeps leading zeros, so
  trailing zeros are suppressed) mean a likely wrong reading.  Such a file is
  refused with one line naming the overrides that read it plausibly: they are
  found by re-reading the file with the other units, zero suppressions and
  number formats, and only a tried reading is suggested.
* **Guesses said**: ``meta["guessed"]`` tells, in one line, which of the units,
  number format and zero suppression were not stated by the file, a side file
  or an override (the CLI prints it even with ``--quiet``).
* Any exception from gerbonara becomes a one-line
  :class:`~coverplan.machine.InputError` naming the file and line.

The modules, lowest first; each imports only modules above it in this list:

* :mod:`~coverplan.io.read.excellon.prepare` — the kind of file
  (:func:`sniff_kind`) and the text made ready for gerbonara, with what the
  text tells before parsing (the digits, Allegro plated flags, hits before the
  first tool selection, unit switches);
* :mod:`~coverplan.io.read.excellon.settings` — the overrides, the Allegro side
  files, and where each setting of a reading comes from;
* :mod:`~coverplan.io.read.excellon.tools` — the tool table;
* :mod:`~coverplan.io.read.excellon.routs` — slots and rout paths as rows of
  drilled hits (:func:`slot_hits`, :func:`slot_pitch`), rout arcs refused or
  left out;
* :mod:`~coverplan.io.read.excellon.parse` — one reading with gerbonara under
  given settings: the holes in mm, their tools, the slots' hits;
* :mod:`~coverplan.io.read.excellon.plausible` — whether a reading is
  plausible (:func:`overlap_fraction`), and the re-readings that find the
  overrides to suggest;
* :mod:`~coverplan.io.read.excellon.reader` — :func:`read_excellon_text`.

The reading's flow: the kind of file is sniffed; the text is prepared and its
rout arcs taken out; the side files and a board outline beside the file are
looked up; the file is read once under the overrides; a reading with a
problem is re-read under other settings, and refused naming the overrides
that read it plausibly, or kept with its doubt; the holes, then the slots'
hits, become the PointSet with its ``meta``.  gerbonara is imported inside the
functions that call it: importing the package does not load it.
"""

from coverplan.io.read.excellon.plausible import MAX_BOARD_MM, MAX_OVERLAP, MIN_BOARD_MM, overlap_fraction
from coverplan.io.read.excellon.prepare import DEFAULT_SLOT_CUSP, sniff_kind
from coverplan.io.read.excellon.reader import read_excellon_text
from coverplan.io.read.excellon.routs import slot_hits, slot_pitch
from coverplan.io.read.excellon.settings import parse_number_format

__all__ = [
    "read_excellon_text",
    "slot_hits",
    "slot_pitch",
    "DEFAULT_SLOT_CUSP",
    "parse_number_format",
    "overlap_fraction",
    "sniff_kind",
    "MAX_BOARD_MM",
    "MIN_BOARD_MM",
    "MAX_OVERLAP",
]
