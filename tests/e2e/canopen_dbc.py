#!/usr/bin/env python3
"""An independent reader of a CANopen bus: the DBC, the EDS and a candump log, and a decoder
of a whole session by the DBC and by CiA 301 (no wtsim code; the standard library only,
cantools optionally for a cross-check of the DBC reading).

    import canopen_dbc as co
    dbc = co.read_dbc("config/can/wtsim.dbc")
    eds = co.read_eds("config/can/wtsim-drive.eds")
    frames = co.read_candump("bus.log")
    session = co.decode_session(frames, dbc, eds)
    assert not session.unexplained, session.unexplained

The API:
  read_dbc(path) -> Dbc              messages by frame id, each with its signals
  decode(dbc, frame_id, data) -> dict | None
                                     the signal values of one frame (None: a frame id not in
                                     the DBC, or a length other than the message's)
  read_eds(path) -> Eds              {(index, subindex): entry} (a dict) by CiA 306
  eds_value(text, node_id) -> int    an EDS number ($NODEID+0x180, 0x.., decimal, octal)
  read_candump(path) -> [CanFrame]   `candump -L` lines
  decode_session(frames, dbc, eds) -> Session
                                     every frame decoded: PDO, NMT, SYNC, heartbeat and EMCY by
                                     the DBC, SDO by CiA 301 (transfers, object names from the
                                     EDS, abort codes), and what it cannot explain
  cantools_cross_check(path, dbc)    None when cantools is not installed, else a list of
                                     differences between cantools' reading and read_dbc's

Run as a program it prints the decoded session:  canopen_dbc.py DBC EDS CANDUMP_LOG
"""
import collections
import dataclasses
import re
import struct
import sys

# ---------------------------------------------------------------------------------------------
# DBC


@dataclasses.dataclass
class Signal:
    """One SG_ line. start is the DBC start bit (the LSB for little-endian signals, the MSB in
    the DBC's sawtooth numbering for big-endian ones); scale and offset give the physical value
    raw * scale + offset. multiplexer: True for the multiplexor switch (M), an int for a
    multiplexed signal (mN), None otherwise. value_type: 'int', 'float32' or 'float64'
    (SIG_VALTYPE_)."""

    name: str
    start: int
    length: int
    little_endian: bool
    signed: bool
    scale: float
    offset: float
    minimum: float
    maximum: float
    unit: str
    receivers: list
    multiplexer: object = None
    value_type: str = "int"
    comment: str = ""
    choices: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class Message:
    """One BO_ with its signals (in file order). frame_id is the 11- or 29-bit CAN id."""

    frame_id: int
    name: str
    length: int
    sender: str
    extended: bool = False
    signals: list = dataclasses.field(default_factory=list)
    comment: str = ""
    attributes: dict = dataclasses.field(default_factory=dict)

    def signal(self, name):
        """The signal called name (KeyError when there is none)."""
        for s in self.signals:
            if s.name == name:
                return s
        raise KeyError(f"{self.name} has no signal {name}")


@dataclasses.dataclass
class Dbc:
    """A DBC file's content: messages {frame_id: Message}, nodes (BU_), the file comment and
    the database attributes (BA_ without an object)."""

    version: str = ""
    nodes: list = dataclasses.field(default_factory=list)
    messages: dict = dataclasses.field(default_factory=dict)
    comment: str = ""
    node_comments: dict = dataclasses.field(default_factory=dict)
    attributes: dict = dataclasses.field(default_factory=dict)

    def message(self, name):
        """The message called name (KeyError when there is none)."""
        for m in self.messages.values():
            if m.name == name:
                return m
        raise KeyError(f"no message {name}")


_STRING = r'"((?:[^"\\]|\\.)*)"'
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_SG = re.compile(
    r"^SG_\s+(\w+)\s*(M|m\d+M?)?\s*:\s*(\d+)\s*\|\s*(\d+)\s*@\s*([01])\s*([+-])\s*"
    r"\(\s*(" + _NUMBER + r")\s*,\s*(" + _NUMBER + r")\s*\)\s*"
    r"\[\s*(" + _NUMBER + r")\s*\|\s*(" + _NUMBER + r")\s*\]\s*" + _STRING + r"\s*(.*)$"
)
_BO = re.compile(r"^BO_\s+(\d+)\s+(\w+)\s*:\s*(\d+)\s+(\w+)\s*$")


def _unescape(s):
    return re.sub(r"\\(.)", r"\1", s)


def _number(text):
    v = float(text)
    return int(v) if v.is_integer() and re.fullmatch(r"[-+]?\d+", text) else v


def _logical_lines(text):
    """Physical lines joined while a string is open (a CM_ may span lines)."""
    out, cur = [], None
    for n, line in enumerate(text.splitlines(), 1):
        if cur is None:
            cur = [n, line]
        else:
            cur[1] += "\n" + line
        quotes = len(re.findall(r'(?<!\\)"', cur[1]))
        if quotes % 2 == 0:
            out.append(tuple(cur))
            cur = None
    if cur is not None:
        raise ValueError(f"DBC line {cur[0]}: a string is not closed")
    return out


