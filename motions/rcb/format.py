"""Parse and write HeartToHeart ``.RCB`` motion files (``docs/rcb-format.md`` §1–4, §8).

An RCB file is CP932 text with CRLF line endings: a ``[GraphicalEdit]`` section, then ``[Item0]`` …
``[ItemN-1]``, then ``[Link0]`` … ``[LinkM-1]``, each a fixed sequence of ``Key=Value`` lines followed by an
empty line. :func:`parse_rcb` turns the bytes into an :class:`RcbFile` of typed dataclasses;
:func:`format_rcb` turns an :class:`RcbFile` back into bytes.

Round trip: a parsed file remembers, in :class:`RcbLayout`, whatever the typed values do not hold (line
ending, key order of each section, empty lines after each section, number spellings that are not canonical),
so ``format_rcb(parse_rcb(data)) == data`` for every file the parser accepts. A file built from scratch
(``layout=None``) is written in the canonical layout of Kondo's files. The ``Items`` and ``Links`` counts of
the header are not stored: they are the lengths of ``items`` and ``links``.

(About 560 lines: the parser and the writer share the typed sections and the :class:`RcbLayout` that makes
the round trip byte-exact; apart, each would import the other's layout rules back.)
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path

from motions.limits import read_bounded, short_repr

ENCODING = "cp932"
CRLF = "\r\n"

ITEM_POSE = 0
"""Item type of a pose (Prm = speed + 24 servo targets)."""
ITEM_COMMAND = 1
"""Item type of a register, loop or comment item (a command code in every channel)."""
ITEM_BRANCH = 2
"""Item type of a branch / compare item."""
ITEM_SCENARIO = 7
"""Item type of a scenario entry (Prm[0] = motion slot to play)."""

FILE_MOTION = 0
"""``[GraphicalEdit] Type`` of a motion file."""
FILE_SCENARIO = 7
"""``[GraphicalEdit] Type`` of a scenario file."""

HEADER_KEYS: tuple[str, ...] = ("Type", "Width", "Height", "Items", "Links", "Start", "Name", "Port", "Ctrl")
ITEM_KEYS: tuple[str, ...] = ("Name", "Width", "Height", "Left", "Top", "Color", "Type", "Prm")
LINK_KEYS: tuple[str, ...] = ("Main", "Origin", "Final", "Point")

PRM_VALUES = 25
"""Integers in a ``Prm=`` line: speed, then ch0 … ch23."""
MAX_CHANNEL_VALUE = 65535
"""Channel values are 16-bit ([LM])."""
MAX_SPEED = 255

FILE_TYPES: tuple[int, ...] = (FILE_MOTION, FILE_SCENARIO)
"""The ``[GraphicalEdit] Type`` values of RCB files (RCB_FORMAT.md §2)."""
ITEM_TYPES: tuple[int, ...] = (ITEM_POSE, ITEM_COMMAND, ITEM_BRANCH, ITEM_SCENARIO)
"""The ``[ItemN] Type`` values (RCB_FORMAT.md §3: 0, 1, 2 and 7 in all of Kondo's files)."""
MAX_PORT = 0xFFFFFF
"""``Port`` is a mask of the 24 servo ports (16777215 = all, 0 in the scenario)."""
MAX_CTRL = 0xFFFF
"""``Ctrl`` is a 16-bit mask of the remote's buttons (65535 = none)."""
MIN_SPEED = 1
"""Speed of a pose, command or branch item: 1 … 255 ([LM]: 0 is not allowed). A scenario entry's Prm[0] is
a motion slot number instead, 0 … 255."""

MAX_RCB_BYTES = 1024 * 1024
"""Largest RCB file read (bytes); Kondo's largest is 6.9 kB (22 items), the board holds 30 poses."""

_INT = re.compile(r"[+-]?[0-9]{1,10}")  # ASCII digits only: \d and int() would read "３０" as 30
_SECTION = re.compile(r"\[([A-Za-z]+)([0-9]*)\]")


class RcbFormatError(ValueError):
    """A malformed RCB file: ``str()`` is ``"<file>:<line>: <what was expected>"``."""

    def __init__(self, source: str, line: int, message: str) -> None:
        super().__init__(f"{source}:{line}: {message}" if line else f"{source}: {message}")
        self.source = source
        self.line = line
        self.message = message


@dataclass(frozen=True)
class RcbHeader:
    """The ``[GraphicalEdit]`` section (``Items`` / ``Links`` are derived from the file's lists).

    Attributes:
        name: motion name (CP932 text); keep ``Type``, ``Items``, ``Links``, ``Start`` and ``Ctrl`` out of
            it, the Webots reader matches those words anywhere in a header line (``docs/rcb-format.md`` §8).
        type: 0 = motion, 7 = scenario.
        width, height: editor canvas size (px).
        start: index of the first item played.
        port: 24-bit mask of the ports used (0xFFFFFF = all).
        ctrl: remote-control button mask that starts the motion; 65535 = none.
    """

    name: str
    type: int = FILE_MOTION
    width: int = 1276
    height: int = 960
    start: int = 0
    port: int = 0xFFFFFF
    ctrl: int = 65535


@dataclass(frozen=True)
class RcbItem:
    """An ``[ItemN]`` section: one box of the editor's flow chart.

    Attributes:
        name: label (CP932 text).
        speed: Prm[0], 1 … 255 (larger is slower; see :mod:`motions.rcb.player`).
        channels: Prm[1:], the 24 raw channel values ch0 … ch23 (positions, 32768 = unused, or command codes).
        type: 0 pose, 1 command/comment, 2 branch, 7 scenario entry.
        width, height, left, top: box geometry in the editor (px); color: 32-bit Windows colour.
    """

    name: str
    speed: int
    channels: tuple[int, ...]
    type: int = ITEM_POSE
    width: int = 120
    height: int = 30
    left: int = 0
    top: int = 0
    color: int = 16777215

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(int(v) for v in self.channels))
        if len(self.channels) != PRM_VALUES - 1:
            raise ValueError(f"item {self.name!r}: need {PRM_VALUES - 1} channel values, got "
                             f"{len(self.channels)}")

    @property
    def prm(self) -> tuple[int, ...]:
        """The 25 ``Prm`` integers: speed, ch0 … ch23."""
        return (self.speed, *self.channels)


