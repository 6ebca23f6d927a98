"""Print the tag36h11 family as `src/vision/tag36h11.rs` holds it.

Each code is the 6 x 6 data cells of the tag, read row by row from the top-left cell
as the tag is seen from the front, the first cell in the most significant of the 36
bits, a white cell 1. The cells are read from the marker images OpenCV draws
(`cv2.aruco.generateImageMarker`, DICT_APRILTAG_36h11), so the table and OpenCV's
detector agree on every id.

    python3 -m venv /tmp/cv && /tmp/cv/bin/pip install opencv-python-headless==4.10.0.84
    /tmp/cv/bin/python benches/opencv/tag36h11_codes.py
"""

import cv2

family = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
codes = []
for tag_id in range(family.bytesList.shape[0]):
    image = cv2.aruco.generateImageMarker(family, tag_id, 8)
    code = 0
    for row in range(1, 7):
        for col in range(1, 7):
            code = (code << 1) | (1 if image[row, col] > 127 else 0)
    codes.append(code)
print(f"pub const CODES: [u64; {len(codes)}] = [")
for k in range(0, len(codes), 4):
    print("    " + " ".join(f"0x{c:09x}," for c in codes[k : k + 4]))
print("];")
