#!/usr/bin/python3
"""Converged references for the evaluation suite, by the unbiased integrators.

Usage (from anywhere; paths are relative to the repository):

    bench/references.py [--width 256] [--height H] [--spp 4096] [--time-limit 0]
                        [--threads 0] [--binary build/penumbra] [--force] [SCENE ...]

For each suite scene (scenes/NAME.json with a scenes/NAME.windows.json sidecar; all of them
if none is named) this renders two independent halves with different seeds, by the scene's
reference method (evalsuite.reference_method: the sidecar's "reference", else `--method bdpt`
for scenes with mirrors or glass, whose caustics the path tracer cannot converge, else
`--method path`) at `--max-depth` MAX_DEPTH (32: the default 8 leaves a closed room's deeper
interreflection out), measures how converged they are (relMSE of half A against half B, by
`penumbra compare`, over the whole image and over each window of the sidecar), and averages
them into the reference (`penumbra average`; without that subcommand half A alone is the
reference, and meta.json says so). The table it prints flags windows whose reference noise is
above 1e-3.

Results are cached outside git under references/NAME/KEY/METHOD/ (references/ is gitignored),
KEY hashing the scene file, its meshes and the resolution: a changed scene re-renders, an
unchanged one is reused unless more samples are asked for than the cache holds, it was rendered
at another depth, or --force.
Each folder holds A.exr, B.exr, reference.exr, reference.png and meta.json:

    {"method": "bdpt", "spp_per_half": N, "seconds_per_half": [a, b], "relmse_halves": r,
     "relmse_halves_windows": {"caustic": rc, ...},
     "relmse_reference_estimate": r / 4, "averaged": true}

relMSE(A, B) is about twice each half's own error, so the average of the two is about r / 4
from the truth (for unbiased, independent halves).

--width scales the camera (height in proportion) by writing a temporary copy of the scene;
--time-limit caps each half (whole passes), whichever of it and --spp comes first.
"""

import argparse
import json
import os
import shutil
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalsuite as ev  # noqa: E402

CACHE = os.path.join(ev.REPO, "references")
SEEDS = (1001, 2002)
# Scattering events per reference path. The integrators' default of 8 truncates a closed room:
# room-spheres at 96 x 96 read 5% darker at --max-depth 8 than at 20 with the path tracer, and
# bdpt at its default 12% darker in the shadow window. 32 leaves about rho^32 of the light out.
MAX_DEPTH = 32
NOISE_GOAL = 1e-3  # reference relMSE (estimated) the report aims at in every window


