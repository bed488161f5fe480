#!/usr/bin/python3
"""How long a mesh file too large to render takes to be refused, and how much memory it takes.

Usage (paths relative to the repository):

    bench/mesh_refusal.py [--side 2237] [--binary build/penumbra] [--runs 3]

Writes a grid mesh of 2 (side - 1)^2 triangles (2237: 9,999,392) as a binary PLY file and as
an OBJ file into a temporary folder, then renders each with the default two-pass method under
--memory-limit 1024 (tracing 10 M triangles needs about 3 GB; the maps' own lower bound,
8 bytes a triangle since mesh charts follow the surface, no longer refuses it), and prints the
wall-clock seconds, the CPU seconds and the peak memory of each refusal (the largest of the runs so far), with
the refusal's message. The files were just written, so they are read from the page cache; an
OBJ file read cold from disk costs its reading time on top (the count must scan it all). The limits
see the counts in the file (a PLY header, a scan of the OBJ lines) before it is read; before
that, the same refusal came after reading the whole file (5.2 s and 507 MB for the PLY file,
9.9 s and 672 MB for the OBJ file).
"""

import argparse
import json
import os
import resource
import struct
import subprocess
import sys
import tempfile
import time


def write_meshes(folder, n):
    tri = 2 * (n - 1) ** 2
    with open(os.path.join(folder, "big.ply"), "wb") as f:
        f.write(
            (
                "ply\nformat binary_little_endian 1.0\n"
                f"element vertex {n * n}\nproperty float x\nproperty float y\nproperty float z\n"
                f"element face {tri}\nproperty list uchar int vertex_indices\nend_header\n"
            ).encode()
        )
        for j in range(n):
            f.write(
                b"".join(struct.pack("<fff", i / (n - 1) * 2 - 1, 0.0, j / (n - 1) * 2 - 1)
                         for i in range(n))
            )
        for j in range(n - 1):
            row = bytearray()
            for i in range(n - 1):
                a = j * n + i
                row += struct.pack("<Biii", 3, a, a + n, a + 1)
                row += struct.pack("<Biii", 3, a + 1, a + n, a + n + 1)
            f.write(row)
    with open(os.path.join(folder, "big.obj"), "w") as f:
        for j in range(n):
            f.write("".join(f"v {i / (n - 1) * 2 - 1:.5f} 0 {j / (n - 1) * 2 - 1:.5f}\n"
                            for i in range(n)))
        for j in range(n - 1):
            f.write("".join(f"f {j * n + i + 1} {j * n + i + n + 1} {j * n + i + 2}\n"
                            f"f {j * n + i + 2} {j * n + i + n + 1} {j * n + i + n + 2}\n"
                            for i in range(n - 1)))
    return tri


def scene(mesh):
    return {
        "camera": {"position": [0, 2.4, 5.2], "look_at": [0, 0.45, -0.3], "up": [0, 1, 0],
                   "fov": 42, "width": 48, "height": 36},
        "materials": [{"name": "white", "type": "diffuse", "reflectance": [0.75, 0.75, 0.72]}],
        "luminaires": [{"type": "sphere", "center": [0, 3, 0], "radius": 0.2,
                        "power": [500, 480, 440]}],
        "shapes": [{"name": "big", "type": "mesh", "material": "white", "file": mesh}],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--side", type=int, default=2237)
    ap.add_argument("--binary", default="build/penumbra")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    binary = os.path.abspath(args.binary)
    with tempfile.TemporaryDirectory() as folder:
        tri = write_meshes(folder, args.side)
        os.sync()  # else the first reads compete with writing the files back
        print(f"{tri} triangles\n")
        print("| file | size | wall s | CPU s | peak MB | message |")
        print("|---|---|---|---|---|---|")
        for mesh in ("big.ply", "big.obj"):
            path = os.path.join(folder, mesh + ".json")
            with open(path, "w") as f:
                json.dump(scene(mesh), f)
            size = os.path.getsize(os.path.join(folder, mesh)) / 1e6
            for _ in range(args.runs):
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.monotonic()
                r = subprocess.run([binary, "render", path, "-o", os.path.join(folder, "o.exr"),
                                    "--quiet", "--memory-limit", "1024"],
                                   capture_output=True, text=True)
                wall = time.monotonic() - t0
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
                message = r.stderr.strip().replace("|", "/")
                print(f"| {mesh} | {size:.0f} MB | {wall:.2f} | {cpu:.2f} | "
                      f"{after.ru_maxrss / 1024:.0f} | {message[:90]}... |")
                if r.returncode == 0:
                    print("the render was not refused", file=sys.stderr)
                    return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
