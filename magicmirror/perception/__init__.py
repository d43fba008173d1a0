"""Face perception: detection, 468 dense 3D landmarks, video tracking, head pose, iBUG-68 mapping.

Exports Face, Roi (face.py); FaceDetector, Detection (detector.py); FaceLandmarker (landmarker.py);
VideoFaceTracker (tracker.py); head_pose (pose.py; the default camera: magicmirror.frames);
ibug68_points, IBUG68_FROM_MESH (ibug68.py);
PersonSegmenter (segmentation.py);
create_landmarker, create_segmenter (factory.py, the one place that finds the model files).
"""

from magicmirror.perception.detector import Detection, FaceDetector
from magicmirror.perception.face import Face, Roi
from magicmirror.perception.factory import create_landmarker, create_segmenter
from magicmirror.perception.ibug68 import IBUG68_FROM_MESH, ibug68_points
from magicmirror.perception.landmarker import FaceLandmarker
from magicmirror.perception.pose import head_pose
from magicmirror.perception.segmentation import PersonSegmenter
from magicmirror.perception.tracker import VideoFaceTracker

__all__ = [
    "IBUG68_FROM_MESH",
    "Detection",
    "Face",
    "FaceDetector",
    "FaceLandmarker",
    "PersonSegmenter",
    "Roi",
    "VideoFaceTracker",
    "create_landmarker",
    "create_segmenter",
    "head_pose",
    "ibug68_points",
]