def read_dbc(path):
    """Reads a DBC file (Vector's format): BU_, BO_, SG_ (Intel @1 and Motorola @0 byte order,
    signedness, factor, offset, range, unit, receivers, multiplexing), CM_, VAL_, BA_ and
    SIG_VALTYPE_. Raises ValueError (with the line number) on a line it cannot read."""
    with open(path, encoding="utf-8", errors="replace") as f:
        text = f.read()
    db = Dbc()
    current = None
    in_ns = False
    for n, line in _logical_lines(text):
        stripped = line.strip()
        if in_ns:
            if line[:1] in (" ", "\t") and re.fullmatch(r"\w+", stripped):
                continue
            in_ns = False
        if not stripped or stripped.startswith("//"):
            continue
        word = stripped.split(None, 1)[0].rstrip(":")
        try:
            if word == "VERSION":
                db.version = _unescape(re.match(r"VERSION\s+" + _STRING, stripped).group(1))
            elif word == "NS_":
                in_ns = True
            elif word in ("BS_",):
                pass
            elif word == "BU_":
                db.nodes = stripped.split(":", 1)[1].split()
            elif word == "BO_":
                m = _BO.match(stripped)
                if not m:
                    raise ValueError("malformed BO_")
                raw_id = int(m.group(1))
                extended = bool(raw_id & 0x80000000)
                fid = raw_id & 0x1FFFFFFF
                if fid in db.messages:
                    raise ValueError(f"frame id {fid:#x} defined twice")
                current = Message(fid, m.group(2), int(m.group(3)), m.group(4), extended)
                db.messages[fid] = current
            elif word == "SG_":
                m = _SG.match(stripped)
                if not m or current is None:
                    raise ValueError("malformed SG_ (or one before any BO_)")
                mux = m.group(2)
                if mux == "M":
                    mux = True
                elif mux:
                    mux = int(re.match(r"m(\d+)", mux).group(1))
                receivers = [r for r in re.split(r"[\s,]+", m.group(12).strip()) if r]
                s = Signal(m.group(1), int(m.group(3)), int(m.group(4)), m.group(5) == "1",
                           m.group(6) == "-", float(m.group(7)), float(m.group(8)),
                           float(m.group(9)), float(m.group(10)), _unescape(m.group(11)),
                           receivers, mux)
                if s.length < 1 or s.length > 64:
                    raise ValueError(f"signal {s.name}: length {s.length}")
                if any(o.name == s.name for o in current.signals):
                    raise ValueError(f"signal {s.name} twice in {current.name}")
                current.signals.append(s)
            elif word == "CM_":
                _read_comment(db, stripped)
            elif word == "VAL_":
                m = re.match(r"VAL_\s+(\d+)\s+(\w+)\s+(.*);\s*$", stripped, re.S)
                if m:  # (VAL_ of an environment variable has no frame id: not kept)
                    fid = int(m.group(1)) & 0x1FFFFFFF
                    sig = db.messages[fid].signal(m.group(2))
                    for v, t in re.findall(r"(" + _NUMBER + r")\s+" + _STRING, m.group(3)):
                        sig.choices[int(float(v))] = _unescape(t)
            elif word == "SIG_VALTYPE_":
                m = re.match(r"SIG_VALTYPE_\s+(\d+)\s+(\w+)\s*:?\s*([0-3])\s*;", stripped)
                sig = db.messages[int(m.group(1)) & 0x1FFFFFFF].signal(m.group(2))
                sig.value_type = {"0": "int", "1": "float32", "2": "float64"}[m.group(3)]
            elif word == "BA_":
                _read_attribute(db, stripped)
            # Every other statement (BA_DEF_, BA_DEF_DEF_, VAL_TABLE_, BO_TX_BU_, ...) carries
            # nothing the decoding needs.
        except (ValueError, KeyError, AttributeError) as e:
            raise ValueError(f"{path}:{n}: {e}: {stripped[:80]}") from None
    return db


def _read_comment(db, s):
    m = re.match(r"CM_\s+" + _STRING + r"\s*;\s*$", s, re.S)
    if m:
        db.comment = _unescape(m.group(1))
        return
    m = re.match(r"CM_\s+BU_\s+(\w+)\s+" + _STRING + r"\s*;\s*$", s, re.S)
    if m:
        db.node_comments[m.group(1)] = _unescape(m.group(2))
        return
    m = re.match(r"CM_\s+BO_\s+(\d+)\s+" + _STRING + r"\s*;\s*$", s, re.S)
    if m:
        db.messages[int(m.group(1)) & 0x1FFFFFFF].comment = _unescape(m.group(2))
        return
    m = re.match(r"CM_\s+SG_\s+(\d+)\s+(\w+)\s+" + _STRING + r"\s*;\s*$", s, re.S)
    if m:
        db.messages[int(m.group(1)) & 0x1FFFFFFF].signal(m.group(2)).comment = _unescape(m.group(3))
        return
    if re.match(r"CM_\s+EV_\s", s):
        return
    raise ValueError("malformed CM_")


def _read_attribute(db, s):
    m = re.match(r'BA_\s+"(\w+)"\s+BO_\s+(\d+)\s+(.*?)\s*;\s*$', s)
    if m:
        db.messages[int(m.group(2)) & 0x1FFFFFFF].attributes[m.group(1)] = _attr_value(m.group(3))
        return
    m = re.match(r'BA_\s+"(\w+)"\s+(' + _NUMBER + "|" + _STRING + r")\s*;\s*$", s)
    if m:
        db.attributes[m.group(1)] = _attr_value(m.group(2))
    # BA_ of nodes, signals and environment variables: not kept.


def _attr_value(text):
    text = text.strip()
    if text.startswith('"'):
        return _unescape(text[1:-1])
    return _number(text)


