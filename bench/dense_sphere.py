#!/usr/bin/python3
"""Writes a tessellated sphere as a binary PLY mesh, and a scene with it over a floor.

Usage (paths relative to the repository):

    bench/dense_sphere.py OUT_DIR [--triangles 1000000] [--sphere-shape] [--width 640 --height 480]

The sphere (centre (0, 0.6, 0), radius 0.5) is a latitude-longitude grid of n rows and 2n
columns, 4 n^2 - 4 n triangles (the pole rows are fans). Writes OUT_DIR/sphere.ply and
OUT_DIR/mesh.json; with --sphere-shape also OUT_DIR/analytic.json, the same scene with the
analytic `sphere` shape in place of the mesh (for comparisons).
"""

import argparse
import array
import json
import math
import os
import sys

CENTER = (0.0, 0.6, 0.0)
RADIUS = 0.5


def write_sphere(path, triangles):
    n = max(3, int(math.ceil((1 + math.sqrt(1 + triangles)) / 2)))
    cols = 2 * n
    verts = array.array("f")
    verts.extend((CENTER[0], CENTER[1] + RADIUS, CENTER[2]))
    for j in range(1, n):
        th = math.pi * j / n
        st, ct = math.sin(th), math.cos(th)
        y = CENTER[1] + RADIUS * ct
        for i in range(cols):
            ph = 2 * math.pi * i / cols
            verts.extend((CENTER[0] + RADIUS * st * math.cos(ph), y,
                          CENTER[2] + RADIUS * st * math.sin(ph)))
    verts.extend((CENTER[0], CENTER[1] - RADIUS, CENTER[2]))
    south = 1 + (n - 1) * cols
    faces = array.array("i")
    ring = lambda j, i: 1 + (j - 1) * cols + (i % cols)
    for i in range(cols):  # north fan, outward (counter-clockwise seen from outside)
        faces.extend((0, ring(1, i + 1), ring(1, i)))
    for j in range(1, n - 1):
        for i in range(cols):
            a, b, c, d = ring(j, i), ring(j, i + 1), ring(j + 1, i), ring(j + 1, i + 1)
            faces.extend((a, b, d, a, d, c))
    for i in range(cols):
        faces.extend((south, ring(n - 1, i), ring(n - 1, i + 1)))
    nt = len(faces) // 3
    with open(path, "wb") as f:
        f.write((f"ply\nformat binary_little_endian 1.0\nelement vertex {len(verts) // 3}\n"
                 "property float x\nproperty float y\nproperty float z\n"
                 f"element face {nt}\nproperty list uchar int vertex_indices\nend_header\n"
                 ).encode())
        if sys.byteorder != "little":
            verts.byteswap()
            faces.byteswap()
        verts.tofile(f)
        step = 3 * 65536
        for k in range(0, len(faces), step):
            chunk = faces[k:k + step]
            out = bytearray()
            raw = chunk.tobytes()
            for q in range(0, len(raw), 12):
                out += b"\x03" + raw[q:q + 12]
            f.write(out)
    return nt


def scene(shape, width, height):
    return {
        "camera": {"position": [0, 2.2, 4.2], "look_at": [0, 0.3, 0], "up": [0, 1, 0],
                   "fov": 40, "width": width, "height": height},
        "materials": [{"name": "white", "type": "diffuse", "reflectance": [0.7, 0.7, 0.7]}],
        "luminaires": [{"type": "sphere", "center": [0.6, 2.6, 0.3], "radius": 0.3,
                        "power": [400, 400, 400]}],
        "shapes": [
            {"name": "floor", "type": "quad", "material": "white",
             "corners": [[-2.5, 0, -2.5], [-2.5, 0, 2.5], [2.5, 0, 2.5], [2.5, 0, -2.5]]},
            shape,
        ],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--triangles", type=int, default=1000000)
    ap.add_argument("--sphere-shape", action="store_true")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    nt = write_sphere(os.path.join(args.out, "sphere.ply"), args.triangles)
    mesh = {"name": "ball", "type": "mesh", "material": "white", "file": "sphere.ply"}
    with open(os.path.join(args.out, "mesh.json"), "w") as f:
        json.dump(scene(mesh, args.width, args.height), f, indent=1)
    if args.sphere_shape:
        ball = {"name": "ball", "type": "sphere", "material": "white", "center": list(CENTER),
                "radius": RADIUS}
        with open(os.path.join(args.out, "analytic.json"), "w") as f:
            json.dump(scene(ball, args.width, args.height), f, indent=1)
    print(f"{nt} triangles")


if __name__ == "__main__":
    main()
