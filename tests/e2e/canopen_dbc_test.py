#!/usr/bin/env python3
"""tests/e2e/canopen_dbc.py on frames written by hand from CiA 301 (not by wtsim): the DBC,
EDS and candump readers, and decode_session() explaining what the standard allows and refusing
to explain what it does not (the reader must be able to fail for the session test to mean
anything).

  canopen_dbc_test.py        (unittest; the shipped files are found from this file's place)
"""
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import canopen_dbc as co  # noqa: E402

SOURCE = os.path.normpath(os.path.join(HERE, "..", ".."))
DBC = os.path.join(SOURCE, "config", "can", "wtsim.dbc")
EDS = os.path.join(SOURCE, "config", "can", "wtsim-drive.eds")


def write(tmp, name, text):
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        f.write(text)
    return path


def frames(*specs):
    """CanFrames from "ID#HEX" strings, 40 ms apart."""
    out = []
    for n, s in enumerate(specs):
        ident, payload = s.split("#")
        rtr = payload.startswith("R")
        out.append(co.CanFrame(n * 0.04, n * 40000, "vcan0", int(ident, 16),
                               b"" if rtr else bytes.fromhex(payload), rtr, False, False, n + 1))
    return out


class Dbc(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dbc = co.read_dbc(DBC)

    def test_the_session_frames(self):
        d = self.dbc
        self.assertEqual(d.nodes, ["MASTER", "DRIVE", "GENERATOR"])
        self.assertEqual(sorted(d.messages), [0x000, 0x080, 0x081, 0x082, 0x181, 0x182, 0x201,
                                              0x202, 0x301, 0x581, 0x582, 0x601, 0x602, 0x701,
                                              0x702, 0x710])
        self.assertEqual(d.messages[0x080].length, 0)
        self.assertEqual(d.messages[0x080].signals, [])
        for fid, length in ((0x000, 2), (0x081, 8), (0x181, 8), (0x201, 4), (0x601, 8),
                            (0x581, 8), (0x710, 1)):
            self.assertEqual(d.messages[fid].length, length, hex(fid))
            self.assertTrue(d.messages[fid].comment, hex(fid))
        v = d.messages[0x182].signal("generator_velocity_actual")
        self.assertEqual((v.start, v.length, v.little_endian, v.signed, v.scale, v.unit),
                         (16, 32, True, True, 0.001, "rpm"))
        # RPDO2 of the drive motor: target velocity 0x60FF, the spin-up's (CSV).
        tv = d.messages[0x301].signal("drive_target_velocity")
        self.assertEqual((tv.start, tv.length, tv.little_endian, tv.signed, tv.scale, tv.unit),
                         (0, 32, True, True, 0.001, "rpm"))
        t = d.messages[0x201].signal("drive_target_torque")
        self.assertEqual((t.start, t.length, t.signed, t.scale), (16, 16, True, 1.0))
        self.assertIn("0.1 N m", t.comment)
        self.assertEqual(d.messages[0x710].signal("master_nmt_state").choices,
                         {0: "boot-up", 4: "stopped", 5: "operational", 127: "pre-operational"})
        self.assertEqual(d.messages[0x000].signal("nmt_command").choices[0x82],
                         "reset communication")

    def test_decode(self):
        d = self.dbc
        # Operation enabled + voltage + remote + follows; 1.000 rpm; 25.0 N m.
        v = co.decode(d, 0x181, bytes.fromhex("3712E8030000FA00"))
        self.assertEqual(v["drive_statusword"], 0x1237)
        self.assertEqual(v["drive_sw_operation_enabled"], 1)
        self.assertEqual(v["drive_sw_switch_on_disabled"], 0)
        self.assertEqual(v["drive_sw_remote"], 1)
        self.assertAlmostEqual(v["drive_velocity_actual"], 1.0)
        self.assertEqual(v["drive_torque_actual"], 250)
        v = co.decode(d, 0x182, bytes.fromhex("4002" "18FCFFFF" "9CFF"))
        self.assertAlmostEqual(v["generator_velocity_actual"], -1.0)
        self.assertEqual(v["generator_torque_actual"], -100)
        v = co.decode(d, 0x081, bytes.fromhex("3081110102030405"))
        self.assertEqual(v["drive_emcy_error_code"], 0x8130)
        self.assertEqual(v["drive_emcy_error_register"], 0x11)
        self.assertEqual(v["drive_emcy_manufacturer"], 0x0504030201)
        self.assertEqual(co.decode(d, 0x080, b""), {})
        self.assertIsNone(co.decode(d, 0x080, b"\x01"))  # SYNC with a counter: not this DBC's
        self.assertIsNone(co.decode(d, 0x201, bytes(8)))  # RPDO1 is 4 bytes
        self.assertIsNone(co.decode(d, 0x555, b"\x00"))

    def test_byte_orders_multiplexing_floats_and_errors(self):
        text = ('VERSION ""\nNS_ :\n\tCM_\n\tVAL_\nBS_:\nBU_: A B\n'
                'BO_ 100 M: 8 A\n'
                ' SG_ be : 7|16@0+ (1,0) [0|0] "" B\n'
                ' SG_ sel M : 16|8@1+ (1,0) [0|0] "" B\n'
                ' SG_ x m1 : 24|8@1- (0.5,-1) [0|0] "" B\n'
                ' SG_ y m2 : 24|8@1+ (1,0) [0|0] "" B\n'
                ' SG_ f : 32|32@1- (1,0) [0|0] "" B\n'
                'CM_ BO_ 100 "a comment\nover two lines";\n'
                'SIG_VALTYPE_ 100 f : 1;\n')
        with tempfile.TemporaryDirectory() as tmp:
            d = co.read_dbc(write(tmp, "t.dbc", text))
            self.assertEqual(d.messages[100].comment, "a comment\nover two lines")
            data = bytes([0x12, 0x34, 1, 0xFE]) + bytes.fromhex("0000C03F")  # 1.5f
            v = co.decode(d, 100, data)
            self.assertEqual(v["be"], 0x1234)  # Motorola: byte 0 is the high byte
            self.assertEqual(v["sel"], 1)
            self.assertEqual(v["x"], -2 * 0.5 - 1)
            self.assertNotIn("y", v)
            self.assertEqual(v["f"], 1.5)
            with self.assertRaises(ValueError):
                broken = text.replace('(1,0) [0|0] "" B\n ', "(1,0)\n ", 1)
                co.read_dbc(write(tmp, "bad.dbc", broken))

    def test_cantools_agrees_when_installed(self):
        diffs = co.cantools_cross_check(DBC, self.dbc)
        if diffs is None:
            self.skipTest("cantools is not installed")
        self.assertEqual(diffs, [])


class Candump(unittest.TestCase):
    def test_formats(self):
        text = ("(1700000000.123456) vcan0 201#0F000100\n"
                "\n"
                "(1700000000.200000) can0 181#R\n"
                "(1700000000.300000) can0 181#R8\n"
                "(0.040000) vcan0 080#\n"
                "(1.000001) vcan0 12345678#AABB\n"
                "(2.000000) vcan0 123##1AABBCCDDEEFF00112233\n")
        with tempfile.TemporaryDirectory() as tmp:
            f = co.read_candump(write(tmp, "a.log", text))
            self.assertEqual(len(f), 6)
            self.assertEqual((f[0].time_us, f[0].interface, f[0].can_id, f[0].data),
                             (1700000000123456, "vcan0", 0x201, bytes.fromhex("0F000100")))
            self.assertTrue(f[1].rtr and f[2].rtr and f[1].data == b"")
            self.assertEqual((f[3].can_id, f[3].data, f[3].time_us), (0x080, b"", 40000))
            self.assertTrue(f[4].extended and f[4].can_id == 0x12345678)
            self.assertTrue(f[5].fd and len(f[5].data) == 10)
            for bad in ("(1.0) vcan0 201#00", "vcan0 201#00", "(1.000000) vcan0 201#0",
                        "(1.000000) vcan0 2011#00", "(1.000000) vcan0 201#RR"):
                with self.assertRaises(ValueError, msg=bad):
                    co.read_candump(write(tmp, "b.log", bad + "\n"))


class Eds(unittest.TestCase):
    def test_numbers(self):
        self.assertEqual(co.eds_value("$NODEID+0x180", 2), 0x182)
        self.assertEqual(co.eds_value("0x180 + $NODEID", 5), 0x185)
        self.assertEqual(co.eds_value("$NODEID+0x80000280", 1), 0x80000281)
        self.assertEqual(co.eds_value("010"), 8)
        self.assertEqual(co.eds_value("-5"), -5)
        self.assertEqual(co.eds_value("0"), 0)
        with self.assertRaises(ValueError):
            co.eds_value("$NODEID+1")
        with self.assertRaises(ValueError):
            co.eds_value("12ab")

    def test_the_published_eds(self):
        e = co.read_eds(EDS)
        self.assertEqual(e.objects[0x1018]["ObjectType"], 0x9)
        self.assertEqual(e.objects[0x1018]["ObjectList"], "MandatoryObjects")
        self.assertEqual(e[(0x1018, 0)]["DataType"], 0x0005)
        self.assertEqual(e[(0x6040, 0)]["AccessType"], "rww")
        self.assertTrue(e[(0x6041, 0)]["PDOMapping"])
        self.assertEqual(co.default_value(e[(0x1800, 1)], 2), 0x40000182)  # bit 30: no RTR
        self.assertEqual(co.default_value(e[(0x1008, 0)]), "wtsim emulated drive")
        self.assertEqual(co.default_value(e[(0x605A, 0)]), 2)
        self.assertEqual(e[(0x1A00, 2)]["ObjectName"], "TPDO mapping parameter")

    def test_cia306_violations_and_compact_objects(self):
        with open(EDS) as f:
            text = f.read()
        with tempfile.TemporaryDirectory() as tmp:
            for bad in (text.replace("[6502]", "[6503]"),  # listed, no section
                        text.replace("SupportedObjects=44", "SupportedObjects=45"),
                        text.replace("[1018]\nParameterName=Identity object\nObjectType=0x9\n"
                                     "SubNumber=5", "[1018]\nParameterName=Identity object\n"
                                     "ObjectType=0x9\nSubNumber=4"),
                        text.replace("AccessType=rww", "AccessType=rx", 1)):
                self.assertNotEqual(bad, text)
                with self.assertRaises(ValueError):
                    co.read_eds(write(tmp, "bad.eds", bad))
            compact = ("[MandatoryObjects]\nSupportedObjects=1\n1=0x1016\n"
                       "[1016]\nParameterName=Consumer heartbeat time\nObjectType=0x8\n"
                       "DataType=0x0007\nAccessType=rw\nDefaultValue=0\nPDOMapping=0\n"
                       "CompactSubObj=2\n[1016Name]\nNrOfEntries=1\n1=The master\n"
                       "[1016Value]\nNrOfEntries=1\n2=0x10012C\n")
            e = co.read_eds(write(tmp, "c.eds", compact))
            self.assertEqual(sorted(e), [(0x1016, 0), (0x1016, 1), (0x1016, 2)])
            self.assertEqual(co.default_value(e[(0x1016, 0)]), 2)
            self.assertEqual(e[(0x1016, 1)]["ParameterName"], "The master")
            self.assertEqual(co.default_value(e[(0x1016, 2)]), 0x10012C)


class Session(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dbc = co.read_dbc(DBC)
        cls.eds = co.read_eds(EDS)

    def decode(self, *specs):
        return co.decode_session(frames(*specs), self.dbc, self.eds)

    def test_a_clean_exchange(self):
        s = self.decode("000#8200", "701#00", "710#05",
                        "601#4000100000000000", "581#4300100092010200",  # 1000:00 upload
                        "602#2F6060000A000000", "582#6060600000000000",  # 6060:00 = 10
                        "601#4008100000000000", "581#4108100014000000",  # 1008 segmented
                        "601#6000000000000000", "581#00777473696D2065",
                        "601#7000000000000000", "581#106D756C61746564",
                        "601#6000000000000000", "581#032064726976650A",
                        "601#4000200000000000", "581#8000200000000206",  # 2000: no object
                        "000#0101", "080#", "181#3712E8030000FA00", "201#0F00FA00",
                        "081#0000000000000000")
        self.assertEqual(s.unexplained, [])
        t = s.sdo
        self.assertEqual([(x.node, x.kind, x.index, x.result) for x in t],
                         [(1, "upload", 0x1000, "ok"), (2, "download", 0x6060, "ok"),
                          (1, "upload", 0x1008, "ok"), (1, "upload", 0x2000, "abort")])
        self.assertEqual(t[0].value, 0x00020192)
        self.assertEqual(t[0].name, "Device type")
        self.assertEqual(t[1].value, 10)
        self.assertEqual(t[2].value, "wtsim emulated drive")
        self.assertFalse(t[2].expedited)
        self.assertEqual((t[3].abort_code, t[3].aborted_by, t[3].name),
                         (0x06020000, "server", None))
        self.assertIn("Object does not exist", str(t[3]))
        self.assertEqual(s.events[0].text, "NMT reset communication all nodes")
        self.assertEqual(s.events[1].text, "node 1 heartbeat boot-up")
        self.assertEqual(s.events[19].signals["drive_torque_actual"], 250)

    def test_a_segmented_download(self):
        # 1017:00 (UNSIGNED16, rw) in two segments: protocol-wise fine, but 3 bytes for a u16.
        s = self.decode("601#2117100003000000", "581#6017100000000000",
                        "601#0964000000000000", "581#2000000000000000")
        self.assertEqual(s.sdo[0].result, "ok")
        self.assertEqual(s.sdo[0].data, bytes([0x64, 0, 0]))
        self.assertEqual(len(s.unexplained), 1)
        self.assertIn("3 bytes for a UNSIGNED16", s.unexplained[0][4])

    def unexplained(self, *specs):
        s = self.decode(*specs)
        self.assertTrue(s.unexplained, specs)
        return [u[4] for u in s.unexplained]

    def test_what_it_cannot_explain(self):
        self.unexplained("555#00")  # not in the DBC
        self.unexplained("181#R")  # a remote request
        self.unexplained("181#3712E8030000")  # TPDO1 of 6 bytes
        self.unexplained("080#01")  # SYNC with a counter: the DBC says none
        self.unexplained("000#0301")  # no such NMT command
        self.unexplained("701#03")  # no such NMT state
        self.unexplained("581#4300100092010200")  # an answer to no request
        self.unexplained("601#4000100000000000")  # a request the log never sees answered
        self.unexplained("601#40001000")  # an SDO of 4 bytes
        self.unexplained("601#C000100000000000")  # block upload: not decoded
        # Toggle bit not alternated.
        self.unexplained("601#4008100000000000", "581#4108100014000000",
                         "601#6000000000000000", "581#00777473696D2065",
                         "601#6000000000000000")
        # Against the EDS: an answer of the wrong size, a write to a const object accepted,
        # "no such object" for one it lists, an object it lacks answered.
        self.assertIn("2 bytes for a UNSIGNED32", " ".join(self.unexplained(
            "601#4076600000000000", "581#4B766000A0860000")))
        self.assertIn("const", " ".join(self.unexplained(
            "601#2F08100041000000", "581#6008100000000000")))
        self.assertIn("the EDS lists it", " ".join(self.unexplained(
            "601#4076600000000000", "581#8076600000000206")))
        self.assertIn("no such entry", " ".join(self.unexplained(
            "601#4000200000000000", "581#4F00200001000000")))


if __name__ == "__main__":
    unittest.main(verbosity=2)
