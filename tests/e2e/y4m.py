"""Write a video as YUV4MPEG2 (.y4m), the format Chromium's fake webcam reads."""

from __future__ import annotations

from pathlib import Path

import cv2


def video_to_y4m(src: Path, dst: Path, width: int = 640, height: int = 480, max_frames: int = 300) -> int:
    """Decode `src`, letterbox each frame to width×height, write 4:2:0 y4m at the source fps; returns frames."""
    cap = cv2.VideoCapture(str(src))
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    count = 0
    with dst.open("wb") as out:
        out.write(f"YUV4MPEG2 W{width} H{height} F{round(fps)}:1 Ip A1:1 C420jpeg\n".encode())
        while count < max_frames:
            ok, frame = cap.read()
            if not ok:
                break
            h, w = frame.shape[:2]
            scale = min(width / w, height / h)
            resized = cv2.resize(frame, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
            canvas = cv2.copyMakeBorder(
                resized, (height - resized.shape[0]) // 2, height - resized.shape[0] - (height - resized.shape[0]) // 2,
                (width - resized.shape[1]) // 2, width - resized.shape[1] - (width - resized.shape[1]) // 2,
                cv2.BORDER_CONSTANT, value=(0, 0, 0))
            out.write(b"FRAME\n")
            out.write(cv2.cvtColor(canvas, cv2.COLOR_BGR2YUV_I420).tobytes())
            count += 1
    cap.release()
    return count
