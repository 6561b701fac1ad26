#!/usr/bin/env python3
"""The plain Python OpenCV pipeline a user would write, for comparison.

Reads a recorded sequence folder (docs/PERCEPTION.md: frames.csv, colour and
depth PNGs), and on every frame finds red balls the textbook way (HSV
threshold, depth window, opening, Hough circles, the depth at the circle)
and faces with Debian's Haar cascade on the whole frame at full resolution
(faces of 20 px and more, as skyshow looks for them). Prints the time per
frame of each part, not counting image decoding, and how many frames held a
ball. docs/BENCHMARKS.md sets it beside `skyshow perceive` on the same
frames:

    pip install opencv-python-headless numpy
    python3 tests/python/plain_perception.py DIR
"""

import csv
import statistics
import sys
import time

import cv2
import numpy as np

CASCADE = "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml"


def main():
    folder = sys.argv[1]
    cv2.setNumThreads(1)
    faces = cv2.CascadeClassifier(CASCADE)
    with open(f"{folder}/frames.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    kernel = np.ones((3, 3), np.uint8)
    ball_ms, head_ms, with_ball, with_face = [], [], 0, 0
    for row in rows:
        color = cv2.imread(f"{folder}/{row['color']}")
        depth = cv2.imread(f"{folder}/{row['depth']}", cv2.IMREAD_UNCHANGED)
        t0 = time.perf_counter()
        hsv = cv2.cvtColor(color, cv2.COLOR_BGR2HSV)
        mask = cv2.inRange(hsv, (0, 130, 60), (8, 255, 255)) | cv2.inRange(
            hsv, (170, 130, 60), (180, 255, 255)
        )
        mask &= ((depth > 500) & (depth < 4500)).astype(np.uint8) * 255
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
        circles = cv2.HoughCircles(
            cv2.GaussianBlur(mask, (5, 5), 1.2),
            cv2.HOUGH_GRADIENT,
            1,
            20,
            param1=100,
            param2=8,
            minRadius=2,
            maxRadius=40,
        )
        found = 0
        if circles is not None:
            for x, y, r in circles[0]:
                z = depth[int(y), int(x)]
                if z > 0:
                    found += 1
                    break
        t1 = time.perf_counter()
        gray = cv2.cvtColor(color, cv2.COLOR_BGR2GRAY)
        f = faces.detectMultiScale(gray, 1.15, 4, minSize=(20, 20))
        t2 = time.perf_counter()
        ball_ms.append((t1 - t0) * 1e3)
        head_ms.append((t2 - t1) * 1e3)
        with_ball += 1 if found else 0
        with_face += 1 if len(f) else 0

    def spread(v):
        v = sorted(v)
        p95 = v[min(len(v) - 1, int(0.95 * len(v)))]
        return f"mean {statistics.fmean(v):.1f} / p95 {p95:.1f} ms"

    print(
        f"{len(rows)} frames: balls {spread(ball_ms)}, faces {spread(head_ms)}, "
        f"balls and faces {spread([a + b for a, b in zip(ball_ms, head_ms)])}; "
        f"{with_ball} frames with a ball, {with_face} with a face"
    )


if __name__ == "__main__":
    main()