@dataclass(frozen=True)
class RcbLink:
    """A ``[LinkN]`` section: an edge of the flow chart.

    Attributes:
        origin, final: indices of the items the edge leaves and enters.
        main: 0 = default (fall-through) edge, non-zero = taken when the origin's condition is true.
        point: editor bend points, flat ``x, y, x, y, …`` (px); ignored by playback.
    """

    origin: int
    final: int
    main: int = 0
    point: tuple[int, ...] = ()


@dataclass(frozen=True)
class RcbLayout:
    """How a parsed file spelled what the typed values do not hold, so that it can be written back as is.

    Attributes:
        newline: ``"\\r\\n"`` (every Kondo file) or ``"\\n"``.
        key_orders: per section (header, items, links in file order), its keys in file order.
        blank_after: per section, the number of empty lines after it.
        final_newline: whether the last line ends with a newline.
        spellings: ``(section, key) -> text`` for values whose text is not the canonical spelling
            (e.g. ``"+5"``); used only while the typed value still equals what the text means.
    """

    newline: str = CRLF
    key_orders: tuple[tuple[str, ...], ...] = ()
    blank_after: tuple[int, ...] = ()
    final_newline: bool = True
    spellings: dict[tuple[int, str], str] = field(default_factory=dict)


@dataclass(frozen=True)
class RcbFile:
    """A whole RCB file: header, items (index = position), links, and the layout it was read with.

    ``source`` names the file in error messages (a path or ``"<bytes>"``); ``layout`` is ``None`` for a
    value built from scratch.
    """

    header: RcbHeader
    items: tuple[RcbItem, ...]
    links: tuple[RcbLink, ...] = ()
    source: str = ""
    layout: RcbLayout | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "items", tuple(self.items))
        object.__setattr__(self, "links", tuple(self.links))

    @property
    def name(self) -> str:
        return self.header.name

    @property
    def is_scenario(self) -> bool:
        return self.header.type == FILE_SCENARIO


# ---------------------------------------------------------------------------------------------- parsing
@dataclass
class _Section:
    kind: str  # "GraphicalEdit", "Item" or "Link"
    index: int
    line: int  # line number of the [header]
    values: dict[str, tuple[str, int]] = field(default_factory=dict)  # key -> (text, line)
    order: list[str] = field(default_factory=list)
    blank_after: int = 0


