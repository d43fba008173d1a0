"""Face-model packs (one .npz format, any topology), the ARKit vocabulary, and blendshape models.

`load_face_model("builtin" | "ict" | path)`, `default_face_model_name()`, `load_builtin()` and
`region_vertex_sets(model)` are what the rest of the project calls.
"""

from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes, save_blendshapes
from magicmirror.facemodel.library import default_face_model_name, load_builtin, load_face_model
from magicmirror.facemodel.pack import FaceModel, load_pack, save_pack
from magicmirror.facemodel.regions import REGION_NAMES, region_vertex_sets

__all__ = ["REGION_NAMES", "BlendshapeModel", "FaceModel", "default_face_model_name", "load_blendshapes",
           "load_builtin", "load_face_model", "load_pack", "region_vertex_sets", "save_blendshapes", "save_pack"]
