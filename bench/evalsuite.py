"""Shared pieces of the evaluation suite (bench/references.py, bench/report.py).

Not a script: imported by the two above. Everything is relative to the repository; nothing
here knows about the machine it runs on.

The suite's scenes are scenes/*.json that have a sidecar scenes/NAME.windows.json:

    {
      "windows": {"shadow": [x0, y0, x1, y1], "caustic": [x0, y0, x1, y1]},
      "twopass_args": ["--light-rays", "16384"]
    }

Windows are fractions of the image width and height (y down from the top row) of the scene as
written, so they work at any resolution (and at another aspect ratio: the vertical field of
view is kept, so x fractions are mapped about the centre); `twopass_args` (optional) are extra
flags for the two-pass render; `reference` (optional, "path" or "bdpt") picks the reference
integrator, which is otherwise bdpt for scenes with mirror or glass materials (caustics) and
the path tracer for the others.
"""

import hashlib
import json
import math
import os
import subprocess
import sys

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
SCENES = os.path.join(REPO, "scenes")


def find_binary(given=None):
    """The penumbra executable: --binary, $PENUMBRA, or the first build folder that has one."""
    if given:
        return os.path.abspath(given)
    if os.environ.get("PENUMBRA"):
        return os.environ["PENUMBRA"]
    for d in ("build", "build-eval", "build-release"):
        p = os.path.join(REPO, d, "penumbra")
        if os.access(p, os.X_OK):
            return p
    sys.exit("penumbra binary not found: build it, or pass --binary / set $PENUMBRA")


def suite_scenes(names=None):
    """Names (without .json) of the suite's scenes, in a stable order."""
    found = sorted(f[: -len(".windows.json")] for f in os.listdir(SCENES)
                   if f.endswith(".windows.json")
                   and os.path.exists(os.path.join(SCENES, f[: -len(".windows.json")] + ".json")))
    if not names:
        return found
    missing = [n for n in names if n not in found]
    if missing:
        sys.exit("not in the suite (no scenes/NAME.json + NAME.windows.json): " + ", ".join(missing))
    return list(names)


def sidecar(name):
    with open(os.path.join(SCENES, name + ".windows.json")) as f:
        return json.load(f)


def scene_json(name):
    with open(os.path.join(SCENES, name + ".json")) as f:
        return json.load(f)


def reference_method(name):
    """The sidecar's "reference", else bdpt where light meets mirrors or glass, else path."""
    side = sidecar(name)
    if "reference" in side:
        if side["reference"] not in ("path", "bdpt"):
            sys.exit("%s.windows.json: \"reference\" must be \"path\" or \"bdpt\"" % name)
        return side["reference"]
    specular = any(m.get("type") in ("mirror", "dielectric") for m in scene_json(name)["materials"])
    return "bdpt" if specular else "path"


def scene_aspect(name):
    cam = scene_json(name)["camera"]
    return cam["width"] / cam["height"]


def scaled_scene(name, width, work_dir, height=None):
    """Writes a copy of scenes/NAME.json with the camera scaled to `width` (height in
    proportion, or `height`) and mesh paths made absolute, into work_dir; returns
    (path, w, h, key).
    `key` hashes the scene text, its mesh files and the resolution, so a changed scene (or
    mesh) gets a new key."""
    src = os.path.join(SCENES, name + ".json")
    with open(src) as f:
        text = f.read()
    scene = json.loads(text)
    cam = scene["camera"]
    w = int(width) if width else cam["width"]
    h = int(height) if height else max(1, round(cam["height"] * w / cam["width"]))
    cam["width"], cam["height"] = w, h
    digest = hashlib.sha256(text.encode())
    for shape in scene["shapes"]:
        if "file" in shape:
            mesh = os.path.normpath(os.path.join(SCENES, shape["file"]))
            with open(mesh, "rb") as f:
                digest.update(f.read())
            shape["file"] = mesh
    key = "%s-%dx%d" % (digest.hexdigest()[:12], w, h)
    os.makedirs(work_dir, exist_ok=True)
    path = os.path.join(work_dir, "%s-%dx%d.json" % (name, w, h))
    with open(path, "w") as f:
        json.dump(scene, f, indent=1)
    return path, w, h, key


def pixel_window(frac, w, h, aspect=None):
    """Fractions [x0, y0, x1, y1] to a half-open pixel window inside the image. `aspect` is
    the scene's own width / height: at another aspect the same vertical field of view shows
    more or less on the sides, so x fractions are scaled about the centre."""
    if aspect:
        k = aspect / (w / h)
        frac = [0.5 + (frac[0] - 0.5) * k, frac[1], 0.5 + (frac[2] - 0.5) * k, frac[3]]
    x0 = max(0, min(w - 1, int(frac[0] * w)))
    y0 = max(0, min(h - 1, int(frac[1] * h)))
    x1 = max(x0 + 1, min(w, math.ceil(frac[2] * w)))
    y1 = max(y0 + 1, min(h, math.ceil(frac[3] * h)))
    return x0, y0, x1, y1


def without_light_rays(args):
    """The sidecar's two-pass flags without --light-rays, which a budget run chooses itself."""
    out, skip = [], False
    for x in args:
        if skip:
            skip = False
        elif x == "--light-rays":
            skip = True
        else:
            out.append(x)
    return out


def run(cmd, quiet=True):
    """Runs a command; on failure prints its output and stops."""
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(r.stdout + r.stderr)
        sys.exit("failed: " + " ".join(cmd))
    if not quiet:
        sys.stderr.write(r.stderr)
    return r.stdout


def render(binary, scene, out_exr, png=None, stats=None, args=()):
    cmd = [binary, "render", scene, "-o", out_exr, "--quiet"]
    if png:
        cmd += ["--png", png]
    if stats:
        cmd += ["--stats", stats]
    run(cmd + list(args))
    if stats:
        with open(stats) as f:
            return json.load(f)
    return None


def compare(binary, a, b, window=None, diff=None, diff_scale=None):
    cmd = [binary, "compare", a, b, "--json"]
    if window:
        cmd += ["--window", ",".join(str(v) for v in window)]
    if diff:
        cmd += ["--diff", diff]
        if diff_scale:
            cmd += ["--diff-scale", "%.6g" % diff_scale]
    return json.loads(run(cmd).strip().splitlines()[-1])


def has_average(binary):
    return subprocess.run([binary, "average", "--help"], capture_output=True).returncode == 0
