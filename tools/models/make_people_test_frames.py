#!/usr/bin/python3
"""Picks frames of a `hybridmap sim` sequence for the people-model tests and writes them, with
their ground truth, to data/people-sim-frames/ (see its README.md for the exact command).

usage: make_people_test_frames.py SIM_DIR OUT_DIR FRAME [FRAME ...]

Writes frame-NNNNNN.jpg (the colour frame, JPEG quality 95, via OpenCV's imwrite run by
JPEG_TOOL), frame-NNNNNN.depth.png (the sequence's depth, copied) and people.json: the colour camera, and per frame its world_from_camera (4x4,
row-major), and per person the COCO-17 world keypoints (m), pixels and visibility.
"""
import json
import os
import shutil
import subprocess
import sys


def main(argv):
    if len(argv) < 4:
        sys.stderr.write(__doc__)
        return 2
    sim, out, frames = argv[1], argv[2], [int(f) for f in argv[3:]]
    tool = os.environ.get("JPEG_TOOL")
    os.makedirs(out, exist_ok=True)
    skeletons = json.load(open(os.path.join(sim, "skeletons.json")))
    calib = json.load(open(os.path.join(sim, "calib.json")))["colour"]
    by_index = {f["index"]: f for f in skeletons["frames"]}
    result = {"source": "hybridmap sim", "camera": calib,
              "world_frame": skeletons["world_frame"], "visibility": skeletons["visibility"],
              "keypoint_set": "coco17", "frames": []}
    for i in frames:
        stem = f"frame-{i:06d}"
        pose = [[float(x) for x in line.split()]
                for line in open(os.path.join(sim, stem + ".pose.txt")) if line.strip()]
        people = []
        for p in by_index[i]["people"]:
            people.append({"id": p["id"], "coco17": p["coco17"], "coco17_px": p["coco17_px"],
                           "coco17_visible": p["coco17_visible"],
                           "mask_pixels": p["mask_pixels"]})
        result["frames"].append({"index": i, "image": stem + ".jpg", "depth": stem + ".depth.png",
                                 "world_from_camera": pose, "people": people})
        shutil.copyfile(os.path.join(sim, stem + ".depth.png"),
                        os.path.join(out, stem + ".depth.png"))
        if tool:
            subprocess.run([tool, os.path.join(sim, stem + ".color.png"),
                            os.path.join(out, stem + ".jpg")], check=True)
    with open(os.path.join(out, "people.json"), "w") as f:
        json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
