#!/usr/bin/env python3
"""The evaluation report: two-pass method against the path tracer at equal wall-clock time.

Usage (from anywhere; paths are relative to the repository):

    bench/report.py [--width 256] [--ref-spp 4096] [--ref-time-limit 0] [--time-scale 1]
                    [--threads 0] [--binary build/penumbra] [--out bench/report.md] [SCENE ...]

For each suite scene (scenes/NAME.json with scenes/NAME.windows.json; all if none is named):

1. the converged reference, rendered or taken from the cache by bench/references.py
   (--ref-spp samples per pixel per half, or --ref-time-limit seconds per half);
2. a two-pass render with its defaults (plus the sidecar's "twopass_args"); its total seconds
   come from its --stats JSON;
3. a path-traced render given `--time-limit` = those seconds (times --time-scale) and a
   huge --spp, so both methods get the same wall-clock time;
4. relMSE of both against the reference, over the whole image and over each named window of
   the sidecar (fractions of the image, so any --width works); false-colour difference
   images (`penumbra compare --diff`, one scale for both methods of a scene: a luminance
   difference of the reference's mean shows full red);
5. time per pass, rays by kind, map memory, and the paper's headline figure: shadow rays per
   surface against the pixels the surface covers (the stats' "surfaces" rows).

Writes the markdown report to --out (default bench/report.md), its PNGs to a folder beside
it named like it (bench/report/), and the EXRs and stats JSON to bench/out/ (gitignored).
Keep --width small (128-256) on a shared machine: every scene is rendered three times.
"""

import argparse
import datetime
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evalsuite as ev  # noqa: E402
import references  # noqa: E402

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


def render_scene(binary, name, a, img_dir, out_dir):
    side = ev.sidecar(name)
    ref = references.ensure_reference(binary, name, a.width, a.ref_spp, a.ref_time_limit,
                                      a.threads)
    scene = ref["scene"]
    w, h = ref["width"], ref["height"]
    res = {"name": name, "ref": ref, "width": w, "height": h, "methods": {}}
    shutil.copyfile(os.path.join(os.path.dirname(ref["path"]), "reference.png"),
                    os.path.join(img_dir, name + "-reference.png"))

    tp_args = ["--method", "twopass", "--seed", "7", "--threads", str(a.threads)]
    tp_args += side.get("twopass_args", [])
    tp_exr = os.path.join(out_dir, name + "-twopass.exr")
    tp = ev.render(binary, scene, tp_exr, png=os.path.join(img_dir, name + "-twopass.png"),
                   stats=os.path.join(out_dir, name + "-twopass-stats.json"), args=tp_args)
    budget = tp["seconds"]["total"] * a.time_scale
    pt_args = ["--method", "path", "--seed", "7", "--threads", str(a.threads),
               "--spp", str(HUGE_SPP), "--time-limit", "%.3f" % budget]
    pt_exr = os.path.join(out_dir, name + "-path.exr")
    pt = ev.render(binary, scene, pt_exr, png=os.path.join(img_dir, name + "-path.png"),
                   stats=os.path.join(out_dir, name + "-path-stats.json"), args=pt_args)
    res["args"] = {"twopass": tp_args, "path": pt_args}

    whole = ev.compare(binary, tp_exr, ref["path"])
    scale = max(whole["mean_b"], 1e-6)
    windows = side.get("windows", {})
    for method, exr, stats in (("twopass", tp_exr, tp), ("path", pt_exr, pt)):
        errs = {"whole": ev.compare(binary, exr, ref["path"],
                                    diff=os.path.join(img_dir, "%s-%s-diff.png" % (name, method)),
                                    diff_scale=scale)}
        for wname, frac in windows.items():
            errs[wname] = ev.compare(binary, exr, ref["path"], window=ev.pixel_window(frac, w, h))
        res["methods"][method] = {"stats": stats, "errors": errs}
    sys.stderr.write("report: %s two-pass %.2f s relMSE %.3g | path %d spp relMSE %.3g\n"
                     % (name, tp["seconds"]["total"], res["methods"]["twopass"]["errors"]["whole"]["relmse"],
                        pt["samples_per_pixel"], res["methods"]["path"]["errors"]["whole"]["relmse"]))
    return res