def _split_lines(data: bytes, source: str) -> tuple[list[str], str, bool]:
    try:
        text = data.decode(ENCODING)
    except UnicodeDecodeError as e:
        bad_line = data.count(b"\n", 0, e.start) + 1
        raise RcbFormatError(source, bad_line,
                             f"not valid CP932 (Shift_JIS) text: byte 0x{data[e.start]:02x} "
                                           f"at offset {e.start}") from None
    if text.startswith("\ufeff"):
        raise RcbFormatError(source, 1, "starts with a byte-order mark; RCB files are CP932 without one")
    newline = CRLF if CRLF in text or "\n" not in text else "\n"
    lines = text.split(newline)
    final_newline = lines[-1] == ""
    if final_newline:
        lines.pop()
    for number, line in enumerate(lines, 1):
        if "\r" in line or "\n" in line:
            raise RcbFormatError(source, number, f"mixed line endings: expected every line to end in "
                                            f"{'CRLF' if newline == CRLF else 'LF'}")
    return lines, newline, final_newline


def _sections(lines: list[str], source: str) -> list[_Section]:
    """The file's lines grouped into sections, each header, key and empty line checked where it stands.

    One function (C901 16): a line-by-line state machine (before the first header, in a section, after
    its empty line) whose every check needs the current section, the counts so far and the line number."""
    sections: list[_Section] = []
    counts = {"Item": 0, "Link": 0}
    keys_of = {"GraphicalEdit": HEADER_KEYS, "Item": ITEM_KEYS, "Link": LINK_KEYS}
    for n, line in enumerate(lines, 1):
        if line == "":
            if sections:
                sections[-1].blank_after += 1
            else:
                raise RcbFormatError(source, n,
                                     "expected [GraphicalEdit] on the first line, got an empty line")
            continue
        if line.startswith("["):
            m = _SECTION.fullmatch(line)
            kind = m.group(1) if m else ""
            if not sections:
                if line != "[GraphicalEdit]":
                    raise RcbFormatError(source, n, f"expected [GraphicalEdit] first, got {line!r}")
                sections.append(_Section("GraphicalEdit", 0, n))
                continue
            if m is None or kind not in counts or m.group(2) == "":
                raise RcbFormatError(source, n, f"expected a section header [ItemN] or [LinkN], got {line!r}")
            if kind == "Item" and counts["Link"]:
                raise RcbFormatError(source, n, f"{line} after the [LinkN] sections: items must come first")
            expected = counts[kind]
            if int(m.group(2)) != expected or m.group(2) != str(int(m.group(2))):
                raise RcbFormatError(source, n,
                                     f"expected [{kind}{expected}] (sections are numbered in order), "
                                                f"got {line}")
            counts[kind] += 1
            sections.append(_Section(kind, expected, n))
            continue
        if not sections:
            raise RcbFormatError(source, n, f"expected [GraphicalEdit] on the first line, got {line!r}")
        sec = sections[-1]
        if sec.blank_after:
            raise RcbFormatError(source, n, f"expected a section header after the empty line, got {line!r}")
        key, eq, value = line.partition("=")
        valid = keys_of[sec.kind]
        if not eq:
            raise RcbFormatError(source, n, f"expected Key=Value (keys of [{sec.kind}]: {', '.join(valid)}), "
                                            f"got {line!r}")
        if key not in valid:
            raise RcbFormatError(
                source,
                n,
                f"unknown key {key!r} in "
                f"[{sec.kind}{sec.index if sec.kind != 'GraphicalEdit' else ''}]; "
                f"valid keys: {', '.join(valid)}",
            )
        if key in sec.values:
            raise RcbFormatError(source, n, f"key {key} appears twice in this section "
                                            f"(first on line {sec.values[key][1]})")
        sec.values[key] = (value, n)
        sec.order.append(key)
    if not sections:
        raise RcbFormatError(source, 0, "empty file: expected a [GraphicalEdit] section")
    return sections


