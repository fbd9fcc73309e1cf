"""python/rins_data against the real outputs of make_outputs.py: row counts, the numbers equal to
the JSON/CSV they come from, and clear errors on wrong or damaged files.

    python3 rins_data_test.py SOURCE_DIR OUT_DIR [unittest options]
"""
import csv
import json
import math
import os
import shutil
import sys
import tempfile
import unittest

SRC, OUT = sys.argv[1], sys.argv[2]
del sys.argv[1:3]
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(SRC, "python"))
import rins_data as rd  # noqa: E402


def o(*p):
    return os.path.join(OUT, *p)


def load(rel):
    with open(o(rel)) as f:
        return json.load(f)


class Calibration(unittest.TestCase):
    def test_emulator_calibration_numbers(self):
        cal = rd.read_calibration(o("calibrate", "calibration.json"))
        doc = load("calibrate/calibration.json")
        self.assertEqual(len(cal.parameters), 34)
        self.assertEqual(len(cal.derived), 3)
        self.assertEqual(len(cal.alignment), 3)
        self.assertEqual(cal.model, "paper")
        self.assertEqual(cal.source, "emulator")
        for r in cal.parameters.records() + cal.derived.records():
            block = "derived" if r["name"].startswith("lever.total") else "parameters"
            self.assertEqual(r["value"], doc[block][r["name"]]["value"], r["name"])
            self.assertEqual(r["sigma"], doc[block][r["name"]]["sigma"], r["name"])
            self.assertEqual(r["unit"], doc[block][r["name"]]["unit"], r["name"])
        self.assertEqual(cal.parameters.row("name", "timing.accel_lag")["group"], "timing")
        self.assertEqual(cal.alignment.row("name", "heading")["value"], doc["alignment"]["heading_deg"]["value"])
        self.assertEqual(cal.filter["epochs"], doc["filter"]["epochs"])
        self.assertGreater(cal.filter["epochs"], 0)

    def test_board_calibration(self):
        cal = rd.read_calibration(o("board-calibration.json"))
        doc = load("board-calibration.json")
        self.assertEqual(cal.source, "board")
        self.assertEqual(len(cal.parameters), 34)
        self.assertEqual(cal.parameters.columns["value"][0], doc["parameters"]["gyro.bias.x"]["value"])
        self.assertEqual(cal.derived.columns["sigma"][2], doc["derived"]["lever.total.z"]["sigma"])

    def test_errors_against_truth(self):
        cal = rd.read_calibration(o("calibrate", "calibration.json"))
        truth = rd.read_truth(o("calibrate", "truth.json"))
        tdoc = load("calibrate/truth.json")
        self.assertEqual(truth.schema, "rins-truth/1")
        e = rd.calibration_errors(cal, truth)
        self.assertEqual(len(e), 34 + 3)
        r = e.row("name", "accel.bias.y")
        self.assertEqual(r["truth"], tdoc["parameters"]["accel.bias.y"]["value"])
        self.assertEqual(r["error"], r["value"] - r["truth"])
        self.assertAlmostEqual(r["normalized_error"], r["error"] / r["sigma"], places=12)
        lx = e.row("name", "lever.total.x")
        self.assertAlmostEqual(lx["truth"], tdoc["parameters"]["lever.outer.x"]["value"]
                               + tdoc["parameters"]["lever.inner.x"]["value"], places=12)
        self.assertEqual(truth.parameters.row("name", "accel.bias.y")["value_nominal"],
                         tdoc["parameters"]["accel.bias.y"]["value_nominal"])

    def test_old_truth_id_accepted(self):
        doc = load("calibrate/truth.json")
        doc["schema"] = "rins-calibration/1"
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "truth.json")
            with open(p, "w") as f:
                json.dump(doc, f)
            self.assertEqual(len(rd.read_truth(p).parameters), 34)


class Csv(unittest.TestCase):
    def test_convergence(self):
        t = rd.read_convergence(o("calibrate", "convergence.csv"))
        with open(o("calibrate", "convergence.csv")) as f:
            rows = list(csv.reader(f))
        self.assertEqual(len(t), len(rows) - 1)
        self.assertGreater(len(t), 50)
        self.assertEqual(len(t.columns), 1 + 2 * 34 + 2 * 3 + 2)  # + lever sums, pass, t_path_s
        self.assertEqual(t.columns["pass"][-1], 2.0)  # --passes auto from nominal: two boots
        j = rows[0].index("lever.total.y.sigma")
        self.assertEqual(t.columns["lever.total.y.sigma_mm"][-1], float(rows[-1][j]))
        i = rows[0].index("accel.kw.z.sigma")
        self.assertEqual(t.columns["accel.kw.z.sigma_mps2_per_radps"][-1], float(rows[-1][i]))
        self.assertEqual(t.columns["gyro.bias.x_dph"][3], float(rows[4][1]))
        self.assertEqual(t.columns["t_s"][0], float(rows[1][0]))

    def test_nav(self):
        t = rd.read_nav(o("run", "nav.csv"))
        with open(o("run", "nav.csv")) as f:
            rows = list(csv.reader(f))
        self.assertEqual(len(t), len(rows) - 1)
        self.assertEqual(list(t.columns), rows[0])
        self.assertIn("truth_heading_deg", t.columns)
        self.assertEqual(t.columns["mode"][0], rows[1][1])
        self.assertIn("calibrating", t.columns["mode"])
        self.assertEqual(t.columns["lat_deg"][-1], float(rows[-1][3]))

    def test_wrong_csv(self):
        with self.assertRaisesRegex(rd.RinsDataError, r"nav\.csv:1: not a convergence\.csv"):
            rd.read_convergence(o("run", "nav.csv"))
        with self.assertRaisesRegex(rd.RinsDataError, r"convergence\.csv:1: not a nav\.csv"):
            rd.read_nav(o("calibrate", "convergence.csv"))
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "nav.csv")
            shutil.copy(o("run", "nav.csv"), p)
            with open(p, "a") as f:
                f.write("1.0,nav,0,abc\n")
            with self.assertRaisesRegex(rd.RinsDataError, r"nav\.csv:\d+: 4 columns, the header has 20"):
                rd.read_nav(p)


