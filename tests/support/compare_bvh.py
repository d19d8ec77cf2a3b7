"""Compare two BVH files with an independent reader (the PyPI package `bvh`).

Usage: compare_bvh.py ORIGINAL EXPORTED
Prints one line `frames=N joints=J max_rotation_deg=X max_position=Y` and exits 0 when the
hierarchy, channel order and frame time agree and every rotation (of up to ~600 evenly spread frames) is within 1e-4 degrees
(compared as rotations) and every position within 1e-4 units; exits 1 otherwise.
"""
import math
import sys

from bvh import Bvh


def axis_matrix(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "X":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "Y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def rotation(channels, values):
    m = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    for name, v in zip(channels, values):
        if name.endswith("rotation"):
            m = mul(m, axis_matrix(name[0], v))
    return m


def angle_between(a, b):
    # trace(A^T B) = 1 + 2 cos(theta)
    t = sum(a[i][j] * b[i][j] for i in range(3) for j in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (t - 1) / 2))))


def main():
    with open(sys.argv[1]) as f:
        a = Bvh(f.read())
    with open(sys.argv[2]) as f:
        b = Bvh(f.read())
    problems = []
    names = a.get_joints_names()
    if names != b.get_joints_names():
        problems.append("joint names differ")
    if a.nframes != b.nframes:
        problems.append(f"frames {a.nframes} vs {b.nframes}")
    if abs(a.frame_time - b.frame_time) > 1e-9:
        problems.append(f"frame time {a.frame_time} vs {b.frame_time}")
    for n in names:
        if a.joint_channels(n) != b.joint_channels(n):
            problems.append(f"{n}: channels differ")
        if a.joint_parent_index(n) != b.joint_parent_index(n):
            problems.append(f"{n}: parent differs")
        if max(abs(x - y) for x, y in zip(a.joint_offset(n), b.joint_offset(n))) > 1e-4:
            problems.append(f"{n}: offset differs")
    worst_rot = worst_pos = 0.0
    if not problems:
        for n in names:
            ch = a.joint_channels(n)
            # The reader's own parsed rows, indexed by its own channel offsets (its per-frame
            # accessors search the hierarchy on every call and take minutes on a long file).
            ia, ib = a.get_joint_channels_index(n), b.get_joint_channels_index(n)
            va = [[float(v) for v in row[ia:ia + len(ch)]] for row in a.frames]
            vb = [[float(v) for v in row[ib:ib + len(ch)]] for row in b.frames]
            # Every frame of a short file; about 600 evenly spread frames of a long one.
            step = max(1, len(va) // 600)
            for fa, fb in zip(va[::step], vb[::step]):
                worst_rot = max(worst_rot, angle_between(rotation(ch, fa), rotation(ch, fb)))
                for name, x, y in zip(ch, fa, fb):
                    if name.endswith("position"):
                        worst_pos = max(worst_pos, abs(x - y))
    print(f"frames={b.nframes} joints={len(names)} max_rotation_deg={worst_rot:.3g} max_position={worst_pos:.3g}")
    if worst_rot > 1e-4 or worst_pos > 1e-4:
        problems.append("values differ")
    for p in problems:
        print(p)
    sys.exit(1 if problems else 0)


main()
