"""Face perception: detection, 468 dense 3D landmarks, video tracking, head pose, iBUG-68 mapping.

Exports Face, Roi (face.py); FaceDetector, Detection (detector.py); FaceLandmarker (landmarker.py);
create_landmarker (factory.py, the one place that finds the model files).
"""

from magicmirror.perception.detector import Detection, FaceDetector
from magicmirror.perception.face import Face, Roi
from magicmirror.perception.factory import create_landmarker
from magicmirror.perception.landmarker import FaceLandmarker

__all__ = ["Detection", "Face", "FaceDetector", "FaceLandmarker", "Roi", "create_landmarker"]
