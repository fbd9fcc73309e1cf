"""Readers for the output files of rins-emu and rins (docs/interfaces.md section 4).

Each reader checks the file's schema id (JSON) or header (CSV) and returns a Table: columns of
equal length with unit-suffixed names (a parameter table has one row per parameter with its
"unit" column, since the units differ per row). Table.records() gives a list of flat dicts,
Table.columns a dict of lists, Table.to_dataframe() a pandas.DataFrame when pandas is installed.
Wrong or damaged files raise RinsDataError naming the file (and line or key) and what is wrong.
Standard library only; pandas is optional.

    import rins_data as rd
    cal = rd.read_calibration("out/calibration.json")
    cal.parameters.to_dataframe()      # name, unit, value, sigma (+ group)
    rd.read_convergence("out/convergence.csv").columns["gyro.bias.x_dph"]
"""

import csv
import json
import math

__all__ = [
    "RinsDataError", "Table", "Calibration", "UNIT_SUFFIX",
    "read_calibration", "read_truth", "read_convergence", "read_nav", "read_counters", "read_montecarlo",
    "calibration_errors",
]

# Unit of each reporting unit as a column-name suffix (docs/interfaces.md section 3).
UNIT_SUFFIX = {
    "deg/h": "dph", "ppm": "ppm", "arcsec": "arcsec", "ug": "ug", "ug/g^2": "ug_per_g2",
    "(m/s^2)/(rad/s)": "mps2_per_radps", "mm": "mm", "ms": "ms", "deg": "deg",
}

# The 34 parameters in the firmware's order (firmware/common/imu_params.cpp) with their units.
PARAMETERS = (
    [("gyro.bias." + a, "deg/h") for a in "xyz"]
    + [("gyro.scale." + a, "ppm") for a in "xyz"]
    + [("gyro.misalign." + a, "arcsec") for a in ("yx", "zx", "zy")]
    + [("accel.bias." + a, "ug") for a in "xyz"]
    + [("accel.scale." + a, "ppm") for a in "xyz"]
    + [("accel.misalign." + a, "arcsec") for a in ("xy", "xz", "yx", "yz", "zx", "zy")]
    + [("accel.quad." + a, "ug/g^2") for a in "xyz"]
    + [("accel.kw." + a, "(m/s^2)/(rad/s)") for a in "xyz"]
    + [("lever.outer." + a, "mm") for a in "xyz"]
    + [("lever.inner." + a, "mm") for a in "xyz"]
    + [("timing.accel_lag", "ms")]
)
LEVER_SUMS = [("lever.total." + a, "mm") for a in "xyz"]
_UNIT = dict(PARAMETERS + LEVER_SUMS)

NAV_COLUMNS = ["t_s", "mode", "flags", "lat_deg", "lon_deg", "h_m", "vE_mps", "vN_mps", "vU_mps", "roll_deg",
               "pitch_deg", "heading_deg", "base_roll_deg", "base_pitch_deg", "base_heading_deg", "enc_outer_deg",
               "enc_inner_deg"]
NAV_TRUTH_COLUMNS = ["truth_roll_deg", "truth_pitch_deg", "truth_heading_deg"]


class RinsDataError(ValueError):
    """A file that is not the expected rins output, or is damaged."""


class Table:
    """Columns of equal length; records() and to_dataframe() give the row view."""

    def __init__(self, columns, name=""):
        lengths = {len(v) for v in columns.values()}
        if len(lengths) > 1:
            raise RinsDataError("%s: columns of unequal length %s" % (name, sorted(lengths)))
        self.columns = columns
        self.name = name

    def __len__(self):
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def records(self):
        keys = list(self.columns)
        return [dict(zip(keys, row)) for row in zip(*(self.columns[k] for k in keys))]

    def row(self, key, value):
        """The first record whose column `key` equals value (KeyError if none)."""
        for i, v in enumerate(self.columns[key]):
            if v == value:
                return {k: c[i] for k, c in self.columns.items()}
        raise KeyError("%s: no row with %s = %r" % (self.name, key, value))

    def to_dataframe(self):
        try:
            import pandas
        except ImportError as e:
            raise ImportError("rins_data: to_dataframe() needs pandas (apt-get install python3-pandas); "
                              "records() and columns work without it") from e
        return pandas.DataFrame(self.columns)

    @classmethod
    def from_records(cls, records, keys, name=""):
        return cls({k: [r.get(k) for r in records] for k in keys}, name)


def _group(name):
    return name.rsplit(".", 1)[0]


def _load_json(path, schemas):
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except OSError as e:
        raise RinsDataError("%s: cannot open (%s)" % (path, e.strerror)) from e
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise RinsDataError("%s: not valid JSON (%s)" % (path, e)) from e
    if not isinstance(doc, dict):
        raise RinsDataError("%s: not a JSON object" % path)
    sid = doc.get("schema")
    if sid not in schemas:
        raise RinsDataError("%s: schema %r, expected %s" % (path, sid, " or ".join(repr(s) for s in schemas)))
    return doc


