#!/usr/bin/python3
"""Two-pass against the path tracer at equal wall-clock time, against a converged reference.

Usage (paths relative to the repository):

    bench/equal_time.py [--width 512] [--height H] [--budgets 2,8,30] [--ref-spp 4096]
                        [--ref-time-limit 0] [--twopass rounds|calibrated] [--threads 0]
                        [--binary build/penumbra] SCENE [SCENE ...]

SCENE is a suite scene name (scenes/NAME.json with scenes/NAME.windows.json). For each
budget T (seconds) the path tracer gets `--time-limit T`, and so does the two-pass method
(`--twopass rounds`, the default: its rounds of more pencils spend the budget, and the table
shows the rounds done and the kept round's pencils). `--twopass calibrated` instead gives the
two-pass method the light pass that fits T: a calibration run at 2^16 pencils gives the light
pass's seconds per pencil and the fixed cost (scene build, map layout, eye pass), from which
the pencil count for T follows; the run is repeated with fewer pencils if it overshoots by
more than 15%. `--width 1280 --height 720` renders at 720p (the height is otherwise in
proportion). Prints a markdown table of relMSE (whole image, and over the sidecar's windows)
and the seconds each method actually took, with the reference's own noise. The reference is
bench/references.py's (cached in references/, two independent halves averaged;
`--ref-time-limit` caps each half's seconds).
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalsuite as ev  # noqa: E402
import references  # noqa: E402


def seconds_of(stats):
    return stats["seconds"]["total"]


def twopass_within(binary, scene, out, budget, extra):
    calib = ev.render(binary, scene, out, stats=out + ".json", args=["--light-rays", "65536"] + extra)
    s = calib["seconds"]
    light = s.get("light pass", 0.0)
    fixed = seconds_of(calib) - light
    rays = int(65536 * max(0.05, budget - fixed) / max(light, 1e-3))
    rays = max(4096, min(rays, 1 << 26))
    while True:
        stats = ev.render(binary, scene, out, stats=out + ".json",
                          args=["--light-rays", str(rays)] + extra)
        if seconds_of(stats) <= 1.15 * budget or rays <= 4096:
            return rays, stats
        rays = int(rays * 0.7)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenes", nargs="+")
    p.add_argument("--width", type=int, default=512)
    p.add_argument("--height", type=int, help="image height (default: in proportion)")
    p.add_argument("--budgets", default="2,8,30")
    p.add_argument("--ref-spp", type=int, default=4096)
    p.add_argument("--ref-time-limit", type=float, default=0, help="seconds per reference half")
    p.add_argument("--twopass", choices=("rounds", "calibrated"), default="rounds")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--binary")
    a = p.parse_args()
    binary = ev.find_binary(a.binary)
    budgets = [float(b) for b in a.budgets.split(",")]
    work = os.path.join(ev.REPO, "bench", "out", "equal_time")
    os.makedirs(work, exist_ok=True)
    for name in ev.suite_scenes(a.scenes):
        meta = references.ensure_reference(binary, name, a.width, a.ref_spp, a.ref_time_limit,
                                           a.threads, height=a.height)
        side = ev.sidecar(name)
        extra = ev.without_light_rays(side.get("twopass_args", []))
        windows = side.get("windows", {})
        w, h = meta["width"], meta["height"]
        cols = ["whole"] + list(windows)
        print("\n### %s (%dx%d; reference %s, %d spp per half, relMSE between halves %.2g)\n"
              % (name, w, h, meta["method"], meta["spp_per_half"], meta["relmse_halves"]))
        noise = [references.reference_noise(meta)] + [references.reference_noise(meta, c)
                                                      for c in cols[1:]]
        print("| budget | method | seconds | settings | " + " | ".join("relMSE " + c for c in cols) + " |")
        print("|---|---|---|---|" + "---|" * len(cols))
        for t in budgets:
            rows = []
            tp = os.path.join(work, "%s-twopass-%g.exr" % (name, t))
            threads = ["--threads", str(a.threads)]
            if a.twopass == "calibrated":
                rays, st = twopass_within(binary, meta["scene"], tp, t, extra + threads)
                rows.append(("two-pass", tp, seconds_of(st), "%d pencils" % rays))
            else:
                st = ev.render(binary, meta["scene"], tp, stats=tp + ".json",
                               args=extra + threads + ["--time-limit", str(t)])
                fig = st["figures"]
                rows.append(("two-pass", tp, seconds_of(st), "%d rounds, %d pencils%s"
                             % (fig["rounds"], fig["round_light_rays"],
                                "" if st["complete"] else ", INCOMPLETE")))
            pt = os.path.join(work, "%s-path-%g.exr" % (name, t))
            st = ev.render(binary, meta["scene"], pt, stats=pt + ".json",
                           args=["--method", "path", "--spp", str(1 << 24), "--time-limit", str(t)]
                           + threads)
            rows.append(("path", pt, seconds_of(st), "%d spp" % st["samples_per_pixel"]))
            for method, img, sec, settings in rows:
                errs = [ev.compare(binary, img, meta["path"])["relmse"]]
                for c in cols[1:]:
                    errs.append(ev.compare(binary, img, meta["path"],
                                           window=ev.pixel_window(windows[c], w, h))["relmse"])
                print("| %g s | %s | %.2f | %s | %s |" % (t, method, sec, settings,
                                                          " | ".join("%.3g" % e for e in errs)))
        print("| | reference noise (est.) | | | %s |"
              % " | ".join("-" if n is None else "%.2g" % n for n in noise))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