class Export(unittest.TestCase):
    def test_capture_export_matches_record_csv(self):
        # rins record --csv and rins-emu export of a rins record capture: the same columns
        with open(o("capture.csv")) as f:
            live = list(csv.reader(f))
        with open(o("capture-export.csv")) as f:
            exported = list(csv.reader(f))
        self.assertEqual(exported[0], live[0])
        self.assertEqual(len(exported[0]), 13 + 2 * 34)
        self.assertGreater(len(exported), 5)
        t = [float(r[0]) for r in exported[1:]]
        self.assertTrue(all(b > a for a, b in zip(t, t[1:])), t)

    def test_recording_export(self):
        with open(o("short.csv")) as f:
            rows = list(csv.reader(f))
        self.assertEqual(len(rows), 1 + 2000)  # 0.5 s at 4 kHz
        self.assertEqual(rows[1][1], "0.000250")
        self.assertEqual(rows[-1][1], "0.500000")


class Counters(unittest.TestCase):
    def test_counters(self):
        t = rd.read_counters(o("run", "counters.json"))
        doc = load("run/counters.json")
        # final_mode, path_fault, one row per counter; the two 3-axis lists give 3 rows each, the
        # reader fault kinds 3 (count, first_s, last_s)
        leaves = lambda d: sum(leaves(v) if isinstance(v, dict) else 1 for v in d.values())
        n = 2 + sum(leaves(v) for v in doc.values() if isinstance(v, dict)) + 2 * 2
        self.assertEqual(t.row("counter", "duplicate.count")["value"], doc["reader_faults"]["duplicate"]["count"])
        self.assertEqual(len(t), n)
        self.assertEqual(t.row("counter", "frames_accepted")["value"], doc["reader"]["frames_accepted"])
        self.assertEqual(t.row("counter", "fog_counts.z")["value"], doc["front_end"]["fog_counts"][2])
        self.assertEqual(t.row("counter", "final_mode")["value"], doc["final_mode"])
        self.assertNotIn("selfcal", rd.read_counters(o("noselfcal", "counters.json")).columns["section"])


class MonteCarlo(unittest.TestCase):
    def test_montecarlo(self):
        t = rd.read_montecarlo(o("montecarlo.json"))
        doc = load("montecarlo.json")
        self.assertEqual(len(t), 34 + 3)
        self.assertEqual(t.meta["runs"], 2)
        self.assertEqual(t.columns["kind"].count("derived"), 3)
        r = t.row("name", "lever.total.y")
        self.assertEqual(r["rms_error"], doc["derived"]["lever.total.y"]["rms_error"])
        self.assertEqual(t.row("name", "gyro.scale.z")["mean_sigma"], doc["parameters"]["gyro.scale.z"]["mean_sigma"])


class WrongFiles(unittest.TestCase):
    def test_schema_ids(self):
        with self.assertRaisesRegex(rd.RinsDataError, r"truth\.json: schema 'rins-truth/1', expected 'rins-calibration/1'"):
            rd.read_calibration(o("calibrate", "truth.json"))
        with self.assertRaisesRegex(rd.RinsDataError, r"schema 'rins-params/1', expected 'rins-run-counters/1'"):
            rd.read_counters(o("params.json"))
        with self.assertRaisesRegex(rd.RinsDataError, r"schema 'rins-calibration/1', expected 'rins-montecarlo/1'"):
            rd.read_montecarlo(o("calibrate", "calibration.json"))

    def test_damaged_json(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "calibration.json")
            with open(o("calibrate", "calibration.json")) as f:
                text = f.read()
            with open(p, "w") as f:
                f.write(text[: len(text) // 2])
            with self.assertRaisesRegex(rd.RinsDataError, r"calibration\.json: not valid JSON"):
                rd.read_calibration(p)
            doc = json.loads(text)
            doc["parameters"]["accel.quad.y"]["unit"] = "ug"
            with open(p, "w") as f:
                json.dump(doc, f)
            with self.assertRaisesRegex(rd.RinsDataError, r"'parameters\.accel\.quad\.y\.unit' is 'ug', expected 'ug/g\^2'"):
                rd.read_calibration(p)
            doc["parameters"]["accel.quad.y"]["unit"] = "ug/g^2"
            del doc["parameters"]["lever.inner.z"]
            with open(p, "w") as f:
                json.dump(doc, f)
            with self.assertRaisesRegex(rd.RinsDataError, r"'parameters\.lever\.inner\.z' missing"):
                rd.read_calibration(p)
        with self.assertRaisesRegex(rd.RinsDataError, r"cannot open"):
            rd.read_calibration(o("no-such-file.json"))

    def test_dataframe(self):
        t = rd.read_calibration(o("calibrate", "calibration.json")).parameters
        try:
            import pandas  # noqa: F401
        except ImportError:
            with self.assertRaisesRegex(ImportError, "needs pandas"):
                t.to_dataframe()
            return
        df = t.to_dataframe()
        self.assertEqual(df.shape, (34, 5))
        self.assertEqual(df["value"].tolist(), t.columns["value"])


if __name__ == "__main__":
    unittest.main()
