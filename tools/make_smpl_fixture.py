#!/usr/bin/python3
"""Writes the tiny synthetic SMPL-like model files of tests/fixtures/smpl (see its README).

A stick person in SMPL's T-pose frame (metres, y up, facing +z, its left at +x) with SMPL's 24
joints and kinematic tree: a 2 cm cube of 8 vertices at each joint (J_regressor: the mean of its
cube) and a box along each bone, skinned to the bone's joint (the far end blended with the child).
Shape direction 2 raises everything above the chest by 1 cm per unit (so kappa = 100 recovers a
torso-length change exactly); the other three are small seeded noise. Deterministic: rerunning it
rewrites identical arrays.

usage: tools/make_smpl_fixture.py [output folder]   (default: tests/fixtures/smpl)
"""
import io
import os
import sys
import zipfile

import numpy as np

JOINTS = [  # name, parent, position
    ("pelvis", -1, (0.0, 0.95, 0.0)),
    ("left_hip", 0, (0.08, 0.86, 0.0)),
    ("right_hip", 0, (-0.08, 0.86, 0.0)),
    ("spine1", 0, (0.0, 1.06, -0.01)),
    ("left_knee", 1, (0.09, 0.48, 0.01)),
    ("right_knee", 2, (-0.09, 0.48, 0.01)),
    ("spine2", 3, (0.0, 1.19, 0.0)),
    ("left_ankle", 4, (0.09, 0.08, -0.02)),
    ("right_ankle", 5, (-0.09, 0.08, -0.02)),
    ("spine3", 6, (0.0, 1.25, 0.01)),
    ("left_foot", 7, (0.10, 0.02, 0.10)),
    ("right_foot", 8, (-0.10, 0.02, 0.10)),
    ("neck", 9, (0.0, 1.47, -0.02)),
    ("left_collar", 9, (0.08, 1.38, 0.0)),
    ("right_collar", 9, (-0.08, 1.38, 0.0)),
    ("head", 12, (0.0, 1.55, 0.03)),
    ("left_shoulder", 13, (0.18, 1.40, -0.01)),
    ("right_shoulder", 14, (-0.18, 1.40, -0.01)),
    ("left_elbow", 16, (0.44, 1.40, -0.02)),
    ("right_elbow", 17, (-0.44, 1.40, -0.02)),
    ("left_wrist", 18, (0.70, 1.40, 0.0)),
    ("right_wrist", 19, (-0.70, 1.40, 0.0)),
    ("left_hand", 20, (0.78, 1.40, 0.0)),
    ("right_hand", 21, (-0.78, 1.40, 0.0)),
]
# Box corners (unit cube) and its 12 outward (counter-clockwise) triangles.
CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
BOX_FACES = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]


def model():
    joints = np.array([p for _, _, p in JOINTS])
    parents = [p for _, p, _ in JOINTS]
    verts, weights, faces, regressor_rows = [], [], [], []
    for j, centre in enumerate(joints):
        base = len(verts)
        for c in CORNERS:
            verts.append(centre + 0.01 * c)
            w = np.zeros(24)
            w[j] = 1.0
            weights.append(w)
        faces += [(base + a, base + b, base + c) for a, b, c in BOX_FACES]
        regressor_rows.append(list(range(base, base + 8)))
    for j, p in enumerate(parents):
        if p < 0:
            continue
        a, b = joints[p], joints[j]
        axis = (b - a) / np.linalg.norm(b - a)
        u = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        base = len(verts)
        for cx, cy, cz in CORNERS:  # x: along the bone, y/z: across it
            t = 0.15 if cx < 0 else 0.85
            verts.append(a + t * (b - a) + 0.03 * (cy * u + cz * v))
            w = np.zeros(24)
            if cx < 0:
                w[p] = 1.0
            else:
                w[p], w[j] = 0.7, 0.3
            weights.append(w)
        faces += [(base + a_, base + b_, base + c_) for a_, b_, c_ in BOX_FACES]
    verts = np.array(verts)
    n = len(verts)
    regressor = np.zeros((24, n))
    for j, rows in enumerate(regressor_rows):
        regressor[j, rows] = 1.0 / len(rows)
    rng = np.random.default_rng(5)
    shapedirs = 0.002 * rng.standard_normal((n, 3, 4))
    # Direction 2: up by 1 cm per unit above the chest (spine3), ramping from the pelvis.
    ramp = np.clip((verts[:, 1] - 0.95) / (1.25 - 0.95), 0.0, 1.0)
    shapedirs[:, :, 2] = 0.0
    shapedirs[:, 1, 2] = 0.01 * ramp
    kintree = np.array([[p if p >= 0 else 4294967295 for p in parents], list(range(24))],
                       dtype=np.uint32)
    return {
        "v_template": verts.astype(np.float64),
        "shapedirs": shapedirs.astype(np.float32),
        "J_regressor": regressor.astype(np.float32),
        "weights": np.array(weights, dtype=np.float32),
        "kintree_table": kintree,
        "f": np.array(faces, dtype=np.int32),
        "posedirs": np.zeros((n, 3, 2), dtype=np.float32),  # ignored by the loader
    }


def npy_bytes(header, payload):
    text = repr(header).encode() + b" " * 8
    text += b" " * ((64 - (10 + len(text) + 1) % 64) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text + payload


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(__file__), "..", "tests", "fixtures", "smpl")
    os.makedirs(out, exist_ok=True)
    m = model()
    np.savez(os.path.join(out, "tiny_smpl.npz"), **m)
    np.savez_compressed(os.path.join(out, "tiny_smpl_compressed.npz"), **m)
    small = {k: m[k] for k in m}
    # Error cases: one bad array each (the loader reads v_template first).
    np.savez_compressed(os.path.join(out, "bad_fortran.npz"),
                        v_template=np.asfortranarray(m["v_template"][:4]))
    np.savez_compressed(os.path.join(out, "bad_big_endian.npz"),
                        v_template=m["v_template"][:4].astype(">f8"))
    np.savez_compressed(os.path.join(out, "bad_dtype.npz"),
                        v_template=m["v_template"][:4].astype(np.complex128))
    sparse_like = np.empty((), dtype=object)
    sparse_like[()] = {"format": "csc", "shape": (24, len(m["v_template"]))}
    np.savez_compressed(os.path.join(out, "bad_pickled_regressor.npz"),
                        **dict(small, J_regressor=sparse_like))
    np.savez_compressed(os.path.join(out, "bad_missing_f.npz"),
                        **{k: v for k, v in small.items() if k != "f"})
    # A v_template whose header promises more data than the entry holds.
    with zipfile.ZipFile(os.path.join(out, "bad_truncated_array.npz"), "w",
                         zipfile.ZIP_DEFLATED) as z:
        payload = m["v_template"][:2].astype("<f8").tobytes()
        z.writestr("v_template.npy", npy_bytes(
            {"descr": "<f8", "fortran_order": False, "shape": (4, 3)}, payload))


if __name__ == "__main__":
    main()
