"""A full TF2 frame against raw embreex casting exactly its rays; its scaling and its peak memory.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/frame.py [--repeats N] [--class NAME]   (the variable is set below too)

Subject: one class of examples/tf2_roster (the largest mesh by default), its RED team, the
three-quarter view, square images, through Roster.scene as the audit builds it: TF2 engine shading
with the roster's key light (shadow rays) and fill light, the audit's frame AOVs (ndotl, albedo,
normal, ndotv, part). One thread on both sides: Visibility(threads=1), and the raw casts on one thread.

- frame: reference_shading.render.render of the scene (camera rays, G-buffer, shadow rays, shading,
  AOVs, resolve), the Visibility built once before (as the audit does).
- raw embreex: every Embree call the frame made, recorded once (a proxy in front of the
  Visibility's scene copies each call's float32 rays and arguments) and replayed on embreex's scene
  of the same faces (`vis.embreex_scene()`) with the same arguments: closest hit with hit data for
  the primary rays (`run(o, d, output=1)`), the occlusion query with tmax for the shadow rays. Only
  the replay is timed, not the copies. The frame itself casts through Embree's 16-ray packets where
  reference_shading.packets is available (printed): the floor stays raw embreex on the same rays, so
  a ratio below 1 means the frame is faster than embreex casting its rays alone.
- raw packets: the same replay on the frame's own packet scene (where it has one): what the rays
  cost the frame, for reading how much of the ratio is rays.
- ABBA: each repetition runs frame, raw, packets, packets, raw, frame; `ratio frame_vs_embreex_rays`
  is the sum of the frame times over the sum of the raw embreex times, per size and spp.
- `ratio frame_time_exponent_pixels`: the least-squares slope of log(frame time) against
  log(pixels) over 256², 512², 1024² at 16 spp (fastest of the repetitions each; 1.0 = linear).
- `peak_mb frame_1024_16spp`: the highest memory use during one 1024² x 16 spp frame above what a
  fresh process held before it (roster loaded, Visibility built): numpy's allocations by
  tracemalloc, and the resident set (VmHWM after resetting it through /proc/self/clear_refs, minus
  VmRSS before; in the benchmark's own process the heap already holds what earlier frames freed).
- huge pages: the 1024² x 16 spp frame with numpy's madvise(MADV_HUGEPAGE) on and off
  (numpy._core.multiarray._set_madvise_hugepage, what NUMPY_MADVISE_HUGEPAGE sets at import), ABBA.

The 1-minute load average is printed at start and end: the VM is shared, and its other work moves
both sides of each ratio (less so the ratio: frame and raw take turns within seconds).
"""
import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROSTER = Path(__file__).resolve().parents[1] / "examples" / "tf2_roster" / "roster.toml"
FRAME_NEEDS_AOVS = frozenset({"ndotl", "albedo", "normal", "ndotv", "part"})


class _Recorder:
    """Stands in front of an embreex scene: forwards every run() and keeps a copy of its arguments."""

    def __init__(self, scene):
        self.scene, self.calls = scene, []

    def run(self, o, d, **kw):
        self.calls.append((o.copy(), d.copy(), {k: (v.copy() if isinstance(v, np.ndarray) else v)
                                                for k, v in kw.items()}))
        return self.scene.run(o, d, **kw)


def _scene(roster, cls, size, spp):
    from reference_shading.camera import orbit_camera

    base = roster.scene(cls, roster.team_names[0], "three_quarter")
    cam = orbit_camera(base.geometry.bounds, view="three_quarter", projection="orthographic",
                       height_px=size, width_px=size, spp=spp)
    return dataclasses.replace(base, camera=cam)


def _load_avg() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _rss_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return 0


