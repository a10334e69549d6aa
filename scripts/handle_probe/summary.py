"""Per-kind summary of ours_<tag>.json vs Meta-World: python summary.py base fixA fixB fixAB"""
import os

PROBE_DIR = os.environ.get("HANDLE_PROBE_DIR", "runs/handle_probe")  # where the probe reads and writes
import json
import sys

import numpy as np

for tag in sys.argv[1:]:
    js = json.load(open(f"{PROBE_DIR}/ours_{tag}.json")); rows = js["rows"]
    print(f"--- {tag}")
    print(f"{'kind':27s} {'n':>2s} {'max|dhz|':>8s} {'max|dhand|':>10s} {'mean|dR|':>8s} {'max|dR|':>8s} {'succ MW':>7s} {'succ us':>7s} {'1st div>1cm (median)':>20s}")
    for kind in dict.fromkeys(r["kind"] for r in rows):
        rs = [r for r in rows if r["kind"] == kind]
        dR = [abs(r["R_mw"] - r["R_us"]) for r in rs]; fd = [r["first_div"] for r in rs if r["first_div"] > 0]
        print(f"{kind:27s} {len(rs):2d} {max(r['max_dhz'] for r in rs):8.3f} {max(r['max_dhand'] for r in rs):10.3f} {np.mean(dR):8.1f} {max(dR):8.1f} "
              f"{sum(r['succ_mw'] for r in rs):4.0f}/{len(rs):<2d} {sum(r['succ_us'] for r in rs):4.0f}/{len(rs):<2d} {len(fd):3d} div, median {int(np.median(fd)) if fd else -1}")
    if tag == "base":
        print("our active contact pairs (steps):", json.dumps(js["contacts"], indent=None))