def _get(doc, path, key, kind):
    if key not in doc:
        raise RinsDataError("%s: key '%s' missing" % (path, key))
    v = doc[key]
    if kind is float:
        if v is None:
            return math.nan  # nlohmann::json writes NaN as null
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise RinsDataError("%s: '%s' is %r, expected a number" % (path, key, v))
        return float(v)
    if not isinstance(v, kind) or (isinstance(v, bool) and kind is not bool):
        names = kind if isinstance(kind, tuple) else (kind,)
        raise RinsDataError("%s: '%s' is %r, expected %s" % (path, key, v, " or ".join(k.__name__ for k in names)))
    return v


def _param_table(doc, path, block, names, fields):
    """One row per name of block: name, group, unit and the numeric fields."""
    entries = _get(doc, path, block, dict)
    cols = {"name": [], "group": [], "unit": []}
    cols.update({f: [] for f in fields})
    for name, unit in names:
        where = "%s.%s" % (block, name)
        if name not in entries:
            raise RinsDataError("%s: '%s' missing" % (path, where))
        e = _get(entries, "%s: %s" % (path, block), name, dict)
        if e.get("unit") != unit:
            raise RinsDataError("%s: '%s.unit' is %r, expected %r" % (path, where, e.get("unit"), unit))
        cols["name"].append(name)
        cols["group"].append(_group(name))
        cols["unit"].append(unit)
        for f in fields:
            cols[f].append(_get(e, "%s: %s" % (path, where), f, float))
    return Table(cols, "%s %s" % (path, block))


class Calibration:
    """calibration.json or truth.json: parameters (34 rows), derived lever sums (3 rows, absent in
    truth.json and from a Results-v1 board), alignment (3 rows: roll, pitch, heading in deg), the
    filter summary (dict) and the whole document (raw)."""

    def __init__(self, path, doc, parameters, derived, alignment):
        self.path = path
        self.raw = doc
        self.schema = doc["schema"]
        self.model = doc.get("model")
        self.duration_s = doc.get("duration_s")
        self.source = doc.get("source", "emulator")
        self.parameters = parameters
        self.derived = derived
        self.alignment = alignment
        self.filter = doc.get("filter", {})


def _alignment(doc, path, fields):
    al = _get(doc, path, "alignment", dict)
    cols = {"name": [], "unit": []}
    cols.update({f: [] for f in fields})
    for k in ("roll_deg", "pitch_deg", "heading_deg"):
        e = _get(al, "%s: alignment" % path, k, dict)
        cols["name"].append(k[:-4])
        cols["unit"].append("deg")
        for f in fields:
            cols[f].append(_get(e, "%s: alignment.%s" % (path, k), f, float))
    return Table(cols, path + " alignment")


def read_calibration(path):
    """calibration.json ("rins-calibration/1"; rins-emu calibrate/run or rins results --json)."""
    doc = _load_json(path, ("rins-calibration/1",))
    params = _param_table(doc, path, "parameters", PARAMETERS, ("value", "sigma"))
    derived = _param_table(doc, path, "derived", LEVER_SUMS, ("value", "sigma")) if "derived" in doc else None
    return Calibration(path, doc, params, derived, _alignment(doc, path, ("value", "sigma")))


def read_truth(path):
    """truth.json ("rins-truth/1"; the id "rins-calibration/1" of older output directories is accepted)."""
    doc = _load_json(path, ("rins-truth/1", "rins-calibration/1"))
    params = _param_table(doc, path, "parameters", PARAMETERS, ("value", "value_nominal"))
    return Calibration(path, doc, params, None, _alignment(doc, path, ("value",)))


def calibration_errors(cal, truth):
    """Per parameter: estimate, sigma, truth, error = estimate - truth and error / sigma, plus the
    lever sums against lever.outer + lever.inner of the truth. Columns are unit-neutral (a row's
    'unit')."""
    tv = dict(zip(truth.parameters.columns["name"], truth.parameters.columns["value"]))
    rows = []
    for r in cal.parameters.records():
        rows.append(dict(r, truth=tv[r["name"]]))
    if cal.derived is not None:
        for r in cal.derived.records():
            ax = r["name"][-1]
            rows.append(dict(r, truth=tv["lever.outer." + ax] + tv["lever.inner." + ax]))
    for r in rows:
        r["error"] = r["value"] - r["truth"]
        r["normalized_error"] = r["error"] / r["sigma"] if r["sigma"] > 0 else math.nan
    return Table.from_records(rows, ["name", "group", "unit", "value", "sigma", "truth", "error", "normalized_error"],
                              cal.path + " errors")


def _read_csv(path):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise RinsDataError("%s: cannot open (%s)" % (path, e.strerror)) from e
    except UnicodeDecodeError as e:
        raise RinsDataError("%s: not a text CSV file (%s)" % (path, e)) from e
    if not rows:
        raise RinsDataError("%s: empty file (no header line)" % path)
    return rows[0], rows[1:]


def _number(path, line, col, s):
    try:
        return float(s)
    except ValueError:
        raise RinsDataError("%s:%d: column '%s': %r is not a number" % (path, line, col, s)) from None


