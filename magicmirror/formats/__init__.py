"""File formats users expect: binary glTF with ARKit-named morph targets (glb.py, on the reusable
gltf_builder.py) and OBJ + MTL (obj.py)."""

from magicmirror.formats.glb import (
           FaceMesh,
           add_face_mesh,
           face_mesh_glb,
           split_uv_seams,
           write_glb,
)
from magicmirror.formats.gltf_builder import GltfBuilder
from magicmirror.formats.obj import obj_text, write_obj

__all__ = ["FaceMesh", "GltfBuilder", "add_face_mesh", "face_mesh_glb", "obj_text", "split_uv_seams",
           "write_glb", "write_obj"]
