"""The example items audit in-process, on a 1-worker and on a 2-worker dask LocalCluster, in one run.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/items.py   (the variable is also set below)

Each run is readkit.audit.items.run_items on examples/workshop_items/items.toml with
examples/tf2_roster/roster.toml (the same jobs: every bare class once, every item × class × team);
the cluster runs include starting and closing the LocalCluster, as `readkit items` does. Printed:

    ratio dask_1worker_vs_inprocess   in-process time / 1-worker time   (cluster overhead; aim >= 0.9)
    ratio dask_2workers_vs_1worker    1-worker time / 2-worker time     (aim >= 1.6 where the cores scale)
    ratio embreex_2threads_vs_1       raw embreex: the same primary rays on 1 thread / split on 2 threads
    items_per_second                  item × class subjects per second, for each run
    load average                      before and after (the machine is shared)
"""
import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"

import time  # noqa: E402
from concurrent.futures import ThreadPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ITEMS = ROOT / "examples" / "workshop_items" / "items.toml"
ROSTER = ROOT / "examples" / "tf2_roster" / "roster.toml"


def timed(**kw):
    from readkit.audit.items import run_items

    t = time.perf_counter()
    result = run_items(ITEMS, ROSTER, **kw)
    return time.perf_counter() - t, result


def embreex_scaling(n_rays: int = 2_000_000) -> float:
    """t(1 thread) / t(2 threads) for the same primary rays against the soldier's Embree scene."""
    from readkit.inputs.roster import load_roster
    from reference_shading.visibility import Visibility

    geom = load_roster(ROSTER).geometry("soldier")
    vis = Visibility(geom, threads=1)
    rng = np.random.default_rng(0)
    lo, hi = geom.bounds
    o = np.zeros((n_rays, 3), np.float32)
    o[:, 0] = rng.uniform(lo[0], hi[0], n_rays)
    o[:, 1] = rng.uniform(lo[1], hi[1], n_rays)
    o[:, 2] = hi[2] + 1.0
    d = np.tile(np.array([0, 0, -1], np.float32), (n_rays, 1))
    run = vis._scene.run
    run(o[:1000], d[:1000], output=1)
    t = time.perf_counter()
    run(o, d, output=1)
    t1 = time.perf_counter() - t
    half = n_rays // 2
    with ThreadPoolExecutor(2) as pool:
        t = time.perf_counter()
        list(pool.map(lambda s: run(np.ascontiguousarray(o[s]), np.ascontiguousarray(d[s]), output=1),
                      (slice(0, half), slice(half, None))))
        t2 = time.perf_counter() - t
    vis.close()
    return t1 / t2


def main() -> None:
    from reference_shading.memory import keep_freed_memory

    keep_freed_memory()             # as the readkit command does (the workers do it themselves)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}  cores: {os.cpu_count()}")
    from readkit.inputs.items import load_items
    from readkit.inputs.roster import load_roster

    subjects = sum(len(it.classes) for it in load_items(ITEMS, load_roster(ROSTER)).items.values())
    t_in, r_in = timed(in_process=True)
    t_1, r_1 = timed(workers=1)
    t_2, r_2 = timed(workers=2)
    from readkit.report.json_report import strip_timings
    same = strip_timings(r_in.report) == strip_timings(r_1.report) == strip_timings(r_2.report)
    print(f"jobs: {r_in.report['settings']['jobs']}  item x class subjects: {subjects}  reports identical: {same}")
    for name, t in (("in-process", t_in), ("dask 1 worker", t_1), ("dask 2 workers", t_2)):
        print(f"{name:15s} {t:7.2f} s   items_per_second {subjects / t:.3f}")
    print(f"ratio dask_1worker_vs_inprocess {t_in / t_1:.3f}")
    print(f"ratio dask_2workers_vs_1worker {t_1 / t_2:.3f}")
    print(f"ratio embreex_2threads_vs_1 {embreex_scaling():.3f}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
