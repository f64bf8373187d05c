"""Seconds one `readkit audit` spends importing modules.

Run:  python benchmarks/imports.py [ROSTER.toml] [--repeats N]

Each repetition runs, in a fresh interpreter with `python -X importtime`, one
`readkit audit ROSTER --no-accuracy` (report.json only: `--no-html`; and once more with the page,
for comparison) and sums the cumulative import time of the top-level imports it made, whenever
they happened (start-up, or lazily during the audit). `seconds import_audit` is the median over
the repetitions of the --no-html run; the largest top-level packages of the last run are listed.
Python's own start-up imports (site, encodings) count too; -X importtime itself adds a little.
The 1-minute load average is printed: on the shared VM the same imports move by 2x with the load.
"""
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROSTER = Path(__file__).resolve().parents[1] / "examples" / "tf2_roster" / "roster.toml"
_LINE = re.compile(r"^import time:\s+(\d+) \|\s+(\d+) \|( +)(\S+)$")


def import_seconds(roster: Path, *flags: str) -> tuple[float, list[tuple[float, str]]]:
    """(seconds of top-level imports, [(seconds, module)] largest first) of one audit."""
    with tempfile.TemporaryDirectory() as out:
        code = ("import sys; from readkit.cli import main; "
                f"sys.exit(main(['audit', {str(roster)!r}, '--out', {out!r}, '--no-accuracy', *{list(flags)!r}]))")
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        done = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True, text=True,
                              env=env)
    if done.returncode not in (0, 1):
        raise SystemExit(f"audit failed ({done.returncode}): {done.stderr[-2000:]}")
    top = []
    for line in done.stderr.splitlines():
        m = _LINE.match(line)
        if m and len(m.group(3)) == 1:                 # one space: imported from the top, not by another import
            top.append((int(m.group(2)) / 1e6, m.group(4)))
    return sum(s for s, _ in top), sorted(top, reverse=True)


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("roster", nargs="?", type=Path, default=ROSTER)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"imports of one readkit audit (--no-accuracy), {args.repeats} runs each; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at start")
    import_seconds(args.roster, "--no-html")            # warm the file cache and generated meshes
    lean, full = [], []
    for _ in range(args.repeats):
        s, top = import_seconds(args.roster, "--no-html")
        lean.append(s)
        full.append(import_seconds(args.roster)[0])
    print("largest top-level imports (--no-html): " + ", ".join(f"{m} {s:.3f}" for s, m in top[:10]))
    print(f"with the HTML page: {statistics.median(full):.3f} s (runs {', '.join(f'{x:.3f}' for x in full)})")
    print(f"--no-html runs: {', '.join(f'{x:.3f}' for x in lean)}")
    print(f"seconds import_audit {statistics.median(lean):.3f}")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at end")


if __name__ == "__main__":
    main()
