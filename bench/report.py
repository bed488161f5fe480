#!/usr/bin/python3
"""The evaluation report: two-pass, path tracer and bdpt at equal time, and error against time.

Usage (from anywhere; paths are relative to the repository):

    bench/report.py [--width 256] [--height H] [--ref-spp 4096] [--ref-time-limit 0]
                    [--time-scale 1] [--budgets 2,8,30] [--threads 0]
                    [--binary build/penumbra] [--out bench/report.md] [SCENE ...]

For each suite scene (scenes/NAME.json with scenes/NAME.windows.json; all if none is named):

1. the converged reference, rendered or taken from the cache by bench/references.py
   (--ref-spp samples per pixel per half, or --ref-time-limit seconds per half), by bdpt for
   scenes with mirrors or glass and by the path tracer otherwise; its noise (relMSE between
   its halves, whole and per window) is reported beside every error;
2. a two-pass render with its defaults (plus the sidecar's "twopass_args"); its total seconds
   come from its --stats JSON;
3. path-traced and bdpt renders given `--time-limit` = those seconds (times --time-scale) and
   a huge --spp, so the three methods get the same wall-clock time;
4. relMSE of each against the reference, over the whole image and over each named window of
   the sidecar (fractions of the image, so any size works); false-colour difference images
   (`penumbra compare --diff`, one scale for the methods of a scene: a luminance difference of
   the reference's mean shows full red);
5. error against time (--budgets, seconds; "" for none): the path tracer and bdpt get each
   budget as --time-limit, the two-pass the light pass that fits it (bench/equal_time.py's
   calibration); a PNG plot per scene (matplotlib: `apt-get install python3-matplotlib`, or
   scripts/setup.sh) with a panel for the whole image and one per window, and the reference's
   noise as a dashed line: below it, differences stop meaning anything;
6. time per pass, rays by kind, map memory, and the paper's headline figure: shadow rays per
   surface against the pixels the surface covers (the stats' "surfaces" rows).

--width alone keeps each scene's aspect ratio; --width 1280 --height 720 renders that size
(the vertical field of view is kept and windows follow the content). Writes the markdown
report to --out (default bench/report.md), its PNGs to a folder beside it named like it
(bench/report/), and the EXRs and stats JSON to bench/out/ (gitignored). The run is CPU-heavy
(every scene: three equal-time renders and three methods at each budget): on a shared machine
run it under `nice -n 19` at a small size (--width 96 to 256).
"""

import argparse
import datetime
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import equal_time  # noqa: E402
import evalsuite as ev  # noqa: E402
import references  # noqa: E402

METHODS = ("twopass", "path", "bdpt")
LABEL = {"twopass": "two-pass", "path": "path", "bdpt": "bdpt"}

HUGE_SPP = 1 << 24