def write_report(results, a, out_md, img_rel):
    window_names = []
    for r in results:
        for wn in ev.sidecar(r["name"]).get("windows", {}):
            if wn not in window_names:
                window_names.append(wn)
    L = []
    L.append("# Evaluation: two-pass method against the path tracer at equal time\n")
    L.append("Generated by `bench/report.py %s` on %s, revision %s.\n"
             % (" ".join(sys.argv[1:]), datetime.datetime.now().strftime("%Y-%m-%d %H:%M"),
                git_revision()))
    L.append("Each scene is rendered by the two-pass method with its defaults; the path tracer "
             "then gets the same wall-clock time (`--time-limit`, whole passes). Both are "
             "compared with a converged path-traced reference (`bench/references.py`: two "
             "independent halves, averaged). relMSE = mean of (a - b)^2 / (b^2 + 0.01) over "
             "pixels and channels. Windows are the named regions of each scene's "
             "`scenes/NAME.windows.json`. \"ref. noise\" is the reference's own estimated "
             "relMSE: errors near it are below what this reference can resolve.\n")

    L.append("## Error (relMSE against the reference)\n")
    head = "| scene | size | ref. spp x2 | ref. noise | method | seconds | spp | whole |"
    head += "".join(" %s |" % wn for wn in window_names)
    L.append(head)
    L.append("|" + "---|" * (8 + len(window_names)))
    for r in results:
        for method in ("twopass", "path"):
            m = r["methods"][method]
            cells = ["%s" % r["name"], "%dx%d" % (r["width"], r["height"]),
                     str(r["ref"]["spp_per_half"]), fmt_g(r["ref"]["relmse_reference_estimate"]),
                     "two-pass" if method == "twopass" else "path",
                     "%.2f" % m["stats"]["seconds"]["total"], str(m["stats"]["samples_per_pixel"]),
                     fmt_g(m["errors"]["whole"]["relmse"])]
            for wn in window_names:
                e = m["errors"].get(wn)
                cells.append(fmt_g(e["relmse"]) if e else "")
            L.append("| " + " | ".join(cells) + " |")
    L.append("")

    L.append("## Time per pass (seconds)\n")
    L.append("| scene | method | scene build | map layout | light pass | eye pass | path tracing | total |")
    L.append("|---|---|---|---|---|---|---|---|")
    for r in results:
        for method in ("twopass", "path"):
            s = r["methods"][method]["stats"]["seconds"]
            cols = ["scene build", "map layout", "light pass", "eye pass", "path tracing", "total"]
            L.append("| %s | %s | %s |" % (r["name"], method,
                                           " | ".join("%.3f" % s[c] if c in s else "" for c in cols)))
    L.append("")

    L.append("## Rays by kind, map memory\n")
    kinds = ["camera", "shadow", "bounce", "feeler", "light", "caustic", "diffuse", "total"]
    L.append("| scene | method | " + " | ".join(kinds) + " | shadow rays / pixel | map memory (MiB) |")
    L.append("|---|---|" + "---|" * (len(kinds) + 2))
    for r in results:
        for method in ("twopass", "path"):
            st = r["methods"][method]["stats"]
            fig = st.get("figures", {})
            mem = fig.get("map_memory_bytes")
            L.append("| %s | %s | %s | %s | %s |" % (
                r["name"], method, " | ".join(fmt_int(st["rays"][k]) for k in kinds),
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
             "yellow, red = the reference's mean luminance or more), the same scale for both "
             "methods of a scene.\n")
    L.append("| scene | reference | two-pass | path, equal time | two-pass diff | path diff |")
    L.append("|---|---|---|---|---|---|")
    for r in results:
        n = r["name"]
        imgs = ["%s-reference.png" % n, "%s-twopass.png" % n, "%s-path.png" % n,
                "%s-twopass-diff.png" % n, "%s-path-diff.png" % n]
        L.append("| %s | %s |" % (n, " | ".join("![](%s/%s)" % (img_rel, i) for i in imgs)))
    L.append("")
    with open(out_md, "w") as f:
        f.write("\n".join(L))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenes", nargs="*", help="suite scene names (default: all)")
    p.add_argument("--width", type=int, default=256, help="image width (height in proportion)")
    p.add_argument("--ref-spp", type=int, default=4096, help="reference spp per half")
    p.add_argument("--ref-time-limit", type=float, default=0, help="reference seconds per half")
    p.add_argument("--time-scale", type=float, default=1.0,
                   help="path tracer time = two-pass time x this")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--binary", help="penumbra executable (default: build/penumbra)")
    p.add_argument("--out", default=os.path.join(ev.REPO, "bench", "report.md"))
    a = p.parse_args()
    binary = ev.find_binary(a.binary)
    out_md = os.path.abspath(a.out)
    img_dir = os.path.splitext(out_md)[0]
    out_dir = os.path.join(ev.REPO, "bench", "out")
    os.makedirs(img_dir, exist_ok=True)
    os.makedirs(out_dir, exist_ok=True)
    results = []
    for n in ev.suite_scenes(a.scenes):
        results.append(render_scene(binary, n, a, img_dir, out_dir))
        # Rewritten after every scene, so an interrupted run still leaves a report.
        write_report(results, a, out_md, os.path.basename(img_dir))
    sys.stderr.write("report: wrote %s and %s/\n" % (os.path.relpath(out_md), os.path.relpath(img_dir)))


if __name__ == "__main__":
    main()
