#!/usr/bin/env python3
"""Angle error of the gateway against the simulator's truth.

Input: the JSON lines of `anglegw dbc decode anglegw.dbc CAPTURE` (a candump of the bus holding both
SENSOR_RAW and ANGLE_OUT) and the simulator's --truth CSV. The gateway answers every SENSOR_RAW with
exactly one ANGLE_OUT, in order, so the n-th ANGLE_OUT belongs to the n-th SENSOR_RAW (whose x/y
counts find its truth row). The answer may appear after the next input on a busy bus, so frames are
paired by position in their own sequence, not by adjacency. Prints a summary; exit 1 when nothing
could be paired."""
import csv
import json
import math
import sys


def main(decoded_path, truth_path, skip_s=0.0):
    truth = list(csv.DictReader(open(truth_path)))
    rows = iter(truth)
    inputs, outputs, mismatched = [], [], 0
    for line in open(decoded_path):
        frame = json.loads(line)
        signals = frame["signals"]
        if frame["message"] == "SENSOR_RAW":
            for row in rows:
                if int(row["x_raw"]) == signals["X_RAW"] and int(row["y_raw"]) == signals["Y_RAW"]:
                    inputs.append(row)
                    break
                mismatched += 1
        elif frame["message"] == "ANGLE_OUT":
            outputs.append(signals)
    if len(inputs) != len(outputs):
        print(f"angle_error: {len(inputs)} SENSOR_RAW but {len(outputs)} ANGLE_OUT captured: the capture lost frames",
              file=sys.stderr)
    errors, valid, invalid = [], 0, 0
    start = float(inputs[0]["timestamp_s"]) if inputs else 0.0
    for row, signals in zip(inputs, outputs):
        if not signals["ANGLE_VALID"]:
            invalid += 1
        elif float(row["timestamp_s"]) - start >= skip_s:
            errors.append(signals["ANGLE"] - float(row["angle_deg"]))
            valid += 1
    if not errors:
        print("angle_error: no ANGLE_OUT could be paired with the truth", file=sys.stderr)
        return 1
    mean = sum(errors) / len(errors)
    rms = math.sqrt(sum(e * e for e in errors) / len(errors))
    spread = math.sqrt(sum((e - mean) ** 2 for e in errors) / len(errors))
    peak = max(abs(e) for e in errors)
    print(f"paired {valid} valid ANGLE_OUT frames with the truth ({invalid} invalid, {mismatched} truth rows unmatched)")
    print(f"angle error vs truth: mean {mean:+.4f} deg, rms {rms:.4f} deg, peak {peak:.4f} deg, "
          f"spread about the mean {spread:.4f} deg")
    return 0


if __name__ == "__main__":
    if len(sys.argv) < 3:
        print("usage: angle_error.py DECODED.jsonl TRUTH.csv [SKIP_SECONDS]", file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2], float(sys.argv[3]) if len(sys.argv) > 3 else 0.0))