def _raw_bits(sig, data):
    if sig.little_endian:
        raw = int.from_bytes(data, "little")
        if sig.start + sig.length > 8 * len(data):
            raise ValueError(f"signal {sig.name} does not fit in {len(data)} bytes")
        return (raw >> sig.start) & ((1 << sig.length) - 1)
    # Motorola: start is the MSB, bits numbered 7..0 within byte 0, 15..8 within byte 1, ...
    msb = (sig.start // 8) * 8 + (7 - sig.start % 8)  # its position from the first bit sent
    total = 8 * len(data)
    if msb + sig.length > total:
        raise ValueError(f"signal {sig.name} does not fit in {len(data)} bytes")
    raw = int.from_bytes(data, "big")
    return (raw >> (total - msb - sig.length)) & ((1 << sig.length) - 1)


def signal_value(sig, data):
    """The physical value of sig in the frame bytes data: an int when the raw value is an
    integer and scale/offset keep it one, else a float."""
    raw = _raw_bits(sig, data)
    if sig.value_type == "float32":
        v = struct.unpack("<f", raw.to_bytes(4, "little"))[0]
    elif sig.value_type == "float64":
        v = struct.unpack("<d", raw.to_bytes(8, "little"))[0]
    else:
        if sig.signed and raw >> (sig.length - 1):
            raw -= 1 << sig.length
        v = raw
    if sig.scale == 1 and sig.offset == 0:
        return v
    phys = v * sig.scale + sig.offset
    if isinstance(v, int) and float(sig.scale).is_integer() and float(sig.offset).is_integer():
        return int(phys)
    return phys


def decode(dbc, frame_id, data):
    """The signal values {name: value} of one frame by the DBC. data: the payload (bytes or a
    list of ints). Returns None when frame_id is not in the DBC or the payload's length is not
    the message's (a DBC describes frames of one length). A multiplexed signal appears only
    when the multiplexor selects it."""
    msg = dbc.messages.get(frame_id)
    data = bytes(data)
    if msg is None or len(data) != msg.length:
        return None
    out = {}
    switch = None
    for s in msg.signals:
        if s.multiplexer is True:
            switch = signal_value(s, data)
            out[s.name] = switch
    for s in msg.signals:
        if s.multiplexer is True:
            continue
        if isinstance(s.multiplexer, int) and not isinstance(s.multiplexer, bool):
            if s.multiplexer != switch:
                continue
        out[s.name] = signal_value(s, data)
    return out


def cantools_cross_check(path, dbc=None):
    """Reads path with cantools as well (strict=False: the statusword's bit signals overlap the
    word) and compares what both readings say of every message and signal. None when cantools
    is not installed; else a list of differences (empty: they agree)."""
    try:
        import cantools  # noqa: PLC0415 (optional)
    except ImportError:
        return None
    dbc = dbc or read_dbc(path)
    other = cantools.database.load_file(path, strict=False)
    diffs = []
    theirs = {m.frame_id: m for m in other.messages}
    if set(theirs) != set(dbc.messages):
        diffs.append(f"frame ids differ: {sorted(set(theirs) ^ set(dbc.messages))}")
    for fid, m in dbc.messages.items():
        t = theirs.get(fid)
        if t is None:
            continue
        if (t.name, t.length) != (m.name, m.length):
            diffs.append(f"{fid:#x}: {t.name}/{t.length} vs {m.name}/{m.length}")
        tsig = {s.name: s for s in t.signals}
        for s in m.signals:
            o = tsig.get(s.name)
            if o is None:
                diffs.append(f"{m.name}: cantools lacks {s.name}")
                continue
            mine = (s.start, s.length, s.little_endian, s.signed, s.scale, s.offset)
            their = (o.start, o.length, o.byte_order == "little_endian", o.is_signed,
                     o.scale, o.offset)
            if mine != their:
                diffs.append(f"{m.name}.{s.name}: {their} vs {mine}")
    return diffs


# ---------------------------------------------------------------------------------------------
# EDS (CiA 306)

DATA_TYPES = {
    0x0001: ("BOOLEAN", 1, False), 0x0002: ("INTEGER8", 1, True),
    0x0003: ("INTEGER16", 2, True), 0x0004: ("INTEGER32", 4, True),
    0x0005: ("UNSIGNED8", 1, False), 0x0006: ("UNSIGNED16", 2, False),
    0x0007: ("UNSIGNED32", 4, False), 0x0008: ("REAL32", 4, True),
    0x0009: ("VISIBLE_STRING", None, False), 0x000A: ("OCTET_STRING", None, False),
    0x000B: ("UNICODE_STRING", None, False), 0x000F: ("DOMAIN", None, False),
    0x0010: ("INTEGER24", 3, True), 0x0011: ("REAL64", 8, True),
    0x0015: ("INTEGER64", 8, True), 0x0016: ("UNSIGNED24", 3, False),
    0x001B: ("UNSIGNED64", 8, False),
}
ACCESS_TYPES = ("ro", "wo", "rw", "rww", "rwr", "const")
OBJECT_TYPES = {0x2: "DOMAIN", 0x5: "DEFTYPE", 0x6: "DEFSTRUCT", 0x7: "VAR", 0x8: "ARRAY",
                0x9: "RECORD"}
OBJECT_LISTS = ("MandatoryObjects", "OptionalObjects", "ManufacturerObjects")


class Eds(dict):
    """{(index, subindex): entry}, an entry a dict with ParameterName, ObjectType (0x7 for a
    sub-object), DataType (int), AccessType (lower case), DefaultValue (the text as written,
    '' when absent), PDOMapping (bool), LowLimit and HighLimit (text or None), and ObjectName /
    ObjectList (the object's name and the list that names it). Also:
      objects      {index: {ParameterName, ObjectType, SubNumber, ObjectList}}
      file_info, device_info, dummy_usage   their sections {key: value}
      sections     every section {NAME (upper case): {key: value}} as read."""

    def __init__(self):
        super().__init__()
        self.objects = {}
        self.file_info = {}
        self.device_info = {}
        self.dummy_usage = {}
        self.sections = {}


def eds_value(text, node_id=None):
    """An EDS integer (CiA 306): decimal, 0x hexadecimal, or octal with a leading 0, with an
    optional $NODEID term added ($NODEID+0x180, 0x180+$NODEID). node_id None with a $NODEID
    raises ValueError."""
    t = text.strip().replace(" ", "")
    total = 0
    for term in filter(None, re.split(r"\+(?=\$|0x|0X|\d)", t)):
        if term.upper() == "$NODEID":
            if node_id is None:
                raise ValueError(f"{text!r} needs a node id")
            total += node_id
        elif re.fullmatch(r"[-+]?0[xX][0-9A-Fa-f]+", term):
            total += int(term, 16)
        elif re.fullmatch(r"[-+]?0[0-7]+", term):
            total += int(term, 8)
        elif re.fullmatch(r"[-+]?\d+", term):
            total += int(term, 10)
        else:
            raise ValueError(f"not an EDS integer: {text!r}")
    return total


def default_value(entry, node_id=None):
    """An entry's DefaultValue as its type says: int (integers, BOOLEAN; $NODEID resolved with
    node_id), float (REAL32/64), str (strings, DOMAIN), None when absent."""
    text = entry.get("DefaultValue", "")
    dt = entry.get("DataType")
    if dt in (0x0009, 0x000A, 0x000B, 0x000F):
        return text
    if text.strip() == "":
        return None
    if dt in (0x0008, 0x0011):
        return float(text)
    return eds_value(text, node_id)


def _read_ini(path):
    sections = collections.OrderedDict()
    current = None
    with open(path, encoding="latin-1") as f:
        for n, raw in enumerate(f, 1):
            line = raw.strip()
            if not line or line.startswith(";"):
                continue
            m = re.fullmatch(r"\[([^\]]+)\]", line)
            if m:
                name = m.group(1).strip().upper()
                if name in sections:
                    raise ValueError(f"{path}:{n}: section [{m.group(1)}] twice")
                current = sections[name] = {}
                continue
            if current is None or "=" not in line:
                raise ValueError(f"{path}:{n}: not a key=value line in a section: {line!r}")
            key, value = line.split("=", 1)
            key = key.strip().upper()
            if key in current:
                raise ValueError(f"{path}:{n}: key {key} twice in its section")
            current[key] = value.strip()
    return sections


def _entry(sec, where):
    get = sec.get
    if get("PARAMETERNAME") is None:
        raise ValueError(f"{where}: no ParameterName")
    if get("DATATYPE") is None or get("ACCESSTYPE") is None:
        raise ValueError(f"{where}: DataType and AccessType are required")
    access = get("ACCESSTYPE").lower()
    if access not in ACCESS_TYPES:
        raise ValueError(f"{where}: AccessType {access!r} is none of CiA 306's")
    pdo = get("PDOMAPPING") or "0"
    if pdo not in ("0", "1"):
        raise ValueError(f"{where}: PDOMapping {pdo!r} is not 0 or 1")
    return {"ParameterName": get("PARAMETERNAME"),
            "ObjectType": eds_value(sec.get("OBJECTTYPE", "0x7")),
            "DataType": eds_value(get("DATATYPE")),
            "AccessType": access,
            "DefaultValue": sec.get("DEFAULTVALUE", ""),
            "PDOMapping": pdo == "1",
            "LowLimit": sec.get("LOWLIMIT"),
            "HighLimit": sec.get("HIGHLIMIT")}


def read_eds(path):
    """Reads an EDS (CiA 306): the objects named by [MandatoryObjects], [OptionalObjects] and
    [ManufacturerObjects] (SupportedObjects=N, then 1..N=index), each from its section [XXXX]:
    a VAR (or DOMAIN) is one entry at subindex 0; an ARRAY or RECORD has SubNumber entries in
    [XXXXsubY] (Y in hex), or CompactSubObj=N (sub0 plus N entries like the object, names from
    [XXXXName]). Raises ValueError on what CiA 306 does not allow: a listed object without its
    section, an index listed twice, a count that does not match, a sub-object without
    DataType/AccessType, an unknown AccessType. Returns an Eds (a dict keyed (index, sub))."""
    sections = _read_ini(path)
    eds = Eds()
    eds.sections = sections
    eds.file_info = dict(sections.get("FILEINFO", {}))
    eds.device_info = dict(sections.get("DEVICEINFO", {}))
    eds.dummy_usage = dict(sections.get("DUMMYUSAGE", {}))
    for lst in OBJECT_LISTS:
        sec = sections.get(lst.upper())
        if sec is None:
            if lst == "MandatoryObjects":
                raise ValueError(f"{path}: no [MandatoryObjects]")
            continue
        count = eds_value(sec.get("SUPPORTEDOBJECTS", "0"))
        keys = {k for k in sec if k != "SUPPORTEDOBJECTS"}
        if keys != {str(i) for i in range(1, count + 1)}:
            raise ValueError(f"{path}: [{lst}] lists {sorted(keys)}, SupportedObjects={count}")
        for i in range(1, count + 1):
            index = eds_value(sec[str(i)])
            if index in eds.objects:
                raise ValueError(f"{path}: object {index:04X} listed twice")
            _read_object(eds, sections, path, index, lst)
    return eds


def _read_object(eds, sections, path, index, lst):
    name = f"{index:04X}"
    sec = sections.get(name)
    if sec is None:
        raise ValueError(f"{path}: [{lst}] lists {name} but there is no [{name}]")
    where = f"{path}: [{name}]"
    otype = eds_value(sec.get("OBJECTTYPE", "0x7"))
    if otype not in OBJECT_TYPES:
        raise ValueError(f"{where}: ObjectType {otype:#x}")
    if "PARAMETERNAME" not in sec:
        raise ValueError(f"{where}: no ParameterName")
    obj = {"ParameterName": sec["PARAMETERNAME"], "ObjectType": otype, "ObjectList": lst,
           "SubNumber": None}
    eds.objects[index] = obj

    def add(sub, entry):
        entry["ObjectName"] = obj["ParameterName"]
        entry["ObjectList"] = lst
        eds[(index, sub)] = entry

    if otype in (0x7, 0x2, 0x5):
        add(0, _entry(sec, where))
        return
    compact = eds_value(sec.get("COMPACTSUBOBJ", "0"))
    if compact:
        add(0, {"ParameterName": "Highest sub-index supported", "ObjectType": 0x7,
                "DataType": 0x0005, "AccessType": "ro", "DefaultValue": f"0x{compact:X}",
                "PDOMapping": False, "LowLimit": None, "HighLimit": None})
        names = sections.get(name + "NAME", {})
        values = sections.get(name + "VALUE", {})
        for s in range(1, compact + 1):
            e = _entry({**sec, "DEFAULTVALUE": values.get(str(s), sec.get("DEFAULTVALUE", ""))},
                       f"{where} compact {s}")
            e["ObjectType"] = 0x7
            e["ParameterName"] = names.get(str(s), f"{sec['PARAMETERNAME']}{s}")
            add(s, e)
        obj["SubNumber"] = compact + 1
        return
    subs = {}
    for sname, ssec in sections.items():
        m = re.fullmatch(name + r"SUB([0-9A-F]+)", sname)
        if m:
            subs[int(m.group(1), 16)] = ssec
    declared = sec.get("SUBNUMBER")
    if declared is None:
        raise ValueError(f"{where}: an ARRAY/RECORD needs SubNumber")
    obj["SubNumber"] = eds_value(declared)
    if obj["SubNumber"] != len(subs):
        raise ValueError(f"{where}: SubNumber={obj['SubNumber']} but {len(subs)} sub-objects")
    for sub in sorted(subs):
        add(sub, _entry(subs[sub], f"{path}: [{name}sub{sub:X}]"))


# ---------------------------------------------------------------------------------------------
# candump -L

CanFrame = collections.namedtuple(
    "CanFrame", "time time_us interface can_id data rtr extended fd line")
CanFrame.__doc__ = """One candump -L line: time (s, float) and time_us (exact, int), interface,
can_id (11- or 29-bit), data (bytes; empty for an RTR), rtr, extended (8 hex digits), fd (##),
line (its number in the file)."""

_CANDUMP = re.compile(
    r"^\((\d+)\.(\d{6})\)\s+(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#(.*?)\s*$")


def read_candump(path):
    """Reads a `candump -L` log: "(1700000000.123456) vcan0 201#0F000100", "201#R" (remote
    request, optionally with its length "201#R4"), an empty payload "080#", 29-bit ids (8 hex
    digits) and CAN FD "123##<flags><data>". Blank lines are skipped; anything else raises
    ValueError naming the line."""
    frames = []
    with open(path) as f:
        for n, raw in enumerate(f, 1):
            line = raw.strip()
            if not line:
                continue
            m = _CANDUMP.match(line)
            if not m:
                raise ValueError(f"{path}:{n}: not a candump -L line: {line!r}")
            sec, usec, iface, ident, payload = m.groups()
            extended = len(ident) == 8
            rtr = fd = False
            if payload.startswith("#"):
                fd = True
                payload = payload[2:]  # the flags nibble
            elif payload[:1] in ("R", "r"):
                rtr = True
                if not re.fullmatch(r"[Rr][0-8]?", payload):
                    raise ValueError(f"{path}:{n}: bad remote request {payload!r}")
                payload = ""
            if len(payload) % 2 or not re.fullmatch(r"[0-9A-Fa-f]*", payload):
                raise ValueError(f"{path}:{n}: bad payload {payload!r}")
            data = bytes.fromhex(payload)
            if len(data) > (64 if fd else 8):
                raise ValueError(f"{path}:{n}: {len(data)} bytes")
            t_us = int(sec) * 1_000_000 + int(usec)
            frames.append(CanFrame(t_us / 1e6, t_us, iface, int(ident, 16), data, rtr, extended,
                                   fd, n))
    return frames


# ---------------------------------------------------------------------------------------------
# CiA 301: the session

ABORT_CODES = {
    0x05030000: "Toggle bit not alternated",
    0x05040000: "SDO protocol timed out",
    0x05040001: "Client/server command specifier not valid or unknown",
    0x05040002: "Invalid block size (block mode only)",
    0x05040003: "Invalid sequence number (block mode only)",
    0x05040004: "CRC error (block mode only)",
    0x05040005: "Out of memory",
    0x06010000: "Unsupported access to an object",
    0x06010001: "Attempt to read a write only object",
    0x06010002: "Attempt to write a read only object",
    0x06020000: "Object does not exist in the object dictionary",
    0x06040041: "Object cannot be mapped to the PDO",
    0x06040042: "The number and length of the objects to be mapped would exceed PDO length",
    0x06040043: "General parameter incompatibility reason",
    0x06040047: "General internal incompatibility in the device",
    0x06060000: "Access failed due to a hardware error",
    0x06070010: "Data type does not match, length of service parameter does not match",
    0x06070012: "Data type does not match, length of service parameter too high",
    0x06070013: "Data type does not match, length of service parameter too low",
    0x06090011: "Sub-index does not exist",
    0x06090030: "Invalid value for parameter (download only)",
    0x06090031: "Value of parameter written too high (download only)",
    0x06090032: "Value of parameter written too low (download only)",
    0x06090036: "Maximum value is less than minimum value",
    0x060A0023: "Resource not available: SDO connection",
    0x08000000: "General error",
    0x08000020: "Data cannot be transferred or stored to the application",
    0x08000021: "Data cannot be transferred or stored to the application because of local control",
    0x08000022: "Data cannot be transferred or stored to the application because of the present "
                "device state",
    0x08000023: "Object dictionary dynamic generation fails or no object dictionary is present",
    0x08000024: "No data available",
}
NMT_COMMANDS = {0x01: "start", 0x02: "stop", 0x80: "enter pre-operational", 0x81: "reset node",
                0x82: "reset communication"}
NMT_STATES = {0x00: "boot-up", 0x04: "stopped", 0x05: "operational", 0x7F: "pre-operational"}


def abort_text(code):
    """CiA 301's text for an SDO abort code."""
    return ABORT_CODES.get(code, "unknown abort code")


def cob_kind(can_id):
    """(kind, node id) of an 11-bit COB-ID by CiA 301's predefined connection set: NMT, SYNC,
    EMCY, TIME, TPDO1..4, RPDO1..4, SDO response (server to client), SDO request, heartbeat;
    (None, node) for an id outside it."""
    node = can_id & 0x7F
    fc = can_id >> 7
    if can_id == 0x000:
        return "NMT", 0
    if can_id == 0x080:
        return "SYNC", 0
    if can_id == 0x100:
        return "TIME", 0
    if node == 0:
        return None, 0
    kinds = {1: "EMCY", 3: "TPDO1", 4: "RPDO1", 5: "TPDO2", 6: "RPDO2", 7: "TPDO3", 8: "RPDO3",
             9: "TPDO4", 10: "RPDO4", 11: "SDO response", 12: "SDO request", 14: "heartbeat"}
    return kinds.get(fc), node


@dataclasses.dataclass
class SdoTransfer:
    """One SDO transfer as the frames showed it. kind 'upload' (read) or 'download' (write);
    name: 'object name' or 'object name: sub-object name' from the EDS (None: not in it);
    data: the bytes transferred (so far); value: data as the EDS type says (int, str) when the
    transfer succeeded; result 'ok', 'abort' (abort_code, aborted_by 'client'/'server') or
    'open' (the log ended first); frames: indexes into the session's frames."""

    node: int
    kind: str
    index: int
    subindex: int
    name: object
    start_time: float
    expedited: bool = True
    size: object = None  # indicated by the initiate frame
    data: bytes = b""
    value: object = None
    result: str = "open"
    abort_code: int = 0
    aborted_by: str = ""
    end_time: object = None
    frames: list = dataclasses.field(default_factory=list)

    def __str__(self):
        what = f"node {self.node} SDO {self.kind} {self.index:04X}:{self.subindex:02X}"
        what += f" ({self.name})" if self.name else " (not in the EDS)"
        if self.result == "abort":
            return (f"{what} aborted by the {self.aborted_by}: 0x{self.abort_code:08X} "
                    f"({abort_text(self.abort_code)})")
        if self.result == "open":
            return f"{what} unfinished"
        v = self.value if self.value is not None else self.data.hex()
        if isinstance(v, int):
            v = f"{v} (0x{v & 0xFFFFFFFFFFFFFFFF:X})"
        return f"{what} {'=' if self.kind == 'download' else '->'} {v}"


@dataclasses.dataclass
class Event:
    """One frame decoded: kind (cob_kind()), node, message (the DBC's name, None when the id
    is not in the DBC), signals (the DBC's values), text (one readable line), and for SDO
    frames sdo (the transfer it belongs to)."""

    i: int
    time: float
    can_id: int
    data: bytes
    kind: object
    node: int
    message: object = None
    signals: dict = dataclasses.field(default_factory=dict)
    text: str = ""
    sdo: object = None


@dataclasses.dataclass
class Session:
    """decode_session()'s answer: events (one per frame, in order), sdo (the transfers, in the
    order they began), and unexplained [(frame index, time, can_id, data, reason)]: the frames
    it cannot explain, and the transfers left open (at their last frame)."""

    events: list = dataclasses.field(default_factory=list)
    sdo: list = dataclasses.field(default_factory=list)
    unexplained: list = dataclasses.field(default_factory=list)

    def by_kind(self, kind, node=None):
        """The events of one kind (and node)."""
        return [e for e in self.events if e.kind == kind and (node is None or e.node == node)]


def _sdo_name(eds, index, sub):
    obj = eds.objects.get(index) if eds is not None else None
    if obj is None:
        return None
    entry = eds.get((index, sub))
    if entry is None:
        return None
    if obj["ObjectType"] in (0x8, 0x9):
        return f"{obj['ParameterName']}: {entry['ParameterName']}"
    return obj["ParameterName"]


def _typed(entry, data):
    dt = entry["DataType"]
    name, size, signed = DATA_TYPES.get(dt, ("?", None, False))
    if dt in (0x0009,):
        return data.decode("latin-1")
    if dt == 0x0008 and len(data) == 4:
        return struct.unpack("<f", data)[0]
    if dt == 0x0011 and len(data) == 8:
        return struct.unpack("<d", data)[0]
    if size is None or len(data) != size:
        return None
    return int.from_bytes(data, "little", signed=signed)


class _SdoChannel:
    """The SDO state of one server (node): the transfer in progress and what is expected."""

    def __init__(self, node):
        self.node = node
        self.t = None  # SdoTransfer in progress
        self.expect = None  # 'initiate', 'segment response', 'segment request'
        self.toggle = 0
        self.last = False  # the last download segment was sent
        self.finished = None  # the transfer the last frame finished


def _le(b):
    return int.from_bytes(b, "little")


def _sdo_frame(ch, ev, session, eds, request):
    """Decodes one SDO frame into ch's transfer; returns None or the reason it is unexplained."""
    d = ev.data
    if len(d) != 8:
        return f"SDO frame of {len(d)} bytes (CiA 301: always 8)"
    cmd = d[0]
    cs = cmd >> 5
    index, sub = d[1] | d[2] << 8, d[3]
    t = ch.t

    def begin(kind):
        nonlocal t
        reason = None
        if ch.t is not None and ch.t.result == "open":
            reason = (f"node {ch.node}: a new SDO request while {ch.t.index:04X}:"
                      f"{ch.t.subindex:02X} awaits its answer")
            ch.t.result = "abort"
            ch.t.aborted_by = "client (replaced)"
        t = SdoTransfer(ch.node, kind, index, sub, _sdo_name(eds, index, sub), ev.time)
        ch.t = t
        session.sdo.append(t)
        t.frames.append(ev.i)
        ev.sdo = t
        return reason

    def finish(result):
        t.result = result
        t.end_time = ev.time
        ch.expect = None
        ch.finished = t
        if result == "ok":
            entry = eds.get((t.index, t.subindex)) if eds is not None else None
            if entry is not None:
                t.value = _typed(entry, t.data)

    if cs == 4:  # abort, either side
        if t is None or t.result != "open" or (t.index, t.subindex) != (index, sub):
            return f"SDO abort {index:04X}:{sub:02X} of no transfer in progress"
        t.frames.append(ev.i)
        ev.sdo = t
        t.abort_code = _le(d[4:8])
        t.aborted_by = "client" if request else "server"
        finish("abort")
        ev.text = str(t)
        return None

    if request:
        if cs == 1:  # initiate download
            reason = begin("download")
            e, s, n = cmd >> 1 & 1, cmd & 1, cmd >> 2 & 3
            if cmd & 0x10:
                return "initiate download with bit 4 set (reserved)"
            if e:
                t.expedited = True
                t.size = 4 - n if s else None
                t.data = bytes(d[4:8 if t.size is None else 4 + t.size])
            else:
                if n:
                    return "segmented initiate download with n set"
                t.expedited = False
                t.size = _le(d[4:8]) if s else None
            ch.expect = "initiate download"
            entry = eds.get((index, sub)) if eds is not None else None
            shown = _typed(entry, t.data) if entry is not None and e else None
            ev.text = (f"node {ch.node} SDO initiate download {index:04X}:{sub:02X}"
                       f" ({t.name or 'not in the EDS'})"
                       + ((f" = {shown}" if shown is not None else f" = [{t.data.hex(' ')}]")
                          if e else f", {t.size} bytes segmented"))
            return reason
        if cs == 2:  # initiate upload
            if cmd != 0x40:
                return f"initiate upload command 0x{cmd:02X} (reserved bits set)"
            reason = begin("upload")
            ch.expect = "initiate upload"
            ev.text = (f"node {ch.node} SDO initiate upload {index:04X}:{sub:02X}"
                       f" ({t.name or 'not in the EDS'})")
            return reason
        if cs == 0:  # download segment
            if t is None or t.result != "open" or ch.expect != "download segment":
                return "SDO download segment of no segmented download"
            tog = cmd >> 4 & 1
            if tog != ch.toggle:
                return f"download segment toggle {tog}, expected {ch.toggle}"
            n, c = cmd >> 1 & 7, cmd & 1
            t.data += bytes(d[1:8 - n])
            t.frames.append(ev.i)
            ev.sdo = t
            ch.last = bool(c)
            ch.expect = "download segment response"
            ev.text = f"node {ch.node} SDO download segment t={tog}{' last' if c else ''}"
            return None
        if cs == 3:  # upload segment request
            if t is None or t.result != "open" or ch.expect != "upload segment":
                return "SDO upload segment request of no segmented upload"
            if cmd & 0x0F:
                return f"upload segment request 0x{cmd:02X} (reserved bits set)"
            tog = cmd >> 4 & 1
            if tog != ch.toggle:
                return f"upload segment request toggle {tog}, expected {ch.toggle}"
            t.frames.append(ev.i)
            ev.sdo = t
            ch.expect = "upload segment response"
            ev.text = f"node {ch.node} SDO upload segment request t={tog}"
            return None
        return f"SDO client command specifier {cs} (block transfers are not decoded)"

    # server -> client
    if t is None or t.result != "open":
        return f"SDO response 0x{cmd:02X} {index:04X}:{sub:02X} to no request"
    if cs == 3:  # initiate download response
        if ch.expect != "initiate download" or (index, sub) != (t.index, t.subindex):
            return f"SDO download response {index:04X}:{sub:02X} does not answer the request"
        t.frames.append(ev.i)
        ev.sdo = t
        if t.expedited:
            finish("ok")
            ev.text = str(t)
        else:
            ch.expect, ch.toggle = "download segment", 0
            ev.text = f"node {ch.node} SDO download {index:04X}:{sub:02X} initiated"
        return None
    if cs == 2:  # initiate upload response
        if ch.expect != "initiate upload" or (index, sub) != (t.index, t.subindex):
            return f"SDO upload response {index:04X}:{sub:02X} does not answer the request"
        t.frames.append(ev.i)
        ev.sdo = t
        e, s, n = cmd >> 1 & 1, cmd & 1, cmd >> 2 & 3
        if e:
            t.expedited = True
            t.size = 4 - n if s else None
            t.data = bytes(d[4:8 if t.size is None else 4 + t.size])
            finish("ok")
            ev.text = str(t)
        else:
            t.expedited = False
            t.size = _le(d[4:8]) if s else None
            ch.expect, ch.toggle = "upload segment", 0
            ev.text = f"node {ch.node} SDO upload {index:04X}:{sub:02X}, {t.size} bytes segmented"
        return None
    if cs == 1:  # download segment response
        tog = cmd >> 4 & 1
        if ch.expect != "download segment response" or tog != ch.toggle:
            return f"SDO download segment response t={tog} out of turn"
        t.frames.append(ev.i)
        ev.sdo = t
        ch.toggle ^= 1
        if ch.last:
            if t.size is not None and t.size != len(t.data):
                return f"segmented download of {len(t.data)} bytes, {t.size} indicated"
            finish("ok")
            ev.text = str(t)
        else:
            ch.expect = "download segment"
            ev.text = f"node {ch.node} SDO download segment t={tog} confirmed"
        return None
    if cs == 0:  # upload segment
        tog = cmd >> 4 & 1
        if ch.expect != "upload segment response" or tog != ch.toggle:
            return f"SDO upload segment t={tog} out of turn"
        n, c = cmd >> 1 & 7, cmd & 1
        t.data += bytes(d[1:8 - n])
        t.frames.append(ev.i)
        ev.sdo = t
        ch.toggle ^= 1
        if c:
            if t.size is not None and t.size != len(t.data):
                return f"segmented upload of {len(t.data)} bytes, {t.size} indicated"
            finish("ok")
            ev.text = str(t)
        else:
            ch.expect = "upload segment"
            ev.text = f"node {ch.node} SDO upload segment t={tog}"
        return None
    return f"SDO server command specifier {cs}"


def _sdo_against_eds(t, eds):
    """What a finished transfer says against the EDS (None: they agree)."""
    where = f"node {t.node} SDO {t.kind} {t.index:04X}:{t.subindex:02X}"
    entry = eds.get((t.index, t.subindex))
    if t.result == "abort":
        if t.abort_code == 0x06020000 and t.index in eds.objects:
            return f"{where}: the device says no such object, the EDS lists it"
        if t.abort_code == 0x06090011 and entry is not None:
            return f"{where}: the device says no such subindex, the EDS lists it"
        return None
    if entry is None:
        return f"{where} succeeded but the EDS lists no such entry"
    access = entry["AccessType"]
    if t.kind == "download" and access in ("ro", "const"):
        return f"{where} succeeded though the EDS says {access}"
    if t.kind == "upload" and access == "wo":
        return f"{where} succeeded though the EDS says wo"
    size = DATA_TYPES.get(entry["DataType"], ("?", None, False))[1]
    if size is not None and len(t.data) != size:
        return f"{where}: {len(t.data)} bytes for a {DATA_TYPES[entry['DataType']][0]}"
    return None


def decode_session(frames, dbc, eds):
    """Decodes every frame of a session (read_candump()'s frames) and says what it cannot
    explain. By the DBC: NMT (the command specifier must be CiA 301's), SYNC, EMCY, PDOs and
    heartbeats (the state must be 0, 4, 5 or 127); a frame id not in the DBC, or a length other
    than the message's, is unexplained. SDO requests (0x600 + node) and responses (0x580 +
    node) are followed by CiA 301 per node: initiate download/upload (expedited or segmented),
    segments with the toggle bit, aborts with their code; the object is named from the EDS,
    and a transfer that contradicts the EDS (the device answers an object the EDS lacks, or
    refuses one as nonexistent that the EDS lists; a write to ro/const or a read of wo that
    succeeds; an answer of another size than the data type's) is unexplained too, as are
    remote requests, out-of-turn segments and a transfer left open. Returns a Session."""
    session = Session()
    channels = {}
    for i, f in enumerate(frames):
        kind, node = cob_kind(f.can_id) if not f.extended else (None, 0)
        ev = Event(i, f.time, f.can_id, bytes(f.data), kind, node)
        session.events.append(ev)

        def unexplained(reason, ev=ev):
            session.unexplained.append((ev.i, ev.time, ev.can_id, ev.data, reason))

        if f.rtr or f.fd or f.extended:
            unexplained("remote request" if f.rtr else "CAN FD frame" if f.fd else "29-bit id")
            continue
        msg = dbc.messages.get(f.can_id)
        if msg is None:
            unexplained(f"COB-ID 0x{f.can_id:03X} ({kind or 'outside the predefined set'}) is "
                        "not in the DBC")
            continue
        ev.message = msg.name
        values = decode(dbc, f.can_id, f.data)
        if values is None:
            unexplained(f"{msg.name}: {len(f.data)} bytes, the DBC says {msg.length}")
            continue
        ev.signals = values
        text = ", ".join(f"{k}={v}" for k, v in values.items())
        ev.text = f"{msg.name} {text}".strip()
        d = ev.data
        if kind == "NMT":
            if d[0] not in NMT_COMMANDS:
                unexplained(f"NMT command specifier 0x{d[0]:02X} is none of CiA 301's")
            else:
                ev.text = f"NMT {NMT_COMMANDS[d[0]]} " + (f"node {d[1]}" if d[1] else "all nodes")
        elif kind == "heartbeat":
            state = d[0] & 0x7F
            if state not in NMT_STATES or d[0] & 0x80:
                unexplained(f"heartbeat state 0x{d[0]:02X} is none of CiA 301's")
            else:
                ev.text = f"node {node} heartbeat {NMT_STATES[state]}"
        elif kind == "EMCY":
            code = d[0] | d[1] << 8
            ev.text = f"node {node} EMCY 0x{code:04X} register 0x{d[2]:02X} {d[3:8].hex()}"
        elif kind == "SYNC":
            ev.text = "SYNC" + (f" counter {d[0]}" if d else "")
        elif kind in ("SDO request", "SDO response"):
            ch = channels.setdefault(node, _SdoChannel(node))
            ch.finished = None
            reason = _sdo_frame(ch, ev, session, eds, kind == "SDO request")
            if reason:
                unexplained(reason)
            elif ch.finished is not None and eds is not None:
                problem = _sdo_against_eds(ch.finished, eds)
                if problem:
                    unexplained(problem)
    for ch in channels.values():
        if ch.t is not None and ch.t.result == "open":
            last = ch.t.frames[-1]
            session.unexplained.append((last, frames[last].time, frames[last].can_id,
                                        bytes(frames[last].data),
                                        f"{ch.t}: the log ends before its answer"))
    return session


def main(argv):
    if len(argv) != 4:
        print(__doc__)
        return 2
    dbc, eds, frames = read_dbc(argv[1]), read_eds(argv[2]), read_candump(argv[3])
    s = decode_session(frames, dbc, eds)
    for e in s.events:
        print(f"({e.time:.6f}) {e.can_id:03X}#{e.data.hex().upper():16} {e.text}")
    for i, t, cid, data, reason in s.unexplained:
        print(f"UNEXPLAINED frame {i} ({t:.6f}) {cid:03X}#{data.hex().upper()}: {reason}")
    return 1 if s.unexplained else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
