#!/usr/bin/env python3
"""A calibration request for the mouse large-intestine uniaxial test (docs/calibration.md, §4.3
and §8), built from the CSV as it is, in the same way as
tests/verification/calibration/test_measured_data.cpp builds it.

Data: github karinaurazova/Fit_models_and_predict_PINN_to_experimental_data_soft_tussie @
930de0211655cbb1769d4affe3fcd87e5dc60b32, `sample_data/intensive_large-1.csv` (mouse large
intestine, uniaxial tension, force ramp), MIT licence (Copyright (c) 2025 Karina Urazova). The
file is not shipped here; download it from that commit (docs/calibration.md, §8 says how).
Columns used: `Time` (s), `Strain` (%), `Stress` (the source states no unit; by magnitude, a peak of
0.11 at 100 % strain, MPa). The strain has a gap from 72.8 to 92.5 % (the specimen softens at a
steadily rising stress); the rows are kept as they are.

Usage: make_measured_request.py PATH/TO/intensive_large-1.csv > request.json
       [--stress-unit MPa|kPa] [--effects auto|none]
"""
import argparse
import json
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", help="the mouse large-intestine CSV (columns Time, Strain, Stress)")
    ap.add_argument("--stress-unit", default="MPa")
    ap.add_argument("--effects", default="auto")
    a = ap.parse_args()
    with open(a.csv, encoding="utf-8-sig") as f:
        text = f.read()
    first = text.splitlines()[0] if text else ""
    # The source file is semicolon-separated with decimal commas; the importer reads both
    # (docs/calibration.md §6).
    header = [c.strip() for c in first.split(";" if ";" in first else ",")]
    for col in ("Time", "Strain", "Stress"):
        if col not in header:
            sys.exit(f"{a.csv}: no column {col!r} in the header {header}")
    req = {
        "tests": [{
            "name": "mouse large intestine (uniaxial force ramp)",
            "mode": "uniaxial",
            "csv": text,
            "columns": {"time": "Time", "strain": "Strain", "stress": "Stress"},
            "units": {"time": "s", "strain": "%", "stress": a.stress_unit},
        }],
        "effects": a.effects,
    }
    json.dump(req, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
