#!/usr/bin/python3
"""Map layout, memory and light-pass time of the two-pass method against triangle count.

Usage (paths relative to the repository):

    bench/dense_meshes.py [--triangles 10000,100000,1000000,10000000] [--binary build/penumbra]
                          [--threads 2] [--work DIR]

For each count, writes a tessellated sphere over a floor (bench/dense_sphere.py: 640 x 480,
a sphere luminaire) and renders it twice, by the default two-pass method and by the path
tracer at 4 samples per pixel, and prints one Markdown table row per count from the --stats
files: mesh load, scene build, map layout (and its ratio to the build), light pass and total
seconds,
map memory, and the peak memory of each run (the total's ratio to the path tracer's too).
The renders run one at a time (a 10 M-triangle run takes about 5 GB).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def render(binary, scene, out, method, threads):
    stats = out + ".json"
    cmd = [binary, "render", scene, "-o", out + ".exr", "--stats", stats, "--threads",
           str(threads), "--quiet"]
    if method == "path":
        cmd += ["--method", "path", "--spp", "4"]
    subprocess.run(cmd, check=True)
    with open(stats) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--triangles", default="10000,100000,1000000,10000000")
    ap.add_argument("--binary", default="build/penumbra")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--work", default=None, help="folder for the meshes (default: a temporary one)")
    args = ap.parse_args()
    binary = os.path.abspath(args.binary)
    work = args.work or tempfile.mkdtemp(prefix="dense-meshes-")
    print("| triangles | mesh load s | build s | layout s | layout / build | light pass s "
          "| two-pass total s | path 4 spp total s | ratio | map MiB | peak GB two-pass "
          "| peak GB path |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in [int(x) for x in args.triangles.split(",")]:
        folder = os.path.join(work, str(n))
        subprocess.run([sys.executable, os.path.join(HERE, "dense_sphere.py"), folder,
                        "--triangles", str(n)], check=True, stdout=subprocess.DEVNULL)
        scene = os.path.join(folder, "mesh.json")
        tp = render(binary, scene, os.path.join(folder, "twopass"), "twopass", args.threads)
        pt = render(binary, scene, os.path.join(folder, "path"), "path", args.threads)
        s, p = tp["seconds"], pt["seconds"]
        # The render's total does not include reading the mesh file; both runs read it.
        t_tp = s["total"] + s.get("mesh load", 0)
        t_pt = p["total"] + p.get("mesh load", 0)
        print(f"| {n:,} | {s.get('mesh load', 0):.2f} | {s['scene build']:.2f} "
              f"| {s['map layout']:.2f} | {s['map layout'] / s['scene build']:.2f} "
              f"| {s['light pass']:.2f} | {t_tp:.2f} | {t_pt:.2f} "
              f"| {t_tp / t_pt:.1f} | {tp['figures']['map_memory_bytes'] / 2**20:.0f} "
              f"| {tp['peak_memory_bytes'] / 1e9:.2f} | {pt['peak_memory_bytes'] / 1e9:.2f} |",
              flush=True)


if __name__ == "__main__":
    main()