def ensure_reference(binary, name, width, spp, time_limit=0, threads=0, force=False,
                     log=sys.stderr, height=None):
    """Renders (or reuses) the reference of scene `name` at `width` (and `height`, if given);
    returns its meta dict, with "path" the reference EXR and "scene" the scaled scene copy."""
    scene, w, h, key = ev.scaled_scene(name, width, os.path.join(CACHE, "scenes"), height)
    method = ev.reference_method(name)
    folder = os.path.join(CACHE, name, key, method)
    meta_path = os.path.join(folder, "meta.json")
    if not force and os.path.exists(meta_path):
        with open(meta_path) as f:
            meta = json.load(f)
        deep = meta.get("max_depth") == MAX_DEPTH
        if deep and (meta["spp_per_half"] >= spp or
                     (time_limit and meta.get("time_limit") == time_limit)):
            meta.update(path=os.path.join(folder, "reference.exr"), scene=scene)
            log.write("references: %s %dx%d cached (%d spp per half, relMSE(A,B) %.3g)\n"
                      % (name, w, h, meta["spp_per_half"], meta["relmse_halves"]))
            return meta
    os.makedirs(folder, exist_ok=True)
    seconds, spps = [], []
    for half, seed in zip("AB", SEEDS):
        args = ["--method", method, "--spp", str(spp), "--seed", str(seed),
                "--threads", str(threads), "--max-depth", str(MAX_DEPTH)]
        if time_limit:
            args += ["--time-limit", str(time_limit)]
        t0 = time.time()
        stats = ev.render(binary, scene, os.path.join(folder, half + ".exr"),
                          png=os.path.join(folder, half + ".png"),
                          stats=os.path.join(folder, half + "-stats.json"), args=args)
        seconds.append(round(time.time() - t0, 2))
        spps.append(stats["samples_per_pixel"])
        log.write("references: %s half %s: %d spp, %.1f s\n" % (name, half, spps[-1], seconds[-1]))
    a, b = os.path.join(folder, "A.exr"), os.path.join(folder, "B.exr")
    err = ev.compare(binary, a, b)
    aspect = ev.scene_aspect(name)
    windows = {wn: ev.compare(binary, a, b, window=ev.pixel_window(frac, w, h, aspect))["relmse"]
               for wn, frac in ev.sidecar(name).get("windows", {}).items()}
    ref = os.path.join(folder, "reference.exr")
    averaged = ev.has_average(binary)
    if averaged:
        ev.run([binary, "average", a, b, "-o", ref, "--png", os.path.join(folder, "reference.png")])
    else:
        shutil.copyfile(a, ref)
        shutil.copyfile(os.path.join(folder, "A.png"), os.path.join(folder, "reference.png"))
    meta = {"scene": name, "method": method, "width": w, "height": h,
            "spp_per_half": min(spps),
            "time_limit": time_limit, "max_depth": MAX_DEPTH, "seconds_per_half": seconds,
            "relmse_halves": err["relmse"], "relmse_halves_windows": windows,
            "relmse_reference_estimate": err["relmse"] / (4 if averaged else 2),
            "averaged": averaged}
    with open(meta_path, "w") as f:
        json.dump(meta, f, indent=1)
    log.write("references: %s (%s) relMSE(A,B) %.3g -> reference about %.3g\n"
              % (name, method, err["relmse"], meta["relmse_reference_estimate"]))
    meta.update(path=ref, scene=scene)
    return meta


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenes", nargs="*", help="suite scene names (default: all)")
    p.add_argument("--width", type=int, default=256, help="image width (height in proportion)")
    p.add_argument("--height", type=int, help="image height (e.g. --width 1280 --height 720)")
    p.add_argument("--spp", type=int, default=4096, help="samples per pixel per half")
    p.add_argument("--time-limit", type=float, default=0, help="seconds per half (0 = none)")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--binary", help="penumbra executable (default: build/penumbra)")
    p.add_argument("--force", action="store_true", help="re-render even if cached")
    a = p.parse_args()
    binary = ev.find_binary(a.binary)
    rows = []
    for name in ev.suite_scenes(a.scenes):
        m = ensure_reference(binary, name, a.width, a.spp, a.time_limit, a.threads, a.force,
                             height=a.height)
        rows.append((name, m))
    for line in noise_table(rows):
        print(line)


def reference_noise(m, window=None):
    """Estimated relMSE of the reference itself, over the image or one window."""
    r = m["relmse_halves"] if window is None else m.get("relmse_halves_windows", {}).get(window)
    if r is None:
        return None
    return r / (4 if m.get("averaged") else 2)


def noise_table(rows):
    """Markdown rows: each reference's method, samples and noise, whole and per window; a
    window above NOISE_GOAL is marked."""
    out = ["| scene | method | size | spp per half | s per half | relMSE(A,B) | reference noise "
           "(est.) | per window (est.) |", "|---|---|---|---|---|---|---|---|"]
    for name, m in rows:
        wins = []
        for wn in m.get("relmse_halves_windows", {}):
            n = reference_noise(m, wn)
            wins.append("%s %.2g%s" % (wn, n, " **over 1e-3**" if n > NOISE_GOAL else ""))
        out.append("| %s | %s | %dx%d | %d | %s | %.3g | %.3g | %s |" % (
            name, m.get("method", "path"), m["width"], m["height"], m["spp_per_half"],
            " / ".join("%.0f" % s for s in m.get("seconds_per_half", [])),
            m["relmse_halves"], m["relmse_reference_estimate"], "; ".join(wins)))
    return out


if __name__ == "__main__":
    main()
