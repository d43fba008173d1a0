"""Face-model packs (one .npz format, any topology), the ARKit vocabulary, and blendshape models."""

from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes, save_blendshapes
from magicmirror.facemodel.pack import FaceModel, load_pack, save_pack

__all__ = ["BlendshapeModel", "FaceModel", "load_blendshapes", "load_pack", "save_blendshapes", "save_pack"]