class _Reader:
    """Typed access to one section's values, recording non-canonical spellings."""

    def __init__(self, source: str, sec: _Section, number: int,
                 spellings: dict[tuple[int, str], str]) -> None:
        self.source, self.sec, self.number, self.spellings = source, sec, number, spellings

    def _get(self, key: str) -> tuple[str, int]:
        if key not in self.sec.values:
            label = (
                "[GraphicalEdit]"
                if self.sec.kind == "GraphicalEdit"
                else f"[{self.sec.kind}{self.sec.index}]"
            )
            raise RcbFormatError(self.source, self.sec.line, f"{label} lacks the key {key}")
        return self.sec.values[key]

    def text(self, key: str) -> str:
        return self._get(key)[0]

    def line(self, key: str) -> int:
        return self._get(key)[1]

    def integer(self, key: str) -> int:
        text, n = self._get(key)
        if not _INT.fullmatch(text):
            raise RcbFormatError(self.source, n, f"{key} must be an integer, got {short_repr(text)} "
                                                 f"(ASCII digits, at most 10)")
        value = int(text)
        if str(value) != text:
            self.spellings[(self.number, key)] = text
        return value

    def integers(self, key: str, count: int | None, what: str) -> tuple[int, ...]:
        text, n = self._get(key)
        parts = text.split(",") if text != "" else []
        bad = [p for p in parts if not _INT.fullmatch(p)]
        if bad:
            raise RcbFormatError(self.source, n, f"{key} must be comma-separated integers ({what}; ASCII "
                                                 f"digits), got {short_repr(bad[0])} in {short_repr(text)}")
        if count is not None and len(parts) != count:
            raise RcbFormatError(self.source, n,
                                 f"{key} must have {count} integers ({what}), got {len(parts)}")
        values = tuple(int(p) for p in parts)
        if ",".join(map(str, values)) != text:
            self.spellings[(self.number, key)] = text
        return values


def parse_rcb(data: bytes, source: str = "<bytes>") -> RcbFile:
    """Parse the bytes of an RCB file; raises :class:`RcbFormatError` naming ``source`` and the line."""
    lines, newline, final_newline = _split_lines(data, source)
    sections = _sections(lines, source)
    spellings: dict[tuple[int, str], str] = {}
    readers = [_Reader(source, s, i, spellings) for i, s in enumerate(sections)]
    head = readers[0]
    item_readers = [r for r in readers if r.sec.kind == "Item"]
    link_readers = [r for r in readers if r.sec.kind == "Link"]

    items = tuple(_parse_item(r, source) for r in item_readers)
    n_items, n_links = head.integer("Items"), head.integer("Links")
    if n_items != len(items):
        raise RcbFormatError(source, head.line("Items"),
                             f"Items={n_items} but the file has {len(items)} [ItemN] section(s)")
    links = tuple(_parse_link(r, source, len(items)) for r in link_readers)
    if n_links != len(links):
        raise RcbFormatError(source, head.line("Links"),
                             f"Links={n_links} but the file has {len(links)} [LinkN] section(s)")
    start = head.integer("Start")
    if items and not 0 <= start < len(items):
        raise RcbFormatError(source, head.line("Start"),
                             f"Start must be an item index 0…{len(items) - 1}, got {start}")
    header = RcbHeader(name=_name(head, source), type=_one_of(head, "Type", FILE_TYPES, "the file kind"),
                       width=head.integer("Width"), height=head.integer("Height"), start=start,
                       port=_within(head, "Port", 0, MAX_PORT, "a mask of the 24 servo ports"),
                       ctrl=_within(head, "Ctrl", 0, MAX_CTRL, "a 16-bit mask of the remote's buttons"))
    layout = RcbLayout(
        newline=newline,
        key_orders=tuple(tuple(s.order) for s in sections),
        blank_after=tuple(s.blank_after for s in sections),
        final_newline=final_newline,
        spellings=spellings,
    )
    return RcbFile(header=header, items=items, links=links, source=source, layout=layout)


def _name(r: _Reader, source: str) -> str:
    """A ``Name`` value: text without control characters (a NUL, ESC or BEL would reach a terminal raw)."""
    text = r.text("Name")
    bad = next((c for c in text if unicodedata.category(c) == "Cc"), None)
    if bad is not None:
        raise RcbFormatError(source, r.line("Name"), f"Name must be printable text, got the control "
                                                     f"character U+{ord(bad):04X} in {short_repr(text)}")
    return text


def _one_of(r: _Reader, key: str, valid: tuple[int, ...], what: str) -> int:
    v = r.integer(key)
    if v not in valid:
        raise RcbFormatError(r.source, r.line(key), f"{key} ({what}) must be one of "
                                                    f"{', '.join(map(str, valid))}, got {v}")
    return v


