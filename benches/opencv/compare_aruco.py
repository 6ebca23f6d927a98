"""OpenCV's AprilTag detector beside epec's, on the same renders.

The renders and their truth come from the tag study:

    cargo run --release --example tag_study 30 /tmp/tags
    python3 -m venv /tmp/cv && /tmp/cv/bin/pip install opencv-python-headless==4.10.0.84
    /tmp/cv/bin/python benches/opencv/compare_aruco.py /tmp/tags

For each cell of the study (blur, SNR, tilt) it prints how many tags each detector
found, the median and 95th percentile of the corner error in pixels, the mean error
per axis (bias), and the mean error
along the line from the tag's centre out through the corner (a detector that puts the
corners inside the black border reads negative). A second argument `blur,snr` (say
`0.5,50`) keeps only that blur and SNR. OpenCV runs
`cv2.aruco.ArucoDetector` with `DICT_APRILTAG_36h11`, twice: corner refinement
`CORNER_REFINE_SUBPIX` and `CORNER_REFINE_APRILTAG`. OpenCV's pixel convention is
epec's (the first pixel's centre is (0, 0)). It reports a marker's corners clockwise
from its top-left as the tag is drawn; epec's layout order (-s/2, -s/2), (s/2, -s/2),
(s/2, s/2), (-s/2, s/2) with y up is bottom-left, bottom-right, top-right, top-left, so
epec's corner k is OpenCV's corner 3 - k.

OpenCV looks for the tag in the whole image and knows nothing of the camera model; epec
searches the arm's window and fits through the model. Only a detection of the right id
counts; a wrong id anywhere is counted as a false detection.
"""

import json
import sys
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np


def detector(refinement):
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = refinement
    family = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    return cv2.aruco.ArucoDetector(family, params)


def outward(found, truth):
    """Each corner's error along the direction from the tag's centre to the corner."""
    centre = truth.mean(axis=0)
    d = truth - centre
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.sum((found - truth) * d, axis=1)


def bias(signed):
    if not signed:
        return "-"
    m = np.mean(np.array(signed), axis=0)
    return f"({m[0]:+.3f}, {m[1]:+.3f})"


def quantile(values, q):
    if not values:
        return float("nan")
    values = sorted(values)
    k = min(max(int(np.ceil(len(values) * q)), 1), len(values)) - 1
    return values[k]


def main():
    root = Path(sys.argv[1])
    methods = {
        "opencv subpix": detector(cv2.aruco.CORNER_REFINE_SUBPIX),
        "opencv apriltag": detector(cv2.aruco.CORNER_REFINE_APRILTAG),
    }
    only = sys.argv[2] if len(sys.argv) > 2 else None
    cells = defaultdict(
        lambda: defaultdict(
            lambda: {"found": 0, "n": 0, "errors": [], "outward": [], "signed": [], "wrong": 0}
        )
    )
    for line in (root / "truth.jsonl").read_text().splitlines():
        t = json.loads(line)
        key = (t["blur_px"], t["snr"], t["tilt_deg"])
        if only is not None and f"{key[0]:g},{key[1]:g}" != only:
            continue
        truth = np.array(t["corners"])
        ours = cells[key]["epec"]
        ours["n"] += 1
        if t["epec_corners"] is not None:
            ours["found"] += 1
            ours["errors"] += list(np.linalg.norm(np.array(t["epec_corners"]) - truth, axis=1))
            ours["outward"] += list(outward(np.array(t["epec_corners"]), truth))
            ours["signed"] += list(np.array(t["epec_corners"]) - truth)
        image = cv2.imread(str(root / t["file"]), cv2.IMREAD_GRAYSCALE)
        for name, det in methods.items():
            cell = cells[key][name]
            cell["n"] += 1
            corners, ids, _ = det.detectMarkers(image)
            if ids is None:
                continue
            for c, i in zip(corners, ids.flatten()):
                if int(i) != t["id"]:
                    cell["wrong"] += 1
                    continue
                found = c.reshape(4, 2)[::-1]
                cell["found"] += 1
                cell["errors"] += list(np.linalg.norm(found - truth, axis=1))
                cell["outward"] += list(outward(found, truth))
                cell["signed"] += list(found - truth)
    names = ["epec"] + list(methods)
    header = "| blur (px) | SNR | tilt | " + " | ".join(
        f"{n} found | {n} median (px) | {n} 95th pct (px) | {n} bias (px) | {n} mean outward (px)"
        for n in names
    )
    print(header + " |")
    print("|---|---|---|" + "---|---|---|---|---|" * len(names))
    wrong = 0
    for key in sorted(cells):
        row = [f"{key[0]}", f"{key[1]:g}", f"{key[2]:g}°"]
        for n in names:
            c = cells[key][n]
            wrong += c["wrong"]
            row += [
                f"{c['found']}/{c['n']}",
                f"{quantile(c['errors'], 0.5):.4f}",
                f"{quantile(c['errors'], 0.95):.4f}",
                bias(c["signed"]),
                f"{np.mean(c['outward']) if c['outward'] else float('nan'):+.3f}",
            ]
        print("| " + " | ".join(row) + " |")
    print(f"\nDetections of a wrong id, all methods: {wrong}")


if __name__ == "__main__":
    main()
