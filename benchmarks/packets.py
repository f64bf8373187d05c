"""Coherent rays: Embree's 16-ray packets against single rays, on the rays of a TF2 frame.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/packets.py [--size 1024] [--spp 16] [--repeats 3]

embreex (the binding readkit uses) exposes only `EmbreeScene.run`, a loop over rtcIntersect1 /
rtcOccluded1. The Embree library it ships exports rtcIntersect16 / rtcOccluded16 as well, which
readkit's packet caster (reference_shading.packets, the optional C helper the renderer uses) calls.
On one thread, the same rays through:

- embreex: `scene.run(o, d, output=1)` in the renderer's casts of 2^17 rays (primary), and
  `run(o, d, dists=tmax, query="OCCLUDED")` as the frame called it (shadow rays);
- single: rtcIntersect1 / rtcOccluded1 from C (benchmarks/packets.c, compiled with the system C
  compiler against embreex's Embree; its own scene from the same float32 vertices and faces: what
  embreex does, without its Python-side set-up and output arrays);
- packet16: readkit's `PacketScene.run` in the same casts of 2^17 rays, 16 rays at a time through rtcIntersect16 / rtcOccluded16
  (a pixel's 16 samples are consecutive rays; shadow rays in the frame's order, consecutive covered
  samples), its output arrays included.

Subject and scene as benchmarks/frame.py (the largest example class, three-quarter view, square
image). Hits are compared (same hit mask, face and t within 1e-5 relative where both hit).
Fastest of --repeats interleaved runs; load average printed.
"""
import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import ctypes  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent


def _build(tmp: Path) -> ctypes.CDLL:
    import embreex

    libs = Path(embreex.__file__).resolve().parent.parent / "embreex.libs"
    lib = next(libs.glob("libembree4*.so*"))
    out = tmp / "packets.so"
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", "-o", str(out), str(HERE / "packets.c"), str(lib),
                    f"-Wl,-rpath,{libs}"], check=True)
    so = ctypes.CDLL(str(out))
    so.pk_scene.restype = ctypes.c_void_p
    so.pk_scene.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p, ctypes.c_long]
    so.pk_intersect1.argtypes = [ctypes.c_void_p, ctypes.c_long] + [ctypes.c_void_p] * 6
    so.pk_occluded1.argtypes = [ctypes.c_void_p, ctypes.c_long] + [ctypes.c_void_p] * 4
    return so


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    from benchmarks_frame import FRAME_NEEDS_AOVS, ROSTER, _Recorder, _scene
    from readkit.inputs.roster import load_roster
    from reference_shading import packets
    from reference_shading.camera import primary_rays
    from reference_shading.memory import command_allocator
    from reference_shading.plan import Needs
    from reference_shading.render import render
    from reference_shading.visibility import Visibility

    command_allocator()             # as the readkit command does (reference_shading.memory)
    if not packets.AVAILABLE:
        raise SystemExit("packet benchmark: readkit's packet caster is not available (reference_shading.packets)")
    print(f"packet benchmark: 1 thread; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at start")
    roster = load_roster(ROSTER)
    cls = max(roster.class_names, key=lambda c: len(roster.geometry(c).faces))
    scene = _scene(roster, cls, args.size, args.spp)
    vis = Visibility(scene.geometry, threads=1)
    rec = _Recorder(vis._scene)
    vis._scene = rec
    render(scene, Needs(aovs=FRAME_NEEDS_AOVS), visibility=vis)
    vis._scene = rec.scene
    shadow = [(o, d, kw["dists"]) for o, d, kw in rec.calls if "dists" in kw]
    so_ = np.concatenate([o for o, _, _ in shadow]) if shadow else np.zeros((0, 3), np.float32)
    sd = np.concatenate([d for _, d, _ in shadow]) if shadow else np.zeros((0, 3), np.float32)
    st = np.concatenate([t for _, _, t in shadow]) if shadow else np.zeros(0, np.float32)
    o, d = primary_rays(scene.camera, origin=vis.offset)
    o, d = np.ascontiguousarray(o), np.ascontiguousarray(d)
    n = len(o)
    print(f"subject: {cls} ({len(vis._faces):,} triangles), {args.size}² x {args.spp} spp: {n:,} primary rays, "
          f"{len(so_):,} shadow rays")

    with tempfile.TemporaryDirectory() as tmp:
        so = _build(Path(tmp))
        verts = np.ascontiguousarray(vis._vertices - vis.offset, dtype=np.float32)
        faces = np.ascontiguousarray(vis._faces, dtype=np.int32)
        sc = so.pk_scene(verts.ctypes.data, len(verts), faces.ctypes.data, len(faces))
        packet_scene = packets.PacketScene(verts, faces)
        out = {"single": (np.empty(n, np.int32), np.empty(n, np.float32), np.empty(n, np.float32),
                          np.empty(n, np.float32))}
        occ = {"single": np.empty(len(so_), np.uint8)}

        def embreex_primary():
            for a in range(0, n, 1 << 17):
                vis.embreex_scene().run(o[a:a + (1 << 17)], d[a:a + (1 << 17)], output=1)

        def embreex_shadow():
            for oo, dd, tt in shadow:
                vis.embreex_scene().run(oo, dd, dists=tt, query="OCCLUDED")

        def single_primary():
            so.pk_intersect1(sc, n, o.ctypes.data, d.ctypes.data, *(x.ctypes.data for x in out["single"]))

        def single_shadow():
            so.pk_occluded1(sc, len(so_), so_.ctypes.data, sd.ctypes.data, st.ctypes.data, occ["single"].ctypes.data)

        def packet_primary():                      # in the same casts of 2^17 rays as embreex above
            parts = [packet_scene.run(o[a:a + (1 << 17)], d[a:a + (1 << 17)], output=1) for a in range(0, n, 1 << 17)]
            out["packet16"] = tuple(np.concatenate([r[k] for r in parts]) for k in ("primID", "tfar", "u", "v"))

        def packet_shadow():
            occ["packet16"] = packet_scene.run(so_, sd, dists=st, query="OCCLUDED") >= 0   # embreex's: 0 blocked

        cases = {"primary embreex": embreex_primary, "primary single": single_primary,
                 "primary packet16": packet_primary, "shadow embreex": embreex_shadow,
                 "shadow single": single_shadow, "shadow packet16": packet_shadow}
        best = dict.fromkeys(cases, float("inf"))
        for rep in range(args.repeats):
            names = list(cases) if rep % 2 == 0 else list(reversed(cases))
            for name in names:
                t = time.perf_counter()
                cases[name]()
                best[name] = min(best[name], time.perf_counter() - t)

        ref = vis.embreex_scene().run(o, d, output=1)
        ref_hit = ref["primID"] >= 0
        for kind in ("single", "packet16"):
            prim, t, _, _ = out[kind]
            both = ref_hit & (prim >= 0)
            same_mask = np.array_equal(prim >= 0, ref_hit)
            same_face = float(np.mean(vis._face_of[prim[both]] == vis._face_of[ref["primID"][both]])) if both.any() else 1.0
            t_err = float(np.max(np.abs(t[both] - ref["tfar"][both]) / np.maximum(ref["tfar"][both], 1e-30))) if both.any() else 0.0
            print(f"{kind:>9}: hit mask equal to embreex: {same_mask}; same face on {same_face:.6f} of hits; "
                  f"max relative t difference {t_err:.2e}")
        if len(so_):
            ref_occ = vis.embreex_scene().run(so_, sd, dists=st, query="OCCLUDED") >= 0
            for kind in ("single", "packet16"):
                print(f"{kind:>9}: shadow rays blocked as embreex says: {float(np.mean(occ[kind].astype(bool) == ref_occ)):.6f}")

    print()
    for name, s in best.items():
        print(f"{name:<18} {s:8.3f} s")
    print(f"ratio packet16_vs_embreex_primary {best['primary embreex'] / best['primary packet16']:.2f}  (speed-up)")
    print(f"ratio packet16_vs_single_primary {best['primary single'] / best['primary packet16']:.2f}")
    if len(so_):
        print(f"ratio packet16_vs_embreex_shadow {best['shadow embreex'] / best['shadow packet16']:.2f}")
        print(f"ratio packet16_vs_single_shadow {best['shadow single'] / best['shadow packet16']:.2f}")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at end")


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(HERE))
    import importlib

    sys.modules["benchmarks_frame"] = importlib.import_module("frame")
    main()
