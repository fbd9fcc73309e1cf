"""Every JSON output of the tools (made by make_outputs.py) against its schema in schemas/, and per
schema mutated documents (a required key missing, a wrong type, an unknown key, a wrong unit or
enum value) that must be rejected, so the check can fail.

    python3 schema_check.py SCHEMA_DIR OUT_DIR
"""
import copy
import json
import os
import sys

import jsonschema

schema_dir, out = sys.argv[1:3]
failures = []


def load(path):
    with open(path) as f:
        return json.load(f)


validators = {}
for name in ("calibration", "truth", "counters", "montecarlo", "montecarlo-shard", "params"):
    s = load(os.path.join(schema_dir, name + ".schema.json"))
    jsonschema.Draft202012Validator.check_schema(s)
    validators[name] = jsonschema.Draft202012Validator(s)

outputs = [
    ("calibration", "calibrate/calibration.json"),
    ("truth", "calibrate/truth.json"),
    ("calibration", "traditional/calibration.json"),
    ("truth", "traditional/truth.json"),
    ("calibration", "run/calibration.json"),
    ("truth", "run/truth.json"),
    ("counters", "run/counters.json"),
    ("counters", "noselfcal/counters.json"),
    ("montecarlo", "montecarlo.json"),
    ("montecarlo-shard", "montecarlo-shard-2-of-2.json"),
    ("calibration", "board-calibration.json"),
    ("params", "params.json"),
]
docs = {}
for schema, rel in outputs:
    doc = load(os.path.join(out, rel))
    docs[rel] = doc
    errs = sorted(validators[schema].iter_errors(doc), key=lambda e: list(e.path))
    for e in errs[:5]:
        failures.append("%s (%s schema): at %s: %s" % (rel, schema, "/".join(map(str, e.path)), e.message))
    print("%-32s %-12s %s" % (rel, schema, "valid" if not errs else "%d error(s)" % len(errs)))

# The outputs are what the schemas say they are (so a negative case below starts from a real file).
if "source" in docs["calibrate/calibration.json"] or docs["board-calibration.json"].get("source") != "board":
    failures.append("calibration.json: 'source' must be absent from rins-emu and 'board' from rins results")
if "selfcal" in docs["noselfcal/counters.json"] or "selfcal" not in docs["run/counters.json"]:
    failures.append("counters.json: 'selfcal' must be present exactly when the self-calibration ran")


def drop(*path):
    def f(d):
        for k in path[:-1]:
            d = d[k]
        del d[path[-1]]
    return f


def put(value, *path):
    def f(d):
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value
    return f


# (schema, base document, what is wrong, mutation)
negative = [
    ("calibration", "calibrate/calibration.json", "a parameter missing", drop("parameters", "gyro.bias.x")),
    ("calibration", "calibrate/calibration.json", "sigma a string", put("0.1", "parameters", "accel.kw.y", "sigma")),
    ("calibration", "calibrate/calibration.json", "wrong unit", put("deg/s", "parameters", "gyro.bias.z", "unit")),
    ("calibration", "calibrate/calibration.json", "unknown parameter", put({"value": 1, "sigma": 1, "unit": "mm"},
                                                                          "parameters", "lever.outer.w")),
    ("calibration", "calibrate/calibration.json", "model not an enum value", put("kalman", "model")),
    ("calibration", "calibrate/calibration.json", "emulator file without 'filter'", drop("filter")),
    ("calibration", "calibrate/calibration.json", "filter.options key missing", drop("filter", "options", "model")),
    ("calibration", "calibrate/calibration.json", "negative sigma", put(-1.0, "alignment", "roll_deg", "sigma")),
    ("calibration", "calibrate/calibration.json", "heading 360 deg", put(360.0, "alignment", "heading_deg", "value")),
    ("calibration", "board-calibration.json", "board file with an emulator-only filter key", put(3, "filter", "passes")),
    ("calibration", "board-calibration.json", "board file: filter without derived", drop("derived")),
    ("calibration", "board-calibration.json", "board file: cal_state missing", drop("cal_state")),
    ("calibration", "board-calibration.json", "board file: start not an enum value", put("warm", "filter", "start")),
    ("truth", "calibrate/truth.json", "value_nominal missing", drop("parameters", "accel.quad.x", "value_nominal")),
    ("truth", "calibrate/truth.json", "old schema id", put("rins-calibration/1", "schema")),
    ("truth", "calibrate/truth.json", "a sigma in the truth", put(0.1, "parameters", "gyro.scale.x", "sigma")),
    ("counters", "run/counters.json", "a section missing", drop("reader")),
    ("counters", "run/counters.json", "a counter negative", put(-1, "loop", "cycles")),
    ("counters", "run/counters.json", "a counter not an integer", put(1.5, "board", "edges")),
    ("counters", "run/counters.json", "final_mode not a mode", put("navigation", "final_mode")),
    ("counters", "run/counters.json", "fog_counts of 2 axes", put([1, 2], "front_end", "fog_counts")),
    ("montecarlo", "montecarlo.json", "runs below 2", put(1, "runs")),
    ("montecarlo-shard", "montecarlo-shard-2-of-2.json", "a run with 36 errors", lambda d: d["results"][0]["error"].pop()),
    ("montecarlo-shard", "montecarlo-shard-2-of-2.json", "setup without truth", drop("setup", "truth")),
    ("montecarlo", "montecarlo.json", "a lever sum missing", drop("derived", "lever.total.z")),
    ("montecarlo", "montecarlo.json", "rms_error a string", put("x", "parameters", "timing.accel_lag", "rms_error")),
    ("params", "params.json", "schema id of another file", put("rins-calibration/1", "schema")),
    ("params", "params.json", "a value missing", drop("parameters", "accel.misalign.zy", "value")),
    ("params", "params.json", "unknown top-level key", put(1, "extra")),
]
for schema, rel, what, mutate in negative:
    d = copy.deepcopy(docs[rel])
    mutate(d)
    ok = validators[schema].is_valid(d)
    print("negative %-11s %-28s %-46s %s" % (schema, rel, what, "ACCEPTED" if ok else "rejected"))
    if ok:
        failures.append("%s schema accepted %s with %s" % (schema, rel, what))

# Every schema rejects every other kind of output (the schema id alone separates them).
for schema, v in validators.items():
    for rel, doc in docs.items():
        own = [s for s, r in outputs if r == rel][0]
        if own != schema and v.is_valid(doc):
            failures.append("%s schema accepted %s (a %s file)" % (schema, rel, own))

if failures:
    print("\n".join("FAIL: " + f for f in failures), file=sys.stderr)
    sys.exit(1)
print("schema_check: %d outputs valid, %d mutations rejected" % (len(outputs), len(negative)))
