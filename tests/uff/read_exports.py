"""Reads boresim's UFF 58 exports with pyuff and compares them with the result documents they came from.

Usage: python read_exports.py DIR   (DIR holds modal.json + modal.uff and sweep.json + sweep.uff, written by
`boresim run JOB --format uff58` and `boresim run JOB`; tests/uff/run.sh makes them)

modal: a complex receptance (function type 4), abscissa = result frf.frequency_hz, data = real_m_n + i imag_m_n;
sweep: a complex first-harmonic receptance, abscissa = points[].frequency_hz, data = points[].receptance_real_m_n
+ i receptance_imag_m_n (the damped bar's ensemble mean). Equal to 1e-12 relative.
"""
import json
import os
import sys

import numpy as np
import pyuff


def close(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 1e-12 * np.maximum(np.abs(a), np.abs(b))))


def main(d):
    failures = []
    modal = json.load(open(os.path.join(d, "modal.json")))
    sets = pyuff.UFF(os.path.join(d, "modal.uff")).read_sets()
    sets = sets if isinstance(sets, list) else [sets]
    s = sets[0]
    frf = modal["frf"]
    if s["func_type"] != 4:
        failures.append(f"modal: function type {s['func_type']}, not 4 (FRF)")
    if not close(s["x"], frf["frequency_hz"]):
        failures.append("modal: frequencies differ")
    data = np.asarray(s["data"])
    if not (close(data.real, frf["real_m_n"]) and close(data.imag, frf["imag_m_n"])):
        failures.append("modal: receptance values differ")

    sweep = json.load(open(os.path.join(d, "sweep.json")))
    sets = pyuff.UFF(os.path.join(d, "sweep.uff")).read_sets()
    s = sets[0] if isinstance(sets, list) else sets
    pts = sweep["points"]
    if not close(s["x"], [p["frequency_hz"] for p in pts]):
        failures.append("sweep: frequencies differ")
    data = np.asarray(s["data"])
    if s["func_type"] != 4 or not np.iscomplexobj(data):
        failures.append(f"sweep: function type {s['func_type']} with {data.dtype} data, not a complex FRF")
    elif not (close(data.real, [p["receptance_real_m_n"] for p in pts])
              and close(data.imag, [p["receptance_imag_m_n"] for p in pts])):
        failures.append("sweep: receptance values differ")
    for f in failures:
        print("FAIL", f)
    print(f"pyuff read boresim's exports: modal {len(frf['frequency_hz'])} points, sweep {len(pts)} points, "
          f"{'all equal to 1e-12' if not failures else str(len(failures)) + ' failures'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