def _peak(cls) -> None:
    """Print the numpy (tracemalloc) and resident-set peaks, in MB, of one 1024² x 16 spp frame above
    the process after loading the roster and building the Visibility (a fresh process: nothing freed
    by earlier frames is lying in the heap for this one to reuse)."""
    from readkit.inputs.roster import load_roster
    from reference_shading.memory import command_allocator
    from reference_shading.plan import Needs
    from reference_shading.render import render
    from reference_shading.visibility import Visibility

    command_allocator()             # as the readkit command does (reference_shading.memory)
    roster = load_roster(ROSTER)
    scene = _scene(roster, cls, 1024, 16)
    vis = Visibility(scene.geometry, threads=1)
    rss_before = _rss_kb("VmRSS")
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")                                      # reset the peak RSS (VmHWM) to the current RSS
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    render(scene, Needs(aovs=FRAME_NEEDS_AOVS), visibility=vis)
    peak = (tracemalloc.get_traced_memory()[1] - base) / 2 ** 20
    tracemalloc.stop()
    print(f"{peak:.1f} {(_rss_kb('VmHWM') - rss_before) / 1024:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=2, help="ABBA repetitions per case (default 2)")
    ap.add_argument("--class", dest="cls", default=None, help="roster class (default: the largest mesh)")
    ap.add_argument("--peak", action="store_true", help="only the peak memory of one 1024² x 16 spp frame "
                    "(prints numpy MB and resident MB; run in a fresh process by the benchmark)")
    args = ap.parse_args()
    if args.peak:
        return _peak(args.cls)

    from numpy._core import multiarray

    from readkit.inputs.roster import load_roster
    from reference_shading.memory import command_allocator
    from reference_shading.plan import Needs
    from reference_shading.render import render
    from reference_shading.visibility import Visibility

    command_allocator()             # as the readkit command does (reference_shading.memory)
    print(f"frame benchmark: 1 thread, OPENBLAS_NUM_THREADS=1, {args.repeats} ABBA repetitions; "
          f"load average {_load_avg()} at start")
    roster = load_roster(ROSTER)
    cls = args.cls or max(roster.class_names, key=lambda c: len(roster.geometry(c).faces))
    needs = Needs(aovs=FRAME_NEEDS_AOVS)
    vis = Visibility(_scene(roster, cls, 8, 1).geometry, threads=1)
    print(f"subject: {cls} ({len(vis.geometry.faces):,} triangles), three-quarter view, TF2 engine, "
          f"lights {[(l.name, l.shadows) for l in _scene(roster, cls, 8, 1).lights]}, AOVs {sorted(FRAME_NEEDS_AOVS)}")
    print("the frame casts rays " + ("16 at a time (Embree packets, reference_shading.packets)" if vis.packets
                                     else "one at a time through embreex (no packet library)"))
    hugepage = os.environ.get("NUMPY_MADVISE_HUGEPAGE")
    print("numpy huge-page advice for the ratios: " + ("off, as the readkit command sets it" if hugepage is None
                                                       else f"NUMPY_MADVISE_HUGEPAGE={hugepage}"))

    def frame(scene):
        t = time.perf_counter()
        render(scene, needs, visibility=vis)
        return time.perf_counter() - t

    def recorded(scene):
        real = vis._scene
        vis._scene = rec = _Recorder(real)
        try:
            render(scene, needs, visibility=vis)
        finally:
            vis._scene = real
        return rec.calls

    def raw(calls, scene):
        t = time.perf_counter()
        for o, d, kw in calls:
            scene.run(o, d, **kw)
        return time.perf_counter() - t

    embreex, own = vis.embreex_scene(), vis._scene
    print()
    print(f"{'size':>6} {'spp':>4} {'rays':>12} {'shadow':>11} | {'frame s':>8} {'raw s':>8} {'packet s':>8} | ratio")
    times16 = {}
    for size in (256, 512, 1024):
        for spp in (1, 16):
            if size == 256 and spp == 1:
                continue
            scene = _scene(roster, cls, size, spp)
            frame(scene)                                  # warm-up (per-face tables, caches)
            calls = recorded(scene)
            n_primary = sum(len(o) for o, _, kw in calls if "dists" not in kw)
            n_shadow = sum(len(o) for o, _, kw in calls if "dists" in kw)
            f_t, r_t, p_t = [], [], []
            for _ in range(args.repeats):
                f_t.append(frame(scene))
                r_t.append(raw(calls, embreex))
                if own is not embreex:
                    p_t.append(raw(calls, own))
                    p_t.append(raw(calls, own))
                r_t.append(raw(calls, embreex))
                f_t.append(frame(scene))
            del calls
            if spp == 16:
                times16[size] = min(f_t)
            if size >= 512:
                packet = f"{sum(p_t) / len(p_t):8.3f}" if p_t else f"{'-':>8}"
                print(f"{size:>5}² {spp:>4} {n_primary:>12,} {n_shadow:>11,} | {sum(f_t) / len(f_t):8.3f} "
                      f"{sum(r_t) / len(r_t):8.3f} {packet} | ratio frame_vs_embreex_rays_{size}_{spp}spp "
                      f"{sum(f_t) / sum(r_t):.2f}")
    sizes = sorted(times16)
    slope = np.polyfit(np.log([s * s for s in sizes]), np.log([times16[s] for s in sizes]), 1)[0]
    print("frame seconds at 16 spp (fastest): " + ", ".join(f"{s}² {times16[s]:.3f}" for s in sizes))

    scene = _scene(roster, cls, 1024, 16)
    on_off = {True: [], False: []}
    initial = bool(multiarray._set_madvise_hugepage(False))
    for _ in range(args.repeats):
        for hp in (True, False, False, True):
            multiarray._set_madvise_hugepage(hp)
            on_off[hp].append(frame(scene))
    multiarray._set_madvise_hugepage(initial)
    print(f"huge pages, 1024² x 16 spp frame: madvise on {np.mean(on_off[True]):.3f} s, "
          f"off {np.mean(on_off[False]):.3f} s (means of {len(on_off[True])}; on/off "
          f"{np.mean(on_off[True]) / np.mean(on_off[False]):.2f})")

    import subprocess
    import sys

    done = subprocess.run([sys.executable, __file__, "--peak", "--class", cls], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(done.stderr)
    peak, rss = (float(x) for x in done.stdout.split())
    print(f"peak above the loaded scene, 1024² x 16 spp, one frame in a fresh process: numpy (tracemalloc) "
          f"{peak:.0f} MB, resident set {rss:.0f} MB")
    print()
    print(f"ratio frame_time_exponent_pixels {slope:.3f}")
    print(f"peak_mb frame_1024_16spp {peak:.0f}")
    print(f"load average {_load_avg()} at end")


if __name__ == "__main__":
    main()
