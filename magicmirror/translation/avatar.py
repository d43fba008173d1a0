"""Caricature assets of an avatar: its translated blendshape rig and translated weight sequences.

Orchestration over the serving Translator (ONNX Runtime only); reads and writes avatar-folder files.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from magicmirror.errors import InputError
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes
from magicmirror.translation.serving import Translator

CARICATURE_GLB = "caricature.glb"
CARICATURE_RENDER = "render_caricature.png"


def caricature_rig(translator: Translator, rig: BlendshapeModel, strength: float = 1.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Translate b0 and every b0 + delta_i (independently, no smoothing, anchored to b0 as the live
    service is); the caricature rig is b0' = T(b0), delta_i' = T(b0 + delta_i) − b0'. Returns
    b0' (n, 3), deltas' (k, n, 3), cm."""
    translator.set_neutral(rig.b0)
    shapes = np.concatenate([rig.b0[None], rig.b0[None] + rig.deltas]).astype(np.float32)
    out = np.concatenate([translator.translate_batch(shapes[i:i + 64], strength)
                          for i in range(0, len(shapes), 64)])
    return out[0], out[1:] - out[0]


def translate_weights(translator: Translator, rig: BlendshapeModel, weights: np.ndarray,
                      strength: float = 1.0) -> np.ndarray:
    """(F, k) per-frame weights -> (F, n, 3) caricature vertices, frame by frame with smoothing and
    anchored to the rig's b0 (as the live service translates)."""
    translator.set_neutral(rig.b0)
    translator.reset()
    return np.stack([translator.translate(rig.evaluate(w), strength) for w in weights])


def read_weights_json(path: Path, names: tuple[str, ...]) -> tuple[np.ndarray, float]:
    """Per-frame weights of a take file (formats.take: tracking's weights.json or .csv) -> ((F, k)
    in the rig's name order, fps); the rig's _L/_R halves of an Apple shape both get its value,
    names that are not ARKit shapes 0; lost frames hold the last tracked weights."""
    from magicmirror.facemodel.arkit import to_apple
    from magicmirror.formats.take import read_take

    take = read_take(path)
    column = {n: i for i, n in enumerate(take.names)}
    out = np.zeros((take.n_frames, len(names)), np.float32)
    for j, name in enumerate(names):
        if to_apple(name) in column:
            out[:, j] = take.weights[:, column[to_apple(name)]]
    return out, take.fps


def read_obj_uv(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(uv (n_uv, 2), triangle_uv (f, 3)) from an OBJ's vt / f v/vt records, or None without them."""
    if not Path(path).is_file():
        return None
    uv, tri_uv = [], []
    for line in Path(path).read_text().splitlines():
        if line.startswith("vt "):
            uv.append([float(t) for t in line.split()[1:3]])
        elif line.startswith("f ") and "/" in line:
            tri_uv.append([int(c.split("/")[1]) - 1 for c in line.split()[1:4]])
    return (np.asarray(uv, np.float32), np.asarray(tri_uv, np.int32)) if uv and tri_uv else None


def _texture_from_folder(avatar_dir: Path):
    """(texture RGB, uv, triangle_uv) when DIR has texture.png and a UV'd regular.obj, else None."""
    png, uvs = avatar_dir / "texture.png", read_obj_uv(avatar_dir / "regular.obj")
    if not png.is_file() or uvs is None:
        return None
    import cv2

    image = cv2.imread(str(png), cv2.IMREAD_COLOR)
    return None if image is None else (cv2.cvtColor(image, cv2.COLOR_BGR2RGB), *uvs)


def caricature_avatar(avatar_dir: Path | None = None, *, out_dir: Path | None = None,
                      blendshapes: BlendshapeModel | None = None, texture=None,
                      progress: Callable[[float], None] | None = None, strength: float = 1.0,
                      weights_dir: Path | None = None, shape_style: str | None = None,
                      write_rig: Callable[[Path, np.ndarray, np.ndarray], None] | None = None) -> Path | None:
    """Write DIR/caricature.glb: the caricature of b0 with ARKit-named morph targets that are the
    translated blendshapes, textured like the regular avatar when a texture is known.

    Either avatar_dir (reads blendshapes.npz, texture.png + regular.obj UVs; writes there unless
    out_dir is given) or the avatar build's out_dir / blendshapes / texture (a TextureResult);
    shape_style: a styles.STYLES name (None: the default). Returns the path, or None with a warning
    when no translation weights exist for the rig's face model (the avatar stays usable without it).
    write_rig(path, b0', deltas'), when given, writes the file instead (e.g. the whole head's meshes)."""
    from magicmirror.formats.glb import FaceMesh, split_uv_seams, write_glb

    folder = Path(out_dir if out_dir is not None else avatar_dir)
    source = Path(avatar_dir) if avatar_dir is not None else folder  # where the rig and texture are read
    rig = blendshapes if blendshapes is not None else load_blendshapes(source / "blendshapes.npz")
    try:
        translator = Translator.create(rig.face_model, weights_dir, shape_style=shape_style)
    except InputError as exc:
        warnings.warn(f"no caricature.glb: {exc}", stacklevel=2)
        return None
    b0, deltas = caricature_rig(translator, rig, strength)
    if progress:
        progress(0.8)
    path = folder / CARICATURE_GLB
    if write_rig is not None:
        write_rig(path, b0, deltas)
        if progress:
            progress(1.0)
        return path
    tex = ((texture.texture, texture.uv, texture.triangle_uv) if texture is not None
           else _texture_from_folder(source))
    if tex is not None:
        vertex_of, uv, tris = split_uv_seams(rig.triangles, tex[1], tex[2])
        mesh = FaceMesh(b0[vertex_of], tris, deltas[:, vertex_of], rig.names, uv=uv, texture=tex[0],
                        source_vertex=vertex_of)
    else:
        mesh = FaceMesh(b0, rig.triangles, deltas, rig.names)
    write_glb(path, mesh, "caricature")
    if tex is not None:
        _write_caricature_render(folder, b0, rig.triangles, tex)
    if progress:
        progress(1.0)
    return path


def _write_caricature_render(folder: Path, b0: np.ndarray, triangles: np.ndarray, tex: tuple) -> None:
    """render_caricature.png: the textured caricature from the front, 256² (the gallery's thumbnail)."""
    import cv2

    from magicmirror.texture.render import orbit_camera, render

    image, _ = render(b0, triangles, tex[1], tex[2], tex[0], orbit_camera(np.asarray(b0, np.float64), 0.0, 256))
    tmp = folder / (CARICATURE_RENDER + ".part.png")
    if not cv2.imwrite(str(tmp), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {tmp}")
    tmp.replace(folder / CARICATURE_RENDER)
