"""Caricature texture map (paper Sec. 4.2-4.3).

build_texture(images, cameras, vertices, triangles, uv, triangle_uv, style, seed, size, progress)
    -> TextureResult: stylized views fused by graph cut (Eqs. 4-5) and Poisson integration.
write_texture_assets(out_dir, result, vertices, triangles, deltas, names) -> list of file names:
    texture.png, labels.png, render_{front,left,right}.png, regular.glb.
Stylizers: Stylizer protocol, BuiltinStylizer, OnnxStylizer, stylizer_from_spec (`--style`).
"""

from magicmirror.texture.assets import write_texture_assets
from magicmirror.texture.build import TextureResult, build_texture
from magicmirror.texture.style_spec import STYLE_HELP, stylizer_from_spec
from magicmirror.texture.stylize import NAMED_STYLES, BuiltinStylizer, OnnxStylizer, Stylizer

__all__ = ["NAMED_STYLES", "STYLE_HELP", "BuiltinStylizer", "OnnxStylizer", "Stylizer", "TextureResult",
           "build_texture", "stylizer_from_spec", "write_texture_assets"]