def _within(r: _Reader, key: str, lo: int, hi: int, what: str) -> int:
    v = r.integer(key)
    if not lo <= v <= hi:
        raise RcbFormatError(r.source, r.line(key), f"{key} ({what}) must be {lo}…{hi}, got {v}")
    return v


def _parse_item(r: _Reader, source: str) -> RcbItem:
    prm = r.integers("Prm", PRM_VALUES, "speed, then the 24 channel values ch0…ch23")
    n = r.line("Prm")
    kind = _one_of(r, "Type", ITEM_TYPES, "pose 0, command 1, branch 2, scenario entry 7")
    lowest = 0 if kind == ITEM_SCENARIO else MIN_SPEED
    if not lowest <= prm[0] <= MAX_SPEED:
        what = "motion slot" if kind == ITEM_SCENARIO else "speed"
        raise RcbFormatError(source, n, f"Prm {what} (first value) must be {lowest}…{MAX_SPEED} for an item "
                                        f"of Type {kind}, got {prm[0]}")
    for c, v in enumerate(prm[1:]):
        if not 0 <= v <= MAX_CHANNEL_VALUE:
            raise RcbFormatError(source, n,
                                 f"Prm channel ch{c} (value {c + 2}) must be 0…{MAX_CHANNEL_VALUE}, "
                                            f"got {v}")
    return RcbItem(name=_name(r, source), speed=prm[0], channels=prm[1:], type=kind,
                   width=r.integer("Width"), height=r.integer("Height"), left=r.integer("Left"),
                   top=r.integer("Top"), color=r.integer("Color"))


def _parse_link(r: _Reader, source: str, n_items: int) -> RcbLink:
    ends = {}
    for key in ("Origin", "Final"):
        v = r.integer(key)
        if not 0 <= v < n_items:
            raise RcbFormatError(source, r.line(key), f"{key} must be an item index 0…{n_items - 1}, got {v}")
        ends[key] = v
    point = r.integers("Point", None, "editor bend points x,y,…")
    if len(point) % 2:
        raise RcbFormatError(source, r.line("Point"), f"Point must hold x,y pairs, got {len(point)} integers")
    return RcbLink(origin=ends["Origin"], final=ends["Final"], main=r.integer("Main"), point=point)


def read_rcb(path: str | Path) -> RcbFile:
    """Read and parse an RCB file; errors name the file and the line."""
    p = Path(path)
    data = read_bounded(p, lambda message: RcbFormatError(str(p), 0, f"{message} (Kondo's largest is 7 kB)"),
                        MAX_RCB_BYTES)
    return parse_rcb(data, source=str(p))


# ---------------------------------------------------------------------------------------------- writing
def _section_values(rcb: RcbFile) -> list[tuple[str, dict[str, str]]]:
    h = rcb.header
    out: list[tuple[str, dict[str, str]]] = [("[GraphicalEdit]", {
        "Type": str(h.type), "Width": str(h.width), "Height": str(h.height), "Items": str(len(rcb.items)),
        "Links": str(len(rcb.links)), "Start": str(h.start), "Name": h.name, "Port": str(h.port),
        "Ctrl": str(h.ctrl),
    })]
    for i, it in enumerate(rcb.items):
        out.append((f"[Item{i}]", {
            "Name": it.name, "Width": str(it.width), "Height": str(it.height), "Left": str(it.left),
            "Top": str(it.top), "Color": str(it.color), "Type": str(it.type),
            "Prm": ",".join(map(str, it.prm)),
        }))
    for i, ln in enumerate(rcb.links):
        out.append((f"[Link{i}]", {
            "Main": str(ln.main), "Origin": str(ln.origin), "Final": str(ln.final),
            "Point": ",".join(map(str, ln.point)),
        }))
    return out


def _canonical(text: str) -> str:
    """Canonical spelling of an integer or integer-list text (to compare a stored spelling's meaning)."""
    if text == "":
        return ""
    return ",".join(str(int(p)) for p in text.split(","))


def _check_name(where: str, what: str, name: str) -> None:
    """Refuse a name an RCB file cannot hold on its line (``ValueError`` naming ``what``)."""
    if "\r" in name or "\n" in name:
        raise ValueError(f"{where}: the {what} {name!r} contains a line break")
    if any(unicodedata.category(c) == "Cc" for c in name):
        raise ValueError(f"{where}: the {what} {name!r} contains a control character")
    try:
        name.encode(ENCODING)
    except UnicodeEncodeError as e:
        raise ValueError(f"{where}: the {what} {name!r} has a character CP932 cannot encode: "
                         f"{name[e.start]!r}") from None


