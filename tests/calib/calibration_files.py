"""Reading rins-emu result files in the test scripts (docs/interfaces.md section 4)."""
import json
import os


def normalized_errors(out_dir):
    """error/sigma per parameter (the six individual lever arms replaced by the three sums) of one
    run's DIR/calibration.json against DIR/truth.json, and calibration.json's "filter" block."""
    c = json.load(open(os.path.join(out_dir, "calibration.json")))
    t = json.load(open(os.path.join(out_dir, "truth.json")))["parameters"]
    z = {k: (v["value"] - t[k]["value"]) / v["sigma"] for k, v in c["parameters"].items()
         if not k.startswith("lever.")}
    for k, v in c["derived"].items():
        ax = k.rsplit(".", 1)[1]
        z[k] = (v["value"] - t["lever.outer." + ax]["value"] - t["lever.inner." + ax]["value"]) / v["sigma"]
    return z, c["filter"]