def git_revision():
    try:
        rev = subprocess.run(["git", "-C", ev.REPO, "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", ev.REPO, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return rev + (" (with uncommitted changes)" if dirty else "")
    except OSError:
        return "unknown"


def fmt_int(v):
    return "{:,}".format(int(v)).replace(",", " ")


def fmt_g(v):
    return "%.3g" % v


def errors_of(binary, exr, ref, windows, w, h, aspect, diff=None, diff_scale=None):
    errs = {"whole": ev.compare(binary, exr, ref, diff=diff, diff_scale=diff_scale)}
    for wname, frac in windows.items():
        errs[wname] = ev.compare(binary, exr, ref, window=ev.pixel_window(frac, w, h, aspect))
    return errs


def render_scene(binary, name, a, img_dir, out_dir):
    side = ev.sidecar(name)
    ref = references.ensure_reference(binary, name, a.width, a.ref_spp, a.ref_time_limit,
                                      a.threads, height=a.height)
    scene = ref["scene"]
    w, h = ref["width"], ref["height"]
    aspect = ev.scene_aspect(name)
    windows = side.get("windows", {})
    res = {"name": name, "ref": ref, "width": w, "height": h, "methods": {}, "budgets": []}
    shutil.copyfile(os.path.join(os.path.dirname(ref["path"]), "reference.png"),
                    os.path.join(img_dir, name + "-reference.png"))

    tp_args = ["--method", "twopass", "--seed", "7", "--threads", str(a.threads)]
    tp_args += side.get("twopass_args", [])
    exrs = {m: os.path.join(out_dir, "%s-%s.exr" % (name, m)) for m in METHODS}
    stats = {}
    stats["twopass"] = ev.render(binary, scene, exrs["twopass"],
                                 png=os.path.join(img_dir, name + "-twopass.png"),
                                 stats=os.path.join(out_dir, name + "-twopass-stats.json"),
                                 args=tp_args)
    budget = stats["twopass"]["seconds"]["total"] * a.time_scale
    res["args"] = {"twopass": tp_args}
    for m in ("path", "bdpt"):
        args = ["--method", m, "--seed", "7", "--threads", str(a.threads),
                "--spp", str(HUGE_SPP), "--time-limit", "%.3f" % budget]
        stats[m] = ev.render(binary, scene, exrs[m], png=os.path.join(img_dir, "%s-%s.png" % (name, m)),
                             stats=os.path.join(out_dir, "%s-%s-stats.json" % (name, m)), args=args)
        res["args"][m] = args

    scale = max(ev.compare(binary, exrs["twopass"], ref["path"])["mean_b"], 1e-6)
    for m in METHODS:
        errs = errors_of(binary, exrs[m], ref["path"], windows, w, h, aspect,
                         diff=os.path.join(img_dir, "%s-%s-diff.png" % (name, m)), diff_scale=scale)
        res["methods"][m] = {"stats": stats[m], "errors": errs}
    sys.stderr.write("report: %s %.2f s each: %s\n" % (name, budget, ", ".join(
        "%s relMSE %.3g" % (m, res["methods"][m]["errors"]["whole"]["relmse"]) for m in METHODS)))

    # Error against time.
    work = os.path.join(out_dir, "budgets")
    os.makedirs(work, exist_ok=True)
    for t in a.budget_list:
        row = {"budget": t, "methods": {}}
        tp = os.path.join(work, "%s-twopass-%g.exr" % (name, t))
        rays, st = equal_time.twopass_within(binary, scene, tp, t,
                                             ["--threads", str(a.threads)] + ev.without_light_rays(
                                                 side.get("twopass_args", [])))
        row["methods"]["twopass"] = {"exr": tp, "stats": st, "settings": "%d pencils" % rays}
        for m in ("path", "bdpt"):
            exr = os.path.join(work, "%s-%s-%g.exr" % (name, m, t))
            st = ev.render(binary, scene, exr, stats=exr + ".json",
                           args=["--method", m, "--seed", "11", "--threads", str(a.threads),
                                 "--spp", str(HUGE_SPP), "--time-limit", str(t)])
            row["methods"][m] = {"exr": exr, "stats": st, "settings": "%d spp" % st["samples_per_pixel"]}
        for m, r in row["methods"].items():
            r["errors"] = errors_of(binary, r["exr"], ref["path"], windows, w, h, aspect)
        res["budgets"].append(row)
        sys.stderr.write("report: %s at %g s: %s\n" % (name, t, ", ".join(
            "%s %.3g" % (m, row["methods"][m]["errors"]["whole"]["relmse"]) for m in METHODS)))
    if res["budgets"]:
        res["plot"] = plot_scene(res, windows, img_dir)
    return res


def plot_scene(res, windows, img_dir):
    """Error against time, a panel for the whole image and one per window; returns the file
    name (in img_dir) or None without matplotlib."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.stderr.write("report: no matplotlib (apt-get install python3-matplotlib): no plots\n")
        return None
    panels = ["whole"] + list(windows)
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.4), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        for m, style in zip(METHODS, ("o-", "s-", "^-")):
            xs = [r["methods"][m]["stats"]["seconds"]["total"] for r in res["budgets"]]
            ys = [max(r["methods"][m]["errors"][panel]["relmse"], 1e-9) for r in res["budgets"]]
            ax.plot(xs, ys, style, label=LABEL[m])
        noise = references.reference_noise(res["ref"], None if panel == "whole" else panel)
        if noise:
            ax.axhline(noise, color="grey", linestyle="--", label="reference noise")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("seconds")
        ax.set_title(panel)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("relMSE against the reference")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("%s (%dx%d)" % (res["name"], res["width"], res["height"]))
    fig.tight_layout()
    name = res["name"] + "-error-time.png"
    fig.savefig(os.path.join(img_dir, name), dpi=90)
    plt.close(fig)
    return name


def write_report(results, a, out_md, img_rel):
    window_names = []
    for r in results:
        for wn in ev.sidecar(r["name"]).get("windows", {}):
            if wn not in window_names:
                window_names.append(wn)
    L = []
    L.append("# Evaluation: two-pass, path tracer and bdpt at equal time\n")
    L.append("Generated by `bench/report.py %s` on %s, revision %s.\n"
             % (" ".join(sys.argv[1:]), datetime.datetime.now().strftime("%Y-%m-%d %H:%M"),
                git_revision()))
    L.append("Each scene is rendered by the two-pass method with its defaults; the path tracer "
             "and the bidirectional path tracer then get the same wall-clock time "
             "(`--time-limit`, whole passes). All are compared with a converged reference "
             "(`bench/references.py`: two independent halves, averaged; bdpt for scenes with "
             "mirrors or glass, the path tracer otherwise). relMSE = mean of (a - b)^2 / "
             "(b^2 + 0.01) over pixels and channels. Windows are the named regions of each "
             "scene's `scenes/NAME.windows.json`. \"ref. noise\" is the reference's own "
             "estimated relMSE (relMSE between its halves / 4): errors near it are below what "
             "this reference can resolve.\n")

    L.append("## References and their noise\n")
    L.append("The aim is a reference noise of at most 1e-3 in every window; windows above it "
             "are marked.\n")
    L.extend(references.noise_table([(r["name"], r["ref"]) for r in results]))
    L.append("")

    L.append("## Error at equal time (relMSE against the reference; ref. noise in brackets)\n")
    head = "| scene | size | method | seconds | spp | whole |"
    head += "".join(" %s |" % wn for wn in window_names)
    L.append(head)
    L.append("|" + "---|" * (6 + len(window_names)))
    for r in results:
        for method in METHODS:
            m = r["methods"][method]
            noise = references.reference_noise(r["ref"])
            cells = [r["name"], "%dx%d" % (r["width"], r["height"]), LABEL[method],
                     "%.2f" % m["stats"]["seconds"]["total"], str(m["stats"]["samples_per_pixel"]),
                     "%s (%s)" % (fmt_g(m["errors"]["whole"]["relmse"]), fmt_g(noise))]
            for wn in window_names:
                e = m["errors"].get(wn)
                n = references.reference_noise(r["ref"], wn)
                cells.append("%s (%s)" % (fmt_g(e["relmse"]), fmt_g(n) if n is not None else "-")
                             if e else "")
            L.append("| " + " | ".join(cells) + " |")
    L.append("")

    if any(r["budgets"] for r in results):
        L.append("## Error against time\n")
        L.append("Path tracer and bdpt with `--time-limit` = the budget; the two-pass with the "
                 "light pass that fits it (its seconds are what it took). The plots show the "
                 "same figures with the reference's noise as a dashed line.\n")
        head = "| scene | budget | method | seconds | settings | whole |"
        head += "".join(" %s |" % wn for wn in window_names)
        L.append(head)
        L.append("|" + "---|" * (6 + len(window_names)))
        for r in results:
            for row in r["budgets"]:
                for method in METHODS:
                    m = row["methods"][method]
                    cells = [r["name"], "%g s" % row["budget"], LABEL[method],
                             "%.2f" % m["stats"]["seconds"]["total"], m["settings"],
                             fmt_g(m["errors"]["whole"]["relmse"])]
                    for wn in window_names:
                        e = m["errors"].get(wn)
                        cells.append(fmt_g(e["relmse"]) if e else "")
                    L.append("| " + " | ".join(cells) + " |")
        L.append("")
        for r in results:
            if r.get("plot"):
                L.append("![%s: error against time](%s/%s)\n" % (r["name"], img_rel, r["plot"]))

    L.append("## Time per pass (seconds)\n")
    cols = ["scene build", "map layout", "light pass", "eye pass", "path tracing", "bdpt", "total"]
    L.append("| scene | method | " + " | ".join(cols) + " |")
    L.append("|---|---|" + "---|" * len(cols))
    for r in results:
        for method in METHODS:
            s = r["methods"][method]["stats"]["seconds"]
            L.append("| %s | %s | %s |" % (r["name"], LABEL[method],
                                           " | ".join("%.3f" % s[c] if c in s else "" for c in cols)))
    L.append("")

    L.append("## Rays by kind, map memory\n")
    L.append("bdpt counts its camera subpaths as camera and bounce rays, its light subpaths as "
             "light rays and every connection (light tracing's included) as a shadow ray.\n")
    kinds = ["camera", "shadow", "bounce", "feeler", "light", "caustic", "diffuse", "total"]
    L.append("| scene | method | " + " | ".join(kinds) + " | shadow rays / pixel | map memory (MiB) |")
    L.append("|---|---|" + "---|" * (len(kinds) + 2))
    for r in results:
        for method in METHODS:
            st = r["methods"][method]["stats"]
            fig = st.get("figures", {})
            mem = fig.get("map_memory_bytes")
            L.append("| %s | %s | %s | %s | %s |" % (
                r["name"], LABEL[method], " | ".join(fmt_int(st["rays"][k]) for k in kinds),
                "%.2f" % fig.get("shadow_rays_per_pixel", 0),
                "%.1f" % (mem / 2**20) if mem is not None else ""))
    L.append("")

    L.append("## Shadow rays against pixels, per surface (the paper's headline)\n")
    L.append("Two-pass: shadow lines of the light pass landing on the surface; the eye pass casts "
             "none. Path tracer: next-event shadow rays cast from the surface, at the spp it "
             "reached in the same time. The paper's claim: two-pass needs about one shadow ray "
             "per covered pixel or fewer, a gathering renderer m x pixels (m = 4..64).\n")
    L.append("| scene | surface | pixels | two-pass shadow rays | per pixel | path shadow rays | per pixel |")
    L.append("|---|---|---|---|---|---|---|")
    for r in results:
        tp_rows = {s["name"]: s for s in r["methods"]["twopass"]["stats"].get("surfaces", [])}
        pt_rows = {s["name"]: s for s in r["methods"]["path"]["stats"].get("surfaces", [])}
        for sname, row in tp_rows.items():
            px = row["pixels"]
            ps = pt_rows.get(sname, {}).get("shadow_rays", 0)
            per = (lambda n: "%.2f" % (n / px) if px else "-")
            L.append("| %s | %s | %s | %s | %s | %s | %s |" % (
                r["name"], sname, fmt_int(px), fmt_int(row["shadow_rays"]), per(row["shadow_rays"]),
                fmt_int(ps), per(ps)))
    L.append("")

    L.append("## Images\n")
    L.append("Difference images: |luminance difference| in false colour (black, blue, green, "
             "yellow, red = the reference's mean luminance or more), the same scale for the "
             "three methods of a scene.\n")
    L.append("| scene | reference | two-pass | path, equal time | bdpt, equal time | two-pass diff | path diff | bdpt diff |")
    L.append("|---|---|---|---|---|---|---|---|")
    for r in results:
        n = r["name"]
        imgs = ["%s-reference.png" % n] + ["%s-%s.png" % (n, m) for m in METHODS] + \
               ["%s-%s-diff.png" % (n, m) for m in METHODS]
        L.append("| %s | %s |" % (n, " | ".join("![](%s/%s)" % (img_rel, i) for i in imgs)))
    L.append("")
    with open(out_md, "w") as f:
        f.write("\n".join(L))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenes", nargs="*", help="suite scene names (default: all)")
    p.add_argument("--width", type=int, default=256, help="image width (height in proportion)")
    p.add_argument("--height", type=int, help="image height (e.g. --width 1280 --height 720)")
    p.add_argument("--budgets", default="2,8,30",
                   help="seconds for the error-against-time plot, comma-separated (\"\" = none)")
    p.add_argument("--ref-spp", type=int, default=4096, help="reference spp per half")
    p.add_argument("--ref-time-limit", type=float, default=0, help="reference seconds per half")
    p.add_argument("--time-scale", type=float, default=1.0,
                   help="path tracer time = two-pass time x this")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--binary", help="penumbra executable (default: build/penumbra)")
    p.add_argument("--out", default=os.path.join(ev.REPO, "bench", "report.md"))
    p.add_argument("--resume", action="store_true",
                   help="take scenes already done at this size from bench/out/results/ "
                        "(after an interrupted run)")
    a = p.parse_args()
    a.budget_list = [float(b) for b in a.budgets.split(",") if b.strip()]
    binary = ev.find_binary(a.binary)
    out_md = os.path.abspath(a.out)
    img_dir = os.path.splitext(out_md)[0]
    out_dir = os.path.join(ev.REPO, "bench", "out")
    os.makedirs(img_dir, exist_ok=True)
    os.makedirs(out_dir, exist_ok=True)
    results = []
    done_dir = os.path.join(out_dir, "results")
    os.makedirs(done_dir, exist_ok=True)
    for n in ev.suite_scenes(a.scenes):
        done = os.path.join(done_dir, "%s-%s.json" % (n, a.width if not a.height else
                                                       "%dx%d" % (a.width, a.height)))
        if a.resume and os.path.exists(done):
            with open(done) as f:
                results.append(json.load(f))
            sys.stderr.write("report: %s taken from %s\n" % (n, os.path.relpath(done)))
        else:
            results.append(render_scene(binary, n, a, img_dir, out_dir))
            with open(done, "w") as f:
                json.dump(results[-1], f)
        # Rewritten after every scene, so an interrupted run still leaves a report.
        write_report(results, a, out_md, os.path.basename(img_dir))
    sys.stderr.write("report: wrote %s and %s/\n" % (os.path.relpath(out_md), os.path.relpath(img_dir)))


if __name__ == "__main__":
    main()
