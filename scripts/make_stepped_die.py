#!/usr/bin/env python3
"""Writes the stepped die of cases/shapes/ as a binary STL: two coaxial cylinders along z,
a narrow one (radius r1, floor to z1) under a wide one (radius r2, z1 to the top z2), each a
regular n-gon, closed by the floor, the step ring and the top; outward normals, every edge
shared by two triangles. Units as given (the cases read micrometres, mesh_scale = 1e-6).

    python3 scripts/make_stepped_die.py OUT.stl r1 z1 r2 z2 [n]
"""
import math
import struct
import sys


def die(r1, z1, r2, z2, n):
    ring = lambda r, z: [(r * math.cos(2 * math.pi * k / n), r * math.sin(2 * math.pi * k / n), z) for k in range(n)]
    bottom, low_top, step_out, top = ring(r1, 0.0), ring(r1, z1), ring(r2, z1), ring(r2, z2)
    tris = []
    for k in range(n):
        j = (k + 1) % n
        tris.append(((0.0, 0.0, 0.0), bottom[j], bottom[k]))  # floor, normal -z
        tris += [(bottom[k], bottom[j], low_top[j]), (bottom[k], low_top[j], low_top[k])]  # narrow wall
        tris += [(low_top[k], low_top[j], step_out[j]), (low_top[k], step_out[j], step_out[k])]  # step, -z
        tris += [(step_out[k], step_out[j], top[j]), (step_out[k], top[j], top[k])]  # wide wall
        tris.append(((0.0, 0.0, z2), top[k], top[j]))  # top, normal +z
    return tris


def write(path, tris):
    with open(path, "wb") as f:
        f.write(b"stepped die, dem cases/shapes".ljust(80, b" "))
        f.write(struct.pack("<I", len(tris)))
        for a, b, c in tris:
            u = [b[i] - a[i] for i in range(3)]
            v = [c[i] - a[i] for i in range(3)]
            nrm = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
            s = math.sqrt(sum(x * x for x in nrm))
            f.write(struct.pack("<3f", *[x / s for x in nrm]))
            for p in (a, b, c):
                f.write(struct.pack("<3f", *p))
            f.write(struct.pack("<H", 0))


if __name__ == "__main__":
    out, r1, z1, r2, z2 = sys.argv[1], *map(float, sys.argv[2:6])
    n = int(sys.argv[6]) if len(sys.argv) > 6 else 48
    write(out, die(r1, z1, r2, z2, n))