def _columns(path, header, body, rename, text_cols=()):
    cols = {rename.get(h, h): [] for h in header}
    keys = list(cols)
    for i, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise RinsDataError("%s:%d: %d columns, the header has %d" % (path, i, len(row), len(header)))
        for k, h, s in zip(keys, header, row):
            cols[k].append(s if h in text_cols else _number(path, i, h, s))
    return cols


def read_convergence(path):
    """convergence.csv: t_s, then per parameter NAME and NAME.sigma; columns renamed with the unit
    suffix (gyro.bias.x -> gyro.bias.x_dph, gyro.bias.x.sigma -> gyro.bias.x.sigma_dph), the
    lever-arm sums likewise (lever.total.x -> lever.total.x_mm); pass, t_path_s and any further
    columns keep their names."""
    header, body = _read_csv(path)
    if not header or header[0] != "t_s":
        raise RinsDataError("%s:1: not a convergence.csv (first column %r, expected 't_s')" % (path, header[:1]))
    missing = [n for n, _ in PARAMETERS for c in (n, n + ".sigma") if c not in header]
    if missing:
        raise RinsDataError("%s:1: not a convergence.csv (column '%s' missing)" % (path, missing[0]))
    rename = {}
    for n, u in PARAMETERS:
        rename[n] = "%s_%s" % (n, UNIT_SUFFIX[u])
        rename[n + ".sigma"] = "%s.sigma_%s" % (n, UNIT_SUFFIX[u])
    for ax in "xyz":
        rename["lever.total." + ax] = "lever.total.%s_mm" % ax
        rename["lever.total.%s.sigma" % ax] = "lever.total.%s.sigma_mm" % ax
    return Table(_columns(path, header, body, rename), path)


def read_nav(path):
    """nav.csv of rins-emu run (column names already carry their units; 'mode' is text)."""
    header, body = _read_csv(path)
    if header != NAV_COLUMNS and header != NAV_COLUMNS + NAV_TRUTH_COLUMNS:
        raise RinsDataError("%s:1: not a nav.csv (header %s, expected %s [+ %s])"
                            % (path, ",".join(header), ",".join(NAV_COLUMNS), ",".join(NAV_TRUTH_COLUMNS)))
    cols = _columns(path, header, body, {}, text_cols=("mode",))
    cols["flags"] = [int(v) for v in cols["flags"]]
    return Table(cols, path)


def read_counters(path):
    """counters.json ("rins-run-counters/1"): one row per counter: section, counter, value (lists
    such as front_end.piga_pulses give one row per axis, counter 'piga_pulses.x'; nested objects
    such as reader_faults.duplicate give 'duplicate.count', ...; booleans are 0/1). The top-level
    final_mode and path_fault are rows of section ''."""
    doc = _load_json(path, ("rins-run-counters/1",))
    rows = []
    for key in ("final_mode", "path_fault"):
        rows.append({"section": "", "counter": key, "value": _get(doc, path, key, (str, int))})
    for section in ("input", "loop", "reader", "reader_faults", "front_end", "scheduler", "selfcal", "board"):
        if section not in doc:
            if section == "selfcal":
                continue  # rins-emu run --no-selfcal
            raise RinsDataError("%s: section '%s' missing" % (path, section))
        block = _get(doc, path, section, dict)
        items = []
        for k, v in block.items():
            if isinstance(v, dict):
                items += [("%s.%s" % (k, k2), v2) for k2, v2 in v.items()]
            else:
                items.append((k, v))
        for k, v in items:
            if isinstance(v, bool):
                rows.append({"section": section, "counter": k, "value": int(v)})
            elif isinstance(v, list):
                for ax, x in zip("xyz", v):
                    rows.append({"section": section, "counter": "%s.%s" % (k, ax), "value": x})
            elif isinstance(v, (int, float)):
                rows.append({"section": section, "counter": k, "value": v})
            else:
                raise RinsDataError("%s: '%s.%s' is %r, expected a number" % (path, section, k, v))
    return Table.from_records(rows, ["section", "counter", "value"], path)


def read_montecarlo(path):
    """montecarlo.json ("rins-montecarlo/1"): 34 parameter rows and 3 lever-sum rows (kind
    'parameter' / 'derived') with unit, truth, rms_error, mean_sigma, rms_normalized_error,
    mean_normalized_error. The run set (model, passes, runs, first_seed) is in Table.meta."""
    doc = _load_json(path, ("rins-montecarlo/1",))
    fields = ("truth", "rms_error", "mean_sigma", "rms_normalized_error", "mean_normalized_error")
    p = _param_table(doc, path, "parameters", PARAMETERS, fields)
    d = _param_table(doc, path, "derived", LEVER_SUMS, fields)
    cols = {"kind": ["parameter"] * len(p) + ["derived"] * len(d)}
    for k in p.columns:
        cols[k] = p.columns[k] + d.columns[k]
    t = Table(cols, path)
    t.meta = {k: _get(doc, path, k, (str, int)) for k in ("model", "passes", "runs", "first_seed")}
    return t
