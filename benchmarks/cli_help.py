"""Wall-clock of `python -m mjx_maml.train --help`, `python -m mjx_maml.evaluate --help` and `python -m
mjx_maml.render --help` (GitHub issue 15: under 5 s on the 2-core machine), each run `--repeats` times in
a fresh interpreter.

    python benchmarks/cli_help.py [--repeats 3] [--out benchmarks/results/cpu_cli_help.json]

What keeps it fast (the heavy imports come after argument parsing) is a test
(`tests/test_faults.py::test_commands_import_nothing_heavy_before_parsing`); the time is measured here.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import common

REPO = Path(__file__).resolve().parent.parent
COMMANDS = ("mjx_maml.train", "mjx_maml.evaluate", "mjx_maml.render")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    args = parser.parse_args(argv)
    result = {"machine": common.machine_info(), "command": " ".join(sys.argv), "seconds": {}}
    for module in COMMANDS:
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", module, "--help"], cwd=REPO, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
        result["seconds"][module] = times
        print(f"{module} --help: median {statistics.median(times):.2f} s, min {min(times):.2f} s "
              f"({args.repeats} runs) | load {common.load_average()}", flush=True)
    if args.out:
        args.out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