def _check_item(where: str, i: int, it: RcbItem) -> None:
    """Refuse an item whose type, speed or channel values an RCB file cannot hold (``ValueError``)."""
    lowest = 0 if it.type == ITEM_SCENARIO else MIN_SPEED
    if it.type not in ITEM_TYPES:
        raise ValueError(f"{where}: item {i} ({it.name!r}) Type {it.type} is not one of "
                         f"{', '.join(map(str, ITEM_TYPES))}")
    if not lowest <= it.speed <= MAX_SPEED:
        raise ValueError(f"{where}: item {i} ({it.name!r}) speed {it.speed} is outside "
                         f"{lowest}…{MAX_SPEED}")
    bad = [v for v in it.channels if not 0 <= v <= MAX_CHANNEL_VALUE]
    if bad:
        raise ValueError(f"{where}: item {i} ({it.name!r}) channel value {bad[0]} is outside "
                         f"0…{MAX_CHANNEL_VALUE}")


def _check_writable(rcb: RcbFile) -> None:
    where = rcb.source or "RCB value"
    names = [("motion name", rcb.header.name)] + [(f"item {i} name", it.name) for i,
                                                  it in enumerate(rcb.items)]
    for what, name in names:
        _check_name(where, what, name)
    if rcb.items and not 0 <= rcb.header.start < len(rcb.items):
        raise ValueError(f"{where}: start {rcb.header.start} is not an item index 0…{len(rcb.items) - 1}")
    h = rcb.header
    if h.type not in FILE_TYPES or not 0 <= h.port <= MAX_PORT or not 0 <= h.ctrl <= MAX_CTRL:
        raise ValueError(f"{where}: Type {h.type}, Port {h.port}, Ctrl {h.ctrl}: expected Type one of "
                         f"{', '.join(map(str, FILE_TYPES))}, Port 0…{MAX_PORT}, Ctrl 0…{MAX_CTRL}")
    for i, it in enumerate(rcb.items):
        _check_item(where, i, it)
    for i, ln in enumerate(rcb.links):
        for what, v in (("origin", ln.origin), ("final", ln.final)):
            if not 0 <= v < len(rcb.items):
                raise ValueError(f"{where}: link {i} {what} {v} is not an item index 0…{len(rcb.items) - 1}")
        if len(ln.point) % 2:
            raise ValueError(f"{where}: link {i} point must hold x,y pairs, got {len(ln.point)} integers")


def format_rcb(rcb: RcbFile) -> bytes:
    """The bytes of ``rcb``: in its parsed layout if it has one, else in the canonical layout
    (CRLF, keys in Kondo's order, one empty line after every section)."""
    _check_writable(rcb)
    layout = rcb.layout or RcbLayout()
    nl = layout.newline
    sections = _section_values(rcb)
    lines: list[str] = []
    for s, (title, values) in enumerate(sections):
        lines.append(title)
        canonical_keys = tuple(values)
        order = layout.key_orders[s] if s < len(layout.key_orders) else canonical_keys
        if sorted(order) != sorted(canonical_keys):
            order = canonical_keys
        for key in order:
            text = values[key]
            spelled = layout.spellings.get((s, key))
            if spelled is not None and key != "Name" and _canonical(spelled) == text:
                text = spelled
            lines.append(f"{key}={text}")
        blanks = layout.blank_after[s] if s < len(layout.blank_after) else 1
        lines.extend([""] * blanks)
    text = nl.join(lines) + (nl if layout.final_newline else "")
    return text.encode(ENCODING)


def write_rcb(rcb: RcbFile, path: str | Path | None = None) -> bytes:
    """Serialise ``rcb`` (see :func:`format_rcb`); write the bytes to ``path`` if given; return them."""
    data = format_rcb(rcb)
    if path is not None:
        Path(path).write_bytes(data)
    return data


def chain_links(n_items: int, main: int = 0) -> tuple[RcbLink, ...]:
    """Links ``0 → 1 → … → n_items-1`` (the structure of a straight motion)."""
    return tuple(RcbLink(origin=k, final=k + 1, main=main) for k in range(n_items - 1))

